//! What a 3DEC user trips on (issue 35): a stage that does not converge says so and ends the run with
//! exit code 3 unless it may go on.

mod common;
use std::path::PathBuf;
use std::process::Command;

fn granite() -> Command {
    Command::new(env!("CARGO_BIN_EXE_granite"))
}

/// `blocks_shear.toml` with its first stage run `until` a ratio it cannot reach in 40 steps, and `extra`
/// lines added to that stage; written into a scratch directory of `name`.
fn unconverged(name: &str, extra: &str) -> (PathBuf, PathBuf) {
    let text = std::fs::read_to_string(common::scenario_path("blocks_shear.toml")).expect("scenario");
    let first = "name = \"compress\"\nsteps = 300\n";
    assert!(text.contains(first), "blocks_shear.toml's first stage");
    let text = text.replace(
        first,
        &format!("name = \"compress\"\nuntil = \"equilibrium\"\nratio = 1e-12\nmax_steps = 40\n{extra}"),
    );
    let dir = common::scratch(name);
    let file = dir.join("scenario.toml");
    std::fs::write(&file, text).expect("write");
    (file, dir.join("out"))
}

fn summary(out: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary")).expect("json")
}

#[test]
fn a_stage_at_its_step_limit_warns_and_stops_the_run_with_exit_code_3() {
    let (file, out) = unconverged("limit-stop", "");
    let o = granite().arg("run").arg(&file).arg("--out").arg(&out).arg("--threads").arg("2").output().expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    let warning = err.lines().find(|l| l.starts_with("warning: stage 'compress'")).unwrap_or_else(|| panic!("{err}"));
    assert!(warning.contains("max_steps = 40") && warning.contains("above its target 1.0e-12"), "{warning}");
    assert!(warning.contains("the run stops after it"), "{warning}");
    assert!(err.contains("stopped after stage 'compress'"), "{err}");
    let s = summary(&out);
    assert_eq!(s["stopped_at"], "compress");
    let stages = s["stages"].as_array().expect("stages");
    assert_eq!(stages.len(), 1, "the shear stage did not run: {stages:?}");
    assert_eq!(stages[0]["ended_by"], "max_steps");
    assert_eq!(s["steps"], 40);
    // The ratio the warning names is the one summary.json keeps.
    let ratio = stages[0]["ratio"].as_f64().expect("ratio");
    assert!(warning.contains(&format!("ratio {ratio:.3e}")), "{warning} vs {ratio}");
    // The stage-end checkpoint is there: the run can go on from it.
    let o = granite()
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .arg("--restart")
        .arg("latest")
        .arg("--quiet")
        .output()
        .expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = summary(&out);
    assert!(s.get("stopped_at").is_none(), "{s}");
    assert_eq!(s["stages"].as_array().expect("stages").len(), 2);
}

#[test]
fn on_limit_continue_runs_on_with_the_warning_and_exit_code_0() {
    let (file, out) = unconverged("limit-continue", "on_limit = \"continue\"\n");
    let o = granite().arg("run").arg(&file).arg("--out").arg(&out).arg("--threads").arg("1").output().expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("warning: stage 'compress'") && err.contains("the schedule goes on"), "{err}");
    let s = summary(&out);
    assert!(s.get("stopped_at").is_none());
    assert_eq!(s["stages"].as_array().expect("stages").len(), 2);
    assert_eq!(s["stages"][0]["ended_by"], "max_steps");
    assert_eq!(s["steps"], 740);
}

#[test]
fn on_limit_without_until_is_refused_with_its_key() {
    let dir = common::scratch("limit-refused");
    let o = granite()
        .arg("run")
        .arg(common::scenario_path("blocks_shear.toml"))
        .arg("--out")
        .arg(&dir)
        .arg("--set")
        .arg("stages.0.on_limit=continue")
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("stages.0.on_limit") && err.contains("has no `until`"), "{err}");
    let o = granite()
        .arg("check")
        .arg(common::scenario_path("blocks_shear.toml"))
        .arg("--set")
        .arg("stages.0.on_limit=sometimes")
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("`stop`, `continue`") || err.contains("stop") && err.contains("continue"), "{err}");
}

