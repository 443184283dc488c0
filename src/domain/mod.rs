//! Subdomains and the transports that move halo data between them.
//!
//! Physics never sees threads or MPI: a stage works on one [`Subdomain`] and a [`Transport`] does three
//! things — refreshes the ghosts of named columns on the halo plan of their entity kind
//! ([`Transport::exchange`]; a mechanical step names `x, v`, a thermal step `temp`), combines a
//! [`Reduction`] exactly across subdomains, and gathers the owned state for a checkpoint. Packing and
//! unpacking are the column tables' ([`columns::pack`]), so a transport only moves buffers of `f64`.
//! [`Serial`] is the one-subdomain transport, [`threads::ThreadTransport`] runs one subdomain per OS
//! thread over crossbeam channels; [`run_subdomains`] starts them. Under MPI (feature `mpi`) a process
//! runs a range of the subdomains, and the same thread transport sends the links that leave the
//! process through [`Ranks`] (`mpi::MpiRanks`).

pub mod columns;
pub mod exact;
pub mod fields;
pub mod forces;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod plan;
mod skeleton;
pub mod state;
pub mod stream;
pub mod subdomain;
pub mod threads;
pub mod timers;

pub use columns::{Entity, Fields};
pub use exact::ExactSum;
pub use subdomain::{OwnedState, ServoState, Subdomain};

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
    /// Further maxima (one per history column of a chunk; `unbalanced_at` also reduces negated ids and
    /// positions, with −∞ for "none here").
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

impl Reduction {
    /// Words of [`Reduction::to_words`].
    pub const WORDS: usize = REDUCE_SLOTS * ExactSum::WORDS + 1 + REDUCE_SLOTS / 2 + 1;

    /// The reduction as plain words, bits preserved (sums, max, maxes, any): what crosses between
    /// processes.
    pub fn to_words(&self, out: &mut [u64; Self::WORDS]) {
        let mut at = 0;
        for s in &self.sums {
            s.to_words(&mut out[at..at + ExactSum::WORDS]);
            at += ExactSum::WORDS;
        }
        out[at] = self.max.to_bits();
        for (k, m) in self.maxes.iter().enumerate() {
            out[at + 1 + k] = m.to_bits();
        }
        out[Self::WORDS - 1] = u64::from(self.any);
    }

    /// The reduction of [`Reduction::to_words`].
    pub fn from_words(w: &[u64; Self::WORDS]) -> Self {
        let mut r = Reduction::default();
        let mut at = 0;
        for s in r.sums.iter_mut() {
            *s = ExactSum::from_words(&w[at..at + ExactSum::WORDS]);
            at += ExactSum::WORDS;
        }
        r.max = f64::from_bits(w[at]);
        for (k, m) in r.maxes.iter_mut().enumerate() {
            *m = f64::from_bits(w[at + 1 + k]);
        }
        r.any = w[Self::WORDS - 1] != 0;
        r
    }
}

/// A halo link that crosses processes: the entities' local rows on this side, the peer rank, the
/// message tag, and the buffer (packed before a send; sized, then unpacked after a receive).
#[derive(Debug, Default)]
pub struct RemoteLink {
    /// Local rows of the entities, in the order of the plan's global ids.
    pub local: Vec<u32>,
    /// Peer rank.
    pub rank: usize,
    /// Message tag (one per entity kind and ordered pair of subdomains).
    pub tag: i32,
    /// The message.
    pub buf: Vec<f64>,
}

/// What crosses between processes (the MPI transport, `domain::mpi`, feature `mpi`): a process (rank)
/// runs a contiguous range of the subdomains on threads, and its [`threads::ThreadTransport`]s send
/// the halos of links whose peer lives on another rank through this. `exchange` is called by the
/// subdomain threads concurrently; `all_reduce` and `gather` only by one thread per rank at a time
/// (the rank's first subdomain, or the main thread outside the schedule), in the same order on
/// every rank.
pub trait Ranks: Send + Sync {
    /// This process's rank.
    fn rank(&self) -> usize;
    /// Number of ranks.
    fn size(&self) -> usize;
    /// The largest message tag allowed.
    fn max_tag(&self) -> i64;
    /// Sends every link of `sends` and receives every link of `recvs` (buffers already sized),
    /// non-blocking, and waits for all.
    fn exchange(&self, sends: &[RemoteLink], recvs: &mut [RemoteLink]);
    /// Replaces `r` by its combination over all ranks (an all-reduce with [`Reduction::merge`] as a
    /// user-defined operation: exact sums, so the bits do not depend on the order).
    fn all_reduce(&self, r: &mut Reduction);
    /// Replaces each of `v` by its wrapping sum over all ranks.
    fn sum_u64(&self, v: &mut [u64]);
    /// Sends `words` to rank 0 (blocking; messages from one rank arrive in the order sent).
    fn send_root(&self, words: &[f64]);
    /// On rank 0: the next message from rank `from`.
    fn recv_from(&self, from: usize) -> Vec<f64>;
    /// Stops every rank, after `why` is printed on stderr (exit status `code`).
    fn abort(&self, why: &str, code: i32) -> !;
}

