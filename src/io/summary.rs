//! `summary.json` and the state hash.
//!
//! `state_hash` is the XXH3-64 of the complete evolving state in global-id order: the clocks and every
//! column declared `HASH` in `domain/subdomain.rs` (the same columns a checkpoint stores), as raw
//! IEEE-754 bits. Any change of any bit changes it (up to hash collisions); constants built from the
//! model and scratch are not part of it.

use crate::domain::Subdomain;
use serde::Serialize;

mod reservoir;
mod state;
pub use reservoir::{FractureSummary, SeasonSummary};
pub use state::{reads, state_hash, StateHasher};

/// Counts of model entities.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Counts {
    /// Blocks.
    pub blocks: usize,
    /// Rigid blocks.
    pub rigid_blocks: usize,
    /// Zones.
    pub zones: usize,
    /// Gridpoints (including rigid-block vertices).
    pub gridpoints: usize,
    /// Contacts.
    pub contacts: usize,
    /// Sub-contacts.
    pub subcontacts: usize,
}

/// How a stage ended.
#[derive(Clone, Debug, Serialize, serde::Deserialize, PartialEq)]
pub struct StageSummary {
    /// Stage name.
    pub name: String,
    /// Repetition within its `[[cycles]]` group (from 1; 0 outside any).
    #[serde(default)]
    pub cycle: u64,
    /// Joint properties this stage changed.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub joints: Vec<crate::scenario::JointChangeSpec>,
    /// Steps taken in the stage.
    pub steps: u64,
    /// `steps`, `equilibrium` or `max_steps`.
    pub ended_by: String,
    /// Last measured unbalanced-force ratio (`null` in JSON if never measured).
    #[serde(deserialize_with = "nan_for_null")]
    pub ratio: f64,
    /// Where the stage ended: the clocks, the fracture length and the failure counts (a phase of a
    /// cyclic schedule).
    #[serde(default)]
    pub end: PhaseEnd,
}

/// The state at the end of a stage (`summary.json` `stages[].end`, also kept in checkpoints).
#[derive(Clone, Debug, Default, Serialize, serde::Deserialize, PartialEq)]
pub struct PhaseEnd {
    /// Mechanical time (s).
    pub time: f64,
    /// Thermal time (s).
    pub thermal_time: f64,
    /// Fluid time of the hydro stages (s).
    pub flow_time: f64,
    /// The first `fracture_length` history column's value at the stage's last row (m); absent without one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fracture_length: Option<f64>,
    /// Sub-contacts with each failure flag set now (all joints).
    pub failed_now: std::collections::BTreeMap<String, u64>,
    /// Sub-contacts with each failure flag ever set (all joints).
    pub failed_ever: std::collections::BTreeMap<String, u64>,
    /// Relaxations inside the stage (a thermal stage's) that stopped at `relax_max_steps` above their
    /// target ratio: the mechanics did not reach equilibrium there.
    #[serde(default)]
    pub relax_unconverged: u64,
    /// The fluid's running totals at the stage's end (runs with flow nodes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fluid: Option<FluidTotals>,
}

/// Running totals of the fluid over every flow node (exact sums), from the start of the run.
#[derive(Clone, Copy, Debug, Default, Serialize, serde::Deserialize, PartialEq)]
pub struct FluidTotals {
    /// Volume injected (m³).
    pub injected: f64,
    /// Volume out through held pressures (m³, net).
    pub outflow: f64,
    /// Heat that entered with fluid (J, enthalpy from 0 K: `ρ_f c_f V T`).
    pub heat_in: f64,
    /// Heat that left with fluid (J, from 0 K).
    pub heat_out: f64,
    /// Volume that entered with `heat_in` (m³).
    pub v_in: f64,
    /// Volume that left with `heat_out` (m³).
    pub v_out: f64,
}

