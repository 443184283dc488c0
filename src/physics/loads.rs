//! Boundary conditions of a stage, applied to one subdomain's entities: held velocity components,
//! tractions and pressures on boundary faces (N, shared a third to each triangle corner), held
//! temperatures, heat fluxes and convection (W, likewise); injection rates (m³/s, shared by node area)
//! and held pressures (Pa) at the flow nodes of a group. A stage's servo (`scenario::ServoSpec`) holds its
//! group's component here ([`hold_component`]) at the velocity `run::kinds` sets every step, from rest, and
//! measures the group's displacement ([`group_displacement`]).
//!
//! Conditions persist into later stages until changed. `free` releases held components and keeps the
//! velocity they had (a released block keeps its momentum); with `stop = true` it also sets the released
//! components to zero (and a fully released body's rotation). Mechanical loads: a group carries at most one
//! traction and one pressure; they add (a traction `t` and a pressure `p` give `t·A − p·n·A` per face,
//! `n` the outward normal, tension positive); a later `traction` on the group replaces its earlier
//! traction, a later `pressure` its earlier pressure, and `free` removes both. Thermal loads: one flux
//! and one convection per group, likewise; `insulated` removes both and the held temperature. Two
//! entries of one kind on one group in the same stage are refused by validation (ambiguous).
//!
//! The applied loads are rebuilt from every group's current loads in group then face order, so a
//! gridpoint's load is the same sum in the same order in every decomposition.

use crate::domain::subdomain::GridpointFields;
use crate::domain::{ExactSum, Subdomain};
use crate::model::geometry::Vec3;
use crate::model::Model;
use crate::scenario::{ApplyKind, StageSpec};

/// A boundary triangle corner held here: `(local gridpoint, block, face, triangle area, consistent
/// point)`, the point `(2x_i + x_j + x_k)/4` where a linear traction takes the corner's share
/// `∫ N_i t dA = A/3·t(point)`.
type Corner = (usize, u32, u32, f64, Vec3);

/// The loads each group carries now.
#[derive(Clone, Debug)]
pub struct Loads {
    traction: Vec<Option<Vec3>>,
    /// Whether the group's traction is the in-situ stress field's (`in_situ`, then `traction` is None).
    in_situ: Vec<bool>,
    pressure: Vec<Option<f64>>,
    flux: Vec<Option<f64>>,
    convection: Vec<Option<(f64, f64)>>,
    /// Traction and pressure before the current stage changed them, for ramps.
    before: Vec<(Option<Vec3>, Option<f64>)>,
    /// Ramp of each group's traction and pressure: steps from the start of the stage that set them.
    ramp: Vec<Option<u64>>,
    /// Corners of each group's boundary triangles held here, found once (no allocation per step).
    corners: Vec<Option<Vec<Corner>>>,
}

impl Loads {
    /// No loads on any of `groups` groups.
    pub fn new(groups: usize) -> Self {
        Self {
            traction: vec![None; groups],
            in_situ: vec![false; groups],
            pressure: vec![None; groups],
            flux: vec![None; groups],
            convection: vec![None; groups],
            before: vec![(None, None); groups],
            ramp: vec![None; groups],
            corners: vec![None; groups],
        }
    }

    /// Whether a ramp is still rising at step `stage_step` (from 0) of the stage.
    pub fn ramping(&self, stage_step: u64) -> bool {
        self.ramp.iter().flatten().any(|&n| stage_step + 1 < n)
    }
}

/// Per-subdomain view of the groups: local gridpoints and local bodies of each.
#[derive(Clone, Debug, Default)]
pub struct LocalGroups {
    /// Local gridpoints (owned and ghost) of each group.
    pub gp: Vec<Vec<u32>>,
    /// Local bodies of each group.
    pub bodies: Vec<Vec<u32>>,
    /// Local flow nodes (owned and ghost: every subdomain steps the whole network) of each group —
    /// those of the sub-contacts whose gridpoint is in it — with each node's share of the group's
    /// flow-node area (for injection rates).
    pub flow: Vec<Vec<(u32, f64)>>,
}

