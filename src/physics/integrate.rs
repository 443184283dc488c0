//! Motion stage: gather forces into gridpoints in global-id order, local damping, held velocities, and
//! the central-difference update of gridpoints and rigid bodies.
//!
//! `v(t+Δt/2) = v(t−Δt/2) + (F − α·|F|·sign(v))/m·Δt`, `x += v·Δt` per component (3DEC's local
//! non-viscous damping, α = 0.8 by default). Rigid bodies: the same on the centroid force and on the moment
//! about the centroid (`ω += I⁻¹·M_damped·Δt`, small rotations), then their vertices follow:
//! `v_g = v + ω × (x_g − x_c)`. A held component keeps its prescribed velocity; a held rigid body also has
//! its rotation held. Forces in N, velocities in m/s. Kinetic damping of a relaxation
//! (`mechanics.relaxation_kinetic`): the step after a peak of the model's kinetic energy
//! ([`kinetic_energy`], reduced by the caller) starts every free gridpoint from `v = 0` before the update,
//! after the zones have taken the strain of the last step's motion, so stress and positions stay consistent.

use crate::domain::subdomain::{BodyFields, GridpointFields, SubContactFields, ZoneFields};
use crate::domain::ExactSum;
use crate::model::geometry::Vec3;
use crate::model::NONE;

/// Largest unbalanced force and the sum of force magnitudes, for the unbalanced-force ratio. The sum is
/// exact, so the ratio does not depend on how the model is split into subdomains.
#[derive(Clone, Copy, Debug, Default)]
pub struct Unbalance {
    /// Largest unbalanced force on a free degree of freedom set (N).
    pub max: f64,
    /// Sum over gridpoints and bodies of the magnitudes of the forces acting on them (N).
    pub scale_sum: ExactSum,
    /// Number of entities in `scale_sum`.
    pub count: u64,
}

impl Unbalance {
    /// `max / mean scale` from reduced values; 0 when nothing loads the model, NaN when non-finite.
    pub fn ratio_of(max: f64, scale_sum: f64, count: f64) -> f64 {
        if !max.is_finite() || !scale_sum.is_finite() {
            return f64::NAN;
        }
        let mean = if count > 0.0 { scale_sum / count } else { 0.0 };
        if mean > 0.0 {
            max / mean
        } else {
            0.0
        }
    }
}

/// Sums zone corner forces, sub-contact forces, applied loads and gravity into `gp.force` for the owned
/// gridpoints `range` of one block chunk (its zones' forces staged, indexed by `stage_csr`), in the
/// fixed order of the gather lists. With `measure`, also the sum of the contribution magnitudes into
/// `gp.scale`.
pub fn gather_forces(
    gp: &mut GridpointFields,
    zones: &ZoneFields,
    sc: &SubContactFields,
    gravity: Vec3,
    measure: bool,
    range: std::ops::Range<usize>,
) {
    #[cfg(target_arch = "x86_64")]
    if !measure && super::lanes::available() {
        // SAFETY: the processor has AVX (checked at run time).
        unsafe { super::lanes::gather_forces(gp, zones, sc, gravity, range) };
        return;
    }
    gather_forces_portable(gp, zones, sc, gravity, measure, range);
}

/// [`gather_forces`] one component at a time: the reference for the lane version, and the measuring one.
pub fn gather_forces_portable(
    gp: &mut GridpointFields,
    zones: &ZoneFields,
    sc: &SubContactFields,
    gravity: Vec3,
    measure: bool,
    range: std::ops::Range<usize>,
) {
    let zf = zones.force.as_flattened();
    for g in range {
        let entries = &gp.stage_csr[gp.zone_start[g] as usize..gp.zone_start[g + 1] as usize];
        let (f, mag) = gather_one(gp, zf, entries, sc, gravity, measure, g);
        gp.force[g] = f;
        if measure {
            gp.scale[g] = mag;
        }
    }
}