/// Where the wall time of one schedule entry went, on subdomain 0 (`summary.json` `phase_profile`):
/// a profile of this process, not state — a restarted run profiles only the entries it ran, from where
/// it resumed.
#[derive(Clone, Debug, Serialize)]
pub struct PhaseProfile {
    /// Stage name.
    pub stage: String,
    /// Repetition of its `[[cycles]]` group (0 outside any).
    pub cycle: u64,
    /// Steps of the stage's own loop (thermal steps in a thermal stage).
    pub steps: u64,
    /// Relaxations of the mechanics (thermal stages), and the mechanical steps they took in all.
    pub relaxations: u64,
    /// See `relaxations`.
    pub relax_steps: u64,
    /// Thermal step (s; thermal stages, else 0).
    pub thermal_step: f64,
    /// Iterations of the implicit conduction's solves in all (`thermal.scheme = "implicit"`).
    pub thermal_iterations: u64,
    /// Wall seconds of the entry.
    pub wall_seconds: f64,
    /// Its timers (see `stage_seconds`).
    pub seconds: crate::domain::timers::StageTimes,
}

fn nan_for_null<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    let v: Option<f64> = serde::Deserialize::deserialize(d)?;
    Ok(v.unwrap_or(f64::NAN))
}

/// Resolved parameters of one joint definition, as used by the run.
#[derive(Clone, Debug, Serialize)]
pub struct JointSummary {
    /// Name.
    pub name: String,
    /// `cohesive` or `coulomb`.
    pub law: String,
    /// Normal stiffness (Pa/m).
    pub kn: f64,
    /// Shear stiffness (Pa/m).
    pub ks: f64,
    /// Peak opening u_p (m), cohesive only.
    pub u_p: Option<f64>,
    /// Critical opening u_c (m), cohesive only.
    pub u_c: Option<f64>,
}

impl JointSummary {
    /// From a resolved joint definition.
    pub fn of(j: &crate::model::JointDef) -> Self {
        use crate::laws::joint::JointLaw;
        match j.law {
            JointLaw::Cohesive(p) => Self {
                name: j.name.clone(),
                law: "cohesive".into(),
                kn: p.kn,
                ks: p.ks,
                u_p: Some(p.u_p),
                u_c: Some(p.u_c),
            },
            JointLaw::Coulomb(p) => {
                Self { name: j.name.clone(), law: "coulomb".into(), kn: p.kn, ks: p.ks, u_p: None, u_c: None }
            }
        }
    }
}

/// The fluid balance and state at the end of the run (m³, Pa, s).
#[derive(Clone, Debug, Serialize)]
pub struct FlowSummary {
    /// Flow nodes.
    pub nodes: usize,
    /// Pipes.
    pub pipes: usize,
    /// Wet nodes now.
    pub wet: usize,
    /// Simulated fluid time (s).
    pub flow_time: f64,
    /// Volume injected (m³).
    pub injected: f64,
    /// Volume stored in wet nodes since they became wet: aperture change plus compression (m³).
    pub stored: f64,
    /// Volume out through held-pressure nodes (m³).
    pub outflow: f64,
    /// Fluid the nodes held when they became wet, not part of the balance (m³).
    pub seeded: f64,
    /// `(injected − stored − outflow) / max(injected, |stored|, |outflow|)`, exact sums (0 when nothing moved).
    pub balance: f64,
    /// Largest fluid pressure (Pa).
    pub max_pressure: f64,
    /// At the point of `[output] fracture_profile` (the well), when given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub well: Option<WellSummary>,
}

/// The fracture seen from the point of `[output] fracture_profile`.
#[derive(Clone, Debug, Serialize)]
pub struct WellSummary {
    /// Position of the flow node nearest to the point (m).
    pub node: [f64; 3],
    /// Fracture length along the profile's axis (m): the farthest wet node that is neither a source nor
    /// held (the `fracture_length` history quantity).
    pub length: f64,
    /// Fracture radius (m): the straight distance from the profile's point to the farthest wet node that
    /// is neither a source nor held (the `fracture_length` history quantity without a component) — the
    /// radius of a radial fracture grown from the point, to within a flow node's spacing.
    pub radius: f64,
    /// Fluid pressure at the node (Pa).
    pub pressure_well: f64,
    /// Pressure minus the profile's `confining_stress` (Pa).
    pub net_pressure_well: f64,
    /// Hydraulic aperture at the node (m).
    pub width_well: f64,
}

