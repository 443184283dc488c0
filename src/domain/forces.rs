//! Ghost-zone forces received instead of computed (`mechanics.ghost_zones = "receive"`): which corner
//! forces a subdomain sends, where it keeps them until they are sent or gathered, and where the ones it
//! receives go.
//!
//! By default (`compute`) every subdomain computes its ghost zones — the zones of other subdomains that
//! touch one of its owned gridpoints — again from identical inputs, so that each owned gridpoint has all
//! its contributions locally (`domain::plan`). With a [`ForceRound`] a zone is computed by its owner
//! alone, which sends each corner force that acts on another subdomain's gridpoint to that gridpoint's
//! owner: one message per neighbour and step, the corner forces (N, three components each) in the order
//! (zone global id, corner) that both ends derive from what they hold — the sender from the owners of
//! its ghost gridpoints, the receiver from the owners of its ghost zones. Forces, never partial sums:
//! every owned gridpoint still sums its contributions in contributor global-id order (`zone_csr`), so the
//! bits are those of `compute` on any split (a received force is the owner's computation of the same
//! zone from the same inputs).
//!
//! The owned zones' forces are staged in a ring (`ZoneFields::slot`) that later pieces overwrite, so
//! after each piece (`Subdomain::pieces`) the corner forces that must outlive it are copied out of the
//! ring, after the ghost zones' slots: those sent, and those acting on this subdomain's *late*
//! gridpoints — the owned gridpoints a ghost zone acts on, which are gathered and moved only once the
//! message arrived (every other gridpoint as before, inside its piece). A late gridpoint gathers
//! through its own list of staging entries (`late_csr`): the kept copies and the received ghost slots.
//! The ghost zones' stresses are then not updated by mechanical steps; nothing reads them (checkpoints,
//! histories and frames take owned rows), and the mixed discretisation, whose nodal means do, is
//! refused with `receive`. Conduction still computes the ghost zones' heat flows (`stage_csr`).

use super::subdomain::{GridpointFields, ZoneFields};
use std::collections::BTreeMap;
use std::ops::Range;

/// One subdomain's part of the force round: its copies, its messages and its late gridpoints. Entries
/// are indices of corner forces in `ZoneFields::force` taken flat (`slot · 4 + corner`).
#[derive(Clone, Debug, Default)]
pub struct ForceRound {
    /// The owning subdomain of each ghost gridpoint (by its place among the ghosts).
    gp_owner: Vec<u32>,
    /// The owning subdomain of each ghost zone (by its place among the ghosts).
    zone_owner: Vec<u32>,
    /// Owned corner forces copied out of the ring after their piece: `(zone · 4 + corner, kept entry)`,
    /// ascending by zone.
    pub copies: Vec<(u32, u32)>,
    /// `(neighbour, kept entries)` sent every mechanical step, neighbours ascending.
    pub sends: Vec<(u32, Vec<u32>)>,
    /// `(neighbour, ghost slots' entries)` its message fills, neighbours ascending.
    pub recvs: Vec<(u32, Vec<u32>)>,
    /// The gridpoints each piece gathers and moves itself (every one but the late): runs of
    /// consecutive gridpoints, piece `p`'s at `early_start[p]..early_start[p + 1]`.
    early: Vec<Range<usize>>,
    early_start: Vec<usize>,
    /// The late gridpoints as runs of consecutive gridpoints, ascending.
    pub late: Vec<Range<usize>>,
    /// Gather entries of each late gridpoint, in `zone_csr` order: late gridpoint `i` (counted across
    /// `late`) has `late_csr[late_start[i]..late_start[i + 1]]`.
    late_start: Vec<u32>,
    late_csr: Vec<u32>,
}

impl ForceRound {
    /// A round for the owners of a subdomain's ghost gridpoints and ghost zones (`Lists`); its tables
    /// are built by [`ForceRound::plan`] (`Subdomain::stage`).
    pub fn new(gp_owner: Vec<u32>, zone_owner: Vec<u32>) -> Self {
        Self { gp_owner, zone_owner, ..Default::default() }
    }

