//! The stage schedule, run SPMD on every subdomain: one loop for every kind of stage.
//!
//! [`run_stage`] steps a stage to its step count or its stop condition and does, for every kind alike:
//! measuring (exact reductions, so every subdomain stops at the same step), history rows, checkpoints
//! every N steps or T wall seconds (mid-stage too), the progress line, failure checks and the
//! panic-injection hook of the tests. What a step *is* belongs to the stage kind, a small [`StageKind`]
//! trait implemented in `run::kinds` (mechanical, thermal, hydro).
//!
//! The schedule is the scenario's stages with each `[[cycles]]` group repeated
//! ([`Scenario::schedule`]); a checkpoint records the schedule entry, the steps taken in it and its
//! cycle, so a restart continues mid-way through any stage of any kind, in any repetition.

use super::kinds::{Hydro, Mechanical, StageKind, Thermal};
use super::Shared;
use crate::domain::subdomain::GlobalState;
use crate::domain::{Reduction, Subdomain, Transport};
use crate::error::{Error, Result};
use crate::io::checkpoint::{self, Checkpoint};
use crate::io::history::{HistoryWriter, Recorder};
use crate::io::scenario::{ScheduleEntry, StageSpec};
use crate::io::summary::StageSummary;
use crate::physics::loads::{self, Loads, LocalGroups};
use crate::physics::Unbalance;
use std::time::Instant;

/// Everything one subdomain's schedule works with.
pub(crate) struct Cx<'a, 'b> {
    pub sh: &'a Shared<'a>,
    pub sub: &'b mut Subdomain,
    pub t: &'b mut dyn Transport,
    pub hist: Option<&'b mut HistoryWriter>,
    pub rec: Recorder,
    pub groups: LocalGroups,
    /// The loads of the groups, with their ramps.
    pub loads: Loads,
    /// Last measured ratio (unbalanced force or heat).
    pub ratio: f64,
    /// Summaries of the entries finished.
    pub stages: Vec<StageSummary>,
    /// The entry running and its position in the schedule.
    pub entry: ScheduleEntry,
    pub position: usize,
    last_checkpoint: Instant,
    progress: Progress,
    /// Relaxations of the running entry that reached their step limit above their target ratio.
    pub unconverged: u64,
}

/// The progress line on stderr (subdomain 0, runs longer than a second).
struct Progress {
    show: bool,
    start: Instant,
    last: Instant,
    first_step: u64,
    shown: bool,
}

impl Progress {
    /// Whether a line is due now (shown, the run past its first second, the last line half a second
    /// old): then it is counted as shown, and the seconds since the start are returned.
    fn due(&mut self) -> Option<f64> {
        let now = Instant::now();
        let elapsed = now.duration_since(self.start).as_secs_f64();
        if !self.show || elapsed <= 1.0 || now.duration_since(self.last).as_secs_f64() <= 0.5 {
            return None;
        }
        (self.last, self.shown) = (now, true);
        Some(elapsed)
    }
}

impl Cx<'_, '_> {
    /// Stops when a peer has failed.
    pub fn check_peers(&self) -> Result<()> {
        match self.t.failure() {
            Some(why) => Err(Error::Runtime(why.to_string())),
            None => Ok(()),
        }
    }

    /// Measures a row and the ratio (see [`Recorder::measure`]); refuses a non-finite ratio.
    pub fn measure(&mut self, ub: &Unbalance) -> Result<f64> {
        let ratio = self.rec.measure(self.sh.model, self.sub, &self.groups, &mut *self.t, ub, self.entry.cycle);
        self.check_peers()?;
        if !ratio.is_finite() {
            return Err(Error::Runtime(format!(
                "the run became unstable at step {}: non-finite forces or heat flows",
                self.sub.step
            )));
        }
        Ok(ratio)
    }

