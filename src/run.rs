//! The staged schedule: builds the model from a scenario, splits it into subdomains, runs each stage on
//! every subdomain (one thread each, or inline for one), and writes `history.csv` and `summary.json`.
//!
//! Every subdomain runs the same schedule (SPMD): it applies the stage's boundary conditions to its own
//! entities, steps, and takes part in the reductions that decide equilibrium and give the history values.
//! Reductions are exact, so every subdomain sees the same numbers and stops at the same step, and the
//! history is the same bits for any subdomain count. Subdomain 0 writes the files; I/O happens here,
//! never inside the step.

use crate::domain::plan::{self, Decomposition};
use crate::domain::subdomain::{GlobalState, Lists};
use crate::domain::threads::ThreadTransport;
use crate::domain::{ExactSum, Reduction, Serial, Subdomain, Transport, REDUCE_SLOTS};
use crate::error::{Error, Result};
use crate::io::checkpoint::{self, Checkpoint};
use crate::io::history::HistoryWriter;
use crate::io::scenario::{ApplyKind, Quantity, Scenario, ScenarioSource, StageKind, Until};
use crate::io::summary::{self, Counts, StageSummary, SubdomainSummary, Summary};
use crate::model::geometry::Vec3;
use crate::model::{build, Model};
use std::path::Path;
use std::time::Instant;

/// A model ready to run.
pub struct Simulation {
    /// The scenario.
    pub scenario: Scenario,
    /// The built model.
    pub model: Model,
    /// The whole state in global order (initial, or after [`Simulation::run`]).
    pub state: GlobalState,
    /// For tests of failure handling: panic in subdomain `.0` at step `.1`.
    pub inject_panic: Option<(usize, u64)>,
    /// The scenario text as loaded (stored in checkpoints).
    pub scenario_text: String,
}

#[derive(Clone, Copy, Debug)]
enum Load {
    Traction(Vec3),
    Pressure(f64),
}

#[derive(Clone, Copy, Debug)]
enum HeatLoad {
    Flux(f64),
    Convection(f64, f64),
}

/// The loads that groups carry now (they persist across stages until replaced).
#[derive(Clone, Debug)]
struct Loads {
    mech: Vec<Option<Load>>,
    heat: Vec<Option<HeatLoad>>,
}

/// Where the progress display goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// No progress display.
    Off,
    /// On stderr, for runs longer than a second.
    Stderr,
}

/// When checkpoints are written (into `DIR/checkpoints/`).
#[derive(Clone, Debug, PartialEq)]
pub struct CheckpointPolicy {
    /// At the end of every stage.
    pub at_stage_ends: bool,
    /// Every this many steps (counted from step 0).
    pub every_steps: Option<u64>,
    /// Every this many wall seconds (checked every 32 steps).
    pub every_seconds: Option<f64>,
    /// How many to keep (the newest).
    pub keep: usize,
}

impl Default for CheckpointPolicy {
    fn default() -> Self {
        Self { at_stage_ends: true, every_steps: None, every_seconds: None, keep: 3 }
    }
}

impl CheckpointPolicy {
    /// No checkpoints at all (benchmarks).
    pub fn none() -> Self {
        Self { at_stage_ends: false, every_steps: None, every_seconds: None, keep: 3 }
    }

    /// Parses `--checkpoint-every`: a step count (`500`) or wall seconds (`30s`).
    pub fn parse_every(v: &str) -> std::result::Result<(Option<u64>, Option<f64>), String> {
        let bad = || format!("'{v}': expected a step count (500) or seconds (30s), greater than 0");
        if let Some(sec) = v.strip_suffix('s') {
            let t: f64 = sec.trim().parse().map_err(|_| bad())?;
            if t > 0.0 && t.is_finite() {
                Ok((None, Some(t)))
            } else {
                Err(bad())
            }
        } else {
            let n: u64 = v.trim().parse().map_err(|_| bad())?;
            if n > 0 {
                Ok((Some(n), None))
            } else {
                Err(bad())
            }
        }
    }
}

/// How to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Progress display.
    pub progress: Progress,
    /// Subdomains (threads), ≥ 1.
    pub threads: usize,
    /// Checkpoints.
    pub checkpoints: CheckpointPolicy,
    /// Continue from this checkpoint file (`latest`: the newest valid one in `DIR/checkpoints`).
    pub restart: Option<std::path::PathBuf>,
}

impl RunOptions {
    /// Quiet, `threads` subdomains, checkpoints at stage ends.
    pub fn threads(threads: usize) -> Self {
        Self { progress: Progress::Off, threads, checkpoints: CheckpointPolicy::default(), restart: None }
    }
}

/// Where the schedule resumes.
#[derive(Clone, Debug, Default)]
struct Resume {
    stage: usize,
    stage_step: u64,
    stages_done: Vec<StageSummary>,
    ratio: f64,
}

