//! `granite validate`: every reference problem run and measured against its independent reference — a
//! closed form (`closed`) or the paper's numbers — over the whole range the run covers, one table of
//! checks (problem, metric, granite, reference, floor, pass), figures, and `docs/validation.md`.
//!
//! A scenario says which reference it is (`[reference]`, `io::scenario::ReferenceSpec`); [`evaluate`]
//! measures a finished run directory against it, so `granite plot` overlays the same closed forms on
//! any run of such a scenario. The problems and their floors are the table [`PROBLEMS`]; floors come
//! from the issues and README (the paper's accuracy where it gives one), and `--quick` runs coarse
//! variants with the looser floors the tests use.

pub mod closed;

use crate::error::{Error, Result};
use crate::io::plot::{Figure, Panel, Series};
use crate::io::scenario::{ApplyKind, ReferenceSpec, Scenario};
use std::path::Path;

/// One measured quantity against its reference.
#[derive(Clone, Debug)]
pub struct Check {
    /// Problem (the scenario name, or a group of problems).
    pub problem: String,
    /// What is measured, over what.
    pub metric: String,
    /// granite's value, formatted.
    pub granite: String,
    /// The reference (closed form or paper) value or its name.
    pub reference: String,
    /// The floor, formatted; empty when the row only reports.
    pub floor: String,
    /// Whether the floor holds (true for rows that only report).
    pub pass: bool,
}

/// Checks and figures of one run.
#[derive(Clone, Debug, Default)]
pub struct Evaluation {
    /// The checks.
    pub checks: Vec<Check>,
    /// Figures with the closed form overlaid.
    pub figures: Vec<Figure>,
    /// Values other checks across problems use (FTES lengths).
    pub values: Vec<(String, f64)>,
}

/// Floors of one problem, by metric key (see each evaluator); a key not listed only reports.
pub type Floors = &'static [(&'static str, f64)];

fn floor_of(floors: Floors, key: &str) -> Option<f64> {
    floors.iter().find(|f| f.0 == key).map(|f| f.1)
}

struct Checks<'a> {
    problem: &'a str,
    floors: Floors,
    out: Vec<Check>,
}

impl Checks<'_> {
    /// A row `value ≤ floor[key]` (value and floor shown with `fmt`).
    fn at_most(&mut self, key: &str, metric: String, value: f64, reference: String, fmt: fn(f64) -> String) {
        let floor = floor_of(self.floors, key);
        self.bounded(metric, value, floor, reference, fmt);
    }
    /// A row `value ≤ floor` with a floor derived by the evaluator (`None`: report only).
    fn bounded(&mut self, metric: String, value: f64, floor: Option<f64>, reference: String, fmt: fn(f64) -> String) {
        self.out.push(Check {
            problem: self.problem.to_string(),
            metric,
            granite: fmt(value),
            reference,
            floor: floor.map(|f| format!("≤ {}", fmt(f).trim_start_matches('+'))).unwrap_or_default(),
            pass: floor.is_none_or(|f| value.abs() <= f),
        });
    }
    /// A row that holds or not.
    fn holds(&mut self, metric: String, granite: String, reference: String, pass: bool) {
        self.out.push(Check {
            problem: self.problem.to_string(),
            metric,
            granite,
            reference,
            floor: "holds".into(),
            pass,
        });
    }
    /// A row that only reports.
    fn report(&mut self, metric: String, granite: String, reference: String) {
        self.out.push(Check {
            problem: self.problem.to_string(),
            metric,
            granite,
            reference,
            floor: String::new(),
            pass: true,
        });
    }
}

fn pct(v: f64) -> String {
    format!("{:+.2} %", 100.0 * v)
}
fn pct_abs(v: f64) -> String {
    if v == 0.0 {
        "0 (bitwise)".into()
    } else if v.abs() < 1e-5 {
        format!("{:.1e} %", 100.0 * v)
    } else {
        format!("{:.3} %", 100.0 * v)
    }
}
fn sci(v: f64) -> String {
    format!("{v:.1e}")
}
fn kelvin(v: f64) -> String {
    format!("{v:.4} K")
}
fn mpa(v: f64) -> String {
    format!("{:.3} MPa", v / 1e6)
}
fn metres(v: f64) -> String {
    format!("{v:.3} m")
}

fn summary(dir: &Path) -> Result<serde_json::Value> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    serde_json::from_str(&text).map_err(|e| Error::Runtime(format!("{}: {e}", path.display())))
}

fn num(v: &serde_json::Value, at: &str) -> Result<f64> {
    let mut cur = v;
    for k in at.split('.') {
        cur = match k.parse::<usize>() {
            Ok(i) => &cur[i],
            Err(_) => &cur[k],
        };
    }
    cur.as_f64().ok_or_else(|| Error::Runtime(format!("summary.json has no number at {at}")))
}

fn history(dir: &Path) -> Result<(Vec<String>, crate::io::history::Rows)> {
    crate::io::history::read(&dir.join("history.csv"))
}