/// A sweep whose runs stop at a step limit says so in `sweep.csv` and exits with code 3.
#[test]
fn a_sweep_of_unconverged_runs_exits_3_and_names_the_stage() {
    let (file, out) = unconverged("limit-sweep", "");
    let o = granite()
        .arg("sweep")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .arg("--vary")
        .arg("stages.0.max_steps=20,30")
        .arg("--stress")
        .arg("top_dz")
        .arg("--strain")
        .arg("top_dz")
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).expect("sweep.csv");
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().expect("head").split(',').collect();
    let k = head.iter().position(|h| *h == "stopped_at").expect("stopped_at column");
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2);
    assert!(rows.iter().all(|r| r[k] == "compress"), "{csv}");
}

/// A zoning flatter than `model.min_dihedral` is refused before any step, naming the block, the angle and
/// the key; `check` says how far the smallest zone's step falls below that of an ideal zone.
#[test]
fn a_zone_flatter_than_min_dihedral_is_refused_naming_its_block() {
    let cube = common::scenario_path("cube_tension.toml");
    // The Kuhn zoning's zones all have 45°: a threshold of 50° refuses the first block's first zone.
    let dir = common::scratch("dihedral-refused");
    let o = granite()
        .arg("run")
        .arg(&cube)
        .arg("--out")
        .arg(&dir)
        .arg("--set")
        .arg("model.min_dihedral=50")
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--set model.min_dihedral") || err.contains("cube_tension.toml:"), "{err}");
    assert!(err.contains("block 0 has a zone whose smallest dihedral angle is 45.000°"), "{err}");
    assert!(err.contains("below model.min_dihedral = 50°"), "{err}");
    assert!(!dir.join("history.csv").exists(), "nothing ran");
    // Out of its range: refused with the key.
    let o = granite().arg("check").arg(&cube).arg("--set").arg("model.min_dihedral=75").output().expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("min_dihedral is an angle in degrees from 0"), "{err}");
    // At 44° the same model passes, and check reports the step against the regular tetrahedron's: the
    // Kuhn zone's altitude 0.25/√2 over 0.25·√(2/3), √3/2.
    let o = granite().arg("check").arg(&cube).arg("--set").arg("model.min_dihedral=44").output().expect("runs");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{out}{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("smallest dihedral angle 45.00° (refused below model.min_dihedral = 44°)"), "{out}");
    assert!(out.contains("smallest zone step 0.866× that of a regular tetrahedron of edge 0.25 m"), "{out}");
}

/// A coarse hollow cylinder run (a thermal stage; history columns T_mid, ratio, thermal_time).
fn thermal_run(name: &str) -> PathBuf {
    let out = common::scratch(name);
    let sets =
        ["model.zone_size=0.2", "model.domain.annulus.sectors=4", "stages.0.ratio=1e-6", "output.profile.bins=5"];
    common::run_threads(&common::scenario_path("hollow_cylinder_tm.toml"), &sets, &out, 1);
    out
}

/// `granite plot`: in a thermal run the history figures are drawn against the thermal time, ratios on a
/// logarithmic axis, each axis labelled with its unit.
#[test]
fn plot_draws_a_thermal_run_against_its_thermal_clock_with_units() {
    let out = thermal_run("plot-thermal");
    let (sc, _) = granite::scenario::load(&out.join("scenario.toml"), &[]).expect("the run's scenario");
    let figs = granite::io::plot::run_figures(&out, Some(&sc)).expect("figures");
    let fig = |f: &str| figs.iter().find(|x| x.file == f).unwrap_or_else(|| panic!("{f} among {figs:?}"));
    let t = &fig("history-T_mid.png").panels[0];
    assert!(t.x.starts_with("thermal time") && t.x.ends_with("(s)"), "{}", t.x);
    assert_eq!(t.y, "T_mid (K)");
    assert!(!t.log_y);
    let thermal = common::column(&out, "thermal_time");
    let xs: Vec<f64> = t.series[0].points.iter().map(|p| p.0).collect();
    assert_eq!(xs, thermal, "the x values are the thermal_time column");
    assert!(fig("history-ratio.png").panels[0].log_y, "the ratio on a log axis");
    assert!(figs.iter().all(|f| f.file != "history-thermal_time.png"), "the x column is not drawn against itself");
    // Without the scenario (an old run directory): the mechanical time, unlabelled units.
    let bare = granite::io::plot::run_figures(&out, None).expect("figures");
    assert_eq!(bare[0].panels[0].x, "time (s)");
}

