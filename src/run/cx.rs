//! The context one subdomain's schedule works with ([`Cx`]): the subdomain, its transport, the history
//! writer and recorder, the loads, and what every stage kind asks of it — measuring a row, relaxing the
//! mechanics, checkpoints, field frames, the progress line.

use super::Shared;
use crate::domain::subdomain::GlobalState;
use crate::domain::timers::StageTimes;
use crate::domain::{Reduction, Subdomain, Transport};
use crate::error::{Error, Result};
use crate::io::checkpoint::{self, Checkpoint};
use crate::io::history::{HistoryWriter, Recorder};
use crate::io::summary::StageSummary;
use crate::physics::loads::{Loads, LocalGroups};
use crate::physics::Unbalance;
use crate::scenario::{ScheduleEntry, StageSpec};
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
    pub(super) last_checkpoint: Instant,
    pub(super) progress: Progress,
    /// Relaxations of the running entry that reached their step limit above their target ratio.
    pub unconverged: u64,
    /// Relaxations of the running entry, and the mechanical steps they took (profile, not state).
    pub relaxations: u64,
    /// See `relaxations`.
    pub relax_steps_taken: u64,
    /// The wall-clock profile of each entry run by this process (not state: a restarted run profiles
    /// only what it ran).
    pub profile: Vec<crate::io::summary::PhaseProfile>,
    /// The history record of the checkpoint being written (`Checkpoint::history`).
    pub history: Option<crate::io::history::HistoryRecord>,
}

/// The progress line on stderr (subdomain 0, runs longer than a second).
pub(super) struct Progress {
    pub(super) show: bool,
    pub(super) start: Instant,
    pub(super) last: Instant,
    pub(super) first_step: u64,
    pub(super) shown: bool,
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

    /// Ends a progress line drawn with '\r', so that a message starts on a line of its own.
    pub(super) fn end_line(&mut self) {
        if self.shown {
            eprintln!();
            self.shown = false;
        }
    }
}

impl Cx<'_, '_> {
    /// Runs `f`, adding its wall time to the timer `which` of this subdomain (`domain::timers`).
    fn timed<R>(&mut self, which: fn(&mut StageTimes) -> &mut f64, f: impl FnOnce(&mut Self) -> R) -> R {
        let start = Instant::now();
        let r = f(self);
        *which(&mut self.sub.timers) += start.elapsed().as_secs_f64();
        r
    }

    /// Stops when a peer has failed.
    pub fn check_peers(&self) -> Result<()> {
        match self.t.failure() {
            Some(why) => Err(Error::Runtime(why.to_string())),
            None => Ok(()),
        }
    }

    /// Measures a row and the ratio (see [`Recorder::measure`]); refuses a non-finite ratio.
    pub fn measure(&mut self, ub: &Unbalance) -> Result<f64> {
        self.timed(|t| &mut t.measure, |cx| cx.measure_now(ub))
    }

    /// The unbalanced ratio alone (one reduction, no history column): the same bits as [`Cx::measure`]'s,
    /// for the steps that sample the ratio without writing a row.
    pub fn measure_ratio(&mut self, ub: &Unbalance) -> Result<f64> {
        self.timed(
            |t| &mut t.measure,
            |cx| {
                let mut r = Reduction { max: ub.max, ..Default::default() };
                r.sums[0] = ub.scale_sum;
                r.sums[1].add(ub.count as f64);
                cx.t.reduce(&mut r);
                cx.check_peers()?;
                stable(cx.sub.step, Unbalance::ratio_of(r.max, r.sums[0].value(), r.sums[1].value()))
            },
        )
    }

    /// [`Cx::measure`] without its timer.
    fn measure_now(&mut self, ub: &Unbalance) -> Result<f64> {
        let ratio = self.rec.measure(self.sh.model, self.sub, &self.groups, &mut *self.t, ub, self.entry.cycle);
        self.check_peers()?;
        stable(self.sub.step, ratio)
    }

