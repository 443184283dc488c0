//! `granite validate --quick` and `granite plot` (issue 13): the quick table passes its floors and is
//! written with its figures; `plot` draws a run's charts and its reference's figure; a check catches a
//! run that leaves the reference (a perturbed history), so the floors can fail.

mod common;
use std::path::Path;
use std::process::Command;

fn granite(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_granite"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("runs");
    let (out, err) = (String::from_utf8_lossy(&o.stdout).to_string(), String::from_utf8_lossy(&o.stderr).to_string());
    assert!(!err.contains("panicked"), "{err}");
    (o.status.code().unwrap_or(-1), out, err)
}

fn is_png(path: &Path) -> bool {
    std::fs::read(path).map(|b| b.len() > 1000 && b.starts_with(b"\x89PNG\r\n\x1a\n")).unwrap_or(false)
}

#[test]
fn quick_validation_passes_writes_its_table_and_figures_and_plot_draws_a_run() {
    let dir = common::scratch("validate-quick");
    let (out, doc) = (dir.join("runs"), dir.join("doc").join("validation.md"));
    let (code, table, err) = granite(&[
        "validate",
        "--quick",
        "--threads",
        "2",
        "--out",
        out.to_str().expect("utf8"),
        "--doc",
        doc.to_str().expect("utf8"),
    ]);
    assert_eq!(code, 0, "{table}\n{err}");
    let text = std::fs::read_to_string(&doc).expect("validation.md");
    for name in [
        "cube_tension_rigid",
        "cube_tension",
        "hollow_cylinder_tm",
        "fluid_channel",
        "pkn",
        "pkn_long_quick",
        "penny_toughness_quick",
        "penny_viscosity_quick",
        "reservoir_ftes",
    ] {
        assert!(table.contains(&format!("| {name} |")), "{name} in the printed table");
        assert!(text.contains(&format!("| {name} |")), "{name} in validation.md");
        assert!(is_png(&dir.join("doc/validation").join(format!("{name}.png"))), "{name}.png");
        assert!(text.contains(&format!("validation/{name}.png")), "{name}.png linked");
    }
    assert!(!table.contains("**no**"), "{table}");
    assert!(text.contains("0 of "), "no check below its floor: {text}");

    // `granite plot` on one of the runs: a chart per history column and the closed form's figure.
    let cube = out.join("cube_tension");
    let (code, table, err) = granite(&["plot", cube.to_str().expect("utf8")]);
    assert_eq!(code, 0, "{err}");
    for f in ["history-u_n.png", "history-sigma_n.png", "history-damaged_now.png", "cube_tension.png"] {
        assert!(is_png(&cube.join("plots").join(f)), "{f}");
    }
    assert!(table.contains("σ_n vs the law along the imposed opening"), "{table}");
    let cyl = out.join("hollow_cylinder_tm");
    let (code, _, err) = granite(&["plot", cyl.to_str().expect("utf8")]);
    assert_eq!(code, 0, "{err}");
    assert!(is_png(&cyl.join("plots/profile.png")) && is_png(&cyl.join("plots/hollow_cylinder_tm.png")));

    // A run that leaves the law by 0.2 % of f_t at one row fails the rigid cube's 0.1 % floor.
    let rigid = out.join("cube_tension_rigid");
    let path = rigid.join("history.csv");
    let mut rows: Vec<String> = std::fs::read_to_string(&path).expect("history").lines().map(String::from).collect();
    let mut f: Vec<String> = rows[5000].split(',').map(String::from).collect();
    f[4] = format!("{}", f[4].parse::<f64>().expect("number") + 0.002 * 10e6);
    rows[5000] = f.join(",");
    std::fs::write(&path, rows.join("\n") + "\n").expect("write");
    let (sc, _) = granite::scenario::load(&rigid.join("scenario.toml"), &[]).expect("scenario.toml");
    let p = granite::validate::PROBLEMS.iter().find(|p| p.scenario == "cube_tension_rigid.toml").expect("listed");
    let ev = granite::validate::evaluate(&sc, &rigid, p.quick_floors).expect("evaluates");
    let failed: Vec<&str> = ev.checks.iter().filter(|c| !c.pass).map(|c| c.metric.as_str()).collect();
    assert_eq!(failed.len(), 1, "{failed:?}");
    assert!(failed[0].contains("σ_n vs the law"), "{failed:?}");

    // `--reuse` measures an earlier run again only while its outputs are the bytes its summary.json
    // digested (issue 36): the edited history is run again (and passes), the untouched runs are reused;
    // a profile cut short is run again too.
    let profile = cyl.join("profile.csv");
    let p = std::fs::read_to_string(&profile).expect("profile");
    std::fs::write(&profile, &p[..p.len() / 2]).expect("cut");
    let edited = std::fs::read(&path).expect("history");
    let args = ["validate", "--quick", "--reuse", "--threads", "2", "--out", out.to_str().expect("utf8"), "--doc"];
    let (code, table, err) = granite(&[&args[..], &[doc.to_str().expect("utf8")]].concat());
    assert_eq!(code, 0, "{table}\n{err}");
    let text = std::fs::read_to_string(&doc).expect("validation.md");
    let row = |name: &str| {
        text.lines().find(|l| l.starts_with(&format!("| {name} | `scenarios/"))).unwrap_or_default().to_string()
    };
    for name in ["cube_tension_rigid", "hollow_cylinder_tm"] {
        assert!(!row(name).contains("--reuse"), "{name}: damaged, so run again: {}", row(name));
    }
    assert!(row("cube_tension").contains("--reuse"), "an intact run is reused: {}", row("cube_tension"));
    assert_ne!(std::fs::read(&path).expect("history"), edited, "the rigid cube's history was written anew");
}

