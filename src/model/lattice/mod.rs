//! The numbering of a block zoned on its own lattice: a hexahedral block zoned structured
//! (`mesh::structured_hex`) whose every cell is its six path (Kuhn) tetrahedra, so that its zones and
//! gridpoints follow from the cell counts, and a zone's cell, a gridpoint's lattice point and back from
//! their ids alone — the block need not be made again to read a part of it.
//!
//! Two numberings, the zoning's own (`mesh::structured_hex_with`):
//! - **lexicographic**: cells in order `(i, j, k)`, six zones each; node `(i, j, k)` at
//!   `(i·(n₁+1) + j)·(n₂+1) + k`;
//! - **in tiles** (a block whose layer of staged forces passes `mesh::tiles_for`): the cell columns
//!   `(i, j)` in tiles of `mesh::TILE × mesh::TILE` columns, tile after tile, each column's cells by `k`;
//!   the nodes numbered by the last zone that uses each, ties by their lexicographic number
//!   (`mesh::number_by_last_zone`). A node column `(i, j)` (every `k`) has its last zones in one cell
//!   column, the latest of the four around it, so the nodes come column after column: `finished[p]`
//!   counts the node columns before cell column `p`, and inside a column the nodes come cell by cell, in
//!   the order of their last tetrahedron and then their lexicographic number. The table is one entry a
//!   cell column (4 B a column: `n₀·n₁`, not a zone).
//!
//! Every position is made by `mesh::trilinear` and every cell by `mesh::kuhn_cell`, as the zoning makes
//! them, so the same bits. Lengths in metres; ids block-local.

use super::geometry::{Polyhedron, Vec3};
use super::mesh::{self, Cell};
use std::ops::Range;

mod zoning;
pub use zoning::{zone, Zoned};

/// A block's lattice and its numbering ([`Lattice::of`]).
#[derive(Clone, Debug)]
pub struct Lattice {
    /// Cells along the three lattice directions.
    pub n: [usize; 3],
    /// The block's corners' vertex ids, `c[i][j][k]`.
    c: [[[usize; 2]; 2]; 2],
    /// The block's corners, `x[i][j][k]`.
    x: [[[Vec3; 2]; 2]; 2],
    /// The zoning's tolerance of lexicographic comparisons.
    eps: f64,
    /// Cell columns a tile side (one tile, the lexicographic order, when not tiled).
    tile: usize,
    /// In tiles: the node columns whose last zones lie before cell column `p`, for every `p` and one
    /// past the last; `None` for the lexicographic numbering.
    finished: Option<Vec<u32>>,
}

/// Local corner id of the corner at bits `(a, b, c)` of a cell.
const fn local(a: usize, b: usize, c: usize) -> u8 {
    (a << 2 | b << 1 | c) as u8
}

/// The bits of local corner `l` ([`local`]).
const fn bits(l: u8) -> [usize; 3] {
    [(l >> 2) as usize, ((l >> 1) & 1) as usize, (l & 1) as usize]
}

impl Lattice {
    /// The lattice of `poly` zoned structured at `target`, numbered as the zoning numbers it. `None`
    /// when the block is not a hexahedron. Whether every cell is six path tetrahedra (no cell zoned
    /// around a centre node) is the caller's to tell, from the block's counts
    /// ([`crate::model::Model::lattice`]).
    pub fn of(poly: &Polyhedron, target: f64) -> Option<Self> {
        let n = mesh::hex_counts(poly, target)?;
        Self::with(poly, target, mesh::tiles_for(n[1], n[2]))
    }