impl std::fmt::Debug for dyn Ranks {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "rank {} of {}", self.rank(), self.size())
    }
}

/// Writes `text` to stderr in one `write` (short lines stay whole when several MPI ranks share the
/// launcher's stderr pipe; `eprintln!` writes a formatted line piece by piece).
pub fn say(text: &str) {
    use std::io::Write as _;
    let _ = std::io::stderr().lock().write_all(text.as_bytes());
}

/// Whether an MPI launcher (`mpirun`, `srun`) started this process: the variables Open MPI, MPICH
/// (PMI) and PMIx set in every rank.
pub fn launched_by_mpi() -> bool {
    ["OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"].iter().any(|v| std::env::var_os(v).is_some())
}

/// The subdomains rank `rank` of `size` runs, of `n`: a contiguous range, balanced.
pub fn rank_range(n: usize, size: usize, rank: usize) -> std::ops::Range<usize> {
    rank * n / size..(rank + 1) * n / size
}

/// Moves halo data and reduces values across subdomains.
pub trait Transport {
    /// Refreshes the columns `fields` of this subdomain's ghosts of kind `fields.entity` from their
    /// owners, on that kind's halo plan (nothing when the kind has none).
    fn exchange(&mut self, sub: &mut Subdomain, fields: Fields);
    /// Sends the corner forces this subdomain's force round keeps for other subdomains' gridpoints and
    /// puts theirs into its ghost slots (`domain::forces`, on the lists the round had when the transport
    /// was made; nothing crosses with one subdomain, or without a round).
    fn exchange_zone_forces(&mut self, _sub: &mut Subdomain) {}
    /// Replaces `r` by its combination over all subdomains (the same result everywhere).
    fn reduce(&mut self, r: &mut Reduction);
    /// Why the run must stop, when a peer has failed (its channels closed).
    fn failure(&self) -> Option<&str>;
    /// Assembles every subdomain's owned state into the global state on subdomain 0 (a threaded run's
    /// field frame): `Some` there, `None` elsewhere. Parts are scattered as they arrive. Not across MPI
    /// ranks, whose frames and checkpoints each rank writes itself ([`Transport::gather_rank`]) and
    /// whose end state streams to rank 0 (`stream`).
    fn gather(&mut self, part: OwnedState, model: &crate::model::Model) -> Option<state::GlobalState>;
    /// The other processes of an MPI job (`None` without MPI).
    fn ranks(&self) -> Option<&std::sync::Arc<dyn Ranks>> {
        None
    }
    /// This process's owned states on its first subdomain (`Some` there, in subdomain order; `None`
    /// on the others): what one MPI rank writes into a checkpoint the ranks write together.
    fn gather_rank(&mut self, part: OwnedState) -> Option<Vec<OwnedState>>;
    /// Whether this subdomain is the one [`Transport::gather_rank`] returns the parts on (which can
    /// then pass its own part empty and read its rows from the subdomain itself).
    fn leads_rank(&self) -> bool {
        true
    }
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
    fn gather(&mut self, part: OwnedState, model: &crate::model::Model) -> Option<state::GlobalState> {
        Some(state::GlobalState::from_parts(model, &[part]))
    }
    fn gather_rank(&mut self, part: OwnedState) -> Option<Vec<OwnedState>> {
        Some(vec![part])
    }
}

/// The result of one subdomain's part of a run: the subdomain back, and what its body returned.
pub type Outcome<R> = Result<(Subdomain, R)>;

