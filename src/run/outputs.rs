//! The files of a run: what rank 0 opens before the first step (the output directory's lock, the
//! history, the scenario as run, the field writer) and what every rank reads there (the checkpoint of a
//! restart), and what rank 0 writes after the last one (`summary.json`, `profile.csv`,
//! `fracture.csv`) from the gathered state.

use super::{physics_of, RunOptions, Simulation};
use crate::domain::plan::Decomposition;
use crate::error::{Error, Result};
use crate::io::checkpoint;
use crate::io::history::HistoryWriter;
use crate::io::summary::{self, SubdomainSummary, Summary};
use std::path::Path;

/// What a run opened before its first step.
pub(super) struct Outputs {
    /// The output directory's lock (rank 0).
    pub lock: Option<crate::io::lock::DirLock>,
    /// Where the schedule resumes.
    pub resume: super::Resume,
    /// The restart, for `summary.json` (rank 0).
    pub restart_record: Option<summary::RestartRecord>,
    /// `history.csv` (rank 0).
    pub hist: Option<HistoryWriter>,
    /// The field files (rank 0, with `[output] fields`).
    pub fields: Option<crate::io::vtkhdf::FieldWriter>,
    /// Whether the starting state is written as a field frame.
    pub fields_initial: bool,
    /// At a restart, the checkpoint whose rows are still to read: `open_outputs` read its metadata
    /// alone, and each process reads its subdomains' rows once they are made (`decompose_on`).
    pub rows_from: Option<std::path::PathBuf>,
}

/// The outputs of a run that `summary.json` records a digest of (`validate --reuse` reads only intact ones).
const DIGESTED: [&str; 4] = ["scenario.toml", "history.csv", "profile.csv", "fracture.csv"];

impl Simulation {
    /// Opens the run's files in `out` (rank 0 alone: only it creates, locks and writes there) and, at a
    /// restart, reads the checkpoint's metadata into the state (every rank), the rows left to
    /// `decompose_on`, which reads them into the subdomains once they are made.
    pub(super) fn open_outputs(&mut self, out: &Path, opts: &RunOptions, root: bool) -> Result<Outputs> {
        let ckdir = out.join("checkpoints");
        // checkpoint it restarts from.
        let lock = if root {
            std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
            let lock = crate::io::lock::DirLock::acquire(out)?;
            // A FIFO or a device in place of an output would block the run's first write for ever.
            for file in DIGESTED.iter().chain(&["summary.json"]) {
                crate::io::ensure_regular_or_absent(&out.join(file))?;
            }
            checkpoint::remove_temporaries(&ckdir);
            Some(lock)
        } else {
            None
        };
        let mut resume = super::Resume { ratio: f64::NAN, ..Default::default() };
        let mut restart_record = None;
        let mut hist = None;
        let mut rows_from = None;
        match &opts.restart {
            None if root => hist = Some(HistoryWriter::create(&out.join("history.csv"), &self.columns())?),
            None => {}
            Some(file) => {
                let latest = file.as_os_str() == "latest";
                let file = if latest { checkpoint::latest(&ckdir)? } else { file.clone() };
                let t0 = std::time::Instant::now();
                // Every checksum is checked before an output is touched (the history resumed, the field
                // files cut back), a slice of a dataset at a time (`latest` checked its pick so
                // already): a damaged file then costs no row of them. Every rank reads the same file,
                // so every rank meets what is wrong with it, and rank 0 says it for the job.
                if !latest {
                    checkpoint::verify(&file).map_err(|e| match e {
                        Error::Runtime(m) => Error::Collective(m),
                        e => e,
                    })?;
                }
                // The metadata alone: the rows go straight into the subdomains once they are made
                // (`read_rows`, which checks the sums of what it read again), on threads as on ranks.
                let (ck, part) = checkpoint::read_part(&file, &checkpoint::Want::default())?;
                checkpoint::check_model(&file, &ck, &part.rows, &self.scenario.name, &self.model)?;
                rows_from = Some(file.clone());
                self.setup.setup_read = t0.elapsed().as_secs_f64();
                checkpoint::check_same_scenario(&file, &ck, &self.scenario, opts.restart_force)?;
                let entries = self.scenario.schedule().len();
                if ck.stage as usize > entries {
                    return Err(Error::Runtime(format!(
                        "{}: checkpoint at schedule entry {}, the scenario's schedule has {entries}",
                        file.display(),
                        ck.stage,
                    )));
                }
                resume = super::Resume {
                    position: ck.stage as usize,
                    stage_step: ck.stage_step,
                    stages_done: ck.stages_done.clone(),
                    ratio: ck.ratio,
                };
                self.state = ck.state;
                if root {
                    let resumed =
                        HistoryWriter::resume(&out.join("history.csv"), &self.columns(), self.state.step, ck.history)?;
                    let w = resumed.writer;
                    let history = match (w.started_at, resumed.damaged) {
                        (None, _) => "continued".to_string(),
                        (Some(step), Some(damaged)) => {
                            let why = format!(
                                "started at step {step}: {}/history.csv {damaged} (damaged); the old file is kept as \
                                 history.csv.damaged",
                                out.display()
                            );
                            eprintln!("granite: warning: history.csv {why}");
                            why
                        }
                        (Some(step), None) => {
                            let why = format!(
                                "started at step {step}: {} has no history.csv with these columns to continue",
                                out.display()
                            );
                            eprintln!("granite: note: history.csv {why}");
                            why
                        }
                    };
                    restart_record = Some(summary::RestartRecord {
                        checkpoint: file.display().to_string(),
                        step: self.state.step,
                        history,
                        rows_read_per_rank: None,
                        rows_in_file: None,
                    });
                    hist = Some(w);
                }
            }
        }
        let (mut fields, mut fields_initial) = (None, false);
        if root {
            // The scenario as run (after --set overrides): `granite plot` reads its [reference] back.
            let as_run = out.join("scenario.toml");
            std::fs::write(&as_run, &self.scenario_text).map_err(|e| Error::io(&as_run, e))?;
            (fields, fields_initial) = self.field_writer(out, opts.restart.is_some())?;
        }
        Ok(Outputs { lock, resume, restart_record, hist, fields, fields_initial, rows_from })
    }