    /// [`Lattice::of`] with the choice of tiles given.
    pub(super) fn with(poly: &Polyhedron, target: f64, tiled: bool) -> Option<Self> {
        if target <= 0.0 {
            return None;
        }
        let (c, n) = (mesh::hex_corners(poly)?, mesh::hex_counts(poly, target)?);
        let tile = if tiled { mesh::TILE } else { n[0].max(n[1]) };
        let x = mesh::corner_points(poly, &c);
        let mut lattice = Self { n, c, x, eps: 1e-9 * poly.radius(), tile: tile.max(1), finished: None };
        if tiled {
            let mut finished = vec![0u32; n[0] * n[1] + 1];
            for i in 0..=n[0] {
                for j in 0..=n[1] {
                    finished[lattice.last_column([i, j]) + 1] += 1;
                }
            }
            for p in 1..finished.len() {
                finished[p] += finished[p - 1];
            }
            lattice.finished = Some(finished);
        }
        Some(lattice)
    }

    /// Whether it is numbered in tiles.
    pub fn is_tiled(&self) -> bool {
        self.finished.is_some()
    }

    /// The number of zones.
    pub fn zone_count(&self) -> usize {
        6 * self.n[0] * self.n[1] * self.n[2]
    }

    /// The number of gridpoints.
    pub fn node_count(&self) -> usize {
        (self.n[0] + 1) * (self.n[1] + 1) * (self.n[2] + 1)
    }

    /// The number of cell columns.
    pub fn column_count(&self) -> usize {
        self.n[0] * self.n[1]
    }

    /// Lattice point `p`'s position (m).
    pub fn point(&self, p: [usize; 3]) -> Vec3 {
        mesh::trilinear(&self.x, self.n, p)
    }

    /// The place in the zoning's order of cell column `(i, j)`.
    pub fn position(&self, [i, j]: [usize; 2]) -> usize {
        let (nu, nv, t) = (self.n[0], self.n[1], self.tile);
        let (ti, tj) = (i / t, j / t);
        let (wi, wj) = (t.min(nu - ti * t), t.min(nv - tj * t));
        ti * t * nv + tj * t * wi + (i - ti * t) * wj + (j - tj * t)
    }

    /// The cell column at place `p` of the zoning's order ([`Lattice::position`]'s inverse).
    pub fn column(&self, p: usize) -> [usize; 2] {
        let (nu, nv, t) = (self.n[0], self.n[1], self.tile);
        let ti = p / (t * nv);
        let r = p - ti * t * nv;
        let wi = t.min(nu - ti * t);
        let tj = r / (t * wi);
        let r = r - tj * t * wi;
        let wj = t.min(nv - tj * t);
        [ti * t + r / wj, tj * t + r % wj]
    }