/// The force on gridpoint `g` and, with `measure`, the sum of its contributions' magnitudes: its load
/// and weight, the staged corner forces `entries` of `zf` (in gather order), then its sub-contacts'.
#[inline(always)]
fn gather_one(
    gp: &GridpointFields,
    zf: &[[f64; 3]],
    entries: &[u32],
    sc: &SubContactFields,
    gravity: Vec3,
    measure: bool,
    g: usize,
) -> (Vec3, f64) {
    let mut f = gp.load[g] + gravity * gp.real_mass[g];
    let mut mag = if measure { f.norm() } else { 0.0 };
    for &e in entries {
        let c = zf[e as usize];
        let c = Vec3::new(c[0], c[1], c[2]);
        f += c;
        if measure {
            mag += c.norm();
        }
    }
    for &(s, w) in &gp.sc_csr[gp.sc_start[g] as usize..gp.sc_start[g + 1] as usize] {
        let c = sc.force[s as usize] * w;
        f += c;
        if measure {
            mag += c.norm();
        }
    }
    (f, mag)
}

/// [`gather_forces`] of the late gridpoints of a force round (`domain::forces`), once the ghost zones'
/// forces have arrived: each through its own entries (kept copies and received slots), in the order
/// of the other gridpoints' lists, with the same operations as [`gather_forces_portable`] (which the
/// lane version's bits equal).
pub fn gather_late(
    gp: &mut GridpointFields,
    zones: &ZoneFields,
    sc: &SubContactFields,
    gravity: Vec3,
    measure: bool,
    round: &crate::domain::forces::ForceRound,
) {
    let zf = zones.force.as_flattened();
    let late = round.late.iter().flat_map(|r| r.clone());
    for (i, g) in late.enumerate() {
        let (f, mag) = gather_one(gp, zf, round.late_entries(i), sc, gravity, measure, g);
        gp.force[g] = f;
        if measure {
            gp.scale[g] = mag;
        }
    }
}

#[inline(always)]
fn damped(f: f64, v: f64, alpha: f64) -> f64 {
    // sign(0) = 0: no damping force on a point at rest.
    if v > 0.0 {
        f - alpha * f.abs()
    } else if v < 0.0 {
        f + alpha * f.abs()
    } else {
        f
    }
}

/// Integrates the deformable owned gridpoints `range` (rigid vertices are skipped: their body moves them);
/// with `reset`, from rest (kinetic damping).
pub fn integrate_gridpoints(
    gp: &mut GridpointFields,
    range: std::ops::Range<usize>,
    alpha: f64,
    dt: f64,
    measure: bool,
    reset: bool,
    ub: &mut Unbalance,
) {
    #[cfg(target_arch = "x86_64")]
    if !measure && super::lanes::available() {
        // SAFETY: the processor has AVX (checked at run time).
        unsafe { super::lanes::integrate_gridpoints(gp, range, alpha, dt, reset) };
        return;
    }
    integrate_gridpoints_portable(gp, range, alpha, dt, measure, reset, ub);
}

/// [`integrate_gridpoints`] one component at a time: the reference for the lane version, and the
/// measuring one.
pub fn integrate_gridpoints_portable(
    gp: &mut GridpointFields,
    range: std::ops::Range<usize>,
    alpha: f64,
    dt: f64,
    measure: bool,
    reset: bool,
    ub: &mut Unbalance,
) {
    for g in range {
        if gp.body[g] != NONE {
            continue;
        }
        if reset {
            gp.v[g] = Vec3::zeros();
        }
        let f = gp.force[g];
        let m = gp.mass[g];
        let fix = gp.fix[g];
        let mut unbal = 0.0;
        for a in 0..3 {
            if fix & (1 << a) != 0 {
                gp.v[g][a] = gp.vfix[g][a];
            } else {
                let fd = damped(f[a], gp.v[g][a], alpha);
                gp.v[g][a] += fd / m * dt;
                unbal += f[a] * f[a];
            }
        }
        gp.x[g] += gp.v[g] * dt;
        if measure {
            ub.max = ub.max.max(unbal.sqrt());
            ub.scale_sum.add(gp.scale[g]);
            ub.count += 1;
        }
    }
}

/// The largest unbalanced force on a free component of this subdomain's owned deformable gridpoints and
/// rigid bodies after a step (N), from the forces the step gathered (`gp.force`): the bits of
/// [`Unbalance::max`] of a measured step, without measuring it — a measured step takes the portable loops
/// and sums the force magnitudes, 15 % of a step; a servo needs only this. NaN when a force is.
pub fn largest_unbalanced(gp: &GridpointFields, bodies: &BodyFields, gravity: Vec3) -> f64 {
    largest_unbalanced_at(gp, bodies, gravity, 0).0
}

