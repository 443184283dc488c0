//! Fluid flow in the joints and its coupling to the mechanics (paper eqs 3.8–3.16; SPEC.md "Rock and
//! fluids"; the network is `model::flow`).
//!
//! Per flow node i: hydraulic aperture `b_i = b_0 + u_n` of its primary sub-contact (m, opening
//! positive), clipped to `[b_res, b_max]`; volume `V_i = A_i·b_i` (m³). Per pipe i–j, the cubic law
//! `Q_ij = g_ij·b̄³/(12η)·(p_j − p_i)` (m³/s into i) with `b̄ = (b_i + b_j)/2` and the geometric factor
//! `g_ij` of the network; by construction `Q_ji = −Q_ij` to the bit. Compressible fluid:
//! `Δp_i = K_w·(Q_i·δt − ΔV_i)/V_i` with `Q_i` the net pipe flow plus the injection, `ΔV_i` the node's
//! share of its aperture change over the sub-step. Pressures in Pa, tension positive elsewhere: a
//! positive `p` pushes the joint faces apart (`physics::contacts` applies `σ_n − p`).
//!
//! "Crack flow" (`flow.crack_flow`, default on): a node is dry until its primary sub-contact has broken
//! — reached the tensile envelope, opened fully or slipped, ever ([`broken`]), or is softened and open
//! now — *and* it touches a wet node; a dry node keeps its pressure
//! (`flow.dry_pressure`) and exchanges nothing. It then *fills*: at the dry pressure it takes what its
//! wet neighbours send (the fluid front lags the crack tip) until the fluid fills its volume `A·b`, and
//! turns wet with the excess compressed. So every drop in the fracture came through the well — GEOS's
//! lesson that a new element needs its content accounted for; only nodes made wet at once (sources,
//! held pressures, `crack_flow = false`) start with their content, reported as `seeded`. Filling is
//! decided from the flags of the interval's start only, so the front does not depend on the order nodes
//! are visited.
//!
//! Scheme (staggered, as 3DEC's): each hydro step is one mechanical step with the pressures on the
//! joints, then this flow over the interval Δt_c: apertures frozen at their new values (`ΔV` spread
//! evenly), `n = ceil(Δt_c/δt_stable)` explicit sub-steps, `δt_stable = safety·min_i V_i/(K_w·Σ_j c_ij)`
//! (exact minimum over subdomains). The fluid acts on the joint as a spring of stiffness `K_w/b` per
//! unit area; the mechanical stable step allows for `K_w/b_res` on every flow-carrying joint
//! (`Subdomain::skeleton`). Every subdomain holds the whole network (`domain::plan`): the owners compute
//! the apertures and wetting from their sub-contacts, one exchange refreshes the ghosts, then every
//! subdomain runs the interval's sub-steps on all nodes with no further exchange. Every sum a node makes
//! runs over its pipes in neighbour global-id order on the same values everywhere, so results are
//! bitwise independent of the subdomain count.
//!
//! Balance (m³): injected = stored + out, where each wet node accumulates `ΔV + V·Δp/K_w` and each
//! filling node its inflow (stored), and held-pressure nodes count what leaves through them (out); pipe
//! flows cancel pairwise.

use super::coupling::{broken, face_temperatures, DRY, FILLING, WET};
use crate::domain::subdomain::FlowFields;
use crate::domain::{Entity, Fields, Reduction, Subdomain, Transport};
use crate::error::Failure;
use crate::scenario::FlowSpec;

/// Pressures, apertures, wet flags, fill and aperture change, refreshed at the ghosts at the start of
/// each interval (then every subdomain steps the whole network alike).
/// The fluid content too: a node its owner made wet at once starts with content (`seed`).
pub const FLOW_STATE: Fields =
    Fields::of(Entity::FlowNode, FlowFields::COLUMNS, &["p", "b", "wet", "fill", "dv", "mf"]);

/// [`FLOW_STATE`] and the face temperatures of each node's primary sub-contact (thermal stages).
pub const FLOW_STATE_HEAT: Fields =
    Fields::of(Entity::FlowNode, FlowFields::COLUMNS, &["p", "b", "wet", "fill", "dv", "mf", "ta", "tb"]);

