//! Graphs in CSR form, k-way partitions and halo plans for granite. No physics.
//!
//! A model is handed over as a weighted graph: vertices are the entities to distribute (zones or whole
//! blocks) with their cost, edges are the couplings that make halo traffic (shared gridpoints,
//! sub-contacts). Everything here is a pure function of its inputs, so a partition is reproducible.
#![warn(missing_docs)]
#![allow(clippy::needless_range_loop)]

/// An undirected graph in compressed sparse row form, each edge stored in both directions.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct CsrGraph {
    /// `xadj[v]..xadj[v+1]` indexes the neighbours of `v` in `adjncy`.
    pub xadj: Vec<u32>,
    /// Neighbour lists, sorted, without self-loops or duplicates.
    pub adjncy: Vec<u32>,
    /// Vertex weights (cost), one per vertex.
    pub vwgt: Vec<u32>,
    /// Edge weights, parallel to `adjncy`.
    pub adjwgt: Vec<u32>,
}

/// Sorts weighted edges `(a, b, w)` and merges the duplicates of each ordered pair, their weights
/// added: the same graph for [`CsrGraph::from_edges`] (which adds the weights of duplicates too), in
/// fewer entries — for an edge list that repeats pairs many times (the faces between two clusters),
/// merged as it grows.
pub fn merge_duplicate_edges(edges: &mut Vec<(u32, u32, u32)>) {
    edges.sort_unstable_by_key(|e| (e.0, e.1));
    let mut kept = 0;
    for i in 0..edges.len() {
        let e = edges[i];
        if kept > 0 && (edges[kept - 1].0, edges[kept - 1].1) == (e.0, e.1) {
            edges[kept - 1].2 += e.2;
        } else {
            edges[kept] = e;
            kept += 1;
        }
    }
    edges.truncate(kept);
    edges.shrink_to_fit();
}

impl CsrGraph {
    /// Builds the graph of `n` vertices from undirected weighted edges; duplicate edges add their
    /// weights, self-loops are dropped. Each vertex's edges are counted, placed and sorted in its own
    /// row (8 B per directed edge beside the result), not sorted as one list of pairs (12 B per
    /// directed edge, and the rows then copied out): the graph of a million zones built ~100 MB lighter.
    pub fn from_edges(n: usize, vwgt: Vec<u32>, edges: &[(u32, u32, u32)]) -> Self {
        let (start, rows) = Self::rows(n, edges);
        Self::from_rows(n, vwgt, start, rows)
    }

    /// [`CsrGraph::from_edges`] of an edge list it takes, released once the rows are placed: the list
    /// (12 B an edge) is not held beside the rows and the result (a model's partition graph peaked
    /// there).
    pub fn from_edge_list(n: usize, vwgt: Vec<u32>, edges: Vec<(u32, u32, u32)>) -> Self {
        let (start, rows) = Self::rows(n, &edges);
        drop(edges);
        Self::from_rows(n, vwgt, start, rows)
    }

    /// Each vertex's row start and its directed edges `(neighbour, weight)`, in edge order.
    fn rows(n: usize, edges: &[(u32, u32, u32)]) -> (Vec<usize>, Vec<(u32, u32)>) {
        let mut start = vec![0usize; n + 1];
        for &(a, b, _) in edges {
            if a != b {
                start[a as usize + 1] += 1;
                start[b as usize + 1] += 1;
            }
        }
        for v in 0..n {
            start[v + 1] += start[v];
        }
        let mut rows: Vec<(u32, u32)> = vec![(0, 0); start[n]];
        let mut fill = start.clone();
        for &(a, b, w) in edges {
            if a != b {
                rows[fill[a as usize]] = (b, w);
                fill[a as usize] += 1;
                rows[fill[b as usize]] = (a, w);
                fill[b as usize] += 1;
            }
        }
        (start, rows)
    }

