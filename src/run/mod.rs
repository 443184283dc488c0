//! A run: builds the model from a scenario, splits it into subdomains (`split`), runs the stage schedule
//! (`run::schedule`) on every subdomain through [`run_subdomains`], and gathers the end state (on MPI
//! ranks streamed: `split`); the run's files — opened before the first step, written after the last —
//! are `outputs`'.
//!
//! Every subdomain runs the same schedule (SPMD): it applies the stage's boundary conditions to its own
//! entities, steps, and takes part in the reductions that decide equilibrium and give the history values.
//! Reductions are exact, so every subdomain sees the same numbers and stops at the same step, and the
//! history is the same bits for any subdomain count. Subdomain 0 writes the files; I/O happens in the
//! schedule, never inside the step.

mod cx;
pub mod fos;
mod kinds;
mod outputs;
mod report;
pub(crate) mod schedule;
mod split;
pub mod sweep;

use outputs::Outputs;

use crate::domain::subdomain::GlobalState;
use crate::domain::{run_subdomains, Ranks, Reduction, Subdomain};
use crate::error::{Error, Result};
use crate::io::checkpoint;
use crate::io::summary::{self, Counts, StageSummary, Summary};
use crate::model::{build, Model};
use crate::scenario::{ApplyKind, Scenario, ScenarioSource, ScheduleEntry, StageKind};
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

/// A model ready to run.
pub struct Simulation {
    /// The scenario.
    pub scenario: Scenario,
    /// The built model.
    pub model: Model,
    /// The whole state in global order: [`GlobalState::pending`] until a run or `timestep` splits the
    /// model (each subdomain computes its own rows of the initial state), a checkpoint's after a
    /// restart is opened, the gathered state after [`Simulation::run`] (on MPI rank 0 only the columns
    /// the summaries read, `summary::reads`: the rest is empty).
    pub state: GlobalState,
    /// For tests of failure handling: panic in subdomain `.0` at step `.1`.
    pub inject_panic: Option<(usize, u64)>,
    /// With `inject_panic`: end the process there at once (`abort`, no unwinding) instead of panicking,
    /// as a rank that dies.
    pub inject_abort: bool,
    /// The scenario text as loaded (stored in checkpoints).
    pub scenario_text: String,
    /// The scenario source, for locating errors found after loading.
    source: ScenarioSource,
    /// This process's setup times so far (the `setup_*` timers, copied into each subdomain's).
    setup: crate::domain::timers::StageTimes,
}

/// Where the progress display goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// No progress display.
    Off,
    /// On stderr, for runs longer than a second.
    Stderr,
}

/// When checkpoints are written (into `DIR/checkpoints/`).
#[derive(Clone, Debug, PartialEq)]
pub struct CheckpointPolicy {
    /// At the end of every stage.
    pub at_stage_ends: bool,
    /// Every this many steps (counted from step 0).
    pub every_steps: Option<u64>,
    /// Every this many wall seconds (checked every 32 steps).
    pub every_seconds: Option<f64>,
    /// How many to keep (the newest).
    pub keep: usize,
    /// Consecutive global ids one piece of a dataset spans when a threaded run writes a checkpoint
    /// (`io::checkpoint::RowWriter`; default [`crate::io::checkpoint::CHUNK_ROWS`]): what subdomain 0
    /// holds besides its own state. Tests make it small to cut small models into many pieces.
    pub piece_rows: usize,
}

impl Default for CheckpointPolicy {
    fn default() -> Self {
        Self {
            at_stage_ends: true,
            every_steps: None,
            every_seconds: None,
            keep: 3,
            piece_rows: crate::io::checkpoint::CHUNK_ROWS,
        }
    }
}

impl CheckpointPolicy {
    /// No checkpoints at all (benchmarks).
    pub fn none() -> Self {
        Self { at_stage_ends: false, ..Self::default() }
    }