    /// The field writer of a run with `[output] fields` (`DIR/fields/`): new, or continued from the
    /// state's step at a restart; and whether the starting state is to be written as a frame.
    fn field_writer(&self, out: &Path, restart: bool) -> Result<(Option<crate::io::vtkhdf::FieldWriter>, bool)> {
        use crate::io::vtkhdf::FieldWriter;
        if self.scenario.output.fields.is_none() {
            return Ok((None, false));
        }
        let dir = out.join("fields");
        let thermal = self.thermal_clock();
        if !restart {
            return Ok((Some(FieldWriter::create(&dir, &self.model, thermal)?), true));
        }
        let (w, note) = FieldWriter::resume(&dir, &self.model, self.state.step, thermal)?;
        if let Some(why) = &note {
            eprintln!("granite: note: fields: {why}");
        }
        Ok((Some(w), note.is_some()))
    }

    /// Whether the field frames' time is the thermal clock: in a run with thermal stages (issue 35).
    fn thermal_clock(&self) -> bool {
        self.scenario.stages.iter().any(|s| s.kind.rules().conducts)
    }

    /// Under MPI, the field files rank 0 made or continued (`fields`, its writer) opened again by every
    /// rank together, so that each writes its own rows of a frame (parallel HDF5): rank 0 closes its
    /// files and tells every rank how many frames they hold; every rank learns whether all could open.
    #[cfg(feature = "mpi")]
    pub(super) fn open_fields_ranked(
        &self,
        out: &Path,
        ranks: &dyn crate::domain::Ranks,
        fields: Option<crate::io::vtkhdf::FieldWriter>,
    ) -> Result<crate::io::vtkhdf::FieldWriter> {
        use crate::io::vtkhdf::FieldWriter;
        let (frames, last) = fields.map_or((0, None), FieldWriter::into_position);
        let mut at = [frames as u64, last.map_or(0, |s| s + 1)];
        ranks.sum_u64(&mut at);
        let (frames, last) = (at[0] as usize, at[1].checked_sub(1));
        let w = FieldWriter::open_ranked(&out.join("fields"), &self.model, frames, last, self.thermal_clock());
        let mut failed = [u64::from(w.is_err())];
        ranks.sum_u64(&mut failed);
        match (w, failed[0]) {
            (Err(e), _) => Err(Error::Runtime(format!("fields: rank {}: {e}", ranks.rank()))),
            (Ok(w), 0) => Ok(w),
            (Ok(_), n) => Err(Error::Runtime(format!("fields: {n} other rank(s) could not open the field files"))),
        }
    }

