//! `history.csv`: a header row, then one row per recorded step: `step,time,stage,<columns>`.
//! Numbers are written in Rust's shortest round-trip form, so a row read back gives the same bits.
//! [`Recorder`] measures the quantities of the columns on the subdomains.

use crate::domain::{ExactSum, Reduction, Subdomain, Transport, REDUCE_SLOTS};
use crate::error::{Error, Result};
use crate::laws::joint::{flags, JointState};
use crate::model::Model;
use crate::physics::loads::LocalGroups;
use crate::physics::Unbalance;
use crate::scenario::{Quantity, Scenario};
use std::io::Write;
use std::path::{Path, PathBuf};

/// A CSV history file being written.
pub struct HistoryWriter {
    /// After [`HistoryWriter::resume`]: `Some(step)` when there was no earlier history to continue (no
    /// file, or other columns), so the file starts at that step.
    pub started_at: Option<u64>,
    path: PathBuf,
    out: std::fs::File,
    /// Whole rows not yet written to the file.
    pending: String,
    line: String,
    /// When `pending` last went to the file.
    flushed: std::time::Instant,
    /// Data rows in the file so far (kept and new).
    rows: u64,
    /// The xxh3-64 of every byte of the file so far (header and rows), updated as rows are added.
    digest: xxhash_rust::xxh3::Xxh3,
}

/// What a checkpoint records of the history written up to it ([`HistoryWriter::record`]): the data
/// rows and the xxh3-64 digest of the file's bytes through the last of them. A restart keeps the old
/// file only when the rows it keeps have exactly this count and digest.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct HistoryRecord {
    /// Data rows (the header not counted).
    pub rows: u64,
    /// xxh3-64 of the header and those rows, as written.
    pub digest: u64,
}

/// Rows go to the file once this long has passed since the last write (or [`FLUSH_BYTES`] are pending),
/// so that a run that is killed, or read while it runs (`--quiet`, output redirected, a sweep), leaves
/// its rows up to about a second before, at one write per second at most. Only whole rows are written,
/// so the file ends with a whole row unless the process dies inside that write.
const FLUSH_EVERY: std::time::Duration = std::time::Duration::from_secs(1);
/// Pending bytes that are written whatever the time.
const FLUSH_BYTES: usize = 1 << 16;

impl HistoryWriter {
    /// Creates the file and writes the header.
    pub fn create(path: &Path, columns: &[String]) -> Result<Self> {
        let f = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
        let mut w = Self {
            started_at: None,
            path: path.to_path_buf(),
            out: f,
            pending: String::with_capacity(2 * FLUSH_BYTES),
            line: String::with_capacity(256),
            flushed: std::time::Instant::now(),
            rows: 0,
            digest: xxhash_rust::xxh3::Xxh3::new(),
        };
        let mut header = String::from("step,time,stage");
        for c in columns {
            header.push(',');
            header.push_str(c);
        }
        header.push('\n');
        w.push(&header, false);
        Ok(w)
    }

