//! SPEC.md problem 2, the hollow cylinder: steady conduction and thermal stress against the plane-strain
//! closed form (paper eqs 4.1–4.3, SPEC.md's corrected 4.4), on the shipped geometry and on another one
//! set from the command line; thermal runs are bitwise equal on 1, 2 and 3 subdomains, and the
//! temperatures are in the checkpoint.

mod common;
use granite::io::checkpoint;
use granite::run::{CheckpointPolicy, RunOptions, Simulation};
use granite::scenario;

/// The plane-strain closed form (`validate::closed`) for the scenario's rock: `(T, σ_r, σ_θ, σ_z)`.
fn closed_form(r: f64, a: f64, b: f64, ta: f64) -> [f64; 4] {
    granite::validate::closed::hollow_cylinder(r, a, b, ta, 50e9, 0.25, 8e-6)
}

/// Runs the coarse cylinder with `sets` and returns the worst deviations (K, Pa, Pa, Pa) over
/// a + 0.05 ≤ r ≤ b − 0.05 and the run's summary.
fn deviations(
    sets: &[&str],
    a: f64,
    b: f64,
    ta: f64,
    threads: usize,
    name: &str,
) -> ([f64; 4], granite::io::summary::Summary, std::path::PathBuf) {
    // Later sets override earlier ones.
    let mut all = vec!["model.zone_size=0.06", "output.profile.bins=10"];
    all.extend_from_slice(sets);
    let out = common::scratch(name);
    let (_, s) = common::run_threads(&common::scenario_path("hollow_cylinder_tm.toml"), &all, &out, threads);
    let text = std::fs::read_to_string(out.join("profile.csv")).expect("profile.csv");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("r,T,sigma_r,sigma_theta,sigma_z"));
    let mut worst = [0.0f64; 4];
    let mut rows = 0;
    for l in lines {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().expect("number")).collect();
        if v[0] < a + 0.05 || v[0] > b - 0.05 {
            continue;
        }
        let ex = closed_form(v[0], a, b, ta);
        for i in 0..4 {
            worst[i] = worst[i].max((v[i + 1] - ex[i]).abs());
        }
        rows += 1;
    }
    assert!(rows >= 5, "{rows} profile rows in range");
    (worst, s, out)
}

fn check(worst: [f64; 4], what: &str) {
    eprintln!(
        "{what}: max |deviation| T {:.4} K, sigma_r {:.4} MPa, sigma_theta {:.4} MPa, sigma_z {:.4} MPa",
        worst[0],
        worst[1] / 1e6,
        worst[2] / 1e6,
        worst[3] / 1e6
    );
    assert!(worst[0] <= 0.05, "{what}: T deviation {} K", worst[0]);
    for (i, n) in [(1, "sigma_r"), (2, "sigma_theta"), (3, "sigma_z")] {
        assert!(worst[i] <= 0.10e6, "{what}: {n} deviation {} MPa", worst[i] / 1e6);
    }
}

#[test]
fn hollow_cylinder_matches_the_closed_form() {
    let (w, s, _) = deviations(&[], 1.0, 2.0, 10.0, 2, "cyl");
    check(w, "a = 1, b = 2, 10 K");
    assert_eq!(s.stages[0].ended_by, "steady");
    assert!((s.temperature.max - 303.15).abs() < 1e-9 && (s.temperature.min - 293.15).abs() < 1e-9);
    assert_eq!(s.failure_past["tension_open"] + s.failure_past["slip"], 0, "the joints stay intact");
}

#[test]
fn another_geometry_set_on_the_command_line() {
    let sets = [
        "model.domain.annulus.inner=0.5",
        "groups.0.cylinder.radius=0.5",
        "stages.0.apply.0.value=313.15",
        "output.profile.r_min=0.5",
        "output.profile.bins=15",
    ];
    let (w, _, _) = deviations(&sets, 0.5, 2.0, 20.0, 2, "cyl-half");
    check(w, "a = 0.5, b = 2, 20 K");
}

/// One test per conduction scheme (they run side by side); the implicit one with the kinetic damping of
/// the relaxations.
#[test]
fn thermal_run_is_bitwise_equal_on_1_2_3_subdomains_and_checkpointed() {
    bitwise_on_1_2_3_subdomains("explicit");
}

#[test]
fn implicit_thermal_run_is_bitwise_equal_on_1_and_3_subdomains() {
    bitwise_on_1_2_3_subdomains("implicit");
}

