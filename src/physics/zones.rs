//! Zone stage: strain increments from gridpoint velocities, the elastic stress update, and corner forces.
//!
//! Constant-strain tetrahedra, small strain: `Δε = sym(Σ_i ∇N_i ⊗ v_i)·Δt`, `Δσ = λ·tr(Δε)·I + 2G·Δε`
//! (tension positive), corner force `f_i = −V·σ·∇N_i` (N). Reference gradients are used throughout
//! (small-displacement formulation; large rotations of deformable blocks are not yet corrected).

use crate::domain::subdomain::ZoneFields;
use crate::laws::elastic::Elastic;
use crate::model::geometry::Vec3;

/// Updates the stresses of the zones `range` and writes their corner forces.
pub fn compute_zone_forces(z: &mut ZoneFields, v: &[Vec3], elastic: &Elastic, dt: f64, range: std::ops::Range<usize>) {
    for k in range {
        let nodes = z.nodes[k];
        let g = &z.grad[k];
        // Velocity gradient L_ab = Σ_i v_i,a ∂N_i/∂x_b.
        let mut l = [[0.0f64; 3]; 3];
        for c in 0..4 {
            let vi = v[nodes[c] as usize];
            let gi = g[c];
            for a in 0..3 {
                l[a][0] += vi[a] * gi[0];
                l[a][1] += vi[a] * gi[1];
                l[a][2] += vi[a] * gi[2];
            }
        }
        let de = [
            l[0][0] * dt,
            l[1][1] * dt,
            l[2][2] * dt,
            0.5 * (l[0][1] + l[1][0]) * dt,
            0.5 * (l[1][2] + l[2][1]) * dt,
            0.5 * (l[2][0] + l[0][2]) * dt,
        ];
        let s = &mut z.stress[k];
        elastic.add_increment(s, &de);
        let vol = z.volume[k];
        let f = &mut z.force[k];
        for c in 0..4 {
            let gi = g[c];
            f[c][0] = -vol * (s[0] * gi[0] + s[3] * gi[1] + s[5] * gi[2]);
            f[c][1] = -vol * (s[3] * gi[0] + s[1] * gi[1] + s[4] * gi[2]);
            f[c][2] = -vol * (s[5] * gi[0] + s[4] * gi[1] + s[2] * gi[2]);
        }
    }
}