    /// The end of a run on rank 0, from the gathered state (on MPI ranks only its columns that the
    /// summaries read, `summary::reads`) and its `state_hash`: `summary.json` (returned too), and
    /// `profile.csv` and `fracture.csv` when the scenario asks for them.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn finish(
        &self,
        out: &Path,
        opts: &RunOptions,
        dec: &Decomposition,
        records: &[summary::SubdomainRecord],
        restart_record: Option<summary::RestartRecord>,
        driven: super::schedule::Driven,
        wall: f64,
        state_hash: u64,
    ) -> Result<Summary> {
        let (threads, size) = (opts.threads, opts.ranks.as_ref().map(|r| r.size()).unwrap_or(1));
        let (failure_now, failure_past) = summary::failure_counts(&self.state.sc.state);
        let subdomains = SubdomainSummary::of(dec, records);
        let stage_seconds = records.first().map(|s| s.timers).unwrap_or_default();
        let mut summary = Summary {
            scenario: self.scenario.name.clone(),
            granite_version: env!("CARGO_PKG_VERSION").into(),
            counts: self.counts(),
            steps: self.state.step,
            time: self.state.time,
            timestep: self.state.dt,
            wall_seconds: wall,
            stepping_seconds: driven.stepping,
            stage_seconds,
            failure_now,
            failure_past,
            joints: self.model.joints.iter().map(summary::JointSummary::of).collect(),
            subdomains,
            temperature: summary::TemperatureSummary::of(&self.model, &self.state),
            thermal_time: self.state.thermal_time,
            flow: summary::FlowSummary::of(&self.model, &self.state, self.scenario.output.fracture_profile.as_ref()),
            fractures: summary::FractureSummary::of(&self.model, &self.state),
            seasons: summary::SeasonSummary::of(
                &driven.stages,
                self.scenario.thermal.initial_temperature,
                crate::physics::coupling::capacity(&self.scenario.flow),
            ),
            heat: (physics_of(&self.scenario) & crate::domain::columns::HEAT != 0)
                .then(|| summary::HeatSummary::of(&self.model, &self.state)),
            stages: driven.stages,
            stopped_at: driven.stopped,
            phase_profile: driven.profile,
            state_hash: format!("{state_hash:016x}"),
            history_points: self
                .scenario
                .history
                .iter()
                .filter_map(|h| h.point.map(|p| (h, p)))
                .map(|(h, p)| {
                    let g = crate::io::history::nearest_gridpoint(&self.model, p);
                    let x = self.model.position(g);
                    let d = (x - crate::model::geometry::Vec3::new(p[0], p[1], p[2])).norm();
                    summary::HistoryPoint {
                        column: h.name.clone(),
                        gridpoint: g,
                        position: [x.x, x.y, x.z],
                        distance: d,
                    }
                })
                .collect(),
            run: summary::RunRecord {
                command_line: opts.command_line.clone(),
                overrides: self.source.settings.clone(),
                threads,
                ranks: size,
                restart: restart_record,
                source_commit: summary::SOURCE_COMMIT.map(String::from),
                date: summary::utc_date(
                    std::time::SystemTime::now()
                        .duration_since(std::time::UNIX_EPOCH)
                        .map(|d| d.as_secs().saturating_sub(wall as u64))
                        .unwrap_or(0),
                ),
            },
            outputs: Default::default(),
        };
        if let Some(spec) = &self.scenario.output.profile {
            let t_ref = spec.reference_temperature.unwrap_or(self.scenario.thermal.initial_temperature);
            let rows = crate::io::profile::rows(&self.model, &self.state, spec, t_ref);
            crate::io::profile::write(&out.join("profile.csv"), &rows)?;
        }
        if let Some(spec) = &self.scenario.output.fracture_profile {
            let axis = crate::scenario::axis(Some(spec.component.as_str())).unwrap_or(0);
            let rows = crate::io::profile::fracture_rows(&self.model, &self.state, spec.point, axis);
            crate::io::profile::write_fracture(&out.join("fracture.csv"), &rows)?;
        }
        for file in DIGESTED {
            let path = out.join(file);
            if path.exists() {
                summary.outputs.insert(file.to_string(), summary::file_digest(&path)?);
            }
        }
        let json = serde_json::to_string_pretty(&summary).map_err(|e| Error::Runtime(e.to_string()))?;
        let path = out.join("summary.json");
        std::fs::write(&path, json + "\n").map_err(|e| Error::io(&path, e))?;
        Ok(summary)
    }
}

