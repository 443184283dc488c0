//! The partition graph's clusters (from [`CLUSTER_FROM`] zones on): boxes of cells of a block zoned on
//! its own lattice (`LatticeClusters`, from the ids alone), cells of the zones' centroids in any other
//! block (`block_clusters`), the graph between them (`cluster_graph`), their size (`cluster_zones`),
//! and the parts METIS gives them, found again block by block where read (`Parts`).

use super::{anchors, block_face_pairs, contact_edges, graph_with, ZonesAround};
use crate::model::lattice::Lattice;
use crate::model::{BlockView, Model, NONE};
use partition::CsrGraph;

/// Models with at least this many zones are partitioned as a graph of zone clusters (`block_clusters`):
/// METIS's own work is about 100 B per vertex beside the graph's 40, and every MPI rank partitions the
/// whole graph, so on a model of millions of zones it was each rank's peak.
pub const CLUSTER_FROM: usize = 500_000;

/// Zones per cluster, at least (about).
pub(super) const CLUSTER_ZONES: f64 = 16.0;

/// Clusters per part, at least (about): the graph's vertices the partition of one part is found from.
pub(super) const CLUSTERS_PER_PART: f64 = 1024.0;

/// Graph vertices below which clusters stay at [`CLUSTER_ZONES`] (METIS's memory for a graph of
/// 2^20 vertices is about 150 MB): up to 16.7 M zones, or more on over 1 024 parts, the partitions are
/// those of 16-zone clusters.
pub(super) const GRAPH_VERTICES: f64 = (1 << 20) as f64;

/// The zones a cluster holds, about, in a model of `nz` zones split into `nparts`: [`CLUSTER_ZONES`],
/// or more where the graph would pass both [`GRAPH_VERTICES`] and [`CLUSTERS_PER_PART`] clusters a
/// part. The graph METIS sees, which every MPI rank forms and partitions whole, then grows with the
/// parts and not with the zones. The same on every rank (both counts are global).
pub(super) fn cluster_zones(nz: usize, nparts: usize) -> f64 {
    let vertices = (nparts.max(1) as f64 * CLUSTERS_PER_PART).max(GRAPH_VERTICES);
    (nz as f64 / vertices).max(CLUSTER_ZONES)
}

/// The clusters of one block's zones (`block`: its zones in order, with its positions) into `of`, numbered from 0 in the
/// order of their first zone, and their count: the zones whose centroids fall in one cell of a grid
/// whose cells hold about `size` ([`cluster_zones`]) of the block's mean zone volume. A pure function of
/// the block and the size, so every rank finds the same clusters, and so do two readers of one block.
pub(super) fn block_clusters(
    block: &BlockView<'_>,
    size: f64,
    cells: &mut std::collections::HashMap<[i64; 3], u32>,
    of: &mut Vec<u32>,
) -> u32 {
    of.clear();
    cells.clear();
    let zones = &block.zones;
    if zones.is_empty() {
        return 0;
    }
    let volume = |n: [u32; 4]| crate::model::tetrahedron(block.corners(n)).unwrap_or_default().0;
    let mean = zones.iter().map(|&n| volume(n).abs()).sum::<f64>() / zones.len() as f64;
    let side = (size * mean).cbrt().max(f64::MIN_POSITIVE);
    let mut next = 0u32;
    for &n in zones.iter() {
        let c = crate::model::centroid(block.corners(n)) / side;
        let key = [c.x.floor() as i64, c.y.floor() as i64, c.z.floor() as i64];
        of.push(*cells.entry(key).or_insert_with(|| {
            next += 1;
            next - 1
        }));
    }
    next
}

