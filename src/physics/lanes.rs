//! The mechanical step's three owned loops on x86-64 with AVX (chosen at run time; the portable loops
//! of `physics::zones` and `physics::integrate` everywhere else, for the last zones of a range, and for
//! the steps that measure the unbalance):
//!
//! - [`zone_forces`]: the small-strain zone loop four zones at a time, one zone per lane — strain
//!   increment `Δε = sym(Σ_c v_c ⊗ ∇N_c)·Δt`, the isotropic elastic increment, corner forces
//!   `f_c = −V·σ·∇N_c` (N; tension positive);
//! - [`gather_forces`]: a gridpoint's staged corner forces and sub-contact shares summed as one register
//!   `[x, y, z, ·]`;
//! - [`integrate_gridpoints`]: local damping, held components and the central-difference update of a
//!   gridpoint's three components at once.
//!
//! Every lane does the portable loop's operations on its zone or component, in the same order, as
//! separate IEEE multiplies, adds and divides (no fused multiply-add: `_mm256_mul_pd`/`_mm256_add_pd`
//! round exactly as the scalar `*` and `+` do), so the results are the same bits as the portable loops'
//! on any processor; unit tests hold them equal. What the lanes change is only how the data reach the
//! arithmetic: the four zones' gradients, stresses and staged forces are contiguous (36, 24 and 48
//! `f64`), loaded and stored as whole registers and transposed in registers; the corner velocities are
//! gathered as pairs and singles. An earlier AVX kernel put one zone's tensor rows into the lanes (one
//! zone per call, masked stores) and ran 1.5–2× slower than the portable loop; across zones, the
//! arithmetic of four zones takes the instructions of one.

use crate::domain::subdomain::{GridpointFields, SubContactFields, ZoneFields};
use crate::laws::elastic::Elastic;
use crate::model::geometry::Vec3;
use std::arch::x86_64::*;

/// Whether the lane kernel can run here (AVX, detected once and cached by the standard library).
/// `GRANITE_ZONE_KERNEL=portable` turns it off, for benchmarks that compare the two loops.
#[inline]
pub fn available() -> bool {
    use std::sync::OnceLock;
    static ON: OnceLock<bool> = OnceLock::new();
    *ON.get_or_init(|| {
        std::is_x86_feature_detected!("avx") && std::env::var("GRANITE_ZONE_KERNEL").as_deref() != Ok("portable")
    })
}

/// Which zone kernel the small-strain step takes on this processor (`"avx"` or `"portable"`).
pub fn kernel_name() -> &'static str {
    if available() {
        "avx"
    } else {
        "portable"
    }
}

/// The four columns `r0..r3` of a 4×4 block returned as its four rows.
#[target_feature(enable = "avx")]
#[inline]
unsafe fn transpose(r: [__m256d; 4]) -> [__m256d; 4] {
    let t0 = _mm256_unpacklo_pd(r[0], r[1]);
    let t1 = _mm256_unpackhi_pd(r[0], r[1]);
    let t2 = _mm256_unpacklo_pd(r[2], r[3]);
    let t3 = _mm256_unpackhi_pd(r[2], r[3]);
    [
        _mm256_permute2f128_pd(t0, t2, 0x20),
        _mm256_permute2f128_pd(t1, t3, 0x20),
        _mm256_permute2f128_pd(t0, t2, 0x31),
        _mm256_permute2f128_pd(t1, t3, 0x31),
    ]
}

/// The `N` values of four zones stored one after the other (`p[N·l + i]`, zone `l`) as `N` lanes of
/// four: blocks of four values transposed in registers, the last `N mod 4` gathered one by one.
#[target_feature(enable = "avx")]
#[inline]
unsafe fn load_lanes<const N: usize>(p: *const f64) -> [__m256d; N] {
    let mut out = [_mm256_setzero_pd(); N];
    for j in 0..N / 4 {
        let rows = [0, 1, 2, 3].map(|l| _mm256_loadu_pd(p.add(l * N + j * 4)));
        let cols = transpose(rows);
        out[j * 4..j * 4 + 4].copy_from_slice(&cols);
    }
    for (i, o) in out.iter_mut().enumerate().skip(N / 4 * 4) {
        *o = _mm256_set_pd(*p.add(3 * N + i), *p.add(2 * N + i), *p.add(N + i), *p.add(i));
    }
    out
}

