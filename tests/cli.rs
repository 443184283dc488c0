//! Command-line behaviour: a closed output pipe ends `check` quietly; `--quiet` keeps the final summary
//! line and `--silent` prints nothing; a `blocks_in_box` group that selects nothing says why.

mod common;
use std::process::{Command, Stdio};

fn granite() -> Command {
    Command::new(env!("CARGO_BIN_EXE_granite"))
}

#[test]
fn a_closed_pipe_ends_check_quietly() {
    let scen = common::scenario_path("blocks_shear.toml");
    let mut child =
        granite().arg("check").arg(&scen).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("spawn");
    drop(child.stdout.take()); // the reader is gone before anything is written
    let o = child.wait_with_output().expect("wait");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.trim().is_empty(), "nothing on stderr: {err}");
}

#[test]
fn quiet_keeps_the_summary_line_and_silent_prints_nothing() {
    let scen = common::scenario_path("cube_tension_rigid.toml");
    let run = |flag: &str, name: &str| {
        let out = common::scratch(name);
        let o = granite().arg("run").arg(&scen).arg("--out").arg(&out).arg(flag).output().expect("runs");
        assert!(o.status.success());
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    let quiet = run("--quiet", "cli-quiet");
    assert_eq!(quiet.trim().lines().count(), 1, "{quiet}");
    assert!(quiet.contains("steps (mechanical dt") && quiet.contains("state_hash"), "{quiet}");
    let silent = run("--silent", "cli-silent");
    assert!(silent.trim().is_empty(), "{silent}");
}

#[test]
fn an_empty_blocks_in_box_group_says_no_block_centroid() {
    let text = std::fs::read_to_string(common::scenario_path("cube_tension_rigid.toml"))
        .expect("scenario")
        .replace("blocks_in_box = [-1, -1, -1, 2, 2, 0.5]", "blocks_in_box = [5, 5, 5, 6, 6, 6]");
    let dir = common::scratch("cli-group");
    let file = dir.join("g.toml");
    std::fs::write(&file, text).expect("write");
    let o = granite().arg("check").arg(&file).output().expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("selects nothing: no block centroid lies in the box"), "{err}");
}

#[test]
fn the_summary_records_how_the_run_was_made() {
    let scen = common::scenario_path("blocks_shear.toml");
    let first = common::scratch("cli-record");
    let o = granite()
        .arg("run")
        .arg(&scen)
        .arg("--out")
        .arg(&first)
        .args(["--silent", "--set", "mechanics.damping=0.75", "--checkpoint-every", "400"])
        .output()
        .expect("runs");
    assert!(o.status.success());
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(first.join("summary.json")).expect("summary")).expect("json");
    assert_eq!(s["run"]["overrides"][0], "mechanics.damping=0.75");
    assert!(s["run"]["command_line"].as_array().is_some_and(|a| a.iter().any(|x| x == "--checkpoint-every")));
    assert!(s["run"]["restart"].is_null());
    // A restart into a directory without the history: said on stderr and in the summary.
    let ck = first.join("checkpoints").join("ckpt-000000000400.h5");
    let second = common::scratch("cli-record-restart");
    let o = granite()
        .arg("run")
        .arg(&scen)
        .arg("--out")
        .arg(&second)
        .args(["--quiet", "--set", "mechanics.damping=0.75", "--restart"])
        .arg(&ck)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("history.csv started at step 400"), "{err}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(second.join("summary.json")).expect("summary")).expect("json");
    assert_eq!(s["run"]["restart"]["step"], 400);
    assert!(s["run"]["restart"]["history"].as_str().is_some_and(|h| h.starts_with("started at step 400")));
    assert!(s["run"]["restart"]["checkpoint"].as_str().is_some_and(|c| c.ends_with("ckpt-000000000400.h5")));
}

