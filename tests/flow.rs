//! Fluid flow in the joints (issue 9): the cubic law against the parallel-plate solution, the fluid
//! balance, pressure acting on the joint, bitwise results on any subdomain count and across a restart.

mod common;
use granite::run::{Progress, Simulation};
use granite::scenario;

/// A 1 m cube of two blocks joined by a horizontal joint at z = 0.5 that carries fluid.
fn channel(extra_stages: &str, fixed_blocks: bool, extra: &str) -> String {
    let fix = if fixed_blocks { r#"{ group = "all", kind = "fixed" },"# } else { "" };
    format!(
        r#"name = "channel"
[model]
domain = {{ box = {{ lo = [0, 0, 0], hi = [1, 1, 1] }} }}
zone_size = 0.25
cuts = [{{ joint = "j", point = [0, 0, 0.5], normal = [0, 0, 1] }}]
[rock]
density = 2700
young = 10e9
poisson = 0.2
[[joints]]
name = "j"
law = "coulomb"
tension = 1e6
cohesion = 1e6
friction = 30
flow = true
[flow]
crack_flow = false
{extra}
[mechanics]
density_scaling = true
[[groups]]
name = "all"
box = [-1, -1, -1, 2, 2, 2]
[[groups]]
name = "inlet"
plane = {{ point = [0, 0, 0], normal = [1, 0, 0] }}
[[groups]]
name = "outlet"
plane = {{ point = [1, 0, 0], normal = [1, 0, 0] }}
[[groups]]
name = "bottom"
plane = {{ point = [0, 0, 0], normal = [0, 0, 1] }}
[[groups]]
name = "top"
plane = {{ point = [0, 0, 1], normal = [0, 0, 1] }}
[[stages]]
name = "flow"
kind = "hydro"
flow_interval = 1e-3
steps = 60
apply = [
  {fix}
  {{ group = "inlet", kind = "fluid_pressure", value = 1e5 }},
  {{ group = "outlet", kind = "fluid_pressure", value = 0 }},
]
{extra_stages}
[[history]]
name = "out"
quantity = "fluid_outflow"
group = "outlet"
[[history]]
name = "tf"
quantity = "flow_time"
[[history]]
name = "p_mid"
quantity = "fluid_pressure"
point = [0.5, 0.5, 0.5]
[[history]]
name = "b_mid"
quantity = "fluid_aperture"
point = [0.5, 0.5, 0.5]
"#
    )
}

fn run(text: &str, name: &str, threads: usize) -> (Simulation, granite::io::summary::Summary, std::path::PathBuf) {
    let (sc, src) = scenario::load_str("channel.toml", text, &[]).expect("loads");
    let mut sim = Simulation::new(sc, &src).expect("builds");
    let out = common::scratch(name);
    let s = sim.run(&out, Progress::Off, threads).expect("runs");
    (sim, s, out)
}

/// Held pressures 1e5 Pa and 0 on the two ends of a closed joint (aperture b_res = 50 µm): the steady
/// flow through it is the parallel-plate flow `b³/(12η)·W·Δp/L`, and the midline pressure is half.
#[test]
fn steady_flow_through_a_joint_is_the_cubic_law() {
    let (_, s, out) = run(&channel("", true, ""), "flow-channel", 2);
    let q_out = common::column(&out, "out");
    let tf = common::column(&out, "tf");
    let k = q_out.len() - 1;
    let rate = (q_out[k] - q_out[k - 10]) / (tf[k] - tf[k - 10]);
    let exact = (5e-5f64).powi(3) / (12.0 * 1e-3) * 1e5;
    eprintln!("steady flow {rate:e} m3/s, cubic law {exact:e}; p_mid {}", common::column(&out, "p_mid")[k]);
    assert!((rate / exact - 1.0).abs() < 1e-6, "rate {rate} vs {exact}");
    assert!((common::column(&out, "p_mid")[k] - 5e4).abs() < 1.0);
    let f = s.flow.expect("flow summary");
    assert_eq!(f.nodes, 25);
    assert!(f.balance.abs() < 1e-10, "balance {}", f.balance);
    assert!((f.flow_time - 0.06).abs() < 1e-12);
}

/// Fluid injected into the middle of a joint (no tensile strength) between a fixed lower block and a
/// free upper block held down by a pressure: the joint opens, the stored volume equals the injected one to round-off, and
/// the run is bitwise the same on 1, 2 and 3 subdomains.
#[test]
fn injection_opens_the_joint_and_the_balance_closes_on_any_subdomain_count() {
    let text = channel("", false, "bulk_modulus = 2e7")
        .replace(
            r#"  { group = "inlet", kind = "fluid_pressure", value = 1e5 },
  { group = "outlet", kind = "fluid_pressure", value = 0 },"#,
            r#"  { group = "bottom", kind = "fixed" },
  { group = "top", kind = "pressure", value = 1e5 },
  { group = "well", kind = "injection", value = 3e-4 },"#,
        )
        .replace("[[stages]]", "[[groups]]\nname = \"well\"\nbox = [0.45, 0.45, 0.45, 0.55, 0.55, 0.55]\n[[stages]]")
        .replace("steps = 60", "steps = 300")
        .replace("tension = 1e6", "tension = 0");
    let mut first: Option<(String, Vec<u8>)> = None;
    for threads in [1usize, 2, 3] {
        let (_, s, out) = run(&text, &format!("flow-inject-{threads}"), threads);
        let f = s.flow.clone().expect("flow summary");
        eprintln!(
            "{threads} subdomains: injected {:e}, stored {:e}, outflow {:e}, balance {:e}, p_max {:e}",
            f.injected, f.stored, f.outflow, f.balance, f.max_pressure
        );
        assert!((f.injected - 3e-4 * 0.3).abs() < 1e-15, "injected {}", f.injected);
        assert!(f.balance.abs() < 1e-10, "balance {}", f.balance);
        // The joint opened: the aperture at the well grew past b_res, and the stored volume is the
        // opening (compression is a small part at K_w = 2e7 Pa).
        let b = *common::column(&out, "b_mid").last().expect("row");
        assert!(b > 1.2 * 5e-5, "aperture at the well {b}");
        assert!(f.max_pressure > 1e5, "the fluid lifts the block against 1e5 Pa: {}", f.max_pressure);
        let hist = std::fs::read(out.join("history.csv")).expect("history");
        match &first {
            None => first = Some((s.state_hash.clone(), hist)),
            Some((h, hh)) => {
                assert_eq!(&s.state_hash, h, "{threads} subdomains");
                assert!(hh == &hist, "history differs on {threads} subdomains");
            }
        }
    }
}

/// Nordgren's length and the corrected eqs 4.5, 4.6 (`validate::closed::pkn`) for the scenario's E, ν,
/// η, H and total rate 2e-3 m³/s: `(L(t), p_net(0), w(0))` at length `l` and time `t`.
fn pkn(l: f64, t: f64) -> (f64, f64, f64) {
    granite::validate::closed::pkn(10e9, 0.2, 1e-3, 20.0, 2e-3, l, t)
}

/// The coarse PKN (2 m zones at the fracture, 8 m elsewhere, 20 ms intervals): length, net pressure and
/// width at the well against Nordgren and eqs 4.5–4.6 at 300 s, with looser floors than the full
/// scenario's (README), and the fluid balance.
#[test]
fn coarse_pkn_follows_the_analytical_solution() {
    let sets = ["model.zone_size=8", "model.zone_regions.0.zone_size=2", "stages.0.flow_interval=0.02"];
    let out = common::scratch("pkn-coarse");
    let (_, s) = common::run_threads(&common::scenario_path("pkn.toml"), &sets, &out, 2);
    let last = |c: &str| *common::column(&out, c).last().expect("rows");
    let (l, p, w, t) = (last("length"), last("p_well"), last("b_well"), last("t_flow"));
    let (l_n, p_n, w_n) = pkn(l, t);
    eprintln!(
        "coarse PKN at {t} s: L {l} m (Nordgren {l_n:.2}), p {p:.4e} (eq 4.5 {p_n:.4e}, {:+.1} %), w {w:.4e} (eq 4.6 \
         {w_n:.4e}, {:+.1} %)",
        100.0 * (p / p_n - 1.0),
        100.0 * (w / w_n - 1.0)
    );
    assert!((t - 300.0).abs() < 1e-9);
    assert!((l / l_n - 1.0).abs() < 0.15, "length {l} vs {l_n}");
    assert!((p / p_n - 1.0).abs() < 0.15, "net pressure {p} vs {p_n}");
    assert!((w / w_n - 1.0).abs() < 0.20, "width {w} vs {w_n}");
    let f = s.flow.expect("flow");
    assert!(f.balance.abs() < 1e-10, "balance {}", f.balance);
    assert!((f.injected - 5e-4 * 300.0).abs() < 1e-9, "injected {}", f.injected);
    let well = f.well.expect("well block");
    assert_eq!((well.length, well.net_pressure_well, well.width_well), (l, p, w), "summary = last history row");
    // The fracture profile: the pressure falls from the well to the fluid front and is the dry one past it
    // (the crack opens a little ahead of the fluid; widths wiggle by some per cent on 2 m zones).
    let text = std::fs::read_to_string(out.join("fracture.csv")).expect("fracture.csv");
    let rows: Vec<Vec<f64>> =
        text.lines().skip(1).map(|r| r.split(',').map(|x| x.parse().expect("number")).collect()).collect();
    assert!(rows.len() > 10);
    assert!(rows.iter().filter(|r| r[0] > l + 2.5).all(|r| r[2] == 0.0));
    assert!(rows.windows(2).filter(|w| w[1][0] <= l).all(|w| w[1][2] < w[0][2]), "pressure falls to the front");
}

/// A pressure that runs away (1000 m³/s into a closed, held joint of 50 cm³, its ends held) stops the run at once
/// with the node, the pressure and what to change, under both flow schemes — not steps later with
/// every aperture at its cap and pressures of 1e113 Pa, as an unstable run once went on.
#[test]
fn a_runaway_fluid_pressure_stops_the_run_and_says_so() {
    let blast = r#"
[[stages]]
name = "blast"
kind = "hydro"
flow_interval = 1.0
steps = 5
apply = [
  { group = "all", kind = "fixed" },
  { group = "centre", kind = "injection", value = 1000.0 },
]
[[groups]]
name = "centre"
box = [0.4, 0.4, 0.49, 0.6, 0.6, 0.51]
"#;
    for scheme in ["implicit", "explicit"] {
        let extra = format!("scheme = \"{scheme}\"\nbulk_modulus = 1e8");
        let text = channel(blast, true, &extra);
        let (sc, src) = scenario::load_str("channel.toml", &text, &[]).expect("loads");
        let mut sim = Simulation::new(sc, &src).expect("builds");
        let out = common::scratch(&format!("runaway-{scheme}"));
        let err = sim.run(&out, Progress::Off, 2).expect_err("the run must stop").to_string();
        assert!(
            err.contains("the fluid pressure at flow node") && err.contains("Pa, past 1.111e13 Pa (1000 times"),
            "{scheme}: {err}"
        );
        assert!(err.contains("shorten `flow_interval`"), "{scheme}: {err}");
    }
}

/// `flow.scheme = "implicit"` (one backward-Euler solve per interval) on the coarse PKN: the same bits on
/// 1 and 3 subdomains, the fluid balance closed, and the explicit sub-steps' answer within 0.1 % (width,
/// net pressure at the well; the same length).
#[test]
fn the_implicit_flow_of_a_hydro_stage_agrees_with_the_explicit_one() {
    let base = ["model.zone_size=8", "model.zone_regions.0.zone_size=2", "stages.0.flow_interval=0.02"];
    let file = common::scenario_path("pkn.toml");
    let run = |scheme: &str, threads: usize| {
        let mut sets = base.to_vec();
        let set = format!("flow.scheme={scheme}");
        sets.push(&set);
        let out = common::scratch(&format!("pkn-{scheme}-{threads}"));
        let (_, s) = common::run_threads(&file, &sets, &out, threads);
        s
    };
    let (one, three, explicit) = (run("implicit", 1), run("implicit", 3), run("explicit", 1));
    assert_eq!(one.state_hash, three.state_hash, "bitwise on 1 and 3 subdomains");
    let (fi, fe) = (one.flow.expect("flow"), explicit.flow.expect("flow"));
    assert!(fi.balance.abs() < 1e-10, "balance {}", fi.balance);
    let (wi, we) = (fi.well.expect("well"), fe.well.expect("well"));
    assert_eq!(wi.length, we.length);
    assert!((wi.width_well / we.width_well - 1.0).abs() < 1e-3, "{} vs {}", wi.width_well, we.width_well);
    assert!(
        (wi.net_pressure_well / we.net_pressure_well - 1.0).abs() < 1e-3,
        "{} vs {}",
        wi.net_pressure_well,
        we.net_pressure_well
    );
    assert_ne!(one.state_hash, explicit.state_hash, "the schemes are different arithmetic");
}

/// The two PKN files differ only in the fracture's law (and names, comments and the law's own keys).
#[test]
fn the_coulomb_pkn_is_the_cohesive_one_with_another_law() {
    let a = std::fs::read_to_string(common::scenario_path("pkn.toml")).expect("pkn");
    let b = std::fs::read_to_string(common::scenario_path("pkn_coulomb.toml")).expect("pkn_coulomb");
    let keep = |t: &str| -> Vec<String> {
        t.lines()
            .filter(|l| !l.starts_with('#') && !l.starts_with("name") && !l.starts_with("description"))
            .filter(|l| !["law", "lambda_u", "shear_crit", "[[joints]]"].iter().any(|k| l.starts_with(k)))
            .map(String::from)
            .collect()
    };
    assert_eq!(keep(&a), keep(&b));
}

/// Bad fluid input is refused before any step, located, with what is allowed.
#[test]
fn bad_fluid_input_is_refused_with_its_location() {
    let file = common::scenario_path("pkn.toml");
    for (set, want) in [
        ("flow.viscosity=0", "viscosity"),
        ("flow.bulk_modulus=-1", "bulk_modulus"),
        ("flow.residual_aperture=0.1", "must not exceed max_aperture"),
        ("stages.0.apply.6.value=nan", "finite number >= 0"),
        ("stages.0.apply.6.value=-1e-3", "finite number >= 0"),
        ("groups.6.box=[79,39,39,81,41,41]", "selects no flow node"),
        ("joints.0.flow=false", "carries fluid"),
        ("stages.0.flow_interval=0", "flow_interval"),
        ("stages.0.apply.6.temperature=-5", "finite number > 0 K"),
        ("stages.0.apply.6.temperature=nan", "finite number > 0 K"),
        ("stages.0.apply.0.temperature=300", "only for `injection` and `fluid_pressure`"),
        ("flow.heat_transfer=-1", "heat_transfer must be a finite number >= 0"),
        ("flow.conductivity=inf", "conductivity must be a finite number >= 0"),
        ("flow.specific_heat=0", "specific_heat"),
    ] {
        let sets = vec![set.to_string()];
        let err = match scenario::load(&file, &sets) {
            Err(e) => e.to_string(),
            Ok((sc, src)) => match Simulation::new(sc, &src) {
                Err(e) => e.to_string(),
                Ok(_) => panic!("{set}: accepted"),
            },
        };
        assert!(err.contains(want), "{set}: {err}");
        assert!(
            err.contains("pkn.toml:") || err.contains(&format!("--set {}", &set[..set.find('=').unwrap_or(0)])),
            "{set}: not located: {err}"
        );
    }
}

/// In-situ stress: a joint between two blocks starts at σ_zz = −1 MPa (σ_xx = σ_yy = −0.5 MPa) with the
/// top held by a 1 MPa pressure and rollers elsewhere, so it starts in equilibrium (nothing moves, the
/// joint carries −1 MPa); injected into, the joint opens only once the fluid pressure passes 1 MPa.
#[test]
fn an_in_situ_stress_holds_and_the_fluid_must_pass_it() {
    let confine = r#"  { group = "bottom", kind = "fixed", components = ["z"] },
  { group = "x0", kind = "fixed", components = ["x"] },
  { group = "x1", kind = "fixed", components = ["x"] },
  { group = "y0", kind = "fixed", components = ["y"] },
  { group = "y1", kind = "fixed", components = ["y"] },
  { group = "top", kind = "pressure", value = 1e6 },"#;
    let groups = "[[groups]]\nname = \"x0\"\nplane = { point = [0, 0, 0], normal = [1, 0, 0] }\n\
                  [[groups]]\nname = \"x1\"\nplane = { point = [1, 0, 0], normal = [1, 0, 0] }\n\
                  [[groups]]\nname = \"y0\"\nplane = { point = [0, 0, 0], normal = [0, 1, 0] }\n\
                  [[groups]]\nname = \"y1\"\nplane = { point = [0, 1, 0], normal = [0, 1, 0] }\n\
                  [[groups]]\nname = \"well\"\nbox = [0.45, 0.45, 0.45, 0.55, 0.55, 0.55]\n[[stages]]";
    let base = channel("", false, "bulk_modulus = 2e7")
        .replace("crack_flow = false", "crack_flow = true")
        .replace(
            r#"  { group = "inlet", kind = "fluid_pressure", value = 1e5 },
  { group = "outlet", kind = "fluid_pressure", value = 0 },"#,
            confine,
        )
        .replacen("[[stages]]", groups, 1)
        .replace("tension = 1e6", "tension = 0");
    let with_stress = base.replace("[rock]", "initial_stress = [-0.5e6, -0.5e6, -1e6, 0, 0, 0]\n[rock]");
    // Held: no motion, the joint and the zones keep the in-situ stress.
    let (sim, _, _) = run(
        &with_stress.replace("kind = \"hydro\"", "kind = \"mechanical\"").replace("flow_interval = 1e-3\n", ""),
        "insitu-hold",
        2,
    );
    let moved = sim.state.gp.x.iter().zip(&sim.model.positions()).map(|(x, p)| (x - p).norm()).fold(0.0, f64::max);
    let sn: f64 = sim.state.sc.state.iter().map(|s| s.sigma_n).sum::<f64>() / sim.state.sc.state.len() as f64;
    let szz = sim.state.zones.stress.iter().map(|s| (s[2] + 1e6).abs()).fold(0.0, f64::max);
    eprintln!("in situ: largest displacement {moved:e} m, joint sigma_n {sn:e} Pa, zone szz off by {szz:e} Pa");
    assert!(moved < 1e-12, "moved {moved}");
    assert!((sn + 1e6).abs() < 1.0 && szz < 1.0, "{sn} {szz}");
    // Without it the same loads compress the box by about σL/M.
    let (sim0, _, _) = run(
        &base.replace("kind = \"hydro\"", "kind = \"mechanical\"").replace("flow_interval = 1e-3\n", ""),
        "insitu-none",
        2,
    );
    let moved0 = sim0.state.gp.x.iter().zip(&sim0.model.positions()).map(|(x, p)| (x - p).norm()).fold(0.0, f64::max);
    assert!(moved0 > 1e-6, "without the in-situ stress the loads move the box: {moved0}");
    // Injected into: the well pressure rises past the confining 1 MPa before the fluid spreads.
    let inject = with_stress
        .replace(confine, &format!("{confine}\n  {{ group = \"well\", kind = \"injection\", value = 3e-4 }},"));
    let (_, s, out) = run(&inject.replace("steps = 60", "steps = 300"), "insitu-inject", 2);
    let p = common::column(&out, "p_mid");
    let f = s.flow.expect("flow");
    eprintln!(
        "in situ injection: well pressure {:e} Pa at the end, {} wet nodes, balance {:e}",
        p[p.len() - 1],
        f.wet,
        f.balance
    );
    assert!(p.iter().cloned().fold(0.0, f64::max) > 1e6, "the fluid pressure passes the confining stress");
    assert!(f.wet > 1, "the fracture grew from the well");
    assert!(f.balance.abs() < 1e-10);
}
