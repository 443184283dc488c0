//! One OS thread per subdomain; halo buffers and reductions pass through crossbeam channels.
//!
//! Forward exchange: for every ordered pair of neighbours there is a data channel and a return channel of
//! capacity 1. The sender takes its buffer back from the return channel (pre-filled with one buffer at
//! start), packs `[x, v, T]` of the gridpoints the neighbour reads, and sends it; the receiver unpacks into
//! its ghosts and returns the buffer. Buffers keep their capacity, so a step allocates nothing, and no
//! array is shared between threads. Reductions go up to subdomain 0 and back down, as fixed-size values.
//! When a thread dies its channel ends drop: every peer blocked on it gets an error, records it in
//! [`Transport::failure`] and stops at the end of the step — a failure never deadlocks the others.

use super::plan::Decomposition;
use super::{OwnedState, Reduction, Subdomain, Transport};
use crossbeam_channel::{bounded, Receiver, Sender};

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

/// The transport of one subdomain thread.
pub struct ThreadTransport {
    id: usize,
    sends: Vec<SendLink>,
    recvs: Vec<RecvLink>,
    up: Option<Sender<Reduction>>,
    down: Option<Receiver<Reduction>>,
    children_in: Vec<Receiver<Reduction>>,
    children_out: Vec<Sender<Reduction>>,
    state_up: Option<Sender<OwnedState>>,
    state_in: Vec<Receiver<OwnedState>>,
    failed: Option<String>,
}

impl ThreadTransport {
    /// Creates the transports of all subdomains of `dec`, given each subdomain's local index of every
    /// global gridpoint (`lookups[p][gid]`).
    pub fn create(dec: &Decomposition, lookups: &[Vec<u32>]) -> Vec<ThreadTransport> {
        let n = dec.len();
        let mut ts: Vec<ThreadTransport> = (0..n)
            .map(|id| ThreadTransport {
                id,
                sends: Vec::new(),
                recvs: Vec::new(),
                up: None,
                down: None,
                children_in: Vec::new(),
                children_out: Vec::new(),
                state_up: None,
                state_in: Vec::new(),
                failed: None,
            })
            .collect();
        for p in 0..n {
            for (q, gids) in &dec.halo.parts[p].sends {
                let q = *q as usize;
                let (dtx, drx) = bounded::<Vec<f64>>(1);
                let (btx, brx) = bounded::<Vec<f64>>(1);
                let _ = btx.send(Vec::with_capacity(7 * gids.len()));
                ts[p].sends.push(SendLink {
                    local: gids.iter().map(|&g| lookups[p][g as usize]).collect(),
                    data: dtx,
                    back: brx,
                });
                ts[q].recvs.push(RecvLink {
                    local: gids.iter().map(|&g| lookups[q][g as usize]).collect(),
                    data: drx,
                    back: btx,
                });
            }
        }
        for p in 1..n {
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
        // Receive links were pushed in sender order, so each subdomain unpacks in a fixed order.
        ts
    }

    /// The forward protocol shared by every kind of ghost data: for each neighbour, take the returned buffer,
    /// `pack` from `state` the owned gridpoints it reads (`width` numbers each) and send it; then for each neighbour
    /// receive, `unpack` into the ghosts and return the buffer.
    fn exchange<S: ?Sized>(
        &mut self,
        state: &mut S,
        width: usize,
        pack: impl Fn(&S, usize, &mut Vec<f64>),
        unpack: impl Fn(&mut S, usize, &[f64]),
    ) {
        if self.failed.is_some() {
            return;
        }
        let mut failed = None;
        for link in &self.sends {
            let Ok(mut buf) = link.back.recv() else {
                failed = Some("halo send");
                break;
            };
            buf.clear();
            for &l in &link.local {
                pack(state, l as usize, &mut buf);
            }
            if link.data.send(buf).is_err() {
                failed = Some("halo send");
                break;
            }
        }
        if failed.is_none() {
            for link in &self.recvs {
                let Ok(buf) = link.data.recv() else {
                    failed = Some("halo receive");
                    break;
                };
                for (k, &l) in link.local.iter().enumerate() {
                    unpack(state, l as usize, &buf[width * k..width * k + width]);
                }
                if link.back.send(buf).is_err() {
                    failed = Some("halo return");
                    break;
                }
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
    fn forward_exchange(&mut self, sub: &mut Subdomain) {
        self.exchange(
            &mut sub.gp,
            7,
            |gp, l, buf| {
                let (p, q) = (gp.x[l], gp.v[l]);
                buf.extend_from_slice(&[p.x, p.y, p.z, q.x, q.y, q.z, gp.temp[l]]);
            },
            |gp, l, b| {
                gp.x[l] = nalgebra::Vector3::new(b[0], b[1], b[2]);
                gp.v[l] = nalgebra::Vector3::new(b[3], b[4], b[5]);
                gp.temp[l] = b[6];
            },
        );
    }

    fn forward_scalars(&mut self, values: &mut [f64]) {
        self.exchange(values, 1, |v, l, buf| buf.push(v[l]), |v, l, b| v[l] = b[0]);
    }

    fn reduce(&mut self, r: &mut Reduction) {
        if self.failed.is_some() {
            return;
        }
        if self.id == 0 {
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

    fn gather_state(&mut self, part: OwnedState) -> Option<Vec<OwnedState>> {
        if self.failed.is_some() {
            return None;
        }
        if self.id == 0 {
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
        } else {
            if self.state_up.as_ref().map(|u| u.send(part).is_ok()) != Some(true) {
                self.fail("checkpoint gather");
            }
            None
        }
    }
}