impl FlowSummary {
    /// From the global state (`None` without flow nodes), with the well block for `profile`.
    pub fn of(
        model: &crate::model::Model,
        state: &crate::domain::subdomain::GlobalState,
        profile: Option<&crate::scenario::FractureProfileSpec>,
    ) -> Option<Self> {
        use crate::domain::ExactSum;
        let f = &state.flow;
        if f.p.is_empty() {
            return None;
        }
        let sum = |v: &[f64]| {
            let mut s = ExactSum::default();
            v.iter().for_each(|&x| s.add(x));
            s
        };
        let (inj, sto, out) = (sum(&f.injected), sum(&f.stored), sum(&f.outflow));
        let mut res = inj;
        let mut neg = sto;
        neg.merge(&out);
        res.add(-neg.value());
        let scale = inj.value().abs().max(sto.value().abs()).max(out.value().abs());
        Some(FlowSummary {
            nodes: f.p.len(),
            pipes: model.flow.pipes.len(),
            wet: f.wet.iter().filter(|&&w| w == crate::physics::coupling::WET).count(),
            flow_time: state.flow_time,
            injected: inj.value(),
            stored: sto.value(),
            outflow: out.value(),
            seeded: sum(&f.seeded).value(),
            balance: if scale > 0.0 { res.value() / scale } else { 0.0 },
            max_pressure: f.p.iter().fold(f64::NEG_INFINITY, |m, &p| m.max(p)),
            well: profile.and_then(|fp| {
                let n = crate::io::history::nearest_flow_node(model, fp.point)? as usize;
                let axis = crate::scenario::axis(Some(fp.component.as_str()));
                let origin = crate::model::geometry::Vec3::new(fp.point[0], fp.point[1], fp.point[2]);
                let reach =
                    |axis| crate::physics::flow::fracture_reach(model, f, (0..f.p.len()).map(|k| (k, k)), origin, axis);
                let (length, radius) = (reach(axis), reach(None));
                let x = model.flow.pos[n];
                Some(WellSummary {
                    node: [x.x, x.y, x.z],
                    length,
                    radius,
                    pressure_well: f.p[n],
                    net_pressure_well: f.p[n] - fp.confining_stress,
                    width_well: f.b[n],
                })
            }),
        })
    }
}

/// The heat balance at the end of the run (J), in runs with heat: the rock's, the fluid's
/// (`physics::fluid_heat`) and what passes between them. Exact sums in global order.
#[derive(Clone, Debug, Serialize)]
pub struct HeatSummary {
    /// Heat stored in the rock since the start, `Σ C·(T − T_0)` over the gridpoints (J; with
    /// `capacity_scaling` the scaled capacities, so not a physical balance).
    pub rock_stored: f64,
    /// Heat that entered the rock through its thermal boundary conditions (J).
    pub boundary: f64,
    /// Heat the fluid gave to the rock (J).
    pub exchanged: f64,
    /// Heat in the fluid now, `Σ ρ_f·c_f·M·T_f` (J, enthalpy from 0 K).
    pub fluid_stored: f64,
    /// Heat that entered with fluid: injected, or drawn in at a held pressure (J, from 0 K).
    pub injected: f64,
    /// Heat that left with the fluid at held pressures (J, from 0 K).
    pub out: f64,
    /// Heat of the content of nodes made wet at once (J, from 0 K).
    pub seeded: f64,
    /// `(rock_stored − boundary − exchanged) / max(|terms|)` (0 when every term is below 1e-12 of the
    /// heat content from 0 K: nothing moved).
    pub rock_balance: f64,
    /// `(fluid_stored − injected − seeded + out + exchanged) / max(|terms|)` (0 when nothing moved).
    pub fluid_balance: f64,
}

