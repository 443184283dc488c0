//! `granite validate`: every reference problem run and measured against its independent reference — a
//! closed form (`closed`) or the paper's numbers — over the whole range the run covers, one table of
//! checks (problem, metric, granite, reference, floor, pass), figures, and `docs/validation.md`.
//!
//! A scenario says which reference it is (`[reference]`, `scenario::ReferenceSpec`); [`evaluate`]
//! measures a finished run directory against it, so `granite plot` overlays the same closed forms on
//! any run of such a scenario. The problems and their floors are the table [`PROBLEMS`]; floors come
//! from the issues and README (the paper's accuracy where it gives one), and `--quick` runs coarse
//! variants with the looser floors the tests use.

pub mod closed;
mod evaluate;
mod plots;
pub use plots::plot_run;

pub use evaluate::evaluate;
use evaluate::summary;

use crate::error::{Error, Result};
use crate::io::plot::Figure;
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
// Issue 30: the width floor is Nordgren's exact well width (eq 4.6 is the Perkins–Kern width, reported);
// the length is against Nordgren's exact similarity solution too.
const PKN_FULL: Floors = &[("pressure", 0.10), ("width_nordgren", 0.05), ("length", 0.05), ("balance", 1e-10)];
const PKN_QUICK: Floors = &[("pressure", 0.15), ("width_nordgren", 0.20), ("length", 0.15), ("balance", 1e-10)];
// Issue 30 item 3: in PKN's own regime (L/H about 5.6) every quantity against Nordgren's exact solution.
const PKN_LONG: Floors = &[("pressure_nordgren", 0.05), ("width_nordgren", 0.05), ("length", 0.05), ("balance", 1e-10)];
const PKN_LONG_QUICK: Floors =
    &[("pressure_nordgren", 0.15), ("width_nordgren", 0.15), ("length", 0.15), ("balance", 1e-10)];