    /// The graph from [`CsrGraph::rows`]: each row sorted by neighbour and its duplicates merged in
    /// place, then the rows copied out.
    fn from_rows(n: usize, vwgt: Vec<u32>, start: Vec<usize>, mut rows: Vec<(u32, u32)>) -> Self {
        assert_eq!(vwgt.len(), n, "one weight per vertex");
        let mut xadj = vec![0u32; n + 1];
        let mut kept = 0usize;
        for v in 0..n {
            let row_start = kept;
            let (a, b) = (start[v], start[v + 1]);
            rows[a..b].sort_unstable_by_key(|e| e.0);
            for i in a..b {
                let e = rows[i];
                if kept > row_start && rows[kept - 1].0 == e.0 {
                    rows[kept - 1].1 += e.1;
                } else {
                    rows[kept] = e;
                    kept += 1;
                }
            }
            xadj[v + 1] = kept as u32;
        }
        rows.truncate(kept);
        let adjncy = rows.iter().map(|e| e.0).collect();
        let adjwgt = rows.iter().map(|e| e.1).collect();
        Self { xadj, adjncy, vwgt, adjwgt }
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.vwgt.len()
    }

    /// Whether the graph has no vertices.
    pub fn is_empty(&self) -> bool {
        self.vwgt.is_empty()
    }

    /// Neighbours of `v`.
    pub fn neighbours(&self, v: usize) -> &[u32] {
        &self.adjncy[self.xadj[v] as usize..self.xadj[v + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csr_is_symmetric_and_merges_duplicates() {
        let g = CsrGraph::from_edges(4, vec![1, 1, 1, 1], &[(0, 1, 2), (1, 0, 3), (1, 2, 1), (3, 3, 9)]);
        assert_eq!(g.neighbours(0), &[1]);
        assert_eq!(g.neighbours(1), &[0, 2]);
        assert_eq!(g.neighbours(3), &[] as &[u32]);
        assert_eq!(g.adjwgt[0], 5);
        for v in 0..4 {
            for &u in g.neighbours(v) {
                assert!(g.neighbours(u as usize).contains(&(v as u32)));
            }
        }
    }
}

/// Errors of partitioning.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PartitionError {
    /// The graph cannot be handed to METIS (too large for its index type, inconsistent arrays).
    InvalidGraph(String),
    /// METIS failed.
    Metis(String),
}

impl std::fmt::Display for PartitionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PartitionError::InvalidGraph(m) => write!(f, "invalid graph: {m}"),
            PartitionError::Metis(m) => write!(f, "METIS: {m}"),
        }
    }
}

impl std::error::Error for PartitionError {}

/// The seed given to METIS, so that a partition is reproducible.
pub const METIS_SEED: i32 = 20_261_214;

/// A k-way partition of `g` (consumed: its arrays become METIS's) into `nparts` parts: the part of each vertex. One part needs no METIS.
/// METIS (multilevel k-way, minimising the edge cut) with a fixed seed is deterministic for a given graph.
pub fn kway(g: CsrGraph, nparts: usize) -> Result<Vec<u32>, PartitionError> {
    let n = g.len();
    if nparts <= 1 || n == 0 {
        return Ok(vec![0; n]);
    }
    if nparts > n {
        return Err(PartitionError::InvalidGraph(format!("{nparts} parts for {n} vertices")));
    }
    // Converted in place (`Idx` is 32 bits wide, as `u32`): no second copy of the graph beside METIS's.
    let fits = |v: &[u32]| v.iter().all(|&x| metis::Idx::try_from(x).is_ok());
    if !(fits(&g.xadj) && fits(&g.adjncy) && fits(&g.vwgt) && fits(&g.adjwgt)) {
        return Err(PartitionError::InvalidGraph("index too large for METIS".into()));
    }
    let conv = |v: Vec<u32>| -> Vec<metis::Idx> { v.into_iter().map(|x| x as metis::Idx).collect() };
    let CsrGraph { xadj, adjncy, vwgt, adjwgt } = g;
    let (xadj, adjncy, vwgt, adjwgt) = (conv(xadj), conv(adjncy), conv(vwgt), conv(adjwgt));
    let mut part = vec![0 as metis::Idx; n];
    // METIS keeps its random generator in global state: two partitions at once on different threads
    // would interleave its draws and lose reproducibility, so calls are serialised.
    static METIS_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _guard = METIS_LOCK.lock().unwrap_or_else(|e| e.into_inner());

    let np = metis::Idx::try_from(nparts).map_err(|_| PartitionError::InvalidGraph("too many parts".into()))?;
    metis::Graph::new(1, np, &xadj, &adjncy)
        .map_err(|e| PartitionError::InvalidGraph(e.to_string()))?
        .set_vwgt(&vwgt)
        .set_adjwgt(&adjwgt)
        .set_option(metis::option::Seed(METIS_SEED))
        .part_kway(&mut part)
        .map_err(|e| PartitionError::Metis(e.to_string()))?;
    Ok(part.into_iter().map(|p| p as u32).collect())
}