impl HeatSummary {
    /// From the global state.
    pub fn of(model: &crate::model::Model, state: &crate::domain::subdomain::GlobalState) -> Self {
        use crate::domain::ExactSum;
        let (gp, f) = (&state.gp, &state.flow);
        let sum = |it: &mut dyn Iterator<Item = f64>| {
            let mut s = ExactSum::default();
            it.for_each(|x| s.add(x));
            s.value()
        };
        let rc = crate::physics::coupling::capacity(&model.fluid);
        let rock_stored = sum(&mut (0..gp.temp.len()).map(|g| gp.capacity[g] * (gp.temp[g] - gp.t0[g])));
        let boundary = sum(&mut gp.heat_bc.iter().copied());
        let exchanged = sum(&mut f.heat_x.iter().copied());
        let fluid_stored = sum(&mut (0..f.tf.len()).map(|i| rc * f.mf[i] * f.tf[i]));
        let injected = sum(&mut f.heat_in.iter().copied());
        let out = sum(&mut f.heat_out.iter().copied());
        let seeded = sum(&mut f.heat_seed.iter().copied());
        // Heat content from 0 K: below 1e-12 of it, nothing has moved.
        let content = sum(&mut (0..gp.temp.len()).map(|g| gp.capacity[g] * gp.temp[g])) + fluid_stored;
        let rel = |terms: &[f64]| {
            let scale = terms.iter().fold(0.0f64, |m, t| m.max(t.abs()));
            let mut s = ExactSum::default();
            terms.iter().for_each(|&t| s.add(t));
            if scale > 1e-12 * content {
                s.value() / scale
            } else {
                0.0
            }
        };
        HeatSummary {
            rock_stored,
            boundary,
            exchanged,
            fluid_stored,
            injected,
            out,
            seeded,
            rock_balance: rel(&[rock_stored, -boundary, -exchanged]),
            fluid_balance: rel(&[fluid_stored, -injected, -seeded, out, exchanged]),
        }
    }
}

/// Minimum, maximum and mean temperature of the gridpoints of deformable blocks (K).
#[derive(Clone, Debug, Serialize)]
pub struct TemperatureSummary {
    /// Minimum (K).
    pub min: f64,
    /// Maximum (K).
    pub max: f64,
    /// Mean over gridpoints (K).
    pub mean: f64,
}

impl TemperatureSummary {
    /// From the global state, in global order.
    pub fn of(model: &crate::model::Model, state: &crate::domain::subdomain::GlobalState) -> Self {
        let (mut min, mut max, mut sum, mut n) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0usize);
        for (g, &t) in state.gp.temp.iter().enumerate() {
            if model.blocks.body[model.gp_block(g) as usize] != crate::model::NONE {
                continue;
            }
            min = min.min(t);
            max = max.max(t);
            sum += t;
            n += 1;
        }
        if n == 0 {
            return Self { min: f64::NAN, max: f64::NAN, mean: f64::NAN };
        }
        Self { min, max, mean: sum / n as f64 }
    }
}

/// How the model was split.
#[derive(Clone, Debug, Serialize)]
pub struct SubdomainSummary {
    /// Subdomains used.
    pub count: usize,
    /// Subdomains asked for (`--threads`); more than the model can hold are clamped.
    pub requested: usize,
    /// Owned gridpoints per subdomain.
    pub owned_gridpoints: Vec<usize>,
    /// Ghost gridpoints per subdomain.
    pub ghost_gridpoints: Vec<usize>,
    /// Owned zones per subdomain.
    pub owned_zones: Vec<usize>,
    /// Ghost zones per subdomain (computed again there with `ghost_forces = "compute"`; held, their
    /// forces received, with `"receive"`).
    pub ghost_zones: Vec<usize>,
    /// Owned sub-contacts per subdomain.
    pub owned_subcontacts: Vec<usize>,
    /// Ghost sub-contacts per subdomain.
    pub ghost_subcontacts: Vec<usize>,
    /// Gridpoints sent per step by each subdomain (6 numbers each).
    pub halo_sent: Vec<usize>,
    /// How the ghost zones' corner forces reach the gridpoints they act on (`mechanics.ghost_zones`
    /// as run): `"compute"` (each subdomain computes its ghost zones) or `"receive"` (their owners
    /// send them, `forces_sent` corner forces of 3 numbers per step and subdomain).
    pub ghost_forces: &'static str,
    /// Corner forces sent per step by each subdomain with `ghost_forces = "receive"` (empty otherwise).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub forces_sent: Vec<usize>,
    /// Work per subdomain: zones + sub-contacts computed.
    pub cost: Vec<u64>,
    /// Max over mean cost.
    pub imbalance: f64,
    /// Ghost over owned gridpoints, over all subdomains.
    pub halo_fraction: f64,
    /// Time in each stage of the step, per subdomain (s): where the imbalance goes.
    pub stage_seconds: Vec<crate::domain::timers::StageTimes>,
}

