//! Decomposition of a model into subdomains: the partition graph, METIS, ownership, the entities each
//! subdomain computes, and the gridpoint halo plan.
//!
//! Graph: one vertex per zone and per rigid body (weight 1 + the sub-contacts anchored to it), edges for
//! zones sharing a face and for every sub-contact (between the anchors of its two sides). From
//! [`CLUSTER_FROM`] zones on, one vertex per cluster of zones of one block instead: boxes of cells of a
//! block zoned on its own lattice (`LatticeClusters`, from the ids alone, the block not made again), the
//! zones whose centroids share a cell of a grid in any other block (`block_clusters`). A cluster holds
//! about 16 zones, or more where the graph would pass `GRAPH_VERTICES` and `CLUSTERS_PER_PART` a
//! part (`cluster_zones`), so that the graph grows with the parts and not with the zones. Each zone
//! takes its cluster's part, found again block by block where read (`Parts`): no part is held for every
//! zone. The partition is coarser at its boundaries, and METIS's memory, which every MPI rank spends,
//! falls with the vertex count. Ownership: zones
//! and bodies by their METIS part; a gridpoint by the part of its anchor (the lowest-id zone containing it,
//! or its rigid body); a sub-contact by the owner of its side-a gridpoint.
//!
//! Each subdomain computes its owned zones and sub-contacts **and** every zone and sub-contact that acts
//! on one of its owned gridpoints (ghost zones and sub-contacts, computed redundantly from identical
//! inputs, so their copies stay bitwise equal). Then every owned gridpoint gathers all its contributions
//! locally, in global-id order, and the only exchange per step is forward: positions and velocities of
//! ghost gridpoints from their owners. No sum ever crosses a subdomain boundary, so results are bitwise
//! independent of the subdomain count by construction. (With `mechanics.ghost_zones = "receive"` the
//! ghost zones' corner forces come from their owners instead, `domain::forces`: forces, not sums, so the
//! same holds; the lists carry the owners of the ghost gridpoints and zones that round is planned from.)

use super::columns::Entity;
use super::subdomain::Lists;
use crate::model::{BlockView, Model, NONE};
use partition::{CsrGraph, HaloPlan};

mod clusters;
use clusters::Parts;
pub use clusters::CLUSTER_FROM;

/// A model split into subdomains, with the plans of those of one process: every subdomain for
/// threads, a rank's range of them under MPI ([`decompose_range`]).
#[derive(Clone, Debug)]
pub struct Decomposition {
    /// Subdomains of the partition.
    pub parts: usize,
    /// The first subdomain planned here.
    pub first: usize,
    /// Entities of each subdomain planned here, from `first` on.
    pub lists: Vec<Lists>,
    /// Halo plan of each entity kind that has ghosts read from their owners (global ids): gridpoints
    /// and flow nodes; of the subdomains planned here.
    pub halos: Vec<(Entity, HaloPlan)>,
    /// Work of each subdomain planned here: zones + sub-contacts computed (owned and ghost).
    pub cost: Vec<u64>,
    /// The subdomain count asked for, before clamping to the number of graph vertices.
    pub requested: usize,
}

impl Decomposition {
    /// Number of subdomains of the partition.
    pub fn len(&self) -> usize {
        self.parts
    }
    /// The subdomains planned here.
    pub fn planned(&self) -> std::ops::Range<usize> {
        self.first..self.first + self.lists.len()
    }
    /// The entities of subdomain `p`, one of those planned here.
    pub fn list(&self, p: usize) -> &Lists {
        &self.lists[p - self.first]
    }
    /// The halo plan of kind `e`, if it has one.
    pub fn halo(&self, e: Entity) -> Option<&HaloPlan> {
        self.halos.iter().find(|h| h.0 == e).map(|h| &h.1)
    }
    /// Whether there is no subdomain.
    pub fn is_empty(&self) -> bool {
        self.parts == 0
    }
    /// Load imbalance: max over mean cost.
    pub fn imbalance(&self) -> f64 {
        let max = self.cost.iter().copied().max().unwrap_or(0) as f64;
        let mean = self.cost.iter().sum::<u64>() as f64 / self.cost.len().max(1) as f64;
        if mean > 0.0 {
            max / mean
        } else {
            1.0
        }
    }
}

