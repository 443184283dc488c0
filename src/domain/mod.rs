//! Subdomains and the transports that move halo data between them.
//!
//! Physics never sees threads or MPI: a stage works on one [`Subdomain`] and a [`Transport`] does three
//! things — refreshes the ghosts of named columns on the halo plan of their entity kind
//! ([`Transport::exchange`]; a mechanical step names `x, v`, a thermal step `temp`), combines a
//! [`Reduction`] exactly across subdomains, and gathers the owned state for a checkpoint. Packing and
//! unpacking are the column tables' ([`columns::pack`]), so a transport only moves buffers of `f64`.
//! [`Serial`] is the one-subdomain transport, [`threads::ThreadTransport`] runs one subdomain per OS
//! thread over crossbeam channels; [`run_subdomains`] starts them. An MPI transport implements the
//! same trait.

pub mod columns;
pub mod exact;
pub mod fields;
pub mod plan;
pub mod state;
pub mod subdomain;
pub mod threads;

pub use columns::{Entity, Fields};
pub use exact::ExactSum;
pub use subdomain::{OwnedState, Subdomain};

use crate::error::{Error, Result};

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
    /// Further maxima of non-negative values (one per history column of a chunk).
    pub maxes: [f64; REDUCE_SLOTS / 2],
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
        for (a, b) in self.maxes.iter_mut().zip(o.maxes.iter()) {
            *a = a.max(*b);
        }
        self.any |= o.any;
    }
}

/// Moves halo data and reduces values across subdomains.
pub trait Transport {
    /// Refreshes the columns `fields` of this subdomain's ghosts of kind `fields.entity` from their
    /// owners, on that kind's halo plan (nothing when the kind has none).
    fn exchange(&mut self, sub: &mut Subdomain, fields: Fields);
    /// Replaces `r` by its combination over all subdomains (the same result everywhere).
    fn reduce(&mut self, r: &mut Reduction);
    /// Why the run must stop, when a peer has failed (its channels closed).
    fn failure(&self) -> Option<&str>;
    /// Collects every subdomain's owned state on subdomain 0 (for a checkpoint): `Some(parts)` there, in
    /// subdomain order, `None` elsewhere.
    fn gather(&mut self, part: OwnedState) -> Option<Vec<OwnedState>>;
}

/// The transport of a model that is one subdomain: nothing crosses, reductions are the identity.
#[derive(Clone, Copy, Debug, Default)]
pub struct Serial;

impl Transport for Serial {
    fn exchange(&mut self, _sub: &mut Subdomain, _fields: Fields) {}
    fn reduce(&mut self, _r: &mut Reduction) {}
    fn failure(&self) -> Option<&str> {
        None
    }
    fn gather(&mut self, part: OwnedState) -> Option<Vec<OwnedState>> {
        Some(vec![part])
    }
}

/// The result of one subdomain's part of a run: the subdomain back, and what its body returned.
pub type Outcome<R> = Result<(Subdomain, R)>;

/// Runs `body` on every subdomain (SPMD): inline with [`Serial`] for one, else one OS thread each over a
/// [`threads::ThreadTransport`]. Subdomain 0 gets `lead` (the history writer). A panicking subdomain
/// becomes an error naming it and its message; its peers stop on the closed channels. Outcomes are in
/// subdomain order.
pub fn run_subdomains<W: Send, R: Send>(
    dec: &plan::Decomposition,
    subs: Vec<Subdomain>,
    lead: W,
    body: impl Fn(&mut Subdomain, &mut dyn Transport, Option<W>) -> Result<R> + Sync,
) -> Vec<Outcome<R>> {
    if subs.len() == 1 {
        let mut lead = Some(lead);
        return subs
            .into_iter()
            .map(|mut sub| {
                let r = body(&mut sub, &mut Serial, lead.take());
                r.map(|r| (sub, r))
            })
            .collect();
    }
    let transports = threads::ThreadTransport::create(dec, &subs);
    std::thread::scope(|scope| {
        let mut lead = Some(lead);
        let body = &body;
        let handles: Vec<_> = subs
            .into_iter()
            .zip(transports)
            .map(|(mut sub, mut t)| {
                let w = if sub.id == 0 { lead.take() } else { None };
                scope.spawn(move || -> Outcome<R> {
                    let r = body(&mut sub, &mut t, w)?;
                    Ok((sub, r))
                })
            })
            .collect();
        handles
            .into_iter()
            .enumerate()
            .map(|(p, h)| match h.join() {
                Ok(r) => r,
                Err(payload) => {
                    let msg = payload
                        .downcast_ref::<String>()
                        .cloned()
                        .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                        .unwrap_or_else(|| "unknown panic".into());
                    Err(Error::Runtime(format!("subdomain {p} panicked: {msg}")))
                }
            })
            .collect()
    })
}
