//! Heat conduction by super-steps of the second-order Runge–Kutta–Legendre method (RKL2; Meyer, Balsara
//! and Aslam 2014, J. Comput. Phys. 257, eqs 15–17), `[thermal] scheme = "rkl2"`: one thermal step of
//! `thermal.step_factor` explicit stable steps, taken in `s` explicit stages.
//!
//! The system is `physics::heat`'s lumped one, `C·dT/dt = q(T) = b − K·T` (W; `C` the capacities, J/K;
//! `K` zones, closed joints and convection, W/K; `b` the applied fluxes, the convection's `h·T_ext` and
//! the fluid's exchange). With `M(Y) = q(Y)/C` at the free gridpoints and `Y_0 = T`:
//!
//! ```text
//!   Y_1 = Y_0 + μ̃_1·Δt·M(Y_0)
//!   Y_j = μ_j·Y_{j−1} + ν_j·Y_{j−2} + (1 − μ_j − ν_j)·Y_0 + μ̃_j·Δt·M(Y_{j−1}) + γ̃_j·Δt·M(Y_0),  j = 2..s
//!   T'  = Y_s
//! ```
//!
//! with `w_1 = 4/(s² + s − 2)`, `b_0 = b_1 = b_2 = 1/3`, `b_j = (j² + j − 2)/(2j(j + 1))`, `a_j = 1 − b_j`,
//! `μ̃_1 = b_1·w_1`, `μ_j = (2j − 1)/j · b_j/b_{j−1}`, `ν_j = −(j − 1)/j · b_j/b_{j−2}`, `μ̃_j = μ_j·w_1`,
//! `γ̃_j = −a_{j−1}·μ̃_j`. The step is second order in Δt, and stable for every mode with `λ·Δt ≤ 2/w_1`,
//! i.e. for `Δt ≤ (s² + s − 2)/4` forward-Euler limits; `s` is the smallest odd count ≥ 3 with
//! `(s² + s − 2)/4` at least the step over the forward-Euler limit of the Gershgorin bound, plus 10 %
//! ([`stage_count`], [`stages`]: 9 stages for `step_factor = 20` at `thermal.safety = 0.8`).
//! Odd `s` damps the stiffest mode (`|R| = 2/(s(s + 1))` at the end of the interval) where even `s` would
//! leave it undamped. The cost is `s` gathers for `step_factor` explicit steps (9 for 20, 13 for 40), and the flow,
//! fluid-heat and relaxation bookkeeping of a thermal step is paid once per super-step.
//!
//! Unlike forward Euler at its step, the stages are not convex combinations: the discrete maximum
//! principle of `physics::heat` does not hold, and a sharp front (a temperature held at a step change)
//! can overshoot by a little in its first steps (measured in `tests/thermal.rs`).
//!
//! What stays at the step's start: the joints' open/closed state (only the mechanics changes it) and the
//! fluid's exchange `h_x·(T_f − T_face)` with the face temperatures of `Y_0`, the ones the fluid's own
//! implicit step used, so that the fluid and the rock exchange the same heat to the bit. That term is
//! then explicit over the whole super-step, so the step is capped at its limit `C_i/h_x,i`
//! (`implicit_heat::exchange_limit`), as for the implicit scheme. Held gridpoints stay at their
//! temperature through the stages and take their held value at the end.
//!
//! Heat accounting: the step's increment is a fixed combination `Y_s − Y_0 = Δt·Σ_j c_j·M(Y_j)` of the
//! stage rates (weights [`Coefficients::c`], summing to 1), so the boundary heat of a free gridpoint is
//! `Δt·Σ_j c_j·boundary(Y_j)` and that of a held one `C·ΔT − Δt·Σ_j c_j·(q_j − boundary_j)`, the
//! explicit scheme's terms weighted stage by stage; the rock's heat balance closes as it does there.
//!
//! Bitwise independence of the subdomain count: every stage is the explicit scheme's gather, gridpoint
//! by gridpoint in the fixed gather order, with the stage temperatures at the ghosts from the forward
//! halo (`cg_p`), and every update is per gridpoint with coefficients that depend only on `s`; no
//! reduction enters. Nothing is carried between steps, so a restart is exact.
//! Scratch columns: `cg_p` = `Y_{j−1}` (exchanged), `cg_x` = `Y_{j−2}`, `cg_q` = `Y_j`, `cg_d` =
//! `Δt·M(Y_0)`. Temperatures in K, heat flows in W, positive into the gridpoint.