/// What the summary reports of one subdomain: its id, owned and total (owned + ghost) counts of
/// gridpoints, zones and sub-contacts, and its stage timers. Taken from the subdomain, or sent by its
/// rank as words under MPI.
#[derive(Clone, Copy, Debug, Default)]
pub struct SubdomainRecord {
    /// Subdomain id.
    pub id: usize,
    /// Gridpoints owned and held.
    pub gp: [usize; 2],
    /// Zones owned and held.
    pub zones: [usize; 2],
    /// Sub-contacts owned and held.
    pub sc: [usize; 2],
    /// Gridpoints sent per halo exchange (to every neighbour, summed).
    pub halo_sent: usize,
    /// Corner forces sent per step by the force round (`domain::forces`), `None` without one.
    pub forces_sent: Option<usize>,
    /// Wall seconds per stage of the step.
    pub timers: crate::domain::timers::StageTimes,
}

impl SubdomainRecord {
    /// Words of [`SubdomainRecord::to_words`].
    pub const WORDS: usize = 9 + crate::domain::timers::StageTimes::N;

    /// The record of a subdomain of `dec`, one of those planned here.
    pub fn of(s: &Subdomain, dec: &crate::domain::plan::Decomposition) -> Self {
        let plan = dec.halo(crate::domain::Entity::Gridpoint).and_then(|h| h.part(s.id as usize));
        Self {
            id: s.id as usize,
            gp: [s.gp.n_owned, s.gp.global.len()],
            zones: [s.zones.n_owned, s.zones.global.len()],
            sc: [s.sc.n_owned, s.sc.global.len()],
            halo_sent: plan.map(|h| h.sends.iter().map(|s| s.1.len()).sum()).unwrap_or(0),
            forces_sent: s.round.as_ref().map(|r| r.sends.iter().map(|s| s.1.len()).sum()),
            timers: s.timers,
        }
    }

    /// As words (counts exactly, as `u64` bit patterns; then the timers).
    pub fn to_words(&self) -> [f64; Self::WORDS] {
        let w = |n: usize| f64::from_bits(n as u64);
        let mut out = [0.0; Self::WORDS];
        out[..9].copy_from_slice(&[
            w(self.id),
            w(self.gp[0]),
            w(self.gp[1]),
            w(self.zones[0]),
            w(self.zones[1]),
            w(self.sc[0]),
            w(self.sc[1]),
            w(self.halo_sent),
            // None as all ones: a count cannot reach it.
            w(self.forces_sent.unwrap_or(usize::MAX)),
        ]);
        out[9..].copy_from_slice(&self.timers.to_words());
        out
    }

    /// The record of [`SubdomainRecord::to_words`].
    pub fn from_words(w: &[f64]) -> Self {
        let n = |k: usize| w[k].to_bits() as usize;
        Self {
            id: n(0),
            gp: [n(1), n(2)],
            zones: [n(3), n(4)],
            sc: [n(5), n(6)],
            halo_sent: n(7),
            forces_sent: Some(n(8)).filter(|&k| k != usize::MAX),
            timers: crate::domain::timers::StageTimes::from_words(&w[9..]),
        }
    }
}