    /// Parses `--checkpoint-every`: a step count (`500`) or wall seconds (`30s`).
    pub fn parse_every(v: &str) -> std::result::Result<(Option<u64>, Option<f64>), String> {
        let bad = || format!("'{v}': expected a step count (500) or seconds (30s), greater than 0");
        if let Some(sec) = v.strip_suffix('s') {
            let t: f64 = sec.trim().parse().map_err(|_| bad())?;
            if t > 0.0 && t.is_finite() {
                Ok((None, Some(t)))
            } else {
                Err(bad())
            }
        } else {
            let n: u64 = v.trim().parse().map_err(|_| bad())?;
            if n > 0 {
                Ok((Some(n), None))
            } else {
                Err(bad())
            }
        }
    }
}

/// How to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Progress display.
    pub progress: Progress,
    /// Subdomains (threads), ≥ 1.
    pub threads: usize,
    /// Checkpoints.
    pub checkpoints: CheckpointPolicy,
    /// Continue from this checkpoint file (`latest`: the newest valid one in `DIR/checkpoints`).
    pub restart: Option<std::path::PathBuf>,
    /// Accept a restart whose scenario appends stages or changes `[output]` (nothing else may differ).
    pub restart_force: bool,
    /// The command line, recorded in `summary.json`.
    pub command_line: Vec<String>,
    /// The processes of an MPI job (`None`: this process runs every subdomain). With `P` ranks the run
    /// has `P · threads` subdomains; rank 0 writes every file.
    pub ranks: Option<Arc<dyn Ranks>>,
    /// Say on stderr how the subdomains were placed on the MPI ranks (rank 0).
    pub announce: bool,
    /// Time a second, state-neutral exchange round every mechanical step (`granite bench
    /// --second-round`; `stage_seconds.second_round`).
    pub second_round: bool,
    /// Print the warning line when a stage run `until` a ratio reaches its `max_steps` (default true;
    /// `granite fos` expects its unstable trials to, and says so itself).
    pub limit_warnings: bool,
    /// Drop the model's zone corners (16 B a zone) once the subdomains hold their zones, when no output
    /// reads the model's (field frames, the stress profile): `Model::release_zones`. `granite run` does;
    /// the default keeps them, for callers that read [`Simulation::model`]'s zones after the run.
    pub release_zones: bool,
}

impl RunOptions {
    /// Quiet, `threads` subdomains, checkpoints at stage ends.
    pub fn threads(threads: usize) -> Self {
        Self {
            progress: Progress::Off,
            threads,
            checkpoints: CheckpointPolicy::default(),
            restart: None,
            restart_force: false,
            command_line: Vec::new(),
            ranks: None,
            announce: false,
            second_round: false,
            limit_warnings: true,
            release_zones: false,
        }
    }
}

/// One entry of the schedule as planned (see [`Simulation::plan`]).
#[derive(Clone, Debug)]
pub struct StagePlan {
    /// Stage name.
    pub name: String,
    /// Its index in `scenario.stages`.
    pub stage: usize,
    /// Repetition in its `[[cycles]]` group (0 outside).
    pub cycle: u64,
    /// `mechanical` or `thermal`.
    pub kind: &'static str,
    /// Its time step (s): the mechanical step, or the stable thermal step (infinite when nothing conducts).
    pub step: f64,
    /// Steps given or implied by the duration (`None` for a stage run `until` a condition).
    pub steps: Option<u64>,
    /// Its duration (s), if it has one.
    pub duration: Option<f64>,
}

/// Where the schedule resumes.
#[derive(Clone, Debug, Default)]
pub(crate) struct Resume {
    /// Schedule entry.
    pub position: usize,
    /// Steps already taken in it.
    pub stage_step: u64,
    /// Summaries of the entries finished.
    pub stages_done: Vec<StageSummary>,
    /// Last measured ratio.
    pub ratio: f64,
}

/// What every subdomain thread reads.
pub(crate) struct Shared<'a> {
    pub scenario: &'a Scenario,
    pub model: &'a Model,
    pub schedule: Vec<ScheduleEntry>,
    pub inject_panic: Option<(usize, u64)>,
    pub inject_abort: bool,
    pub scenario_text: &'a str,
    pub fingerprint: u64,
    pub checkpoints: &'a CheckpointPolicy,
    pub checkpoint_dir: std::path::PathBuf,
    pub resume: Resume,
    /// The field files (`[output] fields`), written by subdomain 0, and whether the state the run
    /// starts from is to be a frame (a new run, or field files started anew at a restart).
    pub fields: Option<std::sync::Mutex<crate::io::vtkhdf::FieldWriter>>,
    pub fields_initial: bool,
    /// Print the warning line of a stage that reaches its step limit (`RunOptions::limit_warnings`).
    pub limit_warnings: bool,
}

