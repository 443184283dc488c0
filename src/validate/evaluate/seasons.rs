//! The seasonal store's evaluation (`[reference] problem = "seasons"`, issue 32): the balances, each
//! charge's heat against the injected water's own above the initial temperature, the per-season and
//! per-fracture table, and a figure of the wells' temperatures and the recovery factor.

use super::{balances, sci, summary, Balance, Checks, Evaluation};
use crate::error::{Error, Result};
use crate::io::plot::{Figure, Panel, Series};
use crate::scenario::Scenario;
use std::path::Path;

/// The seasonal store: balances, each charge's heat against the injected water's, and the table.
#[allow(clippy::too_many_arguments)]
pub(super) fn seasons(
    scenario: &Scenario,
    dir: &Path,
    charge: &str,
    rate: f64,
    t_in: f64,
    columns: &[String],
    time: &str,
    c: &mut Checks,
    ev: &mut Evaluation,
) -> Result<()> {
    let s = summary(dir)?;
    balances(c, &s, &[Balance::Fluid, Balance::RockHeat, Balance::FluidHeat])?;
    let list = s["seasons"].as_array().cloned().unwrap_or_default();
    if list.is_empty() {
        return Err(Error::Runtime(format!("{}: summary.json has no seasons", dir.display())));
    }
    let t0 = scenario.thermal.initial_temperature;
    let rho_c = scenario.flow.density * scenario.flow.specific_heat;
    let duration = scenario.stages.iter().find(|st| st.name == charge).and_then(|st| st.duration);
    let gj = |v: f64| format!("{:.4} GJ", v / 1e9);
    for x in &list {
        let f = |k: &str| x[k].as_f64().unwrap_or(f64::NAN);
        let name = x["name"].as_str().unwrap_or("?").to_string();
        if x["stage"] == charge {
            if let Some(d) = duration {
                let exact = rho_c * (t_in - t0) * rate * d;
                c.at_most(
                    "heat",
                    format!("{name}: heat injected above T₀ (relative)"),
                    f("heat_injected") / exact - 1.0,
                    format!("ρ_f c_f (T_in − T₀)·Q·t = {}", gj(exact)),
                    sci,
                );
            }
        }
        let rf = x["recovery_factor"].as_f64().map(|r| format!("{r:.4}")).unwrap_or_else(|| "—".into());
        c.report(
            format!("{name}: heat recovered (recovery factor so far)"),
            format!("{} ({rf})", gj(f("heat_recovered"))),
            format!("of {} injected; {} stored", gj(f("heat_injected")), gj(f("heat_stored"))),
        );
    }
    for fr in s["fractures"].as_array().cloned().unwrap_or_default() {
        let f = |k: &str| fr[k].as_f64().unwrap_or(f64::NAN);
        c.report(
            format!("fracture {}: flow share of the injected water", fr["name"].as_str().unwrap_or("?")),
            format!("{:.4}", f("flow_share")),
            format!("disc {:.1} m², mean aperture {:.3} mm", f("disc_area"), f("mean_aperture") * 1e3),
        );
    }
    let (head, rows) = crate::io::plot::read_csv(&dir.join("history.csv"))?;
    let col = |n: &str| head.iter().position(|h| h == n);
    if let Some(kt) = col(time) {
        let series: Vec<Series> = columns
            .iter()
            .filter_map(|n| col(n).map(|k| (n, k)))
            .map(|(n, k)| {
                Series::line(
                    n,
                    rows.iter().map(|r| (r[kt] / 86400.0, r[k] - 273.15)).filter(|p| p.1.is_finite()).collect(),
                )
            })
            .collect();
        let rf: Vec<(f64, f64)> = list
            .iter()
            .enumerate()
            .filter_map(|(k, x)| x["recovery_factor"].as_f64().map(|r| (k as f64 + 1.0, r)))
            .collect();
        ev.figures.push(Figure {
            file: format!("{}.png", scenario.name),
            panels: vec![
                Panel {
                    log_y: false,
                    title: "fluid temperature at the wells".into(),
                    x: "thermal time (days)".into(),
                    y: "T_f (°C)".into(),
                    series,
                },
                Panel {
                    log_y: false,
                    title: "recovery factor at each season's end".into(),
                    x: "season (summary.json seasons, from 1)".into(),
                    y: "heat recovered / heat injected".into(),
                    series: vec![Series::dots("granite", rf, 100)],
                },
            ],
        });
    }
    Ok(())
}