    /// Builds the tables for the staging `zones` was just given (its ring and ghost slots) and the
    /// pieces; returns how many kept entries follow the ghost slots.
    pub fn plan(
        &mut self,
        gp: &GridpointFields,
        zones: &ZoneFields,
        pieces: &[(usize, Range<usize>, Range<usize>)],
    ) -> usize {
        let (n_owned, nz, n_owned_gp) = (zones.n_owned, zones.global.len(), gp.n_owned);
        debug_assert_eq!(self.zone_owner.len(), nz - n_owned);
        let ghost_slot = |k: usize| (zones.slot(k, 0) * 4) as u32;
        let base = zones.staged_slots() * 4;
        let mut next = base as u32;
        let mut take = || {
            next += 1;
            next - 1
        };
        self.copies.clear();
        self.early.clear();
        self.late.clear();
        self.late_csr.clear();
        self.early_start = vec![0];
        self.late_start = vec![0];
        for (_, _, gr) in pieces {
            let mut run = gr.start;
            for g in gr.clone() {
                let entries = &gp.zone_csr[gp.zone_start[g] as usize..gp.zone_start[g + 1] as usize];
                if entries.iter().all(|&e| ((e / 4) as usize) < n_owned) {
                    continue;
                }
                for &e in entries {
                    let k = (e / 4) as usize;
                    if k < n_owned {
                        let kept = take();
                        self.copies.push((e, kept));
                        self.late_csr.push(kept);
                    } else {
                        self.late_csr.push(ghost_slot(k) + e % 4);
                    }
                }
                self.late_start.push(self.late_csr.len() as u32);
                if run < g {
                    self.early.push(run..g);
                }
                run = g + 1;
                match self.late.last_mut() {
                    Some(r) if r.end == g => r.end = g + 1,
                    _ => self.late.push(g..g + 1),
                }
            }
            if run < gr.end {
                self.early.push(run..gr.end);
            }
            self.early_start.push(self.early.len());
        }
        // The corners of owned zones at ghost gridpoints go to those gridpoints' owners.
        let mut sends: BTreeMap<u32, Vec<(u32, u32, u32)>> = BTreeMap::new();
        for k in 0..n_owned {
            for (c, &g) in zones.nodes[k].iter().enumerate() {
                if (g as usize) < n_owned_gp {
                    continue;
                }
                let kept = take();
                self.copies.push(((k * 4 + c) as u32, kept));
                let owner = self.gp_owner[g as usize - n_owned_gp];
                sends.entry(owner).or_default().push((zones.global[k], c as u32, kept));
            }
        }
        let mut recvs: BTreeMap<u32, Vec<(u32, u32, u32)>> = BTreeMap::new();
        for k in n_owned..nz {
            for (c, &g) in zones.nodes[k].iter().enumerate() {
                if (g as usize) < n_owned_gp {
                    let owner = self.zone_owner[k - n_owned];
                    recvs.entry(owner).or_default().push((zones.global[k], c as u32, ghost_slot(k) + c as u32));
                }
            }
        }
        let ordered = |m: BTreeMap<u32, Vec<(u32, u32, u32)>>| -> Vec<(u32, Vec<u32>)> {
            m.into_iter()
                .map(|(q, mut v)| {
                    v.sort_unstable();
                    (q, v.into_iter().map(|e| e.2).collect())
                })
                .collect()
        };
        (self.sends, self.recvs) = (ordered(sends), ordered(recvs));
        self.copies.sort_unstable();
        next as usize - base
    }

    /// The gridpoint runs piece `p` gathers and moves itself.
    pub fn early(&self, p: usize) -> &[Range<usize>] {
        &self.early[self.early_start[p]..self.early_start[p + 1]]
    }

    /// Gather entries of the `i`-th late gridpoint (counted across [`ForceRound::late`]).
    pub fn late_entries(&self, i: usize) -> &[u32] {
        &self.late_csr[self.late_start[i] as usize..self.late_start[i + 1] as usize]
    }

    /// Copies the corner forces of the owned zones below `end` (those of the piece of the block chunk
    /// starting at `chunk` just computed, and any before it not yet copied) out of the ring, from copy
    /// `from` on; returns where the next piece starts.
    pub fn copy_out(&self, zones: &mut ZoneFields, chunk: usize, end: usize, from: usize) -> usize {
        let mut i = from;
        while i < self.copies.len() && ((self.copies[i].0 / 4) as usize) < end {
            let (e, kept) = self.copies[i];
            let src = zones.slot((e / 4) as usize, chunk) * 4 + (e % 4) as usize;
            let f = zones.force.as_flattened_mut();
            f[kept as usize] = f[src];
            i += 1;
        }
        i
    }
}