/// What one subdomain owns, reads, sends and receives. Entity ids are global; all lists are sorted.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PartPlan {
    /// Entities owned here.
    pub owned: Vec<u32>,
    /// Entities read here but owned elsewhere (ghosts).
    pub ghosts: Vec<u32>,
    /// `(neighbour, entities)` this part sends every exchange: its owned entities that are the
    /// neighbour's ghosts.
    pub sends: Vec<(u32, Vec<u32>)>,
    /// `(neighbour, entities)` received: this part's ghosts owned by the neighbour, in the sender's order.
    pub recvs: Vec<(u32, Vec<u32>)>,
    /// Owned entities that some neighbour reads (sent every exchange).
    pub boundary: Vec<u32>,
    /// Owned entities nobody else reads.
    pub interior: Vec<u32>,
}

/// The halo plan of a partition: for each part, owned and ghost entities and the exchange lists.
/// [`HaloPlan::build`] plans every part; [`HaloPlan::build_range`] a consecutive range of them (what one
/// MPI rank runs), from each entity's readers instead of every part's reads.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct HaloPlan {
    /// The first part planned.
    pub first: usize,
    /// One plan per part, from part `first` on.
    pub parts: Vec<PartPlan>,
}

impl HaloPlan {
    /// Builds the plan from the owner of every entity and, for each part, the entities it reads
    /// (owned or not; duplicates allowed). Every entity has exactly one owner by construction.
    pub fn build(owner: &[u32], nparts: usize, reads: &[Vec<u32>]) -> Result<Self, PartitionError> {
        if reads.len() != nparts {
            return Err(PartitionError::InvalidGraph(format!("{} read lists for {nparts} parts", reads.len())));
        }
        // Each entity's readers (CSR), the reads turned around: then every part is one of a range.
        let mut start = vec![0usize; owner.len() + 1];
        for &e in reads.iter().flatten() {
            if e as usize >= owner.len() {
                return Err(PartitionError::InvalidGraph(format!("entity {e} has no owner")));
            }
            start[e as usize + 1] += 1;
        }
        for k in 1..start.len() {
            start[k] += start[k - 1];
        }
        let mut fill = start.clone();
        let mut by = vec![0u32; start[owner.len()]];
        for (p, r) in reads.iter().enumerate() {
            for &e in r {
                by[fill[e as usize]] = p as u32;
                fill[e as usize] += 1;
            }
        }
        let readers = |e: u32, put: &mut dyn FnMut(u32)| {
            by[start[e as usize]..start[e as usize + 1]].iter().for_each(|&p| put(p))
        };
        Self::build_range(owner, nparts, 0..nparts, |p| reads[p].clone(), readers)
    }

