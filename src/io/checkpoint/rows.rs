//! A checkpoint written from rows that arrive in pieces: the threaded run's subdomain 0 writes the
//! file while every subdomain sends, one entity at a time, its owned rows among [`CHUNK_ROWS`]
//! consecutive global ids with their checkpointed columns. Subdomain 0 places them in global order and
//! writes the range as one hyperslab a dataset. It then holds no more than one range of one entity's
//! columns besides its own state (gathering the whole state first cost 90–200 B per zone at the peak
//! of a 1 M-zone run, issue 32), and a small model's checkpoint is one exchange an entity and one
//! write a dataset, as with the whole-state writer.
//!
//! The file is the one [`super::write`] and the MPI writer make: the same datasets, attributes and
//! checksums (`docs/checkpoint.md`). A dataset's checksum is the wrapping sum of its rows' hashes
//! ([`super::rows_hash`], seeded by global id), so it is summed as the pieces arrive, in any order, and
//! written as the dataset's attribute after its last piece.
//!
//! Errors are kept rather than returned at once: the subdomains keep sending their pieces in lockstep,
//! and [`RowWriter::finish`] reports the first error in one line and removes the temporary file.

use super::{dataset_hash, file_name, h5, publish, rows_hash, write_rows, Checkpoint, Writer};
use crate::domain::columns::{ColumnInfo, Entity};
use crate::domain::subdomain::GlobalState;
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// Consecutive global ids a piece of one dataset spans (its rows owned by any of the subdomains).
pub const CHUNK_ROWS: usize = 1 << 14;

/// The datasets of the entity being written: its group, and per checkpointed column its index, its
/// declaration, the dataset and the sum of its rows' hashes so far; the rows written so far.
struct Open {
    entity: Entity,
    _group: hdf5::Group,
    columns: Vec<(usize, &'static ColumnInfo, hdf5::Dataset, u64)>,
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

    /// Writes rows `range` of every checkpointed dataset of entity `e` (`rows` rows in all) from
    /// `parts`, which hold, for entity `e`, global ids in `range` and the checkpointed columns of those
    /// rows, each id in exactly one part; the range that ends at `rows` is the entity's last (the
    /// datasets' checksums are then written).
    pub fn rows(&mut self, e: Entity, rows: usize, range: std::ops::Range<usize>, parts: &[GlobalState]) {
        if self.error.is_none() {
            if let Err(er) = self.try_rows(e, rows, range, parts) {
                self.error = Some(er);
            }
        }
    }

    fn try_rows(&mut self, e: Entity, rows: usize, range: std::ops::Range<usize>, parts: &[GlobalState]) -> Result<()> {
        let Some(f) = &self.file else { return Ok(()) };
        let path = self.tmp.as_path();
        let w = Writer { path };
        let group = e.group();
        if self.open.as_ref().map(|o| o.entity) != Some(e) {
            // A new entity: its group and every checkpointed dataset of it.
            let g = f.create_group(group).map_err(|er| h5(path, group, er))?;
            let mut columns = Vec::new();
            for (de, k, info) in super::datasets() {
                if de == e {
                    columns.push((k, info, w.new_dataset(&g, group, info, rows)?, 0u64));
                }
            }
            self.open = Some(Open { entity: e, _group: g, columns, written: 0 });
        }
        let Some(o) = self.open.as_mut() else { return Ok(()) };
        let bug = |what: String| Error::Runtime(format!("{group}: {what}: this is a bug in granite"));
        let seen: usize = parts.iter().map(|p| p.sets()[e.index()].global().len()).sum();
        if seen != range.len() {
            return Err(bug(format!("{seen} rows sent for {range:?}")));
        }
        for (k, info, ds, sum) in &mut o.columns {
            // The range's rows in global order: one hyperslab.
            let at = format!("{group}/{}", info.name);
            let l = info.lanes.max(1);
            let mut buf = vec![0.0; range.len() * l];
            for p in parts {
                let set = p.sets()[e.index()];
                let ids = set.global();
                let lanes = set.column(*k).to_lanes();
                *sum = sum.wrapping_add(rows_hash(ids.iter().map(|&g| u64::from(g)), info.lanes, &lanes));
                for (r, &g) in ids.iter().enumerate() {
                    let g = g as usize;
                    if !range.contains(&g) {
                        return Err(bug(format!("row {g} outside {range:?}")));
                    }
                    let to = (g - range.start) * l;
                    buf[to..to + l].copy_from_slice(&lanes[r * l..(r + 1) * l]);
                }
            }
            if !range.is_empty() {
                write_rows(path, ds, &at, info, range.start, &buf)?;
            }
        }
        o.written += seen;
        if range.end >= rows {
            if o.written != rows {
                return Err(bug(format!("{} rows written of {rows}", o.written)));
            }
            for (_, info, ds, sum) in &o.columns {
                let at = format!("{group}/{}", info.name);
                w.checksum(ds, &at, dataset_hash(&at, rows, info.lanes, *sum))?;
            }
            self.open = None;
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
