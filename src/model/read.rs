//! The model read a block at a time. A block zoned structured holds neither its zones' corners nor
//! most of its gridpoints' positions (`ZoneSet`, `GridpointSet`): they are made again from the block
//! where read ([`Model::block`]), the build's own zoning, so the same bits; a block zoned on its lattice
//! alone ([`Model::lattice`]) by the cell columns that hold the ids asked ([`Lattice`]). Readers of many zones or
//! gridpoints go a block at a time (`each_zone`, `zones_of`, `positions_of`, `lumped_of`, each making a
//! block once for a run of ids in it); [`Model::position`] serves one gridpoint. The lumped masses and
//! heat capacities (kg, J/K) are summed here from the zones (`Model::lumped`), as the build summed them.

use super::geometry::Vec3;
use super::lattice::Lattice;
use super::{mesh, tet_volume, Model};
use std::borrow::Cow;

/// Calls `f(i, ids[i], block, data)` for each `i` in ascending order of `ids[i]` (`i` in any order when
/// `ids` is not sorted), with `data = fetch(block, first, last)` made once for each run of ids in one
/// block (`block_of` of an id; `first` and `last` the run's smallest and largest id): the zones or the
/// lumped masses of a block, or of the slab of it that holds those ids, which are made when read.
fn by_block<T>(
    ids: &[u32],
    block_of: impl Fn(usize) -> u32,
    fetch: impl Fn(usize, usize, usize) -> T,
    mut f: impl FnMut(usize, usize, usize, &T),
) {
    let sorted: Option<Vec<u32>> = (!ids.is_sorted()).then(|| {
        let mut order: Vec<u32> = (0..ids.len() as u32).collect();
        order.sort_unstable_by_key(|&i| ids[i as usize]);
        order
    });
    let at = |k: usize| sorted.as_ref().map_or(k, |o| o[k] as usize);
    let mut held: Option<(usize, T)> = None;
    for k in 0..ids.len() {
        let (i, id) = (at(k), ids[at(k)] as usize);
        let b = block_of(id) as usize;
        if held.as_ref().is_none_or(|h| h.0 != b) {
            let mut last = k;
            while last + 1 < ids.len() && block_of(ids[at(last + 1)] as usize) as usize == b {
                last += 1;
            }
            held = Some((b, fetch(b, id, ids[at(last)] as usize)));
        }
        if let Some((_, data)) = &held {
            f(i, id, b, data);
        }
    }
}

/// The positions of the last block [`Model::position`] made again, with its index: a history column
/// of the largest unbalanced force's position (`unbalanced_at`) asks about a gridpoint at every row, and
/// mostly in the same block. A clone starts empty.
#[derive(Debug, Default)]
pub(crate) struct LastMade(std::sync::Mutex<Option<(usize, std::sync::Arc<[Vec3]>)>>);

impl Clone for LastMade {
    fn clone(&self) -> Self {
        Self::default()
    }
}

/// One block's gridpoints and zones as read ([`Model::block`]).
#[derive(Default)]
pub struct BlockView<'a> {
    /// The first gridpoint held (the block's, or a slab's: [`Model::block`] holds the whole block).
    pub g0: u32,
    /// The first zone held, likewise: `zones[z - z0]` is zone `z`'s corners.
    pub z0: u32,
    /// Reference positions of the gridpoints held (m), in order: `pos[g - g0]` is gridpoint `g`'s.
    pub pos: Cow<'a, [Vec3]>,
    /// Its zones' corners (global ids), in zone order.
    pub zones: Cow<'a, [[u32; 4]]>,
}

impl BlockView<'_> {
    /// The reference positions of the corners `n` (global ids of this block's gridpoints).
    pub fn corners(&self, n: [u32; 4]) -> [Vec3; 4] {
        n.map(|g| self.pos[(g - self.g0) as usize])
    }
}