// Issue 30 item 4: the radial fracture against the K-vertex, 7 % each (goal 4 %).
const PENNY_K: Floors = &[("radius", 0.07), ("width", 0.07), ("pressure", 0.07), ("balance", 1e-10)];
/// Issue 30's goal for the M-vertex (it asks for a report): 7 % on the radius and the well width.
const PENNY_M: Floors = &[("radius", 0.07), ("width", 0.07), ("balance", 1e-10)];
// The quick variants (0.8 m zones at the fracture, 7 368 zones): guards for CI, not the floors.
// At 0.8 m the toughness run's cohesive zone (K_IC²/f_t² = 2.25 m) is 2.8 zones long, and the crack
// comes out too tough (measured: radius +17.1 %, width +17.9 %, pressure +55.2 %); the viscous one
// +4.3 %, −6.3 %.
const PENNY_K_QUICK: Floors = &[("radius", 0.25), ("width", 0.25), ("pressure", 0.7), ("balance", 1e-10)];
const PENNY_M_QUICK: Floors = &[("radius", 0.1), ("width", 0.1), ("balance", 1e-10)];
const STEADY: Floors = &[("T", 1e-3)];
const STEP: Floors = &[("T", 0.1)];
const CHANNEL: Floors = &[("balance", 1e-10)];
// Issue 32: balances as the other coupled problems; each charge's heat is the injected water's to rounding.
const SEASONS: Floors = &[("balance", 1e-10), ("heat", 1e-9)];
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
    // The coarse resolution of PKN's own regime (every zone size doubled: 1 m along the fracture), beside
    // the file's 0.5 m: the error falls with the zone size. Its quick variant doubles them again.
    Problem {
        scenario: "pkn_long.toml",
        quick: Some(&[
            "name=pkn_long_quick",
            "model.zone_size=8",
            "model.zone_regions.0.zone_size=2",
            "model.zone_regions.1.zone_size=4",
            "stages.0.flow_interval=0.02",
        ]),
        full: Some(&[
            "name=pkn_long_coarse",
            "model.zone_size=4",
            "model.zone_regions.0.zone_size=1",
            "model.zone_regions.1.zone_size=2",
        ]),
        quick_floors: PKN_LONG_QUICK,
        full_floors: PKN_LONG,
    },
    Problem { scenario: "pkn_long.toml", quick: None, full: Some(&[]), quick_floors: NONE, full_floors: PKN_LONG },
    // The radial fracture at the file's 0.2 m and at 0.4 m: how the error moves with the zone size.
    Problem {
        scenario: "penny_toughness.toml",
        quick: Some(&[
            "name=penny_toughness_quick",
            "model.zone_regions.0.zone_size=0.8",
            "model.zone_regions.1.zone_size=2.0",
            "model.zone_size=6",
        ]),
        full: Some(&[
            "name=penny_toughness_coarse",
            "model.zone_regions.0.zone_size=0.4",
            "model.zone_regions.1.zone_size=1.0",
            "model.zone_size=3",
        ]),
        quick_floors: PENNY_K_QUICK,
        full_floors: PENNY_K,
    },
    Problem {
        scenario: "penny_toughness.toml",
        quick: None,
        full: Some(&[]),
        quick_floors: NONE,
        full_floors: PENNY_K,
    },
    // A process zone four times smaller against the radius (f_t = 2 MPa: K_IC²/f_t² = 0.56 m), 0.1 m
    // zones in a fine region of 8.4 m × 8.4 m × ±0.3 m, flow intervals of 2.5 ms (5 ms runs away).
    Problem {
        scenario: "penny_toughness.toml",
        quick: None,
        full: Some(&[
            "name=penny_toughness_small_zone",
            "joints.0.tension=2e6",
            "model.zone_size=1.2",
            "model.zone_regions.0.box=[0, 0, -0.3, 8.4, 8.4, 0.3]",
            "model.zone_regions.0.zone_size=0.1",
            "model.zone_regions.1.box=[0, 0, -1.2, 12, 12, 1.2]",
            "model.zone_regions.1.zone_size=0.3",
            "model.cuts.1.point=[0, 0, 0.3]",
            "model.cuts.2.point=[0, 0, -0.3]",
            "model.cuts.3.point=[0, 0, 1.2]",
            "model.cuts.4.point=[0, 0, -1.2]",
            "model.cuts.5.point=[8.4, 0, 0]",
            "model.cuts.6.point=[12, 0, 0]",
            "model.cuts.7.point=[0, 8.4, 0]",
            "model.cuts.8.point=[0, 12, 0]",
            "stages.0.flow_interval=0.0025",
            "stages.0.record_every=400",
        ]),
        quick_floors: NONE,
        full_floors: PENNY_K,
    },
    // The viscosity-dominated radial fracture, at 0.4 m and at the file's 0.2 m.
    Problem {
        scenario: "penny_viscosity.toml",
        quick: Some(&[
            "name=penny_viscosity_quick",
            "model.zone_regions.0.zone_size=0.8",
            "model.zone_regions.1.zone_size=2.0",
            "model.zone_size=6",
        ]),
        full: Some(&[
            "name=penny_viscosity_coarse",
            "model.zone_regions.0.zone_size=0.4",
            "model.zone_regions.1.zone_size=1.0",
            "model.zone_size=3",
        ]),
        quick_floors: PENNY_M_QUICK,
        full_floors: PENNY_M,
    },
    Problem {
        scenario: "penny_viscosity.toml",
        quick: None,
        full: Some(&[]),
        quick_floors: NONE,
        full_floors: PENNY_M,
    },
    Problem { scenario: "ftes_50c.toml", quick: None, full: Some(&[]), quick_floors: NONE, full_floors: NONE },
    Problem { scenario: "ftes_50c_coulomb.toml", quick: None, full: Some(&[]), quick_floors: NONE, full_floors: NONE },
    Problem { scenario: "ftes_150c.toml", quick: None, full: Some(&[]), quick_floors: NONE, full_floors: NONE },
    Problem {
        scenario: "reservoir_ftes.toml",
        quick: Some(&["model.zone_size=12", "model.zone_regions.0.zone_size=4"]),
        full: Some(&[]),
        quick_floors: SEASONS,
        full_floors: SEASONS,
    },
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
    // Up front, not after hours of runs: the scenario files and the README whose table is filled.
    let missing = chosen.iter().map(|(p, _, _)| opts.scenarios.join(p.scenario)).find(|f| !f.is_file());
    if let Some(f) = missing {
        return Err(Error::Input {
            location: "granite validate".into(),
            message: format!(
                "{} is not there: run it from the granite repository (beside scenarios/ and README.md), or give \
                 --scenarios DIR{}",
                f.display(),
                if opts.readme.is_some() { " and --doc FILE" } else { "" }
            ),
        });
    }
    if let Some(readme) = &opts.readme {
        let text = crate::io::read_regular_text(readme).unwrap_or_default();
        if !(text.contains(README_BEGIN) && text.contains(README_END)) {
            return Err(Error::Input {
                location: "granite validate".into(),
                message: format!(
                    "{} has no {README_BEGIN} … {README_END} block for the table: run it from the granite \
                     repository, or give --doc FILE",
                    readme.display()
                ),
            });
        }
    }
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
    let (sc, src) = crate::scenario::load(&opts.scenarios.join(p.scenario), sets)?;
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
            release_zones: true,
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
    let text = crate::io::read_regular_text(path)?;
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

/// Whether `dir` holds a finished, intact run of exactly `text`: its `scenario.toml` is `text`, and its
/// `summary.json` lists a digest for the scenario and the history (`Summary::outputs`) and every file it
/// lists still has its digest — a history cut or edited since, or a profile truncated, is run again.
fn finished_run_of(dir: &Path, text: &str) -> bool {
    let same = std::fs::metadata(dir.join("scenario.toml")).is_ok_and(|m| m.is_file())
        && std::fs::read_to_string(dir.join("scenario.toml")).is_ok_and(|t| t == text);
    if !same {
        return false;
    }
    let Ok(summary) = evaluate::summary(dir) else { return false };
    let Some(outputs) = summary.get("outputs").and_then(|o| o.as_object()) else { return false };
    if !outputs.contains_key("scenario.toml") || !outputs.contains_key("history.csv") {
        return false;
    }
    outputs.iter().all(|(file, digest)| {
        let safe = !file.contains('/') && !file.contains('\\') && file != ".." && !file.is_empty();
        safe && crate::io::summary::file_digest(&dir.join(file)).is_ok_and(|d| Some(d.as_str()) == digest.as_str())
    })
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
