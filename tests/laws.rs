//! Joint-law kernels along load paths, against the closed forms of SPEC.md.

#![allow(clippy::needless_range_loop)]

use granite::laws::joint::cohesive::{energy_constant, softening, CohesiveInput, CriticalOpening};
use granite::laws::joint::{flags, CohesiveParams, CoulombParams, JointIncrement, JointState};

fn table1(critical: CriticalOpening) -> CohesiveParams {
    CohesiveParams::resolve(&CohesiveInput {
        kn: 2.4e12,
        ks: None,
        tension: 10e6,
        cohesion: 20e6,
        friction_deg: 50.0,
        cohesion_res: 0.4e6,
        friction_res_deg: 35.0,
        dilation_deg: 10.0,
        shear_crit: None,
        c1: 3.0,
        c2: 8.0,
        critical,
    })
    .expect("valid parameters")
}

/// Drives the law in pure opening to `targets` in `n` steps per leg; returns (u, sigma, state) per step.
fn drive(p: &CohesiveParams, targets: &[f64], n: usize) -> Vec<(f64, f64, JointState)> {
    let mut st = JointState::default();
    let mut out = Vec::new();
    for &t in targets {
        let du = (t - st.u_n) / n as f64;
        for _ in 0..n {
            let (tr, s) = p.update(&st, &JointIncrement { du_n: du, ds: [0.0, 0.0] });
            st = s;
            out.push((st.u_n, tr.sigma_n, st));
        }
    }
    out
}

#[test]
fn energy_constants_match_spec() {
    assert!((energy_constant(3.0, 8.0) - 6.3237).abs() < 1e-4, "{}", energy_constant(3.0, 8.0));
    assert!((energy_constant(1.0, 1.0) - 2.6443).abs() < 1e-4);
    assert!((energy_constant(1.0, 10.0) - 9.9459).abs() < 1e-4);
    assert!((softening(3.0, 8.0, 0.0) - 1.0).abs() < 1e-15);
    assert!(softening(3.0, 8.0, 1.0).abs() < 1e-15);
}

#[test]
fn peak_is_tension_at_u_p_and_continuous() {
    let p = table1(CriticalOpening::Lambda(3.0));
    let e = std::f64::consts::E;
    assert!((p.u_p - e * 10e6 / 2.4e12).abs() < 1e-20);
    let at = |u: f64| p.update(&JointState::default(), &JointIncrement { du_n: u, ds: [0.0, 0.0] }).0.sigma_n;
    assert!((at(p.u_p) - 10e6).abs() < 1e-6 * 10e6, "{}", at(p.u_p));
    // The pre-peak curve has its maximum at u_p.
    assert!(at(0.99 * p.u_p) < at(p.u_p) && at(0.5 * p.u_p) < at(p.u_p));
    // Just past the peak, on the envelope, the stress is continuous.
    let path = drive(&p, &[p.u_p * (1.0 + 1e-9)], 1);
    assert!((path[0].1 - 10e6).abs() < 1e-4 * 10e6);
    let h = 1e-7 * p.u_p;
    let below = drive(&p, &[p.u_p - h], 1)[0].1;
    let above = drive(&p, &[p.u_p + h], 1)[0].1;
    assert!((above - below).abs() < 1e-4 * 10e6, "{below} {above}");
}

#[test]
fn softening_energy_equals_g_ic() {
    let e = 50e9;
    let nu: f64 = 0.25;
    let k_ic: f64 = 1.5e6;
    let g_ic = k_ic * k_ic * (1.0 - nu * nu) / e;
    let p = table1(CriticalOpening::FractureEnergy(g_ic));
    let n = 200_000;
    let path = drive(&p, &[p.u_p, p.u_c], n);
    // Trapezoid rule over the softening leg only.
    let soft = &path[n - 1..];
    let mut w = 0.0;
    for k in 1..soft.len() {
        w += 0.5 * (soft[k].1 + soft[k - 1].1) * (soft[k].0 - soft[k - 1].0);
    }
    assert!(((w - g_ic) / g_ic).abs() < 1e-6, "W = {w}, G_IC = {g_ic}");
}

