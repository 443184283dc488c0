//! HDF5 checkpoints: one self-describing file per checkpoint, written atomically, every field keyed by
//! global id in global order, each dataset with its own checksum. `docs/checkpoint.md` documents the
//! layout for h5py users.
//!
//! Writing (here for a whole state; a threaded run writes piece by piece, [`RowWriter`]; MPI ranks
//! their own rows, `parallel`): the file is written to a hidden temporary file in
//! `DIR/checkpoints/`, flushed and fsynced, renamed to `ckpt-<step>.h5` and the directory fsynced, so an
//! interrupted write never leaves a broken newest checkpoint; then all but the newest K are removed.
//! Reading refuses, with one line, a file that is not a granite checkpoint, of another format version, of
//! another model, or whose data do not match their checksums.

use crate::domain::columns::{Column, ColumnInfo, Entity, Scalar, CKPT};
use crate::domain::subdomain::GlobalState;
use crate::error::{Error, Result};
use crate::io::summary::StageSummary;
use crate::model::Model;
use crate::scenario::Scenario;
use hdf5::types::VarLenUnicode;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// Format name stored in every checkpoint.
pub const FORMAT: &str = "granite-checkpoint";
/// Version of the layout; a reader refuses any other.
pub const FORMAT_VERSION: u32 = 9;

/// A checkpoint: where the schedule stands and the whole state.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// granite version that wrote it.
    pub granite_version: String,
    /// Scenario name.
    pub scenario_name: String,
    /// Scenario text (after `--set` overrides).
    pub scenario_text: String,
    /// Fingerprint of the model (counts and reference geometry): a restart must build the same model.
    pub model_fingerprint: u64,
    /// Stage in progress (or the next one, at a stage end).
    pub stage: u64,
    /// Steps taken within that stage.
    pub stage_step: u64,
    /// Heating–cooling cycle counter (0 until cycles exist).
    pub cycle: u64,
    /// Last measured unbalanced-force ratio.
    pub ratio: f64,
    /// Summaries of the stages already finished.
    pub stages_done: Vec<StageSummary>,
    /// The history rows written up to this checkpoint and their digest (attributes `history_rows`,
    /// `history_xxh3`; absent in files written before them): a restart continues `history.csv` only
    /// when it still holds exactly these rows.
    pub history: Option<crate::io::history::HistoryRecord>,
    /// The state.
    pub state: GlobalState,
}

/// One line for a failed write: the operating system's reason when HDF5's error stack carries one
/// (`error message = 'No space left on device'`), else the first line of the stack, which spans many.
pub(crate) fn write_failure(msg: &str) -> String {
    const KEY: &str = "error message = '";
    if let Some(k) = msg.find(KEY) {
        let rest = &msg[k + KEY.len()..];
        if let Some(e) = rest.find('\'') {
            return rest[..e].to_lowercase();
        }
    }
    msg.lines().map(str::trim).find(|l| !l.is_empty()).unwrap_or("write failed").to_string()
}

fn h5(path: &Path, what: &str, e: hdf5::Error) -> Error {
    Error::Runtime(format!("{}: {what}: {e}", path.display()))
}

/// The rows' part of a dataset's checksum: the wrapping sum over rows of the XXH3-64 of each row's
/// lanes (the IEEE-754 bits of its values as f64, u8 widened) seeded with the row's global id. A sum, so
/// processes holding different rows each add theirs and the totals add up (an MPI rank writes only its
/// own rows); seeded, so a row moved to another id, or two rows swapped, changes it.
pub(crate) fn rows_hash(ids: impl Iterator<Item = u64>, lanes: usize, data: &[f64]) -> u64 {
    let mut buf = [0u8; 8 * 16];
    let mut sum = 0u64;
    for (id, row) in ids.zip(data.chunks_exact(lanes.max(1))) {
        for (k, x) in row.iter().enumerate() {
            buf[8 * k..8 * k + 8].copy_from_slice(&x.to_bits().to_le_bytes());
        }
        sum = sum.wrapping_add(xxhash_rust::xxh3::xxh3_64_with_seed(&buf[..8 * row.len()], id));
    }
    sum
}

/// Checksum of one dataset from its rows' sum ([`rows_hash`]), bound to its path and shape: a dataset
/// renamed, moved or reshaped no longer matches its checksum.
fn dataset_hash(at: &str, rows: usize, lanes: usize, rows_sum: u64) -> u64 {
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    h.update(at.as_bytes());
    h.update(&(rows as u64).to_le_bytes());
    h.update(&(lanes as u64).to_le_bytes());
    h.update(&rows_sum.to_le_bytes());
    h.digest()
}