use super::heat::{boundary_heat, compute_contact_heat, compute_zone_heat, gather_heat, sum_flows};
use crate::domain::{Subdomain, Transport};
use crate::model::NONE;
use crate::physics::Unbalance;

/// The smallest odd stage count ≥ 3 whose super-step spans `factor` forward-Euler steps.
pub fn stages(factor: f64) -> usize {
    let mut s = 3usize;
    while ((s * s + s - 2) as f64) / 4.0 < factor {
        s += 2;
    }
    s
}

/// The stage count for the thermal step `dt_th` of the running stage: [`stages`] of `dt_th` over the
/// forward-Euler limit `2/max_i(K_i/C_i)` (the Gershgorin bound of `physics::heat`, over the free deformable
/// gridpoints of every subdomain: one reduction), with a margin of 10 %. At `thermal.step_factor` times a
/// stable step that is `step_factor·safety/0.9` (9 stages for 20 at the default safety 0.8); when the step
/// is capped lower (the fluid exchange's `C/h_x`, a stage's duration), fewer stages. It depends only on the
/// step, the capacities and the conductances, all the same after a restart, so the stages are too.
pub fn stage_count<T: Transport + ?Sized>(sub: &Subdomain, transport: &mut T) -> usize {
    let mut rows = Vec::new();
    super::heat::row_bounds(sub, &mut rows);
    let gp = &sub.gp;
    let mut r = crate::domain::Reduction::default();
    for g in 0..gp.n_owned {
        if gp.body[g] == NONE && !gp.tfix[g] && rows[g] > 0.0 {
            r.max = r.max.max(rows[g] / gp.capacity[g]);
        }
    }
    transport.reduce(&mut r);
    stages(sub.settings.dt_th * r.max / 2.0 / 0.9)
}

/// The RKL2 recurrence coefficients of `s` stages (index `j` = stage, 1-based; entries 0 unused) and the
/// weights `c` (length `s`) of the stage rates in the step's increment.
#[derive(Clone, Debug)]
pub struct Coefficients {
    /// `μ_j`, the weight of `Y_{j−1}`.
    pub mu: Vec<f64>,
    /// `ν_j`, the weight of `Y_{j−2}`.
    pub nu: Vec<f64>,
    /// `μ̃_j`, the weight of `Δt·M(Y_{j−1})`.
    pub mu_t: Vec<f64>,
    /// `γ̃_j`, the weight of `Δt·M(Y_0)`.
    pub gamma_t: Vec<f64>,
    /// `c_i` (i = 0..s−1): `Y_s − Y_0 = Δt·Σ_i c_i·M(Y_i)`.
    pub c: Vec<f64>,
}

impl Coefficients {
    /// The coefficients of `s ≥ 2` stages.
    pub fn new(s: usize) -> Self {
        assert!(s >= 2, "RKL2 needs two stages at least");
        let w1 = 4.0 / (s * s + s - 2) as f64;
        let b = |j: usize| if j <= 2 { 1.0 / 3.0 } else { (j * j + j - 2) as f64 / (2.0 * (j * (j + 1)) as f64) };
        let (mut mu, mut nu, mut mu_t, mut gamma_t) =
            (vec![0.0; s + 1], vec![0.0; s + 1], vec![0.0; s + 1], vec![0.0; s + 1]);
        mu_t[1] = b(1) * w1;
        for j in 2..=s {
            let jf = j as f64;
            mu[j] = (2.0 * jf - 1.0) / jf * b(j) / b(j - 1);
            nu[j] = -(jf - 1.0) / jf * b(j) / b(j - 2);
            mu_t[j] = mu[j] * w1;
            gamma_t[j] = -(1.0 - b(j - 1)) * mu_t[j];
        }
        // The increments D_j = Y_j − Y_0 as combinations of the rates Δt·M(Y_i): the same recurrence.
        let mut d: Vec<Vec<f64>> = vec![vec![0.0; s]; s + 1];
        d[1][0] = mu_t[1];
        for j in 2..=s {
            for i in 0..s {
                d[j][i] = mu[j] * d[j - 1][i] + nu[j] * d[j - 2][i];
            }
            d[j][j - 1] += mu_t[j];
            d[j][0] += gamma_t[j];
        }
        let c = d.pop().unwrap_or_default();
        Self { mu, nu, mu_t, gamma_t, c }
    }
}