/// Runs `body` on every subdomain of `subs` (SPMD): inline with [`Serial`] for one, else one OS thread
/// each over a [`threads::ThreadTransport`]. Under MPI (`ranks`), `subs` is this rank's range and the
/// transports reach the other ranks. Subdomain 0 gets `lead` (the history writer). A panicking
/// subdomain becomes an error naming it and its message; its peers stop on the closed channels. Under
/// MPI a panic, or an error of one subdomain alone, stops every rank at once ([`Ranks::abort`]): peers
/// on other ranks would otherwise wait for it forever; an [`Error::Collective`] (every subdomain meets
/// it at the same step) is returned as it is, on every rank. Outcomes are in subdomain order.
pub fn run_subdomains<W: Send, R: Send>(
    dec: &plan::Decomposition,
    subs: Vec<Subdomain>,
    lead: Option<W>,
    ranks: Option<std::sync::Arc<dyn Ranks>>,
    body: impl Fn(&mut Subdomain, &mut dyn Transport, Option<W>) -> Result<R> + Sync,
) -> Vec<Outcome<R>> {
    if subs.len() == 1 && ranks.is_none() {
        let mut lead = lead;
        return subs
            .into_iter()
            .map(|mut sub| {
                let r = body(&mut sub, &mut Serial, lead.take());
                r.map(|r| (sub, r))
            })
            .collect();
    }
    let transports = match threads::ThreadTransport::create(dec, &subs, ranks.clone()) {
        Ok(t) => t,
        // Every rank finds it from the same sums: each stops, rank 0 says why.
        Err(why) => return subs.iter().map(|_| Err(Error::Collective(why.clone()))).collect(),
    };
    std::thread::scope(|scope| {
        let mut lead = lead;
        let body = &body;
        let ranks = &ranks;
        let handles: Vec<_> = subs
            .into_iter()
            .zip(transports)
            .map(|(mut sub, mut t)| {
                let w = if sub.id == 0 { lead.take() } else { None };
                scope.spawn(move || -> Outcome<R> {
                    let Some(ranks) = ranks else {
                        let r = body(&mut sub, &mut t, w)?;
                        return Ok((sub, r));
                    };
                    let id = sub.id;
                    let run = std::panic::AssertUnwindSafe(|| body(&mut sub, &mut t, w));
                    match std::panic::catch_unwind(run) {
                        Ok(Ok(r)) => Ok((sub, r)),
                        // An error every subdomain of every rank meets at this step: each stops.
                        Ok(Err(e)) if e.is_collective() => Err(e),
                        // This subdomain's own error (not a local peer's stop): peers on other ranks
                        // wait for it, so every rank stops now, with the reason.
                        Ok(Err(e)) if t.failure().is_none() => {
                            ranks.abort(&format!("rank {}: subdomain {id}: {e}", ranks.rank()), 1)
                        }
                        Ok(Err(e)) => Err(e),
                        Err(payload) => ranks.abort(
                            &format!("rank {}: subdomain {id} panicked: {}", ranks.rank(), panic_message(&*payload)),
                            101,
                        ),
                    }
                })
            })
            .collect();
        handles
            .into_iter()
            .enumerate()
            .map(|(p, h)| match h.join() {
                Ok(r) => r,
                Err(payload) => Err(Error::Runtime(format!("subdomain {p} panicked: {}", panic_message(&*payload)))),
            })
            .collect()
    })
}

/// The message of a panic's payload.
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "unknown panic".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reduction_crosses_as_words_bit_for_bit() {
        let mut r = Reduction { max: -0.0, any: true, ..Default::default() };
        for (k, s) in r.sums.iter_mut().enumerate() {
            s.add(1e-300 * k as f64);
            s.add(-(k as f64).powi(7));
            s.add(0.1);
        }
        r.sums[3].add(f64::INFINITY);
        r.maxes[2] = f64::from_bits(0x7ff8_0000_dead_beef);
        let mut w = [0u64; Reduction::WORDS];
        r.to_words(&mut w);
        let back = Reduction::from_words(&w);
        assert_eq!(back.sums, r.sums);
        assert_eq!(back.max.to_bits(), r.max.to_bits());
        assert_eq!(back.maxes.map(f64::to_bits), r.maxes.map(f64::to_bits));
        assert!(back.any && back.sums[3].value().is_nan());
        // Merging the words' reductions is merging the reductions.
        let mut a = back;
        a.merge(&r);
        let mut b = r;
        b.merge(&r);
        assert_eq!(a.sums, b.sums);
    }

    #[test]
    fn ranks_run_contiguous_ranges_that_cover_every_subdomain() {
        for n in 1..40 {
            for size in 1..=n {
                let ranges: Vec<_> = (0..size).map(|r| rank_range(n, size, r)).collect();
                assert_eq!(ranges[0].start, 0);
                assert_eq!(ranges[size - 1].end, n);
                for w in ranges.windows(2) {
                    assert_eq!(w[0].end, w[1].start);
                }
                assert!(ranges.iter().all(|r| !r.is_empty()), "n {n}, size {size}");
            }
        }
    }
}