/// What every subdomain thread reads.
struct Shared<'a> {
    scenario: &'a Scenario,
    model: &'a Model,
    inject_panic: Option<(usize, u64)>,
    scenario_text: &'a str,
    fingerprint: u64,
    checkpoints: &'a CheckpointPolicy,
    checkpoint_dir: std::path::PathBuf,
    resume: Resume,
}

/// The result of one subdomain's run.
type Outcome = Result<(Subdomain, Vec<StageSummary>, f64)>;

impl Simulation {
    /// Builds the model (geometry errors are located in the scenario) and sets the time step, computed
    /// once on the whole model in global order so that every decomposition shares it.
    pub fn new(scenario: Scenario, source: &ScenarioSource) -> Result<Self> {
        let model = build::build(&scenario).map_err(|e| source.locate(&e))?;
        let t0 = scenario.thermal.initial_temperature;
        let mut whole = Subdomain::assemble(
            &model,
            &GlobalState::initial(&model, t0),
            &Lists::whole(&model),
            0,
            scenario.mechanics.damping,
        );
        let m = &scenario.mechanics;
        crate::physics::timestep::set_timestep(&mut whole, m.safety, m.density_scaling, m.timestep)
            .map_err(|msg| source.locate(&crate::io::scenario::PathError::new("mechanics", msg)))?;
        let state = GlobalState::gather(&model, &[&whole]);
        Ok(Self { scenario, model, state, inject_panic: None, scenario_text: source.text.clone() })
    }

    /// Time step (s).
    pub fn timestep(&self) -> f64 {
        self.state.dt
    }

    /// Entity counts.
    pub fn counts(&self) -> Counts {
        Counts {
            blocks: self.model.blocks.poly.len(),
            rigid_blocks: self.model.bodies.block.len(),
            zones: self.model.zones.nodes.len(),
            gridpoints: self.model.gridpoints.pos.len(),
            contacts: self.model.contacts.a.len(),
            subcontacts: self.model.subcontacts.node.len(),
        }
    }

    /// History column names.
    pub fn columns(&self) -> Vec<String> {
        self.scenario.history.iter().map(|h| h.name.clone()).collect()
    }

    /// Splits the current state into `threads` subdomains (clamped to what the model can hold).
    pub fn decompose(&self, threads: usize) -> Result<(Decomposition, Vec<Subdomain>)> {
        let dec = if threads <= 1 {
            Decomposition {
                lists: vec![Lists::whole(&self.model)],
                halo: Default::default(),
                cost: vec![0],
                requested: threads,
            }
        } else {
            plan::decompose(&self.model, threads).map_err(Error::Runtime)?
        };
        let damping = self.scenario.mechanics.damping;
        let subs = dec
            .lists
            .iter()
            .enumerate()
            .map(|(p, l)| {
                let mut s = Subdomain::assemble(&self.model, &self.state, l, p as u32, damping);
                s.settings.mixed = self.scenario.mechanics.mixed;
                s
            })
            .collect();
        Ok((dec, subs))
    }

    /// Runs every stage on `threads` subdomains, writing `history.csv` and `summary.json` into `out`
    /// (no checkpoints).
    pub fn run(&mut self, out: &Path, progress: Progress, threads: usize) -> Result<Summary> {
        self.run_with(out, &RunOptions { progress, threads, checkpoints: CheckpointPolicy::none(), restart: None })
    }