#[test]
fn rkl2_thermal_run_is_bitwise_equal_on_1_and_3_subdomains() {
    bitwise_on_1_2_3_subdomains("rkl2");
}

fn bitwise_on_1_2_3_subdomains(scheme: &str) {
    let file = common::scenario_path("hollow_cylinder_tm.toml");
    let sets =
        ["model.zone_size=0.2", "model.domain.annulus.sectors=4", "stages.0.ratio=1e-6", "stages.0.relax_ratio=1e-5"];
    {
        let mut first: Option<(String, Vec<u8>, Vec<u8>)> = None;
        // The default scheme on 1, 2 and 3 subdomains; the others on 1 and 3 (the default tier's time).
        let counts: &[usize] = if scheme == "explicit" { &[1, 2, 3] } else { &[1, 3] };
        for &t in counts {
            let out = common::scratch(&format!("thermal-{scheme}-{t}"));
            let mut sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
            sets.push(format!("thermal.scheme={scheme}"));
            if scheme == "implicit" {
                // With it, the relaxation's kinetic damping (a reduction of the kinetic energy every step).
                sets.extend(["mechanics.relaxation_kinetic=true".into(), "mechanics.relaxation_damping=0.3".into()]);
            }
            let (sc, src) = scenario::load(&file, &sets).expect("loads");
            let mut sim = Simulation::new(sc, &src).expect("builds");
            let opts = RunOptions { threads: t, checkpoints: CheckpointPolicy::default(), ..RunOptions::threads(t) };
            let s = sim.run_with(&out, &opts).expect("runs");
            let hist = std::fs::read(out.join("history.csv")).expect("history");
            let prof = std::fs::read(out.join("profile.csv")).expect("profile");
            let clock = *common::column(&out, "thermal_time").last().expect("row");
            assert_eq!(clock, s.thermal_time, "the thermal clock is counted once on {t} subdomains");
            let ck =
                checkpoint::read(&checkpoint::latest(&out.join("checkpoints")).expect("checkpoint")).expect("reads");
            assert_eq!(ck.state.gp.temp, sim.state.gp.temp, "temperatures checkpointed");
            assert_eq!(ck.state.zones.t_ref, sim.state.zones.t_ref);
            assert!(ck.state.thermal_time > 0.0);
            match &first {
                None => first = Some((s.state_hash.clone(), hist, prof)),
                Some((h, hh, pp)) => {
                    assert_eq!(&s.state_hash, h, "{scheme}: {t} subdomains");
                    assert!(hh == &hist && pp == &prof, "{scheme}: outputs differ on {t} subdomains");
                }
            }
        }
    }
}

/// A bar conducting along x, held at 300 K at x = 0, with a heat flux or convection at x = L: the steady
/// profile is linear, `T(L) = 300 + q·L/k` (flux) or the series of conduction and the film
/// `q = (T_ext − 300)/(L/k + 1/h)` (convection).
#[test]
fn heat_flux_and_convection_boundaries() {
    for (file, expect) in [
        ("conduction_flux.toml", 300.0 + 50.0 * 1.0 / 2.5),
        ("conduction_convection.toml", 300.0 + (50.0 / (1.0 / 2.5 + 1.0 / 5.0)) * (1.0 / 2.5)),
    ] {
        let out = common::scratch(file);
        let (_, s) = common::run(&common::scenario_path(file), &[], &out);
        assert_eq!(s.stages[0].ended_by, "steady");
        let t1 = *common::column(&out, "T_x1000").last().expect("row");
        eprintln!("{file}: T(L) = {t1} K, expected {expect} K");
        assert!((t1 - expect).abs() < 1e-3, "{file}: T(L) {t1} vs {expect}");
    }
}