#[test]
fn plot_x_y_draws_one_column_against_another_and_names_the_columns_there_are() {
    let out = thermal_run("plot-xy");
    let dir = out.to_str().expect("utf8");
    let o = granite().args(["plot", dir, "--x", "thermal_time", "--y", "T_mid"]).output().expect("runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let png = out.join("plots/xy-T_mid-vs-thermal_time.png");
    assert!(std::fs::metadata(&png).map(|m| m.len() > 1000).unwrap_or(false), "{}", png.display());
    let o = granite().args(["plot", dir, "--x", "strain", "--y", "T_mid"]).output().expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--x strain") && err.contains("no column 'strain'"), "{err}");
    assert!(err.contains("step, time, T_mid, ratio, thermal_time"), "{err}");
    let o = granite().args(["plot", dir, "--x", "time"]).output().expect("runs");
    assert_eq!(o.status.code(), Some(2), "--x needs --y: {}", String::from_utf8_lossy(&o.stderr));
}

/// A thermal run that records no thermal time: the figures say on stderr why they use the mechanical
/// time.
#[test]
fn plot_of_a_thermal_run_without_a_thermal_time_column_says_so() {
    let out = common::scratch("plot-no-clock");
    common::run_threads(&common::scenario_path("conduction_step.toml"), &[], &out, 1);
    let o = granite().arg("plot").arg(&out).output().expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("no history column of quantity = \"thermal_time\""), "{err}");
}

/// `cube_tension.toml` with `extra` appended, in a scratch directory of `name`.
fn cube_with(name: &str, extra: &str) -> PathBuf {
    let text = std::fs::read_to_string(common::scenario_path("cube_tension.toml")).expect("scenario");
    let dir = common::scratch(name);
    let file = dir.join("cube.toml");
    std::fs::write(&file, format!("{text}\n{extra}")).expect("write");
    file
}

#[test]
fn an_empty_zone_stress_box_is_refused_like_an_empty_group() {
    let file = cube_with(
        "empty-box",
        "[[history]]\nname = \"s\"\nquantity = \"zone_stress\"\nbox = [5, 5, 5, 6, 6, 6]\ncomponent = \"zz\"\n",
    );
    let o = granite().arg("check").arg(&file).output().expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("cube.toml:") && err.contains("the zone_stress box of history 's' selects nothing"), "{err}");
    assert!(err.contains("no zone centroid lies in it (the model spans"), "{err}");
}