impl SubdomainSummary {
    /// From a decomposition and the records of its subdomains (in subdomain order).
    pub fn of(dec: &crate::domain::plan::Decomposition, subs: &[SubdomainRecord]) -> Self {
        let cost: Vec<u64> = subs.iter().map(|s| (s.zones[1] + s.sc[1]) as u64).collect();
        let max = cost.iter().copied().max().unwrap_or(0) as f64;
        let mean = cost.iter().sum::<u64>() as f64 / cost.len().max(1) as f64;
        Self {
            count: subs.len(),
            requested: dec.requested.max(1),
            owned_gridpoints: subs.iter().map(|s| s.gp[0]).collect(),
            ghost_gridpoints: subs.iter().map(|s| s.gp[1] - s.gp[0]).collect(),
            owned_zones: subs.iter().map(|s| s.zones[0]).collect(),
            ghost_zones: subs.iter().map(|s| s.zones[1] - s.zones[0]).collect(),
            owned_subcontacts: subs.iter().map(|s| s.sc[0]).collect(),
            ghost_subcontacts: subs.iter().map(|s| s.sc[1] - s.sc[0]).collect(),
            halo_sent: subs.iter().map(|s| s.halo_sent).collect(),
            ghost_forces: if subs.iter().any(|s| s.forces_sent.is_some()) { "receive" } else { "compute" },
            forces_sent: subs.iter().filter_map(|s| s.forces_sent).collect(),
            cost,
            imbalance: if mean > 0.0 { max / mean } else { 1.0 },
            // Ghosts over owned gridpoints, summed over subdomains.
            halo_fraction: {
                let owned: usize = subs.iter().map(|s| s.gp[0]).sum();
                let ghosts: usize = subs.iter().map(|s| s.gp[1] - s.gp[0]).sum();
                if owned == 0 {
                    0.0
                } else {
                    ghosts as f64 / owned as f64
                }
            },
            stage_seconds: subs.iter().map(|s| s.timers).collect(),
        }
    }
}

/// The gridpoint a point history column records.
#[derive(Clone, Debug, Serialize)]
pub struct HistoryPoint {
    /// History column.
    pub column: String,
    /// Global gridpoint id.
    pub gridpoint: u32,
    /// Its reference position (m).
    pub position: [f64; 3],
    /// Its distance from the point asked for (m).
    pub distance: f64,
}

/// How a run was made: what `summary.json` records so that it can be repeated.
#[derive(Clone, Debug, Default, Serialize)]
pub struct RunRecord {
    /// The command line (empty when run through the library without one).
    pub command_line: Vec<String>,
    /// The `--set KEY=VALUE` overrides, as given.
    pub overrides: Vec<String>,
    /// Subdomain threads asked for (per rank).
    pub threads: usize,
    /// MPI ranks (1 without MPI).
    pub ranks: usize,
    /// The checkpoint a restart continued from, if it was one.
    pub restart: Option<RestartRecord>,
    /// The git commit the binary was built from (`-modified` when tracked files differed from it at
    /// build time); absent for a build outside a git checkout.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub source_commit: Option<String>,
    /// When the run started, UTC, `YYYY-MM-DDThh:mm:ssZ`.
    pub date: String,
}

/// The commit of [`RunRecord::source_commit`], set by `build.rs`.
pub const SOURCE_COMMIT: Option<&str> = option_env!("GRANITE_SOURCE_COMMIT");