/// Most sub-steps one interval may take before the run is stopped (the interval is far too long for
/// the stable flow step).
pub const MAX_SUBSTEPS: u64 = 1_000_000;

/// Fracture length (m): the largest distance from `origin` — along `axis` when given, else straight —
/// of a wet flow node that is neither a source nor held, over the `(row, global id)` pairs of `fl` given
/// (a subdomain's owned nodes, or every node of the global state); 0 when there is none.
pub fn fracture_reach(
    model: &crate::model::Model,
    fl: &FlowFields,
    rows: impl Iterator<Item = (usize, usize)>,
    origin: crate::model::geometry::Vec3,
    axis: Option<usize>,
) -> f64 {
    let mut reach: f64 = 0.0;
    for (l, n) in rows {
        if fl.wet[l] == WET && fl.q_src[l] == 0.0 && !fl.pfix[l] {
            let x = model.flow.pos[n];
            reach = reach.max(match axis {
                Some(c) => (x[c] - origin[c]).abs(),
                None => (x - origin).norm(),
            });
        }
    }
    reach
}

/// Hydraulic aperture from the normal opening `u_n` (m).
#[inline]
pub fn aperture(u_n: f64, f: &FlowSpec) -> f64 {
    (f.aperture_zero + u_n).clamp(f.residual_aperture, f.max_aperture)
}

/// Conductance `g·b̄³/(12η)` of a pipe of factor `g` between apertures `bi`, `bj` (m³/(Pa·s)).
#[inline]
fn conductance(g: f64, bi: f64, bj: f64, eta: f64) -> f64 {
    let b = 0.5 * (bi + bj);
    g * b * b * b / (12.0 * eta)
}

/// New apertures and wet nodes from the joints (owners), with `faces` the face temperatures of each
/// owned node's primary sub-contact (for the exchange of a thermal step), then the ghosts refreshed (one
/// exchange).
fn refresh_network(sub: &mut Subdomain, t: &mut dyn Transport, f: &FlowSpec, faces: bool) {
    let (fl, sc) = (&mut sub.flow, &sub.sc);
    let n_owned = fl.n_owned;
    // Apertures from the joints, and the dry nodes that start to fill (marked until all are decided).
    const MARK: u8 = 4;
    for i in 0..n_owned {
        let k = fl.primary[i] as usize;
        let st = &sc.state[k];
        let b = aperture(st.u_n, f);
        fl.dv[i] = fl.area[i] * (b - fl.b[i]);
        fl.b[i] = b;
        if faces {
            (fl.ta[i], fl.tb[i]) = face_temperatures(sc, k, &sub.gp.temp);
        }
        if fl.wet[i] == DRY {
            let (s, e) = (fl.pipe_start[i] as usize, fl.pipe_start[i + 1] as usize);
            let touches = fl.pipes[s..e].iter().any(|&(j, _)| fl.wet[j as usize] == WET);
            if !f.crack_flow {
                seed(fl, i, fl.area[i] * b, f);
            } else if broken(st) && touches {
                fl.wet[i] = MARK;
            }
        }
    }
    for i in 0..n_owned {
        if fl.wet[i] == MARK {
            fl.wet[i] = FILLING;
            fl.fill[i] = 0.0;
        }
    }
    t.exchange(sub, if faces { FLOW_STATE_HEAT } else { FLOW_STATE });
}

/// Conductances of every pipe held here (frozen over an interval: wet–wet and wet–filling pipes
/// conduct), and the largest `K_w·Σc/V` of a wet node whose pressure evolves (1/s).
fn conductances(fl: &mut FlowFields, f: &FlowSpec) -> f64 {
    let mut rate: f64 = 0.0;
    for i in 0..fl.global.len() {
        let (s, e) = (fl.pipe_start[i] as usize, fl.pipe_start[i + 1] as usize);
        let mut sum = 0.0;
        for k in s..e {
            let (j, g) = fl.pipes[k];
            let j = j as usize;
            let (wi, wj) = (fl.wet[i], fl.wet[j]);
            let conducts = (wi == WET && wj != DRY) || (wi == FILLING && wj == WET);
            fl.cond[k] = if conducts { conductance(g, fl.b[i], fl.b[j], f.viscosity) } else { 0.0 };
            sum += fl.cond[k];
        }
        if fl.wet[i] == WET && !fl.pfix[i] {
            rate = rate.max(f.bulk_modulus * sum / (fl.area[i] * fl.b[i]));
        }
    }
    rate
}