/// Where [`largest_unbalanced`] is on this subdomain: `(force, id)` of the owned entity that carries it,
/// with `id` the gridpoint's global id, or the number of gridpoints `n_gp` plus the body's global id for
/// a rigid block, the lowest among equal forces (`(0, u64::MAX)` with nothing owned); a NaN force is
/// kept (a maximum would drop it), so that the caller sees the model has gone unstable.
pub fn largest_unbalanced_at(gp: &GridpointFields, bodies: &BodyFields, gravity: Vec3, n_gp: u64) -> (f64, u64) {
    let free = |f: Vec3, fix: u8| (0..3).filter(|a| fix & (1 << a) == 0).fold(0.0, |u, a| u + f[a] * f[a]);
    let mut best = (0.0f64, u64::MAX);
    let mut take = |force: f64, id: u64| {
        if !best.0.is_nan() && (force.is_nan() || force > best.0 || (force == best.0 && id < best.1)) {
            best = (force, id);
        }
    };
    for g in 0..gp.n_owned {
        if gp.body[g] == NONE {
            take(free(gp.force[g], gp.fix[g]).sqrt(), u64::from(gp.global[g]));
        }
    }
    for b in 0..bodies.n_owned {
        let (s, e) = bodies.gp_range[b];
        let mut f = gravity * bodies.real_mass[b];
        for g in s as usize..e as usize {
            f += gp.force[g];
        }
        take(free(f, bodies.fix[b]).sqrt(), n_gp + u64::from(bodies.global[b]));
    }
    best
}

/// The reference position of the entity carrying the largest unbalanced force over every subdomain
/// (`unbalanced_at`), in three reductions of maxima, so that every subdomain gets the same point on any
/// split: the force; the lowest global id that carries it; that entity's position, from its owner.
/// Collective: every subdomain calls it at the same step.
pub fn unbalanced_at(
    model: &crate::model::Model,
    sub: &crate::domain::Subdomain,
    t: &mut dyn crate::domain::Transport,
) -> [f64; 3] {
    let n_gp = model.gridpoints.len() as u64;
    let (force, id) = largest_unbalanced_at(&sub.gp, &sub.bodies, sub.settings.gravity, n_gp);
    let mut r = crate::domain::Reduction::default();
    r.maxes[0] = force;
    t.reduce(&mut r);
    let top = r.maxes[0];
    // Ids are below 2^53: exact as doubles; the lowest id is the largest negated one.
    let mut r = crate::domain::Reduction::default();
    r.maxes[0] = if force == top && id != u64::MAX { -(id as f64) } else { f64::NEG_INFINITY };
    t.reduce(&mut r);
    let chosen = r.maxes[0];
    let mut r = crate::domain::Reduction::default();
    r.maxes[..3].fill(f64::NEG_INFINITY);
    if force == top && id != u64::MAX && -(id as f64) == chosen {
        let p = if id < n_gp { model.position(id as u32) } else { model.bodies.centroid[(id - n_gp) as usize] };
        r.maxes[..3].copy_from_slice(&[p[0], p[1], p[2]]);
    }
    t.reduce(&mut r);
    let p = [r.maxes[0], r.maxes[1], r.maxes[2]];
    if p.iter().all(|c| c.is_finite()) {
        p
    } else {
        [f64::NAN; 3]
    }
}

/// Twice the kinetic energy `Σ m·|v|²` of the owned deformable gridpoints (J, with the inertial masses:
/// density-scaled ones under `mechanics.density_scaling`), an exact sum for the kinetic damping of the
/// relaxations.
pub fn kinetic_energy(gp: &GridpointFields) -> ExactSum {
    let mut e = ExactSum::default();
    for g in 0..gp.n_owned {
        if gp.body[g] == NONE {
            e.add(gp.mass[g] * gp.v[g].norm_squared());
        }
    }
    e
}