    /// Continues a history after a restart from step `upto`: the rows of an existing file up to that
    /// step are kept (later ones were written after the checkpoint by the interrupted run), then new rows
    /// follow. Without an existing file (or with other columns) a new one is started. With `expect` (the
    /// checkpoint's [`HistoryRecord`]), the kept rows must be exactly the ones the checkpoint saw: a file
    /// cut, shortened or edited before the checkpoint's step is not continued — it is moved aside to
    /// `history.csv.damaged` (nothing is deleted) and a new file starts at `upto`; `damaged` then says so.
    pub fn resume(path: &Path, columns: &[String], upto: u64, expect: Option<HistoryRecord>) -> Result<Resumed> {
        let old = if path.exists() { Some(crate::io::read_regular_text(path)?) } else { None };
        let mut w = Self::create(path, columns)?;
        w.started_at = Some(upto);
        let mut damaged = None;
        if let Some(old) = old {
            let mut lines = old.lines();
            let header = lines.next().unwrap_or("");
            let expect_header = std::iter::once("step,time,stage".to_string())
                .chain(columns.iter().cloned())
                .collect::<Vec<_>>()
                .join(",");
            if header == expect_header {
                // A last line without its newline is a row cut by the death of the run that wrote it.
                let whole = if old.ends_with('\n') { usize::MAX } else { old.lines().count().saturating_sub(2) };
                let mut kept = Vec::new();
                for l in lines.take(whole) {
                    let step: Option<u64> = l.split(',').next().and_then(|s| s.parse().ok());
                    match step {
                        Some(s) if s <= upto => kept.push(l),
                        _ => break,
                    }
                }
                let mut probe = xxhash_rust::xxh3::Xxh3::new();
                probe.update(header.as_bytes());
                probe.update(b"\n");
                for l in &kept {
                    probe.update(l.as_bytes());
                    probe.update(b"\n");
                }
                let found = HistoryRecord { rows: kept.len() as u64, digest: probe.digest() };
                match expect {
                    Some(e) if e != found => {
                        damaged = Some(format!(
                            "holds {} row(s) up to step {upto} where the checkpoint saw {}{}",
                            found.rows,
                            e.rows,
                            if found.rows == e.rows { " with other contents" } else { "" }
                        ));
                    }
                    _ => {
                        w.started_at = None;
                        for l in kept {
                            w.push(l, true);
                            w.pending.push('\n');
                            w.digest.update(b"\n");
                            if w.pending.len() >= FLUSH_BYTES {
                                w.flush()?;
                            }
                        }
                    }
                }
            }
            if damaged.is_some() {
                let aside = path.with_extension("csv.damaged");
                std::fs::write(&aside, &old).map_err(|e| Error::io(&aside, e))?;
            }
        }
        Ok(Resumed { writer: w, damaged })
    }

    /// Appends `text` to what is pending and to the digest (`row`: it is a data row).
    fn push(&mut self, text: &str, row: bool) {
        self.pending.push_str(text);
        self.digest.update(text.as_bytes());
        if row {
            self.rows += 1;
        }
    }

    /// The rows written so far and their digest, for a checkpoint.
    pub fn record(&self) -> HistoryRecord {
        HistoryRecord { rows: self.rows, digest: self.digest.digest() }
    }

    /// Writes one row.
    pub fn row(&mut self, step: u64, time: f64, stage: &str, values: &[f64]) -> Result<()> {
        use std::fmt::Write as _;
        self.line.clear();
        let _ = write!(self.line, "{step},{time},{stage}");
        for v in values {
            let _ = write!(self.line, ",{v}");
        }
        self.line.push('\n');
        self.pending.push_str(&self.line);
        self.digest.update(self.line.as_bytes());
        self.rows += 1;
        if self.pending.len() >= FLUSH_BYTES || self.flushed.elapsed() >= FLUSH_EVERY {
            self.flush()?;
        }
        Ok(())
    }

    /// Flushes to disk.
    pub fn flush(&mut self) -> Result<()> {
        self.flushed = std::time::Instant::now();
        let r = self.out.write_all(self.pending.as_bytes()).and_then(|_| self.out.flush());
        self.pending.clear();
        r.map_err(|e| Error::io(&self.path, e))
    }
}

impl Drop for HistoryWriter {
    /// Writes what is pending (a run that ends by an error keeps its rows; errors here have nowhere to
    /// go, and the normal end flushes first).
    fn drop(&mut self) {
        let _ = self.flush();
    }
}

/// [`HistoryWriter::resume`]'s result: the writer, and why the old file was not continued when it was
/// damaged (moved to `history.csv.damaged`).
pub struct Resumed {
    /// The writer (continuing the old rows, or a new file).
    pub writer: HistoryWriter,
    /// Set when the old file did not hold the checkpoint's rows.
    pub damaged: Option<String>,
}

