//! Field output (`[output] fields`, `io::vtkhdf`): the files open in VTK's own reader (the Python `vtk`
//! package, as ParaView does) and agree with the run's history.csv and profile.csv; they are the same
//! bits on any subdomain count; a restart cuts them back to its checkpoint and continues them to the
//! bits of an uninterrupted run, and a damaged one is set aside, never overwritten; bad `fields` input is
//! refused with its location.
//!
//! The Python checks need `.venv` with `tests/python/requirements.txt` (`bash .ci/run setup` makes it;
//! `GRANITE_PYTHON` names another interpreter). Without it these tests fail and say so.

mod common;
use granite::run::{CheckpointPolicy, RunOptions, Simulation};
use granite::scenario;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The tests of this file run one at a time: a Python process forked while another test's run holds an
/// HDF5 file open inherits that file's descriptor, and with it HDF5's lock on the file (HDF5 opens
/// without close-on-exec), so that test's own reading of the file would fail until Python exits.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("GRANITE_PYTHON") {
        return PathBuf::from(p);
    }
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    assert!(
        p.exists(),
        "{} is missing: run `bash .ci/run setup` (a virtual environment with tests/python/requirements.txt) or \
         set GRANITE_PYTHON to an interpreter that has the vtk package",
        p.display()
    );
    p
}

/// Runs `tests/python/check_fields.py` with `args`; fails the test with its output unless it passes.
fn check_with_vtk(args: &[&str]) -> String {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/check_fields.py");
    let o = Command::new(python()).arg(script).args(args).output().expect("python runs");
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "check_fields.py {args:?}:\n{text}");
    text
}

fn sim(file: &Path, sets: &[&str]) -> Simulation {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let (sc, src) = scenario::load(file, &sets).expect("loads");
    Simulation::new(sc, &src).expect("builds")
}

fn opts(threads: usize, every: Option<u64>, restart: Option<PathBuf>) -> RunOptions {
    let checkpoints = CheckpointPolicy { every_steps: every, keep: 100, ..Default::default() };
    RunOptions { threads, checkpoints, restart, ..RunOptions::threads(threads) }
}

const CUBE_FIELDS: &[&str] = &["output.fields.every=5000", "output.fields.at_stage_end=true"];

fn frames(dir: &Path) -> Vec<u64> {
    let f = hdf5::File::open(dir.join("fields/blocks.vtkhdf")).expect("opens");
    f.dataset("granite/step").and_then(|d| d.read_raw::<u64>()).expect("steps")
}

#[test]
fn the_cube_fields_open_in_vtk_and_match_the_history() {
    let _serial = serial();
    let out = common::scratch("fields-cube");
    common::run_threads(&common::scenario_path("cube_tension.toml"), CUBE_FIELDS, &out, 2);
    let steps = frames(&out);
    // The initial state, every 5000 steps, and the end of each of the 4 stages.
    assert_eq!(steps.first(), Some(&0));
    assert!(steps.windows(2).all(|w| w[0] < w[1]), "{steps:?}");
    assert!(steps.len() >= 8, "{steps:?}");
    let text = check_with_vtk(&["cube", out.to_str().expect("utf8")]);
    assert!(text.contains("frames match history.csv"), "{text}");
    // Rigid blocks: their faces are the cells, the vertices' polygons the joint.
    let rigid = common::scratch("fields-cube-rigid");
    common::run_threads(&common::scenario_path("cube_tension_rigid.toml"), CUBE_FIELDS, &rigid, 2);
    let text = check_with_vtk(&["cube", rigid.to_str().expect("utf8")]);
    assert!(text.contains("16 points, 12 cells, 4 joint polygons") && text.contains("frames match"), "{text}");
}

#[test]
fn the_cylinder_fields_match_its_profile_zone_by_zone() {
    let _serial = serial();
    let out = common::scratch("fields-cylinder");
    let sets = ["model.zone_size=0.1", "output.profile.bins=0", "output.fields.at_stage_end=true"];
    common::run_threads(&common::scenario_path("hollow_cylinder_tm.toml"), &sets, &out, 2);
    let text = check_with_vtk(&["cylinder", out.to_str().expect("utf8"), "293.15"]);
    assert!(text.contains("zones match profile.csv"), "{text}");
}

#[test]
fn field_files_are_the_same_bits_on_any_subdomain_count() {
    let _serial = serial();
    let path = common::scenario_path("cube_tension.toml");
    let one = common::scratch("fields-1");
    common::run_threads(&path, CUBE_FIELDS, &one, 1);
    let three = common::scratch("fields-3");
    common::run_threads(&path, CUBE_FIELDS, &three, 3);
    common::same_fields(&one, &three, "1 vs 3 subdomains");
}

