//! Stable time step of the explicit scheme and optional density scaling.
//!
//! Each gridpoint gets a Gershgorin bound `k_i` of its row of the stiffness matrix: for a zone,
//! `Σ_j (λ+2G)·V·|∇N_i|·|∇N_j|` (the norm of each 3×3 block is at most that); for a sub-contact spring
//! `k = max(k_n, k_s)·A` between side a's point and side b's weighted point, `2k` on side a and `2k·w_j`
//! on each target. The step is `Δt = safety · min_i 2·sqrt(m_i/k_i)`; rigid bodies use their mass against
//! the sum of their vertices' `k`, and their smallest principal inertia against `Σ k·r²`.
//! Local damping (coefficient α) amplifies a force that opposes the velocity by `1 + α`, so every `k` is
//! multiplied by `1 + α` first: without it a sliver zone, whose mode the bound fits tightly, grows
//! exponentially (seen on Voronoi blocks). With density scaling every inertial mass is raised to
//! `(1+α)·k_i/(4·safety²)`, which makes `Δt = 1 s`.

use crate::domain::subdomain::Subdomain;
use crate::error::Failure;
use crate::model::NONE;

/// Stiffness bounds (N/m) of the owned gridpoints, each summed over its zones by zone id, then over its
/// sub-contacts by (joint definition, id) — the same order, and so the same bits, on any subdomain.
pub fn gridpoint_stiffness(sub: &Subdomain) -> Vec<f64> {
    let e = &sub.settings.elastic;
    let pm = e.lame() + 2.0 * e.shear;
    let gp = &sub.gp;
    let (z, sc) = (&sub.zones, &sub.sc);
    let mut contacts: Vec<(u32, u32, usize)> = Vec::new();
    (0..gp.n_owned)
        .map(|g| {
            let mut k = 0.0;
            for &entry in &gp.zone_csr[gp.zone_start[g] as usize..gp.zone_start[g + 1] as usize] {
                let (zi, c) = ((entry / 4) as usize, (entry % 4) as usize);
                let norms = z.grads(zi).map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt());
                let sum: f64 = norms.iter().sum();
                k += pm * z.volume[zi] * norms[c] * sum;
            }
            contacts.clear();
            contacts.extend(
                gp.sc_csr[gp.sc_start[g] as usize..gp.sc_start[g + 1] as usize]
                    .iter()
                    .map(|&(s, _)| (sc.joint[s as usize], sc.global[s as usize], s as usize)),
            );
            contacts.sort_unstable();
            for &(_, _, s) in &contacts {
                // The stiffest the joint ever is (stages may change it): the step holds for all of them.
                let ks = sub.joint_k_max[sc.joint[s] as usize] * sc.area[s];
                if sc.node[s] as usize == g {
                    k += 2.0 * ks;
                }
                for t in 0..3 {
                    if sc.target[s][t] as usize == g && sc.weight[s][t] != 0.0 {
                        k += 2.0 * ks * sc.weight[s][t];
                    }
                }
            }
            k
        })
        .collect()
}

/// This subdomain's part of the stable step: `min 2·sqrt(m/k)` over its owned gridpoints and rigid
/// bodies (s; infinite when it holds nothing stiff), with the inertial masses of its owned entities
/// density-scaled first when `density_scaling`. The model's step is the minimum over subdomains (exact),
/// then [`choose`]. Errors when a mobile gridpoint has no mass (a block with no zones).
pub fn local_stable_step(sub: &mut Subdomain, safety: f64, density_scaling: bool) -> Result<f64, Failure> {
    // Local damping multiplies a force that opposes the motion by (1 + α): the stable step must hold for
    // that stiffer system too, or a mode the Gershgorin bound fits tightly (a sliver zone) grows.
    let amplify = 1.0 + sub.settings.damping;
    let k: Vec<f64> = gridpoint_stiffness(sub).into_iter().map(|x| x * amplify).collect();
    let mut dt = f64::INFINITY;
    for g in 0..sub.gp.n_owned {
        if sub.gp.body[g] != NONE || k[g] <= 0.0 {
            continue;
        }
        if density_scaling {
            sub.gp.mass[g] = k[g] / (4.0 * safety * safety);
        }
        if sub.gp.mass[g] <= 0.0 {
            return Err(Failure::Massless { gridpoint: sub.gp.global[g] });
        }
        dt = dt.min(2.0 * (sub.gp.mass[g] / k[g]).sqrt());
    }
    for b in 0..sub.bodies.n_owned {
        let (s, e) = sub.bodies.gp_range[b];
        let xc = sub.bodies.x[b];
        let kt: f64 = (s..e).map(|g| k[g as usize]).sum();
        let kr: f64 = (s..e).map(|g| k[g as usize] * (sub.gp.x[g as usize] - xc).norm_squared()).sum();
        if kt <= 0.0 {
            continue;
        }
        if density_scaling {
            sub.bodies.mass[b] = kt / (4.0 * safety * safety);
            let i = kr / (4.0 * safety * safety);
            sub.bodies.inv_inertia[b] = nalgebra::Matrix3::identity() / i;
        }
        dt = dt.min(2.0 * (sub.bodies.mass[b] / kt).sqrt());
        let inv = sub.bodies.inv_inertia[b];
        let imin = 1.0 / inv.symmetric_eigenvalues().max();
        if kr > 0.0 {
            dt = dt.min(2.0 * (imin / kr).sqrt());
        }
    }
    Ok(dt)
}

/// The time step from the minimum `dt_min` of the subdomains' stable steps: `safety·dt_min`, or the
/// `fixed` step when it is not above that. Errors when nothing is stiff or `fixed` is too large.
pub fn choose(dt_min: f64, safety: f64, fixed: Option<f64>) -> Result<f64, Failure> {
    if !dt_min.is_finite() {
        return Err(Failure::NothingStiff);
    }
    let stable = safety * dt_min;
    match fixed {
        Some(t) if t > stable * (1.0 + 1e-12) => Err(Failure::StepAboveStable { fixed: t, stable }),
        Some(t) => Ok(t),
        None => Ok(stable),
    }
}