/// The inverse of [`load_lanes`] for `N` a multiple of four.
#[target_feature(enable = "avx")]
#[inline]
unsafe fn store_lanes<const N: usize>(p: *mut f64, vals: &[__m256d; N]) {
    for j in 0..N / 4 {
        let rows = transpose([vals[j * 4], vals[j * 4 + 1], vals[j * 4 + 2], vals[j * 4 + 3]]);
        for (l, r) in rows.iter().enumerate() {
            _mm256_storeu_pd(p.add(l * N + j * 4), *r);
        }
    }
}

/// The lane kernel over `range` (owned zones of the block chunk starting at zone `chunk`, or ghost
/// zones: either way their staging slots are consecutive); returns the first zone it left for the
/// portable loop (fewer than four remain).
///
/// # Safety
/// The processor must have AVX ([`available`]).
#[target_feature(enable = "avx")]
pub unsafe fn zone_forces(
    z: &mut ZoneFields,
    v: &[Vec3],
    elastic: &Elastic,
    dt: f64,
    chunk: usize,
    range: std::ops::Range<usize>,
) -> usize {
    let (start, groups) = (range.start, range.len() / 4);
    check_range(z, &range, v.len());
    let k = Increment::new(elastic, dt);
    let vp = v.as_ptr() as *const f64;
    for q in 0..groups {
        let k0 = start + 4 * q;
        let nodes = [z.nodes[k0], z.nodes[k0 + 1], z.nodes[k0 + 2], z.nodes[k0 + 3]];
        // g[3c + b]: ∂N_c/∂x_b of the four zones; corner 0's as `ZoneFields::grads` forms it.
        let stored: [__m256d; 9] = load_lanes::<9>(z.grad.as_ptr().add(k0) as *const f64);
        let mut g = [_mm256_setzero_pd(); 12];
        for b in 0..3 {
            g[b] = _mm256_sub_pd(_mm256_sub_pd(_mm256_sub_pd(g[b], stored[b]), stored[3 + b]), stored[6 + b]);
        }
        g[3..].copy_from_slice(&stored);
        let mut l = [[_mm256_setzero_pd(); 3]; 3];
        for c in 0..4 {
            let vi = corner_vectors(vp, &nodes, c);
            for (la, va) in l.iter_mut().zip(vi) {
                for (lab, b) in la.iter_mut().zip(0..3) {
                    *lab = _mm256_add_pd(*lab, _mm256_mul_pd(va, g[3 * c + b]));
                }
            }
        }
        let sp = z.stress.as_mut_ptr().add(k0) as *mut f64;
        let s = load_lanes_4x6(sp);
        let vol = _mm256_loadu_pd(z.volume.as_ptr().add(k0));
        k.apply(z, k0, chunk, &l, s, &g, vol);
    }
    start + 4 * groups
}

/// The vectors (velocities, positions: `Vec3` rows at `p`) of corner `c` of four zones, as three lanes
/// `[x, y, z]`: pairs and singles, unpacked.
#[target_feature(enable = "avx")]
#[inline]
unsafe fn corner_vectors(p: *const f64, nodes: &[[u32; 4]; 4], c: usize) -> [__m256d; 3] {
    let at = |lane: usize| p.add(3 * nodes[lane][c] as usize);
    let a = _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(at(0))), _mm_loadu_pd(at(2)), 1);
    let b = _mm256_insertf128_pd(_mm256_castpd128_pd256(_mm_loadu_pd(at(1))), _mm_loadu_pd(at(3)), 1);
    let z = _mm256_set_pd(*at(3).add(2), *at(2).add(2), *at(1).add(2), *at(0).add(2));
    [_mm256_unpacklo_pd(a, b), _mm256_unpackhi_pd(a, b), z]
}