    /// The places of the cell columns around node column `q` (those of which it is a corner).
    fn columns_around(&self, q: [usize; 2]) -> impl Iterator<Item = usize> + '_ {
        let (nu, nv) = (self.n[0], self.n[1]);
        let is = q[0].saturating_sub(1)..(q[0] + 1).min(nu);
        is.flat_map(move |i| (q[1].saturating_sub(1)..(q[1] + 1).min(nv)).map(move |j| self.position([i, j])))
    }

    /// The latest cell column around node column `q`: the one its nodes' last zones lie in.
    fn last_column(&self, q: [usize; 2]) -> usize {
        self.columns_around(q).max().unwrap_or(0)
    }

    /// The earliest cell column around node column `q`: the one its nodes' first zones lie in.
    pub fn first_column(&self, q: [usize; 2]) -> usize {
        self.columns_around(q).min().unwrap_or(0)
    }

    /// The cell of zone `z`.
    pub fn cell_of_zone(&self, z: usize) -> [usize; 3] {
        let c = z / 6;
        let [i, j] = self.column(c / self.n[2]);
        [i, j, c % self.n[2]]
    }

    /// The first zone of cell `c`.
    pub fn first_zone(&self, c: [usize; 3]) -> usize {
        6 * (self.position([c[0], c[1]]) * self.n[2] + c[2])
    }

    /// The six tetrahedra of the cell of corner positions `x` (by local id, [`local`]) in its local
    /// corner ids, oriented as the zoning orients them; `None` when the cell is not six path
    /// tetrahedra.
    fn kuhn(&self, x: &[Vec3; 8]) -> Option<[[u32; 4]; 6]> {
        let ids = std::array::from_fn(|a| std::array::from_fn(|b| std::array::from_fn(|cc| local(a, b, cc) as u32)));
        let Cell::Kuhn(mut six) = mesh::kuhn_cell(&ids, x, self.eps) else { return None };
        mesh::orient_tets(x, &mut six);
        Some(six)
    }

    /// Which of the four node columns at the corners of cell column `[i, j]` (at place `p`), by
    /// [`local`]'s bits `(a, b)` at `2a + b`, have their last zones in it.
    fn ends_here(&self, [i, j]: [usize; 2], p: usize) -> [bool; 4] {
        [(0, 0), (0, 1), (1, 0), (1, 1)].map(|(a, b)| self.last_column([i + a, j + b]) == p)
    }

    /// The gridpoint at lattice point `p` (in tiles, from the one cell its node's last zone is in).
    pub fn gp(&self, p: [usize; 3]) -> u32 {
        let n = self.n;
        let Some(f) = &self.finished else { return ((p[0] * (n[1] + 1) + p[1]) * (n[2] + 1) + p[2]) as u32 };
        let col = self.last_column([p[0], p[1]]);
        let [i, j] = self.column(col);
        let k = p[2].min(n[2] - 1);
        let start = self.cell([i, j, k]).map_or(0, |six| six[0][0] as u8);
        let (list, len) = finishing(self.ends_here([i, j], col), start, k + 1 == n[2]);
        let me = local(p[0] - i, p[1] - j, p[2] - k);
        let r = list[..len].iter().position(|&c| c == me).unwrap_or(0);
        ((n[2] + 1) * f[col] as usize + (f[col + 1] - f[col]) as usize * k + r) as u32
    }

    /// The six tetrahedra of cell `c` in its local corner ids ([`local`]), as the zoning makes them.
    fn cell(&self, c: [usize; 3]) -> Option<[[u32; 4]; 6]> {
        let x = std::array::from_fn(|l| {
            let b = bits(l as u8);
            self.point([c[0] + b[0], c[1] + b[1], c[2] + b[2]])
        });
        self.kuhn(&x)
    }

    /// Where gridpoint `g`'s node lies in a tiled numbering: its cell column's place, its cell's `k`
    /// and its rank among the cell's nodes ([`finishing`]).
    fn locate(&self, f: &[u32], g: u32) -> (usize, usize, usize) {
        let per = (self.n[2] + 1) as u64;
        let col = f.partition_point(|&x| x as u64 * per <= g as u64).saturating_sub(1);
        let r = g as usize - (self.n[2] + 1) * f[col] as usize;
        let q = ((f[col + 1] - f[col]) as usize).max(1);
        let k = (r / q).min(self.n[2] - 1);
        (col, k, r - q * k)
    }

    /// The lattice point of gridpoint `g`.
    pub fn node(&self, g: u32) -> [usize; 3] {
        let mut out = [0; 3];
        self.each_node(g..g + 1, |_, p| out = p);
        out
    }

    /// Calls `f(g, p)` for every gridpoint `g` of `ids` in order, `p` its lattice point.
    pub fn each_node(&self, ids: Range<u32>, mut f: impl FnMut(u32, [usize; 3])) {
        let n = self.n;
        if self.finished.is_none() {
            for g in ids {
                let g_ = g as usize;
                f(g, [g_ / ((n[1] + 1) * (n[2] + 1)), (g_ / (n[2] + 1)) % (n[1] + 1), g_ % (n[2] + 1)]);
            }
            return;
        }
        Cache::new(self).walk(ids, |g, p, _| f(g, p));
    }

    /// The positions of gridpoints `ids`, in order.
    pub fn points(&self, ids: Range<u32>) -> Vec<Vec3> {
        let mut out = Vec::with_capacity(ids.len());
        if self.finished.is_none() {
            self.each_node(ids, |_, p| out.push(self.point(p)));
        } else {
            Cache::new(self).walk(ids, |_, _, x| out.push(x));
        }
        out
    }

    /// The zones of the cell columns at places `cols`, in zone order (the first is zone
    /// `6·n₂·cols.start`), their corners in the block's gridpoint ids, and the positions of the
    /// gridpoints from the lowest to the highest of their corners, with the lowest; the cells found
    /// once for both. `None` when a cell is not six path tetrahedra or `cols` is empty.
    pub fn slab(&self, cols: Range<usize>) -> Option<(u32, Vec<[u32; 4]>, Vec<Vec3>)> {
        let mut zones = Vec::with_capacity(6 * self.n[2] * cols.len());
        let mut cache = Cache::new(self);
        for p in cols {
            cache.zones(p, &mut zones)?;
        }
        let lo = zones.iter().flatten().copied().min()?;
        let hi = zones.iter().flatten().copied().max()?;
        let mut pos = Vec::with_capacity((hi + 1 - lo) as usize);
        if self.finished.is_none() {
            self.each_node(lo..hi + 1, |_, p| pos.push(self.point(p)));
        } else {
            cache.walk(lo..hi + 1, |_, _, x| pos.push(x));
        }
        Some((lo, zones, pos))
    }

    /// The cell columns (places) that hold zones `first..=last`.
    pub fn columns_of_zones(&self, first: usize, last: usize) -> Range<usize> {
        let per = 6 * self.n[2];
        first / per..last / per + 1
    }

    /// The cell columns (places, a range) that hold every zone around gridpoints `first..=last`.
    pub fn columns_around_gridpoints(&self, first: u32, last: u32) -> Range<usize> {
        let (mut lo, mut hi) = (usize::MAX, 0);
        let mut take = |q: [usize; 2]| {
            lo = lo.min(self.first_column(q));
            hi = hi.max(self.last_column(q));
        };
        match &self.finished {
            None => {
                let per = (self.n[2] + 1) as u32;
                let (a, b) = (first / per, last / per);
                let nv1 = self.n[1] + 1;
                // Every node column between (the first and last alone do not bound them: the last
                // column around (n₀, 0) comes before the one around (n₀ - 1, n₁)).
                for q in a as usize..=b as usize {
                    take([q / nv1, q % nv1]);
                }
            }
            Some(f) => {
                let (c0, c1) = (self.locate(f, first).0, self.locate(f, last).0);
                for p in c0..=c1 {
                    let [i, j] = self.column(p);
                    for (da, db) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                        let q = [i + da, j + db];
                        if self.last_column(q) == p {
                            take(q);
                        }
                    }
                }
            }
        }
        lo.min(hi)..hi + 1
    }
}

