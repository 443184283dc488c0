//! The staged schedule: builds the model and its subdomain from a scenario, applies each stage's boundary
//! conditions, steps until the stage ends (a step count, or equilibrium by the unbalanced-force ratio),
//! records history rows, and writes `history.csv` and `summary.json`. I/O happens here, never inside the
//! step.

use crate::domain::{Serial, Subdomain, Transport};
use crate::error::{Error, Result};
use crate::io::history::HistoryWriter;
use crate::io::scenario::{ApplyKind, Quantity, Scenario, ScenarioSource, Until};
use crate::io::summary::{self, Counts, StageSummary, Summary};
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
    /// Its one subdomain.
    pub sub: Subdomain,
    /// Current load of each group (traction vector per face area or pressure), by group index.
    loads: Vec<Option<Load>>,
}

#[derive(Clone, Copy, Debug)]
enum Load {
    Traction(Vec3),
    Pressure(f64),
}

/// Where the progress display goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// No progress display.
    Off,
    /// On stderr, for runs longer than a second.
    Stderr,
}

impl Simulation {
    /// Builds the model (geometry errors are located in the scenario) and sets the time step.
    pub fn new(scenario: Scenario, source: &ScenarioSource) -> Result<Self> {
        let model = build::build(&scenario).map_err(|e| source.locate(&e))?;
        let mut sub = Subdomain::whole(&model, scenario.mechanics.damping);
        let m = &scenario.mechanics;
        crate::physics::timestep::set_timestep(&mut sub, m.safety, m.density_scaling, m.timestep)
            .map_err(|msg| source.locate(&crate::io::scenario::PathError::new("mechanics", msg)))?;
        let loads = vec![None; model.groups.len()];
        Ok(Self {
            scenario,
            model,
            sub,
            loads,
        })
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

    /// Applies the boundary conditions of stage `s` (they persist into later stages).
    fn apply_stage(&mut self, s: usize) {
        let stage = self.scenario.stages[s].clone();
        for a in &stage.apply {
            let Some(gi) = self.model.group(&a.group) else {
                continue;
            };
            let g = &self.model.groups[gi];
            let gp = &mut self.sub.gp;
            let bodies = &mut self.sub.bodies;
            match a.kind {
                ApplyKind::Fixed | ApplyKind::Free => {
                    let mask = a.mask();
                    for &k in &g.gridpoints {
                        let k = k as usize;
                        if a.kind == ApplyKind::Fixed {
                            gp.fix[k] |= mask;
                            for c in 0..3 {
                                if mask & (1 << c) != 0 {
                                    gp.vfix[k][c] = 0.0;
                                }
                            }
                        } else {
                            gp.fix[k] &= !mask;
                        }
                    }
                    for &b in &g.bodies {
                        let b = b as usize;
                        if a.kind == ApplyKind::Fixed {
                            bodies.fix[b] |= mask;
                            for c in 0..3 {
                                if mask & (1 << c) != 0 {
                                    bodies.vfix[b][c] = 0.0;
                                }
                            }
                        } else {
                            bodies.fix[b] &= !mask;
                        }
                    }
                }
                ApplyKind::Velocity => {
                    let vals = [a.x, a.y, a.z];
                    for &k in &g.gridpoints {
                        for (c, v) in vals.iter().enumerate() {
                            if let Some(v) = v {
                                gp.fix[k as usize] |= 1 << c;
                                gp.vfix[k as usize][c] = *v;
                            }
                        }
                    }
                    for &b in &g.bodies {
                        for (c, v) in vals.iter().enumerate() {
                            if let Some(v) = v {
                                bodies.fix[b as usize] |= 1 << c;
                                bodies.vfix[b as usize][c] = *v;
                            }
                        }
                    }
                }
                ApplyKind::Traction => {
                    if let Ok(t) = a.traction() {
                        self.loads[gi] = Some(Load::Traction(Vec3::new(t[0], t[1], t[2])));
                    }
                }
                ApplyKind::Pressure => {
                    if let Ok(p) = a.pressure() {
                        self.loads[gi] = Some(Load::Pressure(p));
                    }
                }
            }
        }
        // Rebuild the applied loads from every group's current load, in group order.
        for l in &mut self.sub.gp.load {
            *l = Vec3::zeros();
        }
        for (gi, load) in self.loads.iter().enumerate() {
            let Some(load) = load else { continue };
            for &(blk, f, tri) in &self.model.groups[gi].faces {
                let n = self.model.blocks.poly[blk as usize].faces[f as usize].normal;
                let p: Vec<Vec3> = tri
                    .iter()
                    .map(|&k| self.model.gridpoints.pos[k as usize])
                    .collect();
                let area = 0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).norm();
                let force = match load {
                    Load::Traction(t) => t * area,
                    Load::Pressure(pr) => -n * (pr * area),
                };
                for &k in &tri {
                    self.sub.gp.load[k as usize] += force / 3.0;
                }
            }
        }
    }

