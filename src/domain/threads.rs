//! One OS thread per subdomain; halo buffers and reductions pass through crossbeam channels.
//!
//! Exchange: for every entity kind with a halo plan and every ordered pair of neighbours there is a data
//! channel and a return channel of capacity 1. The sender takes its buffer back from the return channel
//! (pre-filled with one buffer at start), packs the named columns of the entities the neighbour reads
//! (`columns::pack`), and sends it; the receiver unpacks into its ghosts and returns the buffer. Buffers
//! keep their capacity, so a step allocates nothing, and no array is shared between threads. Reductions
//! go up to subdomain 0 and back down, as fixed-size values. When a thread dies its channel ends drop:
//! every peer blocked on it gets an error, records it in [`Transport::failure`] and stops at the end of
//! the step — a failure never deadlocks the others. The force round of received ghost-zone forces
//! (`domain::forces`) has links of its own, made from each end's round: the corner forces it keeps for
//! the neighbour, and the ghost slots they fill.
//!
//! Under MPI ([`Ranks`]) a process runs a contiguous range of the subdomains ([`super::rank_range`]);
//! a link whose peer lives on another rank is a [`RemoteLink`], sent and received non-blocking through
//! the ranks (all of a step's remote links at once), while links inside the process stay channels.
//! Each rank's first subdomain is its leader: it combines its rank's reductions and gathers, and does
//! the cross-rank all-reduce and gather for them. The bytes packed and unpacked are the same either
//! way, so the ghosts, and every bit after, are the same for any mix of ranks and threads.

use super::columns::{self, ColumnSet, Entity, Fields};
use super::plan::Decomposition;
use super::state::GlobalState;
use super::{OwnedState, Ranks, Reduction, RemoteLink, Subdomain, Transport};
use crossbeam_channel::{bounded, Receiver, Sender};
use std::sync::Arc;

struct SendLink {
    local: Vec<u32>,
    data: Sender<Vec<f64>>,
    back: Receiver<Vec<f64>>,
}

struct RecvLink {
    local: Vec<u32>,
    data: Receiver<Vec<f64>>,
    back: Sender<Vec<f64>>,
}

/// What a set of links carries: named columns of one entity kind on its halo plan, or the corner
/// forces of the force round (`domain::forces`), three numbers an entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Carries {
    Columns(Entity),
    ZoneForces,
}

impl Carries {
    /// Its place in the message tags: the entity kinds', then the force round's.
    fn index(self) -> usize {
        match self {
            Carries::Columns(e) => e.index(),
            Carries::ZoneForces => Entity::ALL.len(),
        }
    }
}

/// The packing of one exchange: rows of a link into a buffer, and back.
type Pack<'a> = &'a dyn Fn(&Subdomain, &[u32], &mut Vec<f64>);
type Unpack<'a> = &'a dyn Fn(&mut Subdomain, &[u32], &[f64]);

/// The links of one entity kind's halo plan, or of the force round.
struct Links {
    carries: Carries,
    sends: Vec<SendLink>,
    recvs: Vec<RecvLink>,
    remote_sends: Vec<RemoteLink>,
    remote_recvs: Vec<RemoteLink>,
}

/// The transport of one subdomain thread.
pub struct ThreadTransport {
    id: usize,
    links: Vec<Links>,
    up: Option<Sender<Reduction>>,
    down: Option<Receiver<Reduction>>,
    children_in: Vec<Receiver<Reduction>>,
    children_out: Vec<Sender<Reduction>>,
    state_up: Option<Sender<OwnedState>>,
    state_in: Vec<Receiver<OwnedState>>,
    failed: Option<String>,
    /// The other processes (MPI), and whether this subdomain is its rank's leader.
    ranks: Option<Arc<dyn Ranks>>,
    leader: bool,
}

