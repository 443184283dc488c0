//! `granite fos`: the factor of safety by strength reduction, as 3DEC, UDEC and FLAC compute it. For a
//! trial factor F every joint definition (and every strength a stage sets, `stages.N.joints`) has
//!
//! - tan φ and tan φ_res divided by F (the angles become `atan(tan φ / F)`),
//! - the cohesion c, the residual cohesion c_res and the tensile strength f_t divided by F,
//!
//! and the scenario's whole schedule is run. The trial is **stable** when every stage run `until` a
//! ratio reached it within its `max_steps`; otherwise (the model found no equilibrium) it is not. The
//! factor is bracketed — from F = 1 doubled or halved until the outcome changes (1/64 to 64) — then
//! bisected until the bracket is at most `tolerance` wide; the factor reported is the bracket's middle.
//!
//! Each trial runs into `DIR/F=<factor>/`; `DIR/fos.csv` lists them in the order run:
//! `factor,stable,stopped_at,steps,ratio,dir` (`ratio`: the last until-stage's last unbalanced-force
//! ratio). A scenario without a stage run `until` a ratio has nothing to decide stability by and is
//! refused.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// What to compute.
#[derive(Clone, Debug)]
pub struct FosOptions {
    /// Scenario file.
    pub scenario: PathBuf,
    /// Directory of the trial runs and `fos.csv`.
    pub out: PathBuf,
    /// `--set` overrides applied to every trial (before the reduction).
    pub sets: Vec<String>,
    /// Subdomains per trial.
    pub threads: usize,
    /// Width of the final bracket (absolute, in F), > 0.
    pub tolerance: f64,
    /// A line on stderr per trial.
    pub progress: bool,
}

/// One trial.
#[derive(Clone, Debug)]
pub struct Trial {
    /// The factor F.
    pub factor: f64,
    /// Every until-stage reached its ratio.
    pub stable: bool,
    /// The until-stage that did not (empty when stable).
    pub stopped_at: String,
    /// Steps of the run.
    pub steps: u64,
    /// The last until-stage's last ratio.
    pub ratio: f64,
    /// The trial's directory.
    pub dir: PathBuf,
}

/// The result: the bracket `[stable, unstable]` and the trials.
#[derive(Clone, Debug)]
pub struct Fos {
    /// The largest factor found stable.
    pub stable: f64,
    /// The smallest factor found unstable.
    pub unstable: f64,
    /// Every trial, in the order run.
    pub trials: Vec<Trial>,
}

impl Fos {
    /// The factor of safety: the bracket's middle.
    pub fn factor(&self) -> f64 {
        0.5 * (self.stable + self.unstable)
    }
}

/// The `--set` overrides that divide every joint strength of `scenario` by `f` (the module doc says
/// which), in shortest round-trip form.
pub fn reduction(scenario: &crate::scenario::Scenario, f: f64) -> Vec<String> {
    let angle = |phi: f64| (phi.to_radians().tan() / f).atan().to_degrees();
    let mut sets = Vec::new();
    let mut push = |key: String, v: Option<f64>, reduce: &dyn Fn(f64) -> f64| {
        if let Some(v) = v {
            sets.push(format!("{key}={:?}", reduce(v)));
        }
    };
    for (i, j) in scenario.joints.iter().enumerate() {
        let s = j.law.slip();
        push(format!("joints.{i}.friction"), s.friction, &angle);
        push(format!("joints.{i}.friction_res"), s.friction_res, &angle);
        push(format!("joints.{i}.cohesion"), s.cohesion, &|c| c / f);
        push(format!("joints.{i}.cohesion_res"), Some(s.cohesion_res), &|c| c / f);
        push(format!("joints.{i}.tension"), s.tension, &|t| t / f);
    }
    for (i, st) in scenario.stages.iter().enumerate() {
        for (k, c) in st.joints.iter().enumerate() {
            let at = format!("stages.{i}.joints.{k}");
            push(format!("{at}.friction"), c.friction, &angle);
            push(format!("{at}.friction_res"), c.friction_res, &angle);
            push(format!("{at}.cohesion"), c.cohesion, &|x| x / f);
            push(format!("{at}.cohesion_res"), c.cohesion_res, &|x| x / f);
            push(format!("{at}.tension"), c.tension, &|x| x / f);
        }
    }
    sets
}

