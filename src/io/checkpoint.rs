//! HDF5 checkpoints: one self-describing file per checkpoint, written atomically, every field keyed by
//! global id in global order, each dataset with its own checksum. `docs/checkpoint.md` documents the
//! layout for h5py users.
//!
//! Writing: the state is gathered on subdomain 0, written to a hidden temporary file in
//! `DIR/checkpoints/`, flushed and fsynced, renamed to `ckpt-<step>.h5` and the directory fsynced, so an
//! interrupted write never leaves a broken newest checkpoint; then all but the newest K are removed.
//! Reading refuses, with one line, a file that is not a granite checkpoint, of another format version, of
//! another model, or whose data do not match their checksums.

use crate::domain::subdomain::GlobalState;
use crate::error::{Error, Result};
use crate::io::summary::StageSummary;
use crate::laws::joint::JointState;
use crate::model::geometry::Vec3;
use crate::model::Model;
use hdf5::types::VarLenUnicode;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// Format name stored in every checkpoint.
pub const FORMAT: &str = "granite-checkpoint";
/// Version of the layout; a reader refuses any other.
pub const FORMAT_VERSION: u32 = 2;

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
    /// The state.
    pub state: GlobalState,
}

fn h5(path: &Path, what: &str, e: hdf5::Error) -> Error {
    Error::Runtime(format!("{}: {what}: {e}", path.display()))
}

fn hash_f64(v: &[f64]) -> u64 {
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    for x in v {
        h.update(&x.to_le_bytes());
    }
    h.digest()
}

fn hash_u8(v: &[u8]) -> u64 {
    xxhash_rust::xxh3::xxh3_64(v)
}

fn flat3(v: &[Vec3]) -> Vec<f64> {
    v.iter().flat_map(|x| [x.x, x.y, x.z]).collect()
}

fn unflat3(v: &[f64]) -> Vec<Vec3> {
    v.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect()
}

struct Writer<'a> {
    path: &'a Path,
}

impl Writer<'_> {
    fn f64s(&self, g: &hdf5::Group, name: &str, data: &[f64], cols: usize) -> Result<()> {
        let rows = data.len() / cols.max(1);
        let ds = g.new_dataset::<f64>().shape((rows, cols)).create(name).map_err(|e| h5(self.path, name, e))?;
        ds.write_raw(data).map_err(|e| h5(self.path, name, e))?;
        ds.new_attr::<u64>()
            .create("xxh3")
            .and_then(|a| a.write_scalar(&hash_f64(data)))
            .map_err(|e| h5(self.path, name, e))
    }
    fn u8s(&self, g: &hdf5::Group, name: &str, data: &[u8], cols: usize) -> Result<()> {
        let rows = data.len() / cols.max(1);
        let ds = g.new_dataset::<u8>().shape((rows, cols)).create(name).map_err(|e| h5(self.path, name, e))?;
        ds.write_raw(data).map_err(|e| h5(self.path, name, e))?;
        ds.new_attr::<u64>()
            .create("xxh3")
            .and_then(|a| a.write_scalar(&hash_u8(data)))
            .map_err(|e| h5(self.path, name, e))
    }
    fn attr_u64(&self, f: &hdf5::File, name: &str, v: u64) -> Result<()> {
        f.new_attr::<u64>().create(name).and_then(|a| a.write_scalar(&v)).map_err(|e| h5(self.path, name, e))
    }
    fn attr_f64(&self, f: &hdf5::File, name: &str, v: f64) -> Result<()> {
        f.new_attr::<f64>().create(name).and_then(|a| a.write_scalar(&v)).map_err(|e| h5(self.path, name, e))
    }
    fn attr_str(&self, f: &hdf5::File, name: &str, v: &str) -> Result<()> {
        let s =
            VarLenUnicode::from_str(v).map_err(|e| Error::Runtime(format!("{}: {name}: {e}", self.path.display())))?;
        f.new_attr::<VarLenUnicode>()
            .shape(())
            .create(name)
            .and_then(|a| a.write_scalar(&s))
            .map_err(|e| h5(self.path, name, e))
    }
}