impl LocalGroups {
    /// The groups of `model` as seen by `sub`.
    pub fn of(model: &Model, sub: &Subdomain) -> Self {
        LocalGroups {
            gp: model
                .groups
                .iter()
                .map(|g| g.gridpoints.iter().filter_map(|&k| sub.local_gridpoint(k).map(|l| l as u32)).collect())
                .collect(),
            bodies: model
                .groups
                .iter()
                .map(|g| g.bodies.iter().filter_map(|&b| sub.local_body(b).map(|l| l as u32)).collect())
                .collect(),
            flow: (0..model.groups.len())
                .map(|g| {
                    let nodes = crate::model::flow::group_nodes(model, g);
                    let total: f64 = nodes.iter().map(|&n| model.flow.area[n as usize]).sum();
                    let fl = &sub.flow;
                    nodes
                        .iter()
                        .filter_map(|&n| {
                            let l = fl.local(n)?;
                            Some((l as u32, model.flow.area[n as usize] / total))
                        })
                        .collect()
                })
                .collect(),
        }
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

/// Applies the boundary conditions of `stage` to `sub` (they persist into later stages), with the loads
/// of ramps at step `stage_step` of the stage (0 at its start; more when a restart resumes inside it).
/// With `replay` (a restart rebuilding the conditions of the entries before its own), only the conditions
/// are set: the state they once changed — held temperatures and pressures written into the field,
/// velocities stopped, flow nodes made wet — is the checkpoint's and is left alone.
pub fn apply_stage(
    model: &Model,
    stage: &StageSpec,
    sub: &mut Subdomain,
    groups: &LocalGroups,
    loads: &mut Loads,
    stage_step: u64,
    replay: bool,
) {
    // Ramps belong to the stage that sets them.
    for gi in 0..loads.ramp.len() {
        loads.ramp[gi] = None;
        loads.before[gi] = (loads.traction[gi], loads.pressure[gi]);
    }
    for a in &stage.apply {
        let Some(gi) = model.group(&a.group) else {
            continue;
        };
        let gp = &mut sub.gp;
        let bodies = &mut sub.bodies;
        match a.kind {
            ApplyKind::Fixed | ApplyKind::Free => {
                // Fixed holds the components at zero velocity; free releases them and removes the loads.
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
                if !fixed && a.stop == Some(true) && !replay {
                    for c in (0..3).filter(|c| mask & (1 << c) != 0) {
                        for &k in &groups.gp[gi] {
                            gp.v[k as usize][c] = 0.0;
                        }
                        for &k in &groups.bodies[gi] {
                            bodies.v[k as usize][c] = 0.0;
                        }
                    }
                    for &k in &groups.bodies[gi] {
                        if mask == 0b111 {
                            bodies.w[k as usize] = Vec3::zeros();
                        }
                        bodies.ke[k as usize] = 0.0;
                    }
                }
                if !fixed {
                    loads.traction[gi] = None;
                    loads.in_situ[gi] = false;
                    loads.pressure[gi] = None;
                }
            }
            ApplyKind::Velocity => {
                let vals = [a.x, a.y, a.z];
                hold(&mut gp.fix, &mut gp.vfix, &groups.gp[gi], vals);
                hold(&mut bodies.fix, &mut bodies.vfix, &groups.bodies[gi], vals);
            }
            ApplyKind::Traction => {
                if let Ok(t) = a.traction() {
                    loads.traction[gi] = Some(Vec3::new(t[0], t[1], t[2]));
                    loads.in_situ[gi] = false;
                    loads.ramp[gi] = a.ramp.or(loads.ramp[gi]);
                }
            }
            ApplyKind::InSitu => {
                loads.traction[gi] = None;
                loads.in_situ[gi] = true;
            }
            ApplyKind::Pressure => {
                if let Ok(p) = a.pressure() {
                    loads.pressure[gi] = Some(p);
                    loads.ramp[gi] = a.ramp.or(loads.ramp[gi]);
                }
            }
            ApplyKind::Temperature => {
                if let Ok(t) = a.pressure() {
                    for &k in &groups.gp[gi] {
                        let k = k as usize;
                        gp.tfix[k] = true;
                        gp.tfix_val[k] = t;
                        if !replay {
                            // The heat this takes or gives is the boundary's (heat balance).
                            gp.heat_bc[k] += gp.capacity[k] * (t - gp.temp[k]);
                            gp.temp[k] = t;
                        }
                    }
                }
            }
            ApplyKind::HeatFlux => {
                if let Ok(q) = a.pressure() {
                    loads.flux[gi] = Some(q);
                }
            }
            ApplyKind::Convection => {
                if let (Ok(t), Some(h)) = (a.pressure(), a.h) {
                    loads.convection[gi] = Some((h, t));
                }
            }
            ApplyKind::Insulated => {
                for &k in &groups.gp[gi] {
                    gp.tfix[k as usize] = false;
                }
                loads.flux[gi] = None;
                loads.convection[gi] = None;
            }
            ApplyKind::Injection | ApplyKind::FluidPressure | ApplyKind::FluidFree => {
                let v = a.pressure().unwrap_or(0.0);
                let fl = &mut sub.flow;
                for &(l, share) in &groups.flow[gi] {
                    let l = l as usize;
                    match a.kind {
                        ApplyKind::Injection | ApplyKind::FluidPressure => {
                            if fl.wet[l] != crate::physics::coupling::WET && !replay {
                                // Made wet at once: it starts with the fluid its volume holds.
                                let volume = fl.area[l] * fl.b[l] - fl.fill[l];
                                crate::physics::flow::seed(fl, l, volume, &model.fluid);
                            }
                            if let Some(t) = a.temperature {
                                fl.t_in[l] = t;
                            }
                            // A node either injects or is held at a pressure: each kind replaces
                            // the other, so that a stage's injection is never lost under the
                            // pressure an earlier stage held there (nor a held pressure fed).
                            if a.kind == ApplyKind::Injection {
                                fl.q_src[l] = v * share;
                                fl.pfix[l] = false;
                            } else {
                                fl.q_src[l] = 0.0;
                                fl.pfix[l] = true;
                                fl.pfix_val[l] = v;
                                if !replay {
                                    fl.p[l] = v;
                                }
                            }
                        }
                        _ => {
                            fl.pfix[l] = false;
                            fl.q_src[l] = 0.0;
                        }
                    }
                }
            }
        }
    }
    if let Some(sv) = &stage.servo {
        // The servo's platen starts at rest (the servo sets its velocity from the first step on:
        // `run::kinds`); replayed, a servo stage leaves it at rest, held, as the stage ended.
        if let Some(gi) = model.group(&sv.group) {
            hold_component(sub, groups, gi, sv.axis(), 0.0);
        }
    }
    rebuild(model, sub, loads, stage_step);
}

/// Holds component `c` of group `gi`'s gridpoints and rigid bodies at velocity `v` (m/s): a servo's
/// platen.
pub fn hold_component(sub: &mut Subdomain, groups: &LocalGroups, gi: usize, c: usize, v: f64) {
    let mut vals = [None; 3];
    vals[c] = Some(v);
    hold(&mut sub.gp.fix, &mut sub.gp.vfix, &groups.gp[gi], vals);
    hold(&mut sub.bodies.fix, &mut sub.bodies.vfix, &groups.bodies[gi], vals);
}

/// This subdomain's part of group `gi`'s mean displacement along `c` from the model's reference
/// positions: the sum over its owned gridpoints (m) and their count — the `displacement` history
/// quantity's terms.
pub fn group_displacement(
    model: &Model,
    sub: &Subdomain,
    groups: &LocalGroups,
    gi: usize,
    c: usize,
) -> (ExactSum, u64) {
    let (mut sum, mut n) = (ExactSum::default(), 0);
    for &l in &groups.gp[gi] {
        let l = l as usize;
        if l < sub.gp.n_owned {
            sum.add(sub.gp.x[l][c] - model.position(sub.gp.global[l])[c]);
            n += 1;
        }
    }
    (sum, n)
}

/// Adds to `sum` this subdomain's part of the reaction of group `gi` along component `c` (N): minus the
/// unbalanced force of each owned gridpoint held along `c` and of each held rigid body (its weight
/// included), i.e. the force the model exerts on what holds the group — the history quantity `reaction`
/// and a servo's load (`run::kinds`). An exact sum: the same on any split.
pub fn group_reaction(sub: &Subdomain, groups: &LocalGroups, gi: usize, c: usize, sum: &mut ExactSum) {
    let (gp, bodies) = (&sub.gp, &sub.bodies);
    for &l in &groups.gp[gi] {
        let l = l as usize;
        if l < gp.n_owned && gp.body[l] == crate::model::NONE && gp.fix[l] >> c & 1 != 0 {
            sum.add(-gp.force[l][c]);
        }
    }
    for &b in &groups.bodies[gi] {
        let b = b as usize;
        if bodies.fix[b] >> c & 1 != 0 {
            let (s0, s1) = bodies.gp_range[b];
            let mut f = sub.settings.gravity[c] * bodies.real_mass[b];
            for g in s0 as usize..s1 as usize {
                f += gp.force[g][c];
            }
            sum.add(-f);
        }
    }
}

/// The corners held here of every boundary triangle of group `gi`, in face order.
fn corners(model: &Model, gp: &GridpointFields, gi: usize) -> Vec<Corner> {
    let mut out = Vec::new();
    for &(blk, face, tri) in &model.groups[gi].faces {
        let local = tri.map(|k| gp.local(k));
        if local.iter().all(Option::is_none) {
            continue;
        }
        let p = tri.map(|k| model.position(k));
        let area = 0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).norm();
        for (k, l) in local.into_iter().enumerate() {
            if let Some(l) = l {
                out.push((l, blk, face, area, (p[k] * 2.0 + p[(k + 1) % 3] + p[(k + 2) % 3]) / 4.0));
            }
        }
    }
    out
}

/// The force a traction `t` and a pressure `p` put on one triangle corner (N, before the third).
fn corner_force(t: Option<Vec3>, p: Option<f64>, n: Vec3, area: f64) -> Vec3 {
    match (t, p) {
        (Some(t), None) => t * area,
        (None, Some(pr)) => -n * (pr * area),
        (Some(t), Some(pr)) => t * area - n * (pr * area),
        (None, None) => Vec3::zeros(),
    }
}

/// Rebuilds the applied forces and heat flows from every group's current loads, in group then face
/// order; a group whose traction or pressure ramps gets `f·new + (1 − f)·before` with
/// `f = min(1, (stage_step + 1)/ramp)` (and exactly the new load once `f = 1`). Allocates only the first
/// time a group's corners are needed.
pub fn rebuild(model: &Model, sub: &mut Subdomain, loads: &mut Loads, stage_step: u64) {
    let gp = &mut sub.gp;
    gp.load.fill(Vec3::zeros());
    gp.heat_load.fill(0.0);
    gp.conv_h.fill(0.0);
    gp.conv_ht.fill(0.0);
    for gi in 0..model.groups.len() {
        let any = loads.flux[gi].is_some()
            || loads.convection[gi].is_some()
            || loads.traction[gi].is_some()
            || loads.in_situ[gi]
            || loads.pressure[gi].is_some()
            || loads.before[gi] != (None, None);
        if any && loads.corners[gi].is_none() {
            loads.corners[gi] = Some(corners(model, gp, gi));
        }
    }
    let none: &[Corner] = &[];
    for gi in 0..model.groups.len() {
        if loads.flux[gi].is_none() && loads.convection[gi].is_none() {
            continue;
        }
        for &(l, _, _, area, _) in loads.corners[gi].as_deref().unwrap_or(none) {
            let share = area / 3.0;
            if let Some(q) = loads.flux[gi] {
                gp.heat_load[l] += q * share;
            }
            if let Some((h, t)) = loads.convection[gi] {
                gp.conv_h[l] += h * share;
                gp.conv_ht[l] += h * share * t;
            }
        }
    }
    for gi in 0..model.groups.len() {
        let (t, p) = (loads.traction[gi], loads.pressure[gi]);
        let f = match loads.ramp[gi] {
            Some(n) if stage_step + 1 < n => (stage_step + 1) as f64 / n as f64,
            _ => 1.0,
        };
        let (t0, p0) = loads.before[gi];
        let field = loads.in_situ[gi];
        if !field && t.is_none() && p.is_none() && (f == 1.0 || (t0.is_none() && p0.is_none())) {
            continue;
        }
        for &(l, blk, face, area, at) in loads.corners[gi].as_deref().unwrap_or(none) {
            let n = model.blocks.poly[blk as usize].faces[face as usize].normal;
            let new = corner_force(t, p, n, area);
            let mut force = if f == 1.0 { new } else { new * f + corner_force(t0, p0, n, area) * (1.0 - f) };
            if field {
                // Never ramped: it holds the state the run started from.
                force += model.in_situ.tensor(&at) * n * area;
            }
            gp.load[l] += force / 3.0;
        }
    }
}