/// Subdomain threads allowed per core: more only oversubscribes the machine (and thousands of threads
/// exhaust it before the first step).
pub const MAX_THREADS_PER_CORE: usize = 16;

/// The most subdomain threads a run may ask for on this machine.
pub fn max_threads() -> usize {
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    (MAX_THREADS_PER_CORE * cores).max(64)
}

/// The physics a scenario uses, as column-allocation flags (`domain::columns::HEAT`, `MIXED`, `LARGE`).
pub fn physics_of(scenario: &Scenario) -> u8 {
    use crate::domain::columns::{HEAT, LARGE, MIXED};
    let heat = scenario.stages.iter().any(|s| {
        s.kind.rules().conducts
            || s.apply.iter().any(|a| {
                matches!(
                    a.kind,
                    ApplyKind::Temperature | ApplyKind::HeatFlux | ApplyKind::Convection | ApplyKind::Insulated
                )
            })
    });
    (if heat { HEAT } else { 0 })
        | (if scenario.mechanics.mixed { MIXED } else { 0 })
        | (if scenario.mechanics.large_strain { LARGE } else { 0 })
}

impl Simulation {
    /// Builds the model (geometry errors are located in the scenario) and its initial state. The time
    /// step is computed when the model is first split into subdomains ([`Simulation::decompose`]).
    pub fn new(scenario: Scenario, source: &ScenarioSource) -> Result<Self> {
        let t0 = Instant::now();
        let model = build::build(&scenario).map_err(|e| source.locate(&e))?;
        let setup = crate::domain::timers::StageTimes { setup_build: t0.elapsed().as_secs_f64(), ..Default::default() };
        let state = GlobalState::pending(scenario.thermal.initial_temperature);
        Ok(Self {
            setup,
            scenario,
            model,
            state,
            inject_panic: None,
            inject_abort: false,
            scenario_text: source.text.clone(),
            source: source.clone(),
        })
    }

    /// The time step (s): that of the state, or computed on one subdomain when not yet set (for
    /// `granite check`; a run computes it on its own subdomains).
    pub fn timestep(&mut self) -> Result<f64> {
        if self.state.dt == 0.0 {
            let (_, subs) = self.decompose(1)?;
            let refs: Vec<&Subdomain> = subs.iter().collect();
            self.state = GlobalState::gather(&self.model, &refs);
        }
        Ok(self.state.dt)
    }

    /// The schedule as `granite check` reports it: each entry's kind, its time step (mechanical, or the
    /// stable thermal step at the start of a thermal stage, with that stage's boundary conditions and
    /// capacity scaling, on one subdomain as the run computes it) and its step count when it is given or
    /// implied by a `duration`. The state is left as it was.
    pub fn plan(&mut self) -> Result<Vec<StagePlan>> {
        use crate::physics::{heat, loads};
        let dt = self.timestep()?;
        let saved = self.state.clone();
        let (_, mut subs) = self.decompose(1)?;
        let sub = &mut subs[0];
        let groups = loads::LocalGroups::of(&self.model, sub);
        let mut current = loads::Loads::new(self.model.groups.len());
        let mut out = Vec::new();
        for e in self.scenario.schedule() {
            let stage = &self.scenario.stages[e.stage];
            loads::apply_stage(&self.model, stage, sub, &groups, &mut current, 0, false);
            let (kind, step) = match stage.kind {
                StageKind::Mechanical => ("mechanical", dt),
                StageKind::Thermal => {
                    let step = heat::stage_thermal_step(sub, &mut crate::domain::Serial).unwrap_or(f64::INFINITY);
                    ("thermal", step)
                }
                StageKind::Hydro => ("hydro", stage.flow_interval.unwrap_or(f64::NAN)),
            };
            let steps = match (stage.steps, stage.duration) {
                (Some(n), _) => Some(n),
                (None, Some(d)) if step.is_finite() => Some((d / step).ceil() as u64),
                _ => None,
            };
            out.push(StagePlan {
                name: stage.name.clone(),
                stage: e.stage,
                cycle: e.cycle,
                kind,
                step,
                steps,
                duration: stage.duration,
            });
        }
        self.state = saved;
        Ok(out)
    }

