//! Implicit heat conduction: one backward-Euler step of `physics::heat`'s lumped system, solved by a
//! Jacobi-preconditioned conjugate gradient (`[thermal] scheme = "implicit"`; the default is explicit).
//!
//! With `C` the lumped capacities (J/K), `K` the conduction matrix (W/K: zones, closed joints,
//! convection) and `q(T) = b − K·T` the net heat flow of `physics::heat` (W, the fluid's exchange and the
//! applied fluxes in `b`), the step `C·(T' − T)/Δt = q(T')` is, for the increment `x = T' − T`,
//!
//! ```text
//!     (C/Δt + K)·x = q(T)        at every free gridpoint;   x = 0 at held and rigid ones
//! ```
//!
//! symmetric positive definite (`K` is symmetric and positive semi-definite: the zones' `k·V·∇N_i·∇N_j`,
//! the joints' quadratic form `h·A·(T_b − T_a)²`, convection). Backward Euler is unconditionally stable,
//! so the step is chosen for accuracy: `thermal.step_factor` times the explicit stable step.
//!
//! What stays lagged (at the step's start): the joints' open/closed state, which only the mechanics
//! changes (between thermal steps), and the fluid's exchange `h_x·(T_f − T_face)`, whose face temperatures
//! the fluid's own implicit step (`physics::fluid_heat`) used, so that what the fluid gives, the rock
//! gets, to the bit. That term keeps a stability limit, `Δt < C_i/h_x,i` (hours to days for Table 1's
//! h = 2 W/(m²·K)); the step is capped at it ([`exchange_limit`]).
//!
//! Bitwise independence of the subdomain count: the product `(C/Δt + K)·p` is the explicit scheme's
//! gather, gridpoint by gridpoint in the fixed gather order, with the search direction `p` at the ghosts
//! from the forward halo; every dot product is an exact sum ([`crate::domain::ExactSum`]) reduced over
//! the subdomains, and every update is per gridpoint. So each iteration, the iteration count and the
//! result are the same bits on any split. Nothing is carried from one step to the next (the initial
//! increment is zero), so a restart is exact as well.
//!
//! Stop: when the largest residual heat flow at a free gridpoint is at most `thermal.tolerance` times the
//! mean summed magnitude of the flows at a gridpoint (the scale of the unbalanced-heat ratio), or at
//! [`MAX_ITERATIONS`]. The residual is what the step leaves out of the rock's heat balance:
//! `Σ C·ΔT − boundary − exchange = −Δt·Σ r`.

use super::heat::{boundary_heat, compute_contact_heat, compute_zone_heat, sum_flows};
use crate::domain::subdomain::GridpointFields;
use crate::domain::{Entity, Fields, Reduction, Subdomain, Transport};
use crate::model::NONE;
use crate::physics::Unbalance;

/// The search direction of the conjugate gradient, exchanged at every iteration.
pub const DIRECTION: Fields = Fields::of(Entity::Gridpoint, GridpointFields::COLUMNS, &["cg_p"]);

/// Iterations after which the solve stops whatever its residual (a warning counts them).
pub const MAX_ITERATIONS: u64 = 2000;

/// Whether gridpoint `g` is an unknown of the system: deformable and not held.
#[inline(always)]
fn free(gp: &GridpointFields, g: usize) -> bool {
    gp.body[g] == NONE && !gp.tfix[g]
}

/// The diagonal `C_i/Δt + K_ii` of the owned gridpoints into `cg_d` (W/K), in gather order.
fn diagonal(sub: &mut Subdomain, dt: f64) {
    let k = sub.settings.thermal.conductivity;
    let (gp, zones, sc) = (&mut sub.gp, &sub.zones, &sub.sc);
    for g in 0..gp.n_owned {
        let mut d = gp.capacity[g] / dt + gp.conv_h[g];
        for &e in &gp.zone_csr[gp.zone_start[g] as usize..gp.zone_start[g + 1] as usize] {
            let (z, c) = ((e / 4) as usize, (e % 4) as usize);
            let gc = zones.grads(z)[c];
            d += k * zones.volume[z] * (gc[0] * gc[0] + gc[1] * gc[1] + gc[2] * gc[2]);
        }
        for &(s, w) in &gp.sc_csr[gp.sc_start[g] as usize..gp.sc_start[g + 1] as usize] {
            let s = s as usize;
            let open = sc.state[s].now & crate::laws::joint::flags::TENSION_OPEN != 0;
            let h = sub.conductance[sc.joint[s] as usize];
            if !open {
                d += h * sc.area[s] * w * w;
            }
        }
        gp.cg_d[g] = d;
    }
}