/// Anchor vertex of every gridpoint: its lowest-id zone, or `nz + body` for rigid vertices.
fn anchors(model: &Model) -> Vec<u32> {
    let nz = model.zones.len() as u32;
    let mut a = vec![NONE; model.gridpoints.len()];
    model.each_zone(|z, n, _| {
        for g in n {
            if a[g as usize] == NONE {
                a[g as usize] = z as u32;
            }
        }
    });
    for (b, &body) in model.blocks.body.iter().enumerate().filter(|(_, &body)| body != NONE) {
        let g = model.blocks.gp_start[b] as usize..model.blocks.gp_start[b + 1] as usize;
        a[g].fill(nz + body);
    }
    a
}

/// The partition graph of the model. Zones sharing a face are found through the zones around each of
/// the face's gridpoints (a list of 4 B per zone corner, one block at a time), not by sorting every zone
/// face (16 B per face, 64 B per zone): on a million zones this was the setup's largest transient beside
/// METIS.
pub fn graph(model: &Model) -> CsrGraph {
    graph_with(model, &anchors(model))
}

/// [`graph`] with the gridpoints' anchors given.
fn graph_with(model: &Model, anchor: &[u32]) -> CsrGraph {
    let nz = model.zones.len();
    let nv = nz + model.bodies.block.len();
    let mut edges: Vec<(u32, u32, u32)> = Vec::with_capacity(2 * nz + 3 * model.subcontacts.node.len());
    face_neighbours(model, |z, y| edges.push((z, y, 1)));
    let mut vwgt = vec![1u32; nv];
    contact_edges(model, anchor, |a| a, &mut vwgt, &mut edges);
    CsrGraph::from_edge_list(nv, vwgt, edges)
}

/// Every sub-contact's share of the graph: one unit of weight on the vertex of its side-a anchor, and an
/// edge from it to each target's anchor (`vertex` maps an anchor to its graph vertex).
fn contact_edges(
    model: &Model,
    anchor: &[u32],
    vertex: impl Fn(u32) -> u32,
    vwgt: &mut [u32],
    edges: &mut Vec<(u32, u32, u32)>,
) {
    let sc = &model.subcontacts;
    for k in 0..sc.node.len() {
        let a = anchor[sc.node[k] as usize];
        if a != NONE {
            vwgt[vertex(a) as usize] += 1;
        }
        for &t in &sc.target[k] {
            let b = anchor[t as usize];
            if a != NONE && b != NONE {
                edges.push((vertex(a), vertex(b), 1));
            }
        }
    }
}

/// Calls `pair(z, y)` once for every two zones `z < y` that share a face, in ascending `z`: the other
/// zone holding a face's three corners is one of those around its first corner (found one block at a
/// time, [`ZonesAround`]).
fn face_neighbours(model: &Model, mut pair: impl FnMut(u32, u32)) {
    let mut around = ZonesAround::new(model);
    for b in 0..model.blocks.poly.len() {
        let z0 = model.blocks.zone_start[b];
        block_face_pairs(&mut around, b, |i, y| pair(z0 + i as u32, y));
    }
}

/// [`face_neighbours`] of block `b` alone, its lists held in `around`: `pair(i, y)` for its `i`-th zone
/// and a later zone `y` (a global id) sharing a face with it, in ascending `i`.
fn block_face_pairs(around: &mut ZonesAround, b: usize, mut pair: impl FnMut(usize, u32)) {
    around.hold(b);
    let z0 = around.model.blocks.zone_start[b] as usize;
    for i in 0..around.view.zones.len() {
        let z = z0 + i;
        for f in crate::model::tet_faces(around.view.zones[i]) {
            let (fa, fb, fc) = around.three(f);
            for &y in fa {
                if y as usize > z && fb.binary_search(&y).is_ok() && fc.binary_search(&y).is_ok() {
                    pair(i, y);
                }
            }
        }
    }
}

/// The zones around each gridpoint (zone ids ascending), one block at a time: a block's zones touch
/// only its own gridpoints, so the list is formed for the block of the gridpoint asked about and kept
/// until a gridpoint of another block is. The whole model's list (4 B a zone corner and a gridpoint,
/// 17 B a zone) is never formed, only the largest block's; asked in gridpoint order, each block's is
/// formed once.
struct ZonesAround<'a> {
    model: &'a Model,
    block: usize,
    /// The held block (`Model::block`), or the slab of a lattice block around the gridpoints asked.
    view: BlockView<'a>,
    start: Vec<u32>,
    around: Vec<u32>,
    /// The first and last gridpoint that will be asked about in each block, when known: a lattice
    /// block is then held by the cell columns around them (`Model::slab_of_gridpoints`).
    spans: Option<Vec<(u32, u32)>>,
}

