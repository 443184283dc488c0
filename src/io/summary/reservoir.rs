//! What a reservoir run reports besides the balances (`summary.json` `fractures` and `seasons`): each
//! fracture disc's open, wet and broken area, aperture, share of the wells' water and damage, from the
//! gathered state; each season's heat injected and recovered above the initial temperature (J) and the
//! cumulative recovery factor, from the fluid totals every stage end carries (`FluidTotals`).

use super::{failure_counts, FluidTotals, StageSummary};
use serde::Serialize;

/// One fracture disc at the end of the run (`summary.json` `fractures`): what of its plane is open to
/// the fluid, how wide, what it took from the wells, and its damage. Sums over the plane's sub-contacts
/// (inside the disc and beyond, where stimulation extended it) and flow nodes; the well's own node is
/// not a fracture's.
#[derive(Clone, Debug, Serialize)]
pub struct FractureSummary {
    /// Name (`disc.name`).
    pub name: String,
    /// The disc's radius (m).
    pub radius: f64,
    /// Area of the disc's sub-contacts (m²): πr² to the zoning's staircase.
    pub disc_area: f64,
    /// Area of the plane's sub-contacts that have broken (m²; `physics::coupling::broken`).
    pub broken_area: f64,
    /// Area of the plane's wet flow nodes (m²).
    pub wet_area: f64,
    /// Area-weighted mean hydraulic aperture of those nodes (m; 0 when none is wet).
    pub mean_aperture: f64,
    /// Volume it received from the wells' nodes (m³): its part of what the injectors put in.
    pub well_inflow: f64,
    /// Volume it gave to the wells' nodes (m³): its part of what the producers took out.
    pub well_outflow: f64,
    /// Its part of what the wells gave all fractures, `well_inflow / Σ well_inflow` (-).
    pub flow_share: f64,
    /// The plane's sub-contacts with each failure flag set now.
    pub failed_now: std::collections::BTreeMap<String, usize>,
    /// The plane's sub-contacts with each failure flag ever set.
    pub failed_past: std::collections::BTreeMap<String, usize>,
}

impl FractureSummary {
    /// Every fracture disc of `model`, from the global state.
    pub fn of(model: &crate::model::Model, state: &crate::domain::subdomain::GlobalState) -> Vec<Self> {
        use crate::domain::ExactSum;
        let sc = &model.subcontacts;
        let plane_of_contact: Vec<u32> =
            model.contacts.a.iter().map(|&(b, f)| model.blocks.poly[b as usize].faces[f as usize].plane_id).collect();
        let net = &model.flow;
        let fl = &state.flow;
        let mut out: Vec<Self> = model
            .fractures
            .iter()
            .map(|fr| {
                let subs: Vec<usize> =
                    (0..sc.node.len()).filter(|&k| plane_of_contact[sc.contact[k] as usize] == fr.plane).collect();
                let states: Vec<_> = subs.iter().map(|&k| state.sc.state[k]).collect();
                let (failed_now, failed_past) = failure_counts(&states);
                let mut disc = ExactSum::default();
                let mut broken = ExactSum::default();
                for &k in &subs {
                    if model.contacts.joint[sc.contact[k] as usize] == fr.joint {
                        disc.add(sc.area[k]);
                    }
                    if crate::physics::coupling::broken(&state.sc.state[k]) {
                        broken.add(sc.area[k]);
                    }
                }
                let (mut wet, mut wb) = (ExactSum::default(), ExactSum::default());
                let (mut inflow, mut outflow) = (ExactSum::default(), ExactSum::default());
                for n in 0..net.pos.len() {
                    if net.wells.contains(&(n as u32)) || crate::model::flow::node_plane(model, net, n) != fr.plane {
                        continue;
                    }
                    inflow.add(fl.well_in[n]);
                    outflow.add(fl.well_out[n]);
                    if fl.wet[n] == crate::physics::coupling::WET {
                        wet.add(net.area[n]);
                        wb.add(net.area[n] * fl.b[n]);
                    }
                }
                let wet_area = wet.value();
                FractureSummary {
                    name: fr.name.clone(),
                    radius: fr.radius,
                    disc_area: disc.value(),
                    broken_area: broken.value(),
                    wet_area,
                    mean_aperture: if wet_area > 0.0 { wb.value() / wet_area } else { 0.0 },
                    well_inflow: inflow.value(),
                    well_outflow: outflow.value(),
                    flow_share: 0.0,
                    failed_now,
                    failed_past,
                }
            })
            .collect();
        let total: f64 = out.iter().map(|f| f.well_inflow).sum();
        if total > 0.0 {
            for f in &mut out {
                f.flow_share = f.well_inflow / total;
            }
        }
        out
    }
}

/// One season: a stage of a `[[cycles]]` repetition (`summary.json` `seasons`). Heats are counted from
/// the initial (reservoir) temperature T₀: what entered is `heat_in − ρ_f c_f T₀ V_in` over the season,
/// what was recovered `heat_out − ρ_f c_f T₀ V_out` — so fluid returned at T₀ carries none.
#[derive(Clone, Debug, Serialize)]
pub struct SeasonSummary {
    /// `stage (cycle N)`.
    pub name: String,
    /// The stage.
    pub stage: String,
    /// The repetition (from 1).
    pub cycle: u64,
    /// Heat injected above T₀ over the season (J).
    pub heat_injected: f64,
    /// Heat recovered above T₀ over the season (J).
    pub heat_recovered: f64,
    /// Heat recovered over heat injected, from the first season to the end of this one (-); absent
    /// while nothing has been injected.
    pub recovery_factor: Option<f64>,
    /// Heat in the store at the season's end: all injected minus all recovered, from the first season (J).
    pub heat_stored: f64,
    /// Volume injected over the season (m³).
    pub fluid_injected: f64,
    /// Volume out through held pressures over the season (m³).
    pub fluid_produced: f64,
}

impl SeasonSummary {
    /// The seasons of `stages` (every stage with `cycle >= 1`), T₀ `t0` (K), `rc` = ρ_f c_f (J/(m³·K)).
    pub fn of(stages: &[StageSummary], t0: f64, rc: f64) -> Vec<Self> {
        let mut out = Vec::new();
        let mut before = FluidTotals::default();
        let (mut sum_in, mut sum_rec) = (0.0, 0.0);
        for s in stages {
            let Some(now) = s.end.fluid else { continue };
            if s.cycle >= 1 {
                let heat_injected = (now.heat_in - before.heat_in) - rc * t0 * (now.v_in - before.v_in);
                let heat_recovered = (now.heat_out - before.heat_out) - rc * t0 * (now.v_out - before.v_out);
                sum_in += heat_injected;
                sum_rec += heat_recovered;
                out.push(SeasonSummary {
                    name: format!("{} (cycle {})", s.name, s.cycle),
                    stage: s.name.clone(),
                    cycle: s.cycle,
                    heat_injected,
                    heat_recovered,
                    recovery_factor: (sum_in > 0.0).then(|| sum_rec / sum_in),
                    heat_stored: sum_in - sum_rec,
                    fluid_injected: now.injected - before.injected,
                    fluid_produced: now.outflow - before.outflow,
                });
            }
            before = now;
        }
        out
    }
}