/// The flow over one interval of `interval` seconds after a mechanical step: new apertures and wet
/// nodes, then sub-steps to the interval; with `heat`, each pipe's volume kept in `pvol` for the fluid
/// heat (`physics::hydro_step` carries it). Returns the sub-steps taken, or an error when the interval
/// would need more than [`MAX_SUBSTEPS`] (every subdomain returns the same).
pub fn flow_interval(sub: &mut Subdomain, t: &mut dyn Transport, interval: f64, heat: bool) -> Result<u64, Failure> {
    let fluid = sub.settings.fluid;
    let f = &fluid;
    refresh_network(sub, t, f, false);
    let fl = &mut sub.flow;
    // Every node is held here (owned or ghost, refreshed just now): the sub-steps run on the whole
    // network without exchanging, the same arithmetic on every subdomain.
    let n_all = fl.global.len();
    let rate = conductances(fl, f);
    let mut r = Reduction { max: rate, ..Default::default() };
    t.reduce(&mut r);
    let n = if r.max > 0.0 { (interval * r.max / f.safety).ceil().max(1.0) } else { 1.0 };
    if n.is_nan() || n > MAX_SUBSTEPS as f64 {
        return Err(Failure::FlowSubsteps { interval, substeps: n, stable: f.safety / r.max });
    }
    let n = n as u64;
    let dt = interval / n as f64;
    let fl = &mut sub.flow;
    if heat {
        fl.pvol.iter_mut().for_each(|v| *v = 0.0);
    }
    let wells = !fl.well_pipe.is_empty();
    for _ in 0..n {
        for i in 0..n_all {
            if fl.wet[i] == DRY {
                continue;
            }
            let (s, e) = (fl.pipe_start[i] as usize, fl.pipe_start[i + 1] as usize);
            let mut q = 0.0;
            for k in s..e {
                let j = fl.pipes[k].0 as usize;
                let qk = fl.cond[k] * (fl.p[j] - fl.p[i]);
                if heat {
                    fl.pvol[k] += qk * dt;
                }
                if wells && fl.well_pipe[k] {
                    well_volume(fl, i, qk * dt);
                }
                q += qk;
            }
            fl.q[i] = q;
        }
        for i in 0..n_all {
            match fl.wet[i] {
                DRY => {}
                _ if fl.pfix[i] => fl.outflow[i] += fl.q[i] * dt,
                FILLING => fill(fl, i, (fl.q[i] + fl.q_src[i]) * dt, fl.q_src[i] * dt, f),
                _ => {
                    let v = fl.area[i] * fl.b[i];
                    let dv = fl.dv[i] / n as f64;
                    let inflow = (fl.q[i] + fl.q_src[i]) * dt;
                    let dp = f.bulk_modulus * (inflow - dv) / v;
                    fl.p[i] += dp;
                    fl.injected[i] += fl.q_src[i] * dt;
                    fl.stored[i] += dv + v * dp / f.bulk_modulus;
                }
            }
        }
    }
    runaway(sub)?;
    Ok(n)
}

/// Books `v` (m³, into node `i` from a well's node through one pipe) as received or given.
#[inline]
fn well_volume(fl: &mut FlowFields, i: usize, v: f64) {
    if v > 0.0 {
        fl.well_in[i] += v;
    } else {
        fl.well_out[i] -= v;
    }
}

/// Refuses a fluid pressure past `limit` = 1000 × the stiffer of the rock's P-wave modulus and `K_w`
/// (Pa): no physical state has it, and a run that reaches it has gone unstable (it used to go on, every
/// aperture at `max_aperture`, with pressures of 1e113 Pa). Every subdomain holds the whole network with
/// the same values, so every one decides alike.
fn runaway(sub: &Subdomain) -> Result<(), Failure> {
    let limit = 1e3 * sub.settings.elastic.p_modulus().max(sub.settings.fluid.bulk_modulus);
    let fl = &sub.flow;
    match (0..fl.p.len()).find(|&i| fl.p[i].is_nan() || fl.p[i].abs() > limit) {
        None => Ok(()),
        Some(i) => Err(Failure::FlowRunaway { pressure: fl.p[i], limit, node: fl.global[i] }),
    }
}