/// The local corners of a cell (its path tetrahedra from corner `a`; `ends[2a + b]` whether the node
/// column at its corner bits `(a, b)` ends in its cell column, [`Lattice::ends_here`]; `last_cell`
/// whether it is its column's last) whose nodes' last zone is one of the cell's, in their numbering's
/// order: by that zone, then by their lexicographic number (the order of the local ids).
fn finishing(ends: [bool; 4], a: u8, last_cell: bool) -> ([u8; 8], usize) {
    // Every case once (16 sets of node columns, 8 start corners, last cell or not): a cell's list is
    // asked for each node that ends in it.
    static TABLE: std::sync::OnceLock<Vec<([u8; 8], usize)>> = std::sync::OnceLock::new();
    let table = TABLE.get_or_init(|| {
        (0..256usize)
            .map(|case| {
                let ends: [bool; 4] = std::array::from_fn(|q| case >> q & 1 == 1);
                finishing_of(ends, (case >> 4 & 7) as u8, case >> 7 == 1)
            })
            .collect()
    });
    let mask = ends.iter().enumerate().fold(0, |m, (q, &e)| m | usize::from(e) << q);
    table[mask | (a as usize & 7) << 4 | usize::from(last_cell) << 7]
}

/// [`finishing`], found.
fn finishing_of(ends: [bool; 4], a: u8, last_cell: bool) -> ([u8; 8], usize) {
    let mut items = [(0usize, 0u8); 8];
    let mut len = 0;
    for (q, _) in ends.iter().enumerate().filter(|e| *e.1) {
        for dc in 0..=usize::from(last_cell) {
            let l = local(q >> 1, q & 1, dc);
            items[len] = (last_path(a, l), l);
            len += 1;
        }
    }
    items[..len].sort_unstable();
    (items.map(|i| i.1), len)
}