fn column(head: &[String], name: &str) -> Result<usize> {
    head.iter()
        .position(|h| h == name)
        .ok_or_else(|| Error::Runtime(format!("history.csv has no column '{name}' (the [reference] names it)")))
}

/// Measures the run in `dir` of scenario `sc` against its `[reference]`, with the floors `floors`.
pub fn evaluate(sc: &Scenario, dir: &Path, floors: Floors) -> Result<Evaluation> {
    let Some(reference) = &sc.reference else {
        return Ok(Evaluation::default());
    };
    let mut c = Checks { problem: &sc.name, floors, out: Vec::new() };
    let mut ev = Evaluation::default();
    match reference {
        ReferenceSpec::CohesiveCube { group, normal, opening, stress } => {
            cohesive_cube(sc, dir, group, *normal, opening, stress, &mut c, &mut ev)?
        }
        ReferenceSpec::HollowCylinder { a, b, delta_t } => hollow_cylinder(sc, dir, *a, *b, *delta_t, &mut c, &mut ev)?,
        ReferenceSpec::Pkn { height, rate } => pkn(sc, dir, *height, *rate, &mut c, &mut ev)?,
        ReferenceSpec::FluidChannel { width, rate, t_in, t_rock } => {
            fluid_channel(sc, dir, *width, *rate, *t_in, *t_rock, &mut c, &mut ev)?
        }
        ReferenceSpec::ConductionSteady { length, t0, flux, h, t_ext, at, columns } => {
            let k = sc.rock.conductivity.unwrap_or(f64::NAN);
            let q = match (flux, h, t_ext) {
                (Some(q), _, _) => *q,
                (None, Some(h), Some(te)) => (te - t0) / (length / k + 1.0 / h),
                _ => return Err(Error::Runtime("conduction_steady: give flux, or h and t_ext".into())),
            };
            let exact = move |x: f64, _t: f64| t0 + q * x / k;
            bar(sc, dir, at, columns, &exact, "T = T_0 + q·x/k", "1D steady", &mut c, &mut ev)?
        }
        ReferenceSpec::ConductionStep { t0, delta_t, at, columns } => {
            let kappa = sc.rock.conductivity.unwrap_or(f64::NAN)
                / (sc.rock.density * sc.rock.heat_capacity.unwrap_or(f64::NAN));
            let exact = move |x: f64, t: f64| t0 + delta_t * closed::erfc(x / (2.0 * (kappa * t).sqrt()));
            bar(sc, dir, at, columns, &exact, "T = T_0 + ΔT·erfc(x/(2√(κt)))", "1D transient", &mut c, &mut ev)?
        }
        ReferenceSpec::FtesPaper { lengths, injection, heating, cooling } => {
            ftes(&sc.name, dir, *lengths, injection, heating, cooling, &mut c, &mut ev)?
        }
    }
    ev.checks = c.out;
    Ok(ev)
}

/// The opening imposed on `group` up to each history row: `Σ Δsteps·dt·(v·n)`, with `v` the velocity
/// the stages give the group (a stage that does not name it keeps the last one).
fn imposed_opening(
    sc: &Scenario,
    rows: &crate::io::history::Rows,
    dt: f64,
    group: &str,
    n: [f64; 3],
) -> Result<Vec<f64>> {
    let mut rate = 0.0;
    let mut by_stage = std::collections::HashMap::new();
    for st in &sc.stages {
        for a in st.apply.iter().filter(|a| a.group == group && a.kind == ApplyKind::Velocity) {
            rate = [a.x, a.y, a.z].iter().zip(n).map(|(v, n)| v.unwrap_or(0.0) * n).sum();
        }
        by_stage.insert(st.name.clone(), rate);
    }
    let (mut u, mut step) = (0.0, 0.0);
    let mut out = Vec::with_capacity(rows.len());
    for (vals, stage) in rows {
        let r = by_stage.get(stage).ok_or_else(|| Error::Runtime(format!("history.csv: unknown stage '{stage}'")))?;
        u += (vals[0] - step) * dt * r;
        step = vals[0];
        out.push(u);
    }
    Ok(out)
}