/// Local index of each global id in `gids`, in the set `set` (sorted pairs, binary search: sized to what
/// the subdomain holds, not to the model).
fn locals(set: &dyn ColumnSet, gids: &[u32]) -> Vec<u32> {
    let mut pairs: Vec<(u32, u32)> = set.global().iter().enumerate().map(|(l, &g)| (g, l as u32)).collect();
    pairs.sort_unstable();
    gids.iter().map(|g| pairs.binary_search_by_key(g, |p| p.0).map(|k| pairs[k].1).unwrap_or(u32::MAX)).collect()
}

impl ThreadTransport {
    /// Creates the transports of the subdomains `subs` of `dec` (one per subdomain, in order): all of
    /// them, or under MPI the contiguous range this rank runs ([`super::rank_range`]).
    ///
    /// `Err` when the halo links between ranks are not the ones both ends planned
    /// ([`check_remote_ends`]): every rank meets it.
    pub fn create(
        dec: &Decomposition,
        subs: &[Subdomain],
        ranks: Option<Arc<dyn Ranks>>,
    ) -> Result<Vec<ThreadTransport>, String> {
        let n = dec.len();
        let (size, me) = ranks.as_ref().map(|r| (r.size(), r.rank())).unwrap_or((1, 0));
        let mine = dec.planned();
        debug_assert_eq!(mine, super::rank_range(n, size, me));
        let rank_of = |q: usize| (0..size).find(|&r| super::rank_range(n, size, r).contains(&q)).unwrap_or(0);
        let here = |q: usize| mine.contains(&q);
        let first = mine.start;
        debug_assert_eq!(subs.len(), mine.len());
        let mut ts: Vec<ThreadTransport> = mine
            .clone()
            .map(|id| ThreadTransport {
                id,
                links: Vec::new(),
                up: None,
                down: None,
                children_in: Vec::new(),
                children_out: Vec::new(),
                state_up: None,
                state_in: Vec::new(),
                failed: None,
                ranks: ranks.clone(),
                leader: id == first,
            })
            .collect();
        // One tag per entity kind (and the force round) and ordered pair of subdomains (0 is the
        // gathers').
        let tag = |c: Carries, p: usize, q: usize| {
            i32::try_from(1 + ((c.index() * n + p) * n + q) as i64).unwrap_or(i32::MAX)
        };
        let add_links = |ts: &mut Vec<ThreadTransport>, carries: Carries| {
            for t in ts.iter_mut() {
                t.links.push(Links {
                    carries,
                    sends: Vec::new(),
                    recvs: Vec::new(),
                    remote_sends: Vec::new(),
                    remote_recvs: Vec::new(),
                });
            }
            ts[0].links.len() - 1
        };
        // Each end of a link to or from another rank: (a send, the peer rank, its fingerprint).
        let mut ends: Vec<(bool, usize, u64)> = Vec::new();
        for (entity, halo) in &dec.halos {
            let li = add_links(&mut ts, Carries::Columns(*entity));
            let e = entity.index();
            // Every link has an end here: the sends of this rank's subdomains, and their receives
            // from another rank's (the sender's list: `HaloPlan` pairs them).
            let links = mine.clone().flat_map(|p| {
                let plan = halo.part(p).expect("the plans of this rank's subdomains");
                let sends = plan.sends.iter().map(move |(q, g)| (p, *q as usize, g));
                let recvs = plan.recvs.iter().filter(|r| !here(r.0 as usize)).map(move |(o, g)| (*o as usize, p, g));
                sends.chain(recvs).collect::<Vec<_>>()
            });
            let mut links: Vec<(usize, usize, &Vec<u32>)> = links.collect();
            // In the order of the senders, then of the receivers, as every rank's subdomains are.
            links.sort_by_key(|l| (l.0, l.1));
            for (p, q, gids) in links {
                let link = |side: usize, peer: usize| RemoteLink {
                    local: locals(subs[side - first].sets()[e], gids),
                    rank: rank_of(peer),
                    tag: tag(Carries::Columns(*entity), p, q),
                    buf: Vec::with_capacity(8 * gids.len()),
                };
                match (here(p), here(q)) {
                    (true, true) => {
                        let (dtx, drx) = bounded::<Vec<f64>>(1);
                        let (btx, brx) = bounded::<Vec<f64>>(1);
                        let _ = btx.send(Vec::with_capacity(8 * gids.len()));
                        let send_local = locals(subs[p - first].sets()[e], gids);
                        let recv_local = locals(subs[q - first].sets()[e], gids);
                        ts[p - first].links[li].sends.push(SendLink { local: send_local, data: dtx, back: brx });
                        ts[q - first].links[li].recvs.push(RecvLink { local: recv_local, data: drx, back: btx });
                    }
                    (true, false) => {
                        ends.push((true, rank_of(q), link_fingerprint(tag(Carries::Columns(*entity), p, q), gids)));
                        ts[p - first].links[li].remote_sends.push(link(p, q))
                    }
                    (false, true) => {
                        ends.push((false, rank_of(p), link_fingerprint(tag(Carries::Columns(*entity), p, q), gids)));
                        ts[q - first].links[li].remote_recvs.push(link(q, p))
                    }
                    (false, false) => {}
                }
            }
        }
        // The force round: each end's entries from its own round, in the order both derive.
        let round = |p: usize| subs[p - first].round.as_ref();
        if subs.iter().any(|s| s.round.is_some()) {
            let li = add_links(&mut ts, Carries::ZoneForces);
            let find = |list: &[(u32, Vec<u32>)], peer: usize| {
                list.iter().find(|l| l.0 as usize == peer).map(|l| l.1.clone()).unwrap_or_default()
            };
            let mut links: Vec<(usize, usize)> = Vec::new();
            for p in mine.clone() {
                let Some(r) = round(p) else { continue };
                links.extend(r.sends.iter().map(|l| (p, l.0 as usize)));
                links.extend(r.recvs.iter().filter(|l| !here(l.0 as usize)).map(|l| (l.0 as usize, p)));
            }
            links.sort_unstable();
            for (p, q) in links {
                let sent = || round(p).map(|r| find(&r.sends, q)).unwrap_or_default();
                let received = || round(q).map(|r| find(&r.recvs, p)).unwrap_or_default();
                let remote = |local: Vec<u32>, peer: usize| RemoteLink {
                    buf: Vec::with_capacity(3 * local.len()),
                    local,
                    rank: rank_of(peer),
                    tag: tag(Carries::ZoneForces, p, q),
                };
                match (here(p), here(q)) {
                    (true, true) => {
                        let (send_local, recv_local) = (sent(), received());
                        debug_assert_eq!(send_local.len(), recv_local.len(), "force round {p} -> {q}");
                        let (dtx, drx) = bounded::<Vec<f64>>(1);
                        let (btx, brx) = bounded::<Vec<f64>>(1);
                        let _ = btx.send(Vec::with_capacity(3 * send_local.len()));
                        ts[p - first].links[li].sends.push(SendLink { local: send_local, data: dtx, back: brx });
                        ts[q - first].links[li].recvs.push(RecvLink { local: recv_local, data: drx, back: btx });
                    }
                    // The two ends' rows are each side's own: their counts must agree.
                    (true, false) => {
                        let local = sent();
                        let count = [local.len() as u32];
                        ends.push((true, rank_of(q), link_fingerprint(tag(Carries::ZoneForces, p, q), &count)));
                        ts[p - first].links[li].remote_sends.push(remote(local, q))
                    }
                    (false, true) => {
                        let local = received();
                        let count = [local.len() as u32];
                        ends.push((false, rank_of(p), link_fingerprint(tag(Carries::ZoneForces, p, q), &count)));
                        ts[q - first].links[li].remote_recvs.push(remote(local, p))
                    }
                    (false, false) => {}
                }
            }
        }
        for p in 1..ts.len() {
            let (utx, urx) = bounded::<Reduction>(1);
            let (dtx, drx) = bounded::<Reduction>(1);
            ts[p].up = Some(utx);
            ts[p].down = Some(drx);
            ts[0].children_in.push(urx);
            ts[0].children_out.push(dtx);
            let (stx, srx) = bounded::<OwnedState>(1);
            ts[p].state_up = Some(stx);
            ts[0].state_in.push(srx);
        }
        if let Some(r) = &ranks {
            check_remote_ends(r.as_ref(), &ends)?;
        }
        // Receive links were pushed in sender order, so each subdomain unpacks in a fixed order.
        Ok(ts)
    }