#[test]
fn a_far_point_history_and_a_friction_coefficient_are_warned_about() {
    let text = std::fs::read_to_string(common::scenario_path("cube_tension.toml")).expect("scenario");
    let first = text.find("friction = ").expect("a friction key");
    let end = first + text[first..].find('\n').expect("line end");
    let text = format!(
        "{}friction = 0.6{}\n[[history]]\nname = \"far\"\nquantity = \"point_displacement\"\npoint = [0.5, 0.5, 3.0]\ncomponent = \"z\"\n[[history]]\nname = \"near\"\nquantity = \"point_displacement\"\npoint = [0.5, 0.5, 0.5]\ncomponent = \"z\"\n",
        &text[..first],
        &text[end..]
    );
    let dir = common::scratch("warned");
    let file = dir.join("cube.toml");
    std::fs::write(&file, text).expect("write");
    let o = granite().arg("check").arg(&file).output().expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("0.6 is a friction angle in degrees") && err.contains("atan(0.6) = 30.96°"), "{err}");
    let far = err.lines().find(|l| l.contains("history 'far'")).unwrap_or_else(|| panic!("{err}"));
    assert!(far.starts_with("warning: ") && far.contains("cube.toml:"), "{far}");
    assert!(!err.contains("history 'near'"), "a point on a gridpoint is not warned about: {err}");
    // `run` says the same before stepping; --silent says nothing.
    let out = dir.join("out");
    let o = granite().arg("run").arg(&file).arg("--out").arg(&out).arg("--silent").output().expect("runs");
    assert!(o.status.success() && o.stderr.is_empty(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn validate_outside_the_repository_fails_up_front_in_one_line() {
    let dir = common::scratch("validate-elsewhere");
    let t0 = std::time::Instant::now();
    let o = granite().arg("validate").arg("--quick").current_dir(&dir).output().expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("scenarios/cube_tension_rigid.toml is not there"), "{err}");
    assert!(t0.elapsed().as_secs_f64() < 10.0, "nothing ran");
    assert!(!dir.join("out").exists(), "no output directory made");
}

#[test]
fn the_summary_records_the_source_commit_and_the_date() {
    let out = common::scratch("provenance");
    let (_, s) = common::run_threads(&common::scenario_path("cube_tension_rigid.toml"), &[], &out, 1);
    let d = &s.run.date;
    let b = d.as_bytes();
    assert!(d.len() == 20 && b[4] == b'-' && b[10] == b'T' && d.ends_with('Z'), "{d}");
    assert!(d.as_str() >= "2026-01-01", "{d}");
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(".git");
    if repo.exists() {
        let c = s.run.source_commit.as_deref().expect("built in a git checkout: the commit");
        assert!(c.len() >= 40 && c[..40].chars().all(|ch| ch.is_ascii_hexdigit()), "{c}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary")).expect("json");
    assert_eq!(json["run"]["date"].as_str(), Some(d.as_str()));
}

/// `granite fos` on `incline_fos.toml`; the bracket `(stable, unstable)` read from `fos.csv`, checked
/// against the rows' own verdicts.
fn fos(name: &str, sets: &[&str], tolerance: f64) -> (f64, f64, String) {
    let out = common::scratch(name);
    let mut cmd = granite();
    cmd.arg("fos").arg(common::scenario_path("incline_fos.toml")).arg("--out").arg(&out);
    cmd.arg("--tolerance").arg(tolerance.to_string()).arg("--threads").arg("1");
    for s in sets {
        cmd.arg("--set").arg(s);
    }
    let o = cmd.output().expect("runs");
    let stdout = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success(), "{stdout}{}", String::from_utf8_lossy(&o.stderr));
    assert!(!String::from_utf8_lossy(&o.stderr).contains("warning:"), "trials are expected to fail quietly");
    let csv = std::fs::read_to_string(out.join("fos.csv")).expect("fos.csv");
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("factor,stable,stopped_at,steps,ratio,dir"));
    let rows: Vec<(f64, bool)> = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f[0].parse().expect("factor"), f[1] == "true")
        })
        .collect();
    let stable = rows.iter().filter(|r| r.1).map(|r| r.0).fold(f64::NEG_INFINITY, f64::max);
    let unstable = rows.iter().filter(|r| !r.1).map(|r| r.0).fold(f64::INFINITY, f64::min);
    assert!(stable < unstable, "every stable factor below every unstable one: {rows:?}");
    assert!(unstable - stable <= tolerance, "{stable} .. {unstable}");
    (stable, unstable, stdout)
}

