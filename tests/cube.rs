//! SPEC.md problem 1: the single-fracture cube. The recorded mean stress must equal the cohesive law
//! evaluated along the recorded mean-opening history: within 0.1 % of f_t for rigid blocks, 1 % for
//! deformable ones, and the path must visit every regime (softening, unloading, reopening past u_c,
//! compression).

#![allow(clippy::needless_range_loop)]

mod common;
use granite::laws::joint::JointLaw;
use granite::laws::joint::{flags, JointIncrement, JointState};

fn check(file: &str, tol_of_ft: f64) {
    let out = common::scratch(file);
    let (sim, summary) = common::run(&common::scenario_path(file), &[], &out);
    let JointLaw::Cohesive(p) = sim.model.joints[0].law else { panic!("cohesive joint expected") };
    let u = common::column(&out, "u_n");
    let s = common::column(&out, "sigma_n");
    assert_eq!(u.len() as u64, summary.steps, "one row per step");
    let mut st = JointState::default();
    let mut worst: f64 = 0.0;
    let mut seen = 0u8;
    for k in 0..u.len() {
        let (tr, next) = p.update(&st, &JointIncrement { du_n: u[k] - st.u_n, ds: [0.0, 0.0] });
        st = next;
        seen |= st.now;
        worst = worst.max((tr.sigma_n - s[k]).abs());
    }
    let ft = p.tension;
    eprintln!("{file}: worst |sigma - law| = {worst:e} Pa = {:e} f_t over {} rows", worst / p.tension, u.len());

    assert!(worst <= tol_of_ft * ft, "{file}: worst deviation {worst} Pa > {} Pa", tol_of_ft * ft);
    let umax = u.iter().cloned().fold(f64::MIN, f64::max);
    let umin = u.iter().cloned().fold(f64::MAX, f64::min);
    assert!(umax > p.u_c, "reloaded past u_c");
    assert!(umin < 0.0, "compressed below the start");
    assert!(seen & flags::TENSION_LOAD != 0 && seen & flags::TENSION_SOFT != 0 && seen & flags::TENSION_OPEN != 0);
    // Unloaded to zero stress inside the softening stage.
    let n_load = summary.stages[0].steps as usize;
    let n_unload = summary.stages[1].steps as usize;
    assert!(s[n_load..n_load + n_unload].contains(&0.0));
    let d = (u[n_load - 1] - p.u_p) / (p.u_c - p.u_p);
    assert!((0.4..0.6).contains(&d), "softened to D = {d}");
    // Compression at the decayed stiffness at the end.
    let last = *s.last().expect("rows");
    assert!((last - p.kn_dec() * umin).abs() < 1e-3 * ft);
    assert_eq!(summary.failure_past["tension_open"], summary.counts.subcontacts);
}

#[test]
fn rigid_cube_follows_the_law() {
    check("cube_tension_rigid.toml", 1e-3);
}

#[test]
fn deformable_cube_follows_the_law() {
    check("cube_tension.toml", 1e-2);
}