/// No slot yet ([`Cache`]).
const EMPTY: u32 = u32::MAX;

/// What a reader of many cells of a [`Lattice`] finds once for all of them: the node columns'
/// positions and gridpoints, and the cell columns' cells (their six tetrahedra in local ids, whose
/// first corner orders the nodes that end in the cell). Each lattice point's position and each cell's
/// tetrahedra are then made once. Kept in slots, a node column's or a cell column's made when first
/// asked for (a table of 4 B a column, not a hash map: the reads are a step's inner loop at setup).
struct Cache<'a> {
    lattice: &'a Lattice,
    /// Node column `q₀·(n₁+1) + q₁` → its slot in `pos` (`n₂ + 1` positions a slot).
    pos_slot: Vec<u32>,
    pos: Vec<Vec3>,
    /// Node column → its slot in `ids` (`n₂ + 1` gridpoints a slot).
    id_slot: Vec<u32>,
    ids: Vec<u32>,
    /// Cell column place → its slot in `cells` (`n₂` cells a slot).
    cell_slot: Vec<u32>,
    /// Each cell's six tetrahedra in local ids ([`local`]), or `None` when it is not six path
    /// tetrahedra.
    cells: Vec<Option<[[u8; 4]; 6]>>,
}

impl<'a> Cache<'a> {
    fn new(lattice: &'a Lattice) -> Self {
        let node_columns = (lattice.n[0] + 1) * (lattice.n[1] + 1);
        Self {
            lattice,
            pos_slot: vec![EMPTY; node_columns],
            pos: Vec::new(),
            id_slot: vec![EMPTY; node_columns],
            ids: Vec::new(),
            cell_slot: vec![EMPTY; lattice.column_count()],
            cells: Vec::new(),
        }
    }

    /// Node column `q`'s positions, `k = 0..=n₂`.
    fn positions(&mut self, q: [usize; 2]) -> &[Vec3] {
        let l = self.lattice;
        let (nw, at) = (l.n[2] + 1, q[0] * (l.n[1] + 1) + q[1]);
        if self.pos_slot[at] == EMPTY {
            self.pos_slot[at] = (self.pos.len() / nw) as u32;
            self.pos.extend((0..nw).map(|k| l.point([q[0], q[1], k])));
        }
        let s = self.pos_slot[at] as usize * nw;
        &self.pos[s..s + nw]
    }

    /// The corner positions of cell `k` of cell column `[i, j]`, by local id.
    fn corners(&mut self, [i, j]: [usize; 2], k: usize) -> [Vec3; 8] {
        let mut x = [Vec3::zeros(); 8];
        for (q, d) in [(0, 0), (0, 1), (1, 0), (1, 1)].into_iter().enumerate() {
            let column = self.positions([i + d.0, j + d.1]);
            x[2 * q] = column[k];
            x[2 * q + 1] = column[k + 1];
        }
        x
    }