#[allow(clippy::too_many_arguments)]
fn cohesive_cube(
    sc: &Scenario,
    dir: &Path,
    group: &str,
    normal: [f64; 3],
    opening: &str,
    stress: &str,
    c: &mut Checks,
    ev: &mut Evaluation,
) -> Result<()> {
    let s = summary(dir)?;
    let joint = sc.joints.first().ok_or_else(|| Error::Runtime("cohesive_cube: the scenario has no joint".into()))?;
    let ft = joint.tension.unwrap_or(f64::NAN);
    let (kn, up, uc) = (num(&s, "joints.0.kn")?, num(&s, "joints.0.u_p")?, num(&s, "joints.0.u_c")?);
    let mut law = closed::CohesivePath::new(kn, ft, up, uc, joint.c1.unwrap_or(3.0), joint.c2.unwrap_or(8.0));
    let (head, rows) = history(dir)?;
    let (iu, is) = (column(&head, opening)?, column(&head, stress)?);
    let imposed = imposed_opening(sc, &rows, num(&s, "timestep")?, group, normal)?;
    let (mut worst_s, mut worst_u) = (0.0f64, 0.0f64);
    let mut curve = Vec::with_capacity(rows.len());
    for ((vals, _), &u) in rows.iter().zip(&imposed) {
        let law_s = law.stress(u);
        worst_s = worst_s.max((vals[is] - law_s).abs());
        worst_u = worst_u.max((vals[iu] - u).abs());
        curve.push((u, law_s));
    }
    let (lo, hi) = imposed.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &u| (a.min(u), b.max(u)));
    let over = format!("{} rows, imposed opening {:.2}…{:.2} u_p", rows.len(), lo / up, hi / up);
    c.at_most(
        "stress",
        format!("σ_n vs the law along the imposed opening, max |Δ|/f_t ({over})"),
        worst_s / ft,
        "SPEC.md law, closed form".into(),
        pct_abs,
    );
    c.at_most(
        "opening",
        "recorded u_n vs the imposed opening, max |Δ|/u_p".into(),
        worst_u / up,
        "imposed".into(),
        pct_abs,
    );
    c.holds(
        "the path visits compression and reopening past u_c".into(),
        format!("{:.2}…{:.2} u_p", lo / up, hi / up),
        format!("u_c = {:.2} u_p", uc / up),
        lo < 0.0 && hi > uc,
    );
    let recorded = rows.iter().map(|(v, _)| (v[iu] * 1e6, v[is] / 1e6)).collect();
    ev.figures.push(Figure {
        file: format!("{}.png", sc.name),
        panels: vec![Panel {
            title: format!("{}: joint stress vs opening", sc.name),
            x: "opening u_n (µm)".into(),
            y: "normal stress σ_n (MPa)".into(),
            series: vec![
                Series::line(
                    "cohesive law (SPEC.md) along the imposed opening",
                    curve.iter().map(|p| (p.0 * 1e6, p.1 / 1e6)).collect(),
                ),
                Series::dots("granite", recorded, 600),
            ],
        }],
    });
    Ok(())
}

fn hollow_cylinder(
    sc: &Scenario,
    dir: &Path,
    a: f64,
    b: f64,
    ta: f64,
    c: &mut Checks,
    ev: &mut Evaluation,
) -> Result<()> {
    let (e, nu, alpha) = (sc.rock.young, sc.rock.poisson, sc.rock.expansion);
    let (head, rows) = crate::io::plot::read_csv(&dir.join("profile.csv"))?;
    if head.len() != 5 || rows.is_empty() {
        return Err(Error::Runtime(format!(
            "{}: expected r,T,sigma_r,sigma_theta,sigma_z rows",
            dir.join("profile.csv").display()
        )));
    }
    let mut worst = [0.0f64; 4];
    for r in &rows {
        let ex = closed::hollow_cylinder(r[0], a, b, ta, e, nu, alpha);
        for i in 0..4 {
            worst[i] = worst[i].max((r[i + 1] - ex[i]).abs());
        }
    }
    let over = format!("{} rows, r = {:.3}…{:.3} m", rows.len(), rows[0][0], rows[rows.len() - 1][0]);
    c.at_most("T", format!("T, max |Δ| ({over})"), worst[0], "eq 4.1".into(), kelvin);
    for (i, (key, name, eq)) in
        [("sigma_r", "σ_r", "eq 4.2"), ("sigma_theta", "σ_θ", "eq 4.3"), ("sigma_z", "σ_z", "eq 4.4 corrected")]
            .iter()
            .enumerate()
    {
        c.at_most(
            key,
            format!("{name}, max |Δ| ({over})"),
            worst[i + 1],
            format!("{eq} (paper: σ_r < 0.13, σ_θ < 0.10 MPa)"),
            mpa,
        );
    }
    let fine: Vec<f64> = (0..=200).map(|k| a + (b - a) * k as f64 / 200.0).collect();
    let names =
        [("T", "T − T_b (K)", 1.0), ("σ_r", "σ_r (MPa)", 1e-6), ("σ_θ", "σ_θ (MPa)", 1e-6), ("σ_z", "σ_z (MPa)", 1e-6)];
    let panels = names
        .iter()
        .enumerate()
        .map(|(i, (title, y, scale))| Panel {
            title: title.to_string(),
            x: "r (m)".into(),
            y: y.to_string(),
            series: vec![
                Series::line(
                    "closed form",
                    fine.iter().map(|&r| (r, closed::hollow_cylinder(r, a, b, ta, e, nu, alpha)[i] * scale)).collect(),
                ),
                Series::dots("granite", rows.iter().map(|r| (r[0], r[i + 1] * scale)).collect(), 2000),
            ],
        })
        .collect();
    ev.figures.push(Figure { file: format!("{}.png", sc.name), panels });
    Ok(())
}