/// Transient conduction with the physical heat capacity (no scaling): a bar at 300 K whose end is raised
/// to 310 K follows the semi-infinite solution `T = 300 + 10·erfc(x / (2·sqrt(κ·t)))` while the far end is
/// still undisturbed; this checks the explicit scheme's stable step and the lumped capacity.
#[test]
fn transient_conduction_follows_erfc() {
    let out = common::scratch("transient");
    let (_, s) = common::run(&common::scenario_path("conduction_step.toml"), &[], &out);
    let kappa = 2.5 / (2700.0 * 1000.0);
    let t = s.thermal_time;
    let erfc = granite::validate::closed::erfc;
    for (col, x) in [("T_x0100", 0.1), ("T_x0200", 0.2)] {
        let got = *common::column(&out, col).last().expect("row");
        let expect = 300.0 + 10.0 * erfc(x / (2.0 * (kappa * t).sqrt()));
        eprintln!("t = {t:.0} s, x = {x}: T {got:.4} K, erfc solution {expect:.4} K");
        assert!((got - expect).abs() < 0.1, "{col}: {got} vs {expect}");
    }
    assert!(10.0 * erfc(1.0 / (2.0 * (kappa * t).sqrt())) < 1e-3, "the far end is still undisturbed");
}

/// The implicit scheme (backward Euler) on the same bar at 5 and 10 explicit stable steps: each within
/// 0.05 K of the erfc solution, both lagging the explicit run by an amount that doubles with the step
/// (first order in Δt: measured 0.0118 and 0.0217 K at x = 0.1 m), and the rock's heat balance closed.
#[test]
fn implicit_conduction_converges_at_first_order_to_the_explicit() {
    let kappa = 2.5 / (2700.0 * 1000.0);
    let erfc = granite::validate::closed::erfc;
    let cols = [("T_x0100", 0.1), ("T_x0150", 0.15), ("T_x0200", 0.2)];
    let run = |sets: &[&str]| {
        let out = common::scratch(&format!("implicit-{}", sets.join("-")));
        let (_, s) = common::run(&common::scenario_path("conduction_step.toml"), sets, &out);
        let t: Vec<f64> = cols.iter().map(|(c, _)| *common::column(&out, c).last().expect("row")).collect();
        (s, t)
    };
    let (se, explicit) = run(&["thermal.scheme=explicit"]);
    let (s5, t5) = run(&["thermal.scheme=implicit", "thermal.step_factor=5"]);
    let (s10, t10) = run(&["thermal.scheme=implicit", "thermal.step_factor=10"]);
    let ends = (se.thermal_time, s10.thermal_time);
    assert!((ends.0 - ends.1).abs() < 1e-12 * ends.0, "both schemes end at the stage's duration: {ends:?}");
    for s in [&s5, &s10] {
        let balance = s.heat.as_ref().expect("heat balance").rock_balance;
        assert!(balance.abs() <= 1e-10, "rock heat balance {balance}");
    }
    for (i, (col, x)) in cols.iter().enumerate() {
        let exact = 300.0 + 10.0 * erfc(x / (2.0 * (kappa * se.thermal_time).sqrt()));
        let (d5, d10) = (t5[i] - explicit[i], t10[i] - explicit[i]);
        eprintln!("{col}: erfc {exact:.4}, explicit {:.4}, implicit x5 {d5:+.4}, x10 {d10:+.4} K", explicit[i]);
        for t in [t5[i], t10[i]] {
            assert!((t - exact).abs() < 0.05, "{col}: {t} vs erfc {exact}");
        }
        assert!(d5 < 0.0 && d10 < 0.0, "backward Euler lags the heating: {d5} {d10}");
        assert!((1.6..2.4).contains(&(d10 / d5)), "{col}: first order in the step: {d10} / {d5}");
    }
}