/// The largest step (s) at which the lagged fluid exchange stays stable, `min_i C_i/h_x,i` over this
/// subdomain's gridpoints with a primary sub-contact of a flow node (infinite without a network),
/// taking every node's `h_x` at its largest, `h·A`.
pub fn exchange_limit(sub: &Subdomain) -> f64 {
    let gp = &sub.gp;
    let h = sub.settings.fluid.heat_transfer;
    let mut dt = f64::INFINITY;
    if sub.flow.global.is_empty() || h <= 0.0 {
        return dt;
    }
    for g in 0..gp.n_owned {
        if !free(gp, g) {
            continue;
        }
        let mut hx = 0.0;
        for &(s, w) in &gp.sc_csr[gp.sc_start[g] as usize..gp.sc_start[g + 1] as usize] {
            let s = s as usize;
            let n = sub.sc.fnode[s] as usize;
            if sub.sc.fprimary[s] && sub.flow.is_well.get(n) != Some(&true) {
                hx += h * sub.flow.area[n] * w.abs();
            }
        }
        if hx > 0.0 {
            dt = dt.min(gp.capacity[g] / hx);
        }
    }
    dt
}

/// `cg_q = (C/Δt + K)·p` at the owned gridpoints (`p` current at the ghosts): the explicit scheme's
/// flows of the temperatures `p` without their sources, in gather order.
fn product(sub: &mut Subdomain, dt: f64) {
    let k = sub.settings.thermal.conductivity;
    compute_contact_heat(&mut sub.sc, &sub.gp.cg_p, &sub.conductance, &sub.flow, None);
    let (n_owned, nz) = (sub.zones.n_owned, sub.zones.nodes.len());
    compute_zone_heat(&mut sub.zones, &sub.gp.cg_p, k, n_owned, n_owned..nz);
    for (chunk, zr, gr) in sub.pieces.iter().cloned() {
        compute_zone_heat(&mut sub.zones, &sub.gp.cg_p, k, chunk, zr);
        let (gp, zh) = (&mut sub.gp, sub.zones.heat.as_flattened());
        for g in gr {
            let p = gp.cg_p[g];
            let (flow, _) = sum_flows(gp, zh, &sub.sc, g, -gp.conv_h[g] * p, false);
            gp.cg_q[g] = gp.capacity[g] / dt * p - flow;
        }
    }
}

/// `Σ_free a_i·b_i` (exact) and `max_free |c_i|` over every subdomain (one reduction).
fn reduce_dot<T: Transport + ?Sized>(
    transport: &mut T,
    gp: &GridpointFields,
    a: &[f64],
    b: &[f64],
    c: Option<&[f64]>,
) -> (f64, f64) {
    let mut r = Reduction::default();
    for g in 0..gp.n_owned {
        if free(gp, g) {
            r.sums[0].add(a[g] * b[g]);
            if let Some(c) = c {
                r.max = r.max.max(c[g].abs());
            }
        }
    }
    transport.reduce(&mut r);
    (r.sums[0].value(), r.max)
}

