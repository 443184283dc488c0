//! Zone stage: strain increments from gridpoint velocities, the elastic stress update, and corner forces.
//!
//! Constant-strain tetrahedra, small strain: `Δε = sym(Σ_i ∇N_i ⊗ v_i)·Δt`, `Δσ = λ·tr(Δε)·I + 2G·Δε`
//! (tension positive), corner force `f_i = −V·σ·∇N_i` (N). By default the reference gradients and volumes
//! are used throughout (small-displacement formulation).
//!
//! Large strain (`mechanics.large_strain`, [`zone_forces_large`]): `∇N_i` and `V` from the mid-step corner
//! positions every step, and the stress carried with the material's spin before the increment is added —
//! the Jaumann rate, `σ ← Q·σ·Qᵀ + Δσ(Δε)` with `Q` the Cayley rotation of `ω = skew(Σ_i v_i ⊗ ∇N_i)·Δt` —
//! so that a block turned as a whole keeps its stress, turned with it, and gains none (to rounding).
//!
//! Optional mixed discretisation (`mechanics.mixed = true`, after 3DEC's nodal mixed discretisation):
//! each zone's volumetric strain increment is replaced by the mean over its corners of the volume-weighted
//! nodal average of the surrounding zones' volumetric increments, the deviatoric part kept. It removes the
//! volumetric locking and the zone-to-zone scatter of constant-strain tetrahedra; it needs the nodal values
//! of ghost gridpoints, one more forward exchange of a scalar per step.
//!
//! On x86-64 processors with AVX the zone loop runs a 4-wide kernel (`zones::avx`) that does, lane by lane,
//! the same IEEE operations in the same order as the scalar code (no fused multiply-add, no reordered
//! sums), so the results are the same bits on any processor; a test holds the two to bitwise equality.

use crate::domain::subdomain::ZoneFields;
use crate::laws::elastic::Elastic;
use crate::model::geometry::Vec3;

/// Updates the stresses of the zones `range` and stages their corner forces (`ZoneFields::slot`: owned
/// zones of one block chunk, or ghost zones).
pub fn compute_zone_forces(z: &mut ZoneFields, v: &[Vec3], elastic: &Elastic, dt: f64, range: std::ops::Range<usize>) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the processor has AVX, the only requirement of the kernel.
        unsafe { avx::zone_forces(z, v, elastic, dt, range) };
        return;
    }
    zone_forces_scalar(z, v, elastic, dt, range);
}

/// The portable zone loop of [`compute_zone_forces`] (the reference of the AVX kernel).
pub fn zone_forces_scalar(z: &mut ZoneFields, v: &[Vec3], elastic: &Elastic, dt: f64, range: std::ops::Range<usize>) {
    let start = range.start;
    for k in range {
        let de = strain_increment(z, v, dt, k);
        elastic.add_increment(&mut z.stress[k], &de);
        corner_forces(z, k, start);
    }
}

/// Large-strain zone loop of [`compute_zone_forces`] (portable code only). For each zone: gradients and
/// volume at the mid-step positions `x − ½·Δt·v` (the configuration halfway through the motion the
/// velocities `v` made, so that a rigid rotation gives an exactly skew velocity gradient and no strain), the
/// stress turned through the step's spin, the elastic increment, and the corner forces with the same
/// gradients (half a step behind the positions: an error of the order of one step's motion against the
/// zone size, which does not accumulate). A zone degenerate there keeps its reference gradients and volume.
pub fn zone_forces_large(
    z: &mut ZoneFields,
    x: &[Vec3],
    v: &[Vec3],
    elastic: &Elastic,
    dt: f64,
    range: std::ops::Range<usize>,
) {
    let start = range.start;
    for k in range {
        let nodes = z.nodes[k];
        let mid = nodes.map(|n| x[n as usize] - v[n as usize] * (0.5 * dt));
        let (vol, g) =
            crate::model::tetrahedron(mid).map(|(vol, g)| (vol.abs(), g)).unwrap_or((z.volume[k], z.grad[k]));
        let l = velocity_gradient(v, nodes, &g);
        let s = &mut z.stress[k];
        *s = rotate_with_spin(s, &l, dt);
        elastic.add_increment(s, &symmetric_part(&l, dt));
        let s = *s;
        let slot = z.slot(k, start);
        stage_corner_forces(&mut z.force[slot], &s, &g, vol);
    }
}

