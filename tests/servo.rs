//! A servo-controlled platen (`stages.N.servo`): a deformable cube with a cohesive joint at mid-height
//! pulled by its top face. The servo accelerates from rest, never exceeds its velocity, stops the platen
//! when the joint fails (the unbalanced force jumps past its bound), resumes once the model has settled,
//! ends the stage at its displacement and leaves the platen held at rest; the bits are the same on any
//! subdomain count and across a restart inside the servo stage, from a checkpoint holding a speed
//! strictly between rest and full.

mod common;
use granite::io::checkpoint;
use granite::run::{CheckpointPolicy, Progress, RunOptions, Simulation};
use granite::scenario;

/// The platen's fastest velocity (m per step) and the stage's displacement (m).
const V: f64 = 2e-8;
const TRAVEL: f64 = 3e-4;

fn text() -> String {
    let base = std::fs::read_to_string(common::scenario_path("cube_tension.toml")).expect("scenario");
    let model = &base[..base.find("[[groups]]").expect("groups")];
    format!(
        "{model}
[[groups]]
name = \"lower\"
box = [-1, -1, -0.01, 2, 2, 0.01]
[[groups]]
name = \"upper\"
box = [-1, -1, 0.99, 2, 2, 1.01]
[[stages]]
name = \"pull\"
steps = 60000
record_every = 10
apply = [{{ group = \"lower\", kind = \"fixed\" }}, {{ group = \"upper\", kind = \"fixed\", components = [\"x\", \"y\"] }}]
servo = {{ group = \"upper\", component = \"z\", velocity = {V:e}, force = 20, displacement = {TRAVEL:e} }}
[[stages]]
name = \"hold\"
steps = 100
record_every = 10
[[history]]
name = \"sigma_n\"
quantity = \"joint_stress\"
joint = \"fracture\"
[[history]]
name = \"uz\"
quantity = \"displacement\"
group = \"upper\"
component = \"z\"
[[history]]
name = \"vz\"
quantity = \"point_velocity\"
point = [0.5, 0.5, 1]
component = \"z\"
[[history]]
name = \"fub\"
quantity = \"unbalanced_force\"
[[history]]
name = \"at_x\"
quantity = \"unbalanced_at\"
component = \"x\"
[[history]]
name = \"at_y\"
quantity = \"unbalanced_at\"
component = \"y\"
[[history]]
name = \"at_z\"
quantity = \"unbalanced_at\"
component = \"z\"
"
    )
}

fn sim() -> Simulation {
    let (sc, src) = scenario::load_str("servo.toml", &text(), &[]).expect("loads");
    Simulation::new(sc, &src).expect("builds")
}

#[test]
fn a_servo_platen_stops_at_failure_and_ends_at_its_displacement() {
    let out = common::scratch("servo-1");
    let s1 = sim().run(&out, Progress::Off, 1).expect("runs");
    let col = |c: &str| common::column(&out, c);
    let (sigma, uz, vz, fub) = (col("sigma_n"), col("uz"), col("vz"), col("fub"));
    let stage: Vec<f64> = col("step");
    let pull = &s1.stages[0];
    assert_eq!(pull.ended_by, "displacement", "the stage ends at the servo's displacement");
    assert!(pull.steps < 60000);
    let n = pull.steps as usize / 10;
    // Every tenth step is a row: the platen never moved faster than V.
    for k in 1..n {
        let travel = uz[k] - uz[k - 1];
        // (positions near 1 m carry rounding of a few 1e-16 m a step)
        assert!(travel <= V * (stage[k] - stage[k - 1]) + 1e-14, "row {k}: {travel:e} m in 10 steps");
        assert!(vz[k] >= 0.0 && vz[k] <= V, "row {k}: platen velocity {:e}", vz[k]);
    }
    let end = uz[n];
    assert!((TRAVEL..TRAVEL + V).contains(&end), "ends within one step past its displacement: {end:e}");
    // The joint takes its strength (f_t = 10 MPa) and fails; the servo stops the platen while it does.
    let (peak, at) = sigma.iter().enumerate().fold((0.0f64, 0), |(m, i), (k, &s)| if s > m { (s, k) } else { (m, i) });
    assert!(peak > 9.5e6 && peak <= 10e6 * (1.0 + 1e-9), "peak {peak:e} Pa against f_t = 10 MPa");
    let after = at + sigma[at..].iter().position(|&s| s < 0.1 * peak).expect("the joint fails");
    let slowest = vz[at..after + 50].iter().copied().fold(f64::INFINITY, f64::min);
    assert!(slowest < 0.05 * V, "the platen stops during the failure: at least {slowest:e} m/s");
    assert!(
        fub[at..after + 50].iter().any(|&f| f > 20.0 * 10.0),
        "the failure's unbalanced force exceeds 10x the bound"
    );
    assert!(vz[after + 50..n].contains(&V), "and resumes at full speed once the model has settled");
    // Where the largest unbalanced force is: always a gridpoint of the model (its reference position);
    // at the failure's largest, on the joint's plane z = 0.5.
    let (ax, ay, az) = (col("at_x"), col("at_y"), col("at_z"));
    let model = &sim().model;
    for k in 0..ax.len() {
        let p = [ax[k], ay[k], az[k]];
        assert!(model.positions().iter().any(|q| (0..3).all(|c| q[c] == p[c])), "row {k}: {p:?} is no gridpoint");
    }
    let worst = (at..after + 50).max_by(|&a, &b| fub[a].total_cmp(&fub[b])).expect("rows");
    assert!((az[worst] - 0.5).abs() < 1e-12, "the failure's largest unbalanced force at z = {}", az[worst]);
    // The following stage holds the platen at rest where the servo left it.
    assert!(vz[n + 1..].iter().all(|&v| v == 0.0), "held at rest after the servo stage");
    assert!(uz[n + 1..].iter().all(|&u| (u - end).abs() < 1e-12), "the platen does not move after the stage");

    // The same bits on three subdomains.
    let out3 = common::scratch("servo-3");
    let s3 = sim().run(&out3, Progress::Off, 3).expect("runs");
    assert_eq!(s3.state_hash, s1.state_hash, "1 and 3 subdomains");
    let history = |d: &std::path::Path| std::fs::read(d.join("history.csv")).expect("history");
    assert!(history(&out3) == history(&out));

    // A restart inside the servo stage, from a checkpoint whose platen is neither at rest nor at full speed.
    let first = common::scratch("servo-first");
    let checkpoints = CheckpointPolicy { every_steps: Some(700), keep: 100, ..Default::default() };
    sim().run_with(&first, &RunOptions { checkpoints, ..RunOptions::threads(2) }).expect("runs");
    let (file, ck) = checkpoint::list(&first.join("checkpoints"))
        .expect("list")
        .into_iter()
        .map(|f| (f.clone(), checkpoint::read(&f).expect("reads")))
        .find(|(_, ck)| ck.stage == 0 && ck.state.servo.speed > 0.0 && ck.state.servo.speed < 1.0)
        .expect("a checkpoint inside the servo's acceleration");
    let second = common::scratch("servo-second");
    std::fs::copy(first.join("history.csv"), second.join("history.csv")).expect("copy");
    let s2 = sim().run_with(&second, &RunOptions { restart: Some(file), ..RunOptions::threads(3) }).expect("restart");
    assert_eq!(s2.state_hash, s1.state_hash, "restart at step {} (speed {})", ck.state.step, ck.state.servo.speed);
    assert!(history(&second) == history(&out), "history after the restart");
}

/// `granite run` of the servo cube with `sets`, 2 500 steps of its servo stage, on 2 threads; stderr.
fn run_cli(name: &str, sets: &[&str]) -> String {
    let dir = common::scratch(name);
    let file = dir.join("servo.toml");
    std::fs::write(&file, text().replace("steps = 60000", "steps = 2500")).expect("write");
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_granite"));
    cmd.args(["run", file.to_str().expect("utf8"), "--out", dir.join("out").to_str().expect("utf8"), "--quiet"]);
    cmd.args(["--no-checkpoints", "--threads", "2"]);
    for s in sets {
        cmd.args(["--set", s]);
    }
    let o = cmd.output().expect("runs");
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{err}");
    err
}

/// A servo held at rest by a force that does not decay warns once, naming where the force is (the
/// warning's condition: 2 000 steps at rest, the largest force not down to half of what it was at 1 000).
#[test]
fn a_servo_stuck_at_rest_says_where_the_force_that_holds_it_is() {
    // Gravity along y and nothing holding y (the lower face held along z only, the upper along x): the
    // cube falls for ever, every free gridpoint carries its weight unbalanced, and the servo (bound 20 N)
    // never starts.
    let sets =
        ["model.gravity=[0, -9.81, 0]", "stages.0.apply.0.components=[\"z\"]", "stages.0.apply.1.components=[\"x\"]"];
    let stuck = run_cli("servo-stuck", &sets);
    let warning =
        stuck.lines().find(|l| l.contains("has held its platen at rest")).unwrap_or_else(|| panic!("{stuck}"));
    assert!(warning.contains("for 2000 steps") && warning.contains("does not decay"), "{warning}");
    assert!(warning.contains("x the bound"), "{warning}");
    assert_eq!(stuck.matches("has held its platen at rest").count(), 1, "once: {stuck}");
    // The point named is a gridpoint of the cube (its reference position, to the digits printed).
    let inside = warning.split("gridpoint at (").nth(1).and_then(|r| r.split(')').next()).expect("a point");
    let p: Vec<f64> = inside.split(", ").map(|c| c.trim().parse().expect("a number")).collect();
    let model = &sim().model;
    assert!(
        model.positions().iter().any(|q| (0..3).all(|c| (q[c] - p[c]).abs() < 1e-4)),
        "{p:?} is no gridpoint: {warning}"
    );
}

/// `drop_to`: the servo stage ends at the first measured step (here every step: a row each) whose platen
/// load has fallen below half of the stage's largest, once that largest has passed `drop_above`; the load
/// is the `reaction` column's. The largest load is state: a restart from a checkpoint written after the
/// peak, with the load already falling but above half, ends at the same step with the same bits.
#[test]
fn a_servo_stage_ends_past_the_peak_at_drop_to() {
    let text = text()
        .replacen("record_every = 10", "record_every = 1", 1)
        .replace("displacement = 3e-4 }", "displacement = 3e-4, drop_to = 0.5, drop_above = 1e6 }")
        .replace("[[history]]\nname = \"sigma_n\"", "[[history]]\nname = \"load\"\nquantity = \"reaction\"\ngroup = \"upper\"\ncomponent = \"z\"\n[[history]]\nname = \"sigma_n\"");
    let sim = || {
        let (sc, src) = scenario::load_str("servo-drop.toml", &text, &[]).expect("loads");
        Simulation::new(sc, &src).expect("builds")
    };
    let out = common::scratch("servo-drop");
    let s1 = sim().run(&out, Progress::Off, 2).expect("runs");
    let pull = &s1.stages[0];
    assert_eq!(pull.ended_by, "drop", "ends past the peak, before its displacement");
    let (load, step) = (common::column(&out, "load"), common::column(&out, "step"));
    let n = pull.steps as usize;
    assert_eq!(step[n - 1], n as f64, "a row every step of the servo stage");
    let mut peak = 0.0f64;
    let mut peak_row = 0;
    for (k, &f) in load[..n - 1].iter().enumerate() {
        if f > peak {
            (peak, peak_row) = (f, k);
        }
        assert!(peak <= 1e6 || f >= 0.5 * peak, "row {k}: {f:e} N below half of {peak:e} N, and it went on");
    }
    let last = load[n - 1];
    assert!(peak > 9e6 && last < 0.5 * peak.max(last), "the last row {last:e} N against the peak {peak:e} N");
    // The joint's strength is 10 MPa on 1 m^2: the peak load is its.
    assert!(peak < 10e6 * (1.0 + 1e-6), "peak {peak:e} N");
    // A checkpoint between the peak and the end, the load there below the peak: the restart must know the
    // peak, or it would end later.
    let mid = (peak_row..n - 1).find(|&k| load[k] < 0.9 * peak).expect("a falling load before the end") as u64 + 1;
    assert!(mid < n as u64, "the load falls over more than one step: {mid} of {n}");
    let first = common::scratch("servo-drop-first");
    let checkpoints = CheckpointPolicy { every_steps: Some(mid), keep: 100, ..Default::default() };
    sim().run_with(&first, &RunOptions { checkpoints, ..RunOptions::threads(1) }).expect("runs");
    let file = first.join("checkpoints").join(format!("ckpt-{mid:012}.h5"));
    let ck = checkpoint::read(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    assert_eq!((ck.stage, ck.state.step), (0, mid));
    assert_eq!(ck.state.servo.peak, peak, "the checkpoint holds the peak load of the rows");
    let second = common::scratch("servo-drop-second");
    std::fs::copy(first.join("history.csv"), second.join("history.csv")).expect("copy");
    let s2 = sim().run_with(&second, &RunOptions { restart: Some(file), ..RunOptions::threads(3) }).expect("restart");
    assert_eq!(s2.stages[0].steps, pull.steps, "the restart ends the stage at the same step");
    assert_eq!(s2.state_hash, s1.state_hash, "restart at step {mid}, past the peak");
}