thread_local! {
    /// The coefficients of the last stage count used on this thread: a step allocates nothing.
    static CACHE: std::cell::RefCell<Option<std::rc::Rc<Coefficients>>> = const { std::cell::RefCell::new(None) };
}

/// [`Coefficients::new`]`(s)`, computed once per thread and stage count.
fn coefficients(s: usize) -> std::rc::Rc<Coefficients> {
    CACHE.with(|cache| {
        let mut cache = cache.borrow_mut();
        match &*cache {
            Some(c) if c.mu.len() == s + 1 => c.clone(),
            _ => {
                let c = std::rc::Rc::new(Coefficients::new(s));
                *cache = Some(c.clone());
                c
            }
        }
    })
}

/// One RKL2 super-step of the rock's conduction (see the module doc), then the forward halo of the
/// temperatures. Returns this subdomain's part of the heat unbalance at the step's start (with
/// `measure`).
pub fn rkl_thermal_step<T: Transport + ?Sized>(sub: &mut Subdomain, transport: &mut T, measure: bool) -> Unbalance {
    let dt = sub.settings.dt_th;
    let k = sub.settings.thermal.conductivity;
    if sub.settings.rkl_stages == 0 {
        sub.settings.rkl_stages = stage_count(sub, transport);
    }
    let co = coefficients(sub.settings.rkl_stages);
    let s = co.mu.len() - 1;
    let mut ub = Unbalance::default();
    // Stage 0: the explicit step's flows at Y_0 = T, the fluid's exchange with them.
    compute_contact_heat(&mut sub.sc, &sub.gp.temp, &sub.conductance, &sub.flow, Some(&sub.gp.temp));
    let (n_owned, nz) = (sub.zones.n_owned, sub.zones.nodes.len());
    compute_zone_heat(&mut sub.zones, &sub.gp.temp, k, n_owned, n_owned..nz);
    for (chunk, zr, gr) in sub.pieces.iter().cloned() {
        compute_zone_heat(&mut sub.zones, &sub.gp.temp, k, chunk, zr);
        gather_heat(&mut sub.gp, &sub.zones, &sub.sc, measure, gr);
    }
    {
        let gp = &mut sub.gp;
        let w = dt * co.c[0];
        for g in 0..gp.n_owned {
            let t = gp.temp[g];
            (gp.cg_x[g], gp.cg_p[g], gp.cg_d[g]) = (t, t, 0.0);
            if gp.body[g] != NONE {
                continue;
            }
            let boundary = boundary_heat(gp, g, t);
            if gp.tfix[g] {
                gp.heat_bc[g] -= w * (gp.heat[g] - boundary);
                continue;
            }
            gp.heat_bc[g] += w * boundary;
            let m0 = dt * gp.heat[g] / gp.capacity[g];
            gp.cg_d[g] = m0;
            gp.cg_p[g] = t + co.mu_t[1] * m0;
            if measure {
                ub.max = ub.max.max(gp.heat[g].abs());
                ub.scale_sum.add(gp.scale[g]);
                ub.count += 1;
            }
        }
    }
    for j in 2..=s {
        transport.exchange(sub, super::implicit_heat::DIRECTION);
        compute_contact_heat(&mut sub.sc, &sub.gp.cg_p, &sub.conductance, &sub.flow, Some(&sub.gp.temp));
        compute_zone_heat(&mut sub.zones, &sub.gp.cg_p, k, n_owned, n_owned..nz);
        let (mu, nu, mu_t, gamma_t) = (co.mu[j], co.nu[j], co.mu_t[j], co.gamma_t[j]);
        let w = dt * co.c[j - 1];
        for (chunk, zr, gr) in sub.pieces.iter().cloned() {
            compute_zone_heat(&mut sub.zones, &sub.gp.cg_p, k, chunk, zr);
            let (gp, zh) = (&mut sub.gp, sub.zones.heat.as_flattened());
            for g in gr {
                let y = gp.cg_p[g];
                gp.cg_q[g] = y;
                if gp.body[g] != NONE {
                    continue;
                }
                let boundary = boundary_heat(gp, g, y);
                let (q, _) = sum_flows(gp, zh, &sub.sc, g, boundary, false);
                if gp.tfix[g] {
                    gp.heat_bc[g] -= w * (q - boundary);
                    continue;
                }
                gp.heat_bc[g] += w * boundary;
                gp.cg_q[g] = mu * y
                    + nu * gp.cg_x[g]
                    + (1.0 - mu - nu) * gp.temp[g]
                    + mu_t * dt * q / gp.capacity[g]
                    + gamma_t * gp.cg_d[g];
            }
        }
        // Y_{j−2} ← Y_{j−1}, Y_{j−1} ← Y_j (the ghosts' `cg_p` is refreshed by the next stage's halo).
        let gp = &mut sub.gp;
        std::mem::swap(&mut gp.cg_x, &mut gp.cg_p);
        std::mem::swap(&mut gp.cg_p, &mut gp.cg_q);
    }
    let gp = &mut sub.gp;
    for g in 0..gp.n_owned {
        if gp.body[g] != NONE {
            continue;
        }
        if gp.tfix[g] {
            let t = gp.tfix_val[g];
            gp.heat_bc[g] += gp.capacity[g] * (t - gp.temp[g]);
            gp.temp[g] = t;
        } else {
            gp.temp[g] = gp.cg_p[g];
        }
    }
    transport.exchange(sub, crate::physics::TEMPERATURE);
    sub.step += 1;
    sub.thermal_time += dt;
    ub
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The amplification of `y' = −λ·y` over one super-step at `z = λ·Δt`.
    fn amplification(s: usize, z: f64) -> f64 {
        let co = Coefficients::new(s);
        let (y0, mut y2, mut y1) = (1.0, 1.0, 1.0 - co.mu_t[1] * z);
        for j in 2..=s {
            let y = co.mu[j] * y1 + co.nu[j] * y2 + (1.0 - co.mu[j] - co.nu[j]) * y0
                - co.mu_t[j] * z * y1
                - co.gamma_t[j] * z * y0;
            (y2, y1) = (y1, y);
        }
        y1
    }

    #[test]
    fn stable_over_its_interval_and_second_order() {
        for factor in [1.0, 2.5, 7.0, 20.0, 40.0, 100.0] {
            let s = stages(factor);
            assert!(s % 2 == 1 && (s * s + s - 2) as f64 / 4.0 >= factor);
            let edge = (s * s + s - 2) as f64 / 2.0;
            let worst = (0..=20_000).map(|i| amplification(s, edge * i as f64 / 20_000.0).abs()).fold(0.0, f64::max);
            assert!(worst <= 1.0 + 1e-12, "s = {s}: |R| = {worst} inside the interval");
            let end = amplification(s, edge);
            assert!((end - 2.0 / (s * (s + 1)) as f64).abs() < 1e-9, "s = {s}: R at the edge {end}");
            assert!(amplification(s, 1.3 * edge).abs() > 1.0, "s = {s}: unstable past the interval");
            // Local error O(z³): halving z divides it by 8.
            let e = |z: f64| amplification(s, z) - (-z).exp();
            let ratio = e(2e-2) / e(1e-2);
            assert!((7.5..8.5).contains(&ratio), "s = {s}: error ratio {ratio}");
            let co = Coefficients::new(s);
            let sum: f64 = co.c.iter().sum();
            assert!((sum - 1.0).abs() < 1e-12, "s = {s}: weights sum to {sum}");
        }
    }
}