fn pkn(sc: &Scenario, dir: &Path, h: f64, q: f64, c: &mut Checks, ev: &mut Evaluation) -> Result<()> {
    let (e, nu, eta) = (sc.rock.young, sc.rock.poisson, sc.flow.viscosity);
    let (head, rows) = history(dir)?;
    let last = rows.last().ok_or_else(|| Error::Runtime("history.csv has no rows".into()))?;
    let get = |n: &str| column(&head, n).map(|i| last.0[i]);
    let confining = sc.output.fracture_profile.as_ref().map(|f| f.confining_stress).unwrap_or(0.0);
    let (l, p, w, t) = (get("length")?, get("p_well")? - confining, get("b_well")?, get("t_flow")?);
    let (ln, pn, wn) = closed::pkn(e, nu, eta, h, q, l, t);
    let at = format!("at the well, t = {t:.0} s, L = {l:.2} m");
    c.at_most(
        "pressure",
        format!("net pressure {at}"),
        p / pn - 1.0,
        format!("eq 4.5: {:.4} MPa (paper's error 12.3 %)", pn / 1e6),
        pct,
    );
    c.at_most(
        "width",
        format!("width {at}"),
        w / wn - 1.0,
        format!("eq 4.6: {:.3} mm (paper's error 3.8 %)", wn * 1e3),
        pct,
    );
    c.at_most("length", format!("length at t = {t:.0} s"), l / ln - 1.0, format!("Nordgren: {ln:.2} m"), pct);
    let s = summary(dir)?;
    c.at_most("balance", "fluid volume balance (relative)".into(), num(&s, "flow.balance")?, "0".into(), sci);
    if let Ok((_, fr)) = crate::io::plot::read_csv(&dir.join("fracture.csv")) {
        let shape = |x: f64| if x < l { (1.0 - x / l).powf(0.25) } else { 0.0 };
        let xs: Vec<f64> = (0..=200).map(|k| l * k as f64 / 200.0).collect();
        ev.figures.push(Figure {
            file: format!("{}.png", sc.name),
            panels: vec![
                Panel {
                    title: "width along the fracture".into(),
                    x: "distance from the well (m)".into(),
                    y: "width (mm)".into(),
                    series: vec![
                        Series::line(
                            "eq 4.6 at the simulated length",
                            xs.iter().map(|&x| (x, wn * shape(x) * 1e3)).collect(),
                        ),
                        Series::dots("granite", fr.iter().map(|r| (r[0], r[1] * 1e3)).collect(), 2000),
                    ],
                },
                Panel {
                    title: "net pressure along the fracture".into(),
                    x: "distance from the well (m)".into(),
                    y: "net pressure (MPa)".into(),
                    series: vec![
                        Series::line(
                            "eq 4.5 at the simulated length",
                            xs.iter().map(|&x| (x, pn * shape(x) / 1e6)).collect(),
                        ),
                        Series::dots("granite", fr.iter().map(|r| (r[0], (r[2] - confining) / 1e6)).collect(), 2000),
                    ],
                },
            ],
        });
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn fluid_channel(
    sc: &Scenario,
    dir: &Path,
    w: f64,
    q: f64,
    t_in: f64,
    t_rock: f64,
    c: &mut Checks,
    ev: &mut Evaluation,
) -> Result<()> {
    let rho_c = sc.flow.density * sc.flow.specific_heat;
    let hx = sc.flow.heat_transfer;
    let (_, rows) = crate::io::plot::read_csv(&dir.join("fracture.csv"))?;
    if rows.is_empty() {
        return Err(Error::Runtime("fluid_channel: fracture.csv has no rows".into()));
    }
    let worst =
        rows.iter().map(|r| (r[3] - closed::channel(r[0], t_in, t_rock, hx, w, rho_c, q)).abs()).fold(0.0, f64::max);
    let span = rows[rows.len() - 1][0] - rows[0][0];
    let over = format!("{} nodes, x = {:.2}…{:.2} m", rows.len(), rows[0][0], rows[0][0] + span);
    // First-order upwind: a node holds the mean over its cell, so against the pointwise solution its
    // error is about Δx/2 times the gradient, at most Δx/(2ℓ) of the excess (ℓ the decay length).
    let decay = rho_c * q / (2.0 * hx * w);
    let dx = if rows.len() > 1 { span / (rows.len() - 1) as f64 } else { f64::NAN };
    c.bounded(
        format!("T_f, max |Δ|/(T_in − T_s) ({over}; floor Δx/(2ℓ), the first-order upwind bound, ℓ = {decay:.2} m)"),
        worst / (t_in - t_rock),
        Some(dx / (2.0 * decay)),
        "exponential decay".into(),
        pct_abs,
    );
    let s = summary(dir)?;
    c.at_most("balance", "rock heat balance (relative)".into(), num(&s, "heat.rock_balance")?, "0".into(), sci);
    c.at_most("balance", "fluid heat balance (relative)".into(), num(&s, "heat.fluid_balance")?, "0".into(), sci);
    let x1 = rows[0][0] + span;
    ev.figures.push(Figure {
        file: format!("{}.png", sc.name),
        panels: vec![Panel {
            title: "fluid temperature along the channel".into(),
            x: "x (m)".into(),
            y: "T_f (K)".into(),
            series: vec![
                Series::line(
                    "closed form",
                    (0..=100)
                        .map(|k| x1 * k as f64 / 100.0)
                        .map(|x| (x, closed::channel(x, t_in, t_rock, hx, w, rho_c, q)))
                        .collect(),
                ),
                Series::dots("granite", rows.iter().map(|r| (r[0], r[3])).collect(), 2000),
            ],
        }],
    });
    Ok(())
}

/// Temperatures along a bar (history `columns` at positions `at`, last row) against `exact(x, t)` at
/// the run's thermal time.
#[allow(clippy::too_many_arguments)]
fn bar(
    sc: &Scenario,
    dir: &Path,
    at: &[f64],
    columns: &[String],
    exact: &dyn Fn(f64, f64) -> f64,
    formula: &str,
    what: &str,
    c: &mut Checks,
    ev: &mut Evaluation,
) -> Result<()> {
    if at.len() != columns.len() || at.is_empty() {
        return Err(Error::Runtime(format!("{}: [reference] needs as many `at` as `columns`", sc.name)));
    }
    let (head, rows) = history(dir)?;
    let last = rows.last().ok_or_else(|| Error::Runtime("history.csv has no rows".into()))?;
    let t = num(&summary(dir)?, "thermal_time")?;
    let mut worst: f64 = 0.0;
    let mut pts = Vec::new();
    for (x, col) in at.iter().zip(columns) {
        let v = last.0[column(&head, col)?];
        worst = worst.max((v - exact(*x, t)).abs());
        pts.push((*x, v));
    }
    let over = format!("{} points, x = {}…{} m, t = {t:.0} s", at.len(), at[0], at[at.len() - 1]);
    c.at_most("T", format!("T, max |Δ| ({over})"), worst, formula.into(), kelvin_fine);
    let x1 = at.iter().copied().fold(0.0, f64::max);
    ev.figures.push(Figure {
        file: format!("{}.png", sc.name),
        panels: vec![Panel {
            title: format!("{what}: temperature along the bar"),
            x: "x (m)".into(),
            y: "T (K)".into(),
            series: vec![
                Series::line(
                    "closed form",
                    (0..=200).map(|k| x1 * k as f64 / 200.0).map(|x| (x, exact(x, t))).collect(),
                ),
                Series::dots("granite", pts, 100),
            ],
        }],
    });
    Ok(())
}

fn kelvin_fine(v: f64) -> String {
    format!("{v:.1e} K")
}

#[allow(clippy::too_many_arguments)]
fn ftes(
    name: &str,
    dir: &Path,
    paper: [f64; 3],
    injection: &str,
    heating: &str,
    cooling: &str,
    c: &mut Checks,
    ev: &mut Evaluation,
) -> Result<()> {
    let s = summary(dir)?;
    let stages = s["stages"].as_array().cloned().unwrap_or_default();
    let length = |st: &serde_json::Value| st["end"]["fracture_length"].as_f64();
    let l_inj = stages.iter().rev().find(|st| st["name"] == injection).and_then(length);
    let l_h1 = stages.iter().find(|st| st["name"] == heating).and_then(length);
    let l_end = stages.last().and_then(length);
    let (Some(l_inj), Some(l_h1), Some(l_end)) = (l_inj, l_h1, l_end) else {
        return Err(Error::Runtime(format!("{}: no fracture lengths at the stage ends", dir.display())));
    };
    c.report("length after injection (calibrated)".into(), metres(l_inj), format!("paper {:.3} m", paper[0]));
    c.report(
        "length after the first heating".into(),
        format!("{} ({})", metres(l_h1), pct(l_h1 / paper[1] - 1.0)),
        format!("paper {:.3} m (goal ±10 %)", paper[1]),
    );
    c.report(
        "length after four cycles".into(),
        format!("{} ({})", metres(l_end), pct(l_end / paper[2] - 1.0)),
        format!("paper {:.3} m (goal ±10 %)", paper[2]),
    );
    c.holds(
        "the first heating extends the fracture".into(),
        format!("{} → {}", metres(l_inj), metres(l_h1)),
        format!("paper {:.3} → {:.3} m", paper[0], paper[1]),
        l_h1 > l_inj,
    );
    // Coolings change little: no cooling phase extends the fracture by more than 0.05 m.
    let mut worst: f64 = 0.0;
    let mut prev = None;
    for st in &stages {
        let l = length(st);
        if st["name"] == cooling {
            if let (Some(a), Some(b)) = (prev, l) {
                worst = worst.max(b - a);
            }
        }
        prev = l;
    }
    c.holds(
        "the coolings extend the fracture little (< 0.05 m each)".into(),
        format!("largest {}", metres(worst)),
        "paper: little".into(),
        worst < 0.05,
    );
    // The phase table as a figure: granite's length at every stage end, the paper's three.
    let idx = |pred: &dyn Fn(&serde_json::Value) -> bool| stages.iter().position(pred).map(|k| k as f64 + 1.0);
    let i_inj = stages.iter().rposition(|st| st["name"] == injection).map(|k| k as f64 + 1.0);
    let i_h1 = idx(&|st| st["name"] == heating);
    let i_end = Some(stages.len() as f64);
    let paper_pts: Vec<(f64, f64)> =
        [i_inj, i_h1, i_end].iter().zip(paper).filter_map(|(i, l)| i.map(|i| (i, l))).collect();
    let ours: Vec<(f64, f64)> =
        stages.iter().enumerate().filter_map(|(k, st)| length(st).map(|l| (k as f64 + 1.0, l))).collect();
    ev.figures.push(Figure {
        file: format!("{name}.png"),
        panels: vec![Panel {
            title: "fracture length at the end of each phase".into(),
            x: "schedule entry (summary.json stages, from 1)".into(),
            y: "fracture length (m)".into(),
            series: vec![Series::line("granite", ours), Series::dots("paper", paper_pts, 10)],
        }],
    });
    ev.values.push(("growth_first_heating".into(), l_h1 - l_inj));
    ev.values.push(("growth_after_first".into(), l_end - l_h1));
    ev.values.push(("length_end".into(), l_end));
    Ok(())
}

/// How one reference problem is run.
#[derive(Clone, Copy, Debug)]
pub struct Problem {
    /// Scenario file under the scenarios directory.
    pub scenario: &'static str,
    /// Overrides of the quick variant (`None`: not in `--quick`).
    pub quick: Option<&'static [&'static str]>,
    /// Overrides of the full run (`None`: only in `--quick`).
    pub full: Option<&'static [&'static str]>,
    /// Floors of the quick variant.
    pub quick_floors: Floors,
    /// Floors of the full run.
    pub full_floors: Floors,
}