    /// The plans of parts `keep` alone, equal to theirs in [`HaloPlan::build`]: `owner` of every entity,
    /// `reads(p)` the entities part `p` of `keep` reads (owned or not; duplicates allowed), and
    /// `readers(e, put)` calls `put(q)` for every part `q` that reads entity `e` (owned by a part of
    /// `keep`; repeats and the owner itself allowed). The other parts' reads are never formed.
    pub fn build_range(
        owner: &[u32],
        nparts: usize,
        keep: std::ops::Range<usize>,
        mut reads: impl FnMut(usize) -> Vec<u32>,
        readers: impl Fn(u32, &mut dyn FnMut(u32)),
    ) -> Result<Self, PartitionError> {
        if keep.end > nparts || keep.start > keep.end {
            return Err(PartitionError::InvalidGraph(format!("parts {keep:?} of {nparts}")));
        }
        if let Some(&bad) = owner.iter().find(|&&p| p as usize >= nparts) {
            return Err(PartitionError::InvalidGraph(format!("owner {bad} out of {nparts} parts")));
        }
        let mut parts: Vec<PartPlan> = vec![PartPlan::default(); keep.len()];
        for (e, &p) in owner.iter().enumerate() {
            if keep.contains(&(p as usize)) {
                parts[p as usize - keep.start].owned.push(e as u32);
            }
        }
        let mut seen: Vec<u32> = Vec::new();
        for (i, plan) in parts.iter_mut().enumerate() {
            let p = keep.start + i;
            let mut r = reads(p);
            r.sort_unstable();
            r.dedup();
            let mut recv_map: std::collections::BTreeMap<u32, Vec<u32>> = Default::default();
            for e in r {
                let o = *owner
                    .get(e as usize)
                    .ok_or_else(|| PartitionError::InvalidGraph(format!("entity {e} has no owner")))?;
                if o as usize != p {
                    plan.ghosts.push(e);
                    recv_map.entry(o).or_default().push(e);
                }
            }
            plan.recvs = recv_map.into_iter().collect();
            // Each owned entity, ascending, to every other part reading it: the lists come out sorted.
            let mut sends: std::collections::BTreeMap<u32, Vec<u32>> = Default::default();
            for &e in &plan.owned {
                seen.clear();
                readers(e, &mut |q| {
                    if q as usize != p {
                        seen.push(q);
                    }
                });
                seen.sort_unstable();
                seen.dedup();
                if let Some(&bad) = seen.iter().find(|&&q| q as usize >= nparts) {
                    return Err(PartitionError::InvalidGraph(format!("reader {bad} out of {nparts} parts")));
                }
                for &q in &seen {
                    sends.entry(q).or_default().push(e);
                }
                if seen.is_empty() {
                    plan.interior.push(e);
                } else {
                    plan.boundary.push(e);
                }
            }
            plan.sends = sends.into_iter().collect();
        }
        Ok(Self { first: keep.start, parts })
    }

    /// The plan of part `p`, if it is among those planned.
    pub fn part(&self, p: usize) -> Option<&PartPlan> {
        p.checked_sub(self.first).and_then(|i| self.parts.get(i))
    }

    /// Ghosts over owned entities, summed over the parts planned.
    pub fn halo_fraction(&self) -> f64 {
        let owned: usize = self.parts.iter().map(|p| p.owned.len()).sum();
        let ghosts: usize = self.parts.iter().map(|p| p.ghosts.len()).sum();
        if owned == 0 {
            0.0
        } else {
            ghosts as f64 / owned as f64
        }
    }
}

#[cfg(test)]
mod plan_tests {
    use super::*;

    /// A 4×4 grid graph of 16 vertices.
    fn grid() -> CsrGraph {
        let mut e = Vec::new();
        for i in 0..4u32 {
            for j in 0..4u32 {
                let v = i * 4 + j;
                if j < 3 {
                    e.push((v, v + 1, 1));
                }
                if i < 3 {
                    e.push((v, v + 4, 1));
                }
            }
        }
        CsrGraph::from_edges(16, vec![1; 16], &e)
    }

    /// Merging the duplicates of an edge list gives the graph the list gives: the same rows, weights
    /// added, in fewer entries.
    #[test]
    fn merged_edges_give_the_same_graph() {
        let mut e: Vec<(u32, u32, u32)> = Vec::new();
        for k in 0..200u32 {
            let (a, b) = ((k * 7) % 9, (k * 5 + 1) % 9);
            e.push((a, b, 1 + k % 3));
        }
        let whole = CsrGraph::from_edges(9, vec![1; 9], &e);
        let mut merged = e.clone();
        merge_duplicate_edges(&mut merged);
        assert!(merged.len() < e.len() / 2, "{} of {}", merged.len(), e.len());
        assert!(merged.windows(2).all(|w| (w[0].0, w[0].1) < (w[1].0, w[1].1)));
        assert_eq!(CsrGraph::from_edges(9, vec![1; 9], &merged), whole);
        assert_eq!(CsrGraph::from_edge_list(9, vec![1; 9], e), whole, "the list taken gives the same graph");
    }