impl<'a> ZonesAround<'a> {
    fn new(model: &'a Model) -> Self {
        Self {
            model,
            block: usize::MAX,
            view: BlockView::default(),
            start: Vec::new(),
            around: Vec::new(),
            spans: None,
        }
    }

    /// [`ZonesAround::new`] asked only about gridpoints in `spans[b]` (first, last) of each block `b`.
    fn within(model: &'a Model, spans: Vec<(u32, u32)>) -> Self {
        Self { spans: Some(spans), ..Self::new(model) }
    }

    /// Forms block `b`'s lists, unless they are the ones held.
    fn hold(&mut self, b: usize) {
        if b == self.block {
            return;
        }
        self.view = match self.spans.as_ref().map(|s| s[b]).filter(|s| s.0 <= s.1) {
            Some((first, last)) => self.model.slab_of_gridpoints(b, first as usize, last as usize),
            None => self.model.block(b),
        };
        let (g0, z0) = (self.view.g0, self.view.z0);
        let nodes = &self.view.zones;
        (self.start, self.around) =
            around(self.view.pos.len(), nodes.len(), |z, put| nodes[z].iter().for_each(|&g| put(g - g0)));
        self.around.iter_mut().for_each(|z| *z += z0);
        self.block = b;
    }

    /// The corners of zone `z`, one of the held block's (one around a gridpoint asked about last).
    fn corners(&self, z: u32) -> [u32; 4] {
        self.view.zones[(z - self.view.z0) as usize]
    }

    /// Where the zones around gridpoint `g` lie in `around`, its block's lists held.
    fn at(&mut self, g: u32) -> std::ops::Range<usize> {
        let b = self.model.gp_block(g as usize) as usize;
        self.hold(b);
        let l = (g - self.view.g0) as usize;
        self.start[l] as usize..self.start[l + 1] as usize
    }

    /// The zones around each of three gridpoints of one block.
    fn three(&mut self, f: [u32; 3]) -> (&[u32], &[u32], &[u32]) {
        let (x, y, z) = (self.at(f[0]), self.at(f[1]), self.at(f[2]));
        (&self.around[x], &self.around[y], &self.around[z])
    }
}

/// The sub-contacts around every gridpoint (its node and its targets), ids ascending: in CSR form over
/// the gridpoints that have any (the faces'), found by binary search, so that nothing is held for every
/// gridpoint.
struct SubcontactsAround {
    /// The gridpoints with a sub-contact around them, ascending.
    at: Vec<u32>,
    /// Offsets into `items` of each of `at`, and one past the last.
    start: Vec<u32>,
    /// The sub-contacts around each.
    items: Vec<u32>,
}

impl SubcontactsAround {
    fn new(model: &Model) -> Self {
        let sc = &model.subcontacts;
        let mut at: Vec<u32> = sc.node.iter().chain(sc.target.iter().flatten()).copied().collect();
        at.sort_unstable();
        at.dedup();
        let index = |g: u32| at.partition_point(|&a| a < g) as u32;
        let (start, items) = around(at.len(), sc.node.len(), |k, put| {
            put(index(sc.node[k]));
            sc.target[k].iter().for_each(|&t| put(index(t)));
        });
        Self { at, start, items }
    }
    /// The sub-contacts around gridpoint `g`.
    fn of(&self, g: u32) -> &[u32] {
        match self.at.binary_search(&g) {
            Ok(i) => &self.items[self.start[i] as usize..self.start[i + 1] as usize],
            Err(_) => &[],
        }
    }
}

/// The items around each of `n` vertices in CSR form (offsets, then item ids ascending, an item once
/// for every time `each` names the vertex): `each(item, put)` calls `put(vertex)` for the vertices of
/// item `item` of `items`. Two flat arrays, not a list per vertex: no small allocations left behind.
fn around(n: usize, items: usize, each: impl Fn(usize, &mut dyn FnMut(u32))) -> (Vec<u32>, Vec<u32>) {
    let mut start = vec![0u32; n + 1];
    for i in 0..items {
        each(i, &mut |v| start[v as usize + 1] += 1);
    }
    for g in 1..start.len() {
        start[g] += start[g - 1];
    }
    let mut fill = start.clone();
    let mut out = vec![0u32; start.last().copied().unwrap_or(0) as usize];
    for i in 0..items {
        each(i, &mut |v| {
            out[fill[v as usize] as usize] = i as u32;
            fill[v as usize] += 1;
        });
    }
    (start, out)
}