/// Makes node `i` wet at once, holding `volume` (m³) of fluid at its fluid temperature: content that did
/// not come through a source, reported as `seeded` (and its heat as `heat_seed`).
pub fn seed(fl: &mut FlowFields, i: usize, volume: f64, f: &FlowSpec) {
    fl.seeded[i] += volume;
    fl.mf[i] += volume;
    fl.heat_seed[i] += super::coupling::capacity(f) * volume * fl.tf[i];
    fl.wet[i] = WET;
}

/// A filling node takes `inflow` (m³, from its neighbours and its source, of which `source` injected) at
/// the dry pressure; once its volume `A·b` is full it turns wet, the excess compressed.
fn fill(fl: &mut FlowFields, i: usize, inflow: f64, source: f64, f: &FlowSpec) {
    fl.fill[i] += inflow;
    fl.injected[i] += source;
    fl.stored[i] += inflow;
    let v = fl.area[i] * fl.b[i];
    if fl.fill[i] >= v {
        fl.wet[i] = WET;
        fl.p[i] = f.dry_pressure + f.bulk_modulus * (fl.fill[i] - v) / v;
    }
}

/// Relative residual the implicit pressure solve reaches (the fluid balance's defect is of this order).
const SOLVE_TOLERANCE: f64 = 1e-14;