/// `p·q` of 3×3 lane matrices, each entry `(p_i0·q_0j + p_i1·q_1j) + p_i2·q_2j` as the portable `mul`.
#[target_feature(enable = "avx")]
#[inline]
unsafe fn mat_mul(p: &[[__m256d; 3]; 3], q: &[[__m256d; 3]; 3]) -> [[__m256d; 3]; 3] {
    let mut out = [[_mm256_setzero_pd(); 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, e) in row.iter_mut().enumerate() {
            *e = _mm256_add_pd(
                _mm256_add_pd(_mm256_mul_pd(p[i][0], q[0][j]), _mm256_mul_pd(p[i][1], q[1][j])),
                _mm256_mul_pd(p[i][2], q[2][j]),
            );
        }
    }
    out
}

/// `p·qᵀ`, each entry `(p_i0·q_j0 + p_i1·q_j1) + p_i2·q_j2`.
#[target_feature(enable = "avx")]
#[inline]
unsafe fn mat_mul_t(p: &[[__m256d; 3]; 3], q: &[[__m256d; 3]; 3]) -> [[__m256d; 3]; 3] {
    let mut out = [[_mm256_setzero_pd(); 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, e) in row.iter_mut().enumerate() {
            *e = _mm256_add_pd(
                _mm256_add_pd(_mm256_mul_pd(p[i][0], q[j][0]), _mm256_mul_pd(p[i][1], q[j][1])),
                _mm256_mul_pd(p[i][2], q[j][2]),
            );
        }
    }
    out
}

/// `a·b − c·d`.
#[target_feature(enable = "avx")]
#[inline]
unsafe fn cross_term(a: __m256d, b: __m256d, c: __m256d, d: __m256d) -> __m256d {
    _mm256_sub_pd(_mm256_mul_pd(a, b), _mm256_mul_pd(c, d))
}