/// One backward-Euler thermal step (see the module doc), then the forward halo of the temperatures.
/// Returns this subdomain's part of the heat unbalance at the step's start (with `measure`) and the
/// iterations taken (the same on every subdomain).
pub fn implicit_thermal_step<T: Transport + ?Sized>(
    sub: &mut Subdomain,
    transport: &mut T,
    measure: bool,
) -> (Unbalance, u64) {
    let dt = sub.settings.dt_th;
    let tol = sub.settings.heat_solver.tolerance;
    // The right-hand side q(T), with the magnitudes that scale the stop: the explicit gather.
    let k = sub.settings.thermal.conductivity;
    compute_contact_heat(&mut sub.sc, &sub.gp.temp, &sub.conductance, &sub.flow, Some(&sub.gp.temp));
    let (n_owned, nz) = (sub.zones.n_owned, sub.zones.nodes.len());
    compute_zone_heat(&mut sub.zones, &sub.gp.temp, k, n_owned, n_owned..nz);
    for (chunk, zr, gr) in sub.pieces.iter().cloned() {
        compute_zone_heat(&mut sub.zones, &sub.gp.temp, k, chunk, zr);
        super::heat::gather_heat(&mut sub.gp, &sub.zones, &sub.sc, true, gr);
    }
    diagonal(sub, dt);
    let mut ub = Unbalance::default();
    let mut scale = Reduction::default();
    {
        let gp = &mut sub.gp;
        for g in 0..gp.n_owned {
            gp.cg_x[g] = 0.0;
            gp.cg_r[g] = gp.heat[g];
            let f = free(gp, g);
            gp.cg_p[g] = if f { gp.cg_r[g] / gp.cg_d[g] } else { 0.0 };
            if f {
                scale.sums[0].add(gp.scale[g]);
                scale.sums[1].add(1.0);
                if measure {
                    ub.max = ub.max.max(gp.heat[g].abs());
                    ub.scale_sum.add(gp.scale[g]);
                    ub.count += 1;
                }
            }
        }
    }
    transport.reduce(&mut scale);
    let limit = tol * scale.sums[0].value() / scale.sums[1].value().max(1.0);
    let gp = &sub.gp;
    let (mut rz, mut worst) = reduce_dot(transport, gp, &gp.cg_r, &gp.cg_p, Some(&gp.cg_r));
    let mut iterations = 0;
    while worst > limit && rz > 0.0 && iterations < MAX_ITERATIONS {
        transport.exchange(sub, DIRECTION);
        product(sub, dt);
        let gp = &sub.gp;
        let (pq, _) = reduce_dot(transport, gp, &gp.cg_p, &gp.cg_q, None);
        iterations += 1;
        if pq.is_nan() || pq <= 0.0 {
            break;
        }
        let alpha = rz / pq;
        let gp = &mut sub.gp;
        for g in 0..gp.n_owned {
            gp.cg_x[g] += alpha * gp.cg_p[g];
            gp.cg_r[g] -= alpha * gp.cg_q[g];
            // The preconditioned residual, kept in `cg_q` (its product is spent).
            gp.cg_q[g] = if free(gp, g) { gp.cg_r[g] / gp.cg_d[g] } else { 0.0 };
        }
        let gp = &sub.gp;
        let (rz_new, w) = reduce_dot(transport, gp, &gp.cg_r, &gp.cg_q, Some(&gp.cg_r));
        worst = w;
        let beta = rz_new / rz;
        rz = rz_new;
        let gp = &mut sub.gp;
        for g in 0..gp.n_owned {
            gp.cg_p[g] = gp.cg_q[g] + beta * gp.cg_p[g];
        }
    }
    // The new temperatures and the heat the boundary conditions gave over the step, at the step's end:
    // the net flow there is `q(T') = r + C·x/Δt`.
    let gp = &mut sub.gp;
    for g in 0..gp.n_owned {
        if gp.body[g] != NONE {
            continue;
        }
        if gp.tfix[g] {
            let t = gp.tfix_val[g];
            let flow = gp.cg_r[g];
            gp.heat_bc[g] += gp.capacity[g] * (t - gp.temp[g]) - dt * (flow - boundary_heat(gp, g, gp.temp[g]));
            gp.temp[g] = t;
            continue;
        }
        gp.temp[g] += gp.cg_x[g];
        gp.heat_bc[g] += dt * boundary_heat(gp, g, gp.temp[g]);
    }
    transport.exchange(sub, crate::physics::TEMPERATURE);
    sub.step += 1;
    sub.thermal_time += dt;
    (ub, iterations)
}