    /// Runs (or continues from a checkpoint) with all options.
    pub fn run_with(&mut self, out: &Path, opts: &RunOptions) -> Result<Summary> {
        let (progress, threads) = (opts.progress, opts.threads);
        if threads == 0 {
            return Err(Error::Input { location: "--threads".into(), message: "must be at least 1".into() });
        }
        std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
        let mut resume = Resume { ratio: f64::NAN, ..Default::default() };
        let ckdir = out.join("checkpoints");
        let mut hist = match &opts.restart {
            None => HistoryWriter::create(&out.join("history.csv"), &self.columns())?,
            Some(file) => {
                let file = if file.as_os_str() == "latest" { checkpoint::latest(&ckdir)? } else { file.clone() };
                let ck = checkpoint::read(&file)?;
                checkpoint::check_matches(&file, &ck, &self.scenario.name, &self.model)?;
                if ck.stage as usize > self.scenario.stages.len() {
                    return Err(Error::Runtime(format!(
                        "{}: checkpoint at stage {}, the scenario has {} stages",
                        file.display(),
                        ck.stage,
                        self.scenario.stages.len()
                    )));
                }
                resume = Resume {
                    stage: ck.stage as usize,
                    stage_step: ck.stage_step,
                    stages_done: ck.stages_done.clone(),
                    ratio: ck.ratio,
                };
                self.state = ck.state;
                HistoryWriter::resume(&out.join("history.csv"), &self.columns(), self.state.step)?
            }
        };
        let (dec, subs) = self.decompose(threads)?;
        let shared = Shared {
            scenario: &self.scenario,
            model: &self.model,
            inject_panic: self.inject_panic,
            scenario_text: &self.scenario_text,
            fingerprint: checkpoint::fingerprint(&self.model),
            checkpoints: &opts.checkpoints,
            checkpoint_dir: ckdir,
            resume,
        };
        let start = Instant::now();
        let outcomes: Vec<Outcome> = if subs.len() == 1 {
            let mut sub = subs.into_iter().next().ok_or_else(|| Error::Runtime("no subdomain".into()))?;
            let r = drive(&shared, &mut sub, &mut Serial, Some(&mut hist), progress);
            vec![r.map(|(st, w)| (sub, st, w))]
        } else {
            let lookups: Vec<Vec<u32>> =
                subs.iter().map(|s| s.gridpoint_lookup(self.model.gridpoints.pos.len())).collect();
            let transports = ThreadTransport::create(&dec, &lookups);
            let hist_ref = &mut hist;
            std::thread::scope(|scope| {
                let mut handles = Vec::new();
                let mut writer = Some(hist_ref);
                for (mut sub, mut t) in subs.into_iter().zip(transports) {
                    let w = if sub.id == 0 { writer.take() } else { None };
                    let shared = &shared;
                    handles.push(scope.spawn(move || -> Outcome {
                        let (st, wall) = drive(shared, &mut sub, &mut t, w, progress)?;
                        Ok((sub, st, wall))
                    }));
                }
                handles
                    .into_iter()
                    .enumerate()
                    .map(|(p, h)| match h.join() {
                        Ok(r) => r,
                        Err(payload) => {
                            let msg = payload
                                .downcast_ref::<String>()
                                .cloned()
                                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                                .unwrap_or_else(|| "unknown panic".into());
                            Err(Error::Runtime(format!("subdomain {p} panicked: {msg}")))
                        }
                    })
                    .collect()
            })
        };
        // A panic is the root cause; the peers only report that it stopped.
        let mut subs_done = Vec::new();
        let mut stages = Vec::new();
        let mut stepping = 0.0;
        let mut first_err: Option<Error> = None;
        for o in outcomes {
            match o {
                Ok((s, st, w)) => {
                    if s.id == 0 {
                        stages = st;
                        stepping = w;
                    }
                    subs_done.push(s);
                }
                Err(e) => {
                    let is_panic = e.to_string().contains("panicked");
                    if first_err.is_none() || is_panic {
                        first_err = Some(e);
                    }
                }
            }
        }
        if let Some(e) = first_err {
            return Err(e);
        }
        hist.flush()?;
        let wall = start.elapsed().as_secs_f64();
        subs_done.sort_by_key(|s| s.id);
        let refs: Vec<&Subdomain> = subs_done.iter().collect();
        self.state = GlobalState::gather(&self.model, &refs);
        let (failure_now, failure_past) = summary::failure_counts(&refs);
        let summary = Summary {
            scenario: self.scenario.name.clone(),
            granite_version: env!("CARGO_PKG_VERSION").into(),
            counts: self.counts(),
            steps: self.state.step,
            time: self.state.time,
            timestep: self.state.dt,
            wall_seconds: wall,
            stepping_seconds: stepping,
            stage_seconds: refs.first().map(|s| s.timers).unwrap_or_default(),
            failure_now,
            failure_past,
            joints: self.model.joints.iter().map(summary::JointSummary::of).collect(),
            subdomains: SubdomainSummary::of(&dec, &refs),
            temperature: summary::TemperatureSummary::of(&self.model, &self.state),
            thermal_time: self.state.thermal_time,
            stages,
            state_hash: format!("{:016x}", summary::state_hash(&refs)),
        };
        if let Some(spec) = &self.scenario.output.profile {
            let t_ref = spec.reference_temperature.unwrap_or(self.scenario.thermal.initial_temperature);
            let rows = crate::io::profile::rows(&self.model, &self.state, spec, t_ref);
            crate::io::profile::write(&out.join("profile.csv"), &rows)?;
        }
        let json = serde_json::to_string_pretty(&summary).map_err(|e| Error::Runtime(e.to_string()))?;
        let path = out.join("summary.json");
        std::fs::write(&path, json + "\n").map_err(|e| Error::io(&path, e))?;
        Ok(summary)
    }
}

/// Per-subdomain view of the groups: local gridpoints and bodies.
struct LocalGroups {
    gp: Vec<Vec<u32>>,
    bodies: Vec<Vec<u32>>,
}