    /// The largest tag [`ThreadTransport::create`] gives `n` subdomains.
    pub fn largest_tag(n: usize) -> i64 {
        ((Entity::ALL.len() + 1) * n * n) as i64
    }

    /// One exchange on the links that carry `carries`: every local send, the links to other ranks all
    /// at once, then every local receive, `lanes` numbers an entry.
    fn swap(&mut self, carries: Carries, sub: &mut Subdomain, lanes: usize, pack: Pack, unpack: Unpack) {
        if self.failed.is_some() {
            return;
        }
        let Some(links) = self.links.iter_mut().find(|l| l.carries == carries) else { return };
        let mut failed = None;
        for link in &links.sends {
            let Ok(mut buf) = link.back.recv() else {
                failed = Some("halo send");
                break;
            };
            buf.clear();
            pack(sub, &link.local, &mut buf);
            if link.data.send(buf).is_err() {
                failed = Some("halo send");
                break;
            }
        }
        // Links to other ranks: all sent and received at once (a rank that dies aborts the job).
        if let (None, Some(ranks)) = (failed, &self.ranks) {
            if !links.remote_sends.is_empty() || !links.remote_recvs.is_empty() {
                for link in links.remote_sends.iter_mut() {
                    link.buf.clear();
                    pack(sub, &link.local, &mut link.buf);
                }
                for link in links.remote_recvs.iter_mut() {
                    link.buf.resize(link.local.len() * lanes, 0.0);
                }
                ranks.exchange(&links.remote_sends, &mut links.remote_recvs);
                for link in &links.remote_recvs {
                    unpack(sub, &link.local, &link.buf);
                }
            }
        }
        if failed.is_none() {
            for link in &links.recvs {
                let Ok(buf) = link.data.recv() else {
                    failed = Some("halo receive");
                    break;
                };
                unpack(sub, &link.local, &buf);
                // The buffer goes back for the sender's next exchange. A sender that has stopped since
                // (an error every subdomain meets at this step) needs it no more: the data arrived, so
                // this is no failure; a sender that died shows at the next send or receive.
                let _ = link.back.send(buf);
            }
        }
        if let Some(w) = failed {
            self.fail(w);
        }
    }