    /// The state at the end of a stage: clocks, the fracture length of the last row, and the failure
    /// counts over the owned sub-contacts (one exact reduction; every subdomain calls this).
    fn phase_end(&mut self) -> Result<crate::io::summary::PhaseEnd> {
        use crate::laws::joint::flags::NAMES;
        let mut r = Reduction::default();
        for st in &self.sub.sc.state[..self.sub.sc.n_owned] {
            for bit in 0..NAMES.len() {
                r.sums[bit].add(f64::from(st.now >> bit & 1));
                r.sums[NAMES.len() + bit].add(f64::from(st.past >> bit & 1));
            }
        }
        self.t.reduce(&mut r);
        self.check_peers()?;
        let count = |k: usize| r.sums[k].value() as u64;
        Ok(crate::io::summary::PhaseEnd {
            time: self.sub.time,
            thermal_time: self.sub.thermal_time,
            flow_time: self.sub.flow_time,
            fracture_length: self.rec.fracture_length(),
            failed_now: NAMES.iter().enumerate().map(|(b, n)| (n.to_string(), count(b))).collect(),
            failed_ever: NAMES.iter().enumerate().map(|(b, n)| (n.to_string(), count(NAMES.len() + b))).collect(),
            relax_unconverged: std::mem::take(&mut self.unconverged),
        })
    }

    /// Writes the last measured row (subdomain 0).
    pub fn row(&mut self, stage: &StageSpec) -> Result<()> {
        match self.hist.as_deref_mut() {
            Some(h) => h.row(self.sub.step, self.sub.time, &stage.name, &self.rec.values),
            None => Ok(()),
        }
    }

    /// Mechanical steps until the unbalanced-force ratio is below `target` (checked every 10 steps) or
    /// `max` steps. Returns the steps taken and the last ratio.
    pub fn relax(&mut self, target: f64, max: u64) -> Result<(u64, f64)> {
        let mut ratio = f64::NAN;
        let mut n = 0;
        while n < max {
            let measure = (n + 1).is_multiple_of(10) || n + 1 == max;
            let ub = crate::physics::step(self.sub, &mut *self.t, measure);
            n += 1;
            self.check_peers()?;
            if measure {
                ratio = self.measure(&ub)?;
                if ratio < target {
                    break;
                }
            }
            if n.is_multiple_of(256) {
                self.show_relax_progress(n, max, ratio, target);
            }
        }
        Ok((n, ratio))
    }

    /// Writes a checkpoint (every subdomain calls this at the same step): the schedule resumes at entry
    /// `position`, `stage_step` steps into it. Without MPI the state is gathered on subdomain 0, which
    /// writes the file; under MPI every rank writes its own rows into it (parallel HDF5), so no rank holds
    /// the whole state. Returns the file (on subdomain 0).
    pub fn checkpoint(&mut self, position: usize, stage_step: u64, cycle: u64) -> Result<Option<std::path::PathBuf>> {
        if let Some(h) = self.hist.as_deref_mut() {
            h.flush()?;
        }
        let sh = self.sh;
        #[cfg(feature = "mpi")]
        if let Some(ranks) = self.t.ranks().cloned() {
            let parts = self.t.gather_rank(self.sub.owned_state());
            self.check_peers()?;
            self.last_checkpoint = Instant::now();
            let Some(parts) = parts else { return Ok(None) };
            let ck = self.checkpoint_of(position, stage_step, cycle, self.sub.clocks());
            let keep = sh.checkpoints.keep;
            return checkpoint::write_parallel(&sh.checkpoint_dir, &ck, &parts, sh.model, &*ranks, keep);
        }
        let state = self.t.gather(self.sub.owned_state(), sh.model);
        self.check_peers()?;
        self.last_checkpoint = Instant::now();
        let Some(state) = state else { return Ok(None) };
        let ck = self.checkpoint_of(position, stage_step, cycle, state);
        Ok(Some(checkpoint::write(&sh.checkpoint_dir, &ck, sh.checkpoints.keep)?))
    }