fn local_groups(model: &Model, sub: &Subdomain) -> LocalGroups {
    let lookup = sub.gridpoint_lookup(model.gridpoints.pos.len());
    let body_local: std::collections::HashMap<u32, u32> =
        sub.bodies.global.iter().enumerate().map(|(l, &g)| (g, l as u32)).collect();
    LocalGroups {
        gp: model
            .groups
            .iter()
            .map(|g| g.gridpoints.iter().map(|&k| lookup[k as usize]).filter(|&l| l != u32::MAX).collect())
            .collect(),
        bodies: model
            .groups
            .iter()
            .map(|g| g.bodies.iter().filter_map(|b| body_local.get(b).copied()).collect())
            .collect(),
    }
}

/// Holds the velocity components given in `vals` (m/s) of the entities `list`.
fn hold(fix: &mut [u8], vfix: &mut [Vec3], list: &[u32], vals: [Option<f64>; 3]) {
    for (c, v) in vals.iter().enumerate() {
        let Some(v) = v else { continue };
        for &k in list {
            fix[k as usize] |= 1 << c;
            vfix[k as usize][c] = *v;
        }
    }
}

/// Applies the boundary conditions of stage `s` to this subdomain (they persist into later stages).
fn apply_stage(sh: &Shared, sub: &mut Subdomain, groups: &LocalGroups, lookup: &[u32], loads: &mut Loads, s: usize) {
    let stage = &sh.scenario.stages[s];
    for a in &stage.apply {
        let Some(gi) = sh.model.group(&a.group) else {
            continue;
        };
        let gp = &mut sub.gp;
        let bodies = &mut sub.bodies;
        match a.kind {
            ApplyKind::Fixed | ApplyKind::Free => {
                // Fixed holds the components at zero velocity; free releases them.
                let (mask, fixed) = (a.mask(), a.kind == ApplyKind::Fixed);
                let vals = [0, 1, 2].map(|c| if fixed && mask & (1 << c) != 0 { Some(0.0) } else { None });
                for (fix, vfix, list) in [
                    (&mut gp.fix, &mut gp.vfix, &groups.gp[gi]),
                    (&mut bodies.fix, &mut bodies.vfix, &groups.bodies[gi]),
                ] {
                    for &k in list {
                        if !fixed {
                            fix[k as usize] &= !mask;
                        }
                    }
                    hold(fix, vfix, list, vals);
                }
            }
            ApplyKind::Velocity => {
                let vals = [a.x, a.y, a.z];
                hold(&mut gp.fix, &mut gp.vfix, &groups.gp[gi], vals);
                hold(&mut bodies.fix, &mut bodies.vfix, &groups.bodies[gi], vals);
            }
            ApplyKind::Traction => {
                if let Ok(t) = a.traction() {
                    loads.mech[gi] = Some(Load::Traction(Vec3::new(t[0], t[1], t[2])));
                }
            }
            ApplyKind::Pressure => {
                if let Ok(p) = a.pressure() {
                    loads.mech[gi] = Some(Load::Pressure(p));
                }
            }
            ApplyKind::Temperature => {
                if let Ok(t) = a.pressure() {
                    for &k in &groups.gp[gi] {
                        gp.tfix[k as usize] = true;
                        gp.tfix_val[k as usize] = t;
                        gp.temp[k as usize] = t;
                    }
                }
            }
            ApplyKind::HeatFlux => {
                if let Ok(q) = a.pressure() {
                    loads.heat[gi] = Some(HeatLoad::Flux(q));
                }
            }
            ApplyKind::Convection => {
                if let (Ok(t), Some(h)) = (a.pressure(), a.h) {
                    loads.heat[gi] = Some(HeatLoad::Convection(h, t));
                }
            }
            ApplyKind::Insulated => {
                for &k in &groups.gp[gi] {
                    gp.tfix[k as usize] = false;
                }
                loads.heat[gi] = None;
            }
        }
    }
    // Rebuild the applied loads from every group's current load, in group then face order: the same
    // order for a gridpoint in every decomposition.
    for l in &mut sub.gp.load {
        *l = Vec3::zeros();
    }
    for v in [&mut sub.gp.heat_load, &mut sub.gp.conv_h, &mut sub.gp.conv_ht] {
        for x in v.iter_mut() {
            *x = 0.0;
        }
    }
    for (gi, load) in loads.heat.iter().enumerate() {
        let Some(load) = load else { continue };
        for &(_, _, tri) in &sh.model.groups[gi].faces {
            if tri.iter().all(|&k| lookup[k as usize] == u32::MAX) {
                continue;
            }
            let p: Vec<Vec3> = tri.iter().map(|&k| sh.model.gridpoints.pos[k as usize]).collect();
            let share = 0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).norm() / 3.0;
            for &k in &tri {
                let l = lookup[k as usize];
                if l == u32::MAX {
                    continue;
                }
                let l = l as usize;
                match load {
                    HeatLoad::Flux(q) => sub.gp.heat_load[l] += q * share,
                    HeatLoad::Convection(h, t) => {
                        sub.gp.conv_h[l] += h * share;
                        sub.gp.conv_ht[l] += h * share * t;
                    }
                }
            }
        }
    }
    for (gi, load) in loads.mech.iter().enumerate() {
        let Some(load) = load else { continue };
        for &(blk, f, tri) in &sh.model.groups[gi].faces {
            if tri.iter().all(|&k| lookup[k as usize] == u32::MAX) {
                continue;
            }
            let n = sh.model.blocks.poly[blk as usize].faces[f as usize].normal;
            let p: Vec<Vec3> = tri.iter().map(|&k| sh.model.gridpoints.pos[k as usize]).collect();
            let area = 0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).norm();
            let force = match load {
                Load::Traction(t) => t * area,
                Load::Pressure(pr) => -n * (pr * area),
            };
            for &k in &tri {
                let l = lookup[k as usize];
                if l != u32::MAX {
                    sub.gp.load[l as usize] += force / 3.0;
                }
            }
        }
    }
}