/// Rows of a history file: the numbers (NaN in the `stage` column) and the stage name.
pub type Rows = Vec<(Vec<f64>, String)>;

/// Reads a history file back: header and rows.
pub fn read(path: &Path) -> Result<(Vec<String>, Rows)> {
    let text = crate::io::read_regular_text(path)?;
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap_or("").split(',').map(String::from).collect();
    let mut rows = Vec::new();
    for (n, l) in lines.enumerate() {
        let fields = l.split(',').count();
        if fields != header.len() {
            return Err(Error::Runtime(format!(
                "{}:{}: {fields} fields where the header has {} (a row cut or damaged)",
                path.display(),
                n + 2,
                header.len()
            )));
        }
        let mut vals = Vec::new();
        let mut stage = String::new();
        for (i, f) in l.split(',').enumerate() {
            if i == 2 {
                stage = f.to_string();
                vals.push(f64::NAN);
                continue;
            }
            vals.push(
                f.parse()
                    .map_err(|_| Error::Runtime(format!("{}:{}: '{f}' is not a number", path.display(), n + 2)))?,
            );
        }
        rows.push((vals, stage));
    }
    Ok((header, rows))
}

/// The global gridpoint nearest to `p` in the reference configuration (the lowest id among equals):
/// the one the build found for a history point of the scenario (`Model::probe`), else searched a block
/// at a time.
pub fn nearest_gridpoint(model: &Model, p: [f64; 3]) -> u32 {
    model.probe(p).unwrap_or_else(|| model.nearest(p))
}

/// The flow node nearest to `p` in the reference configuration (the lowest id among equals), if any.
pub fn nearest_flow_node(model: &Model, p: [f64; 3]) -> Option<u32> {
    let p = crate::model::geometry::Vec3::new(p[0], p[1], p[2]);
    let mut best: Option<(f64, u32)> = None;
    for (n, x) in model.flow.pos.iter().enumerate() {
        let d = (x - p).norm_squared();
        if best.is_none_or(|b| d < b.0) {
            best = Some((d, n as u32));
        }
    }
    best.map(|b| b.1)
}

/// One history column resolved against the model once: what it reads and where.
#[derive(Clone, Debug)]
struct Column {
    quantity: Quantity,
    /// `scale` of the history entry (1: the value as measured).
    scale: f64,
    /// Owned zones of a `zone_stress` box; the stress component (0–5, 6 mean, 7 von Mises).
    zones: Vec<u32>,
    stress: usize,
    /// Local index of a point quantity's gridpoint, when owned here.
    probe: Option<usize>,
    /// Joint definition, for joint quantities (`None`: all joints, for counts).
    joint: Option<u32>,
    /// Group, for displacement and temperature.
    group: Option<usize>,
    /// Displacement component.
    component: usize,
    /// Failure bit, for counts.
    bit: u32,
    /// Reference point of a fracture length, and the axis it is measured along (straight if none).
    origin: crate::model::geometry::Vec3,
    axis: Option<usize>,
}

/// The history columns of a run and their scratch: measures the local parts on one subdomain, reduces
/// them exactly across subdomains together with the unbalance, and yields the values of one row. After
/// the first row it allocates nothing.
pub struct Recorder {
    columns: Vec<Column>,
    parts: Vec<(ExactSum, ExactSum)>,
    /// Local maxima, for the columns that are maxima (fracture length).
    peaks: Vec<f64>,
    reduced: Vec<(f64, f64)>,
    /// The values of the last measured row, in column order.
    pub values: Vec<f64>,
}

impl Recorder {
    /// The last measured value of the first `fracture_length` column, if there is one.
    pub fn fracture_length(&self) -> Option<f64> {
        let k = self.columns.iter().position(|c| c.quantity == Quantity::FractureLength)?;
        self.values.get(k).copied()
    }

