//! Bad input is refused before any step: exit code 2, one line naming file:line:column (or the `--set`
//! key) and what is allowed; never a panic.

#![allow(clippy::needless_range_loop)]

mod common;
use std::process::Command;

const BASE: &str = r#"name = "e"
[model]
domain = { box = { lo = [0, 0, 0], hi = [1, 1, 1] } }
zone_size = 0.5
cuts = [{ joint = "f", point = [0, 0, 0.5], normal = [0, 0, 1] }]
[rock]
density = 2700
young = 50e9
poisson = 0.25
[[joints]]
name = "f"
law = "cohesive"
tension = 10e6
cohesion = 20e6
friction = 50
lambda_u = 3
[[groups]]
name = "top"
box = [-1, -1, 0.99, 2, 2, 1.01]
[[stages]]
name = "s"
steps = 10
apply = [{ group = "top", kind = "fixed" }]
"#;

/// Runs `granite check` on `text` (with `sets`); returns (exit code, stderr).
fn check(name: &str, text: &str, sets: &[&str]) -> (i32, String) {
    let dir = common::scratch(name);
    let file = dir.join("bad.toml");
    std::fs::write(&file, text).expect("write");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_granite"));
    cmd.arg("check").arg(&file);
    for s in sets {
        cmd.arg("--set").arg(s);
    }
    let out = cmd.output().expect("runs");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!err.contains("panicked"), "{err}");
    (out.status.code().unwrap_or(-1), err)
}

fn expect_error(name: &str, text: &str, sets: &[&str], line: Option<usize>, words: &str) {
    let (code, err) = check(name, text, sets);
    assert_eq!(code, 2, "{name}: {err}");
    assert_eq!(err.lines().count(), 1, "{name}: one line: {err}");
    if let Some(l) = line {
        assert!(err.contains(&format!("bad.toml:{l}:")), "{name}: line {l} expected in: {err}");
    }
    assert!(err.contains(words), "{name}: '{words}' expected in: {err}");
}

