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
//! The small-strain loop has two forms with the same bits: the portable one here (no fused
//! multiply-add, no reordered sums — Rust contracts no floating-point operations — so the same bits on
//! any processor), and four zones a lane in `physics::lanes` (x86-64 with AVX, chosen at run time),
//! which does each zone's operations in the same order. An earlier AVX kernel put one zone's tensor rows
//! in the lanes and ran 1.5–2× slower than the portable loop; across zones the lanes run 1.2–1.45× faster
//! than it (issue 37, benches/README.md). Units: m, s, Pa, N.

#[cfg(target_arch = "x86_64")]
use super::lanes;
use crate::domain::subdomain::ZoneFields;
use crate::laws::elastic::Elastic;
use crate::model::geometry::Vec3;

/// Updates the stresses of the zones `range` and stages their corner forces (`ZoneFields::slot`: owned
/// zones of the block chunk starting at zone `chunk`, or ghost zones). `range` may be a piece of the
/// chunk (`Subdomain::pieces`).
pub fn compute_zone_forces(
    z: &mut ZoneFields,
    v: &[Vec3],
    elastic: &Elastic,
    dt: f64,
    chunk: usize,
    range: std::ops::Range<usize>,
) {
    let mut rest = range.clone();
    #[cfg(target_arch = "x86_64")]
    if lanes::available() {
        let head = lane_start(z, chunk, &range);
        compute_zone_forces_portable(z, v, elastic, dt, chunk, range.start..head);
        // SAFETY: the processor has AVX (checked at run time); the kernel reads and writes only the
        // zones of `range`, their corners' velocities and their staging slots.
        rest.start = unsafe { lanes::zone_forces(z, v, elastic, dt, chunk, head..range.end) };
    }
    compute_zone_forces_portable(z, v, elastic, dt, chunk, rest);
}

/// Where the lane kernel may start in `range`: at the first zone four consecutive ring slots follow
/// (a multiple of four from the chunk's start, `ZoneFields::slot`); ghost zones' slots always follow.
/// The zones before it go one at a time, with the same bits.
fn lane_start(z: &ZoneFields, chunk: usize, range: &std::ops::Range<usize>) -> usize {
    if range.start >= z.n_owned {
        return range.start;
    }
    (range.start + (4 - (range.start - chunk) % 4) % 4).min(range.end)
}

/// The zone loop of [`compute_zone_forces`] one zone at a time: the reference for the lane kernel
/// ([`lanes`], x86-64), and its last zones.
pub fn compute_zone_forces_portable(
    z: &mut ZoneFields,
    v: &[Vec3],
    elastic: &Elastic,
    dt: f64,
    chunk: usize,
    range: std::ops::Range<usize>,
) {
    for k in range {
        let de = strain_increment(z, v, dt, k);
        elastic.add_increment(&mut z.stress[k], &de);
        corner_forces(z, k, chunk);
    }
}

/// Large-strain zone loop of [`compute_zone_forces`] (four zones a lane on AVX, `lanes::zone_forces_large`, the
/// same bits). For each zone: gradients and
/// volume at the mid-step positions `x − ½·Δt·v` (the configuration halfway through the motion the
/// velocities `v` made, so that a rigid rotation gives an exactly skew velocity gradient and no strain), the
/// stress turned through the step's spin, the elastic increment, and the corner forces with the same
/// gradients (half a step behind the positions: an error of the order of one step's motion against the
/// zone size, which does not accumulate). A zone degenerate there keeps its reference gradients and volume.
#[allow(clippy::too_many_arguments)]
pub fn zone_forces_large(
    z: &mut ZoneFields,
    x: &[Vec3],
    v: &[Vec3],
    elastic: &Elastic,
    dt: f64,
    chunk: usize,
    range: std::ops::Range<usize>,
) {
    let mut rest = range.clone();
    #[cfg(target_arch = "x86_64")]
    if lanes::available() {
        let head = lane_start(z, chunk, &range);
        zone_forces_large_portable(z, x, v, elastic, dt, chunk, range.start..head);
        // SAFETY: the processor has AVX (checked at run time).
        rest.start = unsafe { lanes::zone_forces_large(z, x, v, elastic, dt, chunk, head..range.end) };
    }
    zone_forces_large_portable(z, x, v, elastic, dt, chunk, rest);
}