/// RKL2 super-steps (`physics::rkl_heat`) on the same bar at 10 and 40 explicit stable steps: within
/// 0.01 K of the explicit run at every probe (measured at most 0.0021 and 0.0049 K; backward Euler at 10
/// steps: 0.022 K), within 0.05 K of erfc, the stage's duration reached, the rock's heat balance closed.
#[test]
fn rkl2_super_steps_follow_the_explicit_run() {
    let kappa = 2.5 / (2700.0 * 1000.0);
    let erfc = granite::validate::closed::erfc;
    let cols = [("T_x0050", 0.05), ("T_x0100", 0.1), ("T_x0150", 0.15), ("T_x0200", 0.2), ("T_x0300", 0.3)];
    let run = |sets: &[&str]| {
        let out = common::scratch(&format!("rkl2-{}", sets.join("-")));
        let (_, s) = common::run(&common::scenario_path("conduction_step.toml"), sets, &out);
        let t: Vec<f64> = cols.iter().map(|(c, _)| *common::column(&out, c).last().expect("row")).collect();
        (s, t)
    };
    let (se, explicit) = run(&["thermal.scheme=explicit"]);
    for factor in [10.0, 40.0] {
        let set = format!("thermal.step_factor={factor}");
        let (s, t) = run(&["thermal.scheme=rkl2", &set]);
        assert!((s.thermal_time - se.thermal_time).abs() < 1e-12 * se.thermal_time, "ends at the duration");
        assert_eq!(s.stages[0].steps as f64, (se.stages[0].steps as f64 / factor).ceil(), "x{factor}: steps");
        let balance = s.heat.as_ref().expect("heat balance").rock_balance;
        assert!(balance.abs() <= 1e-10, "x{factor}: rock heat balance {balance}");
        for (i, (col, x)) in cols.iter().enumerate() {
            let exact = 300.0 + 10.0 * erfc(x / (2.0 * (kappa * se.thermal_time).sqrt()));
            let d = t[i] - explicit[i];
            eprintln!("x{factor} {col}: erfc {exact:.4}, explicit {:.4}, rkl2 {d:+.5} K", explicit[i]);
            assert!(d.abs() < 0.01, "x{factor} {col}: {} vs explicit {}", t[i], explicit[i]);
            assert!((t[i] - exact).abs() < 0.05, "x{factor} {col}: {} vs erfc {exact}", t[i]);
        }
    }
}

/// `cylinder_cycles.toml` with its heating stage run for `duration` seconds, once.
fn duration_text(duration: f64) -> String {
    std::fs::read_to_string(common::scenario_path("cylinder_cycles.toml"))
        .expect("scenario")
        .replacen(
            "name = \"heat\"\nkind = \"thermal\"\nsteps = 40",
            &format!("name = \"heat\"\nkind = \"thermal\"\nduration = {duration}"),
            1,
        )
        .replace("repeat = 3", "repeat = 1")
        .replace("relax_ratio = 1e-5", "relax_ratio = 1e-3")
}

#[test]
fn a_thermal_stage_runs_for_its_duration_and_restarts_inside_it() {
    let text = duration_text(2000.0);
    assert!(text.contains("duration = 2000"));
    let (sc, src) = scenario::load_str("duration.toml", &text, &[]).expect("loads");
    let mut sim = Simulation::new(sc.clone(), &src).expect("builds");
    let plan = sim.plan().expect("plan");
    let heat = &plan[0];
    let n = heat.steps.expect("steps implied");
    assert_eq!(n, (2000.0 / heat.step).ceil() as u64, "{heat:?}");
    let reference = common::scratch("duration-ref");
    let s_ref = sim.run(&reference, granite::run::Progress::Off, 1).expect("runs");
    assert_eq!(s_ref.stages[0].steps, n);
    let (h, rows) = granite::io::history::read(&reference.join("history.csv")).expect("history");
    let tt = h.iter().position(|c| c == "thermal_time").expect("column");
    let end = rows.iter().rev().find(|r| r.1 == "heat").map(|r| r.0[tt]).expect("heat rows");
    assert!((end - 2000.0).abs() < 1e-9 * 2000.0, "the stage ends at its duration: {end}");
    // A restart inside it (the shortened step comes from the checkpoint).
    let first = common::scratch("duration-first");
    let checkpoints = CheckpointPolicy { every_steps: Some(n / 2), keep: 50, ..Default::default() };
    let o = RunOptions { threads: 2, checkpoints, ..RunOptions::threads(2) };
    Simulation::new(sc.clone(), &src).expect("builds").run_with(&first, &o).expect("runs");
    let ck = checkpoint::list(&first.join("checkpoints"))
        .expect("list")
        .into_iter()
        .find(|f| checkpoint::read(f).map(|c| c.stage == 0 && c.stage_step > 0).unwrap_or(false))
        .expect("a checkpoint inside the heating stage");
    let second = common::scratch("duration-second");
    std::fs::copy(first.join("history.csv"), second.join("history.csv")).expect("copy");
    let o = RunOptions { restart: Some(ck), ..RunOptions::threads(1) };
    let s2 = Simulation::new(sc, &src).expect("builds").run_with(&second, &o).expect("restart");
    assert_eq!(s2.state_hash, s_ref.state_hash);
    assert_eq!(s2.stages[0].steps, n);
}