    fn fail(&mut self, what: &str) {
        if self.failed.is_none() {
            self.failed = Some(format!("subdomain {}: a peer subdomain stopped ({what})", self.id));
        }
    }
}

impl Transport for ThreadTransport {
    fn exchange(&mut self, sub: &mut Subdomain, fields: Fields) {
        let e = fields.entity.index();
        let lanes = fields.lanes(sub.sets()[e].infos());
        let pack = |s: &Subdomain, local: &[u32], buf: &mut Vec<f64>| columns::pack(s.sets()[e], fields, local, buf);
        let unpack = |s: &mut Subdomain, local: &[u32], buf: &[f64]| {
            columns::unpack(s.set_mut(fields.entity), fields, local, buf)
        };
        self.swap(Carries::Columns(fields.entity), sub, lanes, &pack, &unpack);
    }

    fn exchange_zone_forces(&mut self, sub: &mut Subdomain) {
        let pack = |s: &Subdomain, local: &[u32], buf: &mut Vec<f64>| {
            let f = s.zones.force.as_flattened();
            local.iter().for_each(|&k| buf.extend_from_slice(&f[k as usize]));
        };
        let unpack = |s: &mut Subdomain, local: &[u32], buf: &[f64]| {
            let f = s.zones.force.as_flattened_mut();
            for (&k, c) in local.iter().zip(buf.chunks_exact(3)) {
                f[k as usize] = [c[0], c[1], c[2]];
            }
        };
        self.swap(Carries::ZoneForces, sub, 3, &pack, &unpack);
    }

