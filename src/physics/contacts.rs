//! Contact stage: relative motion of each sub-contact, its joint law, and the force on side a.
//!
//! Relative velocity of side b's opposite point with respect to side a's gridpoint,
//! `Δu = (Σ w_j v_bj − v_a)·Δt`, is split in the fixed contact frame `[n, t1, t2]` (n out of side a):
//! opening `Δu·n` (positive = opening), shear `(Δu·t1, Δu·t2)`. The law returns tractions (tension
//! positive); the force on side a is `A·(σ_n·n + τ1·t1 + τ2·t2)` and side b's points receive `−w_j` of it.
//! The law is chosen once per batch (one joint definition), never per sub-contact.
//!
//! Fluid pressure (eq 3.10, SPEC.md): the law works in effective stress; a sub-contact with a flow node
//! carries the total normal traction `σ_n − p` (tension positive, `p` pushes the faces apart), so its
//! force is `A·((σ_n − p)·n + τ1·t1 + τ2·t2)`. Without a flow node `p = 0` (the same bits as before).
//!
//! Large strain (`mechanics.large_strain`): the frame is not fixed but turned, every step, by the smallest
//! rotation that takes the reference normal of the sub-contact's target triangle (side b, `tri_n0`) to its
//! current normal ([`current_frame`]); the stored shear components ride with it (the traction turns
//! with the faces, as 3DEC rotates the shear force onto the current plane). The frame is a function of
//! the current positions, so it is not state: a restart, which restores the positions, rebuilds it. The
//! target point and the area stay those of the start (no new contact search).
//!
//! When: at the end of a mechanical step, from the velocities that step produced (the motion it just
//! made), so that after every step the joint states describe the same positions as the gridpoints — a
//! history row is one state. The forces stay in the scratch buffer for the next step's gather; at the start
//! of a run (or a restart) they are rebuilt from the stored tractions by [`refresh_contact_forces`].

use crate::domain::subdomain::SubContactFields;
use crate::laws::joint::JointLaw;
use crate::laws::joint::{JointIncrement, JointState, Traction};
use crate::model::geometry::{triangle_normal, Vec3};

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn run_batch<F: Fn(&JointState, &JointIncrement) -> (Traction, JointState)>(
    sc: &mut SubContactFields,
    v: &[Vec3],
    x: Option<&[Vec3]>,
    p: &[f64],
    dt: f64,
    range: std::ops::Range<usize>,
    law: F,
) {
    let end = range.end;
    let mut k = range.start;
    while k < end {
        // A group of sub-contacts at a time: first their increments (gathers and dot products, no
        // branches), then their laws, so that the velocity loads of a group overlap instead of each
        // waiting behind a law. The same operations on the same values as one sub-contact at a time,
        // so the same bits.
        let len = GROUP.min(end - k);
        let mut incs = [JointIncrement::default(); GROUP];
        let mut frames = [[Vec3::zeros(); 3]; GROUP];
        for i in 0..len {
            let k = k + i;
            if k + PREFETCH_AHEAD < end {
                prefetch_velocities(sc, v, k + PREFETCH_AHEAD);
            }
            let t = sc.target[k];
            let w = sc.weight[k];
            let vb = v[t[0] as usize] * w[0] + v[t[1] as usize] * w[1] + v[t[2] as usize] * w[2];
            let du = (vb - v[sc.node[k] as usize]) * dt;
            let [n, t1, t2] = match x {
                None => sc.frame[k],
                Some(x) => current_frame(sc, x, k),
            };
            frames[i] = [n, t1, t2];
            incs[i] = JointIncrement { du_n: du.dot(&n), ds: [du.dot(&t1), du.dot(&t2)] };
        }
        for i in 0..len {
            let k = k + i;
            let [n, t1, t2] = frames[i];
            let (tr, new) = law(&sc.state[k], &incs[i]);
            sc.state[k] = new;
            let total = tr.sigma_n - pressure(sc, p, k);
            sc.force[k] = (n * total + t1 * tr.tau[0] + t2 * tr.tau[1]) * sc.area[k];
        }
        k += len;
    }
}

/// Sub-contacts per group of [`run_batch`].
const GROUP: usize = 8;

/// The frame of sub-contact `k` at the positions `x` (large strain): the reference frame turned by the
/// smallest rotation taking the target triangle's reference normal to its current one (Rodrigues:
/// `R·y = c·y + w × y + w·(w·y)/(1 + c)`, `w = m0 × m`, `c = m0·m`). A triangle turned by half a turn or
/// more, or degenerate, keeps the reference frame (it cannot be told apart from a mirror).
#[inline(always)]
pub fn current_frame(sc: &SubContactFields, x: &[Vec3], k: usize) -> [Vec3; 3] {
    let m0 = sc.tri_n0[k];
    let m = triangle_normal(x, sc.target[k]);
    let c = m0.dot(&m);
    let f = sc.frame[k];
    if c <= -1.0 + 1e-9 || m == Vec3::zeros() {
        return f;
    }
    let w = m0.cross(&m);
    let r = 1.0 / (1.0 + c);
    f.map(|y| y * c + w.cross(&y) + w * (w.dot(&y) * r))
}