/// Local parts of the history columns: `(numerator, denominator)` per column; the value is num/den.
fn record_local(sh: &Shared, sub: &Subdomain, groups: &LocalGroups, out: &mut Vec<(ExactSum, ExactSum)>) {
    out.clear();
    let sc = &sub.sc;
    for h in &sh.scenario.history {
        let joint = h.joint.as_deref().and_then(|j| sh.model.joint(j)).map(|j| j as u32);
        let (mut num, mut den) = (ExactSum::default(), ExactSum::default());
        match h.quantity {
            Quantity::JointOpening | Quantity::JointStress | Quantity::JointShear => {
                for k in 0..sc.n_owned {
                    if Some(sc.joint[k]) != joint {
                        continue;
                    }
                    let st = &sc.state[k];
                    let x = match h.quantity {
                        Quantity::JointOpening => st.u_n,
                        Quantity::JointStress => st.sigma_n,
                        _ => (st.s[0] * st.s[0] + st.s[1] * st.s[1]).sqrt(),
                    };
                    num.add(sc.area[k] * x);
                    den.add(sc.area[k]);
                }
            }
            Quantity::Displacement => {
                let c = match h.component.as_deref() {
                    Some("x") => 0,
                    Some("y") => 1,
                    _ => 2,
                };
                if let Some(g) = h.group.as_deref().and_then(|g| sh.model.group(g)) {
                    for &l in &groups.gp[g] {
                        let l = l as usize;
                        if l < sub.gp.n_owned {
                            num.add(sub.gp.x[l][c] - sh.model.gridpoints.pos[sub.gp.global[l] as usize][c]);
                            den.add(1.0);
                        }
                    }
                }
            }
            Quantity::UnbalancedRatio => {}
            Quantity::ThermalTime => {
                // Every subdomain holds the same clock: count it once.
                if sub.id == 0 {
                    num.add(sub.thermal_time);
                    den.add(1.0);
                }
            }
            Quantity::Temperature => {
                if let Some(g) = h.group.as_deref().and_then(|g| sh.model.group(g)) {
                    for &l in &groups.gp[g] {
                        let l = l as usize;
                        if l < sub.gp.n_owned && sub.gp.body[l] == crate::model::NONE {
                            num.add(sub.gp.temp[l]);
                            den.add(1.0);
                        }
                    }
                }
            }
            Quantity::FailedNow | Quantity::FailedPast => {
                let bit =
                    crate::laws::joint::flags::NAMES.iter().position(|n| Some(*n) == h.flag.as_deref()).unwrap_or(0);
                for k in 0..sc.n_owned {
                    if joint.is_some() && Some(sc.joint[k]) != joint {
                        continue;
                    }
                    let m = if h.quantity == Quantity::FailedNow { sc.state[k].now } else { sc.state[k].past };
                    num.add(f64::from(m >> bit & 1));
                }
                den.add(1.0);
            }
        }
        out.push((num, den));
    }
}