/// [`zone_forces_large`] one zone at a time: the reference for its lane kernel, and its last zones.
#[allow(clippy::too_many_arguments)]
pub fn zone_forces_large_portable(
    z: &mut ZoneFields,
    x: &[Vec3],
    v: &[Vec3],
    elastic: &Elastic,
    dt: f64,
    chunk: usize,
    range: std::ops::Range<usize>,
) {
    for k in range {
        let nodes = z.nodes[k];
        let mid: [Vec3; 4] = std::array::from_fn(|c| x[nodes[c] as usize] - v[nodes[c] as usize] * (0.5 * dt));
        let (vol, g) =
            crate::model::tetrahedron(mid).map(|(vol, g)| (vol.abs(), g)).unwrap_or((z.volume[k], z.grads(k)));
        let l = velocity_gradient(v, nodes, &g);
        let s = &mut z.stress[k];
        *s = rotate_with_spin(s, &l, dt);
        elastic.add_increment(s, &symmetric_part(&l, dt));
        let s = *s;
        let slot = z.slot(k, chunk);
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
    symmetric_part(&velocity_gradient(v, z.nodes[k], &z.grads(k)), dt)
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

/// `sym(l)·Δt` as `[xx, yy, zz, xy, yz, zx]` from the velocity gradient rows `l[a][b] = ∂v_a/∂x_b`.
#[inline(always)]
fn symmetric_part(l: &[[f64; 3]; 3], dt: f64) -> [f64; 6] {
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
    let g = z.grads(k);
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
pub fn apply_mixed_strains(
    z: &mut ZoneFields,
    ev: &[f64],
    elastic: &Elastic,
    chunk: usize,
    range: std::ops::Range<usize>,
) {
    for k in range {
        mixed_stress(z, ev, elastic, k);
        corner_forces(z, k, chunk);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The lane kernel (where the processor takes it) gives the portable loop's bits: stresses and staged
    /// forces of owned chunks of every length mod 4, and of ghost zones, over many steps.
    #[test]
    fn the_lane_kernel_gives_the_portable_loops_bits() {
        let mut rng = crate::model::rng::SplitMix64(0x2545_f491_4f6c_dd1du64);
        let mut rnd = move || rng.next_f64() * 2.0 - 1.0;
        // A ring of 16 slots: chunks of 9 owned zones, and a piece starting off the lanes' alignment.
        let (n_gp, n_owned, n_ghost, ring) = (40usize, 23usize, 7usize, 16usize);
        let nz = n_owned + n_ghost;
        let mut z = ZoneFields {
            nodes: (0..nz)
                .map(|_| std::array::from_fn(|_| ((rnd() + 1.0) * 0.5 * n_gp as f64) as u32 % n_gp as u32))
                .collect(),
            grad: (0..nz).map(|_| std::array::from_fn(|_| std::array::from_fn(|_| rnd() * 40.0))).collect(),
            volume: (0..nz).map(|_| (rnd() + 1.5) * 1e-3).collect(),
            stress: (0..nz).map(|_| std::array::from_fn(|_| rnd() * 1e7)).collect(),
            n_owned,
            ring,
            force: vec![[[0.0; 3]; 4]; ring + n_ghost + 1],
            ..Default::default()
        };
        z.stress[3][1] = -0.0;
        let elastic = Elastic::from_young_poisson(37e9, 0.21);
        let mut other = z.clone();
        // Chunks of 9, 9 and 5 owned zones (lengths 1 and 0 mod 4), the ghosts (3 mod 4), and a piece
        // of the first chunk that does not start at its start.
        let ranges = [0..9, 9..18, 18..23, 23..30, 2..7];
        for step in 0..20 {
            let v: Vec<Vec3> = (0..n_gp).map(|_| Vec3::new(rnd(), rnd(), rnd()) * 1e-3).collect();
            for r in ranges.iter().cloned() {
                let chunk = if r.start == 2 { 0 } else { r.start };
                compute_zone_forces(&mut z, &v, &elastic, 1e-4, chunk, r.clone());
                compute_zone_forces_portable(&mut other, &v, &elastic, 1e-4, chunk, r.clone());
                let bits = |f: &ZoneFields| -> Vec<u64> {
                    f.force.iter().flatten().flatten().chain(f.stress.iter().flatten()).map(|x| x.to_bits()).collect()
                };
                assert_eq!(bits(&z), bits(&other), "step {step}, zones {r:?}");
            }
        }
        // Large strain, with positions near the velocities' corners, and two zones made flat (all four
        // corners at one point) so that they keep their reference gradients.
        let x: Vec<Vec3> = (0..n_gp).map(|g| Vec3::new(g as f64 * 0.1, rnd() * 0.05, (g % 7) as f64 * 0.08)).collect();
        z.nodes[5] = [7, 7, 7, 7];
        z.nodes[24] = [3, 3, 3, 3];
        let mut other = z.clone();
        for step in 0..10 {
            let v: Vec<Vec3> = (0..n_gp).map(|_| Vec3::new(rnd(), rnd(), rnd()) * 1e-2).collect();
            for r in ranges.iter().cloned() {
                let chunk = if r.start == 2 { 0 } else { r.start };
                zone_forces_large(&mut z, &x, &v, &elastic, 1e-3, chunk, r.clone());
                zone_forces_large_portable(&mut other, &x, &v, &elastic, 1e-3, chunk, r.clone());
                let bits = |f: &ZoneFields| -> Vec<u64> {
                    f.force.iter().flatten().flatten().chain(f.stress.iter().flatten()).map(|x| x.to_bits()).collect()
                };
                assert_eq!(bits(&z), bits(&other), "large strain, step {step}, zones {r:?}");
            }
        }
        #[cfg(target_arch = "x86_64")]
        eprintln!("zone kernel: {}", lanes::kernel_name());
    }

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
            grad: vec![[grad[1], grad[2], grad[3]]],
            volume: vec![vol],
            stress: vec![s0],
            n_owned: 1,
            ring: 4,
            force: vec![[[0.0; 3]; 4]; 5],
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
            zone_forces_large(&mut large, &now, &v, &elastic, dt, 0, 0..1);
            compute_zone_forces(&mut small, &v, &elastic, dt, 0, 0..1);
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
}
