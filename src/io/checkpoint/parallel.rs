//! Checkpoints written by all MPI ranks together (feature `mpi`): parallel HDF5 over MPI-IO, with no
//! rank holding more of the state than its own subdomains' rows.
//!
//! The file is the one the threaded build writes: the same layout, attributes and checksums
//! (`docs/checkpoint.md`), so it restarts on any mix of ranks and threads. Each rank's first subdomain
//! takes its rank's owned rows (`Transport::gather_rank`) and every rank then:
//! 1. adds its rows' part of every dataset checksum ([`super::rows_hash`], a wrapping sum seeded by
//!    global id) — one all-reduce makes the totals, so every rank writes the same attributes;
//! 2. opens the temporary file collectively (`H5Pset_fapl_mpio` on `MPI_COMM_WORLD`), writes the root
//!    attributes, groups and datasets collectively (HDF5 requires every metadata call on every rank,
//!    with the same values), and its own rows independently, one hyperslab per run of consecutive
//!    global ids;
//! 3. closes the file collectively and learns in one all-reduce whether every rank succeeded.
//!
//! Rank 0 then makes it durable and visible as the serial writer does: fsync, rename to
//! `ckpt-<step>.h5`, fsync of the directory, rotation. A rank's independent write that fails is
//! reported by all; an HDF5 failure inside a collective call on one rank alone cannot be recovered by
//! the others (they wait in the collective), which is MPI-IO's contract, not ours.

use super::{dataset_hash, datasets, file_name, h5, meta_hash, rows_hash, write_rows, Checkpoint, Writer};
use crate::domain::columns::{ColumnInfo, ColumnSet, Entity};
use crate::domain::subdomain::GlobalState;
use crate::domain::Ranks;
use crate::error::{Error, Result};
use crate::model::Model;
use std::path::{Path, PathBuf};

/// Writes the checkpoint `ck` (its state holds only the clocks) from the owned rows of this rank's
/// subdomains (`parts`: each one's column sets, its owned rows first), together with every other rank.
/// Rank 0 returns the file, the others `None`; every rank returns the same error when any rank's write
/// failed.
pub fn write_parallel(
    dir: &Path,
    ck: &Checkpoint,
    parts: &[[&dyn ColumnSet; 5]],
    model: &Model,
    ranks: &dyn Ranks,
    keep: usize,
) -> Result<Option<PathBuf>> {
    let root = ranks.rank() == 0;
    // Rank 0 makes the directory and names the temporary file after its process; all learn both.
    let made = if root { std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e)) } else { Ok(()) };
    let mut agree = [if root { u64::from(std::process::id()) } else { 0 }, u64::from(made.is_err())];
    ranks.sum_u64(&mut agree);
    made?;
    if agree[1] != 0 {
        return Err(Error::Runtime(format!("checkpoint: rank 0 could not create {}", dir.display())));
    }
    let name = file_name(ck.state.step);
    // HDF5 requires every rank to write the same attributes: the schedule's position and the stage
    // summaries come from reductions, so they agree; check it (the sum of n equal hashes is n times one).
    let stages = serde_json::to_string(&ck.stages_done).map_err(|e| Error::Runtime(e.to_string()))?;
    let mine = meta_hash(ck, &stages);
    let mut meta = [mine, mine.rotate_left(17)];
    ranks.sum_u64(&mut meta);
    let n = ranks.size() as u64;
    if meta != [mine.wrapping_mul(n), mine.rotate_left(17).wrapping_mul(n)] {
        return Err(Error::Runtime(format!(
            "checkpoint {name}: the ranks disagree on the checkpoint's metadata (rank {}): this is a bug in granite",
            ranks.rank()
        )));
    }
    let tmp = dir.join(format!(".{name}.{}.tmp", agree[0]));
    if root {
        let _ = std::fs::remove_file(&tmp);
    }
    let list = datasets();
    // The rows' hashes a slice of rows at a time (a wrapping sum): no column is copied whole.
    let (mut rows, mut buf) = (Vec::new(), Vec::new());
    let mut sums: Vec<u64> = list
        .iter()
        .map(|&(e, k, info)| {
            parts.iter().fold(0u64, |mut acc, p| {
                let set = p[e.index()];
                let owned = &set.global()[..set.n_owned()];
                for first in (0..owned.len()).step_by(SLICE_ROWS) {
                    let end = (first + SLICE_ROWS).min(owned.len());
                    rows.clear();
                    rows.extend(first as u32..end as u32);
                    buf.clear();
                    set.column(k).pack(&rows, &mut buf);
                    let ids = owned[first..end].iter().map(|&g| u64::from(g));
                    acc = acc.wrapping_add(rows_hash(ids, info.lanes, &buf));
                }
                acc
            })
        })
        .collect();
    ranks.sum_u64(&mut sums);
    let written = write_file(&tmp, ck, parts, model, &list, &sums);
    let mut failed = [u64::from(written.is_err())];
    ranks.sum_u64(&mut failed);
    match (written, failed[0]) {
        (Err(e), _) => {
            if root {
                let _ = std::fs::remove_file(&tmp);
            }
            Err(Error::Runtime(format!(
                "checkpoint {name}: rank {}: {}",
                ranks.rank(),
                super::write_failure(&e.to_string())
            )))
        }
        (Ok(()), n) if n > 0 => {
            if root {
                let _ = std::fs::remove_file(&tmp);
            }
            Err(Error::Runtime(format!("checkpoint {name}: {n} other rank(s) could not write their rows")))
        }
        (Ok(()), _) if root => super::publish(dir, &name, &tmp, Ok(()), keep).map(Some),
        (Ok(()), _) => Ok(None),
    }
}