/// Splits `model` into `n` subdomains (clamped to the number of zones and bodies, at least 1), planning
/// all of them.
pub fn decompose(model: &Model, n: usize) -> Result<Decomposition, crate::error::Failure> {
    decompose_range(model, n, |n| 0..n)
}

/// Splits `model` into `n` subdomains (clamped to the number of zones and bodies, at least 1), planning
/// only those of `keep(clamped count)`: their lists and halo plans, the sends found from each owned
/// entity's readers (`HaloPlan::build_range`), so that a process never forms the other subdomains'
/// lists. The plans are those [`decompose`] gives the same subdomains.
pub fn decompose_range(
    model: &Model,
    n: usize,
    keep: impl FnOnce(usize) -> std::ops::Range<usize>,
) -> Result<Decomposition, crate::error::Failure> {
    decompose_clustered_from(model, n, keep, CLUSTER_FROM)
}

/// [`decompose_range`], partitioning a graph of clusters from `cluster_from` zones on.
fn decompose_clustered_from(
    model: &Model,
    n: usize,
    keep: impl FnOnce(usize) -> std::ops::Range<usize>,
    cluster_from: usize,
) -> Result<Decomposition, crate::error::Failure> {
    let nz = model.zones.len();
    let nv = nz + model.bodies.block.len();
    let requested = n;
    let nparts = n.clamp(1, nv.max(1));
    let keep = keep(nparts);
    let keep = keep.start.min(nparts)..keep.end.min(nparts);
    // Every gridpoint's anchor, then its owner (4 B a gridpoint, the one array of the model's size held
    // here: the halo plan reads the owner of any gridpoint).
    let (parts, gp_owner) = Parts::find(model, nparts, cluster_from)?;
    let ng = model.gridpoints.len();
    let sc = &model.subcontacts;
    let nsc = sc.node.len();
    // Gridpoint → zones (a block at a time) and gridpoint → sub-contacts adjacency, in global order.
    let gs = SubcontactsAround::new(model);
    let kept = |p: u32| keep.contains(&(p as usize));
    let mut lists = vec![Lists::default(); keep.len()];
    let at = |p: u32| p as usize - keep.start;
    for g in 0..ng {
        if kept(gp_owner[g]) {
            lists[at(gp_owner[g])].owned_gp.push(g as u32);
        }
    }
    // The owned zones, block by block: a block none of whose clusters is planned here is not read.
    let (mut cells, mut zone_part) = (std::collections::HashMap::new(), Vec::new());
    for b in 0..model.blocks.poly.len() {
        if let Parts::Clusters { part, starts, .. } = &parts {
            if !part[starts[b] as usize..starts[b + 1] as usize].iter().any(|&p| kept(p)) {
                continue;
            }
        }
        let view = if parts.reads(model, b) { model.block(b) } else { BlockView::default() };
        parts.block(model, b, &view, &mut cells, &mut zone_part);
        let z0 = model.blocks.zone_start[b];
        for (i, &p) in zone_part.iter().enumerate() {
            if kept(p) {
                lists[at(p)].owned_zones.push(z0 + i as u32);
            }
        }
    }
    for b in 0..model.bodies.block.len() {
        let p = parts.body(nz, b);
        if kept(p) {
            lists[at(p)].owned_bodies.push(b as u32);
        }
    }
    for k in 0..nsc {
        let o = gp_owner[sc.node[k] as usize];
        if kept(o) {
            lists[at(o)].owned_sc.push(k as u32);
        }
    }
    // One pass over the gridpoints, in order (each block's zones formed once, not once a part), finds
    // for each part's gridpoints the zones around them that another part owns (with that part), and
    // their readers. A part computes a zone it owns or one at a gridpoint it owns, and reads the zone's
    // corners; the same for a sub-contact and its node and targets. So gridpoint g is read by the owners
    // of the zones around it and of their corners, and by the owners of the nodes and targets of the
    // sub-contacts around it. Those other than its owner are kept as (gridpoint, reader) pairs: only the
    // boundary's gridpoints have any (`HaloPlan::build_range` asks part by part).
    // The zones around the gridpoints planned here, each lattice block by the slab around them.
    let mut spans = vec![(u32::MAX, 0u32); model.blocks.poly.len()];
    for g in lists.iter().flat_map(|l| l.owned_gp.iter().copied()) {
        let s = &mut spans[model.gp_block(g as usize) as usize];
        *s = (s.0.min(g), s.1.max(g));
    }
    let mut gz = ZonesAround::within(model, spans);
    let mut foreign: Vec<Vec<(u32, u32)>> = vec![Vec::new(); keep.len()];
    let mut others: Vec<(u32, u32)> = Vec::new();
    let mut seen: Vec<u32> = Vec::new();
    let mut parts_of = usize::MAX;
    for g in 0..ng as u32 {
        let p = gp_owner[g as usize];
        if !kept(p) {
            continue;
        }
        seen.clear();
        let mut put = |q: u32| {
            if q != p {
                seen.push(q);
            }
        };
        let r = gz.at(g);
        // The parts of the held block's zones (the zones around a gridpoint are its block's).
        if gz.block != parts_of {
            parts.block(model, gz.block, &gz.view, &mut cells, &mut zone_part);
            parts_of = gz.block;
        }
        let z0 = model.blocks.zone_start[gz.block];
        for &z in &gz.around[r] {
            let q = zone_part[(z - z0) as usize];
            put(q);
            gz.corners(z).iter().for_each(|&c| put(gp_owner[c as usize]));
            if q != p {
                foreign[at(p)].push((z, q));
            }
        }
        for &k in gs.of(g) {
            put(gp_owner[sc.node[k as usize] as usize]);
            sc.target[k as usize].iter().for_each(|&t| put(gp_owner[t as usize]));
        }
        seen.sort_unstable();
        seen.dedup();
        others.extend(seen.iter().map(|&q| (g, q)));
    }
    drop(gz);
    drop(zone_part);
    let mut reads: Vec<Vec<u32>> = vec![Vec::new(); keep.len()];
    let mut cost = vec![0u64; keep.len()];
    for (i, l) in lists.iter_mut().enumerate() {
        let p = keep.start + i;
        // The zones computed here: the owned ones and those another part owns (the ghosts, ascending).
        let ghosts = &mut foreign[i];
        ghosts.sort_unstable();
        ghosts.dedup();
        (l.ghost_zones, l.ghost_zone_owner) = ghosts.drain(..).unzip();
        let mut zones: Vec<u32> = l.owned_zones.clone();
        zones.extend_from_slice(&l.ghost_zones);
        let mut scs: Vec<u32> = l.owned_sc.clone();
        for &g in &l.owned_gp {
            scs.extend_from_slice(gs.of(g));
        }
        zones.sort_unstable();
        zones.dedup();
        scs.sort_unstable();
        scs.dedup();
        // The gridpoints read here that another part owns (the halo plan's ghosts are those; the owned
        // ones it would drop, and listing every zone's corners was 16 B per zone).
        let r = &mut reads[i];
        let mut read = |g: u32| {
            if gp_owner[g as usize] as usize != p {
                r.push(g);
            }
        };
        model.zones_of(&zones, |_, n, _| n.iter().for_each(|&g| read(g)));
        for &k in &scs {
            read(sc.node[k as usize]);
            sc.target[k as usize].iter().for_each(|&g| read(g));
            if gp_owner[sc.node[k as usize] as usize] as usize != p {
                l.ghost_sc.push(k);
            }
        }
        cost[i] = (zones.len() + scs.len()) as u64;
    }
    let readers = |g: u32, put: &mut dyn FnMut(u32)| {
        let at = others.partition_point(|x| x.0 < g);
        others[at..].iter().take_while(|x| x.0 == g).for_each(|x| put(x.1));
    };
    let halo = HaloPlan::build_range(
        &gp_owner,
        nparts,
        keep.clone(),
        |p| std::mem::take(&mut reads[p - keep.start]),
        readers,
    )?;
    for (i, l) in lists.iter_mut().enumerate() {
        l.ghost_gp = halo.parts[i].ghosts.clone();
        l.ghost_gp_owner = l.ghost_gp.iter().map(|&g| gp_owner[g as usize]).collect();
    }
    // Flow nodes: owned with their primary sub-contact.
    let net = &model.flow;
    let fn_owner: Vec<u32> = net.primary.iter().map(|&k| gp_owner[sc.node[k as usize] as usize]).collect();
    // Every subdomain holds every flow node: the network is small against the rock, and holding it
    // whole lets each subdomain run the flow sub-steps of an interval without exchanging (the same sums
    // on the same inputs everywhere). A distributed flow solve is for networks too large for that.
    for (n, &o) in fn_owner.iter().enumerate() {
        if kept(o) {
            lists[at(o)].owned_fn.push(n as u32);
        }
    }
    let every = |_: u32, put: &mut dyn FnMut(u32)| (0..nparts as u32).for_each(&mut *put);
    let fhalo =
        HaloPlan::build_range(&fn_owner, nparts, keep.clone(), |_| (0..fn_owner.len() as u32).collect(), every)?;
    for (i, l) in lists.iter_mut().enumerate() {
        l.ghost_fn = fhalo.parts[i].ghosts.clone();
    }
    Ok(Decomposition {
        parts: nparts,
        first: keep.start,
        lists,
        halos: vec![(Entity::Gridpoint, halo), (Entity::FlowNode, fhalo)],
        cost,
        requested,
    })
}

