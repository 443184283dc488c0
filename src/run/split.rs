//! Splitting a model into subdomains and back: the partition and this process's subdomains with their
//! state (fresh, or a checkpoint's rows), the time step agreed over every subdomain, and at the end of a
//! run on MPI ranks the state streamed back to rank 0 (`domain::stream`).

use super::{outputs, physics_of, Simulation};
use crate::domain::plan::{self, Decomposition};
use crate::domain::subdomain::{GlobalState, Lists};
use crate::domain::{Entity, Ranks, Reduction, Subdomain};
use crate::error::{Error, Result};
use crate::io::summary;
use crate::physics::timestep;
use std::path::Path;

impl Simulation {
    /// Sets the time step of a fresh state: each subdomain's stable step over what it owns (masses
    /// density-scaled there first when enabled), the exact minimum over subdomains, the safety factor or
    /// the fixed step. The same bits for any split (`physics::timestep`).
    fn set_timestep(&mut self, subs: &mut [Subdomain], ranks: Option<&dyn Ranks>) -> Result<f64> {
        let m = &self.scenario.mechanics;
        let locate =
            |f: crate::Failure| self.source.locate(&crate::scenario::PathError::new("mechanics", f.to_string()));
        let mut local: Result<f64> = Ok(f64::INFINITY);
        for sub in subs.iter_mut() {
            local = local.and_then(|d: f64| {
                Ok(d.min(timestep::local_stable_step(sub, m.safety, m.density_scaling).map_err(locate)?))
            });
        }
        let dt_min = match ranks {
            None => local?,
            Some(r) => {
                // The minimum over ranks (exact); a rank that could not compute its step stops them all.
                let mut red =
                    Reduction { max: -local.as_ref().copied().unwrap_or(f64::INFINITY), ..Default::default() };
                red.any = local.is_err();
                r.all_reduce(&mut red);
                let dt = local?;
                if red.any {
                    return Err(Error::Runtime("another MPI rank could not compute its stable time step".into()));
                }
                debug_assert!(-red.max <= dt);
                -red.max
            }
        };
        let dt = timestep::choose(dt_min, m.safety, m.timestep).map_err(locate)?;
        for sub in subs.iter_mut() {
            sub.settings.dt = dt;
        }
        Ok(dt)
    }

    /// Moves the current state into `threads` subdomains (clamped to what the model can hold), setting
    /// the time step if the state has none. [`Simulation::state`] is empty afterwards, until a run
    /// gathers it back.
    pub fn decompose(&mut self, threads: usize) -> Result<(Decomposition, Vec<Subdomain>)> {
        self.decompose_on(threads, None, None, false).map(|(d, s, _)| (d, s))
    }