const CUBE_RIGID: Floors = &[("stress", 1e-3), ("opening", 1e-3)];
const CUBE: Floors = &[("stress", 1e-2), ("opening", 1e-3)];
const CYLINDER: Floors = &[("T", 0.05), ("sigma_r", 0.10e6), ("sigma_theta", 0.10e6), ("sigma_z", 0.10e6)];
const PKN_FULL: Floors = &[("pressure", 0.10), ("width", 0.035), ("length", 0.05), ("balance", 1e-10)];
const PKN_QUICK: Floors = &[("pressure", 0.15), ("width", 0.20), ("length", 0.15), ("balance", 1e-10)];
const STEADY: Floors = &[("T", 1e-3)];
const STEP: Floors = &[("T", 0.1)];
const CHANNEL: Floors = &[("balance", 1e-10)];
const NONE: Floors = &[];

/// The reference problems, in the order of the table.
pub const PROBLEMS: &[Problem] = &[
    Problem {
        scenario: "cube_tension_rigid.toml",
        quick: Some(&[]),
        full: Some(&[]),
        quick_floors: CUBE_RIGID,
        full_floors: CUBE_RIGID,
    },
    Problem { scenario: "cube_tension.toml", quick: Some(&[]), full: Some(&[]), quick_floors: CUBE, full_floors: CUBE },
    Problem {
        scenario: "hollow_cylinder_tm.toml",
        quick: Some(&["model.zone_size=0.06", "output.profile.bins=10"]),
        full: Some(&[]),
        quick_floors: CYLINDER,
        full_floors: CYLINDER,
    },
    Problem {
        scenario: "conduction_flux.toml",
        quick: Some(&[]),
        full: Some(&[]),
        quick_floors: STEADY,
        full_floors: STEADY,
    },
    Problem {
        scenario: "conduction_convection.toml",
        quick: Some(&[]),
        full: Some(&[]),
        quick_floors: STEADY,
        full_floors: STEADY,
    },
    Problem {
        scenario: "conduction_step.toml",
        quick: Some(&[]),
        full: Some(&[]),
        quick_floors: STEP,
        full_floors: STEP,
    },
    Problem {
        scenario: "fluid_channel.toml",
        quick: Some(&[]),
        full: Some(&[]),
        quick_floors: CHANNEL,
        full_floors: CHANNEL,
    },
    Problem {
        scenario: "pkn.toml",
        quick: Some(&["model.zone_size=8", "model.zone_regions.0.zone_size=2", "stages.0.flow_interval=0.02"]),
        full: Some(&[]),
        quick_floors: PKN_QUICK,
        full_floors: PKN_FULL,
    },
    Problem {
        scenario: "pkn_coulomb.toml",
        quick: None,
        full: Some(&[]),
        quick_floors: PKN_FULL,
        full_floors: PKN_FULL,
    },
    Problem { scenario: "ftes_50c.toml", quick: None, full: Some(&[]), quick_floors: NONE, full_floors: NONE },
    Problem { scenario: "ftes_50c_coulomb.toml", quick: None, full: Some(&[]), quick_floors: NONE, full_floors: NONE },
    Problem { scenario: "ftes_150c.toml", quick: None, full: Some(&[]), quick_floors: NONE, full_floors: NONE },
];

