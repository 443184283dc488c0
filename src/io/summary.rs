//! `summary.json` and the state hash.
//!
//! `state_hash` is the XXH3-64 of the complete mechanical state in global-id order: step and time, every
//! gridpoint's position and velocity, every zone's stress, every sub-contact's joint state, every rigid
//! body's position, velocity, angular velocity and rotation, as raw IEEE-754 bits. Any change of any bit
//! changes it (up to hash collisions); scratch buffers are not part of it.

use crate::domain::Subdomain;
use serde::Serialize;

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
    /// Steps taken in the stage.
    pub steps: u64,
    /// `steps`, `equilibrium` or `max_steps`.
    pub ended_by: String,
    /// Last measured unbalanced-force ratio (`null` in JSON if never measured).
    #[serde(deserialize_with = "nan_for_null")]
    pub ratio: f64,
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
        use crate::model::JointLaw;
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
        for (g, &t) in state.gp_temp.iter().enumerate() {
            if model.blocks.body[model.gridpoints.block[g] as usize] != crate::model::NONE {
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
    /// Ghost zones (computed redundantly) per subdomain.
    pub ghost_zones: Vec<usize>,
    /// Owned sub-contacts per subdomain.
    pub owned_subcontacts: Vec<usize>,
    /// Ghost sub-contacts per subdomain.
    pub ghost_subcontacts: Vec<usize>,
    /// Gridpoints sent per step by each subdomain (6 numbers each).
    pub halo_sent: Vec<usize>,
    /// Work per subdomain: zones + sub-contacts computed.
    pub cost: Vec<u64>,
    /// Max over mean cost.
    pub imbalance: f64,
    /// Ghost over owned gridpoints, over all subdomains.
    pub halo_fraction: f64,
    /// Time in each stage of the step, per subdomain (s): where the imbalance goes.
    pub stage_seconds: Vec<crate::physics::StageTimes>,
}

impl SubdomainSummary {
    /// From a decomposition and its subdomains.
    pub fn of(dec: &crate::domain::plan::Decomposition, subs: &[&Subdomain]) -> Self {
        let cost: Vec<u64> = subs.iter().map(|s| (s.zones.global.len() + s.sc.global.len()) as u64).collect();
        let max = cost.iter().copied().max().unwrap_or(0) as f64;
        let mean = cost.iter().sum::<u64>() as f64 / cost.len().max(1) as f64;
        Self {
            count: subs.len(),
            requested: dec.requested.max(1),
            owned_gridpoints: subs.iter().map(|s| s.gp.n_owned).collect(),
            ghost_gridpoints: subs.iter().map(|s| s.gp.global.len() - s.gp.n_owned).collect(),
            owned_zones: subs.iter().map(|s| s.zones.n_owned).collect(),
            ghost_zones: subs.iter().map(|s| s.zones.global.len() - s.zones.n_owned).collect(),
            owned_subcontacts: subs.iter().map(|s| s.sc.n_owned).collect(),
            ghost_subcontacts: subs.iter().map(|s| s.sc.global.len() - s.sc.n_owned).collect(),
            halo_sent: (0..subs.len())
                .map(|p| dec.halo.parts.get(p).map(|h| h.sends.iter().map(|s| s.1.len()).sum()).unwrap_or(0))
                .collect(),
            cost,
            imbalance: if mean > 0.0 { max / mean } else { 1.0 },
            halo_fraction: dec.halo.halo_fraction(),
            stage_seconds: subs.iter().map(|s| s.timers).collect(),
        }
    }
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
    pub stage_seconds: crate::physics::StageTimes,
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
    /// Joint definitions as resolved (derived stiffness and openings).
    pub joints: Vec<JointSummary>,
    /// Stages.
    pub stages: Vec<StageSummary>,
    /// Hash of the mechanical state, 16 hex digits.
    pub state_hash: String,
}

/// Failure-flag counts `(now, past)` over the owned sub-contacts of all subdomains.
pub fn failure_counts(
    subs: &[&Subdomain],
) -> (std::collections::BTreeMap<String, usize>, std::collections::BTreeMap<String, usize>) {
    use crate::laws::joint::flags::NAMES;
    let mut now = std::collections::BTreeMap::new();
    let mut past = std::collections::BTreeMap::new();
    for (bit, name) in NAMES.iter().enumerate() {
        let mut n = 0;
        let mut p = 0;
        for s in subs {
            for st in &s.sc.state[..s.sc.n_owned] {
                n += (st.now >> bit & 1) as usize;
                p += (st.past >> bit & 1) as usize;
            }
        }
        now.insert(name.to_string(), n);
        past.insert(name.to_string(), p);
    }
    (now, past)
}

fn order(global: &[u32], n_owned: usize) -> Vec<(u32, usize)> {
    let mut v: Vec<(u32, usize)> = global[..n_owned].iter().enumerate().map(|(i, &g)| (g, i)).collect();
    v.sort_unstable();
    v
}

/// Hash of the state of all subdomains, in global-id order (independent of the partition).
pub fn state_hash(subs: &[&Subdomain]) -> u64 {
    let mut h = xxhash_rust::xxh3::Xxh3::new();
    let mut put = |x: f64| h.update(&x.to_bits().to_le_bytes());
    let first = subs[0];
    put(first.step as f64);
    put(first.time);
    let mut entries: Vec<(u32, usize, usize)> = Vec::new();
    let collect = |entries: &mut Vec<(u32, usize, usize)>, f: &dyn Fn(&Subdomain) -> (&[u32], usize)| {
        entries.clear();
        for (si, s) in subs.iter().enumerate() {
            let (g, n) = f(s);
            entries.extend(order(g, n).into_iter().map(|(gid, i)| (gid, si, i)));
        }
        entries.sort_unstable();
    };
    collect(&mut entries, &|s| (&s.gp.global, s.gp.n_owned));
    for &(_, si, i) in &entries {
        let s = subs[si];
        for a in 0..3 {
            put(s.gp.x[i][a]);
            put(s.gp.v[i][a]);
        }
    }
    collect(&mut entries, &|s| (&s.zones.global, s.zones.n_owned));
    for &(_, si, i) in &entries {
        for c in subs[si].zones.stress[i] {
            put(c);
        }
    }
    collect(&mut entries, &|s| (&s.sc.global, s.sc.n_owned));
    for &(_, si, i) in &entries {
        let st = &subs[si].sc.state[i];
        for x in [st.u_n, st.s[0], st.s[1], st.sigma_n, st.tau[0], st.tau[1], st.delta_m, st.u_dil] {
            put(x);
        }
        put(f64::from(st.broken as u8) + 2.0 * f64::from(st.now) + 512.0 * f64::from(st.past));
    }
    collect(&mut entries, &|s| (&s.bodies.global, s.bodies.n_owned));
    for &(_, si, i) in &entries {
        let b = &subs[si].bodies;
        for v in [b.x[i], b.v[i], b.w[i], b.rot[i]] {
            for a in 0..3 {
                put(v[a]);
            }
        }
    }
    h.digest()
}