/// The clusters of a block zoned on its own lattice ([`Model::lattice`]): boxes of `s` cells, numbered
/// lexicographically. A zone's cluster (from its cell, `z / 6`), a gridpoint's anchor's (the lowest cell
/// holding its lattice point: the cell of its lowest zone), the clusters' weights and the zone faces
/// between them (two triangles a cell quad) follow from the ids alone: the block is not made again.
#[derive(Clone, Debug)]
pub(super) struct LatticeClusters {
    /// The block's lattice and its numbering.
    lattice: Lattice,
    /// Cells along the three lattice directions.
    n: [usize; 3],
    /// Cells a box along each.
    s: [usize; 3],
    /// Boxes along each.
    m: [usize; 3],
}

impl LatticeClusters {
    /// The boxes of block `b` for clusters of about `size` zones, if it is zoned on its lattice: one
    /// cell a side, grown a cell at a time along the directions in turn (the longest first) while that
    /// brings a box's zones closer to `size` (in ratio) and the box stays inside the block.
    pub(super) fn of(model: &Model, b: usize, size: f64) -> Option<Self> {
        let lattice = model.lattice(b)?;
        let n = lattice.n;
        let s = Self::box_cells(n, size);
        Some(Self { lattice, n, s, m: [0, 1, 2].map(|a| n[a].div_ceil(s[a])) })
    }
    /// The cells a box along each direction of a lattice of `n` cells, for about `size` zones ([`Self::of`]).
    pub(super) fn box_cells(n: [usize; 3], size: f64) -> [usize; 3] {
        let mut s = [1usize; 3];
        let mut axes = [0, 1, 2];
        axes.sort_by_key(|&a| std::cmp::Reverse(n[a]));
        let off = |s: &[usize; 3]| ((6 * s[0] * s[1] * s[2]) as f64 / size).ln().abs();
        'grow: loop {
            for &a in &axes {
                let mut t = s;
                t[a] += 1;
                if t[a] > n[a] {
                    continue;
                }
                if off(&t) >= off(&s) {
                    break 'grow;
                }
                s = t;
            }
            if (0..3).all(|a| s[a] == n[a]) {
                break;
            }
        }
        s
    }
    /// Number of clusters.
    pub(super) fn count(&self) -> u32 {
        (self.m[0] * self.m[1] * self.m[2]) as u32
    }
    /// The cluster of cell `c`.
    fn cell(&self, c: [usize; 3]) -> u32 {
        (((c[0] / self.s[0]) * self.m[1] + c[1] / self.s[1]) * self.m[2] + c[2] / self.s[2]) as u32
    }
    /// The cluster of the block's zone `z` (block-local).
    pub(super) fn zone(&self, z: usize) -> u32 {
        self.cell(self.lattice.cell_of_zone(z))
    }
    /// Calls `f(g, cluster)` for each of the block's gridpoints `g` (block-local, in order) with the
    /// cluster of its anchor: its lowest zone, in the earliest cell column around it and the lower of
    /// the cells there.
    pub(super) fn anchors(&self, mut f: impl FnMut(usize, u32)) {
        let l = &self.lattice;
        l.each_node(0..l.node_count() as u32, |g, p| {
            let [i, j] = l.column(l.first_column([p[0], p[1]]));
            f(g as usize, self.cell([i, j, p[2].saturating_sub(1)]));
        });
    }
    /// Calls `weight(cluster, zones)` for every cluster and `pair(a, b, faces)` for every two clusters
    /// whose boxes touch, `a < b`, with the zone faces between them.
    fn graph(&self, mut weight: impl FnMut(u32, u32), mut pair: impl FnMut(u32, u32, u32)) {
        let (m, n, s) = (self.m, self.n, self.s);
        let extent = |a: usize, i: usize| s[a].min(n[a] - i * s[a]);
        for i in 0..m[0] {
            for j in 0..m[1] {
                for k in 0..m[2] {
                    let e = [extent(0, i), extent(1, j), extent(2, k)];
                    let id = ((i * m[1] + j) * m[2] + k) as u32;
                    weight(id, (6 * e[0] * e[1] * e[2]) as u32);
                    let next = [(i + 1 < m[0], m[1] * m[2]), (j + 1 < m[1], m[2]), (k + 1 < m[2], 1)];
                    for (a, &(more, step)) in next.iter().enumerate() {
                        if more {
                            pair(id, id + step as u32, (2 * e[(a + 1) % 3] * e[(a + 2) % 3]) as u32);
                        }
                    }
                }
            }
        }
    }
}