/// The stress `s` (`[xx, yy, zz, xy, yz, zx]`) turned through the spin of one step, `ω = ½(l − lᵀ)·Δt`
/// (`l[a][b] = ∂v_a/∂x_b`): `Q·s·Qᵀ` with the Cayley rotation `Q = (I − ω/2)⁻¹(I + ω/2)` (Hughes and
/// Winget 1980), an exact rotation whatever the step, which to first order is the Jaumann update
/// `s + ω·s − s·ω`. For the skew `S = ω/2` with axial vector `a`, `Q = I + 2/(1 + |a|²)·(S + S²)`.
fn rotate_with_spin(s: &[f64; 6], l: &[[f64; 3]; 3], dt: f64) -> [f64; 6] {
    let h = |a: usize, b: usize| 0.25 * (l[a][b] - l[b][a]) * dt;
    let sk = [[0.0, h(0, 1), h(0, 2)], [h(1, 0), 0.0, h(1, 2)], [h(2, 0), h(2, 1), 0.0]];
    let a2 = sk[2][1] * sk[2][1] + sk[0][2] * sk[0][2] + sk[1][0] * sk[1][0];
    let f = 2.0 / (1.0 + a2);
    let mul = |p: &[[f64; 3]; 3], q: &[[f64; 3]; 3]| -> [[f64; 3]; 3] {
        std::array::from_fn(|i| std::array::from_fn(|j| p[i][0] * q[0][j] + p[i][1] * q[1][j] + p[i][2] * q[2][j]))
    };
    let sk2 = mul(&sk, &sk);
    let q: [[f64; 3]; 3] =
        std::array::from_fn(|i| std::array::from_fn(|j| f64::from(u8::from(i == j)) + f * (sk[i][j] + sk2[i][j])));
    let m = [[s[0], s[3], s[5]], [s[3], s[1], s[4]], [s[5], s[4], s[2]]];
    let qm = mul(&q, &m);
    let r: [[f64; 3]; 3] =
        std::array::from_fn(|i| std::array::from_fn(|j| qm[i][0] * q[j][0] + qm[i][1] * q[j][1] + qm[i][2] * q[j][2]));
    [r[0][0], r[1][1], r[2][2], 0.5 * (r[0][1] + r[1][0]), 0.5 * (r[1][2] + r[2][1]), 0.5 * (r[2][0] + r[0][2])]
}

/// Strain increment `Δε = sym(∇v)·Δt` of zone `k` (`[xx, yy, zz, xy, yz, zx]`, tensor shear).
#[inline(always)]
fn strain_increment(z: &ZoneFields, v: &[Vec3], dt: f64, k: usize) -> [f64; 6] {
    symmetric_part(&velocity_gradient(v, z.nodes[k], &z.grad[k]), dt)
}

/// Velocity gradient `l[a][b] = Σ_c v_c[a]·∇N_c[b]` of a zone with corners `nodes` and gradients `g`
/// (summed over the corners in order, so every caller gets the same bits).
#[inline(always)]
fn velocity_gradient(v: &[Vec3], nodes: [u32; 4], g: &[[f64; 3]; 4]) -> [[f64; 3]; 3] {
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
    l
}

/// `sym(l)·Δt` as `[xx, yy, zz, xy, yz, zx]` from the velocity gradient rows `l[a][b] = ∂v_a/∂x_b`
/// (the first three of each row: the AVX kernel's rows carry a padding lane).
#[inline(always)]
fn symmetric_part<const N: usize>(l: &[[f64; N]; 3], dt: f64) -> [f64; 6] {
    [
        l[0][0] * dt,
        l[1][1] * dt,
        l[2][2] * dt,
        0.5 * (l[0][1] + l[1][0]) * dt,
        0.5 * (l[1][2] + l[2][1]) * dt,
        0.5 * (l[2][0] + l[0][2]) * dt,
    ]
}