/// The checks across the FTES scenarios (SPEC.md problem 4's trends), from their `values`.
pub fn ftes_trends(results: &[(String, Evaluation)]) -> Vec<Check> {
    let get = |name: &str, key: &str| {
        results.iter().find(|r| r.0 == name).and_then(|r| r.1.values.iter().find(|v| v.0 == key)).map(|v| v.1)
    };
    let mut out = Vec::new();
    let row = |metric: &str, granite: String, reference: &str, pass: bool| Check {
        problem: "FTES trends".into(),
        metric: metric.into(),
        granite,
        reference: reference.into(),
        floor: "holds".into(),
        pass,
    };
    if let (Some(hot), Some(warm)) = (get("ftes_150c", "growth_first_heating"), get("ftes_50c", "growth_first_heating"))
    {
        out.push(row(
            "150 °C extends the fracture more than 50 °C in the first heating",
            format!("{hot:+.3} m vs {warm:+.3} m"),
            "paper +0.237 m vs +0.084 m",
            hot > warm,
        ));
    }
    if let (Some(coh), Some(cou)) =
        (get("ftes_50c", "growth_after_first"), get("ftes_50c_coulomb", "growth_after_first"))
    {
        out.push(row(
            "cohesive grows more than Coulomb after the first heating (50 °C)",
            format!("{coh:+.3} m vs {cou:+.3} m"),
            "paper +0.018 m vs +0.006 m",
            coh > cou,
        ));
    }
    out
}