    /// History column names.
    pub fn columns(&self) -> Vec<String> {
        self.scenario
            .history
            .iter()
            .map(|h| h.name.clone())
            .collect()
    }

    /// Values of the history columns now. `ratio` is the latest unbalanced-force ratio.
    fn record(&self, ratio: f64, out: &mut Vec<f64>) {
        out.clear();
        let sc = &self.sub.sc;
        for h in &self.scenario.history {
            let joint = h
                .joint
                .as_deref()
                .and_then(|j| self.model.joint(j))
                .map(|j| j as u32);
            let v = match h.quantity {
                Quantity::JointOpening | Quantity::JointStress | Quantity::JointShear => {
                    let (mut num, mut den) = (0.0, 0.0);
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
                        num += sc.area[k] * x;
                        den += sc.area[k];
                    }
                    if den > 0.0 {
                        num / den
                    } else {
                        0.0
                    }
                }
                Quantity::Displacement => {
                    let c = match h.component.as_deref() {
                        Some("x") => 0,
                        Some("y") => 1,
                        _ => 2,
                    };
                    let g = h
                        .group
                        .as_deref()
                        .and_then(|g| self.model.group(g))
                        .map(|g| &self.model.groups[g]);
                    match g {
                        Some(g) if !g.gridpoints.is_empty() => {
                            let s: f64 = g
                                .gridpoints
                                .iter()
                                .map(|&k| {
                                    self.sub.gp.x[k as usize][c]
                                        - self.model.gridpoints.pos[k as usize][c]
                                })
                                .sum();
                            s / g.gridpoints.len() as f64
                        }
                        _ => 0.0,
                    }
                }
                Quantity::UnbalancedRatio => ratio,
                Quantity::FailedNow | Quantity::FailedPast => {
                    let bit = crate::laws::joint::flags::NAMES
                        .iter()
                        .position(|n| Some(*n) == h.flag.as_deref())
                        .unwrap_or(0);
                    let mut n = 0usize;
                    for k in 0..sc.n_owned {
                        if joint.is_some() && Some(sc.joint[k]) != joint {
                            continue;
                        }
                        let m = if h.quantity == Quantity::FailedNow {
                            sc.state[k].now
                        } else {
                            sc.state[k].past
                        };
                        n += (m >> bit & 1) as usize;
                    }
                    n as f64
                }
            };
            out.push(v);
        }
    }

    /// Runs every stage, writing `history.csv` and `summary.json` into `out`.
    pub fn run(&mut self, out: &Path, progress: Progress) -> Result<Summary> {
        std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
        let mut hist = HistoryWriter::create(&out.join("history.csv"), &self.columns())?;
        let mut transport = Serial;
        let mut row = Vec::with_capacity(self.scenario.history.len());
        let start = Instant::now();
        let mut last_report = start;
        let mut stages = Vec::new();
        let total_fixed: u64 = self.scenario.stages.iter().filter_map(|s| s.steps).sum();
        let mut ratio = f64::NAN;
        for s in 0..self.scenario.stages.len() {
            self.apply_stage(s);
            let stage = self.scenario.stages[s].clone();
            let limit = match (stage.steps, stage.until) {
                (Some(n), _) => n,
                (None, Some(Until::Equilibrium)) => stage.max_steps.unwrap_or(1_000_000),
                _ => 0,
            };
            let target_ratio = stage
                .ratio
                .unwrap_or(self.scenario.mechanics.equilibrium_ratio);
            let mut ended_by = "steps";
            let mut taken = 0u64;
            while taken < limit {
                let record = (taken + 1).is_multiple_of(stage.record_every) || taken + 1 == limit;
                let check = stage.until.is_some() && (taken + 1).is_multiple_of(10);
                let measure = record || check;
                let ub = crate::physics::step(&mut self.sub, &mut transport, measure);
                taken += 1;
                if measure {
                    ratio = ub.ratio();
                    if !ratio.is_finite()
                        || !self
                            .sub
                            .gp
                            .v
                            .iter()
                            .take(16)
                            .all(|v| v.iter().all(|x| x.is_finite()))
                    {
                        return Err(Error::Runtime(format!(
                            "the run became unstable at step {} (stage '{}'): non-finite forces",
                            self.sub.step, stage.name
                        )));
                    }
                }
                let done = check && ratio < target_ratio;
                if record || done {
                    self.record(ratio, &mut row);
                    hist.row(self.sub.step, self.sub.time, &stage.name, &row)?;
                }
                if done {
                    ended_by = "equilibrium";
                    break;
                }
                if progress == Progress::Stderr && taken.is_multiple_of(64) {
                    let now = Instant::now();
                    if now.duration_since(start).as_secs_f64() > 1.0
                        && now.duration_since(last_report).as_secs_f64() > 0.5
                    {
                        last_report = now;
                        let rate = self.sub.step as f64 / now.duration_since(start).as_secs_f64();
                        eprint!(
                            "\r  stage {}/{} '{}': step {}/{}{}  total {}{}  {:.0} steps/s   ",
                            s + 1,
                            self.scenario.stages.len(),
                            stage.name,
                            taken,
                            limit,
                            if stage.until.is_some() {
                                format!(" ratio {ratio:.2e}")
                            } else {
                                String::new()
                            },
                            self.sub.step,
                            if total_fixed > 0 {
                                format!("/{total_fixed}+")
                            } else {
                                String::new()
                            },
                            rate
                        );
                    }
                }
            }
            if stage.until.is_some() && ended_by != "equilibrium" {
                ended_by = "max_steps";
            }
            stages.push(StageSummary {
                name: stage.name.clone(),
                steps: taken,
                ended_by: ended_by.into(),
                ratio,
            });
        }
        hist.flush()?;
        if progress == Progress::Stderr && start.elapsed().as_secs_f64() > 1.0 {
            eprintln!();
        }
        let wall = start.elapsed().as_secs_f64();
        let subs = [&self.sub];
        let (failure_now, failure_past) = summary::failure_counts(&subs);
        let summary = Summary {
            scenario: self.scenario.name.clone(),
            granite_version: env!("CARGO_PKG_VERSION").into(),
            counts: self.counts(),
            steps: self.sub.step,
            time: self.sub.time,
            timestep: self.sub.settings.dt,
            wall_seconds: wall,
            failure_now,
            failure_past,
            joints: self
                .model
                .joints
                .iter()
                .map(summary::JointSummary::of)
                .collect(),
            stages,
            state_hash: format!("{:016x}", summary::state_hash(&subs)),
        };
        let json =
            serde_json::to_string_pretty(&summary).map_err(|e| Error::Runtime(e.to_string()))?;
        let path = out.join("summary.json");
        std::fs::write(&path, json + "\n").map_err(|e| Error::io(&path, e))?;
        let _ = transport.sum(0.0);
        Ok(summary)
    }
}