/// The large-strain zone loop of [`super::zones::zone_forces_large`] four zones at a time, with its
/// operations in its order: the mid-step corners `x − v·(½Δt)`, the volume and gradients of
/// `model::tetrahedron` (the determinant and the 3×3 inverse as nalgebra 0.33 writes them: cofactors,
/// then each entry divided by the determinant; a zone whose determinant is zero keeps its reference
/// gradients and volume), the velocity gradient, the Cayley rotation of `rotate_with_spin`, the elastic
/// increment and the corner forces. Returns the first zone left for the portable loop.
///
/// # Safety
/// The processor must have AVX ([`available`]).
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx")]
pub unsafe fn zone_forces_large(
    z: &mut ZoneFields,
    x: &[Vec3],
    v: &[Vec3],
    elastic: &Elastic,
    dt: f64,
    chunk: usize,
    range: std::ops::Range<usize>,
) -> usize {
    let (start, groups) = (range.start, range.len() / 4);
    check_range(z, &range, v.len().min(x.len()));
    let k = Increment::new(elastic, dt);
    let (dtv, half_dt) = (_mm256_set1_pd(dt), _mm256_set1_pd(0.5 * dt));
    let (half, quarter, one, two, six) =
        (_mm256_set1_pd(0.5), _mm256_set1_pd(0.25), _mm256_set1_pd(1.0), _mm256_set1_pd(2.0), _mm256_set1_pd(6.0));
    let (zero, sign) = (_mm256_setzero_pd(), _mm256_set1_pd(-0.0));
    let (vp, xp) = (v.as_ptr() as *const f64, x.as_ptr() as *const f64);
    for q in 0..groups {
        let k0 = start + 4 * q;
        let nodes = [z.nodes[k0], z.nodes[k0 + 1], z.nodes[k0 + 2], z.nodes[k0 + 3]];
        // Plain loops, not `array::from_fn`: a closure does not take this function's target feature, and
        // one left out of line here (as a build of 2026-12-23 did) cost 10 % of the large-strain step.
        let (mut vel, mut mid) = ([[zero; 3]; 4], [[zero; 3]; 4]);
        for c in 0..4 {
            vel[c] = corner_vectors(vp, &nodes, c);
            let xc = corner_vectors(xp, &nodes, c);
            for a in 0..3 {
                mid[c][a] = _mm256_sub_pd(xc[a], _mm256_mul_pd(vel[c][a], half_dt));
            }
        }
        // `model::tetrahedron(mid)`: the columns e1, e2, e3 of the matrix `m`.
        let mut e = [[zero; 3]; 3];
        for i in 0..3 {
            for a in 0..3 {
                e[i][a] = _mm256_sub_pd(mid[i + 1][a], mid[0][a]);
            }
        }
        let m = |r: usize, c: usize| e[c][r];
        let minor_12_23 = cross_term(m(1, 1), m(2, 2), m(2, 1), m(1, 2));
        let minor_11_23 = cross_term(m(1, 0), m(2, 2), m(2, 0), m(1, 2));
        let minor_11_22 = cross_term(m(1, 0), m(2, 1), m(2, 0), m(1, 1));
        let det = _mm256_add_pd(
            _mm256_sub_pd(_mm256_mul_pd(m(0, 0), minor_12_23), _mm256_mul_pd(m(0, 1), minor_11_23)),
            _mm256_mul_pd(m(0, 2), minor_11_22),
        );
        let inv = [
            [
                _mm256_div_pd(minor_12_23, det),
                _mm256_div_pd(cross_term(m(0, 2), m(2, 1), m(2, 2), m(0, 1)), det),
                _mm256_div_pd(cross_term(m(0, 1), m(1, 2), m(1, 1), m(0, 2)), det),
            ],
            [
                _mm256_div_pd(_mm256_xor_pd(minor_11_23, sign), det),
                _mm256_div_pd(cross_term(m(0, 0), m(2, 2), m(2, 0), m(0, 2)), det),
                _mm256_div_pd(cross_term(m(0, 2), m(1, 0), m(1, 2), m(0, 0)), det),
            ],
            [
                _mm256_div_pd(minor_11_22, det),
                _mm256_div_pd(cross_term(m(0, 1), m(2, 0), m(2, 1), m(0, 0)), det),
                _mm256_div_pd(cross_term(m(0, 0), m(1, 1), m(1, 0), m(0, 1)), det),
            ],
        ];
        // Degenerate (determinant zero): the reference gradients and volume.
        let flat = _mm256_cmp_pd::<_CMP_EQ_OQ>(det, zero);
        let stored: [__m256d; 9] = load_lanes::<9>(z.grad.as_ptr().add(k0) as *const f64);
        let mut g = [zero; 12];
        for b in 0..3 {
            let reference0 = _mm256_sub_pd(_mm256_sub_pd(_mm256_sub_pd(zero, stored[b]), stored[3 + b]), stored[6 + b]);
            let g0 = _mm256_sub_pd(_mm256_sub_pd(_mm256_sub_pd(zero, inv[0][b]), inv[1][b]), inv[2][b]);
            g[b] = _mm256_blendv_pd(g0, reference0, flat);
            for k in 0..3 {
                g[3 * (k + 1) + b] = _mm256_blendv_pd(inv[k][b], stored[3 * k + b], flat);
            }
        }
        let vol = _mm256_andnot_pd(sign, _mm256_div_pd(det, six));
        let vol = _mm256_blendv_pd(vol, _mm256_loadu_pd(z.volume.as_ptr().add(k0)), flat);
        // The velocity gradient with these gradients.
        let mut l = [[zero; 3]; 3];
        for (c, vc) in vel.iter().enumerate() {
            for (la, va) in l.iter_mut().zip(vc) {
                for (lab, b) in la.iter_mut().zip(0..3) {
                    *lab = _mm256_add_pd(*lab, _mm256_mul_pd(*va, g[3 * c + b]));
                }
            }
        }
        // `rotate_with_spin`: the stress turned by the Cayley rotation of the step's spin.
        let sp = z.stress.as_mut_ptr().add(k0) as *mut f64;
        let s = load_lanes_4x6(sp);
        let h = |a: usize, b: usize| _mm256_mul_pd(_mm256_mul_pd(quarter, _mm256_sub_pd(l[a][b], l[b][a])), dtv);
        let sk = [[zero, h(0, 1), h(0, 2)], [h(1, 0), zero, h(1, 2)], [h(2, 0), h(2, 1), zero]];
        let a2 = _mm256_add_pd(
            _mm256_add_pd(_mm256_mul_pd(sk[2][1], sk[2][1]), _mm256_mul_pd(sk[0][2], sk[0][2])),
            _mm256_mul_pd(sk[1][0], sk[1][0]),
        );
        let f = _mm256_div_pd(two, _mm256_add_pd(one, a2));
        let sk2 = mat_mul(&sk, &sk);
        let mut rot = [[zero; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                let delta = if i == j { one } else { zero };
                rot[i][j] = _mm256_add_pd(delta, _mm256_mul_pd(f, _mm256_add_pd(sk[i][j], sk2[i][j])));
            }
        }
        let sm = [[s[0], s[3], s[5]], [s[3], s[1], s[4]], [s[5], s[4], s[2]]];
        let r = mat_mul_t(&mat_mul(&rot, &sm), &rot);
        let s = [
            r[0][0],
            r[1][1],
            r[2][2],
            _mm256_mul_pd(half, _mm256_add_pd(r[0][1], r[1][0])),
            _mm256_mul_pd(half, _mm256_add_pd(r[1][2], r[2][1])),
            _mm256_mul_pd(half, _mm256_add_pd(r[2][0], r[0][2])),
        ];
        k.apply(z, k0, chunk, &l, s, &g, vol);
    }
    start + 4 * groups
}