/// The flow and fluid heat of one thermal step `dt` (thermal stages, `physics::fluid_heat`; with `faces`)
/// or the flow of one interval of a hydro stage with `flow.scheme = "implicit"`: apertures,
/// wet nodes (and with `faces` the face temperatures) refreshed, then backward Euler in the pressure of every wet node
/// whose pressure evolves,
/// `(V_i/K_w)·(p_i − p_i°) + Δt·Σ_j c_ij·(p_i − p_j) = Δt·q_src,i − ΔV_i`,
/// with held and filling nodes at their pressure (a thermal step is hours of fluid time against the
/// milliseconds of the explicit flow step, and the flow is at steady state within it). The matrix is
/// symmetric positive definite (an M-matrix); conjugate gradients with the Jacobi preconditioner, every
/// sum in a node's own pipe order or in global-id order, so every subdomain gets the same bits. Each
/// pipe's volume is left in `pvol` for the fluid heat (`physics::thermal_step`). Returns the iterations
/// taken.
pub fn implicit_flow_step(sub: &mut Subdomain, t: &mut dyn Transport, dt: f64, faces: bool) -> Result<u64, Failure> {
    let fluid = sub.settings.fluid;
    let f = &fluid;
    refresh_network(sub, t, f, faces);
    let fl = &mut sub.flow;
    conductances(fl, f);
    let n = fl.global.len();
    let k_w = f.bulk_modulus;
    let mut w = std::mem::take(&mut fl.work);
    w.reset(n);
    for i in 0..n {
        w.unknown[i] = fl.wet[i] == WET && !fl.pfix[i];
    }
    w.order.extend(fl.by_global.iter().copied().filter(|&i| w.unknown[i as usize]));
    // The matrix over the unknowns alone, rows in global-id order and stored contiguously, so that the
    // iterations stream it: the same products and sums in the same order as a row of the network
    // (each entry `Δt·c_ij` formed once), so the same bits as iterating over the network's pipes.
    for (r, &i) in w.order.iter().enumerate() {
        w.row_of[i as usize] = r as u32;
    }
    let m = w.order.len();
    let [diag, rhs, xv, r, z, d, adv] = &mut w.v;
    w.start.push(0);
    for &i in &w.order {
        let i = i as usize;
        let v = fl.area[i] * fl.b[i];
        let (s, e) = (fl.pipe_start[i] as usize, fl.pipe_start[i + 1] as usize);
        let (mut dg, mut b) = (v / k_w, v / k_w * fl.p[i] + dt * fl.q_src[i] - fl.dv[i]);
        for k in s..e {
            let c = dt * fl.cond[k];
            dg += c;
            let j = fl.pipes[k].0 as usize;
            if w.unknown[j] {
                w.col.push(w.row_of[j]);
                w.val.push(c);
            } else {
                b += c * fl.p[j];
            }
        }
        let row = w.start.len() - 1;
        (diag[row], rhs[row], xv[row]) = (dg, b, fl.p[i]);
        w.start.push(w.col.len() as u32);
    }
    let (start, col, val) = (&w.start, &w.col, &w.val);
    let (diag, rhs) = (&diag[..m], &rhs[..m]);
    let (x, r, z, d, ad) = (&mut xv[..m], &mut r[..m], &mut z[..m], &mut d[..m], &mut adv[..m]);
    // A·x over the unknowns.
    let apply = |x: &[f64], out: &mut [f64]| {
        for (row, o) in out.iter_mut().enumerate() {
            let mut a = diag[row] * x[row];
            for k in start[row] as usize..start[row + 1] as usize {
                a -= val[k] * x[col[k] as usize];
            }
            *o = a;
        }
    };
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).fold(0.0, |s, (a, b)| s + a * b);
    apply(x, r);
    for row in 0..m {
        r[row] = rhs[row] - r[row];
        z[row] = r[row] / diag[row];
    }
    d.copy_from_slice(z);
    let mut rz = dot(r, z);
    let bnorm = dot(rhs, rhs).sqrt();
    let max_iter = 10 * m as u64 + 100;
    let mut iter = 0;
    // Each sum below is formed in row order as `dot` forms it, in the pass that makes its terms: the
    // same bits as separate passes, two fewer sweeps an iteration.
    let mut rr = dot(r, r);
    while iter < max_iter && rr.sqrt() > SOLVE_TOLERANCE * bnorm {
        iter += 1;
        let mut dad = 0.0;
        for row in 0..m {
            let mut a = diag[row] * d[row];
            for k in start[row] as usize..start[row + 1] as usize {
                a -= val[k] * d[col[k] as usize];
            }
            ad[row] = a;
            dad += d[row] * a;
        }
        if dad <= 0.0 || !dad.is_finite() {
            break;
        }
        let alpha = rz / dad;
        let (mut rz_new, mut rr_new) = (0.0, 0.0);
        for row in 0..m {
            x[row] += alpha * d[row];
            r[row] -= alpha * ad[row];
            z[row] = r[row] / diag[row];
            rz_new += r[row] * z[row];
            rr_new += r[row] * r[row];
        }
        let beta = rz_new / rz;
        (rz, rr) = (rz_new, rr_new);
        for row in 0..m {
            d[row] = z[row] + beta * d[row];
        }
    }
    // The new pressures over the whole network: the unknowns' from the solve, the others' as they were.
    adv.copy_from_slice(&fl.p);
    for (row, &i) in w.order.iter().enumerate() {
        adv[i as usize] = xv[row];
    }
    let (rows, x) = (&w.order, &*adv);
    if rows.iter().any(|&i| !x[i as usize].is_finite()) {
        fl.work = w;
        return Err(Failure::FlowSolve);
    }
    // Pipe volumes from the new pressures (antisymmetric to the bit), then each node's balance.
    for i in 0..n {
        let (s, e) = (fl.pipe_start[i] as usize, fl.pipe_start[i + 1] as usize);
        for k in s..e {
            let j = fl.pipes[k].0 as usize;
            fl.pvol[k] = dt * fl.cond[k] * (x[j] - x[i]);
            if fl.well_pipe.get(k) == Some(&true) {
                well_volume(fl, i, fl.pvol[k]);
            }
        }
    }
    for i in 0..n {
        let (s, e) = (fl.pipe_start[i] as usize, fl.pipe_start[i + 1] as usize);
        let inflow: f64 = fl.pvol[s..e].iter().sum();
        match fl.wet[i] {
            DRY => {}
            _ if fl.pfix[i] => fl.outflow[i] += inflow,
            FILLING => fill(fl, i, inflow + fl.q_src[i] * dt, fl.q_src[i] * dt, f),
            _ => {
                let v = fl.area[i] * fl.b[i];
                let dp = x[i] - fl.p[i];
                fl.p[i] = x[i];
                fl.injected[i] += fl.q_src[i] * dt;
                fl.stored[i] += fl.dv[i] + v * dp / k_w;
            }
        }
    }
    fl.work = w;
    runaway(sub)?;
    Ok(iter)
}