    /// The state at the end of a stage: clocks, the fracture length of the last row, and the failure
    /// counts over the owned sub-contacts (one exact reduction; every subdomain calls this).
    pub(super) fn phase_end(&mut self) -> Result<crate::io::summary::PhaseEnd> {
        use crate::laws::joint::flags::NAMES;
        let mut r = Reduction::default();
        for st in &self.sub.sc.state[..self.sub.sc.n_owned] {
            for bit in 0..NAMES.len() {
                r.sums[bit].add(f64::from(st.now >> bit & 1));
                r.sums[NAMES.len() + bit].add(f64::from(st.past >> bit & 1));
            }
        }
        // The fluid's totals over the owned flow nodes, in the slots after the counts.
        let fl = &self.sub.flow;
        let base = 2 * NAMES.len();
        let fluid = !self.sh.model.flow.pos.is_empty();
        if fluid {
            for i in 0..fl.n_owned {
                for (k, v) in [fl.injected[i], fl.outflow[i], fl.heat_in[i], fl.heat_out[i], fl.v_in[i], fl.v_out[i]]
                    .into_iter()
                    .enumerate()
                {
                    r.sums[base + k].add(v);
                }
            }
        }
        self.t.reduce(&mut r);
        self.check_peers()?;
        let count = |k: usize| r.sums[k].value() as u64;
        let total = |k: usize| r.sums[base + k].value();
        Ok(crate::io::summary::PhaseEnd {
            time: self.sub.time,
            thermal_time: self.sub.thermal_time,
            flow_time: self.sub.flow_time,
            fracture_length: self.rec.fracture_length(),
            failed_now: NAMES.iter().enumerate().map(|(b, n)| (n.to_string(), count(b))).collect(),
            failed_ever: NAMES.iter().enumerate().map(|(b, n)| (n.to_string(), count(NAMES.len() + b))).collect(),
            relax_unconverged: std::mem::take(&mut self.unconverged),
            fluid: fluid.then(|| crate::io::summary::FluidTotals {
                injected: total(0),
                outflow: total(1),
                heat_in: total(2),
                heat_out: total(3),
                v_in: total(4),
                v_out: total(5),
            }),
        })
    }

    /// Writes the last measured row (subdomain 0).
    pub fn row(&mut self, stage: &StageSpec) -> Result<()> {
        self.timed(|t| &mut t.output, |cx| cx.write_row(stage))
    }

    /// [`Cx::row`] without its timer.
    fn write_row(&mut self, stage: &StageSpec) -> Result<()> {
        match self.hist.as_deref_mut() {
            Some(h) => h.row(self.sub.step, self.sub.time, &stage.name, &self.rec.values),
            None => Ok(()),
        }
    }

    /// Mechanical steps until the unbalanced-force ratio is below `target` (checked every 10 steps) or
    /// `max` steps. Returns the steps taken and the last ratio.
    pub fn relax(&mut self, target: f64, max: u64) -> Result<(u64, f64)> {
        let r = self.timed(|t| &mut t.relaxation, |cx| cx.relax_steps(target, max));
        if let Ok((n, _)) = r {
            self.relaxations += 1;
            self.relax_steps_taken += n;
        }
        r
    }