#[cfg(test)]
mod tests {
    use super::clusters::*;
    use super::*;

    /// The graph as it was built until 2026-12-24: every zone face sorted, consecutive equal faces an
    /// edge, and the pairs of `CsrGraph::from_edges` sorted as one list.
    fn graph_by_sorted_faces(model: &Model) -> CsrGraph {
        let nz = model.zones.len();
        let nv = nz + model.bodies.block.len();
        let anchor = anchors(model);
        let mut faces: Vec<([u32; 3], u32)> = Vec::new();
        model.each_zone(|z, n, _| {
            for f in crate::model::tet_faces(n) {
                faces.push((f, z as u32));
            }
        });
        faces.sort_unstable();
        let mut edges: Vec<(u32, u32, u32)> =
            faces.windows(2).filter(|w| w[0].0 == w[1].0).map(|w| (w[0].1, w[1].1, 1)).collect();
        let mut vwgt = vec![1u32; nv];
        contact_edges(model, &anchor, |a| a, &mut vwgt, &mut edges);
        let mut pairs: Vec<(u32, u32, u32)> =
            edges.iter().filter(|e| e.0 != e.1).flat_map(|&(a, b, w)| [(a, b, w), (b, a, w)]).collect();
        pairs.sort_unstable_by_key(|p| (p.0, p.1));
        let mut g = CsrGraph { xadj: vec![0; nv + 1], vwgt, ..Default::default() };
        for (i, &(a, b, w)) in pairs.iter().enumerate() {
            if i > 0 && (pairs[i - 1].0, pairs[i - 1].1) == (a, b) {
                *g.adjwgt.last_mut().expect("an edge before") += w;
                continue;
            }
            g.adjncy.push(b);
            g.adjwgt.push(w);
            g.xadj[a as usize + 1] += 1;
        }
        for v in 0..nv {
            g.xadj[v + 1] += g.xadj[v];
        }
        g
    }