    /// [`Simulation::decompose`] into `parts` subdomains, of which this process assembles only those
    /// its rank runs (all without `ranks`). Every rank partitions the same model with the same METIS
    /// seed, so all agree on the partition without sending it; the time step is the minimum over
    /// every rank's subdomains.
    /// The decomposition into `parts` subdomains and this rank's subdomains with their state; with
    /// `rows_from` (a restart) the process reads only its subdomains' rows of that checkpoint, straight
    /// into them, and on MPI ranks returns how many rows each rank read. With `release`, the model's
    /// zone corners are dropped once the subdomains hold their zones (`Model::release_zones`): a run's,
    /// when no output reads them.
    pub(super) fn decompose_on(
        &mut self,
        parts: usize,
        ranks: Option<&dyn Ranks>,
        rows_from: Option<&Path>,
        release: bool,
    ) -> Result<(Decomposition, Vec<Subdomain>, Option<Vec<u64>>)> {
        if self.model.zones.is_released() {
            return Err(Error::Runtime(
                "this model was split for a run and its zones released: build a new Simulation to split it again"
                    .into(),
            ));
        }
        let t0 = std::time::Instant::now();
        let (rank, size) = ranks.map(|r| (r.rank(), r.size())).unwrap_or((0, 1));
        let dec = if parts <= 1 {
            Decomposition {
                parts: 1,
                first: 0,
                lists: vec![Lists::whole(&self.model)],
                halos: Vec::new(),
                cost: vec![0],
                requested: parts,
            }
        } else {
            // Planned here: this rank's subdomains alone.
            plan::decompose_range(&self.model, parts, |n| crate::domain::rank_range(n, size, rank))?
        };
        if dec.len() < size {
            return Err(Error::Runtime(format!(
                "the model splits into only {} subdomain(s), fewer than the {size} MPI ranks: run on fewer ranks",
                dec.len()
            )));
        }
        if let Some(r) = ranks {
            let largest = crate::domain::threads::ThreadTransport::largest_tag(dec.len());
            if largest > r.max_tag() {
                return Err(Error::Runtime(format!(
                    "{} subdomains need MPI message tags up to {largest}; this MPI allows {}",
                    dec.len(),
                    r.max_tag()
                )));
            }
        }
        let receive = self.receives_ghost_forces(&dec, ranks);
        let t1 = std::time::Instant::now();
        self.setup.setup_partition = (t1 - t0).as_secs_f64();
        let mine = dec.planned();
        debug_assert_eq!(mine, crate::domain::rank_range(dec.len(), size, rank));
        let damping = self.scenario.mechanics.damping;
        let physics = physics_of(&self.scenario);
        let mut subs: Vec<Subdomain> = mine
            .map(|p| {
                let l = dec.list(p);
                let mut s = Subdomain::skeleton(&self.model, &self.state, l, p as u32, damping, physics);
                s.settings.kinetic_bodies =
                    self.scenario.mechanics.body_damping == crate::scenario::BodyDamping::Kinetic;
                if receive {
                    s.receive_ghost_forces(l.ghost_gp_owner.clone(), l.ghost_zone_owner.clone());
                }
                s
            })
            .collect();
        let t2 = std::time::Instant::now();
        self.setup.setup_assemble = (t2 - t1).as_secs_f64();
        let mut read = None;
        if let Some(path) = rows_from {
            // A restart's rows, read into the subdomains (the state holds the checkpoint's clocks).
            let counts = outputs::read_rows(path, &mut subs, ranks)?;
            read = ranks.map(|_| counts);
            self.setup.setup_read += t2.elapsed().as_secs_f64();
        }
        let t3 = std::time::Instant::now();
        let fresh = self.state.dt == 0.0;
        let state = std::mem::take(&mut self.state);
        if rows_from.is_none() {
            Subdomain::distribute(&self.model, state, &mut subs);
        }
        // After the distribution: a fresh run's masses and capacities are summed from the zones
        // (`Init::Lumped`).
        if release {
            self.model.release_zones();
        }
        if fresh {
            self.set_timestep(&mut subs, ranks)?;
        }
        self.setup.setup_state = t3.elapsed().as_secs_f64();
        for s in &mut subs {
            let t = &mut s.timers;
            (t.setup_build, t.setup_read) = (self.setup.setup_build, self.setup.setup_read);
            (t.setup_partition, t.setup_assemble, t.setup_state) =
                (self.setup.setup_partition, self.setup.setup_assemble, self.setup.setup_state);
        }
        Ok((dec, subs, read))
    }

    /// Whether the subdomains of `dec` receive their ghost zones' forces (`mechanics.ghost_zones`,
    /// `domain::forces`): asked for, or under `auto` when the ghost zones are at least
    /// [`GhostZones::RECEIVE_FROM`](crate::scenario::GhostZones::RECEIVE_FROM) of the owned ones over
    /// every subdomain (summed over the ranks), the discretisation is not mixed, and no process runs
    /// more subdomains than it has cores (`std::thread::available_parallelism`; agreed over the ranks):
    /// on oversubscribed cores the round's second wait for the neighbours cost more than the ghost
    /// zones at every count measured (benches/README.md). Never with one subdomain.
    fn receives_ghost_forces(&self, dec: &Decomposition, ranks: Option<&dyn Ranks>) -> bool {
        use crate::scenario::GhostZones;
        let m = &self.scenario.mechanics;
        if dec.len() <= 1 || m.mixed {
            return false;
        }
        match m.ghost_zones {
            GhostZones::Compute => false,
            GhostZones::Receive => true,
            GhostZones::Auto => {
                // Ghost zones, owned zones, processes with more subdomains than cores.
                let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
                let mut zones = [0u64, 0, u64::from(dec.planned().len() > cores)];
                for p in dec.planned() {
                    let l = dec.list(p);
                    zones[0] += l.ghost_zones.len() as u64;
                    zones[1] += l.owned_zones.len() as u64;
                }
                if let Some(r) = ranks {
                    r.sum_u64(&mut zones);
                }
                zones[2] == 0 && zones[1] > 0 && zones[0] as f64 >= GhostZones::RECEIVE_FROM * zones[1] as f64
            }
        }
    }

