//! The FTES heating–cooling cycles (issue 10; SPEC.md problem 4): the three scenario files differ only
//! where they say; a shortened schedule records every phase, closes its heat and fluid balances and
//! restarts from a middle phase's checkpoint to the same bits on other thread counts; the trends of the
//! paper's Fig. 8 on a shortened schedule.

mod common;
use granite::io::checkpoint;
use granite::run::{CheckpointPolicy, RunOptions, Simulation};
use granite::scenario;

fn sim(file: &str, sets: &[&str]) -> Simulation {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let (sc, src) = scenario::load(&common::scenario_path(file), &sets).expect("loads");
    Simulation::new(sc, &src).expect("builds")
}

fn opts(threads: usize, restart: Option<std::path::PathBuf>) -> RunOptions {
    let checkpoints = CheckpointPolicy { keep: 100, ..Default::default() };
    RunOptions { threads, checkpoints, restart, ..RunOptions::threads(threads) }
}

#[test]
fn the_three_ftes_files_differ_only_where_they_say() {
    let read = |f: &str| std::fs::read_to_string(common::scenario_path(f)).expect("scenario");
    let keep = |t: &str| -> Vec<String> {
        t.lines()
            .filter(|l| !l.starts_with('#') && !l.starts_with("name") && !l.starts_with("description"))
            .filter(|l| !["law", "lambda_u", "shear_crit", "lengths"].iter().any(|k| l.starts_with(k)))
            .filter(|l| !l.contains("# 50 C") && !l.contains("# 150 C"))
            .map(String::from)
            .collect()
    };
    let base = read("ftes_50c.toml");
    assert_eq!(keep(&base), keep(&read("ftes_50c_coulomb.toml")));
    assert_eq!(keep(&base), keep(&read("ftes_150c.toml")));
    assert!(read("ftes_150c.toml").contains("temperature = 423.15 },   # 150 C"));
    assert!(read("ftes_50c_coulomb.toml").contains("law = \"coulomb\""));
    // The paper's lengths each compares with (`granite validate`).
    assert!(read("ftes_150c.toml").contains("lengths = [0.401, 0.638, 0.717]"));
}

