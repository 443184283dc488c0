//! The end state as the summary sees it: `state_hash` over the whole state in global order (or fed slice
//! by slice as MPI rank 0 receives it, [`StateHasher`]), and which columns the summaries read ([`reads`]),
//! what rank 0 keeps of a streamed end state.

/// Hash of the state in global-id order (independent of the partition): the clocks (step, time, dt,
/// thermal dt, thermal time, fluid time; not a servo's speed or peak, which every servo stage leaves at 0
/// when it ends, and which the checkpoints' own checksum holds mid-stage), then for each entity kind in turn every column declared [`HASH`] — which is
/// every checkpointed column: positions, velocities, masses, held components and values, loads,
/// temperatures, capacities, thermal conditions, stresses, reference temperatures, joint states, rigid
/// bodies — as the raw IEEE-754 bits of their lanes.
///
/// [`HASH`]: crate::domain::columns::HASH
pub fn state_hash(state: &crate::domain::subdomain::GlobalState) -> u64 {
    use crate::domain::columns::HASH;
    let mut h = StateHasher::new(state);
    for set in state.sets() {
        for (k, c) in set.infos().iter().enumerate() {
            if c.has(HASH) {
                h.column(c.name);
                h.lanes(&set.column(k).to_lanes());
            }
        }
    }
    h.digest()
}

/// [`state_hash`] fed piece by piece: the clocks, then each [`HASH`] column's name and its lanes in
/// global order, in as many pieces as wanted — how MPI rank 0 hashes the end state as it streams in
/// (`domain::stream`) without gathering it. Every `HASH` column is checkpointed, so the stream carries
/// them all (`domain::columns` tests).
///
/// [`HASH`]: crate::domain::columns::HASH
pub struct StateHasher(xxhash_rust::xxh3::Xxh3);

impl StateHasher {
    /// Starts with the clocks of `clocks`.
    pub fn new(clocks: &crate::domain::subdomain::GlobalState) -> Self {
        let mut h = xxhash_rust::xxh3::Xxh3::new();
        h.update(&clocks.step.to_le_bytes());
        for x in [clocks.time, clocks.dt, clocks.dt_th, clocks.thermal_time, clocks.flow_time] {
            h.update(&x.to_bits().to_le_bytes());
        }
        Self(h)
    }
    /// A column starts.
    pub fn column(&mut self, name: &str) {
        self.0.update(name.as_bytes());
    }
    /// Lanes of the column's next rows.
    pub fn lanes(&mut self, lanes: &[f64]) {
        for x in lanes {
            self.0.update(&x.to_bits().to_le_bytes());
        }
    }
    /// The hash.
    pub fn digest(&self) -> u64 {
        self.0.digest()
    }
}

/// Whether a summary of the run's end reads column `name` of kind `e` from the gathered state (with
/// `profile`, `[output] profile`'s zone stresses): what MPI rank 0 keeps of the end state it streams
/// (`run::Simulation`), the rest hashed and dropped slice by slice. The summaries read the
/// temperatures and heat terms of the gridpoints, the joints' states and the whole flow network; a
/// column read but not kept would be empty on rank 0, so `tests/mpi.rs` holds the summaries of ranks
/// equal to those of threads.
pub fn reads(e: crate::domain::Entity, name: &str, profile: bool) -> bool {
    use crate::domain::Entity;
    match e {
        Entity::Gridpoint => matches!(name, "temp" | "capacity" | "t0" | "heat_bc"),
        Entity::Zone => profile && name == "stress",
        Entity::SubContact => name == "state",
        Entity::Body => false,
        Entity::FlowNode => true,
    }
}