    /// Every zone's cluster at `size` (numbered as the cluster graph numbers them: a block's lattice
    /// boxes, or its zones' centroids' cells), each block's found again; and the count.
    pub(super) fn clusters_of(model: &Model, size: f64) -> (Vec<u32>, u32) {
        let (mut cells, mut local) = (std::collections::HashMap::new(), Vec::new());
        let mut of = Vec::with_capacity(model.zones.len());
        let mut next = 0;
        for b in 0..model.blocks.poly.len() {
            let zones = (model.blocks.zone_start[b + 1] - model.blocks.zone_start[b]) as usize;
            let k = match LatticeClusters::of(model, b, size) {
                Some(l) => {
                    of.extend((0..zones).map(|z| next + l.zone(z)));
                    l.count()
                }
                None => {
                    let k = block_clusters(&model.block(b), size, &mut cells, &mut local);
                    of.extend(local.iter().map(|&c| next + c));
                    k
                }
            };
            next += k;
        }
        (of, next)
    }

    /// A model of blocks of both kinds: boxes (zoned on their lattices) and blocks cut by an oblique
    /// joint set (refined, or structured around centre nodes).
    pub(super) fn boxes_model() -> Model {
        let text = "domain = { box = { lo = [0, 0, 0], hi = [2, 1.5, 1.5] } }\n\
                    zone_size = 0.15\njoint_sets = [\n\
                    { joint = 'j', origin = [0.25, 0, 0], normal = [1, 0, 0], spacing = 0.5 },\n\
                    { joint = 'j', origin = [0, 0, 1.1], dip = 30, dip_direction = 80, spacing = 5 },\n]\n";
        model_of(text)
    }

    /// Two plates of one cell's thickness, each zoned on its lattice in tiles (86 × 86 cells a layer).
    pub(super) fn plates_model() -> Model {
        let text = "domain = { box = { lo = [0, 0, 0], hi = [0.86, 0.02, 0.86] } }\n\
                    zone_size = 0.01\njoint_sets = [\n\
                    { joint = 'j', origin = [0, 0.01, 0], normal = [0, 1, 0], spacing = 1 },\n]\n";
        let model = model_of(text);
        let tiled = (0..model.blocks.poly.len()).filter(|&b| model.lattice(b).is_some_and(|l| l.is_tiled()));
        assert_eq!(tiled.count(), 2, "two blocks zoned on their lattices in tiles");
        model
    }