/// Checksum of the root metadata, in a fixed order.
fn meta_hash(ck: &Checkpoint, stages_json: &str) -> u64 {
    let st = &ck.state;
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    for s in [FORMAT, &ck.granite_version, &ck.scenario_name, &ck.scenario_text, stages_json] {
        h.update(&(s.len() as u64).to_le_bytes());
        h.update(s.as_bytes());
    }
    for v in [FORMAT_VERSION as u64, ck.model_fingerprint, st.step, ck.stage, ck.stage_step, ck.cycle] {
        h.update(&v.to_le_bytes());
    }
    for v in [st.time, st.dt, st.dt_th, st.thermal_time, st.flow_time, st.servo.speed, st.servo.peak, ck.ratio] {
        h.update(&v.to_bits().to_le_bytes());
    }
    if let Some(r) = ck.history {
        h.update(&r.rows.to_le_bytes());
        h.update(&r.digest.to_le_bytes());
    }
    h.digest()
}

#[cfg(feature = "mpi")]
mod parallel;
mod read;
mod rows;
#[cfg(feature = "mpi")]
pub use parallel::write_parallel;
pub use read::{
    check_matches, check_model, check_same_scenario, fingerprint, inspect, read, read_part, read_part_into, verify,
    ColumnSink, Part, Want,
};
pub use rows::{RowWriter, CHUNK_ROWS};

/// The checkpointed datasets in file order: entity kind, column index, declaration.
pub fn datasets() -> Vec<(Entity, usize, &'static ColumnInfo)> {
    let empty = GlobalState::default();
    let mut out = Vec::new();
    for (e, set) in Entity::ALL.into_iter().zip(empty.sets()) {
        for (k, info) in set.infos().iter().enumerate() {
            if info.has(CKPT) {
                out.push((e, k, info));
            }
        }
    }
    out
}

/// Writes `lanes` (consecutive rows of the column `info`, `info.lanes` values a row) into rows
/// `first..` of dataset `ds` (named `at` in the file `path`), as f64 or u8 as the column is declared.
fn write_rows(path: &Path, ds: &hdf5::Dataset, at: &str, info: &ColumnInfo, first: usize, lanes: &[f64]) -> Result<()> {
    let l = info.lanes.max(1);
    let n = lanes.len() / l;
    let er = |er: hdf5::Error| h5(path, at, er);
    let shape = |er: ndarray::ShapeError| Error::Runtime(format!("{at}: {er}"));
    match info.scalar {
        Scalar::F64 => {
            let a = ndarray::ArrayView2::from_shape((n, l), lanes).map_err(shape)?;
            ds.write_slice(&a, (first..first + n, ..)).map_err(er)
        }
        Scalar::U8 => {
            let bytes: Vec<u8> = lanes.iter().map(|&x| x as u8).collect();
            let a = ndarray::Array2::from_shape_vec((n, l), bytes).map_err(shape)?;
            ds.write_slice(&a, (first..first + n, ..)).map_err(er)
        }
    }
}

struct Writer<'a> {
    path: &'a Path,
}