/// The cycles shortened to half-day phases, twice: a phase record per schedule entry, balances closed,
/// and a restart from the checkpoint at the end of the first heating — on 1 and 3 threads — that ends
/// in the same state and history as the uninterrupted run on 2.
#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored (README, Tests)"]
fn phases_are_recorded_and_a_restart_from_a_middle_phase_is_bitwise() {
    let sets = [
        "model.zone_regions.0.zone_size=0.05",
        "stages.2.duration=43200",
        "stages.3.duration=43200",
        "stages.2.relax_every=100",
        "stages.3.relax_every=100",
        "cycles.0.repeat=2",
    ];
    let first = common::scratch("ftes-phases-first");
    let mut o = opts(2, None);
    o.checkpoints.keep = 2;
    let s = sim("ftes_50c.toml", &sets).run_with(&first, &o).expect("first run");
    let names: Vec<(&str, u64)> = s.stages.iter().map(|p| (p.name.as_str(), p.cycle)).collect();
    assert_eq!(names, [("confine", 0), ("inject", 0), ("heat", 1), ("cool", 1), ("heat", 2), ("cool", 2)]);
    let mut t_prev = -1.0;
    for p in &s.stages[1..] {
        let l = p.end.fracture_length.expect("a fracture_length column");
        eprintln!("{} {}: length {l} m at {} s, ever {:?}", p.name, p.cycle, p.end.thermal_time, p.end.failed_ever);
        assert!(l > 0.1 && l < 1.25, "{} length {l}", p.name);
        assert_eq!(p.end.relax_unconverged, 0, "{}: every relaxation reached its ratio", p.name);
        assert!(p.end.thermal_time >= t_prev);
        t_prev = p.end.thermal_time;
    }
    assert!((s.stages[5].end.thermal_time - 4.0 * 43200.0).abs() < 1e-6);
    let h = s.heat.clone().expect("heat balance");
    eprintln!("{h:?}");
    assert!(h.rock_balance.abs() < 1e-10 && h.fluid_balance.abs() < 1e-10, "{h:?}");
    assert!(h.exchanged != 0.0 && h.injected > 0.0 && h.out > 0.0);
    let f = s.flow.clone().expect("flow");
    assert!(f.balance.abs() < 1e-10, "fluid volume balance {}", f.balance);
    // The fluid temperatures along the fracture after the last cooling: 20 °C water at the well, none
    // outside the injected and initial range.
    let text = std::fs::read_to_string(first.join("fracture.csv")).expect("fracture.csv");
    assert!(text.starts_with("s,width,pressure,temperature\n"));
    let rows: Vec<Vec<f64>> =
        text.lines().skip(1).map(|r| r.split(',').map(|x| x.parse().expect("number")).collect()).collect();
    assert!(rows.len() > 20, "{} nodes on the line", rows.len());
    assert!((rows[0][3] - 293.15).abs() < 0.5, "the well's water is the injected 20 °C: {}", rows[0][3]);
    assert!(rows.iter().all(|r| (293.15 - 1e-9..=323.15 + 1e-9).contains(&r[3])), "{rows:?}");
    // Every phase's checkpoint is kept under its name, beyond the rotation (keep 2 here).
    for (n, name) in ["confine-c0", "inject-c0", "heat-c1", "cool-c1", "heat-c2", "cool-c2"].iter().enumerate() {
        let f = first.join("checkpoints").join(format!("phase-{:03}-{name}.h5", n + 1));
        assert!(f.exists(), "{f:?}");
    }
    assert_eq!(checkpoint::list(&first.join("checkpoints")).expect("list").len(), 2, "the rotation keeps 2");
    // The checkpoint written where the first heating ended (entry 3 of the schedule is next).
    let ck = first.join("checkpoints").join("phase-003-heat-c1.h5");
    let c = checkpoint::read(&ck).expect("phase checkpoint reads");
    assert_eq!((c.stage, c.stage_step, c.cycle), (3, 0, 1));
    let h_ref = std::fs::read(first.join("history.csv")).expect("history");
    for threads in [1usize, 3] {
        let second = common::scratch(&format!("ftes-phases-restart-{threads}"));
        std::fs::copy(first.join("history.csv"), second.join("history.csv")).expect("copy");
        let s2 = sim("ftes_50c.toml", &sets).run_with(&second, &opts(threads, Some(ck.clone()))).expect("restart");
        assert_eq!(s2.state_hash, s.state_hash, "restart on {threads} threads");
        assert_eq!(s2.stages, s.stages, "phase records after a restart on {threads} threads");
        assert!(std::fs::read(second.join("history.csv")).expect("history") == h_ref, "{threads} threads");
    }
}

/// A relaxation stopped by `relax_max_steps` above its ratio is counted in the phase record.
#[test]
fn a_relaxation_that_stops_short_is_reported() {
    let sets = [
        "model.zone_regions.0.zone_size=0.05",
        "stages.2.duration=2000",
        "stages.2.relax_every=10",
        "stages.2.relax_temperature=1e9",
        "stages.2.relax_max_steps=20",
        "stages.3.duration=200",
        "stages.3.relax=false",
        "cycles.0.repeat=1",
        // The scenario's own 20 s injection: with 1 s (as this test had) the nearly empty fracture's
        // filling nodes took 109 s of inflow each in one thermal step, compressed to 4e16 Pa (fluid
        // balance 1.11); the run now stops there (`physics::flow::runaway`).
        // The explicit step (~109 s), so that a relaxation falls after step 10 and at the end.
        "thermal.scheme=explicit",
    ];
    let out = common::scratch("ftes-relax-short");
    let s = sim("ftes_50c.toml", &sets).run_with(&out, &opts(1, None)).expect("run");
    let heat = &s.stages[2];
    // 2000 s at ~109 s: 19 steps, a relaxation after steps 10 and at the end, 2 increments each.
    assert_eq!(heat.end.relax_unconverged, 4, "{heat:?}");
    assert_eq!(s.stages[3].end.relax_unconverged, 0);
}