/// One trial at factor `f` into `out/F=<f>/`, the strengths of `base` (the scenario with `opts.sets`)
/// divided by it.
fn trial(opts: &FosOptions, base: &crate::scenario::Scenario, f: f64) -> Result<Trial> {
    use super::{CheckpointPolicy, Progress, RunOptions, Simulation};
    let mut sets = opts.sets.clone();
    sets.extend(reduction(base, f));
    let (scenario, src) = crate::scenario::load(&opts.scenario, &sets)?;
    let dir = opts.out.join(format!("F={f}"));
    let t0 = std::time::Instant::now();
    let mut sim = Simulation::new(scenario, &src)?;
    let ro = RunOptions {
        progress: Progress::Off,
        checkpoints: CheckpointPolicy::none(),
        limit_warnings: false,
        release_zones: true,
        ..RunOptions::threads(opts.threads)
    };
    let s = sim.run_with(&dir, &ro)?;
    let until: Vec<&crate::io::summary::StageSummary> = s
        .stages
        .iter()
        .filter(|st| sim.scenario.stages.iter().any(|sp| sp.name == st.name && sp.until.is_some()))
        .collect();
    let failed = until.iter().find(|st| st.ended_by == "max_steps");
    let t = Trial {
        factor: f,
        stable: failed.is_none() && s.stopped_at.is_none(),
        stopped_at: failed.map(|st| st.name.clone()).unwrap_or_default(),
        steps: s.steps,
        ratio: until.last().map(|st| st.ratio).unwrap_or(f64::NAN),
        dir,
    };
    if opts.progress {
        eprintln!(
            "fos: F = {f}: {} ({} steps, ratio {:.3e}, {:.1} s)",
            if t.stable { "equilibrium".to_string() } else { format!("no equilibrium in '{}'", t.stopped_at) },
            t.steps,
            t.ratio,
            t0.elapsed().as_secs_f64()
        );
    }
    Ok(t)
}

fn write_csv(path: &Path, trials: &[Trial]) -> Result<()> {
    let mut text = String::from("factor,stable,stopped_at,steps,ratio,dir\n");
    for t in trials {
        // Stage names hold no comma or quote (the scenario's checks refuse them).
        let (f, s, st, n, r, d) = (t.factor, t.stable, &t.stopped_at, t.steps, t.ratio, t.dir.display());
        text.push_str(&format!("{f},{s},{st},{n},{r},{d}\n"));
    }
    std::fs::write(path, text).map_err(|e| Error::io(path, e))
}

/// Brackets and bisects the factor of safety (the module doc says how), writing `fos.csv` after every
/// trial.
pub fn fos(opts: &FosOptions) -> Result<Fos> {
    if !(opts.tolerance > 0.0 && opts.tolerance <= 1.0) {
        return Err(Error::Input {
            location: "--tolerance".into(),
            message: format!("the bracket's width must be in (0, 1] (got {})", opts.tolerance),
        });
    }
    let (base, _) = crate::scenario::load(&opts.scenario, &opts.sets)?;
    if !base.stages.iter().any(|s| s.until.is_some()) {
        return Err(Error::Input {
            location: opts.scenario.display().to_string(),
            message: "granite fos decides stability by whether the stages run `until = \"equilibrium\"` reach their \
                      ratio within max_steps, and this scenario has none"
                .into(),
        });
    }
    if base.joints.is_empty() {
        return Err(Error::Input {
            location: opts.scenario.display().to_string(),
            message: "granite fos reduces the joints' strengths, and this scenario defines no joint".into(),
        });
    }
    std::fs::create_dir_all(&opts.out).map_err(|e| Error::io(&opts.out, e))?;
    let mut trials = Vec::new();
    let run = |f: f64, trials: &mut Vec<Trial>| -> Result<bool> {
        let t = trial(opts, &base, f)?;
        let stable = t.stable;
        trials.push(t);
        write_csv(&opts.out.join("fos.csv"), trials)?;
        Ok(stable)
    };
    // The bracket, by doubling or halving from 1.
    let (mut lo, mut hi) = if run(1.0, &mut trials)? {
        let mut f = 1.0;
        loop {
            if f >= 64.0 {
                return Err(Error::Runtime(format!(
                    "fos: the model is still in equilibrium at F = {f}: its joints do not govern its stability \
                     (fos.csv lists the trials)"
                )));
            }
            if !run(2.0 * f, &mut trials)? {
                break (f, 2.0 * f);
            }
            f *= 2.0;
        }
    } else {
        let mut f = 1.0;
        loop {
            if f <= 1.0 / 64.0 {
                return Err(Error::Runtime(format!(
                    "fos: the model finds no equilibrium even at F = {f}, with strengths {} times the given ones: it \
                     fails for another reason (a stage's max_steps too small for it to settle?); fos.csv lists the \
                     trials",
                    1.0 / f
                )));
            }
            if run(0.5 * f, &mut trials)? {
                break (0.5 * f, f);
            }
            f *= 0.5;
        }
    };
    while hi - lo > opts.tolerance {
        let mid = 0.5 * (lo + hi);
        if run(mid, &mut trials)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(Fos { stable: lo, unstable: hi, trials })
}