/// [`graph`] with every zone replaced by its cluster (`block_clusters` at `size` zones: the clusters
/// numbered block after block; bodies after them), and the first cluster of each block (one past the
/// last at the end): a cluster's weight is its zones', an edge's weight the zone faces and sub-contacts
/// between two clusters. One pass over the blocks finds each block's clusters, its face pairs and the
/// cluster of each of its gridpoints' anchors (the first of the zones around it: [`anchors`]), so no
/// cluster is held for every zone; and each gridpoint's graph vertex (its anchor zone's cluster, or its
/// body after the clusters; `NONE` for one in no zone).
pub(super) fn cluster_graph(model: &Model, size: f64) -> (CsrGraph, Vec<u32>, Vec<u32>) {
    let mut anchor = vec![NONE; model.gridpoints.len()];
    let nb = model.blocks.poly.len();
    let mut around = ZonesAround::new(model);
    let (mut cells, mut of) = (std::collections::HashMap::new(), Vec::new());
    let mut starts = Vec::with_capacity(nb + 1);
    let mut vwgt: Vec<u32> = Vec::new();
    // Two clusters share many faces: the pairs are merged as they pile up (the graph is the same:
    // `CsrGraph::from_edges` adds the weights of duplicates), so that the list holds about the
    // distinct pairs, not one entry a face.
    let mut edges: Vec<(u32, u32, u32)> = Vec::new();
    let mut merge_at = MERGE_FROM;
    let mut next = 0u32;
    for b in 0..nb {
        starts.push(next);
        let gps = model.blocks.gp_start[b] as usize..model.blocks.gp_start[b + 1] as usize;
        if let Some(lattice) = LatticeClusters::of(model, b, size) {
            let k = lattice.count();
            vwgt.resize((next + k) as usize, 0);
            lattice.graph(|c, w| vwgt[(next + c) as usize] += w, |a, c, w| edges.push((next + a, next + c, w)));
            let a = &mut anchor[gps];
            lattice.anchors(|l, c| a[l] = next + c);
            next += k;
            continue;
        }
        let z0 = model.blocks.zone_start[b] as usize;
        around.hold(b);
        let k = block_clusters(&around.view, size, &mut cells, &mut of);
        vwgt.resize((next + k) as usize, 0);
        for &c in &of {
            vwgt[(next + c) as usize] += 1;
        }
        block_face_pairs(&mut around, b, |i, y| {
            let (ca, cb) = (next + of[i], next + of[y as usize - z0]);
            if ca != cb {
                edges.push((ca.min(cb), ca.max(cb), 1));
                if edges.len() >= merge_at {
                    partition::merge_duplicate_edges(&mut edges);
                    merge_at = (2 * edges.len()).max(MERGE_FROM);
                }
            }
        });
        for (l, a) in anchor[gps].iter_mut().enumerate() {
            let (first, end) = (around.start[l] as usize, around.start[l + 1] as usize);
            if first < end {
                *a = next + of[around.around[first] as usize - z0];
            }
        }
        next += k;
    }
    starts.push(next);
    let n = next as usize;
    // The bodies' anchors (`nz + body`) after the clusters; a block's anchors are its zones' or its body's.
    for (b, &body) in model.blocks.body.iter().enumerate().filter(|(_, &body)| body != NONE) {
        let gps = model.blocks.gp_start[b] as usize..model.blocks.gp_start[b + 1] as usize;
        anchor[gps].fill((n + body as usize) as u32);
    }
    let nv = n + model.bodies.block.len();
    vwgt.resize(nv, 1);
    contact_edges(model, &anchor, |a| a, &mut vwgt, &mut edges);
    partition::merge_duplicate_edges(&mut edges);
    (CsrGraph::from_edge_list(nv, vwgt, edges), starts, anchor)
}