/// Reduces the unbalance and the history parts together; returns the ratio and fills `values`.
fn reduce_record<T: Transport>(
    t: &mut T,
    ub: &crate::physics::Unbalance,
    parts: &[(ExactSum, ExactSum)],
    quantities: &[Quantity],
    counts_only: &[bool],
    values: &mut Vec<f64>,
) -> f64 {
    let mut r = Reduction { max: ub.max, ..Default::default() };
    r.sums[0] = ub.scale_sum;
    r.sums[1].add(ub.count as f64);
    let per = (REDUCE_SLOTS - 2) / 2;
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(parts.len());
    let mut k = 0;
    let mut first = true;
    let mut ratio = 0.0;
    loop {
        let chunk = &parts[k..(k + per).min(parts.len())];
        if !first {
            r = Reduction::default();
        }
        for (i, (n, d)) in chunk.iter().enumerate() {
            r.sums[2 + 2 * i] = *n;
            r.sums[3 + 2 * i] = *d;
        }
        t.reduce(&mut r);
        if first {
            ratio = crate::physics::Unbalance::ratio_of(r.max, r.sums[0].value(), r.sums[1].value());
            first = false;
        }
        for i in 0..chunk.len() {
            out.push((r.sums[2 + 2 * i].value(), r.sums[3 + 2 * i].value()));
        }
        k += chunk.len();
        if k >= parts.len() {
            break;
        }
    }
    values.clear();
    for (i, (n, d)) in out.into_iter().enumerate() {
        values.push(match quantities[i] {
            Quantity::UnbalancedRatio => ratio,
            _ if counts_only[i] => n,
            _ => {
                if d > 0.0 {
                    n / d
                } else {
                    0.0
                }
            }
        });
    }
    ratio
}

/// The history columns and their scratch, for stages that record through [`Recorder::measure`].
struct Recorder<'a> {
    quantities: &'a [Quantity],
    counts_only: &'a [bool],
    parts: &'a mut Vec<(ExactSum, ExactSum)>,
    values: &'a mut Vec<f64>,
}

impl Recorder<'_> {
    /// Reduces the unbalance `ub` and the history values; returns the ratio (`values` filled).
    fn measure<T: Transport>(
        &mut self,
        sh: &Shared,
        sub: &Subdomain,
        groups: &LocalGroups,
        t: &mut T,
        ub: &crate::physics::Unbalance,
    ) -> Result<f64> {
        record_local(sh, sub, groups, self.parts);
        let ratio = reduce_record(t, ub, self.parts, self.quantities, self.counts_only, self.values);
        if let Some(why) = t.failure() {
            return Err(Error::Runtime(why.to_string()));
        }
        if !ratio.is_finite() {
            return Err(Error::Runtime(format!(
                "the run became unstable at step {}: non-finite forces or heat flows",
                sub.step
            )));
        }
        Ok(ratio)
    }
}

/// Mechanical steps until the unbalanced-force ratio is below `target` (checked every 10 steps) or
/// `max` steps. Returns the steps taken and the last ratio.
fn relax<T: Transport>(
    sh: &Shared,
    sub: &mut Subdomain,
    t: &mut T,
    groups: &LocalGroups,
    rec: &mut Recorder,
    target: f64,
    max: u64,
) -> Result<(u64, f64)> {
    let mut ratio = f64::NAN;
    let mut n = 0;
    while n < max {
        let measure = (n + 1).is_multiple_of(10) || n + 1 == max;
        let ub = crate::physics::step(sub, t, measure);
        n += 1;
        if let Some(why) = t.failure() {
            return Err(Error::Runtime(why.to_string()));
        }
        if measure {
            ratio = rec.measure(sh, sub, groups, t, &ub)?;
            if ratio < target {
                break;
            }
        }
    }
    Ok((n, ratio))
}