    /// [`Cx::relax`] without its timer.
    fn relax_steps(&mut self, target: f64, max: u64) -> Result<(u64, f64)> {
        let mut ratio = f64::NAN;
        let mut n = 0;
        let mut energy = 0.0;
        while n < max {
            let measure = (n + 1).is_multiple_of(10) || n + 1 == max;
            let ub = crate::physics::step(self.sub, &mut *self.t, measure);
            n += 1;
            self.check_peers()?;
            if self.sub.settings.kinetic_relaxation {
                // Kinetic damping: past a peak of the kinetic energy (the model's, an exact sum, so the
                // same step on every subdomain) the next step starts from rest.
                let mut r = crate::domain::Reduction::default();
                r.sums[0] = crate::physics::integrate::kinetic_energy(&self.sub.gp);
                self.t.reduce(&mut r);
                let e = r.sums[0].value();
                if e < energy {
                    self.sub.settings.reset_velocities = true;
                    energy = 0.0;
                } else {
                    energy = e;
                }
            }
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
        self.timed(|t| &mut t.checkpoints, |cx| cx.write_checkpoint(position, stage_step, cycle))
    }

    /// [`Cx::checkpoint`] without its timer.
    fn write_checkpoint(&mut self, position: usize, stage_step: u64, cycle: u64) -> Result<Option<std::path::PathBuf>> {
        if let Some(h) = self.hist.as_deref_mut() {
            h.flush()?;
        }
        // The history's record, from the subdomain that writes it to every other (ranks write the
        // metadata collectively): rows and the digest's two halves, exact in the sums.
        let mut r = Reduction::default();
        if let Some(h) = self.hist.as_deref() {
            let rec = h.record();
            r.sums[0].add(rec.rows as f64);
            r.sums[1].add((rec.digest >> 32) as f64);
            r.sums[2].add((rec.digest & 0xffff_ffff) as f64);
            r.any = true;
        }
        self.t.reduce(&mut r);
        self.history = r.any.then(|| crate::io::history::HistoryRecord {
            rows: r.sums[0].value() as u64,
            digest: (r.sums[1].value() as u64) << 32 | r.sums[2].value() as u64,
        });
        let sh = self.sh;
        #[cfg(feature = "mpi")]
        if let Some(ranks) = self.t.ranks().cloned() {
            // The rank's first subdomain writes its own rows from its columns, not from a copy.
            let leads = self.t.leads_rank();
            let parts = self.t.gather_rank(if leads { self.sub.clocks() } else { self.sub.owned_state() });
            self.check_peers()?;
            self.last_checkpoint = Instant::now();
            let Some(parts) = parts else { return Ok(None) };
            let mut sets: Vec<[&dyn crate::domain::columns::ColumnSet; 5]> = vec![self.sub.sets()];
            sets.extend(parts.iter().skip(1).map(|p| p.sets()));
            let ck = self.checkpoint_of(position, stage_step, cycle, self.sub.clocks());
            let keep = sh.checkpoints.keep;
            return checkpoint::write_parallel(&sh.checkpoint_dir, &ck, &sets, sh.model, &*ranks, keep);
        }
        // Subdomain 0 writes the file; every subdomain sends it, one entity at a time, its owned rows
        // among `piece_rows` consecutive global ids, which subdomain 0 writes as one hyperslab a dataset.
        let ck = self.checkpoint_of(position, stage_step, cycle, self.sub.clocks());
        let mut file = (self.sub.id == 0).then(|| checkpoint::RowWriter::create(&sh.checkpoint_dir, &ck));
        let piece = sh.checkpoints.piece_rows.clamp(1, u32::MAX as usize);
        for e in crate::domain::columns::Entity::ALL {
            let rows = GlobalState::count(sh.model, e);
            let by_id = self.sub.owned_by_id(e);
            let mut lo = 0;
            loop {
                let hi = (lo + piece).min(rows);
                let parts = self.t.gather_rank(self.sub.owned_range(e, &by_id, lo as u32, hi as u32));
                if let (Some(parts), Some(w)) = (parts, file.as_mut()) {
                    w.rows(e, rows, lo..hi, &parts);
                }
                if hi >= rows {
                    break;
                }
                lo = hi;
            }
        }
        let peers = self.check_peers();
        self.last_checkpoint = Instant::now();
        match (file, peers) {
            (Some(w), Ok(())) => Ok(Some(w.finish(sh.checkpoints.keep)?)),
            (Some(w), Err(e)) => {
                // Published only when every piece came: remove the temporary file.
                let _ = w.finish_abandoned();
                Err(e)
            }
            (None, r) => r.map(|_| None),
        }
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
            history: self.history,
            state,
        }
    }

    /// Gathers the state on subdomain 0 and appends it to the field files there (every subdomain calls
    /// this at the same step).
    pub fn fields_frame(&mut self) -> Result<()> {
        self.timed(|t| &mut t.output, |cx| cx.write_frame())
    }