/// A block on a joint dipping 30°, friction 40°, no cohesion: F = tan φ / tan θ exactly.
#[test]
fn the_factor_of_safety_of_a_block_on_an_incline_is_tan_phi_over_tan_theta() {
    let exact = 40f64.to_radians().tan() / 30f64.to_radians().tan();
    let (lo, hi, line) = fos("fos-incline", &[], 0.002);
    assert!(lo <= exact && exact <= hi, "F in [{lo}, {hi}], exact {exact}");
    assert!(line.starts_with("F = 1.45"), "{line}");
}

/// The same planar slide with cohesion: F = (c·A + W·cos θ·tan φ)/(W·sin θ), the wedge above the plane
/// through the box's centre being half the 2 × 1 × 2 m box (W = ρ·g·4 m³) on A = 2 m/cos θ × 1 m.
#[test]
fn the_factor_of_safety_of_a_planar_slide_with_cohesion_is_its_closed_form() {
    let (th, phi, c) = (30f64.to_radians(), 40f64.to_radians(), 1e4);
    let w = 2700.0 * 9.81 * 4.0;
    let a = 2.0 / th.cos();
    let exact = (c * a + w * th.cos() * phi.tan()) / (w * th.sin());
    let (lo, hi, _) = fos("fos-cohesion", &["joints.0.cohesion=1e4"], 0.002);
    assert!(lo <= exact && exact <= hi, "F in [{lo}, {hi}], exact {exact}");
}

#[test]
fn fos_refuses_a_scenario_without_an_equilibrium_stage() {
    let dir = common::scratch("fos-refused");
    let o = granite()
        .arg("fos")
        .arg(common::scenario_path("blocks_shear.toml"))
        .arg("--out")
        .arg(&dir)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("until = \"equilibrium\"") && err.contains("has none"), "{err}");
    let o = granite()
        .arg("fos")
        .arg(common::scenario_path("incline_fos.toml"))
        .arg("--out")
        .arg(&dir)
        .args(["--tolerance", "0"])
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
}

/// A stage name is written as a field of history.csv, sweep.csv and fos.csv: one that would break the
/// row (a comma, a quote, a newline) is refused with its key.
#[test]
fn a_stage_name_that_would_break_a_csv_row_is_refused() {
    for name in ["a,b", "say \\\"x\\\"", "two\\nlines", ""] {
        let o = granite()
            .arg("check")
            .arg(common::scenario_path("cube_tension.toml"))
            .arg("--set")
            .arg(format!("stages.0.name=\"{name}\""))
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains("stages.0.name") && err.contains("a stage name is a CSV field"), "{name}: {err}");
    }
}

/// A joint no contact carries — here a joint region smaller than any contact face, which selects no face
/// (regions take whole faces by their centres) — is warned about, naming the joint and the reason; the
/// joint every cut names is not.
#[test]
fn a_joint_on_no_contact_is_warned_about() {
    let text = std::fs::read_to_string(common::scenario_path("cube_tension.toml")).expect("scenario");
    let at = text.find("[[joints]]").expect("a joint");
    let notch = "[[joints]]\nname = \"notch\"\nlaw = \"cohesive\"\ntension = 1e4\ncohesion = 1e5\nfriction = 30\n\
                 lambda_u = 3\n\n";
    let region = "joint_regions = [{ box = [0, 0, 0.49, 0.1, 0.1, 0.51], joint = \"notch\" }]\n";
    let cuts = text.find("cuts = ").expect("cuts");
    let text = format!("{}{region}{}{notch}{}", &text[..cuts], &text[cuts..at], &text[at..]);
    let dir = common::scratch("unused-joint");
    let file = dir.join("cube.toml");
    std::fs::write(&file, text).expect("write");
    let o = granite().arg("check").arg(&file).output().expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let line = err.lines().find(|l| l.contains("joint 'notch' is on no contact")).unwrap_or_else(|| panic!("{err}"));
    assert!(line.starts_with("warning: ") && line.contains("cube.toml:"), "{line}");
    assert!(line.contains("chosen by their centres"), "{line}");
    assert!(!err.contains("joint 'fracture' is on no contact"), "{err}");
}