    /// The cells of the cell column at place `p`, `k = 0..n₂`.
    fn cells(&mut self, p: usize) -> &[Option<[[u8; 4]; 6]>] {
        let nw = self.lattice.n[2];
        if self.cell_slot[p] == EMPTY {
            let l = self.lattice;
            let ij = l.column(p);
            self.cell_slot[p] = (self.cells.len() / nw) as u32;
            for k in 0..nw {
                let six = l.kuhn(&self.corners(ij, k)).map(|six| six.map(|t| t.map(|c| c as u8)));
                self.cells.push(six);
            }
        }
        let s = self.cell_slot[p] as usize * nw;
        &self.cells[s..s + nw]
    }

    /// The start corners of the cells of the cell column at place `p` (0 for a cell that is not six
    /// path tetrahedra).
    fn starts(&mut self, p: usize) -> Vec<u8> {
        self.cells(p).iter().map(|c| c.map_or(0, |six| six[0][0])).collect()
    }

    /// Node column `q`'s gridpoints, `k = 0..=n₂`.
    fn ids(&mut self, q: [usize; 2]) -> &[u32] {
        let l = self.lattice;
        let (n, nw) = (l.n, l.n[2]);
        let at = q[0] * (n[1] + 1) + q[1];
        if self.id_slot[at] == EMPTY {
            self.id_slot[at] = (self.ids.len() / (nw + 1)) as u32;
            match &l.finished {
                None => self.ids.extend((0..=nw).map(|k| (at * (nw + 1) + k) as u32)),
                Some(f) => {
                    let col = l.last_column(q);
                    let [i, j] = l.column(col);
                    let ends = l.ends_here([i, j], col);
                    let (base, count) = ((nw + 1) * f[col] as usize, (f[col + 1] - f[col]) as usize);
                    let starts = self.starts(col);
                    for k in 0..=nw {
                        let kc = k.min(nw - 1);
                        let (list, len) = finishing(ends, starts[kc], kc + 1 == nw);
                        let me = local(q[0] - i, q[1] - j, k - kc);
                        let r = list[..len].iter().position(|&x| x == me).unwrap_or(0);
                        self.ids.push((base + count * kc + r) as u32);
                    }
                }
            }
        }
        let s = self.id_slot[at] as usize * (nw + 1);
        &self.ids[s..s + nw + 1]
    }

    /// The zones of the cell column at place `p` into `out`, in zone order, their corners in the
    /// block's gridpoint ids; `None` when a cell is not six path tetrahedra.
    fn zones(&mut self, p: usize, out: &mut Vec<[u32; 4]>) -> Option<()> {
        let l = self.lattice;
        let [i, j] = l.column(p);
        let nw = l.n[2];
        let mut ids = [[0u32; 2]; 4];
        let start = out.len();
        // Room for the column's zones first, so that `cells` and `ids` borrow the cache in turn.
        out.resize(start + 6 * nw, [0; 4]);
        for k in 0..nw {
            for (q, d) in [(0, 0), (0, 1), (1, 0), (1, 1)].into_iter().enumerate() {
                let column = self.ids([i + d.0, j + d.1]);
                ids[q] = [column[k], column[k + 1]];
            }
            let six = self.cells(p)[k]?;
            let at = |c: u8| ids[(c >> 1) as usize][(c & 1) as usize];
            for (s, t) in six.iter().enumerate() {
                out[start + 6 * k + s] = t.map(at);
            }
        }
        Some(())
    }

