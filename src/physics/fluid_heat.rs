//! Heat carried by the fluid in the fractures and exchanged with the rock of both faces (paper eqs 3.5–3.7;
//! SPEC.md "Rock and fluids"; issue 10).
//!
//! Per flow node i: a fluid temperature `T_i` (K) and a fluid content `M_i` (m³, what the node holds;
//! its heat is `ρ_f·c_f·M_i·T_i`, J). Over an interval Δt the flow gives each pipe's volume `V_k` into its
//! node (m³, antisymmetric to the bit), the source's volume (injection) and, at a held pressure, the
//! volume that leaves or is drawn in. The node's balance, backward Euler in T with upwind advection:
//!
//! ```text
//! ρc·(M_i + out_i)·T_i + Δt·h_x,i·(2T_i − T_a − T_b) + Δt·Σ_k G_k·(T_i − T_j)
//!     = ρc·M_i°·T_i° + ρc·Σ_{V_k>0} V_k·T_j + ρc·in_i·T_in,i
//! ```
//!
//! with `M_i = M_i° + Σ_k V_k + in_i − out_i` (content is volume that came in: it matches the flow's own
//! balance to its round-off), `in_i` the injected or drawn-in volume (at the node's `t_in`), `out_i`
//! outflows (pipes leaving, fluid leaving at a held pressure), `T_a`, `T_b` the face temperatures of the
//! node's primary sub-contact (side a its gridpoint, side b the barycentric mean of its targets) at the
//! step's start, `h_x = h·A` the exchange coefficient of one face (eq 3.7; a filling node by the part of
//! its volume that holds fluid), and `G_k = k_f·b̄·g_k` the fluid's conduction along the pipe (eq 3.5,
//! through the cross-section b̄ of the pipe, with the P1 factor `g_k` of `model::flow`). Every
//! coefficient is non-negative, so the update is a convex combination of the old, upwind, entering and
//! face temperatures: no new extremum, at any step (unconditionally stable). The rock receives
//! `h_x·(T_i − T_a)` at side a and `h_x·(T_i − T_b)` at side b (W, `physics::heat`), with the same
//! `T_i` and face temperatures, so what the fluid gives the rock gets.
//!
//! Solve: Gauss–Seidel sweeps over the nodes in order of decreasing pressure (then global id): upwind
//! nodes come first, so without conduction one sweep is exact; sweeps continue until no temperature
//! changes by more than 1e-13 of the largest (at most [`MAX_SWEEPS`]). Every subdomain solves the whole
//! network from the same values in the same order, so the temperatures are bitwise independent of the
//! subdomain count. Balance (J): `Σρc·M·T = heat_in + heat_seed − heat_out − heat_x`.
//!
//! Hydro steps (`physics::hydro_step`) carry heat with the fluid but exchange none with the rock (the
//! rock does not conduct in them: they are seconds to minutes of a hydraulic fracture); thermal steps
//! with a flow network (`physics::thermal_step`) run the fluid implicitly at the thermal step and
//! exchange.

use super::coupling::{capacity, DRY, FILLING};
use crate::domain::subdomain::FlowFields;
use crate::scenario::FlowSpec;

/// Most Gauss–Seidel sweeps of one solve.
pub const MAX_SWEEPS: usize = 500;

/// The fluid temperatures after an interval `dt` whose pipe volumes are in `fl.pvol` (the sources inject
/// `q_src·dt`, held pressures pass what the pipes imply); with `exchange`, heat goes to and from the
/// faces (`fl.ta`, `fl.tb`) and `fl.hx` is left for the rock's step. Returns the sweeps taken.
pub fn fluid_heat(fl: &mut FlowFields, f: &FlowSpec, dt: f64, exchange: bool) -> usize {
    let rc = capacity(f);
    let n = fl.global.len();
    let mut w = std::mem::take(&mut fl.work);
    w.reset(n);
    w.order.extend((0..n as u32).filter(|&i| fl.wet[i as usize] != DRY));
    w.order.sort_unstable_by(|&a, &b| {
        let (a, b) = (a as usize, b as usize);
        fl.p[b].total_cmp(&fl.p[a]).then(fl.global[a].cmp(&fl.global[b]))
    });
    // Per node: content after, what enters from outside (at `t_in`), what leaves (through pipes and at
    // a held pressure), what leaves the model, and the temperature before.
    let [m_new, ext_in, out, leave, t_old, _, _] = &mut w.v;
    t_old.copy_from_slice(&fl.tf);
    for &i in &w.order {
        let i = i as usize;
        let (s, e) = (fl.pipe_start[i] as usize, fl.pipe_start[i + 1] as usize);
        let (mut vin, mut vout) = (0.0, 0.0);
        for k in s..e {
            let v = fl.pvol[k];
            if v > 0.0 {
                vin += v;
            } else {
                vout -= v;
            }
        }
        if fl.pfix[i] {
            // A held pressure passes the net pipe inflow out of the model, or draws in what leaves.
            let net = vin - vout;
            leave[i] = net.max(0.0);
            out[i] = vout + leave[i];
            ext_in[i] = (-net).max(0.0);
            m_new[i] = fl.mf[i];
        } else {
            // The source injects at a constant rate over the interval.
            out[i] = vout;
            ext_in[i] = fl.q_src[i] * dt;
            m_new[i] = fl.mf[i] + vin - vout + ext_in[i];
        }
        fl.hx[i] = if exchange && fl.is_well.get(i) != Some(&true) {
            let v = fl.area[i] * fl.b[i];
            let part = if fl.wet[i] == FILLING { (fl.fill[i] / v).clamp(0.0, 1.0) } else { 1.0 };
            f.heat_transfer * fl.area[i] * part
        } else {
            0.0
        };
    }
    let mut sweeps = 0;
    while sweeps < MAX_SWEEPS {
        sweeps += 1;
        let (mut change, mut big): (f64, f64) = (0.0, 0.0);
        for &i in &w.order {
            let i = i as usize;
            let hx = fl.hx[i];
            let mut num = rc * fl.mf[i] * t_old[i] + rc * ext_in[i] * fl.t_in[i] + dt * hx * (fl.ta[i] + fl.tb[i]);
            let mut den = rc * (m_new[i] + out[i]) + 2.0 * dt * hx;
            let (s, e) = (fl.pipe_start[i] as usize, fl.pipe_start[i + 1] as usize);
            for k in s..e {
                let (j, g) = fl.pipes[k];
                let j = j as usize;
                if fl.wet[j] == DRY {
                    continue;
                }
                let v = fl.pvol[k];
                if v > 0.0 {
                    num += rc * v * fl.tf[j];
                }
                let gk = dt * f.conductivity * 0.5 * (fl.b[i] + fl.b[j]) * g;
                num += gk * fl.tf[j];
                den += gk;
            }
            let t = if den > 0.0 { num / den } else { fl.tf[i] };
            change = change.max((t - fl.tf[i]).abs());
            big = big.max(t.abs());
            fl.tf[i] = t;
        }
        if change <= 1e-13 * big {
            break;
        }
    }
    for &i in &w.order {
        let i = i as usize;
        fl.heat_in[i] += rc * ext_in[i] * fl.t_in[i];
        fl.heat_out[i] += rc * leave[i] * fl.tf[i];
        fl.v_in[i] += ext_in[i];
        fl.v_out[i] += leave[i];
        fl.heat_x[i] += dt * fl.hx[i] * (2.0 * fl.tf[i] - fl.ta[i] - fl.tb[i]);
        fl.mf[i] = m_new[i];
    }
    fl.work = w;
    sweeps
}
