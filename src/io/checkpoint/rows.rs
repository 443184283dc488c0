//! A checkpoint written from rows that arrive in pieces: the threaded run's subdomain 0 writes the
//! file while every subdomain sends its owned rows one dataset, and at most [`CHUNK_ROWS`] rows of the
//! model, at a time. No subdomain then holds more than a slice of one column besides its own state
//! (gathering the whole state first cost 90–200 B per zone at the peak of a 1 M-zone run, issue 32).
//!
//! The file is the one [`super::write`] and the MPI writer make: the same datasets, attributes and
//! checksums (`docs/checkpoint.md`). A dataset's checksum is the wrapping sum of its rows' hashes
//! ([`super::rows_hash`], seeded by global id), so it is summed as the pieces arrive, in any order, and
//! written as the dataset's attribute after its last piece. Rows are written one hyperslab per run of
//! consecutive global ids of a piece.
//!
//! Errors are kept rather than returned at once: the subdomains keep sending their pieces in lockstep,
//! and [`RowWriter::finish`] reports the first error in one line and removes the temporary file.

use super::{dataset_hash, file_name, h5, publish, rows_hash, write_rows, Checkpoint, Writer};
use crate::domain::columns::{ColumnInfo, Entity};
use crate::domain::subdomain::GlobalState;
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// Rows of the model a piece of one dataset spans at most (its rows split among the subdomains).
pub const CHUNK_ROWS: usize = 1 << 16;

/// The dataset being written: its entity, the dataset, the sum of its rows' hashes and the rows
/// written so far.
struct Open {
    entity: Entity,
    group: hdf5::Group,
    column: usize,
    ds: hdf5::Dataset,
    sum: u64,
    written: usize,
}

/// A checkpoint file being written piece by piece ([`RowWriter::rows`]), published by
/// [`RowWriter::finish`].
pub struct RowWriter {
    dir: PathBuf,
    name: String,
    tmp: PathBuf,
    file: Option<hdf5::File>,
    open: Option<Open>,
    error: Option<Error>,
}

impl RowWriter {
    /// Starts the checkpoint `ck` (its state holds only the clocks) in `dir`: the temporary file with
    /// the root metadata. A failure is kept for [`RowWriter::finish`].
    pub fn create(dir: &Path, ck: &Checkpoint) -> RowWriter {
        let name = file_name(ck.state.step);
        let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
        let mut w = RowWriter { dir: dir.to_path_buf(), name, tmp, file: None, open: None, error: None };
        let made = std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e)).and_then(|_| {
            let _ = std::fs::remove_file(&w.tmp);
            let f = hdf5::File::create(&w.tmp).map_err(|e| h5(&w.tmp, "create", e))?;
            Writer { path: &w.tmp }.meta(&f, ck)?;
            Ok(f)
        });
        match made {
            Ok(f) => w.file = Some(f),
            Err(e) => w.error = Some(e),
        }
        w
    }

    /// Writes the pieces `parts` (each holding, for entity `e`, global ids and column `k` of rows that
    /// follow one another in the sender's order) of dataset `info`, which has `rows` rows in all; `last`
    /// says these are its last pieces (the checksum is then written).
    pub fn rows(&mut self, e: Entity, k: usize, info: &ColumnInfo, rows: usize, parts: &[GlobalState], last: bool) {
        if self.error.is_none() {
            if let Err(er) = self.try_rows(e, k, info, rows, parts, last) {
                self.error = Some(er);
            }
        }
    }

    fn try_rows(
        &mut self,
        e: Entity,
        k: usize,
        info: &ColumnInfo,
        rows: usize,
        parts: &[GlobalState],
        last: bool,
    ) -> Result<()> {
        let Some(f) = &self.file else { return Ok(()) };
        let path = self.tmp.as_path();
        let w = Writer { path };
        let group = e.group();
        let at = format!("{group}/{}", info.name);
        if self.open.as_ref().map(|o| (o.entity, o.column)) != Some((e, k)) {
            // A new dataset, in a new group when the entity changes.
            let g = match self.open.take() {
                Some(o) if o.entity == e => o.group,
                _ => f.create_group(group).map_err(|er| h5(path, group, er))?,
            };
            let ds = w.new_dataset(&g, group, info, rows)?;
            self.open = Some(Open { entity: e, group: g, column: k, ds, sum: 0, written: 0 });
        }
        let Some(o) = self.open.as_mut() else { return Ok(()) };
        let l = info.lanes.max(1);
        for p in parts {
            let set = p.sets()[e.index()];
            let ids = set.global();
            let lanes = set.column(k).to_lanes();
            o.sum = o.sum.wrapping_add(rows_hash(ids.iter().map(|&g| u64::from(g)), info.lanes, &lanes));
            let mut start = 0;
            while start < ids.len() {
                let mut end = start + 1;
                while end < ids.len() && ids[end] == ids[end - 1] + 1 {
                    end += 1;
                }
                if ids[end - 1] as usize >= rows {
                    return Err(Error::Runtime(format!(
                        "{at}: row {} of {rows}: this is a bug in granite",
                        ids[end - 1]
                    )));
                }
                write_rows(path, &o.ds, &at, info, ids[start] as usize, &lanes[start * l..end * l])?;
                start = end;
            }
            o.written += ids.len();
        }
        if last {
            if o.written != rows {
                return Err(Error::Runtime(format!(
                    "{at}: {} rows written of {rows}: this is a bug in granite",
                    o.written
                )));
            }
            w.checksum(&o.ds, &at, dataset_hash(&at, rows, info.lanes, o.sum))?;
        }
        Ok(())
    }

    /// Closes and removes the temporary file (a peer failed before every piece came).
    pub fn finish_abandoned(mut self) -> Result<()> {
        self.open = None;
        self.file = None;
        std::fs::remove_file(&self.tmp).map_err(|e| Error::io(&self.tmp, e))
    }

    /// Closes the file and makes it the newest checkpoint in its directory (keeping `keep`), or
    /// removes it and returns the first error met.
    pub fn finish(mut self, keep: usize) -> Result<PathBuf> {
        self.open = None;
        let closed = match (self.error.take(), self.file.take()) {
            (Some(e), _) => Err(e),
            (None, Some(f)) => f.close().map_err(|e| h5(&self.tmp, "close", e)),
            (None, None) => Err(Error::Runtime("checkpoint: the file was not created".into())),
        };
        publish(&self.dir, &self.name, &self.tmp, closed, keep)
    }
}