/// Writes `ck` into `dir` atomically as `ckpt-<step>.h5` and keeps the newest `keep` checkpoints there.
pub fn write(dir: &Path, ck: &Checkpoint, keep: usize) -> Result<PathBuf> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let name = format!("ckpt-{:012}.h5", ck.state.step);
    let final_path = dir.join(&name);
    let tmp = dir.join(format!(".{name}.tmp"));
    let _ = std::fs::remove_file(&tmp);
    write_file(&tmp, ck)?;
    std::fs::File::open(&tmp).and_then(|f| f.sync_all()).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, &final_path).map_err(|e| Error::io(&final_path, e))?;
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
        if read(p).is_ok() {
            return Ok(p.clone());
        }
    }
    Err(Error::Runtime(format!("{}: no valid checkpoint ({} file(s) found)", dir.display(), all.len())))
}

fn write_file(path: &Path, ck: &Checkpoint) -> Result<()> {
    let f = hdf5::File::create(path).map_err(|e| h5(path, "create", e))?;
    let w = Writer { path };
    w.attr_str(&f, "format", FORMAT)?;
    f.new_attr::<u32>()
        .create("format_version")
        .and_then(|a| a.write_scalar(&FORMAT_VERSION))
        .map_err(|e| h5(path, "format_version", e))?;
    w.attr_str(&f, "granite_version", &ck.granite_version)?;
    w.attr_str(&f, "scenario_name", &ck.scenario_name)?;
    w.attr_str(&f, "scenario_text", &ck.scenario_text)?;
    w.attr_u64(&f, "model_fingerprint", ck.model_fingerprint)?;
    let st = &ck.state;
    w.attr_u64(&f, "step", st.step)?;
    w.attr_f64(&f, "time", st.time)?;
    w.attr_f64(&f, "dt", st.dt)?;
    w.attr_u64(&f, "stage", ck.stage)?;
    w.attr_u64(&f, "stage_step", ck.stage_step)?;
    w.attr_u64(&f, "cycle", ck.cycle)?;
    w.attr_f64(&f, "ratio", ck.ratio)?;
    let stages = serde_json::to_string(&ck.stages_done).map_err(|e| Error::Runtime(e.to_string()))?;
    w.attr_str(&f, "stages_done", &stages)?;
    let g = f.create_group("gridpoints").map_err(|e| h5(path, "gridpoints", e))?;
    w.f64s(&g, "x", &flat3(&st.gp_x), 3)?;
    w.f64s(&g, "v", &flat3(&st.gp_v), 3)?;
    w.f64s(&g, "mass", &st.gp_mass, 1)?;
    w.u8s(&g, "fix", &st.gp_fix, 1)?;
    w.f64s(&g, "vfix", &flat3(&st.gp_vfix), 3)?;
    w.f64s(&g, "load", &flat3(&st.gp_load), 3)?;
    w.f64s(&g, "temperature", &st.gp_temp, 1)?;
    w.f64s(&g, "capacity", &st.gp_capacity, 1)?;
    w.attr_f64(&f, "thermal_time", st.thermal_time)?;
    let z = f.create_group("zones").map_err(|e| h5(path, "zones", e))?;
    w.f64s(&z, "stress", &st.zone_stress.iter().flatten().copied().collect::<Vec<_>>(), 6)?;
    w.f64s(&z, "t_ref", &st.zone_tref, 1)?;
    let s = f.create_group("subcontacts").map_err(|e| h5(path, "subcontacts", e))?;
    let real: Vec<f64> = st
        .sc_state
        .iter()
        .flat_map(|j| [j.u_n, j.s[0], j.s[1], j.sigma_n, j.tau[0], j.tau[1], j.delta_m, j.u_dil])
        .collect();
    let flags: Vec<u8> = st.sc_state.iter().flat_map(|j| [j.broken as u8, j.now, j.past]).collect();
    w.f64s(&s, "state", &real, 8)?;
    w.u8s(&s, "flags", &flags, 3)?;
    let b = f.create_group("bodies").map_err(|e| h5(path, "bodies", e))?;
    w.f64s(&b, "x", &flat3(&st.body_x), 3)?;
    w.f64s(&b, "v", &flat3(&st.body_v), 3)?;
    w.f64s(&b, "w", &flat3(&st.body_w), 3)?;
    w.f64s(&b, "rot", &flat3(&st.body_rot), 3)?;
    w.f64s(&b, "mass", &st.body_mass, 1)?;
    w.f64s(
        &b,
        "inv_inertia",
        &st.body_inv_inertia.iter().flat_map(|m| m.iter().copied().collect::<Vec<_>>()).collect::<Vec<_>>(),
        9,
    )?;
    w.u8s(&b, "fix", &st.body_fix, 1)?;
    w.f64s(&b, "vfix", &flat3(&st.body_vfix), 3)?;
    f.close().map_err(|e| h5(path, "close", e))
}