/// The zones `range` lie in the columns, and their corners below `points` (the gridpoints read):
/// checked once for the range (one pass the compiler vectorises, over data the loop then finds in
/// cache), not corner by corner.
fn check_range(z: &ZoneFields, range: &std::ops::Range<usize>, points: usize) {
    assert!(
        range.end <= z.nodes.len().min(z.grad.len()).min(z.stress.len()).min(z.volume.len()),
        "zones outside the columns"
    );
    let highest = z.nodes[range.clone()].iter().flatten().copied().max().unwrap_or(0);
    assert!(range.is_empty() || (highest as usize) < points, "zone corner outside the gridpoints");
}

/// What both zone kernels end with: the strain increment `sym(l)·Δt` (as `symmetric_part`), the elastic
/// increment (as `Elastic::add_increment`, its constants computed once: the same values, so the same
/// bits), the stresses stored, and the corner forces `f_c = −V·σ·∇N_c` staged (as `stage_corner_forces`).
struct Increment {
    lame: __m256d,
    two_g: __m256d,
    dt: __m256d,
    half: __m256d,
    sign: __m256d,
}

impl Increment {
    #[target_feature(enable = "avx")]
    #[inline]
    unsafe fn new(elastic: &Elastic, dt: f64) -> Self {
        Increment {
            lame: _mm256_set1_pd(elastic.lame()),
            two_g: _mm256_set1_pd(2.0 * elastic.shear),
            dt: _mm256_set1_pd(dt),
            half: _mm256_set1_pd(0.5),
            sign: _mm256_set1_pd(-0.0),
        }
    }

    /// The four zones from `k0` (of the chunk starting at `chunk`): velocity gradient `l`, stresses `s`
    /// before the increment, gradients `g[3c + b]`, volumes `vol`.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx")]
    #[inline]
    unsafe fn apply(
        &self,
        z: &mut ZoneFields,
        k0: usize,
        chunk: usize,
        l: &[[__m256d; 3]; 3],
        mut s: [__m256d; 6],
        g: &[__m256d; 12],
        vol: __m256d,
    ) {
        let dtv = self.dt;
        let de = [
            _mm256_mul_pd(l[0][0], dtv),
            _mm256_mul_pd(l[1][1], dtv),
            _mm256_mul_pd(l[2][2], dtv),
            shear_rate(self.half, l[0][1], l[1][0], dtv),
            shear_rate(self.half, l[1][2], l[2][1], dtv),
            shear_rate(self.half, l[2][0], l[0][2], dtv),
        ];
        let lm = _mm256_mul_pd(self.lame, _mm256_add_pd(_mm256_add_pd(de[0], de[1]), de[2]));
        for i in 0..3 {
            s[i] = _mm256_add_pd(s[i], _mm256_add_pd(lm, _mm256_mul_pd(self.two_g, de[i])));
        }
        for i in 3..6 {
            s[i] = _mm256_add_pd(s[i], _mm256_mul_pd(self.two_g, de[i]));
        }
        store_lanes_4x6(z.stress.as_mut_ptr().add(k0) as *mut f64, &s);
        let nvol = _mm256_xor_pd(vol, self.sign);
        let mut f = [_mm256_setzero_pd(); 12];
        for c in 0..4 {
            let gc = [g[3 * c], g[3 * c + 1], g[3 * c + 2]];
            f[3 * c] = traction_row(nvol, [s[0], s[3], s[5]], gc);
            f[3 * c + 1] = traction_row(nvol, [s[3], s[1], s[4]], gc);
            f[3 * c + 2] = traction_row(nvol, [s[5], s[4], s[2]], gc);
        }
        let slot = z.slot(k0, chunk);
        assert!(slot + 4 <= z.force.len(), "staging slots outside the buffer");
        store_lanes::<12>(z.force.as_mut_ptr().add(slot) as *mut f64, &f);
    }
}