    /// Calls `f(g, p, x)` for every gridpoint `g` of `ids` in order (numbered in tiles), `p` its
    /// lattice point and `x` its position.
    fn walk(&mut self, ids: Range<u32>, mut f: impl FnMut(u32, [usize; 3], Vec3)) {
        let l = self.lattice;
        let (Some(fin), false) = (&l.finished, ids.is_empty()) else { return };
        let nw = l.n[2];
        let (mut col, mut k, mut r) = l.locate(fin, ids.start);
        let mut g = ids.start;
        while g < ids.end && col < l.column_count() {
            if fin[col + 1] > fin[col] {
                let [i, j] = l.column(col);
                let ends = l.ends_here([i, j], col);
                let starts = self.starts(col);
                while k < nw && g < ids.end {
                    let (list, len) = finishing(ends, starts[k], k + 1 == nw);
                    for &c in &list[r.min(len)..len] {
                        if g == ids.end {
                            return;
                        }
                        let b = bits(c);
                        let x = self.positions([i + b[0], j + b[1]])[k + b[2]];
                        f(g, [i + b[0], j + b[1], k + b[2]], x);
                        g += 1;
                    }
                    (k, r) = (k + 1, 0);
                }
            }
            (col, k, r) = (col + 1, 0, 0);
        }
    }
}