/// The discrete maximum principle (`physics::heat`): with every source at or above the initial 293.15 K
/// and the walls held at 293.15 K and 313.15 K, no gridpoint leaves [293.15, 313.15] K at any step of
/// the transient, with physical (not scaled) capacities. Exactly on a box held hot on one face (rectangular
/// cells, where the former 12-tetrahedra zoning dipped 0.51 K below the initial temperature after one
/// step); within 1 mK on a coarse 6-sector annulus, whose trapezoidal cells (corner angles 90 ± 7.5°)
/// leave small positive conductances (measured: 0.15 mK below after 3 steps; the former zoning 0.22 K).
/// The box and the coarse annulus of the maximum-principle tests, held hot and cold on two faces, run
/// `steps` thermal steps with the extra settings `sets`: the lowest and highest temperature reached.
fn held_transient(what: &str, steps: u32, sets: &[&str]) -> (f64, f64) {
    let annulus = concat!(
        r#"domain = { annulus = { center = [0, 0, 0], inner = 0.5, outer = 2.0, height = 0.2, "#,
        r#"from = 0, to = 90, sectors = 6, joint = "glue" } }"#,
        "\nzone_size = 0.2"
    );
    let cube = r#"domain = { box = { lo = [0, 0, 0], hi = [1, 0.6, 0.4] } }
zone_size = 0.2"#;
    let (model, hot, cold) =
        if what == "box" { (cube, "x0", "x1") } else { (annulus, "annulus_inner", "annulus_outer") };
    let text = format!(
        r#"name = "dmp"
[model]
{model}
[rock]
density = 2700
young = 50e9
poisson = 0.25
conductivity = 2.5
heat_capacity = 1000
expansion = 8e-6
[[joints]]
name = "glue"
law = "cohesive"
tension = 10e6
cohesion = 20e6
friction = 50
[thermal]
initial_temperature = 293.15
[[groups]]
name = "x0"
plane = {{ point = [0, 0, 0], normal = [1, 0, 0] }}
[[groups]]
name = "x1"
plane = {{ point = [1, 0, 0], normal = [1, 0, 0] }}
[[stages]]
name = "heat"
kind = "thermal"
relax = false
steps = {steps}
apply = [
  {{ group = "{hot}", kind = "temperature", value = 313.15 }},
  {{ group = "{cold}", kind = "temperature", value = 293.15 }},
]
"#
    );
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let (sc, src) = scenario::load_str("dmp.toml", &text, &sets).expect("loads");
    let mut sim = Simulation::new(sc, &src).expect("builds");
    let out = common::scratch(&format!("dmp-{what}-{steps}-{}", sets.join("-")));
    let s = sim.run(&out, granite::run::Progress::Off, 2).expect("runs");
    assert!(s.temperature.max > 293.15 + 1e-3, "{what}: heat entered after {steps} steps");
    (s.temperature.min, s.temperature.max)
}

/// The discrete maximum principle (`physics::heat`): with every source at or above the initial 293.15 K
/// and the walls held at 293.15 K and 313.15 K, no gridpoint leaves [293.15, 313.15] K at any step of
/// the transient, with physical (not scaled) capacities. Exactly on a box held hot on one face (rectangular
/// cells, where the former 12-tetrahedra zoning dipped 0.51 K below the initial temperature after one
/// step); within 1 mK on a coarse 6-sector annulus, whose trapezoidal cells (corner angles 90 ± 7.5°)
/// leave small positive conductances (measured: 0.15 mK below after 3 steps; the former zoning 0.22 K).
#[test]
fn temperatures_stay_within_the_initial_and_boundary_values() {
    for (what, tol) in [("box", 1e-9), ("annulus", 1e-3)] {
        let mut worst = (f64::INFINITY, f64::NEG_INFINITY);
        for steps in [1u32, 2, 3, 5, 8, 13, 40] {
            let (lo, hi) = held_transient(what, steps, &[]);
            worst = (worst.0.min(lo), worst.1.max(hi));
        }
        eprintln!("{what}: temperatures within [{:.6}, {:.6}] K over the transient", worst.0, worst.1);
        assert!(worst.0 >= 293.15 - tol, "{what}: undershoot to {} K", worst.0);
        assert!(worst.1 <= 313.15 + tol, "{what}: overshoot to {} K", worst.1);
    }
}

