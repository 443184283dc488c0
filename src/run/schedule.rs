//! The stage schedule, run SPMD on every subdomain: one loop for every kind of stage.
//!
//! [`run_stage`] steps a stage to its step count or its stop condition and does, for every kind alike:
//! measuring (exact reductions, so every subdomain stops at the same step), history rows, checkpoints
//! every N steps or T wall seconds (mid-stage too), the progress line, failure checks and the
//! panic-injection hook of the tests. What a step *is* belongs to the stage kind, a small [`StageStepper`](super::kinds::StageStepper)
//! trait implemented in `run::kinds` (mechanical, thermal, hydro).
//!
//! The schedule is the scenario's stages with each `[[cycles]]` group repeated
//! ([`Scenario::schedule`]); a checkpoint records the schedule entry, the steps taken in it and its
//! cycle, so a restart continues mid-way through any stage of any kind, in any repetition.

use super::cx::{Cx, Progress};
use super::kinds::{Hydro, Mechanical, StageStepper, Thermal};
use super::Shared;
use crate::domain::{Subdomain, Transport};
use crate::error::{Error, Result};
use crate::io::history::{HistoryWriter, Recorder};
use crate::io::summary::{PhaseProfile, StageSummary};
use crate::physics::loads::{self, Loads, LocalGroups};
use crate::scenario::{OnLimit, ScheduleEntry, StageSpec};
use std::time::Instant;

/// Runs one stage from step `resume` of it: steps to its count or its stop condition (checked every
/// 10 steps), recording every `record_every` steps and at the last. Returns the steps taken, how it
/// ended (`steps`, the kind's word, or `max_steps`) and the ratio it was run to.
pub(crate) fn run_stage(
    cx: &mut Cx,
    stage: &StageSpec,
    kind: &mut dyn StageStepper,
    resume: u64,
) -> Result<(u64, &'static str, f64)> {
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
        // The ratio is sampled every 10 steps of the stage and at its last, whatever `record_every`: the
        // stop test reads it, and so does a checkpoint (issue 36: it used to hold a record step's ratio,
        // or NaN, so that its value depended on `record_every`).
        let sample = (taken + 1).is_multiple_of(10) || taken + 1 == limit;
        let check = stage.until.is_some() && (taken + 1).is_multiple_of(10);
        let step_before = cx.sub.step;
        let ub = kind.step(cx, taken, record || sample);
        taken += 1;
        cx.check_peers()?;
        let finished = kind.finished();
        let record = record || finished.is_some();
        if record || check {
            // A row (and the stop test of an `until` stage, which may write one): every column.
            let ratio = cx.measure(&ub)?;
            if sample {
                cx.ratio = ratio;
            }
        } else if sample {
            cx.ratio = cx.measure_ratio(&ub)?;
        }
        let done = (check && cx.ratio < target) || finished.is_some();
        if record || done {
            cx.row(stage)?;
        }
        if done {
            ended_by = finished.unwrap_or(converged);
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
    Ok((taken, ended_by, target))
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

/// Runs the schedule on one subdomain from where `sh.resume` says. Returns the stage summaries, the
/// wall seconds and the profile of each entry ([`Driven`]).
pub(crate) fn drive(
    sh: &Shared,
    sub: &mut Subdomain,
    t: &mut dyn Transport,
    hist: Option<&mut HistoryWriter>,
    progress: super::Progress,
) -> Result<Driven> {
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
        relaxations: 0,
        relax_steps_taken: 0,
        profile: Vec::new(),
        history: None,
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
    let mut stopped = None;
    for position in sh.resume.position..sh.schedule.len() {
        let entry = sh.schedule[position];
        (cx.entry, cx.position) = (entry, position);
        let (entry_start, timers_start, iterations_start) = (Instant::now(), cx.sub.timers, cx.sub.thermal_iterations);
        let stage = &sh.scenario.stages[entry.stage];
        let resume = if position == sh.resume.position { sh.resume.stage_step } else { 0 };
        loads::apply_stage(sh.model, stage, cx.sub, &cx.groups, &mut cx.loads, resume, resume > 0);
        set_joint_laws(sh.model, entry.stage, cx.sub);
        if !sh.model.flow.pos.is_empty() {
            // Held pressures and sources set by the owners, seen by the ghosts; the joints feel them.
            cx.t.exchange(cx.sub, crate::physics::flow::FLOW_STATE);
            crate::physics::refresh_contact_forces(cx.sub);
        }
        let (taken, ended_by, target) = match stage.kind {
            crate::scenario::StageKind::Mechanical => {
                run_stage(&mut cx, stage, &mut Mechanical::new(stage, sh.model), resume)?
            }
            crate::scenario::StageKind::Thermal => run_stage(&mut cx, stage, &mut Thermal::new(stage), resume)?,
            crate::scenario::StageKind::Hydro => run_stage(&mut cx, stage, &mut Hydro::new(stage), resume)?,
        };
        let end = cx.phase_end()?;
        // Every subdomain ends a stage on the same step with the same (exact) ratio: they all stop alike.
        let unconverged = ended_by == "max_steps";
        let stop = unconverged && stage.on_limit.unwrap_or_default() == OnLimit::Stop;
        if unconverged && cx.sub.id == 0 && sh.limit_warnings {
            cx.progress.end_line();
            eprintln!(
                "warning: stage '{}'{} reached max_steps = {taken} with ratio {:.3e}, above its target {target:.1e}: {}",
                stage.name,
                if entry.cycle > 0 { format!(" (cycle {})", entry.cycle) } else { String::new() },
                cx.ratio,
                if stop {
                    "the run stops after it (exit code 3; `on_limit = \"continue\"` in the stage runs on)"
                } else {
                    "the schedule goes on (on_limit = \"continue\")"
                }
            );
        }
        if end.relax_unconverged > 0 && cx.sub.id == 0 {
            cx.progress.end_line();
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
        cx.profile.push(PhaseProfile {
            stage: stage.name.clone(),
            cycle: entry.cycle,
            steps: taken - resume,
            relaxations: std::mem::take(&mut cx.relaxations),
            relax_steps: std::mem::take(&mut cx.relax_steps_taken),
            thermal_step: if stage.kind.rules().conducts { cx.sub.settings.dt_th } else { 0.0 },
            thermal_iterations: cx.sub.thermal_iterations - iterations_start,
            wall_seconds: entry_start.elapsed().as_secs_f64(),
            seconds: cx.sub.timers.since(&timers_start),
        });
        if stop {
            stopped = Some(match entry.cycle {
                0 => stage.name.clone(),
                c => format!("{} (cycle {c})", stage.name),
            });
            break;
        }
    }
    // The run's last state is always a frame (a second one at the same step is skipped).
    cx.fields_frame()?;
    cx.progress.end_line();
    Ok(Driven { stages: cx.stages, stepping: start.elapsed().as_secs_f64(), profile: cx.profile, stopped })
}

/// What one subdomain's schedule returns: the stage summaries, the wall seconds of stepping, and the
/// profile of each entry it ran.
pub(crate) struct Driven {
    pub stages: Vec<StageSummary>,
    pub stepping: f64,
    pub profile: Vec<PhaseProfile>,
    /// The `until` stage (with its cycle) after which the run stopped at its step limit
    /// (`on_limit = "stop"`); `None` when the schedule ran to its end.
    pub stopped: Option<String>,
}