/// Corner forces `f_i = −V·σ·∇N_i` of zone `k` from its current stress, staged for the chunk starting
/// at `chunk_start`.
#[inline(always)]
fn corner_forces(z: &mut ZoneFields, k: usize, chunk_start: usize) {
    let s = z.stress[k];
    let g = z.grad[k];
    let vol = z.volume[k];
    let slot = z.slot(k, chunk_start);
    stage_corner_forces(&mut z.force[slot], &s, &g, vol);
}

/// `f_i = −V·σ·∇N_i` for the four corners, into one staging slot.
#[inline(always)]
fn stage_corner_forces(f: &mut [[f64; 3]; 4], s: &[f64; 6], g: &[[f64; 3]; 4], vol: f64) {
    for c in 0..4 {
        let gi = g[c];
        f[c][0] = -vol * (s[0] * gi[0] + s[3] * gi[1] + s[5] * gi[2]);
        f[c][1] = -vol * (s[3] * gi[0] + s[1] * gi[1] + s[4] * gi[2]);
        f[c][2] = -vol * (s[5] * gi[0] + s[4] * gi[1] + s[2] * gi[2]);
    }
}

/// Mixed discretisation, pass 1: the strain increments of the zones `range`, kept for pass 3.
pub fn compute_strains(z: &mut ZoneFields, v: &[Vec3], dt: f64, range: std::ops::Range<usize>) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the processor has AVX.
        unsafe { avx::strains(z, v, dt, range) };
        return;
    }
    for k in range {
        z.de[k] = strain_increment(z, v, dt, k);
    }
}

/// Mixed discretisation, pass 2: the volume-weighted mean volumetric strain increment of the zones
/// around each owned gridpoint `range`, summed in gather order (deterministic).
pub fn nodal_volumetric(
    gp: &mut crate::domain::subdomain::GridpointFields,
    z: &ZoneFields,
    range: std::ops::Range<usize>,
) {
    for g in range {
        let (mut num, mut den) = (0.0, 0.0);
        for &e in &gp.zone_csr[gp.zone_start[g] as usize..gp.zone_start[g + 1] as usize] {
            let k = (e / 4) as usize;
            let d = z.de[k];
            num += z.volume[k] * (d[0] + d[1] + d[2]);
            den += z.volume[k];
        }
        gp.ev[g] = if den > 0.0 { num / den } else { 0.0 };
    }
}

/// Mixed discretisation, pass 3: each zone's volumetric strain increment replaced by the mean of its
/// corners' nodal values (deviatoric part kept), then the stress update and corner forces.
pub fn apply_mixed_strains(z: &mut ZoneFields, ev: &[f64], elastic: &Elastic, range: std::ops::Range<usize>) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the processor has AVX.
        unsafe { avx::mixed(z, ev, elastic, range) };
        return;
    }
    let start = range.start;
    for k in range {
        mixed_stress(z, ev, elastic, k);
        corner_forces(z, k, start);
    }
}

/// The mixed stress update of zone `k` (pass 3 without the corner forces).
#[inline(always)]
fn mixed_stress(z: &mut ZoneFields, ev: &[f64], elastic: &Elastic, k: usize) {
    let n = z.nodes[k];
    let mixed = 0.25 * (ev[n[0] as usize] + ev[n[1] as usize] + ev[n[2] as usize] + ev[n[3] as usize]);
    let mut d = z.de[k];
    let shift = (mixed - (d[0] + d[1] + d[2])) / 3.0;
    d[0] += shift;
    d[1] += shift;
    d[2] += shift;
    elastic.add_increment(&mut z.stress[k], &d);
}

/// The 4-wide kernel of the zone loop. Each vector holds one row or column of a 3×3 tensor (the fourth
/// lane is padding and never stored), and every lane sees exactly the scalar code's operation sequence:
/// the velocity gradient rows accumulate `0 + v₀g₀ + v₁g₁ + v₂g₂ + v₃g₃` corner by corner, and each corner
/// force is `(−V)·((σ₀·g_x + σ₁·g_y) + σ₂·g_z)` with σ's columns. Written with intrinsics because the
/// compiler does not vectorise the array-of-structures layout on its own (nor may it, keeping the bits).
#[cfg(target_arch = "x86_64")]
mod avx {
    use super::{symmetric_part, Elastic, Vec3, ZoneFields};
    use std::arch::x86_64::*;