/// The table as Markdown.
pub fn markdown(checks: &[Check]) -> String {
    let mut s = String::from("| problem | metric | granite | reference | floor | pass |\n|---|---|---|---|---|---|\n");
    for c in checks {
        let pass = if c.floor.is_empty() {
            "—"
        } else if c.pass {
            "yes"
        } else {
            "**no**"
        };
        let cells = [&c.problem, &c.metric, &c.granite, &c.reference, &c.floor].map(|t| t.replace('|', "\\|"));
        s.push_str(&format!("| {} | {} | {} | {} | {} | {pass} |\n", cells[0], cells[1], cells[2], cells[3], cells[4]));
    }
    s
}

/// How `granite validate` runs.
#[derive(Clone, Debug)]
pub struct Options {
    /// Directory of the scenario files.
    pub scenarios: std::path::PathBuf,
    /// Runs go to `out/<scenario name>/`.
    pub out: std::path::PathBuf,
    /// The Markdown table is written here, the figures into `validation/` beside it.
    pub doc: std::path::PathBuf,
    /// Coarse variants and their floors.
    pub quick: bool,
    /// Subdomains per run.
    pub threads: usize,
    /// A README whose block between `<!-- validation begin -->` and `<!-- validation end -->` becomes the
    /// table.
    pub readme: Option<std::path::PathBuf>,
    /// Measure runs already in `out` again instead of repeating them, where a run finished there
    /// (`summary.json`) with the same scenario text (`scenario.toml`).
    pub reuse: bool,
    /// A line on stderr as each problem starts (a terminal); the line as each ends is always written.
    pub progress: bool,
}

/// Runs every problem of the variant, writes the table and figures, and returns the checks.
pub fn run(opts: &Options) -> Result<Vec<Check>> {
    let chosen: Vec<(&Problem, &[&str], Floors)> = PROBLEMS
        .iter()
        .filter_map(|p| {
            let sets = if opts.quick { p.quick } else { p.full }?;
            Some((p, sets, if opts.quick { p.quick_floors } else { p.full_floors }))
        })
        .collect();
    let fig_dir = opts.doc.parent().unwrap_or(Path::new(".")).join("validation");
    let mut checks = Vec::new();
    let mut results = Vec::new();
    let mut runs = Vec::new();
    let start = std::time::Instant::now();
    for (k, (p, sets, floors)) in chosen.iter().enumerate() {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let at = format!("validate [{}/{}] {}", k + 1, chosen.len(), p.scenario);
        if opts.progress {
            eprintln!("{at} …");
        }
        // A problem whose run fails is a failed row, and the others still run.
        let (name, ev, seconds, reused) = match run_problem(opts, p, &sets, floors) {
            Ok(done) => done,
            Err(e) => {
                eprintln!("{at}: the run failed: {e}");
                checks.push(Check {
                    problem: p.scenario.trim_end_matches(".toml").to_string(),
                    metric: "the run completes".into(),
                    granite: format!("failed: {e}"),
                    reference: "—".into(),
                    floor: "holds".into(),
                    pass: false,
                });
                continue;
            }
        };
        for f in &ev.figures {
            crate::io::plot::write(&fig_dir, f)?;
        }
        let failed = ev.checks.iter().filter(|c| !c.pass).count();
        eprintln!("{at}: {} checks, {failed} below their floor, {seconds:.1} s", ev.checks.len());
        checks.extend(ev.checks.iter().cloned());
        let figures = ev.figures.iter().map(|f| f.file.clone()).collect::<Vec<_>>();
        runs.push((name.clone(), p.scenario, sets.join(" "), seconds, reused, figures));
        results.push((name, ev));
    }
    checks.extend(ftes_trends(&results));
    let text = document(opts, &checks, &runs, start.elapsed().as_secs_f64());
    if let Some(d) = opts.doc.parent() {
        std::fs::create_dir_all(d).map_err(|e| Error::io(d, e))?;
    }
    std::fs::write(&opts.doc, text).map_err(|e| Error::io(&opts.doc, e))?;
    if let Some(readme) = &opts.readme {
        replace_block(readme, &markdown(&checks))?;
    }
    Ok(checks)
}