/// `½·(p + q)·Δt`, as `symmetric_part` computes a shear component.
#[target_feature(enable = "avx")]
#[inline]
unsafe fn shear_rate(half: __m256d, p: __m256d, q: __m256d, dt: __m256d) -> __m256d {
    _mm256_mul_pd(_mm256_mul_pd(half, _mm256_add_pd(p, q)), dt)
}

/// `−V·(s_a·g_0 + s_b·g_1 + s_c·g_2)`, one component of a corner force as `stage_corner_forces` sums it.
#[target_feature(enable = "avx")]
#[inline]
unsafe fn traction_row(nvol: __m256d, s: [__m256d; 3], g: [__m256d; 3]) -> __m256d {
    let sum =
        _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(s[0], g[0]), _mm256_mul_pd(s[1], g[1])), _mm256_mul_pd(s[2], g[2]));
    _mm256_mul_pd(nvol, sum)
}

/// The six stress lanes of four zones stored one after the other (`p[6l + i]`).
#[target_feature(enable = "avx")]
#[inline]
unsafe fn load_lanes_4x6(p: *const f64) -> [__m256d; 6] {
    let rows = [0, 1, 2, 3].map(|l| _mm256_loadu_pd(p.add(6 * l)));
    let c = transpose(rows);
    let pair = |l: usize| _mm_loadu_pd(p.add(6 * l + 4));
    let a = _mm256_insertf128_pd(_mm256_castpd128_pd256(pair(0)), pair(2), 1);
    let b = _mm256_insertf128_pd(_mm256_castpd128_pd256(pair(1)), pair(3), 1);
    [c[0], c[1], c[2], c[3], _mm256_unpacklo_pd(a, b), _mm256_unpackhi_pd(a, b)]
}

/// The inverse of [`load_lanes_4x6`].
#[target_feature(enable = "avx")]
#[inline]
unsafe fn store_lanes_4x6(p: *mut f64, s: &[__m256d; 6]) {
    let rows = transpose([s[0], s[1], s[2], s[3]]);
    for (l, r) in rows.iter().enumerate() {
        _mm256_storeu_pd(p.add(6 * l), *r);
    }
    let lo = _mm256_unpacklo_pd(s[4], s[5]);
    let hi = _mm256_unpackhi_pd(s[4], s[5]);
    _mm_storeu_pd(p.add(4), _mm256_castpd256_pd128(lo));
    _mm_storeu_pd(p.add(6 + 4), _mm256_castpd256_pd128(hi));
    _mm_storeu_pd(p.add(12 + 4), _mm256_extractf128_pd(lo, 1));
    _mm_storeu_pd(p.add(18 + 4), _mm256_extractf128_pd(hi, 1));
}

