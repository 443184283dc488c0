//! Stages that change joint properties (strength reduction): bitwise on any subdomain count and across a
//! restart inside the changed stage, recorded in `summary.json`, and located when they name no joint.

mod common;
use granite::run::{CheckpointPolicy, Progress, RunOptions, Simulation};
use granite::scenario;

fn text(change: &str) -> String {
    std::fs::read_to_string(common::scenario_path("blocks_shear.toml")).expect("scenario")
        + "[[history]]\nname = \"tau_weak\"\nquantity = \"joint_shear_stress\"\njoint = \"weak\"\n"
        + &format!("[[stages]]\nname = \"weaken\"\nsteps = 300\nrecord_every = 10\n{change}\n")
}

fn sim(t: &str) -> Simulation {
    let (sc, src) = scenario::load_str("weaken.toml", t, &[]).expect("loads");
    Simulation::new(sc, &src).expect("builds")
}

#[test]
fn a_stage_weakens_a_joint_bitwise_on_any_split_and_restart() {
    let weak = text("joints = [{ name = \"weak\", friction = 5, friction_res = 5, cohesion = 0, cohesion_res = 0 }]");
    let same = text("");
    let out = common::scratch("weaken-1");
    let s1 = sim(&weak).run(&out, Progress::Off, 1).expect("runs");
    let s3 = sim(&weak).run(&common::scratch("weaken-3"), Progress::Off, 3).expect("runs");
    assert_eq!(s1.state_hash, s3.state_hash, "1 and 3 subdomains");
    let plain = common::scratch("weaken-none");
    sim(&same).run(&plain, Progress::Off, 1).expect("runs");
    let last = |dir: &std::path::Path, c: &str| *common::column(dir, c).last().expect("rows");
    let (tau, tau_plain, sigma) = (last(&out, "tau_weak"), last(&plain, "tau_weak"), last(&out, "weak_sigma_n"));
    assert!(tau < 0.5 * tau_plain, "the weakened joint carries less shear: {tau} vs {tau_plain}");
    assert!(tau <= 5f64.to_radians().tan() * sigma.abs() * 1.05, "τ {tau} within tan 5°·|σ_n| ({sigma})");
    let st = &s1.stages[2];
    assert_eq!((st.joints[0].name.as_str(), st.joints[0].friction), ("weak", Some(5.0)));
    // A restart inside the weakened stage, on another subdomain count.
    let first = common::scratch("weaken-first");
    let checkpoints = CheckpointPolicy { every_steps: Some(1100), keep: 10, ..Default::default() };
    sim(&weak).run_with(&first, &RunOptions { threads: 2, checkpoints, ..RunOptions::threads(2) }).expect("runs");
    let ck = first.join("checkpoints").join("ckpt-000000001100.h5");
    let second = common::scratch("weaken-second");
    std::fs::copy(first.join("history.csv"), second.join("history.csv")).expect("copy");
    let s2 =
        sim(&weak).run_with(&second, &RunOptions { restart: Some(ck), ..RunOptions::threads(1) }).expect("restart");
    assert_eq!(s2.state_hash, s1.state_hash);
    assert!(
        std::fs::read(second.join("history.csv")).expect("h") == std::fs::read(out.join("history.csv")).expect("h")
    );
}

#[test]
fn a_change_of_an_unknown_joint_is_located() {
    let t = text("joints = [{ name = \"nope\", friction = 5 }]");
    let (sc, src) = scenario::load_str("weaken.toml", &t, &[]).expect("loads");
    let e = Simulation::new(sc, &src).err().expect("refused").to_string();
    assert!(e.contains("weaken.toml:") && e.contains("no joint named 'nope'"), "{e}");
}