#[test]
fn check_reports_what_each_group_selects_and_each_stage_steps() {
    let scen = common::scenario_path("hollow_cylinder_tm.toml");
    let o = granite().arg("check").arg(&scen).output().expect("runs");
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success(), "{out}");
    let inner = out.lines().find(|l| l.contains("group 'inner'")).expect("inner group line");
    assert!(inner.contains("288 gridpoints of 16 blocks, 320 boundary triangles"), "{inner}");
    // A quarter of the inner wall, 0.05 m high, made of 16 chords: π/2·0.05 less the chords' sag.
    let area: f64 =
        inner.split('(').nth(1).and_then(|a| a.split(' ').next()).and_then(|a| a.parse().ok()).expect("area");
    let exact = std::f64::consts::FRAC_PI_2 * 0.05;
    assert!(area < exact && area > 0.999 * exact, "{area} vs {exact}");
    let stage = out.lines().find(|l| l.contains("stage 'steady'")).expect("stage line");
    assert!(stage.contains("thermal, step") && stage.contains("until its condition"), "{stage}");
    assert!(!out.contains("servo:"), "no servo here: {out}");
    // A servo stage says how it drives and how it ends (the compression specimen coarsened to 3 cm).
    let scen = common::scenario_path("random_planes_ucs.toml");
    let o = granite().arg("check").arg(&scen).args(["--set", "model.zone_size=0.03"]).output().expect("runs");
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success(), "{out}");
    let servo = out.lines().skip_while(|l| !l.contains("stage 'push'")).nth(1).expect("the line after the stage's");
    for words in [
        "servo: group 'top' along -z at most 3e-7 m/s",
        "unbalanced force of 1e3 N",
        "displacement of -1.5e-3 m",
        "below 70 % of the largest (once above 2e6 N)",
    ] {
        assert!(servo.contains(words), "{words}: {servo}");
    }
}

#[test]
fn an_annulus_names_its_own_surfaces() {
    // Six sectors over 90°: the chords sag 17 mm at r = 2, so a cylinder group within 1 cm misses most
    // of the outer wall; `annulus_outer` is made of the faces that make it.
    let text = std::fs::read_to_string(common::scenario_path("hollow_cylinder_tm.toml"))
        .expect("scenario")
        .replace("sectors = 16", "sectors = 6")
        .replace("zone_size = 0.04", "zone_size = 0.1");
    let dir = common::scratch("cli-annulus");
    let file = dir.join("a.toml");
    std::fs::write(&file, text).expect("write");
    let o = granite().arg("check").arg(&file).output().expect("runs");
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success(), "{out}{}", String::from_utf8_lossy(&o.stderr));
    let area = |g: &str| -> f64 {
        let l = out.lines().find(|l| l.contains(&format!("group '{g}'"))).unwrap_or_else(|| panic!("{g} in {out}"));
        l.split('(').nth(1).and_then(|a| a.split(' ').next()).and_then(|a| a.parse().ok()).expect("area")
    };
    let half = (15.0f64 / 2.0).to_radians();
    let chords = 6.0 * 2.0 * 2.0 * half.sin() * 0.05;
    assert!((area("annulus_outer") - chords).abs() < 1e-6 * chords, "{} vs {chords}", area("annulus_outer"));
    assert!(area("outer") < 0.5 * chords, "the tolerance-based group misses much of it: {}", area("outer"));
    let inner = 6.0 * 2.0 * 1.0 * half.sin() * 0.05;
    assert!((area("annulus_inner") - inner).abs() < 1e-6 * inner);
    // The names are reserved.
    let clash = std::fs::read_to_string(&file).expect("read").replace("name = \"outer\"", "name = \"annulus_outer\"");
    std::fs::write(&file, clash).expect("write");
    let o = granite().arg("check").arg(&file).output().expect("runs");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("reserved"));
}

/// Under an MPI launcher a build without MPI refuses to run, instead of running the whole model once
/// per rank into the same directory.
#[cfg(not(feature = "mpi"))]
#[test]
fn a_build_without_mpi_refuses_to_run_under_mpirun() {
    let out = common::scratch("cli-no-mpi");
    let o = granite()
        .args(["run", common::scenario_path("cube_tension.toml").to_str().expect("utf8"), "--out"])
        .arg(&out)
        .env("OMPI_COMM_WORLD_SIZE", "2")
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("built without MPI") && err.contains("--features mpi"), "{err}");
    assert!(!out.join("history.csv").exists(), "nothing written");
}

/// Commands that run in one process refuse under an MPI launcher (each rank would run them whole,
/// writing the same files), in either build.
#[test]
fn serial_commands_refuse_under_mpirun() {
    let scenario = common::scenario_path("cube_tension.toml");
    let scenario = scenario.to_str().expect("utf8");
    let out = common::scratch("cli-serial-under-mpi");
    let o = out.to_str().expect("utf8");
    for (args, name) in [
        (vec!["check", scenario], "granite check"),
        (vec!["validate", "--quick", "--out", o], "granite validate"),
        (vec!["sweep", scenario, "--out", o, "--vary", "joints.0.lambda_u=1,3"], "granite sweep"),
        (vec!["bench", "--memory", "--zones", "1000"], "granite bench --checkpoint"),
    ] {
        let r = granite().args(&args).env("OMPI_COMM_WORLD_SIZE", "2").output().expect("runs");
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(name) && err.contains("without mpirun"), "{args:?}: {err}");
    }
    assert!(std::fs::read_dir(&out).expect("scratch").next().is_none(), "nothing written");
}