/// Rows hashed or written at a time.
const SLICE_ROWS: usize = 65_536;

/// The collective part: the file, its attributes and datasets, and this rank's rows.
fn write_file(
    path: &Path,
    ck: &Checkpoint,
    parts: &[[&dyn ColumnSet; 5]],
    model: &Model,
    list: &[(Entity, usize, &'static ColumnInfo)],
    sums: &[u64],
) -> Result<()> {
    // SAFETY: MPI is initialised (this runs on a rank); HDF5 duplicates the communicator.
    let comm = unsafe { mpi::ffi::RSMPI_COMM_WORLD };
    let f = hdf5::File::with_options()
        .with_fapl(|p| p.mpio(comm, None))
        .create(path)
        .map_err(|e| h5(path, "create (MPI-IO)", e))?;
    let w = Writer { path };
    w.meta(&f, ck)?;
    let mut group: Option<(Entity, hdf5::Group)> = None;
    // This rank's rows of the entity by global id `(id, part, row)`, once per entity.
    let mut order: Vec<(u32, u32, u32)> = Vec::new();
    let mut run: Vec<f64> = Vec::new();
    for (&(e, k, info), &sum) in list.iter().zip(sums) {
        if group.as_ref().map(|g| g.0) != Some(e) {
            let name = e.group();
            group = Some((e, f.create_group(name).map_err(|er| h5(path, name, er))?));
            order.clear();
            for (pi, p) in parts.iter().enumerate() {
                let set = p[e.index()];
                order.extend(set.global()[..set.n_owned()].iter().enumerate().map(|(r, &g)| (g, pi as u32, r as u32)));
            }
            order.sort_unstable();
        }
        let Some((_, g)) = &group else { continue };
        let rows = GlobalState::count(model, e);
        let at = format!("{}/{}", e.group(), info.name);
        let ds = w.dataset(g, e.group(), info, rows, dataset_hash(&at, rows, info.lanes, sum))?;
        // One hyperslab per run of consecutive ids, of at most `SLICE_ROWS` rows, packed from the parts'
        // columns row by row (no column copied whole).
        let mut start = 0;
        while start < order.len() {
            let mut end = start + 1;
            while end < order.len() && end - start < SLICE_ROWS && order[end].0 == order[end - 1].0 + 1 {
                end += 1;
            }
            run.clear();
            for &(_, pi, r) in &order[start..end] {
                parts[pi as usize][e.index()].column(k).pack(&[r], &mut run);
            }
            write_rows(path, &ds, &at, info, order[start].0 as usize, &run)?;
            start = end;
        }
    }
    // Every object of the file is closed before the file (collectively).
    drop(group);
    f.close().map_err(|e| h5(path, "close", e))
}
