//! Graphs in CSR form, k-way partitions and halo plans for granite. No physics.
//!
//! A model is handed over as a weighted graph: vertices are the entities to distribute (zones or whole
//! blocks) with their cost, edges are the couplings that make halo traffic (shared gridpoints,
//! sub-contacts). Everything here is a pure function of its inputs, so a partition is reproducible.
#![warn(missing_docs)]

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

impl CsrGraph {
    /// Builds the graph of `n` vertices from undirected weighted edges; duplicate edges add their
    /// weights, self-loops are dropped.
    pub fn from_edges(n: usize, vwgt: Vec<u32>, edges: &[(u32, u32, u32)]) -> Self {
        assert_eq!(vwgt.len(), n, "one weight per vertex");
        let mut pairs: Vec<(u32, u32, u32)> = Vec::with_capacity(edges.len() * 2);
        for &(a, b, w) in edges {
            if a != b {
                pairs.push((a, b, w));
                pairs.push((b, a, w));
            }
        }
        pairs.sort_unstable_by_key(|p| (p.0, p.1));
        let mut xadj = vec![0u32; n + 1];
        let mut adjncy = Vec::with_capacity(pairs.len());
        let mut adjwgt: Vec<u32> = Vec::with_capacity(pairs.len());
        let mut last: Option<(u32, u32)> = None;
        for (a, b, w) in pairs {
            if last == Some((a, b)) {
                if let Some(x) = adjwgt.last_mut() {
                    *x += w;
                }
                continue;
            }
            last = Some((a, b));
            adjncy.push(b);
            adjwgt.push(w);
            xadj[a as usize + 1] += 1;
        }
        for v in 0..n {
            xadj[v + 1] += xadj[v];
        }
        Self {
            xadj,
            adjncy,
            vwgt,
            adjwgt,
        }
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
        let g = CsrGraph::from_edges(
            4,
            vec![1, 1, 1, 1],
            &[(0, 1, 2), (1, 0, 3), (1, 2, 1), (3, 3, 9)],
        );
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
