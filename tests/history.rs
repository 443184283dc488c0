//! History quantities against the state they summarise: the joint shear stress `tau` and shear
//! displacement `u_s` columns are the area-weighted means of |τ| and |s| over the joint's sub-contacts,
//! the same on 1 and 3 subdomains; `cycle` counts the repetitions of a `[[cycles]]` group.

mod common;
use granite::run::{Progress, Simulation};
use granite::scenario;

const EXTRA: &str = r#"
[[history]]
name = "tau_weak"
quantity = "joint_shear_stress"
joint = "weak"
[[history]]
name = "us_weak"
quantity = "joint_shear"
joint = "weak"
"#;

fn run(text: &str, threads: usize, name: &str) -> (Simulation, std::path::PathBuf) {
    let (sc, src) = scenario::load_str("blocks_shear.toml", text, &[]).expect("loads");
    let mut sim = Simulation::new(sc, &src).expect("builds");
    let out = common::scratch(name);
    sim.run(&out, Progress::Off, threads).expect("runs");
    (sim, out)
}

#[test]
fn joint_shear_stress_and_displacement_are_the_area_weighted_means() {
    let text = std::fs::read_to_string(common::scenario_path("blocks_shear.toml")).expect("scenario") + EXTRA;
    let (sim, out) = run(&text, 1, "hist-tau-1");
    let m = &sim.model;
    let weak = m.joint("weak").expect("joint") as u32;
    let (mut tau, mut us, mut area) = (0.0, 0.0, 0.0);
    for (k, st) in sim.state.sc.state.iter().enumerate() {
        if m.contacts.joint[m.subcontacts.contact[k] as usize] != weak {
            continue;
        }
        let a = m.subcontacts.area[k];
        tau += a * st.tau[0].hypot(st.tau[1]);
        us += a * st.s[0].hypot(st.s[1]);
        area += a;
    }
    let (tau, us) = (tau / area, us / area);
    let last_tau = *common::column(&out, "tau_weak").last().expect("rows");
    let last_us = *common::column(&out, "us_weak").last().expect("rows");
    assert!(tau > 1e3 && us > 0.0, "the shear stage loads the weak joints: tau {tau}, u_s {us}");
    assert!((last_tau - tau).abs() <= 1e-12 * tau, "tau {last_tau} vs {tau}");
    assert!((last_us - us).abs() <= 1e-12 * us, "u_s {last_us} vs {us}");
    let (_, out3) = run(&text, 3, "hist-tau-3");
    assert!(
        std::fs::read(out.join("history.csv")).expect("h") == std::fs::read(out3.join("history.csv")).expect("h"),
        "the same bits on 3 subdomains"
    );
}

#[test]
fn cycle_column_counts_the_repetitions() {
    let text = std::fs::read_to_string(common::scenario_path("blocks_shear.toml")).expect("scenario")
        + "[[cycles]]\nfirst = \"shear\"\nlast = \"shear\"\nrepeat = 3\n[[history]]\nname = \"cycle\"\nquantity = \"cycle\"\n";
    let (sim, out) = run(&text, 2, "hist-cycle");
    let (h, rows) = granite::io::history::read(&out.join("history.csv")).expect("history");
    let c = h.iter().position(|x| x == "cycle").expect("column");
    let seen: Vec<(String, f64)> = rows.iter().map(|r| (r.1.clone(), r.0[c])).collect();
    assert!(seen.iter().all(|(s, c)| (s == "compress") == (*c == 0.0)), "0 outside the cycle");
    for k in 1..=3 {
        assert!(seen.iter().any(|(s, c)| s == "shear" && *c == k as f64), "repetition {k} recorded");
    }
    assert_eq!(sim.scenario.schedule().len(), 4, "compress, then shear three times");
}

#[test]
fn every_column_of_a_row_describes_the_end_of_its_step() {
    // 200 steps of imposed shear on the upper rigid block: the joint's shear displacement and the block's
    // displacement are both 200 steps of motion in every row (the joint column lagged one step before).
    let text = std::fs::read_to_string(common::scenario_path("cube_tension_rigid.toml")).expect("scenario")
        + "[[history]]\nname = \"u_s\"\nquantity = \"joint_shear\"\njoint = \"fracture\"\n\
           [[history]]\nname = \"dx\"\nquantity = \"displacement\"\ngroup = \"upper\"\ncomponent = \"x\"\n";
    let sets: Vec<String> = ["stages.0.steps=200", "stages.0.apply.1.x=1e-9", "stages.0.apply.1.z=0"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let (sc, src) = scenario::load_str("cube_tension_rigid.toml", &text, &sets).expect("loads");
    let mut sim = Simulation::new(sc, &src).expect("builds");
    let out = common::scratch("hist-timing");
    sim.run(&out, Progress::Off, 1).expect("runs");
    let (us, dx) = (common::column(&out, "u_s"), common::column(&out, "dx"));
    assert_eq!(us.len(), 200 + 453 + 3850 + 8600);
    for k in [0usize, 1, 99, 199] {
        let expect = (k + 1) as f64 * 1e-9;
        assert!((dx[k] - expect).abs() < 1e-6 * expect, "row {k}: dx {:e}", dx[k]);
        assert!((us[k] - expect).abs() < 1e-6 * expect, "row {k}: u_s {:e} vs dx {:e}", us[k], dx[k]);
    }
}