    /// Velocity gradient rows `l[a][·]` of zone `k`, times nothing yet (see [`super::strain_increment`]).
    #[inline]
    #[target_feature(enable = "avx")]
    fn gradient_rows(z: &ZoneFields, v: &[Vec3], k: usize) -> [[f64; 4]; 3] {
        let nodes = z.nodes[k];
        let g: *const f64 = z.grad[k].as_ptr().cast();
        let last = _mm256_setr_epi64x(-1, -1, -1, 0);
        let (mut r0, mut r1, mut r2) = (_mm256_setzero_pd(), _mm256_setzero_pd(), _mm256_setzero_pd());
        for c in 0..4 {
            let vi = &v[nodes[c] as usize];
            // SAFETY: corners 0..2 read 4 of the zone's 12 gradient values from 3c (at most index 9 < 12);
            // corner 3 reads its 3 values with a masked load.
            let gi = unsafe {
                if c < 3 {
                    _mm256_loadu_pd(g.add(3 * c))
                } else {
                    _mm256_maskload_pd(g.add(9), last)
                }
            };
            let (v0, v1, v2) = (_mm256_broadcast_sd(&vi[0]), _mm256_broadcast_sd(&vi[1]), _mm256_broadcast_sd(&vi[2]));
            r0 = _mm256_add_pd(r0, _mm256_mul_pd(v0, gi));
            r1 = _mm256_add_pd(r1, _mm256_mul_pd(v1, gi));
            r2 = _mm256_add_pd(r2, _mm256_mul_pd(v2, gi));
        }
        let mut l = [[0.0f64; 4]; 3];
        // SAFETY: each row is 4 f64s.
        unsafe {
            _mm256_storeu_pd(l[0].as_mut_ptr(), r0);
            _mm256_storeu_pd(l[1].as_mut_ptr(), r1);
            _mm256_storeu_pd(l[2].as_mut_ptr(), r2);
        }
        l
    }

    /// The strain increment of zone `k`, as [`super::strain_increment`].
    #[inline]
    #[target_feature(enable = "avx")]
    fn strain_increment(z: &ZoneFields, v: &[Vec3], dt: f64, k: usize) -> [f64; 6] {
        let l = gradient_rows(z, v, k);
        symmetric_part(&l, dt)
    }

    /// The corner forces of zone `k`, as [`super::corner_forces`].
    #[inline]
    #[target_feature(enable = "avx")]
    fn corner_forces(z: &mut ZoneFields, k: usize, chunk_start: usize) {
        let s = z.stress[k];
        let g: *const f64 = z.grad[k].as_ptr().cast();
        let nv = _mm256_set1_pd(-z.volume[k]);
        let col0 = _mm256_setr_pd(s[0], s[3], s[5], 0.0);
        let col1 = _mm256_setr_pd(s[3], s[1], s[4], 0.0);
        let col2 = _mm256_setr_pd(s[5], s[4], s[2], 0.0);
        let slot = z.slot(k, chunk_start);
        let f: *mut f64 = z.force[slot].as_mut_ptr().cast();
        let last = _mm256_setr_epi64x(-1, -1, -1, 0);
        for c in 0..4 {
            // SAFETY: reads the zone's own 12 gradient values; corners 0..2 store 4 lanes from 3c into the
            // slot's 12 values (the fourth lane lands on the next corner's first, rewritten right after),
            // corner 3 stores 3 lanes with a mask.
            unsafe {
                let (gx, gy, gz) = (
                    _mm256_broadcast_sd(&*g.add(3 * c)),
                    _mm256_broadcast_sd(&*g.add(3 * c + 1)),
                    _mm256_broadcast_sd(&*g.add(3 * c + 2)),
                );
                let sum = _mm256_add_pd(
                    _mm256_add_pd(_mm256_mul_pd(col0, gx), _mm256_mul_pd(col1, gy)),
                    _mm256_mul_pd(col2, gz),
                );
                let fc = _mm256_mul_pd(nv, sum);
                if c < 3 {
                    _mm256_storeu_pd(f.add(3 * c), fc);
                } else {
                    _mm256_maskstore_pd(f.add(9), last, fc);
                }
            }
        }
    }