/// `t` (seconds since 1970-01-01 UTC) as `YYYY-MM-DDThh:mm:ssZ`. The civil date from the day count is
/// the proleptic-Gregorian algorithm of H. Hinnant's `civil_from_days`; a dozen lines, where a date crate
/// would be a dependency for one timestamp.
pub fn utc_date(t: u64) -> String {
    let (days, secs) = ((t / 86_400) as i64, t % 86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z", secs / 3600, secs / 60 % 60, secs % 60)
}

/// Where a restart came from.
#[derive(Clone, Debug, Serialize)]
pub struct RestartRecord {
    /// The checkpoint file.
    pub checkpoint: String,
    /// Its step.
    pub step: u64,
    /// `continued` (the rows before the checkpoint kept), or why the history starts at the checkpoint.
    pub history: String,
    /// On MPI ranks: the rows of the checkpoint each rank read (its subdomains' owned and halo rows,
    /// every entity kind), against `rows_in_file`; absent for a threaded run, which reads them all.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rows_read_per_rank: Option<Vec<u64>>,
    /// The rows of every entity kind in the checkpoint (with `rows_read_per_rank`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rows_in_file: Option<u64>,
}

/// The run summary.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// granite version.
    pub granite_version: String,
    /// Counts.
    pub counts: Counts,
    /// Total steps.
    pub steps: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Mechanical time step (s).
    pub timestep: f64,
    /// Wall-clock seconds of the run (stepping, recording, thread start-up).
    pub wall_seconds: f64,
    /// Wall-clock seconds inside the step loop of subdomain 0.
    pub stepping_seconds: f64,
    /// Time in each stage of the step, subdomain 0 (s).
    pub stage_seconds: crate::domain::timers::StageTimes,
    /// Sub-contacts with each failure flag set now.
    pub failure_now: std::collections::BTreeMap<String, usize>,
    /// Sub-contacts with each failure flag ever set.
    pub failure_past: std::collections::BTreeMap<String, usize>,
    /// Subdomains.
    pub subdomains: SubdomainSummary,
    /// Temperatures of the deformable gridpoints (K).
    pub temperature: TemperatureSummary,
    /// Simulated time of the thermal steps (s).
    pub thermal_time: f64,
    /// The fluid in the joints (absent without flow nodes).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub flow: Option<FlowSummary>,
    /// The fracture discs (`model.cuts.N.disc`), when there are any.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub fractures: Vec<FractureSummary>,
    /// The seasons: every stage of a `[[cycles]]` repetition, in runs with flow nodes.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub seasons: Vec<SeasonSummary>,
    /// The heat balance of rock and fluid (runs with heat only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heat: Option<HeatSummary>,
    /// Joint definitions as resolved (derived stiffness and openings).
    pub joints: Vec<JointSummary>,
    /// Stages.
    pub stages: Vec<StageSummary>,
    /// The `until` stage (with its cycle, if in one) that reached its `max_steps` above its ratio and
    /// ended the run (`on_limit = "stop"`, the default): the stages after it did not run, and `granite
    /// run` exits with code 3. Absent when the schedule ran to its end.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stopped_at: Option<String>,
    /// Where each entry's wall time went ([`PhaseProfile`]; this process's entries only).
    pub phase_profile: Vec<PhaseProfile>,
    /// Hash of the complete evolving state, 16 hex digits (see [`state_hash`]).
    pub state_hash: String,
    /// How the run was made.
    pub run: RunRecord,
    /// The gridpoints the point history columns record.
    pub history_points: Vec<HistoryPoint>,
    /// The files of the run directory this run wrote or continued (`scenario.toml`, `history.csv`,
    /// `profile.csv`, `fracture.csv`), each with the xxh3-64 digest of its bytes as 16 hex digits
    /// ([`file_digest`]): `granite validate --reuse` reuses a run only while every one still matches.
    pub outputs: std::collections::BTreeMap<String, String>,
}

/// The xxh3-64 digest of the regular file at `path`, as 16 hex digits (`Summary::outputs`).
pub fn file_digest(path: &std::path::Path) -> crate::error::Result<String> {
    let bytes = crate::io::read_regular(path)?;
    Ok(format!("{:016x}", xxhash_rust::xxh3::xxh3_64(&bytes)))
}

/// Failure-flag counts `(now, past)` over the sub-contacts of a state (in global order: each once).
pub fn failure_counts(
    states: &[crate::laws::joint::JointState],
) -> (std::collections::BTreeMap<String, usize>, std::collections::BTreeMap<String, usize>) {
    use crate::laws::joint::flags::NAMES;
    let mut now = std::collections::BTreeMap::new();
    let mut past = std::collections::BTreeMap::new();
    for (bit, name) in NAMES.iter().enumerate() {
        let n = states.iter().filter(|st| st.now >> bit & 1 == 1).count();
        let p = states.iter().filter(|st| st.past >> bit & 1 == 1).count();
        now.insert(name.to_string(), n);
        past.insert(name.to_string(), p);
    }
    (now, past)
}

#[cfg(test)]
mod date_tests {
    #[test]
    fn utc_dates_of_known_instants() {
        assert_eq!(super::utc_date(0), "1970-01-01T00:00:00Z");
        assert_eq!(super::utc_date(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(super::utc_date(1_798_000_000), "2026-12-23T04:26:40Z");
        assert_eq!(super::utc_date(4_107_542_399), "2100-02-28T23:59:59Z");
    }
}