    /// [`Cx::fields_frame`] without its timer.
    fn write_frame(&mut self) -> Result<()> {
        // Every subdomain takes part in the gather, though only rank 0's subdomain 0 holds the writer.
        if self.sh.scenario.output.fields.is_none() {
            return Ok(());
        }
        #[cfg(feature = "mpi")]
        if let Some(ranks) = self.t.ranks().cloned() {
            return self.write_frame_ranked(&*ranks);
        }
        let state = self.t.gather(self.sub.owned_state(), self.sh.model);
        self.check_peers()?;
        let (Some(state), Some(writer)) = (state, &self.sh.fields) else { return Ok(()) };
        let mut w = writer.lock().map_err(|_| Error::Runtime("fields: the writer failed earlier".into()))?;
        w.frame(self.sh.model, &state)
    }

    /// Under MPI: every rank writes its own rows of the frame into the field files (parallel HDF5). The
    /// subdomains of a rank send their parts (owned rows, and the ghost gridpoints the joints'
    /// polygons need) to the rank's first, which writes them; whether every rank wrote is agreed in one
    /// sum, so a rank's failed write stops every rank alike.
    #[cfg(feature = "mpi")]
    fn write_frame_ranked(&mut self, ranks: &dyn crate::domain::Ranks) -> Result<()> {
        let parts = self.t.gather_rank(self.sub.frame_part());
        self.check_peers()?;
        let Some(parts) = parts else { return Ok(()) };
        let (state, owned) = crate::domain::state::merge_parts(&parts);
        drop(parts);
        let [gridpoints, zones, subcontacts, bodies, _] = owned;
        let rows = crate::io::vtkhdf::FrameRows { gridpoints, zones, bodies, subcontacts };
        let written = match &self.sh.fields {
            Some(writer) => match writer.lock() {
                Ok(mut w) => w.frame_rows(self.sh.model, &state, &rows, ranks.rank() == 0),
                Err(_) => Err(Error::Runtime("fields: the writer failed earlier".into())),
            },
            None => Err(Error::Runtime("fields: this rank has no field writer".into())),
        };
        let mut failed = [u64::from(written.is_err())];
        ranks.sum_u64(&mut failed);
        match (written, failed[0]) {
            (Err(e), _) => Err(Error::Runtime(format!("fields: rank {}: {e}", ranks.rank()))),
            (Ok(()), 0) => Ok(()),
            (Ok(()), n) => Err(Error::Runtime(format!("fields: {n} other rank(s) could not write their rows"))),
        }
    }

    /// A field frame when `[output] fields.every` says one is due: the step counter crossed a multiple
    /// of it during the last step of the loop (with the relaxation steps that followed).
    pub(super) fn fields_if_due(&mut self, step_before: u64) -> Result<()> {
        let every = self.sh.scenario.output.fields.as_ref().and_then(|f| f.every);
        match every {
            Some(n) if self.sub.step / n != step_before / n => self.fields_frame(),
            _ => Ok(()),
        }
    }

    /// A mid-stage checkpoint when one is due: the step counter crossed a multiple of `every_steps`
    /// during the last step of the loop (which may have been followed by relaxation steps), or subdomain
    /// 0 has seen `every_seconds` pass (asked every 32 loop steps, one reduction, so all agree).
    pub(super) fn checkpoint_if_due(&mut self, step_before: u64, taken: u64) -> Result<()> {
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

    pub(super) fn show_progress(&mut self, stage: &StageSpec, taken: u64, limit: u64, target: f64) {
        if !taken.is_multiple_of(64) {
            return;
        }
        let Some(elapsed) = self.progress.due() else { return };
        let rate = (self.sub.step - self.progress.first_step) as f64 / elapsed.max(1e-9);
        let ratio = if stage.until.is_some() {
            format!(", ratio {:.2e} (target {target:.0e})", self.ratio)
        } else if let Some(sv) = &stage.servo {
            format!(
                ", servo at {:.0} % of {:e} m/s (unbalanced force bound {:e} N)",
                100.0 * self.sub.servo.speed,
                sv.velocity,
                sv.force
            )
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

/// `ratio` when finite; otherwise the error of a run that became unstable at `step`.
fn stable(step: u64, ratio: f64) -> Result<f64> {
    if ratio.is_finite() {
        Ok(ratio)
    } else {
        // The ratio is a reduction: every subdomain has the same one.
        Err(Error::Collective(format!("the run became unstable at step {step}: non-finite forces or heat flows")))
    }
}