    /// [`super::compute_strains`] in 4-wide vectors.
    #[target_feature(enable = "avx")]
    pub fn strains(z: &mut ZoneFields, v: &[Vec3], dt: f64, range: std::ops::Range<usize>) {
        for k in range {
            z.de[k] = strain_increment(z, v, dt, k);
        }
    }

    /// [`super::apply_mixed_strains`] with the 4-wide corner forces.
    #[target_feature(enable = "avx")]
    pub fn mixed(z: &mut ZoneFields, ev: &[f64], elastic: &Elastic, range: std::ops::Range<usize>) {
        let start = range.start;
        for k in range {
            super::mixed_stress(z, ev, elastic, k);
            corner_forces(z, k, start);
        }
    }

    /// [`super::zone_forces_scalar`] in 4-wide vectors.
    #[target_feature(enable = "avx")]
    pub fn zone_forces(z: &mut ZoneFields, v: &[Vec3], elastic: &Elastic, dt: f64, range: std::ops::Range<usize>) {
        let start = range.start;
        for k in range {
            let de = strain_increment(z, v, dt, k);
            elastic.add_increment(&mut z.stress[k], &de);
            corner_forces(z, k, start);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stressed zone turned as a whole by 90° about an oblique axis, in 300 steps whose velocities are
    /// the chords of the exact rotation: with large strain its stress is the initial one turned (to
    /// rounding); the small-strain loop leaves it unturned and adds a spurious strain.
    #[test]
    fn a_zone_turned_as_a_whole_keeps_its_stress_turned_with_it() {
        let x0 =
            [Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.1, 0.0), Vec3::new(0.2, 0.9, 0.1), Vec3::new(0.1, 0.3, 1.1)];
        let (vol, grad) = crate::model::tetrahedron(x0).expect("a tetrahedron");
        let s0 = [-5e6, 1e6, 2e6, 0.5e6, -0.3e6, 0.8e6];
        let zone = || ZoneFields {
            nodes: vec![[0, 1, 2, 3]],
            grad: vec![grad],
            volume: vec![vol],
            stress: vec![s0],
            n_owned: 1,
            chunk_cap: 1,
            force: vec![[[0.0; 3]; 4]],
            ..Default::default()
        };
        let (mut large, mut small) = (zone(), zone());
        let axis = nalgebra::Unit::new_normalize(Vec3::new(1.0, 2.0, 3.0));
        let (steps, dt) = (300, 1e-3);
        let elastic = Elastic::from_young_poisson(50e9, 0.25);
        let at = |n: usize| {
            let r = nalgebra::Rotation3::from_axis_angle(&axis, std::f64::consts::FRAC_PI_2 * n as f64 / steps as f64);
            x0.map(|p| r * p)
        };
        for n in 1..=steps {
            let (before, now) = (at(n - 1), at(n));
            let v: Vec<Vec3> = (0..4).map(|c| (now[c] - before[c]) / dt).collect();
            zone_forces_large(&mut large, &now, &v, &elastic, dt, 0..1);
            zone_forces_scalar(&mut small, &v, &elastic, dt, 0..1);
        }
        let r = nalgebra::Rotation3::from_axis_angle(&axis, std::f64::consts::FRAC_PI_2).into_inner();
        let m = |s: &[f64; 6]| nalgebra::Matrix3::new(s[0], s[3], s[5], s[3], s[1], s[4], s[5], s[4], s[2]);
        let want = r * m(&s0) * r.transpose();
        let err = |s: &[f64; 6]| (m(s) - want).abs().max() / 5e6;
        assert!(err(&large.stress[0]) < 1e-10, "large strain: {:e} of |σ|", err(&large.stress[0]));
        assert!(err(&small.stress[0]) > 0.1, "small strain should miss it: {:e}", err(&small.stress[0]));
        // The corner forces of a zone in equilibrium sum to zero.
        let sum: [f64; 3] = std::array::from_fn(|a| large.force[0].iter().map(|f| f[a]).sum::<f64>());
        assert!(sum.iter().all(|f| f.abs() < 1e-9 * 5e6), "{sum:?}");
    }

    /// Zones with random corners, gradients, volumes and stresses, and velocities that include signed
    /// zeros, subnormals and widely scaled values: the AVX kernel gives the scalar code's bits.
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn avx_kernel_is_bitwise_the_scalar_one() {
        if !std::arch::is_x86_feature_detected!("avx") {
            eprintln!("no AVX here: nothing to compare");
            return;
        }
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut rnd = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        let val = |r: u64| -> f64 {
            match r % 8 {
                0 => 0.0,
                1 => -0.0,
                2 => f64::MIN_POSITIVE * 0.25 * ((r >> 8) % 7) as f64,
                _ => {
                    let m = ((r >> 11) as f64 / (1u64 << 53) as f64) - 0.5;
                    m * 10f64.powi(((r >> 3) % 24) as i32 - 12)
                }
            }
        };
        let (nz, ng) = (257usize, 101usize);
        let v: Vec<Vec3> = (0..ng).map(|_| Vec3::new(val(rnd()), val(rnd()), val(rnd()))).collect();
        let mut z = ZoneFields::default();
        for _ in 0..nz {
            z.nodes.push([0, 1, 2, 3].map(|_| (rnd() % ng as u64) as u32));
            z.grad.push([[0.0; 3]; 4].map(|_| [0.0; 3].map(|_| val(rnd()))));
            z.volume.push(val(rnd()).abs());
            z.stress.push([0.0; 6].map(|_| val(rnd()) * 1e6));
        }
        z.n_owned = nz;
        z.chunk_cap = nz;
        z.force = vec![[[f64::NAN; 3]; 4]; nz];
        let elastic = Elastic::from_young_poisson(60e9, 0.25);
        let mut a = z.clone();
        zone_forces_scalar(&mut z, &v, &elastic, 1.3e-7, 0..nz);
        // SAFETY: AVX was detected above.
        unsafe { avx::zone_forces(&mut a, &v, &elastic, 1.3e-7, 0..nz) };
        let bits = |x: &ZoneFields| -> Vec<u64> {
            x.stress.iter().flatten().chain(x.force.iter().flatten().flatten()).map(|f| f.to_bits()).collect()
        };
        let (want, got) = (bits(&z), bits(&a));
        let first = want.iter().zip(&got).position(|(w, g)| w != g);
        assert_eq!(first, None, "first differing value (stresses, then corner forces)");

        // The mixed discretisation's passes 1 and 3, from the state just reached.
        let ev: Vec<f64> = (0..ng).map(|_| val(rnd())).collect();
        z.de = vec![[f64::NAN; 6]; nz];
        let mut a = z.clone();
        for k in 0..nz {
            z.de[k] = strain_increment(&z, &v, 1.3e-7, k);
            mixed_stress(&mut z, &ev, &elastic, k);
            corner_forces(&mut z, k, 0);
        }
        // SAFETY: AVX was detected above.
        unsafe {
            avx::strains(&mut a, &v, 1.3e-7, 0..nz);
            avx::mixed(&mut a, &ev, &elastic, 0..nz);
        }
        let de_bits = |x: &ZoneFields| -> Vec<u64> { x.de.iter().flatten().map(|f| f.to_bits()).collect() };
        assert_eq!(de_bits(&z), de_bits(&a), "strain increments");
        let (want, got) = (bits(&z), bits(&a));
        let first = want.iter().zip(&got).position(|(w, g)| w != g);
        assert_eq!(first, None, "mixed: first differing value (stresses, then corner forces)");
        assert!(z.force.iter().flatten().flatten().all(|f| !f.is_nan()), "every corner force written");
    }
}