    /// The columns of `scenario.history`, resolved against `model` and the entities `sub` owns.
    pub fn new(scenario: &Scenario, model: &Model, sub: &Subdomain) -> Self {
        let columns: Vec<Column> = scenario
            .history
            .iter()
            .map(|h| Column {
                quantity: h.quantity,
                scale: h.scale.unwrap_or(1.0),
                zones: h
                    .cuboid
                    .map(|b| {
                        let c = sub.zone_centroids(model, 0..sub.zones.n_owned, &mut None);
                        (0..sub.zones.n_owned).filter(|&l| crate::model::in_box(&c[l], &b)).map(|l| l as u32).collect()
                    })
                    .unwrap_or_default(),
                stress: ["xx", "yy", "zz", "xy", "yz", "zx", "mean", "von_mises", "max_principal", "min_principal"]
                    .iter()
                    .position(|c| Some(*c) == h.component.as_deref())
                    .unwrap_or(0),
                probe: match h.quantity {
                    Quantity::FluidPressure | Quantity::FluidAperture | Quantity::FluidTemperature => h
                        .point
                        .and_then(|p| nearest_flow_node(model, p))
                        .and_then(|n| sub.flow.local(n).filter(|&l| l < sub.flow.n_owned)),
                    _ => h
                        .point
                        .map(|p| nearest_gridpoint(model, p))
                        .and_then(|g| sub.local_gridpoint(g).filter(|&l| l < sub.gp.n_owned)),
                },
                joint: h.joint.as_deref().and_then(|j| model.joint(j)).map(|j| j as u32),
                group: h.group.as_deref().and_then(|g| model.group(g)),
                component: crate::scenario::axis(h.component.as_deref()).unwrap_or(2),
                bit: flags::NAMES.iter().position(|n| Some(*n) == h.flag.as_deref()).unwrap_or(0) as u32,
                origin: h.point.map(|p| crate::model::geometry::Vec3::new(p[0], p[1], p[2])).unwrap_or_default(),
                axis: crate::scenario::axis(h.component.as_deref()),
            })
            .collect();
        let n = columns.len();
        Self {
            columns,
            parts: Vec::with_capacity(n),
            peaks: Vec::with_capacity(n),
            reduced: Vec::with_capacity(n),
            values: Vec::with_capacity(n),
        }
    }

