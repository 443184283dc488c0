//! Subdomains and the transports that move halo data between them.
//!
//! Physics never sees threads or MPI: a stage works on one [`Subdomain`] and the [`Transport`] moves what
//! crosses subdomain boundaries — positions and velocities of ghost gridpoints (forward, once per step;
//! see [`plan`] for why no force crosses) — and makes collective reductions. [`Serial`] is the
//! one-subdomain transport, [`threads::ThreadTransport`] runs one subdomain per OS thread over crossbeam
//! channels; an MPI transport implements the same trait.

pub mod exact;
pub mod plan;
pub mod subdomain;
pub mod threads;

pub use exact::ExactSum;
pub use subdomain::{OwnedState, Subdomain};

/// Number of exact sums carried by one reduction.
pub const REDUCE_SLOTS: usize = 16;

/// A bundle of values combined across subdomains: exact sums (order-independent, so every subdomain
/// count gives the same bits), a maximum and an "any" flag. Fixed size: passing it allocates nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reduction {
    /// Exact sums.
    pub sums: [ExactSum; REDUCE_SLOTS],
    /// Maximum.
    pub max: f64,
    /// Logical or.
    pub any: bool,
}

impl Reduction {
    /// Combines `o` into `self`.
    pub fn merge(&mut self, o: &Reduction) {
        for (a, b) in self.sums.iter_mut().zip(o.sums.iter()) {
            a.merge(b);
        }
        self.max = self.max.max(o.max);
        self.any |= o.any;
    }
}

/// Moves halo data and reduces values across subdomains.
pub trait Transport {
    /// Refreshes the positions, velocities and temperatures of this subdomain's ghost gridpoints from
    /// their owners.
    fn forward_exchange(&mut self, sub: &mut Subdomain);
    /// Refreshes one value per gridpoint (`values`, indexed like the gridpoints) at the ghosts from their
    /// owners.
    fn forward_scalars(&mut self, values: &mut [f64]);
    /// Replaces `r` by its combination over all subdomains (the same result everywhere).
    fn reduce(&mut self, r: &mut Reduction);
    /// Why the run must stop, when a peer has failed (its channels closed).
    fn failure(&self) -> Option<&str>;
    /// Collects every subdomain's owned state on subdomain 0 (for a checkpoint): `Some(parts)` there, in
    /// subdomain order, `None` elsewhere.
    fn gather_state(&mut self, part: OwnedState) -> Option<Vec<OwnedState>>;
}

/// The transport of a model that is one subdomain: nothing crosses, reductions are the identity.
#[derive(Clone, Copy, Debug, Default)]
pub struct Serial;

impl Transport for Serial {
    fn forward_exchange(&mut self, _sub: &mut Subdomain) {}
    fn forward_scalars(&mut self, _values: &mut [f64]) {}
    fn reduce(&mut self, _r: &mut Reduction) {}
    fn failure(&self) -> Option<&str> {
        None
    }
    fn gather_state(&mut self, part: OwnedState) -> Option<Vec<OwnedState>> {
        Some(vec![part])
    }
}