/// Face pairs of the cluster graph gathered before their duplicates are merged.
pub(super) const MERGE_FROM: usize = 1 << 20;

/// The parts METIS gave the zones and bodies: of every graph vertex (zones, then bodies), or from
/// [`CLUSTER_FROM`] zones on of every cluster, each block's clusters found again where its zones' parts
/// are read ([`Parts::block`]), so that no part is held for every zone.
pub(super) enum Parts {
    /// One part for everything (no partition).
    One,
    /// The part of every zone, then of every body.
    Vertices(Vec<u32>),
    /// The part of every cluster (block after block, then the bodies), the first cluster of every
    /// block (`cluster_graph`), and the clusters' size.
    Clusters { part: Vec<u32>, starts: Vec<u32>, size: f64 },
}

impl Parts {
    /// METIS on [`graph`], or on the clusters' graph from `cluster_from` ([`CLUSTER_FROM`], or less in
    /// a test) zones on; and every gridpoint's owner, its anchor's part ([`anchors`]; 0 for one in no
    /// zone and no body).
    pub(super) fn find(
        model: &Model,
        nparts: usize,
        cluster_from: usize,
    ) -> Result<(Self, Vec<u32>), crate::error::Failure> {
        let nz = model.zones.len();
        if nparts <= 1 {
            return Ok((Self::One, vec![0; model.gridpoints.len()]));
        }
        let (parts, mut vertex) = if nz < cluster_from {
            let anchor = anchors(model);
            (Self::Vertices(partition::kway(graph_with(model, &anchor), nparts)?), anchor)
        } else {
            let size = cluster_zones(nz, nparts);
            let (g, starts, vertex) = cluster_graph(model, size);
            (Self::Clusters { part: partition::kway(g, nparts)?, starts, size }, vertex)
        };
        let part = match &parts {
            Self::Vertices(part) | Self::Clusters { part, .. } => part.as_slice(),
            Self::One => return Ok((Self::One, vec![0; vertex.len()])),
        };
        for v in vertex.iter_mut() {
            *v = if *v == NONE { 0 } else { part[*v as usize] };
        }
        Ok((parts, vertex))
    }

    /// The part of body `k` of a model of `nz` zones.
    pub(super) fn body(&self, nz: usize, k: usize) -> u32 {
        match self {
            Self::One => 0,
            Self::Vertices(part) => part[nz + k],
            Self::Clusters { part, starts, .. } => part[*starts.last().unwrap_or(&0) as usize + k],
        }
    }

    /// Whether [`Parts::block`] reads block `b`'s view: its zones' clusters found from their centroids.
    pub(super) fn reads(&self, model: &Model, b: usize) -> bool {
        matches!(self, Self::Clusters { size, .. } if LatticeClusters::of(model, b, *size).is_none())
    }