    /// The checkpoint of `state` at the schedule's position.
    fn checkpoint_of(&self, position: usize, stage_step: u64, cycle: u64, state: GlobalState) -> Checkpoint {
        let sh = self.sh;
        Checkpoint {
            granite_version: env!("CARGO_PKG_VERSION").into(),
            scenario_name: sh.scenario.name.clone(),
            scenario_text: sh.scenario_text.to_string(),
            model_fingerprint: sh.fingerprint,
            stage: position as u64,
            stage_step,
            cycle,
            ratio: self.ratio,
            stages_done: self.stages.clone(),
            state,
        }
    }

    /// Gathers the state on subdomain 0 and appends it to the field files there (every subdomain calls
    /// this at the same step).
    pub fn fields_frame(&mut self) -> Result<()> {
        // Every subdomain takes part in the gather, though only rank 0's subdomain 0 holds the writer.
        if self.sh.scenario.output.fields.is_none() {
            return Ok(());
        }
        let state = self.t.gather(self.sub.owned_state(), self.sh.model);
        self.check_peers()?;
        let (Some(state), Some(writer)) = (state, &self.sh.fields) else { return Ok(()) };
        let mut w = writer.lock().map_err(|_| Error::Runtime("fields: the writer failed earlier".into()))?;
        w.frame(self.sh.model, &state)
    }

    /// A field frame when `[output] fields.every` says one is due: the step counter crossed a multiple
    /// of it during the last step of the loop (with the relaxation steps that followed).
    fn fields_if_due(&mut self, step_before: u64) -> Result<()> {
        let every = self.sh.scenario.output.fields.as_ref().and_then(|f| f.every);
        match every {
            Some(n) if self.sub.step / n != step_before / n => self.fields_frame(),
            _ => Ok(()),
        }
    }

    /// A mid-stage checkpoint when one is due: the step counter crossed a multiple of `every_steps`
    /// during the last step of the loop (which may have been followed by relaxation steps), or subdomain
    /// 0 has seen `every_seconds` pass (asked every 32 loop steps, one reduction, so all agree).
    fn checkpoint_if_due(&mut self, step_before: u64, taken: u64) -> Result<()> {
        let policy = self.sh.checkpoints;
        let by_steps = policy.every_steps.is_some_and(|n| self.sub.step / n != step_before / n);
        let by_time = match policy.every_seconds {
            Some(secs) if taken.is_multiple_of(32) => {
                let due = self.sub.id == 0 && self.last_checkpoint.elapsed().as_secs_f64() >= secs;
                let mut r = Reduction { any: due, ..Default::default() };
                self.t.reduce(&mut r);
                self.check_peers()?;
                r.any
            }
            _ => false,
        };
        if by_steps || by_time {
            self.checkpoint(self.position, taken, self.entry.cycle)?;
        }
        Ok(())
    }

    /// The progress line during a relaxation inside a stage (a thermal stage's), which can be long.
    fn show_relax_progress(&mut self, n: u64, max: u64, ratio: f64, target: f64) {
        if self.progress.due().is_none() {
            return;
        }
        let stage = &self.sh.scenario.stages[self.entry.stage];
        eprint!(
            "\r  stage {}/{} '{}': relaxing the mechanics, step {n}/{max}, ratio {ratio:.2e} (target {target:.0e}); {} steps in all   ",
            self.position + 1,
            self.sh.schedule.len(),
            stage.name,
            self.sub.step
        );
    }

    fn show_progress(&mut self, stage: &StageSpec, taken: u64, limit: u64, target: f64) {
        if !taken.is_multiple_of(64) {
            return;
        }
        let Some(elapsed) = self.progress.due() else { return };
        let rate = (self.sub.step - self.progress.first_step) as f64 / elapsed.max(1e-9);
        let ratio = if stage.until.is_some() {
            format!(", ratio {:.2e} (target {target:.0e})", self.ratio)
        } else {
            String::new()
        };
        let cycle = if self.entry.cycle > 0 { format!(" cycle {}", self.entry.cycle) } else { String::new() };
        eprint!(
            "\r  stage {}/{} '{}'{cycle}: step {taken}/{limit}{ratio}; {} steps in all, {rate:.0} steps/s   ",
            self.position + 1,
            self.sh.schedule.len(),
            stage.name,
            self.sub.step
        );
    }
}