/// Fig. 8's trends on a shortened schedule (one heating of 10 days, one cooling of 3): heating to 150 °C
/// extends the fracture, more than heating to 50 °C, and the cooling after it adds less than the heating.
#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored (README, Tests)"]
fn heating_to_150c_extends_the_fracture_more_than_50c_and_cooling_adds_less() {
    let sets = [
        "model.zone_regions.0.zone_size=0.05",
        "stages.2.duration=864000",
        "stages.3.duration=259200",
        "cycles.0.repeat=1",
    ];
    let mut growth = Vec::new();
    for file in ["ftes_150c.toml", "ftes_50c.toml"] {
        let out = common::scratch(&format!("ftes-trend-{file}"));
        let s = sim(file, &sets).run_with(&out, &opts(2, None)).expect("run");
        let l: Vec<f64> = s.stages.iter().map(|p| p.end.fracture_length.unwrap_or(0.0)).collect();
        eprintln!("{file}: lengths after {:?}: {l:?}", s.stages.iter().map(|p| &p.name).collect::<Vec<_>>());
        let (inject, heat, cool) = (l[1], l[2], l[3]);
        assert!((0.3..=0.5).contains(&inject), "{file}: the calibrated initial fracture is ~0.40 m: {inject}");
        assert!(cool - heat <= 0.5 * (heat - inject).max(0.05), "{file}: cooling {heat} → {cool}");
        growth.push(heat - inject);
    }
    assert!(growth[0] >= 0.2, "heating to 150 °C extends the fracture: {} m", growth[0]);
    assert!(growth[0] > growth[1] + 0.1, "150 °C grows more than 50 °C: {growth:?}");
}

/// `relax_temperature`: a limit never reached changes nothing (the same bits as the file without the
/// key); a smaller limit relaxes more often (each relaxation writes a history row) — early in a heating,
/// when the zones at the fracture warm steadily, halving it at least doubles the relaxations.
#[test]
#[ignore = "slow tier: cargo test --workspace -- --ignored (README, Tests)"]
fn relax_temperature_relaxes_as_the_rock_warms() {
    let text = std::fs::read_to_string(common::scenario_path("ftes_50c.toml")).expect("scenario");
    let without: String =
        text.lines().filter(|l| !l.starts_with("relax_temperature")).map(|l| l.to_string() + "\n").collect();
    assert!(without.len() < text.len(), "the file relaxes by temperature");
    let base = [
        "model.zone_regions.0.zone_size=0.05",
        "stages.2.duration=43200",
        "stages.2.relax_every=1000000000",
        "stages.2.record_every=1000000000",
        "stages.3.duration=200",
        "stages.3.relax=false",
        "cycles.0.repeat=1",
    ];
    let run = |name: &str, extra: Option<&str>| {
        let mut sets: Vec<String> = base.iter().map(|s| s.to_string()).collect();
        sets.extend(extra.map(String::from));
        let (sc, src) = scenario::load_str("ftes_50c.toml", &without, &sets).expect("loads");
        let out = common::scratch(&format!("ftes-relax-t-{name}"));
        let s = Simulation::new(sc, &src).expect("builds").run_with(&out, &opts(2, None)).expect("run");
        let history = std::fs::read_to_string(out.join("history.csv")).expect("history");
        let rows = history.lines().filter(|l| l.split(',').nth(2) == Some("heat")).count();
        (s, rows)
    };
    let (plain, plain_rows) = run("none", None);
    let (never, never_rows) = run("never", Some("stages.2.relax_temperature=1000"));
    assert_eq!(never.state_hash, plain.state_hash, "a limit never reached is a pure observer");
    assert_eq!(never_rows, plain_rows);
    let (one, one_rows) = run("1", Some("stages.2.relax_temperature=1"));
    let (half, half_rows) = run("0.5", Some("stages.2.relax_temperature=0.5"));
    eprintln!("heat rows: none {plain_rows}, 1 K {one_rows}, 0.5 K {half_rows}");
    assert!(one_rows >= plain_rows + 2, "1 K relaxes during the heating: {one_rows} rows against {plain_rows}");
    assert!(half_rows - plain_rows >= 2 * (one_rows - plain_rows), "0.5 K: {half_rows} rows, 1 K: {one_rows}");
    for s in [&one, &half] {
        assert_eq!(s.stages[2].end.relax_unconverged, 0);
    }
}