    /// The parts of block `b`'s zones in zone order into `out` (`view`: the block as read, when
    /// [`Parts::reads`] it; `cells`, a scratch map for its clusters).
    pub(super) fn block(
        &self,
        model: &Model,
        b: usize,
        view: &BlockView<'_>,
        cells: &mut std::collections::HashMap<[i64; 3], u32>,
        out: &mut Vec<u32>,
    ) {
        let zones = model.blocks.zone_start[b] as usize..model.blocks.zone_start[b + 1] as usize;
        out.clear();
        match self {
            Self::One => out.resize(zones.len(), 0),
            Self::Vertices(part) => out.extend_from_slice(&part[zones]),
            Self::Clusters { part, starts, size } => {
                let cluster = |c: u32| part[(starts[b] + c) as usize];
                if let Some(lattice) = LatticeClusters::of(model, b, *size) {
                    out.extend((0..zones.len()).map(|z| cluster(lattice.zone(z))));
                } else {
                    block_clusters(view, *size, cells, out);
                    out.iter_mut().for_each(|c| *c = cluster(*c));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{boxes_model, clusters_of, plates_model, voronoi_model};
    use super::super::{anchors, graph};
    use super::*;

    #[test]
    fn clusters_are_compact_pieces_of_one_block_and_keep_the_graphs_weights() {
        let model = voronoi_model();
        let (coarse, starts, vertex) = cluster_graph(&model, CLUSTER_ZONES);
        // The cluster of every zone, each block's clusters found again as `parts` finds them.
        let (mut cells, mut local, mut of) = (std::collections::HashMap::new(), Vec::new(), Vec::new());
        for b in 0..model.blocks.poly.len() {
            let k = block_clusters(&model.block(b), CLUSTER_ZONES, &mut cells, &mut local);
            assert_eq!(starts[b] + k, starts[b + 1], "block {b}'s clusters");
            of.extend(local.iter().map(|&c| starts[b] + c));
        }
        let n = *starts.last().expect("a block") as usize;
        let nz = model.zones.len();
        assert_eq!(of.len(), nz);
        // Each gridpoint's anchor became its anchor zone's cluster.
        for (g, &a) in anchors(&model).iter().enumerate() {
            assert_eq!(vertex[g], if a == NONE { NONE } else { of[a as usize] }, "gridpoint {g}'s vertex");
        }
        assert!(n > nz / 64 && n < nz / 4, "about 16 zones a cluster: {n} clusters of {nz} zones");
        let mut block = vec![NONE; n];
        for z in 0..nz {
            let (c, b) = (of[z] as usize, model.zone_block(z));
            assert!(block[c] == NONE || block[c] == b, "cluster {c} spans blocks {} and {b}", block[c]);
            block[c] = b;
        }
        let fine = graph(&model);
        assert_eq!(coarse.len(), n + model.bodies.block.len());
        let total = |v: &[u32]| v.iter().map(|&w| u64::from(w)).sum::<u64>();
        assert_eq!(total(&coarse.vwgt), total(&fine.vwgt), "the clusters carry every zone's weight");
        // An edge of the fine graph between two clusters is an edge weight of the coarse one; one inside a
        // cluster is dropped.
        let mut between = 0u64;
        for v in 0..nz {
            for (i, &u) in fine.neighbours(v).iter().enumerate() {
                if (u as usize) < nz && of[u as usize] != of[v] {
                    between += u64::from(fine.adjwgt[fine.xadj[v] as usize + i]);
                }
            }
        }
        assert_eq!(total(&coarse.adjwgt), between, "the coarse edges are the fine ones between clusters");
        let part = partition::kway(coarse, 3).expect("partition");
        assert_eq!(part.iter().copied().max(), Some(2), "three parts");
    }

    /// The cluster size: 16 zones until the graph would have more than 2^20 vertices and more than 1 024
    /// a part, then as many zones as keep it at the larger (the graph METIS sees grows with the parts,
    /// not the zones).
    #[test]
    fn clusters_grow_when_the_graph_would_pass_its_bound() {
        assert_eq!(cluster_zones(2_462_832, 4), CLUSTER_ZONES, "today's models keep their partitions");
        assert_eq!(cluster_zones(1 << 24, 1), CLUSTER_ZONES);
        assert_eq!(cluster_zones(1 << 26, 16), 64.0);
        assert_eq!(cluster_zones(1 << 26, 0), 64.0);
        assert_eq!(cluster_zones(1 << 26, 4096), 16.0);
        assert_eq!(cluster_zones(1 << 28, 4096), 64.0);
        for (nz, parts) in [(100_000_000usize, 1024usize), (100_000_000, 64), (500_000_000, 8192)] {
            let vertices = nz as f64 / cluster_zones(nz, parts);
            let bound = (parts as f64 * CLUSTERS_PER_PART).max(GRAPH_VERTICES);
            assert!((vertices / bound - 1.0).abs() < 1e-9, "{nz} zones on {parts}: {vertices} vertices");
        }
    }

    /// A lattice's boxes: the nearest (in ratio) to the clusters' zones that growing a cell at a time,
    /// the longest direction first, reaches; never beyond the block.
    #[test]
    fn lattice_boxes_are_near_the_cluster_size() {
        let boxes = |n, size| LatticeClusters::box_cells(n, size);
        assert_eq!(boxes([50, 50, 50], 16.0), [2, 1, 1], "12 zones, nearer 16 than 24");
        assert_eq!(boxes([50, 60, 50], 16.0), [1, 2, 1], "the longest direction first");
        assert_eq!(boxes([50, 50, 50], 95.0), [3, 3, 2], "108 zones");
        assert_eq!(boxes([50, 50, 50], 6.0), [1, 1, 1]);
        assert_eq!(boxes([1, 2, 1], 1000.0), [1, 2, 1], "the whole block");
        assert_eq!(boxes([2, 40, 1], 95.0), [2, 8, 1], "96 zones, the thin directions full");
    }

    /// The cluster graph of lattice boxes is the zone graph's between them: each cluster's weight its
    /// zones' (and sub-contacts'), each pair's the faces and sub-contacts between their zones, each
    /// gridpoint's vertex its anchor zone's cluster — the lattice's arithmetic checked against the
    /// zones made again, beside blocks clustered by their zones' centroids, at two cluster sizes.
    #[test]
    fn lattice_clusters_are_the_graph_of_their_zones() {
        let model = boxes_model();
        let nb = model.blocks.poly.len();
        let lattices = (0..nb).filter(|&b| model.lattice(b).is_some()).count();
        assert!(lattices > 1 && lattices < nb, "{lattices} of {nb} blocks on their lattices");
        lattice_clusters_are_the_graph_of_their_zones_on(&model);
        // Blocks numbered in tiles.
        lattice_clusters_are_the_graph_of_their_zones_on(&plates_model());
    }

    fn lattice_clusters_are_the_graph_of_their_zones_on(model: &Model) {
        let (nz, nb) = (model.zones.len(), model.blocks.poly.len());
        let anchor = anchors(model);
        let fine = graph(model);
        for size in [CLUSTER_ZONES, 100.0] {
            let (coarse, starts, vertex) = cluster_graph(model, size);
            let (of, n) = clusters_of(model, size);
            assert_eq!((of.len(), *starts.last().expect("blocks"), coarse.len()), (nz, n, n as usize));
            for (g, &a) in anchor.iter().enumerate() {
                assert_eq!(vertex[g], if a == NONE { NONE } else { of[a as usize] }, "gridpoint {g}'s vertex");
            }
            let mut weight = vec![0u32; n as usize];
            let mut want: std::collections::BTreeMap<(u32, u32), u64> = Default::default();
            for v in 0..nz {
                weight[of[v] as usize] += fine.vwgt[v];
                for (i, &u) in fine.neighbours(v).iter().enumerate() {
                    if of[u as usize] != of[v] {
                        *want.entry((of[v], of[u as usize])).or_default() +=
                            u64::from(fine.adjwgt[fine.xadj[v] as usize + i]);
                    }
                }
            }
            assert_eq!(coarse.vwgt, weight, "the clusters' weights at {size} zones");
            let mut got: std::collections::BTreeMap<(u32, u32), u64> = Default::default();
            for c in 0..n as usize {
                for (i, &u) in coarse.neighbours(c).iter().enumerate() {
                    *got.entry((c as u32, u)).or_default() += u64::from(coarse.adjwgt[coarse.xadj[c] as usize + i]);
                }
            }
            assert_eq!(got, want, "the clusters' edges at {size} zones");
            let sizes: Vec<u32> = (0..nb).map(|b| starts[b + 1] - starts[b]).collect();
            assert!(sizes.iter().all(|&k| k > 0), "every block has clusters: {sizes:?}");
        }
    }
}