struct Reader<'a> {
    path: &'a Path,
    f: hdf5::File,
}

impl Reader<'_> {
    fn bad(&self, what: impl std::fmt::Display) -> Error {
        Error::Runtime(format!("{}: not a valid granite checkpoint: {what}", self.path.display()))
    }
    fn attr_u64(&self, n: &str) -> Result<u64> {
        self.f.attr(n).and_then(|a| a.read_scalar::<u64>()).map_err(|e| self.bad(format!("{n}: {e}")))
    }
    fn attr_f64(&self, n: &str) -> Result<f64> {
        self.f.attr(n).and_then(|a| a.read_scalar::<f64>()).map_err(|e| self.bad(format!("{n}: {e}")))
    }
    fn attr_str(&self, n: &str) -> Result<String> {
        self.f
            .attr(n)
            .and_then(|a| a.read_scalar::<VarLenUnicode>())
            .map(|s| s.as_str().to_string())
            .map_err(|e| self.bad(format!("{n}: {e}")))
    }
    /// Reads dataset `group/name` of `rows × cols` values and verifies its checksum.
    fn read<T: hdf5::H5Type>(
        &self,
        group: &str,
        name: &str,
        rows: usize,
        cols: usize,
        hash: fn(&[T]) -> u64,
    ) -> Result<Vec<T>> {
        let at = format!("{group}/{name}");
        let ds = self.f.dataset(&at).map_err(|e| self.bad(format!("{at}: {e}")))?;
        let v: Vec<T> = ds.read_raw().map_err(|e| self.bad(format!("{at}: {e}")))?;
        if v.len() != rows * cols {
            return Err(self.bad(format!("{at} has {} values, the model needs {}", v.len(), rows * cols)));
        }
        let sum: u64 =
            ds.attr("xxh3").and_then(|a| a.read_scalar()).map_err(|e| self.bad(format!("{at} checksum: {e}")))?;
        if sum != hash(&v) {
            return Err(self.bad(format!("{at}: checksum mismatch (damaged data)")));
        }
        Ok(v)
    }
    fn f64s(&self, group: &str, name: &str, rows: usize, cols: usize) -> Result<Vec<f64>> {
        self.read(group, name, rows, cols, hash_f64)
    }
    fn u8s(&self, group: &str, name: &str, rows: usize, cols: usize) -> Result<Vec<u8>> {
        self.read(group, name, rows, cols, hash_u8)
    }
}

/// Counts stored in a checkpoint, read from its dataset shapes.
fn shape_rows(f: &hdf5::File, name: &str) -> usize {
    f.dataset(name).map(|d| d.shape().first().copied().unwrap_or(0)).unwrap_or(0)
}