/// Runs one stage from step `resume` of it: steps to its count or its stop condition (checked every
/// 10 steps), recording every `record_every` steps and at the last. Returns the steps taken and how it
/// ended (`steps`, the kind's word, or `max_steps`).
pub(crate) fn run_stage(
    cx: &mut Cx,
    stage: &StageSpec,
    kind: &mut dyn StageKind,
    resume: u64,
) -> Result<(u64, &'static str)> {
    kind.begin(cx, resume > 0)?;
    let limit = match (stage.steps, stage.duration) {
        (Some(n), _) => n,
        (None, Some(d)) => kind.steps_for(cx, d, resume > 0)?,
        _ => stage.max_steps.unwrap_or(1_000_000),
    };
    let (target, converged) = kind.target(cx);
    let mut taken = resume;
    let mut ended_by = "steps";
    while taken < limit {
        if let Some((p, at)) = cx.sh.inject_panic {
            if p == cx.sub.id as usize && cx.sub.step == at {
                if cx.sh.inject_abort {
                    eprintln!("granite: injected death of subdomain {p} at step {at}");
                    std::process::abort();
                }
                panic!("injected failure at step {at}");
            }
        }
        let record = (taken + 1).is_multiple_of(stage.record_every) || taken + 1 == limit;
        let check = stage.until.is_some() && (taken + 1).is_multiple_of(10);
        let step_before = cx.sub.step;
        let ub = kind.step(cx, taken, record || check);
        taken += 1;
        cx.check_peers()?;
        if record || check {
            cx.ratio = cx.measure(&ub)?;
        }
        let done = check && cx.ratio < target;
        if record || done {
            cx.row(stage)?;
        }
        if done {
            ended_by = converged;
            break;
        }
        if taken < limit {
            kind.between(cx, taken, limit)?;
            // The frame before the checkpoint: a restart from that checkpoint keeps it.
            cx.fields_if_due(step_before)?;
            cx.checkpoint_if_due(step_before, taken)?;
        } else {
            cx.fields_if_due(step_before)?;
        }
        cx.show_progress(stage, taken, limit, target);
    }
    if stage.until.is_some() && ended_by == "steps" {
        ended_by = "max_steps";
    }
    kind.end(cx)?;
    Ok((taken, ended_by))
}

/// The joint laws stage `stage` sets (`stages.N.joints`), on this subdomain; they persist.
fn set_joint_laws(model: &crate::model::Model, stage: usize, sub: &mut Subdomain) {
    for &(j, law) in &model.stage_laws[stage] {
        sub.laws[j as usize] = law;
    }
}

/// Keeps the checkpoint `file` written at the end of schedule entry `position` under its phase's name,
/// `phase-<position + 1, 3 digits>-<stage>-c<cycle>.h5` beside it (a hard link: no second write; a copy
/// where links fail), outside the rotation. Stage names are reduced to letters, digits, `-` and `_`.
fn keep_phase(file: &std::path::Path, position: usize, stage: &str, cycle: u64) -> Result<()> {
    let clean: String =
        stage.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
    let dir = file.parent().unwrap_or(std::path::Path::new("."));
    let target = dir.join(format!("phase-{:03}-{clean}-c{cycle}.h5", position + 1));
    let _ = std::fs::remove_file(&target);
    std::fs::hard_link(file, &target)
        .or_else(|_| std::fs::copy(file, &target).map(|_| ()))
        .map_err(|e| Error::Runtime(format!("phase checkpoint {}: {e}", target.display())))
}