/// A problem whose run fails is a failed row of the table (the others still run) and validate exits 1;
/// `plot` on a directory without a run says what is missing.
#[test]
fn a_failing_problem_is_a_failed_row_and_plot_names_what_is_missing() {
    let dir = common::scratch("validate-missing");
    let doc = dir.join("validation.md");
    // Every problem's file is there (a missing one is refused before any run) but none loads.
    std::fs::create_dir_all(dir.join("none")).expect("dir");
    for p in granite::validate::PROBLEMS {
        std::fs::write(dir.join("none").join(p.scenario), "name = [broken\n").expect("write");
    }
    let (code, table, err) = granite(&[
        "validate",
        "--quick",
        "--scenarios",
        dir.join("none").to_str().expect("utf8"),
        "--out",
        dir.join("o").to_str().expect("utf8"),
        "--doc",
        doc.to_str().expect("utf8"),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("cube_tension_rigid.toml: the run failed"), "{err}");
    let failed = table.lines().filter(|l| l.contains("the run completes") && l.ends_with("| **no** |")).count();
    assert_eq!(failed, 12, "every quick problem failed to run:\n{table}");
    assert!(std::fs::read_to_string(&doc)
        .expect("validation.md written")
        .contains("12 of 12 checks below their floor"));
    let (code, _, err) = granite(&["plot", dir.join("nothing").to_str().expect("utf8")]);
    assert_ne!(code, 0);
    assert!(err.contains("history.csv"), "{err}");
}

/// README's reference table is docs/validation.md's (both written by one `granite validate`).
#[test]
fn the_readme_table_is_the_validation_table() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).expect("README.md");
    let doc = std::fs::read_to_string(root.join("docs/validation.md")).expect("docs/validation.md");
    let (a, b) = (readme.find(granite::validate::README_BEGIN), readme.find(granite::validate::README_END));
    let (Some(a), Some(b)) = (a, b) else { panic!("README.md has no validation block") };
    let block: Vec<&str> = readme[a..b].lines().skip(1).collect();
    let table: Vec<&str> =
        doc.lines().skip_while(|l| !l.starts_with("| problem |")).take_while(|l| l.starts_with('|')).collect();
    assert!(table.len() > 20, "{} rows", table.len());
    assert_eq!(block, table, "run `granite validate` (full) to regenerate both");
    for f in doc.lines().filter_map(|l| l.strip_prefix("![").and_then(|r| r.split("](").nth(1))) {
        let f = f.trim_end_matches(')');
        assert!(is_png(&root.join("docs").join(f)), "docs/{f}");
    }
}

