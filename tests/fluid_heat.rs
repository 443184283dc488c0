//! Heat in the fluid and across the fracture walls (issue 10; `physics::fluid_heat`): the fluid
//! temperature along a channel against the closed form, the heat balances of rock and fluid, bitwise
//! results on any subdomain count.

mod common;
use granite::io::scenario;
use granite::run::{Progress, Simulation};

/// Hot water (50 °C) injected along the x = 0 edge of a horizontal joint (1 × 1 m, aperture 0.1 mm)
/// between two fixed blocks, out at a held pressure along x = 1; the blocks' far faces held at 20 °C and
/// the rock made so conductive (1000 W/(m·K)) that its faces stay within 0.02 K of 20 °C. Steady plug
/// flow exchanging `h·(T_f − T_s)` with both faces: `T_f(x) = T_s + (T_in − T_s)·exp(−2·h·W·x/(ρ_f·c_f·Q))`,
/// with the rate chosen so that the exponent is 1 at x = 1.
const CHANNEL: &str = r#"name = "fluid_channel"
[model]
domain = { box = { lo = [0, 0, 0], hi = [1, 1, 1] } }
zone_size = 0.1
cuts = [{ joint = "j", point = [0, 0, 0.5], normal = [0, 0, 1] }]
[rock]
density = 2700
young = 10e9
poisson = 0.2
conductivity = 1000
heat_capacity = 1000
[[joints]]
name = "j"
law = "coulomb"
tension = 1e6
cohesion = 1e6
friction = 30
flow = true
[flow]
crack_flow = false
aperture_zero = 1e-4
[[groups]]
name = "all"
box = [-1, -1, -1, 2, 2, 2]
[[groups]]
name = "inlet"
plane = { point = [0, 0, 0], normal = [1, 0, 0] }
[[groups]]
name = "outlet"
plane = { point = [1, 0, 0], normal = [1, 0, 0] }
[[groups]]
name = "bottom"
plane = { point = [0, 0, 0], normal = [0, 0, 1] }
[[groups]]
name = "top"
plane = { point = [0, 0, 1], normal = [0, 0, 1] }
[[stages]]
name = "circulate"
kind = "thermal"
duration = 2000
relax = false
record_every = 100
apply = [
  { group = "all", kind = "fixed" },
  { group = "bottom", kind = "temperature", value = 293.15 },
  { group = "top", kind = "temperature", value = 293.15 },
  { group = "inlet", kind = "injection", value = RATE, temperature = 323.15 },
  { group = "outlet", kind = "fluid_pressure", value = 0 },
]
[[history]]
name = "t_quarter"
quantity = "fluid_temperature"
point = [0.25, 0.5, 0.5]
[[history]]
name = "t_mid"
quantity = "fluid_temperature"
point = [0.5, 0.5, 0.5]
[[history]]
name = "t_out"
quantity = "fluid_temperature"
point = [1, 0.5, 0.5]
[[history]]
name = "t_rock"
quantity = "point_temperature"
point = [0.5, 0.5, 0.5]
"#;

/// `2·h·W·L/(ρ_f·c_f)` with h = 2 W/(m²·K), W = L = 1 m, Table 1's water: the exponent is 1 at x = 1.
const RATE: f64 = 2.0 * 2.0 / (1000.0 * 4180.0);

fn run(text: &str, name: &str, threads: usize) -> (granite::io::summary::Summary, std::path::PathBuf) {
    let (sc, src) = scenario::load_str("channel.toml", text, &[]).expect("loads");
    let mut sim = Simulation::new(sc, &src).expect("builds");
    let out = common::scratch(name);
    let s = sim.run(&out, Progress::Off, threads).expect("runs");
    (s, out)
}

#[test]
fn fluid_temperature_along_a_channel_follows_the_exponential_and_the_heat_balances_close() {
    let text = CHANNEL.replace("RATE", &format!("{RATE:e}"));
    let mut first: Option<String> = None;
    for threads in [1usize, 2, 3] {
        let (s, out) = run(&text, &format!("fluid-heat-channel-{threads}"), threads);
        let h = s.heat.clone().expect("heat summary");
        eprintln!("{threads} subdomains: {h:?}");
        assert!(h.rock_balance.abs() < 1e-10, "rock balance {}", h.rock_balance);
        assert!(h.fluid_balance.abs() < 1e-10, "fluid balance {}", h.fluid_balance);
        assert!(h.exchanged > 0.0 && h.boundary < 0.0, "the fluid heats the rock, the held faces take it");
        let f = s.flow.clone().expect("flow summary");
        assert!(f.balance.abs() < 1e-10, "fluid volume balance {}", f.balance);
        if threads == 1 {
            let rock = *common::column(&out, "t_rock").last().expect("row");
            assert!((rock - 293.15).abs() < 0.05, "the rock face stays at T_s: {rock}");
            for (name, x) in [("t_quarter", 0.25f64), ("t_mid", 0.5), ("t_out", 1.0)] {
                let t = *common::column(&out, name).last().expect("row");
                let exact = 293.15 + 30.0 * (-x).exp();
                let err = (t - exact) / 30.0;
                eprintln!("x = {x}: T_f {t:.3} K, closed form {exact:.3} K, {:.2} % of the inflow excess", 100.0 * err);
                // First-order upwind with 10 nodes over the decay length: about 2 % measured.
                assert!(err.abs() < 0.03, "{name}: {t} vs {exact}");
            }
        }
        match &first {
            None => first = Some(s.state_hash.clone()),
            Some(hash) => assert_eq!(&s.state_hash, hash, "{threads} subdomains"),
        }
    }
}

/// No fluid temperature leaves the range of the initial, injected and rock temperatures (the update is
/// a convex combination), here with the flow reversed half-way and the rock conducting normally.
#[test]
fn fluid_temperatures_stay_within_the_entering_and_initial_values() {
    let text = CHANNEL
        .replace("RATE", &format!("{:e}", 20.0 * RATE))
        .replace("conductivity = 1000", "conductivity = 2.5")
        .replace(
            "[[history]]\nname = \"t_quarter\"",
            r#"[[stages]]
name = "reverse"
kind = "thermal"
duration = 2000
relax = false
record_every = 10
apply = [
  { group = "inlet", kind = "fluid_free" },
  { group = "outlet", kind = "fluid_free" },
  { group = "outlet", kind = "injection", value = 1e-5, temperature = 283.15 },
  { group = "inlet", kind = "fluid_pressure", value = 0 },
]
[[history]]
name = "t_quarter""#,
        )
        .replace("record_every = 100", "record_every = 10");
    let (s, out) = run(&text, "fluid-heat-range", 2);
    for name in ["t_quarter", "t_mid", "t_out", "t_rock"] {
        for t in common::column(&out, name) {
            assert!((283.15 - 1e-9..=323.15 + 1e-9).contains(&t), "{name}: {t}");
        }
    }
    let h = s.heat.expect("heat summary");
    assert!(h.rock_balance.abs() < 1e-10 && h.fluid_balance.abs() < 1e-10, "{h:?}");
    // The cold water reached the far end: the outlet side cooled below 20 °C.
    let t_mid = *common::column(&out, "t_mid").last().expect("row");
    assert!(t_mid < 293.15, "t_mid {t_mid}");
}