    fn reduce(&mut self, r: &mut Reduction) {
        if self.failed.is_some() {
            return;
        }
        if self.leader {
            let mut total = *r;
            for c in &self.children_in {
                match c.recv() {
                    Ok(x) => total.merge(&x),
                    Err(_) => {
                        self.fail("reduction");
                        return;
                    }
                }
            }
            if let Some(ranks) = &self.ranks {
                ranks.all_reduce(&mut total);
            }
            for c in &self.children_out {
                if c.send(total).is_err() {
                    self.fail("reduction");
                    return;
                }
            }
            *r = total;
        } else {
            let ok = self.up.as_ref().map(|u| u.send(*r).is_ok()).unwrap_or(false);
            let got = if ok { self.down.as_ref().and_then(|d| d.recv().ok()) } else { None };
            match got {
                Some(x) => *r = x,
                None => self.fail("reduction"),
            }
        }
    }

    fn failure(&self) -> Option<&str> {
        self.failed.as_deref()
    }

    fn ranks(&self) -> Option<&Arc<dyn Ranks>> {
        self.ranks.as_ref()
    }

    fn leads_rank(&self) -> bool {
        self.leader
    }

    fn gather_rank(&mut self, part: OwnedState) -> Option<Vec<OwnedState>> {
        if self.failed.is_some() {
            return None;
        }
        if !self.leader {
            if self.state_up.as_ref().map(|u| u.send(part).is_ok()) != Some(true) {
                self.fail("checkpoint gather");
            }
            return None;
        }
        let mut all = vec![part];
        for c in &self.state_in {
            match c.recv() {
                Ok(p) => all.push(p),
                Err(_) => {
                    self.fail("checkpoint gather");
                    return None;
                }
            }
        }
        Some(all)
    }

    fn gather(&mut self, part: OwnedState, model: &crate::model::Model) -> Option<GlobalState> {
        if self.failed.is_some() {
            return None;
        }
        if !self.leader {
            if self.state_up.as_ref().map(|u| u.send(part).is_ok()) != Some(true) {
                self.fail("checkpoint gather");
            }
            return None;
        }
        if self.ranks.is_some() {
            // Nothing gathers across ranks (`Transport::gather`): a caller that did would wait for ever.
            self.fail("a gather across MPI ranks");
            return None;
        }
        // The parts scattered as they arrive.
        let mut g = GlobalState::from_parts(model, std::slice::from_ref(&part));
        for c in &self.state_in {
            match c.recv() {
                Ok(p) => g.scatter_part(&p),
                Err(_) => {
                    self.fail("checkpoint gather");
                    return None;
                }
            }
        }
        Some(g)
    }
}