    /// This subdomain's parts `(numerator, denominator)` of every column; the value is num/den.
    fn local(&mut self, model: &Model, sub: &Subdomain, groups: &LocalGroups, cycle: u64) {
        self.parts.clear();
        self.peaks.clear();
        let sc = &sub.sc;
        for col in self.columns.iter() {
            let (mut num, mut den) = (ExactSum::default(), ExactSum::default());
            let mut peak: f64 = 0.0;
            let joint_area = |num: &mut ExactSum, den: &mut ExactSum, f: &dyn Fn(&JointState) -> f64| {
                for k in 0..sc.n_owned {
                    if Some(sc.joint[k]) == col.joint {
                        num.add(sc.area[k] * f(&sc.state[k]));
                        den.add(sc.area[k]);
                    }
                }
            };
            let group_gp = |g: Option<usize>| g.map(|g| groups.gp[g].as_slice()).unwrap_or(&[]);
            match col.quantity {
                Quantity::JointOpening => joint_area(&mut num, &mut den, &|s| s.u_n),
                Quantity::JointStress => joint_area(&mut num, &mut den, &|s| s.sigma_n),
                Quantity::JointShear => joint_area(&mut num, &mut den, &|s| (s.s[0] * s.s[0] + s.s[1] * s.s[1]).sqrt()),
                Quantity::JointShearStress => {
                    joint_area(&mut num, &mut den, &|s| (s.tau[0] * s.tau[0] + s.tau[1] * s.tau[1]).sqrt())
                }
                Quantity::Displacement => {
                    for &l in group_gp(col.group) {
                        let l = l as usize;
                        if l < sub.gp.n_owned {
                            let c = col.component;
                            num.add(sub.gp.x[l][c] - model.position(sub.gp.global[l])[c]);
                            den.add(1.0);
                        }
                    }
                }
                Quantity::Temperature => {
                    for &l in group_gp(col.group) {
                        let l = l as usize;
                        if l < sub.gp.n_owned && sub.gp.body[l] == crate::model::NONE {
                            num.add(sub.gp.temp[l]);
                            den.add(1.0);
                        }
                    }
                }
                Quantity::ZoneStress => {
                    for &l in &col.zones {
                        let (st, v) = (&sub.zones.stress[l as usize], sub.zones.volume[l as usize]);
                        let x = match col.stress {
                            k @ 0..=5 => st[k],
                            6 => (st[0] + st[1] + st[2]) / 3.0,
                            8 | 9 => {
                                let m = nalgebra::Matrix3::new(
                                    st[0], st[3], st[5], st[3], st[1], st[4], st[5], st[4], st[2],
                                );
                                let e = m.symmetric_eigenvalues();
                                if col.stress == 8 {
                                    e.max()
                                } else {
                                    e.min()
                                }
                            }
                            _ => (0.5 * ((st[0] - st[1]).powi(2) + (st[1] - st[2]).powi(2) + (st[2] - st[0]).powi(2))
                                + 3.0 * (st[3] * st[3] + st[4] * st[4] + st[5] * st[5]))
                                .sqrt(),
                        };
                        num.add(v * x);
                        den.add(v);
                    }
                }
                Quantity::Reaction => {
                    if let Some(g) = col.group {
                        crate::physics::loads::group_reaction(sub, groups, g, col.component, &mut num);
                    }
                    den.add(1.0);
                }
                Quantity::PointDisplacement | Quantity::PointVelocity | Quantity::PointTemperature => {
                    if let Some(l) = col.probe {
                        let gp = &sub.gp;
                        num.add(match col.quantity {
                            Quantity::PointDisplacement => {
                                gp.x[l][col.component] - model.position(gp.global[l])[col.component]
                            }
                            Quantity::PointVelocity => gp.v[l][col.component],
                            _ => gp.temp[l],
                        });
                        den.add(1.0);
                    }
                }
                Quantity::BlockDisplacement | Quantity::BlockRotation => {
                    let c = col.component;
                    for &b in col.group.map(|g| groups.bodies[g].as_slice()).unwrap_or(&[]) {
                        let b = b as usize;
                        num.add(match col.quantity {
                            Quantity::BlockDisplacement => {
                                sub.bodies.x[b][c] - model.bodies.centroid[sub.bodies.global[b] as usize][c]
                            }
                            _ => sub.bodies.rot[b][c],
                        });
                        den.add(1.0);
                    }
                }
                Quantity::FluidPressure | Quantity::FluidAperture | Quantity::FluidTemperature => {
                    if let Some(l) = col.probe {
                        num.add(match col.quantity {
                            Quantity::FluidPressure => sub.flow.p[l],
                            Quantity::FluidAperture => sub.flow.b[l],
                            _ => sub.flow.tf[l],
                        });
                        den.add(1.0);
                    }
                }
                Quantity::FluidInjected | Quantity::FluidOutflow | Quantity::FluidStored | Quantity::WetNodes => {
                    let fl = &sub.flow;
                    let mut add = |l: usize| {
                        num.add(match col.quantity {
                            Quantity::FluidInjected => fl.injected[l],
                            Quantity::FluidOutflow => fl.outflow[l],
                            Quantity::FluidStored => fl.stored[l],
                            _ => f64::from(u8::from(fl.wet[l] == crate::physics::coupling::WET)),
                        })
                    };
                    match col.group {
                        Some(g) => groups.flow[g]
                            .iter()
                            .filter(|e| (e.0 as usize) < fl.n_owned)
                            .for_each(|&(l, _)| add(l as usize)),
                        None => (0..fl.n_owned).for_each(&mut add),
                    }
                    den.add(1.0);
                }
                Quantity::FractureLength => {
                    let fl = &sub.flow;
                    let owned = (0..fl.n_owned).map(|l| (l, fl.global[l] as usize));
                    peak = crate::physics::flow::fracture_reach(model, fl, owned, col.origin, col.axis);
                }
                Quantity::UnbalancedRatio | Quantity::UnbalancedForce | Quantity::UnbalancedAt => {}
                // Every subdomain holds the same clocks: count them once.
                Quantity::ThermalTime | Quantity::Cycle | Quantity::FlowTime => {
                    if sub.id == 0 {
                        num.add(match col.quantity {
                            Quantity::Cycle => cycle as f64,
                            Quantity::FlowTime => sub.flow_time,
                            _ => sub.thermal_time,
                        });
                        den.add(1.0);
                    }
                }
                Quantity::FailedNow | Quantity::FailedPast => {
                    for k in 0..sc.n_owned {
                        if col.joint.is_some() && Some(sc.joint[k]) != col.joint {
                            continue;
                        }
                        let st = &sc.state[k];
                        let m = if col.quantity == Quantity::FailedNow { st.now } else { st.past };
                        num.add(f64::from(m >> col.bit & 1));
                        den.add(1.0);
                    }
                }
            }
            self.parts.push((num, den));
            self.peaks.push(peak);
        }
    }