/// Runs the schedule on one subdomain from where `sh.resume` says. Returns the stage summaries and the
/// wall seconds.
pub(crate) fn drive(
    sh: &Shared,
    sub: &mut Subdomain,
    t: &mut dyn Transport,
    hist: Option<&mut HistoryWriter>,
    progress: super::Progress,
) -> Result<(Vec<StageSummary>, f64)> {
    let start = Instant::now();
    let groups = LocalGroups::of(sh.model, sub);
    let first_step = sub.step;
    let rec = Recorder::new(sh.scenario, sh.model, sub);
    let mut cx = Cx {
        sh,
        sub,
        t,
        hist,
        rec,
        groups,
        loads: Loads::new(sh.model.groups.len()),
        ratio: sh.resume.ratio,
        stages: sh.resume.stages_done.clone(),
        entry: ScheduleEntry { stage: 0, cycle: 0 },
        position: 0,
        last_checkpoint: start,
        unconverged: 0,
        progress: Progress { show: progress == super::Progress::Stderr, start, last: start, first_step, shown: false },
    };
    cx.progress.show &= cx.sub.id == 0;
    // The contact forces of the next step, from the stored joint tractions (a restart continues exactly).
    crate::physics::refresh_contact_forces(cx.sub);
    // Boundary conditions of the entries before the resumed one, as they were applied then.
    for e in sh.schedule.iter().take(sh.resume.position) {
        loads::apply_stage(sh.model, &sh.scenario.stages[e.stage], cx.sub, &cx.groups, &mut cx.loads, 0, true);
        set_joint_laws(sh.model, e.stage, cx.sub);
    }
    if sh.fields_initial {
        cx.fields_frame()?;
    }
    for position in sh.resume.position..sh.schedule.len() {
        let entry = sh.schedule[position];
        (cx.entry, cx.position) = (entry, position);
        let stage = &sh.scenario.stages[entry.stage];
        let resume = if position == sh.resume.position { sh.resume.stage_step } else { 0 };
        loads::apply_stage(sh.model, stage, cx.sub, &cx.groups, &mut cx.loads, resume, resume > 0);
        set_joint_laws(sh.model, entry.stage, cx.sub);
        if !sh.model.flow.pos.is_empty() {
            // Held pressures and sources set by the owners, seen by the ghosts; the joints feel them.
            cx.t.exchange(cx.sub, crate::physics::flow::FLOW_STATE);
            crate::physics::refresh_contact_forces(cx.sub);
        }
        let (taken, ended_by) = match stage.kind {
            crate::io::scenario::StageKind::Mechanical => run_stage(&mut cx, stage, &mut Mechanical(stage), resume)?,
            crate::io::scenario::StageKind::Thermal => run_stage(&mut cx, stage, &mut Thermal::new(stage), resume)?,
            crate::io::scenario::StageKind::Hydro => run_stage(&mut cx, stage, &mut Hydro::new(stage), resume)?,
        };
        let end = cx.phase_end()?;
        if end.relax_unconverged > 0 && cx.sub.id == 0 {
            if cx.progress.shown {
                eprintln!();
                cx.progress.shown = false;
            }
            eprintln!(
                "warning: stage '{}': {} relaxation(s) stopped at relax_max_steps above their target ratio (summary.json \
                 stages[].end.relax_unconverged)",
                stage.name, end.relax_unconverged
            );
        }
        cx.stages.push(StageSummary {
            name: stage.name.clone(),
            joints: stage.joints.clone(),
            cycle: entry.cycle,
            steps: taken,
            ended_by: ended_by.into(),
            ratio: cx.ratio,
            end,
        });
        if sh.scenario.output.fields.as_ref().is_some_and(|f| f.at_stage_end) {
            cx.fields_frame()?;
        }
        if sh.checkpoints.at_stage_ends {
            let next = sh.schedule.get(position + 1).map(|e| e.cycle).unwrap_or(entry.cycle);
            let written = cx.checkpoint(position + 1, 0, next)?;
            if let (Some(file), true) = (written, sh.scenario.output.phase_checkpoints) {
                keep_phase(&file, position, &stage.name, entry.cycle)?;
            }
        }
    }
    if cx.progress.shown {
        eprintln!();
    }
    Ok((cx.stages, start.elapsed().as_secs_f64()))
}