/// A fingerprint of a halo link: its tag (kind and ordered pair of subdomains) and the global ids it
/// carries in order (for the force round, which carries each end's own rows, their count).
fn link_fingerprint(tag: i32, ids: &[u32]) -> u64 {
    let mix = |mut z: u64| {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    let mut h = mix(tag as u64 ^ (ids.len() as u64) << 32);
    for (i, &g) in ids.iter().enumerate() {
        h = h.wrapping_add(mix(u64::from(g) ^ (i as u64) << 32));
    }
    h
}

/// Checks that the halo links between ranks are the ones both of their ends planned, before any is
/// used (a link one end does not know would hang its peer, and one of another size stops the job in
/// the MPI library with a truncated message, naming neither the cause nor the ranks). Each rank adds
/// the fingerprints ([`link_fingerprint`]) of its sends to the entry of their receiving rank, and of its
/// receives to a second entry of its own; summed over the ranks (two words a rank), the two agree for
/// every rank whose receives its senders planned alike. `Err`, the same on every rank, names the others.
fn check_remote_ends(ranks: &dyn Ranks, ends: &[(bool, usize, u64)]) -> Result<(), String> {
    let mut v = remote_end_sums(ranks.size(), ranks.rank(), ends);
    ranks.sum_u64(&mut v);
    let bad = mismatched_ranks(&v);
    if bad.is_empty() {
        return Ok(());
    }
    let list: Vec<String> = bad.iter().map(|r| r.to_string()).collect();
    Err(format!(
        "the halo that rank(s) {} receive is not the one the ranks sending it planned: the ranks planned \
         different halos (a bug in granite; please report it with the scenario and the rank count)",
        list.join(", ")
    ))
}

/// A rank's share of [`check_remote_ends`]'s sums: entry `r` the fingerprints of its sends to rank
/// `r`, entry `size + rank` those of its own receives (wrapping sums).
fn remote_end_sums(size: usize, rank: usize, ends: &[(bool, usize, u64)]) -> Vec<u64> {
    let mut v = vec![0u64; 2 * size];
    for &(send, peer, fp) in ends {
        let at = if send { peer } else { size + rank };
        v[at] = v[at].wrapping_add(fp);
    }
    v
}

/// The ranks whose receives, summed over every rank ([`remote_end_sums`]), differ from their
/// senders' sends.
fn mismatched_ranks(v: &[u64]) -> Vec<usize> {
    let size = v.len() / 2;
    (0..size).filter(|&r| v[r] != v[size + r]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The setup's check of the links between ranks, three ranks' ends summed as `sum_u64` sums them:
    /// links both ends planned alike agree; a link one end plans shorter, in another order or not at
    /// all shows at its receiving rank, and only there.
    #[test]
    fn the_ranks_check_that_both_ends_planned_each_link() {
        // (sender rank, receiver rank, tag, global ids).
        let links: Vec<(usize, usize, i32, Vec<u32>)> =
            vec![(0, 1, 5, vec![1, 2, 3]), (1, 0, 6, vec![4]), (2, 1, 7, vec![5, 6]), (0, 2, 8, vec![7, 8, 9, 10])];
        // The receivers' own view of link k (None: not planned there).
        let check = |received: &dyn Fn(usize) -> Option<Vec<u32>>| {
            let mut total = vec![0u64; 6];
            for r in 0..3 {
                let mut ends = Vec::new();
                for (k, (s, t, tag, ids)) in links.iter().enumerate() {
                    if *s == r {
                        ends.push((true, *t, link_fingerprint(*tag, ids)));
                    }
                    if let Some(x) = received(k).filter(|_| *t == r) {
                        ends.push((false, *s, link_fingerprint(*tag, &x)));
                    }
                }
                for (a, b) in total.iter_mut().zip(remote_end_sums(3, r, &ends)) {
                    *a = a.wrapping_add(b);
                }
            }
            mismatched_ranks(&total)
        };
        let same = |k: usize| Some(links[k].3.clone());
        assert!(check(&same).is_empty(), "links planned alike");
        assert_eq!(check(&|k| if k == 2 { Some(vec![5]) } else { same(k) }), vec![1], "a shorter receive");
        assert_eq!(check(&|k| if k == 0 { Some(vec![1, 3, 2]) } else { same(k) }), vec![1], "another order");
        assert_eq!(check(&|k| if k == 3 { None } else { same(k) }), vec![2], "a receive not planned");
        assert_eq!(check(&|k| if k == 1 { Some(vec![4, 4]) } else { same(k) }), vec![0]);
    }
}