/// Reads and verifies a checkpoint (format, version, every checksum).
pub fn read(path: &Path) -> Result<Checkpoint> {
    if !path.exists() {
        return Err(Error::Runtime(format!("{}: no such checkpoint file", path.display())));
    }
    let f = hdf5::File::open(path).map_err(|_| {
        Error::Runtime(format!(
            "{}: not a valid granite checkpoint: not a readable HDF5 file (truncated or damaged)",
            path.display()
        ))
    })?;
    let r = Reader { path, f };
    let format = r.attr_str("format")?;
    if format != FORMAT {
        return Err(r.bad(format!("format is '{format}'")));
    }
    let version: u32 =
        r.f.attr("format_version").and_then(|a| a.read_scalar()).map_err(|e| r.bad(format!("format_version: {e}")))?;
    if version != FORMAT_VERSION {
        return Err(Error::Runtime(format!(
            "{}: checkpoint format version {version}, this granite reads version {FORMAT_VERSION}",
            path.display()
        )));
    }
    let ng = shape_rows(&r.f, "gridpoints/x");
    let nz = shape_rows(&r.f, "zones/stress");
    let ns = shape_rows(&r.f, "subcontacts/state");
    let nb = shape_rows(&r.f, "bodies/x");
    let gp_x = unflat3(&r.f64s("gridpoints", "x", ng, 3)?);
    let gp_v = unflat3(&r.f64s("gridpoints", "v", ng, 3)?);
    let gp_mass = r.f64s("gridpoints", "mass", ng, 1)?;
    let gp_fix = r.u8s("gridpoints", "fix", ng, 1)?;
    let gp_vfix = unflat3(&r.f64s("gridpoints", "vfix", ng, 3)?);
    let gp_load = unflat3(&r.f64s("gridpoints", "load", ng, 3)?);
    let stress = r.f64s("zones", "stress", nz, 6)?;
    let zone_stress = stress.chunks_exact(6).map(|c| [c[0], c[1], c[2], c[3], c[4], c[5]]).collect();
    let real = r.f64s("subcontacts", "state", ns, 8)?;
    let flags = r.u8s("subcontacts", "flags", ns, 3)?;
    let sc_state = real
        .chunks_exact(8)
        .zip(flags.chunks_exact(3))
        .map(|(a, fl)| JointState {
            u_n: a[0],
            s: [a[1], a[2]],
            sigma_n: a[3],
            tau: [a[4], a[5]],
            delta_m: a[6],
            u_dil: a[7],
            broken: fl[0] != 0,
            now: fl[1],
            past: fl[2],
        })
        .collect();
    let inv = r.f64s("bodies", "inv_inertia", nb, 9)?;
    let state = GlobalState {
        step: r.attr_u64("step")?,
        time: r.attr_f64("time")?,
        dt: r.attr_f64("dt")?,
        gp_x,
        gp_v,
        gp_mass,
        gp_fix,
        gp_vfix,
        gp_load,
        zone_stress,
        gp_temp: r.f64s("gridpoints", "temperature", ng, 1)?,
        gp_capacity: r.f64s("gridpoints", "capacity", ng, 1)?,
        zone_tref: r.f64s("zones", "t_ref", nz, 1)?,
        thermal_time: r.attr_f64("thermal_time")?,
        sc_state,
        body_x: unflat3(&r.f64s("bodies", "x", nb, 3)?),
        body_v: unflat3(&r.f64s("bodies", "v", nb, 3)?),
        body_w: unflat3(&r.f64s("bodies", "w", nb, 3)?),
        body_rot: unflat3(&r.f64s("bodies", "rot", nb, 3)?),
        body_mass: r.f64s("bodies", "mass", nb, 1)?,
        body_inv_inertia: inv.chunks_exact(9).map(nalgebra::Matrix3::from_column_slice).collect(),
        body_fix: r.u8s("bodies", "fix", nb, 1)?,
        body_vfix: unflat3(&r.f64s("bodies", "vfix", nb, 3)?),
    };
    let stages_done: Vec<StageSummary> =
        serde_json::from_str(&r.attr_str("stages_done")?).map_err(|e| r.bad(format!("stages_done: {e}")))?;
    Ok(Checkpoint {
        granite_version: r.attr_str("granite_version")?,
        scenario_name: r.attr_str("scenario_name")?,
        scenario_text: r.attr_str("scenario_text")?,
        model_fingerprint: r.attr_u64("model_fingerprint")?,
        stage: r.attr_u64("stage")?,
        stage_step: r.attr_u64("stage_step")?,
        cycle: r.attr_u64("cycle")?,
        ratio: r.attr_f64("ratio")?,
        stages_done,
        state,
    })
}