    /// Measures a row: the local parts, reduced across subdomains together with this subdomain's part of
    /// the unbalance `ub` (exact, so every subdomain gets the same bits). Fills [`Recorder::values`] and
    /// returns the unbalanced ratio.
    pub fn measure(
        &mut self,
        model: &Model,
        sub: &Subdomain,
        groups: &LocalGroups,
        t: &mut dyn Transport,
        ub: &Unbalance,
        cycle: u64,
    ) -> f64 {
        self.local(model, sub, groups, cycle);
        let mut r = Reduction { max: ub.max, ..Default::default() };
        r.sums[0] = ub.scale_sum;
        r.sums[1].add(ub.count as f64);
        let per = (REDUCE_SLOTS - 2) / 2;
        self.reduced.clear();
        let mut k = 0;
        let (mut ratio, mut unbalanced) = (0.0, 0.0);
        loop {
            let chunk = &self.parts[k..(k + per).min(self.parts.len())];
            if k > 0 {
                r = Reduction::default();
            }
            for (i, (n, d)) in chunk.iter().enumerate() {
                r.sums[2 + 2 * i] = *n;
                r.sums[3 + 2 * i] = *d;
                r.maxes[i] = self.peaks[k + i];
            }
            t.reduce(&mut r);
            if k == 0 {
                ratio = Unbalance::ratio_of(r.max, r.sums[0].value(), r.sums[1].value());
                unbalanced = r.max;
            }
            self.reduced.extend((0..chunk.len()).map(|i| {
                if self.columns[k + i].quantity == Quantity::FractureLength {
                    (r.maxes[i], 1.0)
                } else {
                    (r.sums[2 + 2 * i].value(), r.sums[3 + 2 * i].value())
                }
            }));
            k += chunk.len();
            if k >= self.parts.len() {
                break;
            }
        }
        let at = if self.columns.iter().any(|c| c.quantity == Quantity::UnbalancedAt) {
            crate::physics::integrate::unbalanced_at(model, sub, t)
        } else {
            [0.0; 3]
        };
        self.values.clear();
        for (col, &(n, d)) in self.columns.iter().zip(&self.reduced) {
            self.values.push(
                col.scale
                    * match col.quantity {
                        Quantity::UnbalancedRatio => ratio,
                        Quantity::UnbalancedForce => unbalanced,
                        Quantity::UnbalancedAt => at[col.component],
                        Quantity::FailedNow
                        | Quantity::FailedPast
                        | Quantity::Reaction
                        | Quantity::FluidInjected
                        | Quantity::FluidOutflow
                        | Quantity::FluidStored
                        | Quantity::WetNodes => n,
                        _ if d > 0.0 => n / d,
                        _ => 0.0,
                    },
            );
        }
        ratio
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A history cut inside a row (its writer killed during a write) resumes without the cut row.
    #[test]
    fn a_cut_last_row_is_dropped_on_resume() {
        let dir = std::env::temp_dir().join(format!("granite-history-cut-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("history.csv");
        let cols = vec!["a".to_string()];
        std::fs::write(&path, "step,time,stage,a\n1,1,s,0.5\n2,2,s,0.25\n3,3,s,0.1").expect("write");
        drop(HistoryWriter::resume(&path, &cols, 10, None).expect("resume"));
        let text = std::fs::read_to_string(&path).expect("read");
        assert_eq!(text, "step,time,stage,a\n1,1,s,0.5\n2,2,s,0.25\n");
        // Whole, it is kept up to the checkpoint's step.
        std::fs::write(&path, "step,time,stage,a\n1,1,s,0.5\n2,2,s,0.25\n3,3,s,0.1\n").expect("write");
        let mut w = HistoryWriter::resume(&path, &cols, 2, None).expect("resume").writer;
        w.row(3, 3.0, "t", &[7.0]).expect("row");
        w.flush().expect("flush");
        let text = std::fs::read_to_string(&path).expect("read");
        assert_eq!(text, "step,time,stage,a\n1,1,s,0.5\n2,2,s,0.25\n3,3,t,7\n");
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A history damaged before the checkpoint's step (a row missing, a value changed, the rows cut
    /// short) is not continued: the old file is moved aside whole and a new one starts (issue 36).
    #[test]
    fn a_damaged_history_is_moved_aside_not_continued() {
        let dir = std::env::temp_dir().join(format!("granite-history-damaged-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let path = dir.join("history.csv");
        let cols = vec!["a".to_string()];
        let mut w = HistoryWriter::create(&path, &cols).expect("create");
        for k in 1..=6u64 {
            w.row(k, k as f64, "s", &[0.5 * k as f64]).expect("row");
        }
        w.flush().expect("flush");
        let at4 = {
            // The record a checkpoint at step 4 would have taken: the same writer up to row 4.
            let mut v = HistoryWriter::create(&dir.join("probe.csv"), &cols).expect("create");
            for k in 1..=4u64 {
                v.row(k, k as f64, "s", &[0.5 * k as f64]).expect("row");
            }
            v.record()
        };
        drop(w);
        let intact = std::fs::read_to_string(&path).expect("read");
        let r = HistoryWriter::resume(&path, &cols, 4, Some(at4)).expect("resume");
        assert!(r.damaged.is_none() && r.writer.started_at.is_none(), "an intact file is continued");
        assert_eq!(r.writer.record(), at4, "its record is the checkpoint's");
        drop(r);
        let mut lines: Vec<&str> = intact.lines().collect();
        for (what, text) in [
            ("row 2 missing", {
                lines.remove(2);
                lines.join("\n") + "\n"
            }),
            ("a value changed", intact.replace("3,3,s,1.5", "3,3,s,1.6")),
            ("cut after row 2", intact.lines().take(3).collect::<Vec<_>>().join("\n") + "\n"),
            ("header only", "step,time,stage,a\n".to_string()),
        ] {
            std::fs::write(&path, &text).expect("write");
            let r = HistoryWriter::resume(&path, &cols, 4, Some(at4)).expect("resume");
            assert!(r.damaged.is_some(), "{what}: refused to continue");
            assert_eq!(r.writer.started_at, Some(4), "{what}: a new file from the checkpoint");
            drop(r);
            assert_eq!(std::fs::read_to_string(&path).expect("read"), "step,time,stage,a\n", "{what}");
            let aside = std::fs::read_to_string(dir.join("history.csv.damaged")).expect("kept aside");
            assert_eq!(aside, text, "{what}: the old file kept whole");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