/// [`super::integrate::gather_forces`] without the force magnitudes (`measure` false): each gridpoint's
/// force as one register `[x, y, z, ·]`, its staged corner forces added in the gather lists' order with
/// one load and one add each (the fourth lane adds the next value of the buffer and is dropped), so
/// every component takes the portable gather's additions in its order: the same bits. The staging
/// buffer ends with a slot of padding, so that the last corner's load stays inside it. (Summing four
/// gridpoints side by side, four chains of additions instead of one, measured slower.)
///
/// # Safety
/// The processor must have AVX ([`available`]).
#[target_feature(enable = "avx")]
pub unsafe fn gather_forces(
    gp: &mut GridpointFields,
    zones: &ZoneFields,
    sc: &SubContactFields,
    gravity: Vec3,
    range: std::ops::Range<usize>,
) {
    let zf = zones.force.as_flattened();
    let (zp, limit) = (zf.as_ptr() as *const f64, zf.len());
    for g in range {
        let base = gp.load[g] + gravity * gp.real_mass[g];
        let mut f = _mm256_set_pd(0.0, base[2], base[1], base[0]);
        for &e in &gp.stage_csr[gp.zone_start[g] as usize..gp.zone_start[g + 1] as usize] {
            let e = e as usize;
            assert!(e + 1 < limit, "staged corner outside the buffer");
            f = _mm256_add_pd(f, _mm256_loadu_pd(zp.add(3 * e)));
        }
        for &(s, w) in &gp.sc_csr[gp.sc_start[g] as usize..gp.sc_start[g + 1] as usize] {
            let c = sc.force[s as usize];
            f = _mm256_add_pd(f, _mm256_mul_pd(_mm256_set_pd(0.0, c[2], c[1], c[0]), _mm256_set1_pd(w)));
        }
        let mut out = [0.0f64; 4];
        _mm256_storeu_pd(out.as_mut_ptr(), f);
        gp.force[g] = Vec3::new(out[0], out[1], out[2]);
    }
}

/// [`super::integrate::integrate_gridpoints`] without the measures (`measure` false): a gridpoint's three
/// components in one register — local damping by sign masks instead of branches, the held components
/// blended in — with the portable update's operations per component: the same bits.
///
/// # Safety
/// The processor must have AVX ([`available`]).
#[target_feature(enable = "avx")]
pub unsafe fn integrate_gridpoints(
    gp: &mut GridpointFields,
    range: std::ops::Range<usize>,
    alpha: f64,
    dt: f64,
    reset: bool,
) {
    let (alpha, dtv, zero, sign) =
        (_mm256_set1_pd(alpha), _mm256_set1_pd(dt), _mm256_setzero_pd(), _mm256_set1_pd(-0.0));
    let lane = |on: bool| if on { f64::from_bits(u64::MAX) } else { 0.0 };
    let held: [__m256d; 8] =
        std::array::from_fn(|m| _mm256_set_pd(0.0, lane(m & 4 != 0), lane(m & 2 != 0), lane(m & 1 != 0)));
    let load = |p: &Vec3| _mm256_set_pd(0.0, p[2], p[1], p[0]);
    let store = |r: __m256d| {
        let mut out = [0.0f64; 4];
        _mm256_storeu_pd(out.as_mut_ptr(), r);
        Vec3::new(out[0], out[1], out[2])
    };
    for g in range {
        if gp.body[g] != crate::model::NONE {
            continue;
        }
        let f = load(&gp.force[g]);
        let v = if reset { zero } else { load(&gp.v[g]) };
        let damp = _mm256_mul_pd(alpha, _mm256_andnot_pd(sign, f));
        let up = _mm256_cmp_pd::<_CMP_GT_OQ>(v, zero);
        let down = _mm256_cmp_pd::<_CMP_LT_OQ>(v, zero);
        let fd = _mm256_blendv_pd(f, _mm256_sub_pd(f, damp), up);
        let fd = _mm256_blendv_pd(fd, _mm256_add_pd(f, damp), down);
        let moved = _mm256_add_pd(v, _mm256_mul_pd(_mm256_div_pd(fd, _mm256_set1_pd(gp.mass[g])), dtv));
        let v = _mm256_blendv_pd(moved, load(&gp.vfix[g]), held[(gp.fix[g] & 7) as usize]);
        gp.v[g] = store(v);
        gp.x[g] = store(_mm256_add_pd(load(&gp.x[g]), _mm256_mul_pd(v, dtv)));
    }
}