#[test]
fn base_scenario_is_valid() {
    let (code, err) = check("valid", BASE, &[]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn unknown_key() {
    expect_error(
        "unknown",
        &BASE.replace("lambda_u = 3", "lambda_u = 3\nlambda = 3"),
        &[],
        Some(17),
        "unknown field `lambda`",
    );
}

#[test]
fn wrong_type() {
    expect_error("type", &BASE.replace("tension = 10e6", "tension = \"ten\""), &[], Some(13), "invalid type");
}

#[test]
fn negative_stiffness() {
    expect_error("kn", &BASE.replace("lambda_u = 3", "lambda_u = 3\nkn = -1e12"), &[], Some(17), "kn must be > 0");
}

#[test]
fn lambda_u_below_one() {
    expect_error("lambda", &BASE.replace("lambda_u = 3", "lambda_u = 0.5"), &[], Some(16), "lambda_u must be >= 1");
}

#[test]
fn c2_not_positive() {
    expect_error("c2", &BASE.replace("lambda_u = 3", "lambda_u = 3\nc2 = 0"), &[], Some(17), "c2 must be > 0");
}

#[test]
fn missing_required_value() {
    expect_error("missing", &BASE.replace("tension = 10e6\n", ""), &[], Some(11), "needs `tension`");
    expect_error("missing-rock", &BASE.replace("young = 50e9\n", ""), &[], None, "missing field `young`");
}

#[test]
fn cut_leaving_an_empty_block() {
    expect_error("cut", &BASE.replace("point = [0, 0, 0.5]", "point = [0, 0, 1.0]"), &[], Some(5), "empty block");
}

#[test]
fn group_selecting_nothing() {
    expect_error(
        "group",
        &BASE.replace("box = [-1, -1, 0.99, 2, 2, 1.01]", "box = [5, 5, 5, 6, 6, 6]"),
        &[],
        Some(18),
        "selects nothing",
    );
}

#[test]
fn bad_overrides_name_the_key() {
    expect_error("set-range", BASE, &["joints.0.lambda_u=0.2"], None, "--set joints.0.lambda_u");
    expect_error("set-index", BASE, &["joints.3.tension=1"], None, "out of range");
    expect_error("set-form", BASE, &["tension"], None, "KEY=VALUE");
    // An override may also set an optional value the file leaves out.
    let (code, err) = check("set-ok", BASE, &["joints.0.kn=3e12", "mechanics.damping=0.7"]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn missing_file_is_an_error_not_a_panic() {
    let out =
        Command::new(env!("CARGO_BIN_EXE_granite")).args(["check", "/nonexistent/x.toml"]).output().expect("runs");
    assert_ne!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/x.toml"));
}

#[test]
fn thermal_inputs_are_checked() {
    let thermal = BASE.replace(
        "apply = [{ group = \"top\", kind = \"fixed\" }]",
        "kind = \"thermal\"\napply = [{ group = \"top\", kind = \"temperature\", value = 300 }]",
    );
    expect_error("no-conductivity", &thermal, &[], None, "rock.conductivity");
    let with_rock = thermal.replace("poisson = 0.25", "poisson = 0.25\nconductivity = 2.5\nheat_capacity = 1000");
    let (code, err) = check("thermal-ok", &with_rock, &[]);
    assert_eq!(code, 0, "{err}");
    expect_error(
        "steady-mech",
        BASE,
        &["stages.0.until=steady", "stages.0.steps=0"],
        None,
        "exactly one of `steps`, `until` or `duration`",
    );
    expect_error(
        "convection-h",
        &with_rock.replace("kind = \"temperature\", value = 300", "kind = \"convection\", value = 300"),
        &[],
        Some(26),
        "convection needs `h`",
    );
    // The temperature trigger of the relaxations: a finite change > 0 K, on thermal stages only.
    for bad in ["0", "-1", "nan", "inf"] {
        let set = format!("stages.0.relax_temperature={bad}");
        expect_error("relax-t", &with_rock, &[&set], None, "stages.0.relax_temperature: relax_temperature (K)");
    }
    expect_error("relax-t-mech", BASE, &["stages.0.relax_temperature=1"], None, "relax_* keys belong to");
    let (code, err) = check("relax-t-ok", &with_rock, &["stages.0.relax_temperature=0.5"]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn checkpoint_every_is_checked() {
    let dir = common::scratch("ck-every");
    let file = dir.join("s.toml");
    std::fs::write(&file, BASE).expect("write");
    for bad in ["0", "10x", "0s", "s"] {
        let o = Command::new(env!("CARGO_BIN_EXE_granite"))
            .arg("run")
            .arg(&file)
            .arg("--out")
            .arg(dir.join("o"))
            .args(["--checkpoint-every", bad])
            .output()
            .expect("runs");
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("--checkpoint-every"));
    }
}

#[test]
fn a_zone_size_that_would_exhaust_memory_is_refused() {
    expect_error("tiny-zones", &BASE.replace("zone_size = 0.5", "zone_size = 0.001"), &[], Some(4), "model.max_zones");
}

#[test]
fn cycles_and_load_combinations_are_checked() {
    let two = format!("{BASE}[[stages]]\nname = \"t\"\nsteps = 5\n");
    // A cycle over stages that exist, in order.
    let (code, err) = check("cycle-ok", &format!("{two}[[cycles]]\nfirst = \"s\"\nlast = \"t\"\nrepeat = 3\n"), &[]);
    assert_eq!(code, 0, "{err}");
    expect_error(
        "cycle-name",
        &format!("{two}[[cycles]]\nfirst = \"s\"\nlast = \"nope\"\nrepeat = 3\n"),
        &[],
        Some(29),
        "no stage named 'nope'",
    );
    expect_error(
        "cycle-order",
        &format!("{two}[[cycles]]\nfirst = \"t\"\nlast = \"s\"\nrepeat = 3\n"),
        &[],
        None,
        "comes before",
    );
    expect_error(
        "cycle-zero",
        &format!("{two}[[cycles]]\nfirst = \"s\"\nlast = \"t\"\nrepeat = 0\n"),
        &[],
        Some(30),
        "repeat must be >= 1",
    );
    expect_error(
        "cycle-overlap",
        &format!(
            "{two}[[cycles]]\nfirst = \"s\"\nlast = \"t\"\nrepeat = 2\n[[cycles]]\nfirst = \"t\"\nlast = \"t\"\nrepeat = 2\n"
        ),
        &[],
        None,
        "must not overlap",
    );
    let dup =
        format!("{BASE}[[stages]]\nname = \"s\"\nsteps = 5\n[[cycles]]\nfirst = \"s\"\nlast = \"s\"\nrepeat = 2\n");
    expect_error("cycle-dup", &dup, &[], None, "used 2 times");
    // Two loads of one kind on one group in one stage are ambiguous; a traction and a pressure add.
    let loads = BASE.replace(
        "apply = [{ group = \"top\", kind = \"fixed\" }]",
        "apply = [{ group = \"top\", kind = \"pressure\", value = 1e6 }, { group = \"top\", kind = \"pressure\", value = 2e6 }]",
    );
    expect_error("two-pressures", &loads, &[], Some(23), "already has a pressure load");
    let both = BASE.replace(
        "apply = [{ group = \"top\", kind = \"fixed\" }]",
        "apply = [{ group = \"top\", kind = \"pressure\", value = 1e6 }, { group = \"top\", kind = \"traction\", value = [0, 0, 1e6] }]",
    );
    let (code, err) = check("both-loads", &both, &[]);
    assert_eq!(code, 0, "{err}");
}

/// A scenario whose domain and block generator are the given `[model]` lines 3 and 5.
fn generated(domain: &str, blocks: &str) -> String {
    format!(
        r#"name = "v"
[model]
{domain}
zone_size = 0.2
{blocks}
[rock]
density = 2700
young = 50e9
poisson = 0.25
[[joints]]
name = "f"
law = "cohesive"
tension = 10e6
cohesion = 20e6
friction = 50
[[stages]]
name = "s"
steps = 1
"#
    )
}

#[test]
fn voronoi_of_an_annulus_is_refused() {
    let text = generated(
        r#"domain = { annulus = { center = [0, 0, 0], inner = 1.0, outer = 2.0, height = 0.1, from = 0, to = 90, sectors = 4, joint = "f" } }"#,
        r#"voronoi = { cells = 10, joint = "f" }"#,
    );
    expect_error("voronoi-annulus", &text, &[], Some(5), "cannot tessellate an annulus");
}

#[test]
fn random_planes_are_checked() {
    let text = generated(
        "domain = { prism = { center = [0, 0, 0], radius = 0.25, height = 1.0, sides = 12 } }",
        r#"random_planes = { blocks = 10, joint = "f" }"#,
    );
    let (code, err) = check("random-planes", &text, &[]);
    assert_eq!(code, 0, "{err}");
    let with_voronoi = text.replace("[rock]", "voronoi = { cells = 10, joint = \"f\" }\n[rock]");
    expect_error("random-and-voronoi", &with_voronoi, &[], Some(5), "either voronoi or random_planes");
    expect_error("random-one", &text, &["model.random_planes.blocks=1"], None, "blocks must be >= 2");
    expect_error("random-many", &text, &["model.random_planes.blocks=2000000"], None, "blocks must be <= 200000");
    // One past the cap is refused (issue 36: at the former cap of 10⁶ the cuts alone took minutes).
    expect_error("random-max", &text, &["model.random_planes.blocks=200001"], None, "blocks must be <= 200000");
    expect_error("random-joint", &text.replace("joint = \"f\" }", "joint = \"g\" }"), &[], Some(5), "g");
    expect_error(
        "random-key",
        &text.replace("blocks = 10,", "blocks = 10, cells = 4,"),
        &[],
        Some(5),
        "unknown field `cells`",
    );
}

#[test]
fn sizes_and_extents_are_bounded_before_anything_is_built() {
    let cyl = std::fs::read_to_string(common::scenario_path("cylinder_cycles.toml")).expect("scenario");
    expect_error("sectors", &cyl, &["model.domain.annulus.sectors=4294967297"], None, "sectors must be <= 100000");
    // Found by the fuzz tier: a core of 1e-300 m made 7.3 million sliver zones (24 s in `check`).
    expect_error("core", &cyl, &["model.domain.annulus.inner=1.1e-300"], None, "inner must be at least outer/1000");
    let tm = std::fs::read_to_string(common::scenario_path("hollow_cylinder_tm.toml")).expect("scenario");
    expect_error("bins", &tm, &["output.profile.bins=1000000000"], None, "bins must be <= 100000");
    for (k, v) in [("hi", "[1e20, 1, 1]"), ("lo", "[-1e308, 0, 0]"), ("hi", "[9.2e18, 1, 1]")] {
        expect_error("extent", BASE, &[&format!("model.domain.box.{k}={v}")], None, "within ±1e7 m");
    }
    let origin =
        BASE.replace("cuts = [{ joint = \"f\", point = [0, 0, 0.5]", "cuts = [{ joint = \"f\", point = [0, 0, 1e308]");
    expect_error("cut-point", &origin, &[], Some(5), "within ±1e7 m");
}

#[test]
fn invalid_utf8_and_broken_syntax_are_one_positioned_line() {
    let dir = common::scratch("utf8");
    let file = dir.join("bad.toml");
    let mut bytes = BASE.as_bytes().to_vec();
    bytes.splice(8..8, [0xffu8, 0xfe]);
    std::fs::write(&file, &bytes).expect("write");
    let o = Command::new(env!("CARGO_BIN_EXE_granite")).arg("check").arg(&file).output().expect("runs");
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("bad.toml:1:9: byte 0xff is not UTF-8"), "{err}");
    // A truncated inline table and a control character: a description after the position.
    for (name, text) in [("truncated", &BASE[..60]), ("control", "name = \"a\u{1}b\"\n")] {
        let (code, err) = check(name, text, &[]);
        assert_eq!(code, 2, "{err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        let after = err.trim().rsplit(": ").next().unwrap_or("");
        assert!(after.len() > 3, "a description after the position: {err}");
    }
}

#[test]
fn thousands_of_threads_are_refused() {
    let dir = common::scratch("threads");
    let file = dir.join("ok.toml");
    std::fs::write(&file, BASE).expect("write");
    let o = Command::new(env!("CARGO_BIN_EXE_granite"))
        .args(["run", file.to_str().expect("utf8"), "--out", dir.join("out").to_str().expect("utf8"), "--quiet"])
        .args(["--threads", "100000"])
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--threads: 100000 subdomains: at most"), "{err}");
}

#[test]
fn durations_are_checked() {
    let with_duration = BASE.replace("steps = 10\n", "duration = 60\n");
    let (code, err) = check("duration-ok", &with_duration, &[]);
    assert_eq!(code, 0, "{err}");
    let both = BASE.replace("steps = 10\n", "steps = 10\nduration = 60\n");
    expect_error("duration-both", &both, &[], None, "exactly one of `steps`, `until` or `duration`");
    expect_error("duration-scaled", &with_duration, &["mechanics.density_scaling=true"], None, "needs physical time");
    expect_error("duration-negative", &with_duration, &["stages.0.duration=-1"], None, "duration (s) must be");
}

#[test]
fn large_strain_is_refused_where_it_does_not_reach() {
    let (code, err) = check("large-ok", BASE, &["mechanics.large_strain=true"]);
    assert_eq!(code, 0, "{err}");
    let both = ["mechanics.large_strain=true", "mechanics.mixed=true"];
    expect_error("large-mixed", BASE, &both, None, "cannot yet be combined with mixed");
    let rigid = ["mechanics.large_strain=true", "model.rigid=true"];
    expect_error("large-rigid", BASE, &rigid, None, "large_strain is for deformable blocks");
    expect_error("large-type", BASE, &["mechanics.large_strain=1"], None, "expected a boolean");
}

/// Joint laws are read key by key (`scenario::JointSpec`): a key of another law, a word a key does not
/// take, a value of the wrong type and an unknown key are each refused at their own line, whatever the
/// order of `law` and the key in the table.
#[test]
fn joint_keys_are_refused_at_their_own_line() {
    let coulomb = BASE.replace("law = \"cohesive\"", "law = \"coulomb\"").replace("lambda_u = 3", "cohesion_res = 1e6");
    expect_error(
        "other-law",
        &coulomb.replace("cohesion_res = 1e6", "c1 = 3"),
        &[],
        Some(16),
        "belongs to law \"cohesive\"",
    );
    // The law after the key: still the key's line.
    let late = BASE.replace("law = \"cohesive\"\n", "").replace("lambda_u = 3", "lambda_u = 3\nlaw = \"coulomb\"");
    expect_error("law-last", &late, &[], Some(15), "`lambda_u` belongs to law \"cohesive\", not \"coulomb\"");
    expect_error(
        "plane-word",
        &BASE.replace("lambda_u = 3", "toughness_plane = \"plane\""),
        &[],
        Some(16),
        "unknown variant `plane`, expected `strain` or `stress`",
    );
    expect_error("plane-type", &BASE.replace("lambda_u = 3", "toughness_plane = 3"), &[], Some(16), "invalid type");
    expect_error("c1-type", &BASE.replace("lambda_u = 3", "c1 = \"three\""), &[], Some(16), "invalid type");
    expect_error("set-other-law", &coulomb, &["joints.0.k_ic=1e6"], None, "--set joints.0.k_ic");
    expect_error("bad-law", &BASE.replace("law = \"cohesive\"", "law = \"elastic\""), &[], Some(12), "unknown variant");
    expect_error("both", &BASE.replace("lambda_u = 3", "lambda_u = 3\nk_ic = 1e6"), &[], Some(17), "not both");
    let (code, err) = check("coulomb-ok", &coulomb, &[]);
    assert_eq!(code, 0, "{err}");
}

/// The solver settings of the thermal scheme and the relaxations: out of range is refused with the key.
#[test]
fn solver_settings_are_checked() {
    expect_error("step-factor", BASE, &["thermal.step_factor=0.5"], None, "thermal.step_factor");
    expect_error("step-factor-nan", BASE, &["thermal.step_factor=nan"], None, "thermal.step_factor");
    expect_error("tolerance", BASE, &["thermal.tolerance=0.1"], None, "thermal.tolerance");
    expect_error("tolerance-zero", BASE, &["thermal.tolerance=0"], None, "thermal.tolerance");
    expect_error("scheme", BASE, &["thermal.scheme=crank"], None, "expected one of `explicit`, `implicit`, `rkl2`");
    expect_error("step-factor-huge", BASE, &["thermal.step_factor=1e9"], None, "thermal.step_factor");
    expect_error("relax-damping", BASE, &["mechanics.relaxation_damping=1"], None, "mechanics.relaxation_damping");
    expect_error("relax-damping-neg", BASE, &["mechanics.relaxation_damping=-0.1"], None, "relaxation_damping");
    expect_error("relax-kinetic", BASE, &["mechanics.relaxation_kinetic=3"], None, "expected a boolean");
    let ok = ["thermal.scheme=implicit", "thermal.step_factor=30", "mechanics.relaxation_damping=0.3"];
    let (code, err) = check("solver-ok", BASE, &[ok[0], ok[1], ok[2], "mechanics.relaxation_kinetic=true"]);
    assert_eq!(code, 0, "{err}");
    let (code, err) = check("solver-rkl2", BASE, &["thermal.scheme=rkl2", "thermal.step_factor=40"]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn servo_settings_are_checked() {
    // BASE's stage `s` with a servo driving `top` along z instead of holding it.
    let servo =
        |spec: &str| BASE.replace("apply = [{ group = \"top\", kind = \"fixed\" }]", &format!("servo = {{ {spec} }}"));
    let good = "group = \"top\", component = \"z\", velocity = 1e-8, force = 100, displacement = 1e-5";
    let (code, err) = check("servo-ok", &servo(good), &[]);
    assert_eq!(code, 0, "{err}");
    let cases: [(&str, &str, &str); 7] = [
        ("servo-axis", "component = \"w\"", "component must be \"x\", \"y\" or \"z\""),
        ("servo-still", "velocity = 0.0", "not 0"),
        ("servo-force", "force = -1.0", "force (N, the bound on the unbalanced force) must be a finite number > 0"),
        ("servo-away", "displacement = -1e-5", "have the sign of velocity"),
        ("servo-gain", "gain = 2.0", "gain must be in (0, 1]"),
        ("servo-group", "group = \"nope\"", "nope"),
        ("servo-nan", "velocity = nan", "not 0"),
    ];
    for (name, change, words) in cases {
        let key = change.split(' ').next().unwrap_or_default();
        let spec: Vec<String> = good
            .split(", ")
            .filter(|kv| !kv.starts_with(&format!("{key} ")))
            .map(String::from)
            .chain([change.to_string()])
            .collect();
        expect_error(name, &servo(&spec.join(", ")), &[], Some(23), words);
    }
    // The servo ends at its displacement with `steps` as its limit, in mechanical stages only.
    let until = servo(good).replace("steps = 10", "until = \"equilibrium\"");
    expect_error("servo-until", &until, &[], None, "give `steps`");
    let unknown = servo(&format!("{good}, speed = 3"));
    expect_error("servo-key", &unknown, &[], Some(23), "speed");
    // The post-peak end: a fraction in (0, 1) with the load that arms it; either alone is refused.
    let (code, err) = check("servo-drop-ok", &servo(&format!("{good}, drop_to = 0.7, drop_above = 1e5")), &[]);
    assert_eq!(code, 0, "{err}");
    for (name, extra, words) in [
        ("servo-drop-one", "drop_to = 1.0, drop_above = 1e5", "in (0, 1) (got 1)"),
        ("servo-drop-nan", "drop_to = nan, drop_above = 1e5", "in (0, 1) (got NaN)"),
        ("servo-drop-arm", "drop_to = 0.7, drop_above = -1.0", "drop_above (N, the load that arms drop_to) must be"),
        ("servo-drop-alone", "drop_to = 0.7", "drop_to needs drop_above"),
        ("servo-arm-alone", "drop_above = 1e5", "give drop_to"),
    ] {
        expect_error(name, &servo(&format!("{good}, {extra}")), &[], Some(23), words);
    }
    // Another condition on the driven component of the same group fights the servo; another component does not.
    let fights =
        servo(good).replace("servo =", "apply = [{ group = \"top\", kind = \"velocity\", z = 1e-9 }]\nservo =");
    expect_error("servo-fight", &fights, &[], None, "would fight it");
    let lateral = servo(good)
        .replace("servo =", "apply = [{ group = \"top\", kind = \"fixed\", components = [\"x\", \"y\"] }]\nservo =");
    let (code, err) = check("servo-lateral", &lateral, &[]);
    assert_eq!(code, 0, "{err}");
    let thermal = servo(good).replace("steps = 10", "steps = 10\nkind = \"thermal\"");
    let (code, err) = check("servo-thermal", &thermal, &["rock.conductivity=3", "rock.heat_capacity=800"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("kind = \\\"mechanical\\\"") || err.contains("kind = \"mechanical\""), "{err}");
}

#[test]
fn failure_section_settings_are_checked() {
    // BASE with `[output] failure_section` (line 26 of the text).
    let section = |spec: &str| format!("{BASE}\n[output]\nfailure_section = {{ {spec} }}\n");
    let (code, err) =
        check("section-ok", &section("point = [0.5, 0.5, 0.5], normal = [0, 1, 0], half_width = 0.1"), &[]);
    assert_eq!(code, 0, "{err}");
    let cases: [(&str, &str, &str); 6] = [
        ("section-flat", "point = [0.5, 0.5, 0.5], normal = [0, 0, 0], half_width = 0.1", "must not be zero"),
        (
            "section-nan",
            "point = [0.5, nan, 0.5], normal = [0, 1, 0], half_width = 0.1",
            "bad.toml:26:21: coordinates must be finite",
        ),
        (
            "section-inf",
            "point = [0.5, 0.5, 0.5], normal = [0, inf, 0], half_width = 0.1",
            "bad.toml:26:46: coordinates must be finite",
        ),
        ("section-thin", "point = [0.5, 0.5, 0.5], normal = [0, 1, 0], half_width = 0", "half_width (m)"),
        ("section-short", "point = [0.5, 0.5], normal = [0, 1, 0], half_width = 0.1", "3"),
        ("section-key", "point = [0.5, 0.5, 0.5], normal = [0, 1, 0], half_width = 0.1, width = 1", "width"),
    ];
    for (name, spec, words) in cases {
        expect_error(name, &section(spec), &[], Some(26), words);
    }
}

#[test]
fn unbalanced_at_needs_its_component() {
    let at = |extra: &str| format!("{BASE}[[history]]\nname = \"u\"\nquantity = \"unbalanced_at\"\n{extra}");
    let (code, err) = check("at-ok", &at("component = \"z\"\n"), &[]);
    assert_eq!(code, 0, "{err}");
    expect_error("at-none", &at(""), &[], None, "unbalanced_at needs component = \"x\", \"y\" or \"z\"");
    expect_error("at-xx", &at("component = \"xx\"\n"), &[], Some(27), "unbalanced_at needs component");
}