    /// `scenarios/blocks_shear.toml`'s geometry: a box cut by three joint sets into boxes of a few
    /// cells (some a cell thick, on their lattices) and oblique blocks. A rank's plan on 2 MPI ranks
    /// once missed ghost zones of its small lattice blocks (the columns around a run of gridpoints).
    fn jointed_box_model() -> Model {
        let text = "domain = { box = { lo = [0, 0, 0], hi = [2, 1.5, 1.5] } }\n\
                    zone_size = 0.5\njoint_sets = [\n\
                    { joint = 'j', origin = [0.25, 0, 0], normal = [1, 0, 0], spacing = 0.5 },\n\
                    { joint = 'j', origin = [0, 0.3, 0], normal = [0, 1, 0], spacing = 0.5 },\n\
                    { joint = 'j', origin = [0, 0, 0.2], dip = 30, dip_direction = 80, spacing = 0.45 },\n]\n";
        model_of(text)
    }

    pub(super) fn voronoi_model() -> Model {
        model_of(
            "domain = { box = { lo = [0, 0, 0], hi = [1, 1, 1] } }\n\
                  voronoi = { cells = 12, joint = 'j', rng_seed = 3 }\nzone_size = 0.2\n",
        )
    }

    /// The model whose `[model]` table is `table`, of granite with one cohesive joint `j`.
    fn model_of(table: &str) -> Model {
        let text = format!(
            "name = 'g'\n[model]\n{table}[rock]\ndensity = 2700\nyoung = 50e9\npoisson = 0.25\n\
             [[joints]]\nname = 'j'\nlaw = 'cohesive'\ntension = 1e6\ncohesion = 1e6\nfriction = 30\n\
             [[stages]]\nname = 's'\nsteps = 1\n"
        );
        let (sc, _) = crate::scenario::load_str("g.toml", &text, &[]).expect("loads");
        crate::model::build::build(&sc).expect("builds")
    }

    /// A partition of clusters (forced on a small model) gives each subdomain the lists their
    /// definitions give from the part of every zone: the zones by their part, a whole cluster in one
    /// part; a gridpoint by the part of its lowest zone; the ghost zones those of another part at an
    /// owned gridpoint, with that part; and a rank's range of subdomains planned as the whole.
    #[test]
    fn a_partition_of_clusters_plans_the_lists_its_definitions_give() {
        for model in [voronoi_model(), boxes_model(), plates_model()] {
            a_partition_of_clusters_plans_the_lists_its_definitions_give_on(&model);
        }
    }

    fn a_partition_of_clusters_plans_the_lists_its_definitions_give_on(model: &Model) {
        let (nz, nparts) = (model.zones.len(), 3);
        let whole = decompose_clustered_from(model, nparts, |n| 0..n, 0).expect("decomposes");
        let mut part = vec![NONE; nz];
        for p in 0..nparts {
            for &z in &whole.list(p).owned_zones {
                assert_eq!(part[z as usize], NONE, "zone {z} owned twice");
                part[z as usize] = p as u32;
            }
        }
        assert!(part.iter().all(|&p| p != NONE), "every zone owned");
        // The clusters of every zone, and whether a zone graph's partition splits any.
        let (cluster, next) = clusters_of(model, cluster_zones(nz, nparts));
        // Whether two zones of one cluster lie in different parts.
        let split = |part: &[u32]| {
            let mut of = vec![NONE; next as usize];
            (0..nz).any(|z| {
                let c = &mut of[cluster[z] as usize];
                let before = std::mem::replace(c, part[z]);
                before != NONE && before != part[z]
            })
        };
        assert!(!split(&part), "a cluster split between parts");
        let fine = decompose(model, nparts).expect("decomposes");
        let mut fine_part = vec![0u32; nz];
        for p in 0..nparts {
            fine.list(p).owned_zones.iter().for_each(|&z| fine_part[z as usize] = p as u32);
        }
        assert!(split(&fine_part), "the zone graph's parts split clusters: the check above can fail");
        let anchor = anchors(model);
        let owner: Vec<u32> = anchor.iter().map(|&a| if a == NONE { 0 } else { part[a as usize] }).collect();
        for p in 0..nparts {
            let l = whole.list(p);
            let owned: Vec<u32> = (0..owner.len() as u32).filter(|&g| owner[g as usize] == p as u32).collect();
            assert_eq!(l.owned_gp, owned, "subdomain {p}'s gridpoints");
            let mut ghosts = Vec::new();
            model.each_zone(|z, n, _| {
                if part[z] != p as u32 && n.iter().any(|&g| owner[g as usize] == p as u32) {
                    ghosts.push(z as u32);
                }
            });
            assert!(!ghosts.is_empty(), "subdomain {p} has ghost zones");
            assert_eq!(l.ghost_zones, ghosts, "subdomain {p}'s ghost zones");
            let owners: Vec<u32> = ghosts.iter().map(|&z| part[z as usize]).collect();
            assert_eq!(l.ghost_zone_owner, owners, "subdomain {p}'s ghost zones' owners");
        }
        for keep in [0..1, 1..3, 2..3] {
            let some = decompose_clustered_from(model, nparts, |_| keep.clone(), 0).expect("decomposes");
            for p in keep.clone() {
                let (a, b) = (some.list(p), whole.list(p));
                assert_eq!(
                    (&a.owned_gp, &a.ghost_gp, &a.owned_zones, &a.ghost_zones, &a.ghost_zone_owner),
                    (&b.owned_gp, &b.ghost_gp, &b.owned_zones, &b.ghost_zones, &b.ghost_zone_owner),
                    "subdomain {p}'s lists"
                );
                assert_eq!(
                    (&a.owned_sc, &a.ghost_sc, some.cost[p - keep.start]),
                    (&b.owned_sc, &b.ghost_sc, whole.cost[p])
                );
            }
        }
    }