#[test]
fn unload_reload_retraces_and_rejoins() {
    let p = table1(CriticalOpening::Lambda(3.0));
    let um = 2.0 * p.u_p;
    let n = 1000;
    let path = drive(&p, &[um, 1.9 * p.u_p, um, 2.5 * p.u_p], n);
    let sigma_m = path[n - 1].1;
    let d = 0.5;
    assert!((sigma_m - 10e6 * softening(3.0, 8.0, d)).abs() < 1e-6 * 10e6);
    let kdec = p.kn / std::f64::consts::E;
    for k in n..3 * n {
        let (u, s, st) = path[k];
        let expect = (sigma_m - kdec * (um - u)).max(0.0);
        assert!((s - expect).abs() < 1e-6 * 10e6, "step {k}: {s} vs {expect}");
        assert!(st.now & flags::TENSION_SOFT != 0 || u >= um * (1.0 - 1e-12));
    }
    // Unloading and reloading give the same stress at the same opening.
    for k in 0..n {
        let (u1, s1, _) = path[n + k];
        let (u2, s2, _) = path[3 * n - 2 - k];
        assert!((u1 - u2).abs() < 1e-12 * um && (s1 - s2).abs() < 1e-6 * 10e6);
    }
    // Past u_m it is back on the envelope.
    let (u, s, st) = path[4 * n - 1];
    let dd = (u - p.u_p) / (p.u_c - p.u_p);
    assert!((s - 10e6 * softening(3.0, 8.0, dd)).abs() < 1e-6 * 10e6);
    assert!(st.now & flags::TENSION_LOAD != 0);
    // The crack keeps a residual opening at zero stress.
    let zero_at = um - sigma_m / kdec;
    let z = drive(&p, &[um, zero_at - 0.01 * p.u_p], n);
    assert_eq!(z.last().map(|r| r.1), Some(0.0));
}

#[test]
fn zero_stress_after_u_c_and_softened_compression() {
    let p = table1(CriticalOpening::Lambda(3.0));
    let path = drive(&p, &[1.1 * p.u_c, 0.5 * p.u_c, 1.5 * p.u_c, -0.1 * p.u_p], 500);
    for &(u, s, st) in &path[500..] {
        if u >= 0.0 {
            assert_eq!(s, 0.0, "u = {u}");
            if u > 0.0 {
                assert!(st.now & flags::TENSION_OPEN != 0);
            }
        }
    }
    let (u, s, _) = *path.last().expect("path");
    assert!((s - p.kn / std::f64::consts::E * u).abs() < 1e-9 * p.kn * p.u_p);
    // Never softened: compression at kn, and pure compression makes no damage.
    let c = drive(&p, &[-p.u_p, 0.0], 100);
    assert!((c[99].1 - p.kn * -p.u_p).abs() < 1e-6);
    assert_eq!(c[199].2.delta_m, 0.0);
}

#[test]
fn shear_peak_residual_and_dilation_stop() {
    let p = table1(CriticalOpening::Lambda(3.0));
    // Compress to 5 MPa, then shear.
    let mut st = JointState::default();
    let u0 = -5e6 / p.kn;
    st = p.update(&st, &JointIncrement { du_n: u0, ds: [0.0, 0.0] }).1;
    // Shear damages the joint through δ = |s| (u < 0), so the compression softens to kn/e before it slips:
    // the peak is taken with the normal stress of the step before the slip.
    let ds = 1e-8;
    let mut max_tau: f64 = 0.0;
    let mut first_slip = None;
    let mut slip_steps_below_sc = 0usize;
    let mut taus = Vec::new();
    for k in 0..20000 {
        let (tr, s) = p.update(&st, &JointIncrement { du_n: 0.0, ds: [ds, 0.0] });
        st = s;
        max_tau = max_tau.max(tr.tau[0]);
        if first_slip.is_none() && st.now & flags::SLIP != 0 {
            first_slip = Some(k);
        }
        if st.now & flags::SLIP != 0 && st.s[0] < p.shear_crit {
            slip_steps_below_sc += 1;
        }
        taus.push((st.s[0], tr.tau[0], tr.sigma_n, st.u_dil));
    }
    let k0 = first_slip.expect("slips");
    let peak = 20e6 + (-taus[k0 - 1].2) * 50f64.to_radians().tan();
    assert!((taus[k0 - 1].2 - p.kn / std::f64::consts::E * u0).abs() < 1e-6 * 5e6);
    assert!(max_tau <= peak * (1.0 + 1e-9) && max_tau > peak - p.ks * ds * 2.0, "{max_tau} vs {peak}");
    assert!(st.broken);
    let (s_end, tau_end, sig_end, dil_end) = *taus.last().expect("rows");
    // Residual strength with the confinement that dilation adds.
    let res = 0.4e6 + (-sig_end) * 35f64.to_radians().tan();
    assert!((tau_end - res).abs() < 1e-6 * res, "{tau_end} vs {res}");
    // Dilation grows while |s| < s_c and stops after.
    assert!(s_end > p.shear_crit);
    let k_c = taus.iter().position(|r| r.0 >= p.shear_crit).expect("passes s_c");
    assert!(dil_end > 0.0);
    assert_eq!(taus[k_c + 1].3, dil_end);
    // Each slipping step below s_c adds |Δs|·tan ψ; elastic steps (the dilation raised the strength) add none.
    let expect = slip_steps_below_sc as f64 * ds * 10f64.to_radians().tan();
    assert!(slip_steps_below_sc > 100);
    assert!((dil_end - expect).abs() < 1e-9 * expect, "{dil_end} vs {expect}");
}