    /// The end of a run on MPI ranks: every rank sends its subdomains' records to rank 0, then streams
    /// their owned state to it slice by slice (`domain::stream`). Rank 0 hashes every hashed column as
    /// it arrives and keeps only the columns the summaries read (`summary::reads`; the rest of its
    /// `state` is empty), so that no rank ever holds the whole end state. `Some((records in subdomain
    /// order, state hash))` on rank 0.
    pub(super) fn gather_ranks(
        &mut self,
        r: &dyn Ranks,
        subs: Vec<Subdomain>,
        dec: &Decomposition,
    ) -> Option<(Vec<summary::SubdomainRecord>, u64)> {
        use crate::domain::columns::HASH;
        let mut records: Vec<summary::SubdomainRecord> =
            subs.iter().map(|s| summary::SubdomainRecord::of(s, dec)).collect();
        let root = r.rank() == 0;
        if root {
            for from in 1..r.size() {
                let words = r.recv_from(from);
                if !words.len().is_multiple_of(summary::SubdomainRecord::WORDS) {
                    // The sender may still be sending: only stopping every rank ends it.
                    r.abort(&format!("rank 0: the end records from rank {from}: {} words", words.len()), 1);
                }
                records.extend(
                    words.chunks_exact(summary::SubdomainRecord::WORDS).map(summary::SubdomainRecord::from_words),
                );
            }
            records.sort_by_key(|s| s.id);
        } else {
            r.send_root(&records.iter().flat_map(|x| x.to_words()).collect::<Vec<f64>>());
        }
        let refs: Vec<&Subdomain> = subs.iter().collect();
        let mut state = refs.first().map(|s| s.clocks()).unwrap_or_default();
        let mut hasher = summary::StateHasher::new(&state);
        let profile = self.scenario.output.profile.is_some();
        let mut kept: [Vec<(usize, Vec<f64>)>; 5] = Default::default();
        let want =
            |e: Entity, c: &crate::domain::columns::ColumnInfo| c.has(HASH) || summary::reads(e, c.name, profile);
        let streamed =
            crate::domain::stream::stream_columns(r, &self.model, &refs, &want, &mut |e, k, c, ids, lanes| {
                if c.has(HASH) {
                    if ids.start == 0 {
                        hasher.column(c.name);
                    }
                    hasher.lanes(lanes);
                }
                if summary::reads(e, c.name, profile) {
                    let cols = &mut kept[e.index()];
                    if cols.last().is_none_or(|l| l.0 != k) {
                        cols.push((k, Vec::new()));
                    }
                    if let Some(l) = cols.last_mut() {
                        l.1.extend_from_slice(lanes);
                    }
                }
            });
        if let Err(why) = streamed {
            r.abort(&format!("rank 0: the end state: {why}"), 1);
        }
        drop(refs);
        drop(subs);
        if !root {
            return None;
        }
        for e in Entity::ALL {
            let set = state.set_mut(e);
            set.set_global(Vec::new(), GlobalState::count(&self.model, e));
            for (k, lanes) in std::mem::take(&mut kept[e.index()]) {
                set.column_mut(k).set_lanes(&lanes);
            }
        }
        self.state = state;
        Some((records, hasher.digest()))
    }
}