/// The radial fracture's evaluation (issue 30 item 4) against a history made of the K-vertex itself:
/// every difference is zero and passes; a radius 10 % long at one row of the compared interval fails
/// the 7 % floor with that +10 %, and a row before `from` is not compared.
#[test]
fn the_penny_evaluation_measures_the_k_vertex_over_its_interval() {
    let dir = common::scratch("penny-eval");
    let (sc, _) = granite::scenario::load(&common::scenario_path("penny_toughness.toml"), &[]).expect("scenario");
    let p = granite::validate::PROBLEMS
        .iter()
        .find(|p| p.scenario == "penny_toughness.toml" && p.full == Some(&[]))
        .expect("the problem");
    let (e, nu, k_ic, q) = (sc.rock.young, sc.rock.poisson, 1.5e6, 1e-3);
    let write = |long_at: Option<usize>| {
        let mut text = String::from("step,time,stage,t_flow,p_well,b_well,radius,injected,wet\n");
        for k in 1..=100 {
            let t = k as f64;
            let (r, w, pr) = granite::validate::closed::penny_k(e, nu, k_ic, q, t);
            let r = if Some(k) == long_at { 1.1 * r } else { r };
            text.push_str(&format!("{k},{t},inject,{t},{pr},{w},{r},{},1\n", q * t / 4.0));
        }
        std::fs::write(dir.join("history.csv"), text).expect("history");
    };
    std::fs::write(dir.join("summary.json"), r#"{"flow": {"balance": 0.0}}"#).expect("summary");
    let rows = |ev: &granite::validate::Evaluation| {
        ev.checks.iter().map(|c| (c.metric.clone(), c.granite.clone(), c.pass)).collect::<Vec<_>>()
    };
    write(None);
    let ev = granite::validate::evaluate(&sc, &dir, p.full_floors).expect("evaluates");
    assert_eq!(ev.checks.len(), 4, "{:?}", rows(&ev));
    assert!(ev.checks.iter().all(|c| c.pass), "{:?}", rows(&ev));
    assert!(ev.checks[0].metric.contains("71 rows, t = 30…100 s"), "{:?}", rows(&ev));
    write(Some(10));
    let ev = granite::validate::evaluate(&sc, &dir, p.full_floors).expect("evaluates");
    assert!(ev.checks.iter().all(|c| c.pass), "t = 10 s is before the interval: {:?}", rows(&ev));
    write(Some(50));
    let ev = granite::validate::evaluate(&sc, &dir, p.full_floors).expect("evaluates");
    let radius = &ev.checks[0];
    assert!(!radius.pass && radius.granite.starts_with("+10.00"), "{:?}", rows(&ev));
    assert!(ev.checks[1..].iter().all(|c| c.pass), "{:?}", rows(&ev));
}

/// The viscosity-dominated radial fracture's evaluation against a history and a profile made of the
/// M-vertex itself: the radius and well width rows are zero and pass, the profile's deviation is zero,
/// the crack is open exactly to the fluid front; a well width 8 % low at one row of the compared
/// interval fails the 7 % goal with that −8 %.
#[test]
fn the_penny_evaluation_measures_the_m_vertex_over_its_interval() {
    let dir = common::scratch("penny-m-eval");
    let (sc, _) = granite::scenario::load(&common::scenario_path("penny_viscosity.toml"), &[]).expect("scenario");
    let p = granite::validate::PROBLEMS
        .iter()
        .find(|p| p.scenario == "penny_viscosity.toml" && p.full == Some(&[]))
        .expect("the problem");
    let (e, nu, eta, q) = (sc.rock.young, sc.rock.poisson, sc.flow.viscosity, 1e-3);
    let confining = sc.output.fracture_profile.as_ref().map(|f| f.confining_stress).expect("a profile");
    let write = |low_at: Option<usize>| {
        let mut text = String::from("step,time,stage,t_flow,p_well,b_well,radius,injected,wet\n");
        for k in 1..=200 {
            let t = k as f64;
            let (r, w) = granite::validate::closed::penny_m(e, nu, eta, q, t);
            let w = if Some(k) == low_at { 0.92 * w } else { w };
            text.push_str(&format!("{k},{t},inject,{t},{},{w},{r},{},1\n", confining + 1e6, q * t / 4.0));
        }
        std::fs::write(dir.join("history.csv"), text).expect("history");
    };
    let (r_end, w_end) = granite::validate::closed::penny_m(e, nu, eta, q, 200.0);
    let omega0 = granite::validate::closed::penny_m_shape(0.0);
    let mut profile = String::from("s,width,pressure,temperature\n");
    for k in 0..=60 {
        let s = 0.2 * k as f64;
        let w = if s < r_end { w_end * granite::validate::closed::penny_m_shape(s / r_end) / omega0 } else { 1e-5 };
        profile.push_str(&format!("{s},{w},0,293.15\n"));
    }
    std::fs::write(dir.join("fracture.csv"), profile).expect("profile");
    std::fs::write(dir.join("summary.json"), r#"{"flow": {"balance": 0.0}}"#).expect("summary");
    let rows = |ev: &granite::validate::Evaluation| {
        ev.checks.iter().map(|c| (c.metric.clone(), c.granite.clone(), c.pass)).collect::<Vec<_>>()
    };
    write(None);
    let ev = granite::validate::evaluate(&sc, &dir, p.full_floors).expect("evaluates");
    assert_eq!(ev.checks.len(), 6, "{:?}", rows(&ev));
    assert!(ev.checks.iter().all(|c| c.pass), "{:?}", rows(&ev));
    assert!(ev.checks[0].metric.contains("151 rows, t = 50…200 s"), "{:?}", rows(&ev));
    for k in [0, 1, 4] {
        assert!(ev.checks[k].granite.trim_start_matches(['+', '-']).starts_with("0.00"), "{:?}", rows(&ev));
    }
    assert!(ev.checks[2].granite.starts_with("1.000…1.000 MPa"), "{:?}", rows(&ev));
    let open: f64 = ev.checks[5].granite.split(' ').next().and_then(|v| v.parse().ok()).expect("a distance");
    assert!(open <= r_end && open > r_end - 0.2, "open to {open} m, R = {r_end}: {:?}", rows(&ev));
    write(Some(120));
    let ev = granite::validate::evaluate(&sc, &dir, p.full_floors).expect("evaluates");
    let width = &ev.checks[1];
    assert!(!width.pass && width.granite.starts_with("-8.00"), "{:?}", rows(&ev));
    assert!(ev.checks[0].pass, "{:?}", rows(&ev));
}