#[test]
fn mixed_mode_damage_through_effective_displacement() {
    let p = table1(CriticalOpening::Lambda(3.0));
    // Open to 0.6 u_p with a shear of 0.8 u_p: δ = u_p, exactly at the peak: no damage yet.
    let mut st = JointState::default();
    st = p.update(&st, &JointIncrement { du_n: 0.6 * p.u_p, ds: [0.8 * p.u_p, 0.0] }).1;
    assert!((st.delta_m - p.u_p).abs() < 1e-15);
    assert!((st.sigma_n - p.kn * 0.6 * p.u_p / std::f64::consts::E).abs() < 1e-6);
    // More opening: δ > u_p, damaged; stress continuous with the pre-peak value, scaled by u/δ.
    let (tr, s2) = p.update(&st, &JointIncrement { du_n: 1e-6 * p.u_p, ds: [0.0, 0.0] });
    assert!(s2.delta_m > p.u_p && s2.damage(p.u_p, p.u_c) > 0.0);
    assert!((tr.sigma_n - st.sigma_n).abs() < 1e-4 * 10e6);
    // Shear alone under compression damages too.
    let mut c = JointState::default();
    c = p.update(&c, &JointIncrement { du_n: -0.1 * p.u_p, ds: [0.0, 0.0] }).1;
    c = p.update(&c, &JointIncrement { du_n: 0.0, ds: [0.0, 2.0 * p.u_p] }).1;
    assert!((c.damage(p.u_p, p.u_c) - 0.5).abs() < 1e-12);
    // Once softened, compression uses kn/e.
    assert!((c.sigma_n - p.kn / std::f64::consts::E * -0.1 * p.u_p).abs() < 1e-3);
}

#[test]
fn coulomb_brittle_tension_and_residual() {
    let p = CoulombParams::resolve(1e12, None, 1e6, 2e6, 40.0, 0.1e6, 30.0, 0.0, None).expect("valid");
    let mut st = JointState::default();
    let (tr, s) = p.update(&st, &JointIncrement { du_n: 0.9e-6, ds: [0.0, 0.0] });
    assert!((tr.sigma_n - 0.9e6).abs() < 1e-6 && !s.broken);
    st = s;
    let (tr, s) = p.update(&st, &JointIncrement { du_n: 0.2e-6, ds: [0.0, 0.0] });
    assert_eq!(tr.sigma_n, 0.0);
    assert!(s.broken && s.now & flags::TENSION_OPEN != 0);
    // Closed again: compression, residual shear strength, no tension ever again.
    let (_, s) = p.update(&s, &JointIncrement { du_n: -2.1e-6, ds: [0.0, 0.0] });
    assert!((s.sigma_n + 1e6).abs() < 1e-3);
    let (tr, s) = p.update(&s, &JointIncrement { du_n: 0.0, ds: [1e-5, 0.0] });
    let res = 0.1e6 + 1e6 * 30f64.to_radians().tan();
    assert!((tr.tau[0] - res).abs() < 1e-6 * res && s.now & flags::SLIP != 0);
    let (tr, _) = p.update(&s, &JointIncrement { du_n: 3e-6, ds: [0.0, 0.0] });
    assert_eq!(tr.sigma_n, 0.0);
    assert_eq!(tr.tau, [0.0, 0.0]);
}