/// The lumped masses and heat capacities of one block's gridpoints, in their order (block-local).
#[derive(Clone, Debug, Default)]
pub struct Lumped {
    /// Real mass (kg): ρ·V/4 of every zone at each of its corners, summed in zone order; 0 for a rigid
    /// block's vertices.
    pub mass: Vec<f64>,
    /// Heat capacity (J/K): ρ_s·C_s·V/4 the same way; 0 for a rigid block's vertices.
    pub capacity: Vec<f64>,
}

impl Model {
    /// The gridpoint the build found nearest to history point `p` of the scenario, if `p` is one.
    pub fn probe(&self, p: [f64; 3]) -> Option<u32> {
        self.probes.iter().find(|e| e.0 == p).map(|e| e.1)
    }
    /// The gridpoint nearest to `p` in the reference configuration (the lowest id among equals), every
    /// position searched in id order (a block at a time once not all are held).
    pub fn nearest(&self, p: [f64; 3]) -> u32 {
        self.nearest_each(&[p])[0]
    }
    /// [`Model::nearest`] of each of `points`, every block read once for all of them.
    pub fn nearest_each(&self, points: &[[f64; 3]]) -> Vec<u32> {
        let points: Vec<Vec3> = points.iter().map(|p| Vec3::new(p[0], p[1], p[2])).collect();
        let mut best = vec![(f64::INFINITY, 0u32); points.len()];
        let mut search = |g0: usize, pos: &[Vec3]| {
            for (p, best) in points.iter().zip(best.iter_mut()) {
                for (k, x) in pos.iter().enumerate() {
                    let d = (x - p).norm_squared();
                    if d < best.0 {
                        *best = (d, (g0 + k) as u32);
                    }
                }
            }
        };
        if self.gridpoints.ids.is_none() {
            search(0, &self.gridpoints.pos);
        } else if !points.is_empty() {
            for b in 0..self.blocks.poly.len() {
                search(self.blocks.gp_start[b] as usize, &self.block_positions(b));
            }
        }
        best.into_iter().map(|b| b.1).collect()
    }
    /// The reference position of gridpoint `g` (m): held ([`super::GridpointSet`]), or made again with its
    /// block — for a gridpoint asked about once (the largest unbalanced force's); a reader of many goes a
    /// block at a time ([`Model::block_positions`]).
    pub fn position(&self, g: u32) -> Vec3 {
        self.gridpoints.held(g).unwrap_or_else(|| {
            let b = self.gp_block(g as usize) as usize;
            let k = (g - self.blocks.gp_start[b]) as usize;
            if let Some(l) = self.lattice(b) {
                return l.point(l.node(k as u32));
            }
            let mut last = self.last_made.0.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            if let Some((_, pos)) = last.as_ref().filter(|l| l.0 == b) {
                return pos[k];
            }
            let pos: std::sync::Arc<[Vec3]> = self.block_positions(b).into_owned().into();
            let p = pos[k];
            *last = Some((b, pos));
            p
        })
    }
    /// Every gridpoint's reference position, in id order, made whole (the blocks' made again): for tests
    /// and tools that compare a model's whole geometry; a run never holds it.
    pub fn positions(&self) -> Vec<Vec3> {
        (0..self.blocks.poly.len()).flat_map(|b| self.block_positions(b).into_owned()).collect()
    }
    /// Calls `f(i, x)` for gridpoint `ids[i]` of each `i` (`x` its reference position), in ascending
    /// id order, each block read once.
    pub fn positions_of(&self, ids: &[u32], mut f: impl FnMut(usize, Vec3)) {
        by_block(
            ids,
            |g| self.gp_block(g),
            |b, _, _| self.block_positions(b),
            |i, g, b, pos| {
                f(i, pos[g - self.blocks.gp_start[b] as usize]);
            },
        );
    }
    /// Block `b`'s positions and zones made again from the block, when its zoning is structured
    /// (`mesh::structured_again`: the build's structured zoning less its face triangles and checks, so
    /// the same nodes and corners), the corners in global ids; `None` when the block holds them.
    fn made_again(&self, b: usize) -> Option<(Vec<Vec3>, Vec<[u32; 4]>)> {
        let target = self.zones.remade_at(b)?;
        let g0 = self.blocks.gp_start[b];
        let (pos, mut tets) = mesh::structured_again(&self.blocks.poly[b], target).unwrap_or_default();
        assert_eq!(
            (tets.len() as u32, pos.len() as u32),
            (self.blocks.zone_start[b + 1] - self.blocks.zone_start[b], self.blocks.gp_start[b + 1] - g0),
            "block {b} made again"
        );
        tets.iter_mut().for_each(|t| *t = t.map(|n| n + g0));
        Some((pos, tets))
    }
    /// Block `b`'s lattice ([`Lattice`]) when the block is zoned on it alone: structured, with no cell
    /// zoned around a centre node (its counts are the lattice's), so that its zones' cells and its
    /// gridpoints' lattice points follow from their ids, in either of the zoning's numberings.
    pub fn lattice(&self, b: usize) -> Option<Lattice> {
        let l = Lattice::of(&self.blocks.poly[b], self.zones.remade_at(b)?)?;
        let zones = (self.blocks.zone_start[b + 1] - self.blocks.zone_start[b]) as usize;
        let gps = (self.blocks.gp_start[b + 1] - self.blocks.gp_start[b]) as usize;
        (zones == l.zone_count() && gps == l.node_count()).then_some(l)
    }
    /// The held positions of block `b`'s gridpoints (every one of a block not made again).
    fn held_positions(&self, b: usize) -> &[Vec3] {
        self.gridpoints.held_range(self.blocks.gp_start[b] as usize..self.blocks.gp_start[b + 1] as usize)
    }
    /// The held zones of block `b` (one not made again).
    /// Panics when they were released (a bug: `Model::release_zones`).
    fn held_zones(&self, b: usize) -> &[[u32; 4]] {
        let z = &self.zones;
        if z.held_start.len() < b + 2 {
            return &[];
        }
        assert!(!z.released, "the model's zones were released (Model::release_zones) and read again");
        &z.held[z.held_start[b] as usize..z.held_start[b + 1] as usize]
    }
    /// The zones of block `b` (their global corners, in zone order): made again ([`Model::block`]) or
    /// held. Readers go a block at a time.
    pub fn block_zones(&self, b: usize) -> Cow<'_, [[u32; 4]]> {
        self.made_again(b).map_or_else(|| self.held_zones(b).into(), |m| m.1.into())
    }
    /// Block `b`'s gridpoints' reference positions and its zones, made once: made again from the block
    /// when its zoning is structured, else held.
    pub fn block(&self, b: usize) -> BlockView<'_> {
        let (g0, z0) = (self.blocks.gp_start[b], self.blocks.zone_start[b]);
        match self.made_again(b) {
            Some((pos, zones)) => BlockView { g0, z0, pos: pos.into(), zones: zones.into() },
            None => BlockView { g0, z0, pos: self.held_positions(b).into(), zones: self.held_zones(b).into() },
        }
    }
    /// The cell columns `columns` of block `b` when it is zoned on its lattice alone: their zones and
    /// the gridpoints from the lowest to the highest of their corners ([`Lattice::slab`]: the zoning's
    /// own cells and positions); else the whole block
    /// ([`Model::block`]).
    fn slab(&self, b: usize, columns: impl FnOnce(&Lattice) -> std::ops::Range<usize>) -> BlockView<'_> {
        let slab = self.lattice(b).and_then(|l| {
            let all = l.column_count();
            let cols = columns(&l);
            let cols = cols.start.min(all)..cols.end.min(all);
            let (lo, zones, pos) = l.slab(cols.clone())?;
            let g0 = self.blocks.gp_start[b];
            let zones = zones.into_iter().map(|t| t.map(|g| g + g0)).collect::<Vec<_>>();
            let z0 = self.blocks.zone_start[b] + (6 * l.n[2] * cols.start) as u32;
            Some(BlockView { g0: g0 + lo, z0, pos: pos.into(), zones: zones.into() })
        });
        slab.unwrap_or_else(|| self.block(b))
    }
    /// The part of block `b` that holds its zones `first..=last` ([`Model::slab`]).
    fn slab_of_zones(&self, b: usize, first: usize, last: usize) -> BlockView<'_> {
        let z0 = self.blocks.zone_start[b] as usize;
        self.slab(b, |l| l.columns_of_zones(first - z0, last - z0))
    }
    /// The part of block `b` that holds every zone around its gridpoints `first..=last` and their
    /// positions ([`Model::slab`]): the lumped masses of those gridpoints summed over it are the block's.
    pub(crate) fn slab_of_gridpoints(&self, b: usize, first: usize, last: usize) -> BlockView<'_> {
        let g0 = self.blocks.gp_start[b] as usize;
        self.slab(b, |l| l.columns_around_gridpoints((first - g0) as u32, (last - g0) as u32))
    }
    /// The reference positions of block `b`'s gridpoints, in order: made again (the positions of
    /// [`Model::block`]) or held; also after [`Model::release_zones`].
    pub fn block_positions(&self, b: usize) -> Cow<'_, [Vec3]> {
        if let Some(l) = self.lattice(b) {
            // A block zoned on its lattice alone: its nodes, without its zones.
            return l.points(0..l.node_count() as u32).into();
        }
        self.made_again(b).map_or_else(|| self.held_positions(b).into(), |m| m.0.into())
    }
    /// Calls `f(z, corners, x)` for every zone in ascending order (`x` its corners' reference
    /// positions), a block at a time.
    pub fn each_zone(&self, mut f: impl FnMut(usize, [u32; 4], [Vec3; 4])) {
        for b in 0..self.blocks.poly.len() {
            let z0 = self.blocks.zone_start[b] as usize;
            let view = self.block(b);
            for (i, n) in view.zones.iter().enumerate() {
                f(z0 + i, *n, view.corners(*n));
            }
        }
    }
    /// Calls `f(i, corners, x)` for zone `ids[i]` of each `i` (`x` its corners' reference positions),
    /// in ascending zone order (`i` in any order when `ids` is not sorted), so that each block is
    /// fetched once.
    pub fn zones_of(&self, ids: &[u32], mut f: impl FnMut(usize, [u32; 4], [Vec3; 4])) {
        by_block(
            ids,
            |z| self.zone_block(z),
            |b, first, last| self.slab_of_zones(b, first, last),
            |i, z, _, view| {
                let n = view.zones[z - view.z0 as usize];
                f(i, n, view.corners(n));
            },
        );
    }
    /// The lumped masses and heat capacities of block `b`'s gridpoints: a quarter of each zone's mass
    /// (`density`) and heat capacity (`thermal.rho_c`) at each of its corners, summed over the block's
    /// zones in zone order from zero — the sums the build made, so the same bits. Zero for a rigid block.
    pub fn lumped(&self, b: usize) -> Lumped {
        self.lumped_in(&self.block(b))
    }
    /// [`Model::lumped`] of the block `view` holds.
    fn lumped_in(&self, view: &BlockView<'_>) -> Lumped {
        let g0 = view.g0 as usize;
        let n = view.pos.len();
        let mut out = Lumped { mass: vec![0.0; n], capacity: vec![0.0; n] };
        let (rho, rho_c) = (self.density, self.thermal.rho_c);
        for c in view.zones.iter() {
            let vol = tet_volume(view.corners(*c));
            for &g in c {
                out.mass[g as usize - g0] += rho * vol / 4.0;
                out.capacity[g as usize - g0] += rho_c * vol / 4.0;
            }
        }
        out
    }
    /// Calls `f(i, x, mass, capacity)` for gridpoint `ids[i]` of each `i` (its reference position and
    /// [`Model::lumped`]), in ascending id order, each block read and summed once.
    pub fn lumped_of(&self, ids: &[u32], mut f: impl FnMut(usize, Vec3, f64, f64)) {
        by_block(
            ids,
            |g| self.gp_block(g),
            |b, first, last| {
                let view = self.slab_of_gridpoints(b, first, last);
                let l = self.lumped_in(&view);
                (view, l)
            },
            |i, g, _, (view, l)| {
                let k = g - view.g0 as usize;
                f(i, view.pos[k], l.mass[k], l.capacity[k]);
            },
        );
    }
}
