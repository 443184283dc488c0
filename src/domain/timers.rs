//! Wall-clock timers of the step's stages: scratch of a subdomain, summed into `summary.json`
//! (`stage_seconds`) and `granite bench`. Not state: never checkpointed or hashed.

/// Wall seconds spent in each stage of the step, accumulated (scratch, not state).
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct StageTimes {
    /// Contact forces.
    pub contacts: f64,
    /// Zone forces, gather and integration, block by block (and rigid bodies).
    pub blocks: f64,
    /// Halo exchange (forward), including waiting for neighbours.
    pub halo: f64,
    /// Of `blocks`: the ghost zones, computed here for the owned gridpoints they touch (the redundant
    /// work that replaces a reverse exchange of partial forces; mechanical steps without the mixed
    /// discretisation).
    pub ghost_zones: f64,
    /// A second exchange round after the forward one (`granite bench --second-round` only; absent
    /// otherwise): x, v and temp sent again, unchanged, to the same neighbours — the measured price of the
    /// extra message round a reverse exchange of partial forces would add.
    #[serde(skip_serializing_if = "is_zero")]
    pub second_round: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}