/// Runs (or, with `reuse`, finds) one problem and measures it: its scenario name, evaluation, wall
/// seconds and whether the run was reused.
fn run_problem(
    opts: &Options,
    p: &Problem,
    sets: &[String],
    floors: Floors,
) -> Result<(String, Evaluation, f64, bool)> {
    use crate::run::{CheckpointPolicy, Progress, RunOptions, Simulation};
    let (sc, src) = crate::io::scenario::load(&opts.scenarios.join(p.scenario), sets)?;
    let dir = opts.out.join(&sc.name);
    let t0 = std::time::Instant::now();
    let reused = opts.reuse && finished_run_of(&dir, &src.text);
    let seconds = if reused {
        summary(&dir).ok().and_then(|s| s["wall_seconds"].as_f64()).unwrap_or(f64::NAN)
    } else {
        let mut sim = Simulation::new(sc.clone(), &src)?;
        let ro = RunOptions {
            progress: Progress::Off,
            checkpoints: CheckpointPolicy::none(),
            ..RunOptions::threads(opts.threads)
        };
        sim.run_with(&dir, &ro)?;
        t0.elapsed().as_secs_f64()
    };
    let ev = evaluate(&sc, &dir, floors)?;
    Ok((sc.name, ev, seconds, reused))
}

/// Marks of the README block the table fills.
pub const README_BEGIN: &str = "<!-- validation begin -->";
/// See [`README_BEGIN`].
pub const README_END: &str = "<!-- validation end -->";

/// Replaces the block between the marks in `path` by `table`; a file without both marks is refused.
fn replace_block(path: &Path, table: &str) -> Result<()> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let (Some(a), Some(b)) = (text.find(README_BEGIN), text.find(README_END)) else {
        return Err(Error::Runtime(format!(
            "{}: no {README_BEGIN} … {README_END} block for the table",
            path.display()
        )));
    };
    if b < a {
        return Err(Error::Runtime(format!("{}: {README_END} before {README_BEGIN}", path.display())));
    }
    let new = format!("{}{README_BEGIN}\n{table}{}", &text[..a], &text[b..]);
    std::fs::write(path, new).map_err(|e| Error::io(path, e))
}

/// Whether `dir` holds a finished run of exactly `text` (its `scenario.toml`, and a `summary.json`
/// written after its last step).
fn finished_run_of(dir: &Path, text: &str) -> bool {
    let same = std::fs::read_to_string(dir.join("scenario.toml")).is_ok_and(|t| t == text);
    let done = match (std::fs::metadata(dir.join("summary.json")), std::fs::metadata(dir.join("scenario.toml"))) {
        (Ok(s), Ok(t)) => s.modified().ok() >= t.modified().ok(),
        _ => false,
    };
    same && done
}

/// Name, scenario file, overrides, wall seconds, reused, figure files.
type RunRecord<'a> = (String, &'a str, String, f64, bool, Vec<String>);

fn document(opts: &Options, checks: &[Check], runs: &[RunRecord], seconds: f64) -> String {
    let failed = checks.iter().filter(|c| !c.pass).count();
    let mut s = format!(
        "# Validation\n\nGenerated by `granite validate{}` (granite {}, {} subdomain(s), {:.0} s for this invocation). Every reference problem \
         is run and measured against an independent reference — a closed form (`src/validate/closed.rs`, written \
         from SPEC.md) or the paper's numbers — over the whole range the run covers (the metric says over what). \
         A floor is what the issue or the paper asks for; rows without one only report. {} of {} checks below \
         their floor.\n\n",
        if opts.quick { " --quick" } else { "" },
        env!("CARGO_PKG_VERSION"),
        opts.threads,
        seconds,
        failed,
        checks.iter().filter(|c| !c.floor.is_empty()).count(),
    );
    s.push_str(&markdown(checks));
    s.push_str("\n## Runs\n\n| problem | scenario | overrides | wall time |\n|---|---|---|---|\n");
    for (name, file, sets, secs, reused, _) in runs {
        let sets = if sets.is_empty() { "—".to_string() } else { format!("`{sets}`") };
        let note = if *reused { " (an earlier run, measured again: `--reuse`)" } else { "" };
        s.push_str(&format!("| {name} | `scenarios/{file}` | {sets} | {secs:.1} s{note} |\n"));
    }
    s.push_str("\n## Figures\n\nThe run's values as dots and the closed form as a line; for FTES, granite's length at every stage end as a line and the paper's three lengths as dots.\n\n");
    for (name, _, _, _, _, figs) in runs {
        for f in figs {
            s.push_str(&format!("### {name}\n\n![{name}](validation/{f})\n\n"));
        }
    }
    s
}