/// Fingerprint of a model: counts and reference geometry, hashed.
pub fn fingerprint(m: &Model) -> u64 {
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    for n in [
        m.gridpoints.pos.len(),
        m.zones.nodes.len(),
        m.subcontacts.node.len(),
        m.bodies.block.len(),
        m.blocks.poly.len(),
    ] {
        h.update(&(n as u64).to_le_bytes());
    }
    for p in &m.gridpoints.pos {
        for c in p.iter() {
            h.update(&c.to_le_bytes());
        }
    }
    for (k, n) in m.subcontacts.node.iter().enumerate() {
        h.update(&n.to_le_bytes());
        for t in m.subcontacts.target[k] {
            h.update(&t.to_le_bytes());
        }
    }
    h.digest()
}

/// Refuses a checkpoint that does not belong to this scenario's model.
pub fn check_matches(path: &Path, ck: &Checkpoint, scenario_name: &str, model: &Model) -> Result<()> {
    if ck.scenario_name != scenario_name {
        return Err(Error::Runtime(format!(
            "{}: checkpoint of scenario '{}', not of '{scenario_name}'",
            path.display(),
            ck.scenario_name
        )));
    }
    if ck.model_fingerprint != fingerprint(model)
        || ck.state.gp_x.len() != model.gridpoints.pos.len()
        || ck.state.sc_state.len() != model.subcontacts.node.len()
    {
        return Err(Error::Runtime(format!(
            "{}: checkpoint of a different model of scenario '{scenario_name}' (geometry, zoning or contacts changed)",
            path.display()
        )));
    }
    Ok(())
}

/// A human-readable description: metadata and dataset sizes.
pub fn inspect(path: &Path) -> Result<String> {
    let ck = read(path)?;
    let f = hdf5::File::open(path).map_err(|e| h5(path, "open", e))?;
    let bytes = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
    let mut out = String::new();
    use std::fmt::Write as _;
    let _ = writeln!(
        out,
        "{}: {FORMAT} version {FORMAT_VERSION}, written by granite {}",
        path.display(),
        ck.granite_version
    );
    let _ = writeln!(out, "  scenario '{}', model fingerprint {:016x}", ck.scenario_name, ck.model_fingerprint);
    let _ = writeln!(
        out,
        "  step {}, time {} s, dt {} s; stage {} at step {} of it; cycle {}; last ratio {:e}",
        ck.state.step, ck.state.time, ck.state.dt, ck.stage, ck.stage_step, ck.cycle, ck.ratio
    );
    let _ = writeln!(
        out,
        "  finished stages: {}",
        ck.stages_done
            .iter()
            .map(|s| format!("{} ({} steps, {})", s.name, s.steps, s.ended_by))
            .collect::<Vec<_>>()
            .join(", ")
    );
    for g in ["gridpoints", "zones", "subcontacts", "bodies"] {
        if let Ok(grp) = f.group(g) {
            for n in grp.member_names().unwrap_or_default() {
                if let Ok(d) = grp.dataset(&n) {
                    let _ = writeln!(
                        out,
                        "  /{g}/{n}: {:?} {}",
                        d.shape(),
                        if d.dtype().map(|t| t.size()).unwrap_or(8) == 1 { "u8" } else { "f64" }
                    );
                }
            }
        }
    }
    let _ = writeln!(out, "  {} bytes, all checksums verified", bytes);
    Ok(out)
}