#[test]
fn bad_parameters_are_refused() {
    let mut i = CohesiveInput {
        kn: -1.0,
        ks: None,
        tension: 1e6,
        cohesion: 0.0,
        friction_deg: 30.0,
        cohesion_res: 0.0,
        friction_res_deg: 30.0,
        dilation_deg: 0.0,
        shear_crit: None,
        c1: 3.0,
        c2: 8.0,
        critical: CriticalOpening::Lambda(3.0),
    };
    assert_eq!(CohesiveParams::resolve(&i).map_err(|e| e.key), Err("kn"));
    i.kn = 1e12;
    i.critical = CriticalOpening::Lambda(0.5);
    assert_eq!(CohesiveParams::resolve(&i).map_err(|e| e.key), Err("lambda_u"));
    i.critical = CriticalOpening::Lambda(3.0);
    i.c2 = 0.0;
    assert_eq!(CohesiveParams::resolve(&i).map_err(|e| e.key), Err("c2"));
    assert_eq!(
        CoulombParams::resolve(1e12, None, 0.0, 0.0, 30.0, 0.0, 30.0, 5.0, None).map_err(|e| e.key),
        Err("shear_crit")
    );
}

#[test]
fn coulomb_keeps_peak_friction_after_tension_until_it_slips() {
    let p = CoulombParams::resolve(1e12, None, 1e6, 2e6, 40.0, 0.1e6, 30.0, 0.0, None).expect("valid");
    let mut st = JointState::default();
    st = p.update(&st, &JointIncrement { du_n: 1.5e-6, ds: [0.0, 0.0] }).1;
    assert!(st.broken, "brittle tensile failure");
    st = p.update(&st, &JointIncrement { du_n: -2.5e-6, ds: [0.0, 0.0] }).1;
    assert!((st.sigma_n + 1e6).abs() < 1e-3, "closed again under 1 MPa");
    let peak = 0.1e6 + 1e6 * 40f64.to_radians().tan();
    let residual = 0.1e6 + 1e6 * 30f64.to_radians().tan();
    let mut max_tau: f64 = 0.0;
    for _ in 0..2000 {
        let (tr, s) = p.update(&st, &JointIncrement { du_n: 0.0, ds: [1e-8, 0.0] });
        st = s;
        max_tau = max_tau.max(tr.tau[0]);
    }
    assert!(max_tau <= peak * (1.0 + 1e-12) && max_tau > peak - 1e11 * 1e-8, "peak {max_tau} vs {peak}");
    assert!((st.tau[0] - residual).abs() < 1e-6 * residual, "residual after slip {}", st.tau[0]);
}

/// A bond broken by slip with dilation, then pulled open: the faces touch (compression) only while the
/// opening is below the dilation, as in the Coulomb law's `min(0, k_n·(u − u_dil))`, and past it the joint
/// carries nothing — no compression, no shear. (Before, the cohesive law kept `−k_n·u_dil` whatever the
/// opening, so an open crack pushed its blocks apart, its shear then saw a confinement, slipped and
/// dilated more: a Voronoi specimen pulled apart read −800 MPa at its platen.)
#[test]
fn dilated_broken_joint_pulled_open_carries_nothing() {
    let p = table1(CriticalOpening::Lambda(3.0));
    let mut st = JointState::default();
    st = p.update(&st, &JointIncrement { du_n: -5e6 / p.kn, ds: [0.0, 0.0] }).1;
    for _ in 0..20000 {
        st = p.update(&st, &JointIncrement { du_n: 0.0, ds: [1e-8, 0.0] }).1;
    }
    assert!(st.broken && st.u_dil > 0.0, "{st:?}");
    let u_dil = st.u_dil;
    // Open to half the dilation: still in contact, compressed by k_n·(u − u_dil).
    let to = |st: &JointState, u: f64| p.update(st, &JointIncrement { du_n: u - st.u_n, ds: [0.0, 0.0] });
    let (tr, half) = to(&st, 0.5 * u_dil);
    assert!((tr.sigma_n - p.kn * (0.5 * u_dil - u_dil)).abs() < 1e-6 * p.kn * u_dil, "{tr:?}");
    // Past the dilation: free.
    let (tr, open) = to(&half, 2.0 * u_dil);
    assert_eq!(tr.sigma_n, 0.0, "{tr:?}");
    assert_eq!(tr.tau, [0.0, 0.0], "{tr:?}");
    // Sheared further while open: no slip, no more dilation.
    let (tr, after) = p.update(&open, &JointIncrement { du_n: 0.0, ds: [1e-6, 0.0] });
    assert_eq!((tr.sigma_n, tr.tau), (0.0, [0.0, 0.0]));
    assert_eq!(after.u_dil, u_dil);
    assert_eq!(after.now & flags::SLIP, 0);
}
