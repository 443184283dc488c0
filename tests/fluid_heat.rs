//! Heat in the fluid and across the fracture walls (issue 10; `physics::fluid_heat`): the fluid
//! temperature along a channel against the closed form, the heat balances of rock and fluid, bitwise
//! results on any subdomain count.

mod common;
use granite::run::{Progress, Simulation};
use granite::scenario;

/// `scenarios/fluid_channel.toml` (its comment says what it is) with its injection rate as `RATE`.
fn channel() -> String {
    let text = std::fs::read_to_string(common::scenario_path("fluid_channel.toml")).expect("fluid_channel.toml");
    let rate = format!("value = {RATE:?}");
    assert!(text.contains(&rate), "the scenario injects at RATE");
    text.replace(&rate, "value = RATE")
}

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
    let text = channel().replace("RATE", &format!("{RATE:e}"));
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
    let text = channel()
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
