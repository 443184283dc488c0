//! Fluid flow in the joints (issue 9): the cubic law against the parallel-plate solution, the fluid
//! balance, pressure acting on the joint, bitwise results on any subdomain count and across a restart.

mod common;
use granite::io::scenario;
use granite::run::{Progress, Simulation};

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