/// This process's rows of the checkpoint `path` moved into its subdomains `subs` (skeletons): every row
/// they hold, read by hyperslab in runs of at most 65 536 rows and set into them as each run arrives
/// (`checkpoint::read_part_into`, `RowPlacer`), so that the rows are never held twice nor the state
/// whole; then
/// the datasets' checksums verified over the owned rows — under MPI every rank's together (each row
/// is owned by one subdomain, so the sums add up to the file's), in one wrapping sum that also carries
/// whether each rank could read and how many rows it read. A damaged dataset is an error every rank
/// meets; a rank that could not read says so, the others that another could not. Returns the rows read
/// per rank.
pub(super) fn read_rows(
    path: &Path,
    subs: &mut [crate::domain::Subdomain],
    ranks: Option<&dyn crate::domain::Ranks>,
) -> Result<Vec<u64>> {
    let mut want = checkpoint::Want::default();
    for e in crate::domain::Entity::ALL {
        let (mut held, mut owned) = (Vec::new(), Vec::new());
        for s in subs.iter() {
            let set = s.sets()[e.index()];
            held.extend_from_slice(set.global());
            owned.extend_from_slice(&set.global()[..set.n_owned()]);
        }
        held.sort_unstable();
        held.dedup();
        owned.sort_unstable();
        want.held[e.index()] = held;
        want.owned[e.index()] = owned;
    }
    // Each run of rows read set straight into the subdomains that hold some of them.
    let mut placer = crate::domain::subdomain::RowPlacer::new(subs.len());
    let mut sink = |e: crate::domain::Entity, k, first, lanes: &[f64]| {
        placer.place(subs, &want.held[e.index()], e, k, first, lanes)
    };
    let read = checkpoint::read_part_into(path, &want, &mut sink);
    let n = checkpoint::datasets().len();
    let (rank, size) = ranks.map(|r| (r.rank(), r.size())).unwrap_or((0, 1));
    let mut sums = vec![0u64; n + 1 + size];
    match &read {
        Ok((_, part)) if part.sums.len() == n => {
            for (k, d) in part.sums.iter().enumerate() {
                sums[k] = d.4;
            }
        }
        _ => sums[n] = 1,
    }
    sums[n + 1 + rank] = want.held.iter().map(|h| h.len() as u64).sum();
    if let Some(r) = ranks {
        r.sum_u64(&mut sums);
    }
    let (_, part) = read?;
    if sums[n] > 0 {
        return Err(Error::Runtime(format!(
            "{}: another MPI rank could not read its rows of the checkpoint (its message says why)",
            path.display()
        )));
    }
    if let Some(at) = part.mismatched(&sums[..n]).first() {
        return Err(Error::Collective(format!(
            "{}: not a valid granite checkpoint: {at}: checksum mismatch (damaged data)",
            path.display()
        )));
    }
    Ok(sums[n + 1..].to_vec())
}