impl Writer<'_> {
    /// Writes one declared column as dataset `group/name` ([`Writer::dataset`]) whole.
    fn column(&self, g: &hdf5::Group, group: &str, info: &ColumnInfo, col: &dyn Column) -> Result<()> {
        let at = format!("{group}/{}", info.name);
        let lanes = col.to_lanes();
        let rows = col.len();
        let sum = dataset_hash(&at, rows, info.lanes, rows_hash(0..rows as u64, info.lanes, &lanes));
        let ds = self.dataset(g, group, info, rows, sum)?;
        let e = |e: hdf5::Error| h5(self.path, &at, e);
        match info.scalar {
            Scalar::F64 => ds.write_raw(&lanes).map_err(e),
            Scalar::U8 => ds.write_raw(&lanes.iter().map(|&x| x as u8).collect::<Vec<u8>>()).map_err(e),
        }
    }

    /// Creates dataset `group/name` of a declared column (`rows × lanes`, u8 or f64) with its unit,
    /// its description and its checksum `xxh3` as attributes.
    fn dataset(
        &self,
        g: &hdf5::Group,
        group: &str,
        info: &ColumnInfo,
        rows: usize,
        xxh3: u64,
    ) -> Result<hdf5::Dataset> {
        let at = format!("{group}/{}", info.name);
        let ds = self.new_dataset(g, group, info, rows)?;
        self.checksum(&ds, &at, xxh3)?;
        Ok(ds)
    }

    /// The checksum attribute `xxh3` of dataset `ds` (named `at`).
    fn checksum(&self, ds: &hdf5::Dataset, at: &str, xxh3: u64) -> Result<()> {
        ds.new_attr::<u64>().create("xxh3").and_then(|a| a.write_scalar(&xxh3)).map_err(|e| h5(self.path, at, e))
    }

    /// Dataset `group/name` of a declared column (`rows × lanes`, u8 or f64) with its unit and its
    /// description as attributes, without its checksum.
    fn new_dataset(&self, g: &hdf5::Group, group: &str, info: &ColumnInfo, rows: usize) -> Result<hdf5::Dataset> {
        let name = info.name;
        let at = format!("{group}/{name}");
        let e = |e: hdf5::Error| h5(self.path, &at, e);
        let ds = match info.scalar {
            Scalar::F64 => g.new_dataset::<f64>().shape((rows, info.lanes)).create(name).map_err(e)?,
            Scalar::U8 => g.new_dataset::<u8>().shape((rows, info.lanes)).create(name).map_err(e)?,
        };
        for (k, v) in [("unit", info.unit), ("description", info.doc.trim())] {
            let s = VarLenUnicode::from_str(v)
                .map_err(|er| Error::Runtime(format!("{}: {at}: {er}", self.path.display())))?;
            ds.new_attr::<VarLenUnicode>().shape(()).create(k).and_then(|a| a.write_scalar(&s)).map_err(e)?;
        }
        Ok(ds)
    }
    fn attr_u64(&self, f: &hdf5::File, name: &str, v: u64) -> Result<()> {
        f.new_attr::<u64>().create(name).and_then(|a| a.write_scalar(&v)).map_err(|e| h5(self.path, name, e))
    }
    fn attr_f64(&self, f: &hdf5::File, name: &str, v: f64) -> Result<()> {
        f.new_attr::<f64>().create(name).and_then(|a| a.write_scalar(&v)).map_err(|e| h5(self.path, name, e))
    }
    /// A string of the metadata as the u8 dataset `meta/name` (UTF-8 bytes, shape (len)): not a
    /// variable-length attribute, whose bytes live in HDF5's global heap, where one damaged length makes
    /// the library copy past its buffer and crash the reader (issue 36).
    fn text(&self, g: &hdf5::Group, name: &str, v: &str) -> Result<()> {
        let at = format!("{TEXT_GROUP}/{name}");
        let e = |e: hdf5::Error| h5(self.path, &at, e);
        let ds = g.new_dataset::<u8>().shape([v.len()]).create(name).map_err(e)?;
        ds.write_raw(v.as_bytes()).map_err(e)
    }
}

/// The group of the metadata strings (`Writer::text`).
const TEXT_GROUP: &str = "meta";

/// Writes `ck` into `dir` atomically as `ckpt-<step>.h5` and keeps the newest `keep` checkpoints there.
pub fn write(dir: &Path, ck: &Checkpoint, keep: usize) -> Result<PathBuf> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let name = file_name(ck.state.step);
    // Unique per process: two processes never share a temporary file.
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let _ = std::fs::remove_file(&tmp);
    let written = write_file(&tmp, ck);
    publish(dir, &name, &tmp, written, keep)
}

/// The file name of the checkpoint at `step`.
fn file_name(step: u64) -> String {
    format!("ckpt-{step:012}.h5")
}

/// Makes the temporary file `tmp` that `written` says was written durable and visible as `dir/name`
/// (fsync, rename, fsync of the directory), then keeps the newest `keep` checkpoints in `dir`. On any
/// failure the temporary file is removed and the error names the checkpoint in one line.
fn publish(dir: &Path, name: &str, tmp: &Path, written: Result<()>, keep: usize) -> Result<PathBuf> {
    let final_path = dir.join(name);
    let done = written
        .and_then(|_| std::fs::File::open(tmp).and_then(|f| f.sync_all()).map_err(|e| Error::io(tmp, e)))
        .and_then(|_| std::fs::rename(tmp, &final_path).map_err(|e| Error::io(&final_path, e)));
    if let Err(e) = done {
        let _ = std::fs::remove_file(tmp);
        return Err(Error::Runtime(format!("checkpoint {name}: {}", write_failure(&e.to_string()))));
    }
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    let mut all = list(dir)?;
    while all.len() > keep.max(1) {
        let old = all.remove(0);
        let _ = std::fs::remove_file(old);
    }
    Ok(final_path)
}