/// A thermal stage: the stable thermal step (reduced over subdomains; capacity scaling if enabled),
/// thermal steps to a count or to a steady state, and the mechanical relaxation under the thermal
/// strains at the end (and every `relax_every` thermal steps). Returns the thermal steps, how the stage
/// ended and the last heat ratio.
fn run_thermal_stage<T: Transport>(
    sh: &Shared,
    sub: &mut Subdomain,
    t: &mut T,
    mut hist: Option<&mut HistoryWriter>,
    s: usize,
    groups: &LocalGroups,
    rec: &mut Recorder,
) -> Result<(u64, &'static str, f64)> {
    use crate::physics::heat;
    let stage = &sh.scenario.stages[s];
    let th = &sh.scenario.thermal;
    let (dt_local, sum, n) = heat::local_thermal_step(sub, th.safety);
    let mut r = Reduction { max: if dt_local.is_finite() { 1.0 / dt_local } else { 0.0 }, ..Default::default() };
    r.sums[0] = sum;
    r.sums[1].add(n);
    t.reduce(&mut r);
    if let Some(why) = t.failure() {
        return Err(Error::Runtime(why.to_string()));
    }
    if r.max <= 0.0 {
        return Err(Error::Runtime(format!(
            "stage '{}': nothing conducts heat (no deformable block, or rock.conductivity = 0)",
            stage.name
        )));
    }
    let mut dt = 1.0 / r.max;
    if th.capacity_scaling {
        // Every gridpoint stable at the mean of their own steps: far fewer steps to a steady state.
        dt = th.safety * r.sums[0].value() / r.sums[1].value().max(1.0);
        heat::scale_capacities(sub, dt, th.safety);
    }
    sub.settings.dt_th = dt;
    let limit = match (stage.steps, stage.until) {
        (Some(n), _) => n,
        _ => stage.max_steps.unwrap_or(1_000_000),
    };
    let target = stage.ratio.unwrap_or(th.steady_ratio);
    let relax_target = stage.relax_ratio.unwrap_or(sh.scenario.mechanics.equilibrium_ratio);
    let relax_max = stage.relax_max_steps.unwrap_or(1_000_000);
    let mut ratio = f64::NAN;
    let mut taken = 0u64;
    let mut ended_by = "steps";
    let relax_now =
        |sub: &mut Subdomain, t: &mut T, rec: &mut Recorder, hist: &mut Option<&mut HistoryWriter>| -> Result<()> {
            if !stage.relax {
                return Ok(());
            }
            heat::apply_thermal_strain(sub, t);
            let (_, _) = relax(sh, sub, t, groups, rec, relax_target, relax_max)?;
            if let Some(h) = hist.as_deref_mut() {
                h.row(sub.step, sub.time, &stage.name, rec.values)?;
            }
            Ok(())
        };
    while taken < limit {
        let record = (taken + 1).is_multiple_of(stage.record_every) || taken + 1 == limit;
        let check = stage.until.is_some() && (taken + 1).is_multiple_of(10);
        let ub = heat::thermal_step(sub, t, record || check);
        taken += 1;
        if let Some(why) = t.failure() {
            return Err(Error::Runtime(why.to_string()));
        }
        if record || check {
            ratio = rec.measure(sh, sub, groups, t, &ub)?;
        }
        let done = check && ratio < target;
        if record || done {
            if let Some(h) = hist.as_deref_mut() {
                h.row(sub.step, sub.time, &stage.name, rec.values)?;
            }
        }
        if done {
            ended_by = "steady";
            break;
        }
        if let Some(every) = stage.relax_every {
            if taken.is_multiple_of(every) && taken < limit {
                relax_now(sub, t, rec, &mut hist)?;
            }
        }
    }
    if stage.until.is_some() && ended_by != "steady" {
        ended_by = "max_steps";
    }
    relax_now(sub, t, rec, &mut hist)?;
    Ok((taken, ended_by, ratio))
}

/// Gathers the state on subdomain 0 and writes a checkpoint there (every subdomain calls this at the same
/// step). `stage`/`stage_step` say where the schedule resumes.
#[allow(clippy::too_many_arguments)]
fn write_checkpoint<T: Transport>(
    sh: &Shared,
    sub: &Subdomain,
    t: &mut T,
    stage: u64,
    stage_step: u64,
    ratio: f64,
    stages: &[StageSummary],
) -> Result<()> {
    let parts = t.gather_state(sub.owned_state());
    if let Some(why) = t.failure() {
        return Err(Error::Runtime(why.to_string()));
    }
    let Some(parts) = parts else { return Ok(()) };
    let ck = Checkpoint {
        granite_version: env!("CARGO_PKG_VERSION").into(),
        scenario_name: sh.scenario.name.clone(),
        scenario_text: sh.scenario_text.to_string(),
        model_fingerprint: sh.fingerprint,
        stage,
        stage_step,
        cycle: 0,
        ratio,
        stages_done: stages.to_vec(),
        state: GlobalState::from_parts(sh.model, &parts),
    };
    checkpoint::write(&sh.checkpoint_dir, &ck, sh.checkpoints.keep)?;
    Ok(())
}