    #[test]
    fn kway_is_reproducible_and_covers_all_parts() {
        let g = grid();
        let a = kway(g.clone(), 3).expect("partition");
        let b = kway(g.clone(), 3).expect("partition");
        assert_eq!(a, b, "{a:?} {b:?} {:?}", kway(g.clone(), 3));

        for p in 0..3 {
            assert!(a.contains(&p));
        }
        assert!(kway(g.clone(), 17).is_err());
        assert_eq!(kway(g.clone(), 1).expect("one part"), vec![0; 16]);
    }

    #[test]
    fn halo_plan_is_consistent() {
        let g = grid();
        let owner = kway(g.clone(), 4).expect("partition");
        // Each part reads its vertices and their neighbours.
        let mut reads = vec![Vec::new(); 4];
        for v in 0..16 {
            let p = owner[v] as usize;
            reads[p].push(v as u32);
            reads[p].extend_from_slice(g.neighbours(v));
        }
        let plan = HaloPlan::build(&owner, 4, &reads).expect("plan");
        let mut count = [0; 16];
        for part in &plan.parts {
            for &e in &part.owned {
                count[e as usize] += 1;
            }
        }
        assert!(count.iter().all(|&c| c == 1), "every entity owned exactly once");
        for (p, part) in plan.parts.iter().enumerate() {
            for &gh in &part.ghosts {
                assert_ne!(owner[gh as usize] as usize, p);
            }
            let received: usize = part.recvs.iter().map(|r| r.1.len()).sum();
            assert_eq!(received, part.ghosts.len(), "each ghost comes from one owner");
            for (q, list) in &part.recvs {
                let sender = &plan.parts[*q as usize];
                let s = sender.sends.iter().find(|s| s.0 as usize == p).expect("matching send");
                assert_eq!(&s.1, list, "send and receive lists match");
                assert!(list.iter().all(|e| owner[*e as usize] == *q));
            }
            assert_eq!(part.boundary.len() + part.interior.len(), part.owned.len());
        }
        assert!(plan.halo_fraction() > 0.0);
    }

    #[test]
    fn a_range_of_parts_is_planned_as_the_whole_plan_plans_it() {
        let g = grid();
        let owner = kway(g.clone(), 4).expect("partition");
        // Part p reads its vertices and their neighbours, so entity e is read by the owners of e and of
        // its neighbours.
        let reads = |p: usize| -> Vec<u32> {
            (0..16)
                .filter(|&v| owner[v] as usize == p)
                .flat_map(|v| [&[v as u32][..], g.neighbours(v)].concat())
                .collect()
        };
        let readers = |e: u32, put: &mut dyn FnMut(u32)| {
            put(owner[e as usize]);
            g.neighbours(e as usize).iter().for_each(|&v| put(owner[v as usize]));
        };
        let whole = HaloPlan::build(&owner, 4, &(0..4).map(reads).collect::<Vec<_>>()).expect("plan");
        for keep in [0..4, 0..1, 1..3, 3..4, 2..2] {
            let some = HaloPlan::build_range(&owner, 4, keep.clone(), reads, readers).expect("plan");
            assert_eq!(some.first, keep.start);
            assert_eq!(some.parts, whole.parts[keep.clone()], "parts {keep:?}");
            assert_eq!(some.part(keep.start), whole.parts.get(keep.start).filter(|_| !keep.is_empty()));
        }
        assert!(whole.parts.iter().any(|p| !p.sends.is_empty() && !p.interior.is_empty()), "a halo and an inside");
        assert!(HaloPlan::build_range(&owner, 4, 3..5, reads, readers).is_err(), "parts beyond the partition");
    }
}