    #[test]
    fn a_ranks_subdomains_are_planned_as_the_whole_decomposition_plans_them() {
        for model in [voronoi_model(), boxes_model(), plates_model(), jointed_box_model()] {
            a_ranks_subdomains_are_planned_as_the_whole_decomposition_plans_them_on(&model);
        }
    }

    fn a_ranks_subdomains_are_planned_as_the_whole_decomposition_plans_them_on(model: &Model) {
        let whole = decompose(model, 5).expect("decomposes");
        assert_eq!((whole.len(), whole.planned()), (5, 0..5));
        // The sends, found from each gridpoint's readers, are the receivers' ghosts, as `HaloPlan::build`
        // pairs them from every part's reads.
        let mut owner = vec![u32::MAX; model.gridpoints.len()];
        for p in 0..5 {
            whole.list(p).owned_gp.iter().for_each(|&g| owner[g as usize] = p as u32);
        }
        let reads: Vec<Vec<u32>> = (0..5).map(|p| whole.list(p).ghost_gp.clone()).collect();
        let paired = HaloPlan::build(&owner, 5, &reads).expect("plan");
        assert_eq!(whole.halo(Entity::Gridpoint), Some(&paired), "the readers' sends");
        for keep in [0..2, 2..3, 3..5, 4..5] {
            let some = decompose_range(model, 5, |n| keep.start.min(n)..keep.end.min(n)).expect("decomposes");
            assert_eq!((some.len(), some.planned()), (5, keep.clone()));
            for p in keep.clone() {
                let (a, b) = (some.list(p), whole.list(p));
                assert_eq!(
                    (&a.owned_gp, &a.ghost_gp, &a.owned_zones, &a.ghost_zones, &a.owned_sc, &a.ghost_sc),
                    (&b.owned_gp, &b.ghost_gp, &b.owned_zones, &b.ghost_zones, &b.owned_sc, &b.ghost_sc),
                    "subdomain {p}'s lists"
                );
                assert_eq!((&a.owned_fn, &a.ghost_fn, &a.owned_bodies), (&b.owned_fn, &b.ghost_fn, &b.owned_bodies));
                assert_eq!(some.cost[p - keep.start], whole.cost[p]);
                for (e, h) in &some.halos {
                    assert_eq!(h.part(p), whole.halo(*e).and_then(|w| w.part(p)), "subdomain {p}'s {e:?} halo");
                }
            }
            assert!(!some.list(keep.start).ghost_gp.is_empty(), "a halo to compare");
        }
    }

    #[test]
    fn the_partition_graph_is_the_one_sorted_faces_gave() {
        let model = voronoi_model();
        assert!(model.zones.len() > 500 && model.subcontacts.node.len() > 100, "a jointed model");
        let g = graph(&model);
        assert!(g.adjncy.len() > 4 * model.zones.len(), "face neighbours and contacts");
        assert_eq!(g, graph_by_sorted_faces(&model), "the same vertices, edges and weights");
    }
}