/// Runs the whole schedule on one subdomain. Returns the stage summaries and the wall seconds.
fn drive<T: Transport>(
    sh: &Shared,
    sub: &mut Subdomain,
    t: &mut T,
    mut hist: Option<&mut HistoryWriter>,
    progress: Progress,
) -> Result<(Vec<StageSummary>, f64)> {
    let groups = local_groups(sh.model, sub);
    let lookup = sub.gridpoint_lookup(sh.model.gridpoints.pos.len());
    let mut loads = Loads { mech: vec![None; sh.model.groups.len()], heat: vec![None; sh.model.groups.len()] };
    let quantities: Vec<Quantity> = sh.scenario.history.iter().map(|h| h.quantity).collect();
    let counts_only: Vec<bool> =
        quantities.iter().map(|q| matches!(q, Quantity::FailedNow | Quantity::FailedPast)).collect();
    let mut parts = Vec::with_capacity(quantities.len());
    let mut values = Vec::with_capacity(quantities.len());
    let mut rec =
        Recorder { quantities: &quantities, counts_only: &counts_only, parts: &mut parts, values: &mut values };
    let show = progress == Progress::Stderr && sub.id == 0;
    let start = Instant::now();
    let mut last_report = start;
    let mut shown = false;
    let mut stages = sh.resume.stages_done.clone();
    let mut ratio = sh.resume.ratio;
    let n_stages = sh.scenario.stages.len();
    let first_step = sub.step;
    let mut last_checkpoint = Instant::now();
    // Boundary conditions of the stages before the resumed one, as they were applied then.
    for s in 0..sh.resume.stage.min(n_stages) {
        apply_stage(sh, sub, &groups, &lookup, &mut loads, s);
    }
    for s in sh.resume.stage..n_stages {
        apply_stage(sh, sub, &groups, &lookup, &mut loads, s);
        let stage = &sh.scenario.stages[s];
        let (taken, ended_by) = if stage.kind == StageKind::Thermal {
            let (taken, ended_by, r) = run_thermal_stage(sh, sub, t, hist.as_deref_mut(), s, &groups, &mut rec)?;
            ratio = r;
            (taken, ended_by)
        } else {
            let limit = match (stage.steps, stage.until) {
                (Some(n), _) => n,
                (None, Some(Until::Equilibrium)) => stage.max_steps.unwrap_or(1_000_000),
                _ => 0,
            };
            let target_ratio = stage.ratio.unwrap_or(sh.scenario.mechanics.equilibrium_ratio);
            let mut ended_by = "steps";
            let mut taken = if s == sh.resume.stage { sh.resume.stage_step } else { 0 };
            while taken < limit {
                if let Some((p, at)) = sh.inject_panic {
                    if p == sub.id as usize && sub.step == at {
                        panic!("injected failure at step {at}");
                    }
                }
                let record = (taken + 1).is_multiple_of(stage.record_every) || taken + 1 == limit;
                let check = stage.until.is_some() && (taken + 1).is_multiple_of(10);
                let measure = record || check;
                let ub = crate::physics::step(sub, t, measure);
                taken += 1;
                if let Some(why) = t.failure() {
                    return Err(Error::Runtime(why.to_string()));
                }
                if measure {
                    ratio = rec.measure(sh, sub, &groups, t, &ub)?;
                }
                let done = check && ratio < target_ratio;
                if record || done {
                    if let Some(h) = hist.as_deref_mut() {
                        h.row(sub.step, sub.time, &stage.name, rec.values)?;
                    }
                }
                if done {
                    ended_by = "equilibrium";
                    break;
                }
                // Mid-stage checkpoints (the stage end has its own, below).
                if taken < limit {
                    let by_steps = sh.checkpoints.every_steps.map(|n| sub.step.is_multiple_of(n)).unwrap_or(false);
                    let by_time = match sh.checkpoints.every_seconds {
                        Some(secs) if sub.step.is_multiple_of(32) => {
                            let due = sub.id == 0 && last_checkpoint.elapsed().as_secs_f64() >= secs;
                            let mut r = Reduction { any: due, ..Default::default() };
                            t.reduce(&mut r);
                            r.any
                        }
                        _ => false,
                    };
                    if by_steps || by_time {
                        if let Some(h) = hist.as_deref_mut() {
                            h.flush()?;
                        }
                        write_checkpoint(sh, sub, t, s as u64, taken, ratio, &stages)?;
                        last_checkpoint = Instant::now();
                    }
                }
                if show && taken.is_multiple_of(64) {
                    let now = Instant::now();
                    if now.duration_since(start).as_secs_f64() > 1.0
                        && now.duration_since(last_report).as_secs_f64() > 0.5
                    {
                        last_report = now;
                        shown = true;
                        let rate = (sub.step - first_step) as f64 / now.duration_since(start).as_secs_f64().max(1e-9);
                        let ratio_txt = if stage.until.is_some() {
                            format!(", ratio {ratio:.2e} (target {target_ratio:.0e})")
                        } else {
                            String::new()
                        };
                        eprint!(
                        "\r  stage {}/{} '{}': step {taken}/{limit}{ratio_txt}; {} steps in all, {rate:.0} steps/s   ",
                        s + 1,
                        n_stages,
                        stage.name,
                        sub.step
                    );
                    }
                }
            }
            if stage.until.is_some() && ended_by != "equilibrium" {
                ended_by = "max_steps";
            }
            (taken, ended_by)
        };
        stages.push(StageSummary { name: stage.name.clone(), steps: taken, ended_by: ended_by.into(), ratio });
        if sh.checkpoints.at_stage_ends {
            if let Some(h) = hist.as_deref_mut() {
                h.flush()?;
            }
            write_checkpoint(sh, sub, t, s as u64 + 1, 0, ratio, &stages)?;
            last_checkpoint = Instant::now();
        }
    }
    if shown {
        eprintln!();
    }
    Ok((stages, start.elapsed().as_secs_f64()))
}