/// Removes temporary files that interrupted writes left in `dir` (call only while holding the output
/// directory's lock: then no other run is writing there).
pub fn remove_temporaries(dir: &Path) {
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let n = e.file_name().to_string_lossy().to_string();
            if n.starts_with(".ckpt-") && n.ends_with(".tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// Checkpoint files in `dir`, oldest first.
pub fn list(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = match std::fs::read_dir(dir) {
        Ok(rd) => rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .map(|n| n.starts_with("ckpt-") && n.ends_with(".h5"))
                    .unwrap_or(false)
                    && p.metadata().map(|m| m.is_file()).unwrap_or(false)
            })
            .collect(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
        Err(e) => return Err(Error::io(dir, e)),
    };
    v.sort();
    Ok(v)
}

/// The newest checkpoint in `dir` that reads back whole (skipping damaged ones).
pub fn latest(dir: &Path) -> Result<PathBuf> {
    let all = list(dir)?;
    for p in all.iter().rev() {
        if verify(p).is_ok() {
            return Ok(p.clone());
        }
    }
    Err(Error::Runtime(format!("{}: no valid checkpoint ({} file(s) found)", dir.display(), all.len())))
}

fn write_file(path: &Path, ck: &Checkpoint) -> Result<()> {
    let f = hdf5::File::create(path).map_err(|e| h5(path, "create", e))?;
    let w = Writer { path };
    w.meta(&f, ck)?;
    for set in ck.state.sets() {
        let group = set.entity().group();
        let g = f.create_group(group).map_err(|e| h5(path, group, e))?;
        for (k, info) in set.infos().iter().enumerate() {
            if info.has(CKPT) {
                w.column(&g, group, info, set.column(k))?;
            }
        }
    }
    f.close().map_err(|e| h5(path, "close", e))
}

impl Writer<'_> {
    /// The root attributes: format, versions, scenario, clocks, schedule position and their checksum.
    fn meta(&self, f: &hdf5::File, ck: &Checkpoint) -> Result<()> {
        let (w, path) = (self, self.path);
        let g = f.create_group(TEXT_GROUP).map_err(|e| h5(path, TEXT_GROUP, e))?;
        w.text(&g, "format", FORMAT)?;
        f.new_attr::<u32>()
            .create("format_version")
            .and_then(|a| a.write_scalar(&FORMAT_VERSION))
            .map_err(|e| h5(path, "format_version", e))?;
        w.text(&g, "granite_version", &ck.granite_version)?;
        w.text(&g, "scenario_name", &ck.scenario_name)?;
        w.text(&g, "scenario_text", &ck.scenario_text)?;
        w.attr_u64(f, "model_fingerprint", ck.model_fingerprint)?;
        let st = &ck.state;
        w.attr_u64(f, "step", st.step)?;
        w.attr_f64(f, "time", st.time)?;
        w.attr_f64(f, "dt", st.dt)?;
        w.attr_f64(f, "dt_th", st.dt_th)?;
        w.attr_f64(f, "thermal_time", st.thermal_time)?;
        w.attr_f64(f, "flow_time", st.flow_time)?;
        w.attr_f64(f, "servo_speed", st.servo.speed)?;
        w.attr_f64(f, "servo_peak", st.servo.peak)?;
        w.attr_u64(f, "stage", ck.stage)?;
        w.attr_u64(f, "stage_step", ck.stage_step)?;
        w.attr_u64(f, "cycle", ck.cycle)?;
        w.attr_f64(f, "ratio", ck.ratio)?;
        let stages = serde_json::to_string(&ck.stages_done).map_err(|e| Error::Runtime(e.to_string()))?;
        w.text(&g, "stages_done", &stages)?;
        if let Some(r) = ck.history {
            w.attr_u64(f, "history_rows", r.rows)?;
            w.attr_u64(f, "history_xxh3", r.digest)?;
        }
        w.attr_u64(f, "meta_xxh3", meta_hash(ck, &stages))
    }
}

#[cfg(test)]
mod tests {
    use crate::domain::columns::CKPT;
    use crate::domain::subdomain::{BodyFields, FlowFields, GridpointFields, SubContactFields, ZoneFields};

    #[test]
    fn the_layout_page_names_every_checkpointed_column() {
        let doc = include_str!("../../../docs/checkpoint.md");
        for (group, cols) in [
            ("gridpoints", GridpointFields::COLUMNS),
            ("zones", ZoneFields::COLUMNS),
            ("subcontacts", SubContactFields::COLUMNS),
            ("bodies", BodyFields::COLUMNS),
            ("flownodes", FlowFields::COLUMNS),
        ] {
            for c in cols.iter().filter(|c| c.has(CKPT)) {
                let row = format!("| `/{group}/{}` | (n_", c.name);
                assert!(doc.contains(&row), "docs/checkpoint.md lacks {row}");
                assert!(doc.contains(&format!("{}) |", c.lanes)), "{group}/{}: {} lanes", c.name, c.lanes);
            }
        }
        assert!(doc.contains(&format!("format version {}", super::FORMAT_VERSION)));
    }
}