#[test]
fn a_restart_continues_the_field_files_to_the_same_bits() {
    let _serial = serial();
    let path = common::scenario_path("cube_tension.toml");
    let first = common::scratch("fields-first");
    sim(&path, CUBE_FIELDS).run_with(&first, &opts(2, Some(7000), None)).expect("first run");
    let ck = first.join("checkpoints").join(format!("ckpt-{:012}.h5", 14000));
    assert!(ck.exists(), "{ck:?}");
    // The second run continues in a copy of the first's directory: its field files run past the
    // checkpoint and must be cut back to it, then continued.
    let second = common::scratch("fields-second");
    std::fs::create_dir_all(second.join("fields")).expect("dir");
    for f in ["history.csv", "fields/blocks.vtkhdf", "fields/joints.vtkhdf"] {
        std::fs::copy(first.join(f), second.join(f)).expect("copy");
    }
    sim(&path, CUBE_FIELDS).run_with(&second, &opts(3, None, Some(ck.clone()))).expect("restart");
    common::same_fields(&first, &second, "restart 2 → 3 threads at step 14000");

    // A damaged field file is set aside, and the new files start at the checkpoint.
    let third = common::scratch("fields-third");
    std::fs::create_dir_all(third.join("fields")).expect("dir");
    std::fs::copy(first.join("history.csv"), third.join("history.csv")).expect("copy");
    let mut bytes = std::fs::read(first.join("fields/blocks.vtkhdf")).expect("read");
    bytes.truncate(bytes.len() / 3);
    std::fs::write(third.join("fields/blocks.vtkhdf"), &bytes).expect("write");
    std::fs::copy(first.join("fields/joints.vtkhdf"), third.join("fields/joints.vtkhdf")).expect("copy");
    sim(&path, CUBE_FIELDS).run_with(&third, &opts(1, None, Some(ck))).expect("restart over a damaged file");
    let kept = std::fs::read(third.join("fields/blocks.vtkhdf.damaged")).expect("the damaged file is kept");
    assert_eq!(kept, bytes, "set aside unchanged");
    assert!(third.join("fields/joints.vtkhdf.damaged").exists());
    let steps = frames(&third);
    let all = frames(&first);
    // The state at the restart, then the frames the first run wrote after it.
    assert_eq!(steps.first(), Some(&14000), "{steps:?}");
    let later: Vec<u64> = all.iter().copied().filter(|&s| s > 14000).collect();
    assert!(!later.is_empty());
    assert_eq!(steps[1..], later[..]);
}

#[test]
fn bad_fields_input_is_refused_with_its_location() {
    let _serial = serial();
    let dir = common::scratch("fields-bad");
    let base = std::fs::read_to_string(common::scenario_path("cube_tension.toml")).expect("read");
    for (text, words) in [
        ("[output]\nfields = { every = 0 }\n", "must be at least 1"),
        ("[output]\nfields = { at_stage_end = 3 }\n", "invalid type"),
        ("[output]\nfields = { every = -5 }\n", "fields"),
        ("[output]\nfields = { at_stage_end = true, often = 3 }\n", "unknown field `often`"),
    ] {
        let file = dir.join("bad.toml");
        std::fs::write(&file, format!("{base}\n{text}")).expect("write");
        let o = Command::new(env!("CARGO_BIN_EXE_granite")).arg("check").arg(&file).output().expect("runs");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{text}: {err}");
        assert!(err.contains("bad.toml:") && err.contains(words), "{text}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
    }
    let o = Command::new(env!("CARGO_BIN_EXE_granite"))
        .args(["run", common::scenario_path("cube_tension.toml").to_str().expect("utf8"), "--out"])
        .arg(dir.join("o"))
        .args(["--fields-every", "0"])
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).starts_with("error: --fields-every"), "named as the flag");
}

fn clocks(dir: &Path) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let f = hdf5::File::open(dir.join("fields/blocks.vtkhdf")).expect("opens");
    let read = |p: &str| f.dataset(p).and_then(|d| d.read_raw::<f64>()).expect(p);
    (read("VTKHDF/Steps/Values"), read("granite/thermal_time"), read("granite/time"))
}

/// Issue 35: `--fields-every N` alone used to miss the end (the cube's last frame at step 30 000 of
/// 34 866). Now every stage's last state is a frame, and the run's last state always is.
#[test]
fn the_last_state_of_every_stage_and_of_the_run_is_a_frame() {
    let _serial = serial();
    let path = common::scenario_path("cube_tension.toml");
    let ends = [9060u64, 9966, 17666, 34866];
    let out = common::scratch("fields-ends");
    common::run_threads(&path, &["output.fields.every=5000"], &out, 2);
    let steps = frames(&out);
    let mut want: Vec<u64> = (0..=6).map(|k| k * 5000).chain(ends).collect();
    want.sort_unstable();
    assert_eq!(steps, want);
    // Without the stage ends: the first, the multiples of N and the run's last.
    let out = common::scratch("fields-no-ends");
    common::run_threads(&path, &["output.fields.every=5000", "output.fields.at_stage_end=false"], &out, 1);
    let steps = frames(&out);
    let want: Vec<u64> = (0..=6).map(|k| k * 5000).chain([34866]).collect();
    assert_eq!(steps, want);
}

/// Issue 35: in a thermal stage ParaView's time is the thermal time (two frames used to share one
/// mechanical time while the temperature rose between them).
#[test]
fn a_thermal_runs_frames_are_timed_by_the_thermal_clock() {
    let _serial = serial();
    let out = common::scratch("fields-thermal");
    common::run_threads(&common::scenario_path("conduction_step.toml"), &["output.fields.every=100"], &out, 2);
    let (values, thermal, time) = clocks(&out);
    assert_eq!(values.len(), 7, "{values:?}");
    assert_eq!(values, thermal);
    assert!(values.windows(2).all(|w| w[0] < w[1]), "strictly increasing: {values:?}");
    assert!(time.iter().all(|&t| t == 0.0), "no mechanical step ran: {time:?}");
    assert!((values[6] - 23724.0).abs() < 1e-9 * 23724.0, "{values:?}");
    // A mechanical run keeps the mechanical time.
    let out = common::scratch("fields-mech-clock");
    common::run_threads(&common::scenario_path("cube_tension.toml"), &["output.fields.every=5000"], &out, 1);
    let (values, _, time) = clocks(&out);
    assert_eq!(values, time);
}
