//! `granite sweep` (issue 11) on the coarse Voronoi direct-tension specimen: one run per λ_u, and
//! `sweep.csv` whose post-peak slopes order as the paper says (a larger λ_u softens more gradually);
//! a sweep's run is the same bits on another thread count; a bad `--vary` is refused.

mod common;
use std::process::Command;

fn granite(args: &[&str]) -> (i32, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_granite")).args(args).output().expect("runs");
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(!err.contains("panicked"), "{err}");
    (o.status.code().unwrap_or(-1), err)
}

/// `granite sweep` of the coarse specimen into `out`, varying `vary`, with `extra` arguments.
fn sweep(out: &std::path::Path, vary: &str, extra: &[&str]) -> (i32, String) {
    sweep_file("voronoi_tension_coarse.toml", out, vary, extra)
}

/// `granite sweep` of scenario `file` into `out`, varying `vary`, with `extra` arguments.
fn sweep_file(file: &str, out: &std::path::Path, vary: &str, extra: &[&str]) -> (i32, String) {
    let scenario = common::scenario_path(file);
    let mut args =
        vec!["sweep", scenario.to_str().expect("utf8"), "--out", out.to_str().expect("utf8"), "--vary", vary];
    args.extend_from_slice(extra);
    granite(&args)
}

#[test]
fn post_peak_slopes_order_with_lambda_u_and_runs_are_bitwise() {
    let scenario = common::scenario_path("voronoi_tension_coarse.toml");
    let out = common::scratch("sweep");
    let (code, err) = sweep(&out, "joints.0.lambda_u=1,3,10", &["--threads", "2"]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(out.join("sweep.csv")).expect("sweep.csv");
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(&head[..5], ["value", "peak_stress", "strain_at_peak", "post_peak_slope", "post_peak_to"]);
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3);
    let num = |r: &Vec<&str>, k: usize| r[k].parse::<f64>().expect("number");
    let mut last_slope = f64::NEG_INFINITY;
    for r in &rows {
        eprintln!("λ_u = {}: peak {} Pa at strain {}, post-peak slope {} ({})", r[0], r[1], r[2], r[3], r[4]);
        let peak = num(r, 1);
        assert!(peak > 1e6 && peak <= 10e6, "peak {peak} Pa: positive, at most f_t");
        assert_eq!(r[4], "half", "the stress halves after the peak");
        let slope = num(r, 3);
        assert!(slope < 0.0, "softening");
        // |slope| falls as λ_u grows: steep for λ_u = 1, gradual for 10.
        assert!(slope > last_slope, "λ_u = {}: slope {slope} not shallower than {last_slope}", r[0]);
        last_slope = slope;
        let open_ever = num(r, 11);
        assert!(open_ever > 0.0, "some joints opened fully");
    }
    // The λ_u = 3 run of the sweep (2 threads) again on 1 thread: the same bits.
    let (_, one) = common::run_threads(&scenario, &["joints.0.lambda_u=3"], &common::scratch("sweep-one"), 1);
    let swept: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("lambda_u=3/summary.json")).expect("summary"))
            .expect("json");
    assert_eq!(swept["state_hash"], one.state_hash.as_str());
}

#[test]
fn a_bad_vary_is_refused() {
    let out = common::scratch("sweep-bad");
    for vary in ["joints.0.lambda_u", "joints.0.lambda_u=1,,3", "=1,2"] {
        let (code, err) = sweep(&out, vary, &[]);
        assert_eq!(code, 2, "{vary}: {err}");
        assert!(err.contains("--vary"), "{err}");
    }
    let (code, err) = sweep(&out, "joints.0.lambda_u=0.5", &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("lambda_u must be >= 1"), "{err}");
}

/// The paper-resolution specimen's file (`voronoi_tension.toml`, deformable blocks, Delaunay zoning) cut
/// down to 60 cells at 5 cm zones and a pull twice as fast, at a constant rate (the file's servo made a
/// constant velocity from the second step: no bound, `gain = 1`): a brittle λ_u softens more steeply than a
/// ductile one, the peak lies below the joints' f_t and after the start's transient (at a ten times faster
/// pull the first rows, not the bonds, made the peak), and a swept run is the same bits on 1 thread.
#[test]
fn deformable_specimen_softens_with_lambda_u_and_is_bitwise() {
    let scenario = common::scenario_path("voronoi_tension.toml");
    let out = common::scratch("sweep-deformable");
    let sets = [
        "model.voronoi.cells=60",
        "model.zone_size=0.05",
        "groups.0.blocks_in_box=[-1,-1,-1,1,1,0.15]",
        "groups.1.blocks_in_box=[-1,-1,0.85,1,1,2]",
        "stages.0.steps=9000",
        "stages.0.record_every=20",
        "stages.0.servo.velocity=3e-8",
        "stages.0.servo.force=1e30",
        "stages.0.servo.gain=1",
        "stages.0.servo.displacement=2.4e-4",
    ];
    let mut extra = vec!["--threads", "2"];
    for s in &sets {
        extra.extend_from_slice(&["--set", s]);
    }
    let (code, err) = sweep_file("voronoi_tension.toml", &out, "joints.0.lambda_u=3,100", &extra);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(out.join("sweep.csv")).expect("sweep.csv");
    let rows: Vec<Vec<&str>> = text.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2);
    let num = |r: &Vec<&str>, k: usize| r[k].parse::<f64>().expect("number");
    for r in &rows {
        eprintln!("λ_u = {}: peak {} Pa at strain {}, post-peak slope {} ({})", r[0], r[1], r[2], r[3], r[4]);
        assert!(num(r, 1) > 1e6 && num(r, 1) < 10e6, "peak {} Pa", r[1]);
        // The start's transient (1.3 MPa in the first rows) is not the peak: λ_u = 3 peaks at 2.5 MPa
        // near a strain of 3e-5, λ_u = 100 at 7.4 MPa near 1.1e-4 (measured 2026-12-16).
        assert!(num(r, 2) > 1e-5, "peak at strain {}: the start's transient", r[2]);
        assert_eq!(r[4], "half", "the stress halves after the peak");
        assert!(num(r, 3) < 0.0);
    }
    assert!(
        num(&rows[0], 3) < num(&rows[1], 3),
        "λ_u = 3 softens more steeply than 100: {} vs {}",
        rows[0][3],
        rows[1][3]
    );
    let mut one_sets: Vec<&str> = sets.to_vec();
    one_sets.push("joints.0.lambda_u=3");
    let (_, one) = common::run_threads(&scenario, &one_sets, &common::scratch("sweep-deformable-one"), 1);
    let swept: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("lambda_u=3/summary.json")).expect("summary"))
            .expect("json");
    assert_eq!(swept["state_hash"], one.state_hash.as_str());
}