/// How many sub-contacts ahead the loop asks for the velocities it will read.
const PREFETCH_AHEAD: usize = 8;

/// Asks the cache for the velocities of sub-contact `k`'s gridpoint and target corners. The zone stage
/// has just streamed the whole model through the cache, and the targets lie on another block, so
/// without it two thirds of this stage's time in the paper's Voronoi specimen was waiting on these
/// loads. A hint only: no effect on any value.
#[inline(always)]
fn prefetch_velocities(sc: &SubContactFields, v: &[Vec3], k: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        let t = sc.target[k];
        for g in [sc.node[k], t[0], t[1], t[2]] {
            if let Some(x) = v.get(g as usize) {
                // SAFETY: a prefetch reads nothing and faults on no address; the pointer is in bounds.
                unsafe {
                    std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>((x as *const Vec3).cast())
                };
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (sc, v, k);
}

/// The fluid pressure on sub-contact `k` (Pa; 0 without a flow node).
#[inline(always)]
fn pressure(sc: &SubContactFields, p: &[f64], k: usize) -> f64 {
    match sc.fnode[k] {
        crate::model::NONE => 0.0,
        n => p[n as usize],
    }
}

/// Updates every sub-contact's joint state and writes its force on side a, with the fluid pressures `p`
/// of the local flow nodes; with `x` (the current positions, large strain) in the current frames.
pub fn compute_contact_forces(
    sc: &mut SubContactFields,
    laws: &[JointLaw],
    v: &[Vec3],
    x: Option<&[Vec3]>,
    p: &[f64],
    dt: f64,
) {
    for b in 0..sc.batches.len() {
        let (j, s, e) = sc.batches[b];
        let range = s as usize..e as usize;
        match laws[j as usize] {
            JointLaw::Cohesive(l) => run_batch(sc, v, x, p, dt, range, |o, i| l.update(o, i)),
            JointLaw::Coulomb(l) => run_batch(sc, v, x, p, dt, range, |o, i| l.update(o, i)),
        }
    }
}

/// The force on side a of every sub-contact from its stored traction (no law update): what the last
/// [`compute_contact_forces`] wrote, rebuilt at the start of a run or restart (the same arithmetic, so the
/// same bits), with the fluid pressures `p` as they are now (after a flow interval, so that the next
/// step pushes with the new pressures, as a restart from that point does).
pub fn refresh_contact_forces(sc: &mut SubContactFields, x: Option<&[Vec3]>, p: &[f64]) {
    for k in 0..sc.node.len() {
        let [n, t1, t2] = match x {
            None => sc.frame[k],
            Some(x) => current_frame(sc, x, k),
        };
        let st = &sc.state[k];
        let total = st.sigma_n - pressure(sc, p, k);
        sc.force[k] = (n * total + t1 * st.tau[0] + t2 * st.tau[1]) * sc.area[k];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The frame follows its target triangle: turned by a rotation about an axis in the triangle's plane it
    /// is the reference frame turned by the same rotation; unmoved it is the reference frame, bit for bit.
    #[test]
    fn the_frame_turns_with_its_target_triangle() {
        let x0 = vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.3, 0.0, 0.0), Vec3::new(0.1, 0.2, 0.0)];
        let n = Vec3::new(0.0, 0.0, -1.0);
        let (t1, t2) = crate::model::geometry::plane_basis(&n);
        let mut sc = SubContactFields::default();
        sc.target.push([0, 1, 2]);
        sc.frame.push([n, t1, t2]);
        sc.tri_n0.push(triangle_normal(&x0, [0, 1, 2]));
        assert_eq!(current_frame(&sc, &x0, 0), [n, t1, t2]);
        let axis = nalgebra::Unit::new_normalize(Vec3::new(1.0, -2.0, 0.0));
        for angle in [1e-4, 0.3, 1.2] {
            let r = nalgebra::Rotation3::from_axis_angle(&axis, angle);
            let x: Vec<Vec3> = x0.iter().map(|p| r * p + Vec3::new(5.0, 1.0, -2.0)).collect();
            let got = current_frame(&sc, &x, 0);
            for (g, w) in got.iter().zip([n, t1, t2]) {
                assert!((g - r * w).norm() < 1e-14, "angle {angle}: {g:?} against {:?}", r * w);
            }
        }
    }
}