/// RKL2 super-steps keep no discrete maximum principle (`physics::rkl_heat`): how far the box's
/// temperatures leave [293.15, 313.15] K in the first super-steps after the hot face is raised by 20 K,
/// at 10 and 40 stable steps a super-step. A bound, not zero (measured: see the eprintln).
#[test]
fn rkl2_overshoot_of_a_sharp_front_is_bounded() {
    for factor in ["10", "40"] {
        let set = format!("thermal.step_factor={factor}");
        let mut worst = (f64::INFINITY, f64::NEG_INFINITY);
        for steps in [1u32, 2, 3, 5] {
            let (lo, hi) = held_transient("box", steps, &["thermal.scheme=rkl2", &set]);
            worst = (worst.0.min(lo), worst.1.max(hi));
        }
        eprintln!("rkl2 x{factor}: temperatures within [{:.6}, {:.6}] K", worst.0, worst.1);
        assert!(worst.0 >= 293.15 - 0.5 && worst.1 <= 313.15 + 0.5, "rkl2 x{factor}: {worst:?}");
    }
}

/// Issue 10's defect: a = 1 m, b = 3 m, the inner wall cooled by 15 K (hoop stress at most 4.8 MPa against
/// f_t = 10 MPa). Entered at once, the thermal strain's dynamic transient softens joints the static field
/// leaves intact; entered in the automatic increments (a tenth of f_t each, 12 here) no sub-contact fails,
/// and twice as many increments change no failure state and the stresses by under 1 %.
#[test]
fn cooling_enters_in_increments_and_breaks_no_joint() {
    let base = [
        "model.zone_size=0.2",
        "model.domain.annulus.outer=3.0",
        "groups.1.cylinder.radius=3.0",
        "stages.0.apply.0.value=278.15",
        "output.profile.bins=5",
        "output.profile.r_max=3.0",
        "stages.0.relax_ratio=1e-5",
        "stages.0.ratio=1e-7",
    ];
    // The shipped file sets its own count (2); this cylinder takes the automatic one.
    let text = std::fs::read_to_string(common::scenario_path("hollow_cylinder_tm.toml")).expect("scenario");
    let auto: String =
        text.lines().filter(|l| !l.starts_with("thermal_increments")).map(|l| format!("{l}\n")).collect();
    assert!(auto.len() < text.len(), "the file sets thermal_increments");
    let file = common::scratch("cool-scenario").join("hollow_cylinder_auto.toml");
    std::fs::write(&file, auto).expect("write");
    let run = |extra: Option<&str>, name: &str| {
        let mut sets: Vec<&str> = base.to_vec();
        sets.extend(extra);
        let out = common::scratch(name);
        let (_, s) = common::run_threads(&file, &sets, &out, 2);
        let text = std::fs::read_to_string(out.join("profile.csv")).expect("profile");
        let rows: Vec<Vec<f64>> =
            text.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().expect("number")).collect()).collect();
        (s, rows)
    };
    let (at_once, _) = run(Some("stages.0.thermal_increments=1"), "cool-once");
    assert!(at_once.failure_past["tension_soft"] > 0, "the defect shows at once: {:?}", at_once.failure_past);
    let (auto, rows) = run(None, "cool-auto");
    assert!(auto.failure_past.values().all(|&n| n == 0), "{:?}", auto.failure_past);
    let (finer, rows2) = run(Some("stages.0.thermal_increments=24"), "cool-24");
    assert_eq!(finer.failure_past, auto.failure_past);
    assert_eq!(finer.failure_now, auto.failure_now);
    let scale = rows.iter().flat_map(|r| r[2..5].iter()).fold(0.0f64, |m, x| m.max(x.abs()));
    let worst = rows.iter().zip(&rows2).flat_map(|(a, b)| (2..5).map(move |k| (a[k] - b[k]).abs())).fold(0.0, f64::max);
    eprintln!(
        "cooling: at once {:?}; increments: none failed; 24 vs 12 increments differ by {worst:.3e} Pa of {scale:.3e}",
        at_once.failure_past
    );
    assert!(worst < 0.01 * scale, "stresses moved by {worst} Pa of {scale}");
    // Near the inner wall the hoop stress is tensile, as the closed form says (+3.26 MPa at the first bin's
    // mean radius, 3.17 MPa simulated at this coarse zoning).
    let ex = closed_form(rows[0][0], 1.0, 3.0, -15.0);
    assert!((rows[0][3] - ex[2]).abs() < 0.5e6, "sigma_theta {} vs {}", rows[0][3], ex[2]);
}
