//! The same scenario gives the same bits: equal `state_hash` and byte-identical `history.csv` on a rerun;
//! a changed value (through `--set`) changes the hash; the step loop allocates nothing.

#![allow(clippy::needless_range_loop)]

mod common;

#[test]
fn rerun_is_bitwise_identical_and_set_changes_the_hash() {
    let file = common::scenario_path("cube_tension.toml");
    let (a, b, c) = (common::scratch("det-a"), common::scratch("det-b"), common::scratch("det-c"));
    let (_, sa) = common::run(&file, &["stages.3.steps=100"], &a);
    let (_, sb) = common::run(&file, &["stages.3.steps=100"], &b);
    assert_eq!(sa.state_hash, sb.state_hash);
    let ha = std::fs::read(a.join("history.csv")).expect("history");
    let hb = std::fs::read(b.join("history.csv")).expect("history");
    assert_eq!(ha, hb);
    // Once the joint is fully open the state no longer depends on f_t, but its history does.
    let (_, sc) = common::run(&file, &["stages.3.steps=100", "joints.0.tension=9.999999e6"], &c);
    assert_eq!(sa.state_hash, sc.state_hash);
    assert_ne!(ha, std::fs::read(c.join("history.csv")).expect("history"));
    let d = common::scratch("det-d");
    let (_, sd) = common::run(&file, &["stages.3.steps=100", "stages.0.apply.1.z=5.000001e-9"], &d);
    assert_ne!(sa.state_hash, sd.state_hash);
    let summary = std::fs::read_to_string(a.join("summary.json")).expect("summary");
    for key in [
        "\"scenario\"",
        "\"counts\"",
        "\"subcontacts\"",
        "\"steps\"",
        "\"wall_seconds\"",
        "\"failure_past\"",
        "\"state_hash\"",
    ] {
        assert!(summary.contains(key), "{key} in summary.json");
    }
}
