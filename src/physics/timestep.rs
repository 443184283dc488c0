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
use crate::model::NONE;

/// Per-gridpoint stiffness bounds (N/m).
pub fn gridpoint_stiffness(sub: &Subdomain) -> Vec<f64> {
    let e = &sub.settings.elastic;
    let pm = e.lame() + 2.0 * e.shear;
    let mut k = vec![0.0; sub.gp.x.len()];
    for z in 0..sub.zones.nodes.len() {
        let g = &sub.zones.grad[z];
        let norms: Vec<f64> = g.iter().map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()).collect();
        let sum: f64 = norms.iter().sum();
        for c in 0..4 {
            k[sub.zones.nodes[z][c] as usize] += pm * sub.zones.volume[z] * norms[c] * sum;
        }
    }
    for s in 0..sub.sc.node.len() {
        let law = &sub.laws[sub.sc.joint[s] as usize];
        let ks = law.kn().max(law.ks()) * sub.sc.area[s];
        k[sub.sc.node[s] as usize] += 2.0 * ks;
        for t in 0..3 {
            k[sub.sc.target[s][t] as usize] += 2.0 * ks * sub.sc.weight[s][t];
        }
    }
    k
}

/// Computes and stores the time step (and the scaled masses when `density_scaling`). Returns Δt (s).
/// Errors when a mobile gridpoint has no mass (a block with no zones) or nothing is stiff.
pub fn set_timestep(
    sub: &mut Subdomain,
    safety: f64,
    density_scaling: bool,
    fixed: Option<f64>,
) -> Result<f64, String> {
    // Local damping multiplies a force that opposes the motion by (1 + α): the stable step must hold for
    // that stiffer system too, or a mode the Gershgorin bound fits tightly (a sliver zone) grows.
    let amplify = 1.0 + sub.settings.damping;
    let k: Vec<f64> = gridpoint_stiffness(sub).into_iter().map(|x| x * amplify).collect();
    let mut dt = f64::INFINITY;
    for g in 0..sub.gp.x.len() {
        if sub.gp.body[g] != NONE || k[g] <= 0.0 {
            continue;
        }
        if density_scaling {
            sub.gp.mass[g] = k[g] / (4.0 * safety * safety);
        }
        if sub.gp.mass[g] <= 0.0 {
            return Err(format!("gridpoint {} has no mass", sub.gp.global[g]));
        }
        dt = dt.min(2.0 * (sub.gp.mass[g] / k[g]).sqrt());
    }
    for b in 0..sub.bodies.x.len() {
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
    if !dt.is_finite() {
        return Err("nothing in the model is stiff: no zones and no contacts".into());
    }
    let stable = safety * dt;
    let chosen = match fixed {
        Some(t) if t > stable * (1.0 + 1e-12) => {
            return Err(format!("mechanics.timestep = {t:e} s is above the stable step {stable:e} s"));
        }
        Some(t) => t,
        None => stable,
    };
    sub.settings.dt = chosen;
    Ok(chosen)
}