/// The last of the six path tetrahedra from corner `a` ([`mesh::PATHS`]) that holds local corner `l`.
fn last_path(a: u8, l: u8) -> usize {
    let d = a ^ l;
    (0..6)
        .rev()
        .find(|&s| {
            let mut at = 0u8;
            d == 0
                || d == 7
                || mesh::PATHS[s].iter().any(|&axis| {
                    at ^= 4 >> axis;
                    at == d
                })
        })
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::geometry::Plane;

    /// The blocks of the tests: a box, a parallelepiped (a sheared box: every cell alike) and a box
    /// cut by an oblique plane through two of its edges' ends (a hexahedron whose cells differ).
    fn blocks() -> Vec<(Polyhedron, f64)> {
        let boxy = Polyhedron::cuboid(Vec3::new(0.1, -0.2, 0.3), Vec3::new(3.1, 1.5, 0.8));
        let mut sheared = boxy.clone();
        sheared.verts.iter_mut().for_each(|v| v.x += 0.3 * v.z);
        for f in 0..sheared.faces.len() {
            let (a, b, c) = {
                let v = &sheared.faces[f].verts;
                (sheared.verts[v[0]], sheared.verts[v[1]], sheared.verts[v[2]])
            };
            sheared.faces[f].normal = (b - a).cross(&(c - a)).normalize();
        }
        let (cut, _) = boxy.split(&Plane::through(Vec3::new(2.0, 0.0, 0.5), Vec3::new(1.0, 0.05, 0.02)), 0, 1e-9);
        vec![(boxy, 0.13), (sheared, 0.17), (cut.expect("a part"), 0.11)]
    }

    /// In either numbering, every gridpoint's lattice point and back, its position, every zone's cell
    /// and every cell's zones, read a column range at a time, are the whole zoning's, bit for bit; the
    /// column ranges around gridpoints hold every zone around them.
    #[test]
    fn a_lattice_reads_as_the_zoning_numbers_it() {
        let mut tiled_seen = 0;
        for (poly, target) in blocks() {
            for tiled in [false, true] {
                let whole = mesh::structured_hex_with(
                    &poly,
                    target,
                    if tiled { |_, _| true } else { |_, _| false },
                    mesh::Make::Whole,
                )
                .expect("a hexahedron");
                let l = Lattice::with(&poly, target, tiled).expect("a hexahedron");
                let n = l.n;
                if whole.nodes.len() != l.node_count() {
                    continue; // a cell around a centre node: not a lattice block
                }
                tiled_seen += usize::from(tiled && n[0] > mesh::TILE && n[1] > mesh::TILE);
                assert_eq!(whole.tets.len(), l.zone_count());
                for g in 0..l.node_count() as u32 {
                    let p = l.node(g);
                    assert_eq!(l.gp(p), g, "{n:?} tiled {tiled}: gridpoint {g} at {p:?}");
                    assert_eq!(l.point(p), whole.nodes[g as usize], "gridpoint {g}'s position");
                }
                assert_eq!(l.points(0..l.node_count() as u32), whole.nodes, "every position in order");
                let mid = l.node_count() as u32 / 3;
                assert_eq!(l.points(mid..2 * mid), whole.nodes[mid as usize..2 * mid as usize], "a third");
                for p in 0..l.column_count() {
                    assert_eq!(l.position(l.column(p)), p);
                }
                let per = 6 * n[2];
                let cols = l.column_count();
                for r in [0..1, 1..3, cols / 2..cols, 0..cols] {
                    let (lo, zones, pos) = l.slab(r.clone()).expect("Kuhn cells");
                    assert_eq!(pos, whole.nodes[lo as usize..lo as usize + pos.len()], "the slab's positions");
                    assert_eq!(zones, whole.tets[r.start * per..r.end * per], "{n:?} tiled {tiled}: columns {r:?}");
                }
                for (z, t) in whole.tets.iter().enumerate().step_by(7) {
                    let c = l.cell_of_zone(z);
                    assert_eq!(l.first_zone(c), z / 6 * 6);
                    for &g in t {
                        let p = l.node(g);
                        assert!((0..3).all(|a| p[a] == c[a] || p[a] == c[a] + 1), "zone {z} of cell {c:?}: {p:?}");
                    }
                }
                // The columns around a run of gridpoints hold every zone around each of them.
                let g = l.node_count() as u32;
                for (first, last) in [(0, 0), (g / 2, g / 2 + 40), (g / 3, 2 * g / 3), (g - 1, g - 1)] {
                    let r = l.columns_around_gridpoints(first, last);
                    let held = r.start * per..r.end * per;
                    for (z, t) in whole.tets.iter().enumerate() {
                        if t.iter().any(|&x| x >= first && x <= last) {
                            assert!(held.contains(&z), "{n:?} tiled {tiled}: zone {z} around {first}..={last}");
                        }
                    }
                }
            }
        }
        assert!(tiled_seen >= 1, "a block of more than one tile each way");
        // Every run of gridpoints of small lattices, in both numberings.
        for hi in [[1.0, 1.0, 0.5], [1.5, 1.0, 1.0], [0.5, 1.5, 1.0]] {
            let poly = Polyhedron::cuboid(Vec3::zeros(), Vec3::new(hi[0], hi[1], hi[2]));
            for tiled in [false, true] {
                let l = Lattice::with(&poly, 0.5, tiled).expect("a box");
                let whole = mesh::structured_hex_with(
                    &poly,
                    0.5,
                    if tiled { |_, _| true } else { |_, _| false },
                    mesh::Make::Whole,
                )
                .expect("a box");
                let (g, per) = (l.node_count() as u32, 6 * l.n[2]);
                for first in 0..g {
                    for last in first..g {
                        let r = l.columns_around_gridpoints(first, last);
                        let held = r.start * per..r.end * per;
                        for (z, t) in whole.tets.iter().enumerate() {
                            if t.iter().any(|&x| x >= first && x <= last) {
                                assert!(held.contains(&z), "{:?} tiled {tiled}: zone {z} around {first}..={last}", l.n);
                            }
                        }
                    }
                }
            }
        }
    }

    /// Tiles of unequal sides (the last of a row or column short) keep `position` and `column` inverse
    /// and in the zoning's own column order (`mesh::columns`).
    #[test]
    fn column_places_follow_the_tiles() {
        let poly = Polyhedron::cuboid(Vec3::zeros(), Vec3::new(30.0, 17.0, 2.0));
        let l = Lattice::with(&poly, 1.0, true).expect("a box");
        let n = l.n;
        assert!(n[0] > mesh::TILE && n[1] > mesh::TILE && (n[0] % mesh::TILE) * (n[1] % mesh::TILE) > 0, "{n:?}");
        let order: Vec<(usize, usize)> = mesh::columns(n[0], n[1], mesh::TILE).collect();
        assert_eq!(order.len(), l.column_count());
        for (p, &(i, j)) in order.iter().enumerate() {
            assert_eq!(l.position([i, j]), p);
            assert_eq!(l.column(p), [i, j]);
        }
    }
}