    /// Entity counts.
    pub fn counts(&self) -> Counts {
        Counts {
            blocks: self.model.blocks.poly.len(),
            rigid_blocks: self.model.bodies.block.len(),
            zones: self.model.zones.len(),
            gridpoints: self.model.gridpoints.len(),
            contacts: self.model.contacts.a.len(),
            subcontacts: self.model.subcontacts.node.len(),
        }
    }

    /// History column names.
    pub fn columns(&self) -> Vec<String> {
        self.scenario.history.iter().map(|h| h.name.clone()).collect()
    }

    /// Runs every stage on `threads` subdomains, writing `history.csv` and `summary.json` into `out`
    /// (no checkpoints).
    pub fn run(&mut self, out: &Path, progress: Progress, threads: usize) -> Result<Summary> {
        self.run_with(
            out,
            &RunOptions { progress, checkpoints: CheckpointPolicy::none(), ..RunOptions::threads(threads) },
        )
    }

    /// Runs (or continues from a checkpoint) with all options.
    pub fn run_with(&mut self, out: &Path, opts: &RunOptions) -> Result<Summary> {
        self.run_ranked(out, opts)?
            .ok_or_else(|| Error::Runtime("only MPI rank 0 has the run's summary (use run_ranked)".into()))
    }

    /// [`Simulation::run_with`] on one rank of an MPI job (`opts.ranks`): every rank runs its
    /// subdomains; rank 0 writes every file and returns the summary, the others `None`.
    pub fn run_ranked(&mut self, out: &Path, opts: &RunOptions) -> Result<Option<Summary>> {
        let (progress, threads) = (opts.progress, opts.threads);
        if threads == 0 {
            return Err(Error::Input { location: "--threads".into(), message: "must be at least 1".into() });
        }
        if threads > max_threads() {
            return Err(Error::Input {
                location: "--threads".into(),
                message: format!(
                    "{threads} subdomains: at most {} here ({MAX_THREADS_PER_CORE} per core, at least 64), one \
                     thread each",
                    max_threads()
                ),
            });
        }
        let ranks = opts.ranks.as_deref();
        let (size, root) = ranks.map(|r| (r.size(), r.rank() == 0)).unwrap_or((1, true));
        let ckdir = out.join("checkpoints");
        let setup = self.open_outputs(out, opts, root);
        // Every rank learns whether every rank could start, and rank 0's answer on the first field
        // frame (one reduction), before any of them waits for another.
        let mut fields_initial = matches!(&setup, Ok(o) if o.fields_initial);
        if let Some(r) = ranks {
            let mut red = Reduction {
                any: setup.is_err(),
                max: f64::from(u8::from(root && fields_initial)),
                ..Default::default()
            };
            r.all_reduce(&mut red);
            if red.any && setup.is_ok() {
                return Err(Error::Runtime("another MPI rank could not start the run (its message says why)".into()));
            }
            fields_initial = red.max > 0.0;
        }
        let Outputs { lock: _lock, resume, mut restart_record, mut hist, fields, rows_from, .. } = setup?;
        #[cfg(feature = "mpi")]
        let fields = match ranks {
            Some(r) if self.scenario.output.fields.is_some() => Some(self.open_fields_ranked(out, r, fields)?),
            _ => fields,
        };
        // The subdomains hold the state now; the run gathers it back at its end.
        // The model's zones are the subdomains' from here, unless an output reads the model's.
        let release =
            opts.release_zones && self.scenario.output.fields.is_none() && self.scenario.output.profile.is_none();
        let (dec, mut subs, rows_read) = self.decompose_on(threads * size, ranks, rows_from.as_deref(), release)?;
        let rows_in_file: u64 =
            crate::domain::Entity::ALL.into_iter().map(|e| GlobalState::count(&self.model, e) as u64).sum();
        if let (Some(rec), Some(read)) = (restart_record.as_mut(), &rows_read) {
            rec.rows_read_per_rank = Some(read.clone());
            rec.rows_in_file = Some(rows_in_file);
        }
        for s in &mut subs {
            s.settings.second_round = opts.second_round;
        }
        if let (Some(_), true, true) = (ranks, root, opts.announce) {
            let parts: Vec<String> = (0..size)
                .map(|r| {
                    let m = crate::domain::rank_range(dec.len(), size, r);
                    format!("rank {r} runs {}..{}", m.start, m.end)
                })
                .collect();
            eprintln!(
                "granite: {} subdomains on {size} MPI ranks ({}): every rank built the model and the same METIS \
                 partition, and assembled only its own subdomains",
                dec.len(),
                parts.join(", ")
            );
            if let Some(read) = &rows_read {
                let each: Vec<String> = read.iter().map(|n| format!("{n}")).collect();
                eprintln!(
                    "granite: each rank read its subdomains' rows of the checkpoint: {} of its {rows_in_file} rows \
                     (ranks 0..{size})",
                    each.join(", ")
                );
            }
        }
        let shared = Shared {
            scenario: &self.scenario,
            model: &self.model,
            schedule: self.scenario.schedule(),
            inject_panic: self.inject_panic,
            inject_abort: self.inject_abort,
            scenario_text: &self.scenario_text,
            fingerprint: checkpoint::fingerprint(&self.model),
            checkpoints: &opts.checkpoints,
            checkpoint_dir: ckdir,
            resume,
            fields: fields.map(std::sync::Mutex::new),
            fields_initial,
            limit_warnings: opts.limit_warnings,
        };
        let start = Instant::now();
        let outcomes = run_subdomains(&dec, subs, hist.as_mut(), opts.ranks.clone(), |sub, t, w| {
            schedule::drive(&shared, sub, t, w, progress)
        });
        // A panic is the root cause; the peers only report that it stopped.
        let mut subs_done = Vec::new();
        let mut driven = None;
        let mut first_err: Option<Error> = None;
        for o in outcomes {
            match o {
                Ok((s, d)) => {
                    if s.id == 0 {
                        driven = Some(d);
                    }
                    subs_done.push(s);
                }
                Err(e) => {
                    // The root cause first: a panic, then an error every subdomain met, then the rest
                    // (a peer's report that another stopped).
                    let weight = |e: &Error| match e {
                        _ if e.to_string().contains("panicked") => 2,
                        Error::Collective(_) => 1,
                        _ => 0,
                    };
                    if first_err.as_ref().is_none_or(|f| weight(&e) > weight(f)) {
                        first_err = Some(e);
                    }
                }
            }
        }
        if let Some(e) = first_err {
            return Err(e);
        }
        let wall = start.elapsed().as_secs_f64();
        subs_done.sort_by_key(|s| s.id);
        // Constants and scratch go before the global state is allocated: a lower peak.
        for s in &mut subs_done {
            s.release();
        }
        let (records, hash): (Vec<summary::SubdomainRecord>, u64) = match ranks {
            None => {
                let refs: Vec<&Subdomain> = subs_done.iter().collect();
                self.state = GlobalState::gather(&self.model, &refs);
                (
                    subs_done.iter().map(|s| summary::SubdomainRecord::of(s, &dec)).collect(),
                    summary::state_hash(&self.state),
                )
            }
            Some(r) => {
                let Some(end) = self.gather_ranks(r, subs_done, &dec) else { return Ok(None) };
                end
            }
        };
        // After the gather: an error here must not leave another rank waiting to send.
        if let Some(h) = hist.as_mut() {
            h.flush()?;
        }
        let driven = driven.unwrap_or(schedule::Driven {
            stages: Vec::new(),
            stepping: 0.0,
            profile: Vec::new(),
            stopped: None,
        });
        self.finish(out, opts, &dec, &records, restart_record, driven, wall, hash).map(Some)
    }
}
