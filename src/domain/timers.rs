//! Wall-clock timers of a run's parts: scratch of a subdomain, reported in `summary.json`
//! (`stage_seconds`, `subdomains.stage_seconds`) and by `granite bench`. Not state: never checkpointed
//! or hashed, so a restart starts them at zero.
//!
//! Two levels. The stages of a mechanical step (`contacts`, `blocks` with its `ghost_zones`, `halo`)
//! add up over every mechanical step, a relaxation's included. The parts of a run (`conduction`,
//! `flow`, `fluid_heat`, `relaxation`, `checkpoints`, `output`) say where a heating–cooling cycle's
//! wall time goes: `relaxation` holds the mechanical steps of thermal stages' relaxations (so it
//! overlaps the step stages), the others are disjoint from each other and from the mechanical steps.

/// Declares [`StageTimes`] once: the struct, its field count and its conversion to and from words (the
/// form in which MPI ranks send their subdomains' records).
macro_rules! stage_times {
    ($( $(#[$attr:meta])* $name:ident ),* $(,)?) => {
        /// Wall seconds spent in each part, accumulated (scratch, not state).
        #[derive(Clone, Copy, Debug, Default, serde::Serialize)]
        pub struct StageTimes {
            $( $(#[$attr])* pub $name: f64, )*
        }

        impl StageTimes {
            /// Number of timers.
            pub const N: usize = [$(stringify!($name)),*].len();
            /// The timers in declaration order.
            pub fn to_words(&self) -> [f64; Self::N] {
                [$(self.$name),*]
            }
            /// Each timer less `earlier`'s: what accumulated since.
            pub fn since(&self, earlier: &Self) -> Self {
                Self { $( $name: self.$name - earlier.$name, )* }
            }
            /// The timers of [`StageTimes::to_words`].
            pub fn from_words(w: &[f64]) -> Self {
                let mut it = w.iter().copied();
                Self { $( $name: it.next().unwrap_or(0.0), )* }
            }
        }
    };
}

stage_times! {
    /// Contact forces.
    contacts,
    /// Zone forces, gather and integration, block by block (and rigid bodies).
    blocks,
    /// Halo exchange (forward), including waiting for neighbours.
    halo,
    /// Of `blocks`: the ghost zones, computed here for the owned gridpoints they touch (the redundant
    /// work that replaces a reverse exchange of partial forces; mechanical steps without the mixed
    /// discretisation).
    ghost_zones,
    /// The force round (`mechanics.ghost_zones = "receive"`, `domain::forces`; absent otherwise): the
    /// ghost zones' corner forces received from their owners, including waiting for them.
    #[serde(skip_serializing_if = "is_zero")]
    force_round,
    /// A second exchange round after the forward one (`granite bench --second-round` only; absent
    /// otherwise): x, v and temp sent again, unchanged, to the same neighbours — the measured price of the
    /// extra message round a reverse exchange of partial forces would add.
    #[serde(skip_serializing_if = "is_zero")]
    second_round,
    /// Conduction in the rock: every thermal step's heat flows, gather, temperature update and exchange.
    conduction,
    /// The fluid's flow: the implicit pressure solve of each thermal step with a flow network, the
    /// explicit interval of each hydro step (apertures, wetting, the network's exchange included).
    flow,
    /// The heat the fluid carries and exchanges with the fracture faces (`physics::fluid_heat`).
    fluid_heat,
    /// The mechanics relaxed under thermal strains inside thermal stages: mechanical steps and their
    /// measuring (overlaps `contacts`, `blocks`, `halo`).
    relaxation,
    /// Measuring: history values and unbalance ratios (exact reductions over the subdomains).
    measure,
    /// Checkpoints: gathering the state and writing the file.
    checkpoints,
    /// History rows and field frames (gathering and writing).
    output,
    /// Setup, the process's that holds the subdomain (the same on each of its subdomains; absent from a
    /// phase): building the model (every MPI rank builds the whole model).
    #[serde(skip_serializing_if = "is_zero")]
    setup_build,
    /// Setup: reading the checkpoint a run restarts from (on MPI ranks each rank's metadata and rows).
    #[serde(skip_serializing_if = "is_zero")]
    setup_read,
    /// Setup: the partition (METIS) and the plans of this process's subdomains.
    #[serde(skip_serializing_if = "is_zero")]
    setup_partition,
    /// Setup: this process's subdomains' constant columns (`Subdomain::skeleton`).
    #[serde(skip_serializing_if = "is_zero")]
    setup_assemble,
    /// Setup: their state (the initial rows, or the checkpoint's rows moved in) and the time step.
    #[serde(skip_serializing_if = "is_zero")]
    setup_state,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}