/// Integrates the owned rigid bodies from their vertices' gathered forces, then moves the vertices.
///
/// With `kinetic`, a body that holds no component also has kinetic damping: when its kinetic energy
/// `½m|v|² + ½ω·Iω` falls below that of the previous step (it has passed an energy peak, the point of
/// equilibrium of the mode it oscillates in), its velocities are set to zero. Local damping alone lets a
/// rigid block on a joint overshoot a step load by 40–60 % (one degree of freedom per direction, where a
/// deformable block's many gridpoints damp each other); with the reset it stops within a step of the
/// static position. A body creeping or sliding under a steady load keeps or gains energy and is not reset.
#[allow(clippy::too_many_arguments)]
pub fn integrate_bodies(
    gp: &mut GridpointFields,
    bodies: &mut BodyFields,
    alpha: f64,
    dt: f64,
    gravity: Vec3,
    measure: bool,
    kinetic: bool,
    ub: &mut Unbalance,
) {
    for b in 0..bodies.n_owned {
        let (s, e) = bodies.gp_range[b];
        let xc = bodies.x[b];
        let mut f = gravity * bodies.real_mass[b];
        let mut mo = Vec3::zeros();
        let mut mag = f.norm();
        for g in s as usize..e as usize {
            let fg = gp.force[g];
            f += fg;
            mo += (gp.x[g] - xc).cross(&fg);
            mag += fg.norm();
        }
        let fix = bodies.fix[b];
        if bodies.ke[b] < 0.0 {
            // Reset at the last step's energy peak: start again from rest.
            (bodies.v[b], bodies.w[b], bodies.ke[b]) = (Vec3::zeros(), Vec3::zeros(), 0.0);
        }
        let (v_old, w_old) = (bodies.v[b], bodies.w[b]);
        let mut unbal = 0.0;
        for a in 0..3 {
            if fix & (1 << a) != 0 {
                bodies.v[b][a] = bodies.vfix[b][a];
            } else {
                let fd = damped(f[a], bodies.v[b][a], alpha);
                bodies.v[b][a] += fd / bodies.mass[b] * dt;
                unbal += f[a] * f[a];
            }
        }
        if fix != 0 {
            bodies.w[b] = Vec3::zeros();
        } else {
            let md = Vec3::new(
                damped(mo[0], bodies.w[b][0], alpha),
                damped(mo[1], bodies.w[b][1], alpha),
                damped(mo[2], bodies.w[b][2], alpha),
            );
            bodies.w[b] += bodies.inv_inertia[b] * md * dt;
        }
        if kinetic && fix == 0 {
            let (v, w) = (bodies.v[b], bodies.w[b]);
            let iw = bodies.inv_inertia[b].try_inverse().map(|i| i * w).unwrap_or_else(Vec3::zeros);
            let ke = 0.5 * bodies.mass[b] * v.norm_squared() + 0.5 * w.dot(&iw);
            if ke < bodies.ke[b] {
                // The peak lies within the last step's motion: this step takes back half of it (the
                // expected position of the peak when it is anywhere in the step) — as a velocity, so that
                // the joints see the motion too — and the next starts from rest (`ke < 0` marks it).
                bodies.v[b] = -v_old * 0.5;
                bodies.w[b] = -w_old * 0.5;
                bodies.ke[b] = -1.0;
            } else {
                bodies.ke[b] = ke;
            }
        }
        bodies.x[b] += bodies.v[b] * dt;
        bodies.rot[b] += bodies.w[b] * dt;
        let (v, w) = (bodies.v[b], bodies.w[b]);
        for g in s as usize..e as usize {
            gp.v[g] = v + w.cross(&(gp.x[g] - xc));
            gp.x[g] += gp.v[g] * dt;
        }
        if measure {
            ub.max = ub.max.max(unbal.sqrt());
            ub.scale_sum.add(mag);
            ub.count += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lane gather and integration (where the processor takes them) give the portable loops' bits:
    /// forces with sub-contact shares, velocities of both signs and zero, held components, rigid
    /// vertices skipped, and a reset to rest.
    #[test]
    fn the_lane_gather_and_integration_give_the_portable_bits() {
        let mut rng = crate::model::rng::SplitMix64(0x9e37_79b9_7f4a_7c15u64);
        let mut rnd = move || rng.next_f64() * 2.0 - 1.0;
        let (n_gp, slots) = (30usize, 12usize);
        let mut zones = ZoneFields { force: vec![[[0.0; 3]; 4]; slots + 1], ..Default::default() };
        for f in zones.force.iter_mut().flatten().flatten() {
            *f = rnd() * 1e3;
        }
        let sc = SubContactFields {
            force: (0..5).map(|_| Vec3::new(rnd(), rnd(), rnd()) * 1e4).collect(),
            ..Default::default()
        };
        let mut gp = GridpointFields::default();
        let (mut zone_start, mut stage, mut sc_start, mut sc_csr) = (vec![0u32], Vec::new(), vec![0u32], Vec::new());
        for g in 0..n_gp {
            for _ in 0..(g % 7) {
                stage.push(((rnd() + 1.0) * 0.5 * (slots * 4) as f64) as u32 % (slots * 4) as u32);
            }
            zone_start.push(stage.len() as u32);
            for _ in 0..(g % 3) {
                sc_csr.push((((rnd() + 1.0) * 2.5) as u32 % 5, rnd()));
            }
            sc_start.push(sc_csr.len() as u32);
        }
        (gp.zone_start, gp.stage_csr, gp.sc_start, gp.sc_csr) = (zone_start, stage, sc_start, sc_csr);
        gp.load = (0..n_gp).map(|_| Vec3::new(rnd(), rnd(), rnd()) * 10.0).collect();
        gp.real_mass = (0..n_gp).map(|_| rnd() + 2.0).collect();
        gp.mass = (0..n_gp).map(|_| rnd() + 2.0).collect();
        gp.body = (0..n_gp).map(|g| if g % 11 == 5 { 0 } else { NONE }).collect();
        gp.fix = (0..n_gp).map(|g| (g % 8) as u8).collect();
        gp.vfix = (0..n_gp).map(|_| Vec3::new(rnd(), rnd(), rnd())).collect();
        gp.v = (0..n_gp)
            .map(|g| if g % 5 == 0 { Vec3::new(0.0, -0.0, rnd()) } else { Vec3::new(rnd(), rnd(), rnd()) })
            .collect();
        gp.x = (0..n_gp).map(|_| Vec3::new(rnd(), rnd(), rnd())).collect();
        gp.force = vec![Vec3::zeros(); n_gp];
        let mut other = gp.clone();
        let gravity = Vec3::new(0.0, 0.3, -9.81);
        let bits = |g: &GridpointFields| -> Vec<u64> {
            g.force
                .iter()
                .chain(&g.v)
                .chain(&g.x)
                .flat_map(|p| p.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
                .collect()
        };
        for (step, reset) in [false, false, true, false].into_iter().enumerate() {
            let mut ub = Unbalance::default();
            gather_forces(&mut gp, &zones, &sc, gravity, false, 0..n_gp);
            integrate_gridpoints(&mut gp, 0..n_gp, 0.8, 1e-3, false, reset, &mut ub);
            gather_forces_portable(&mut other, &zones, &sc, gravity, false, 0..n_gp);
            integrate_gridpoints_portable(&mut other, 0..n_gp, 0.8, 1e-3, false, reset, &mut ub);
            assert_eq!(bits(&gp), bits(&other), "step {step}");
            // A measured step's largest unbalanced force is what the servo reads from the forces after it.
            let mut measured = Unbalance::default();
            let mut third = other.clone();
            third.scale = vec![0.0; n_gp];
            gather_forces_portable(&mut third, &zones, &sc, gravity, true, 0..n_gp);
            integrate_gridpoints_portable(&mut third, 0..n_gp, 0.8, 1e-3, true, reset, &mut measured);
            third.n_owned = n_gp;
            // Global ids reversed, so that the lowest id is not the first row.
            third.global = (0..n_gp as u32).rev().collect();
            let after = largest_unbalanced(&third, &BodyFields::default(), gravity);
            assert!(measured.max > 0.0);
            assert_eq!(after.to_bits(), measured.max.to_bits(), "step {step}: the servo's force");
            // Where it is: the same force, carried by the gridpoint it names, and the lowest id among equals.
            let (force, id) = largest_unbalanced_at(&third, &BodyFields::default(), gravity, n_gp as u64);
            assert_eq!(force.to_bits(), after.to_bits());
            let row = third.global.iter().position(|&g| u64::from(g) == id).expect("a row");
            let f = third.force[row];
            let free = (0..3).filter(|a| third.fix[row] & (1 << a) == 0).fold(0.0, |u, a| u + f[a] * f[a]);
            assert_eq!(free.sqrt().to_bits(), force.to_bits(), "step {step}: the named gridpoint carries it");
            let mut tied = third.clone();
            let last = n_gp - 1;
            (tied.force[last], tied.fix[last], tied.body[last]) = (third.force[row], third.fix[row], NONE);
            let (_, tied_id) = largest_unbalanced_at(&tied, &BodyFields::default(), gravity, n_gp as u64);
            assert_eq!(tied_id, id.min(u64::from(tied.global[last])), "step {step}: the lowest id of a tie");
        }
    }
}
