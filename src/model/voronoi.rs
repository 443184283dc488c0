//! 3D Voronoi cells of seed points inside a convex domain, by half-space clipping with the polyhedron
//! kernel of `geometry` (so each face keeps the plane id of the bisector that made it, which pairs the
//! faces of neighbouring cells into contacts without a broad phase). Lengths in m.

use super::geometry::{is_boundary, Plane, Polyhedron, Vec3};

/// Voronoi cells of `seeds` inside the convex `domain`, by clipping the domain with the bisector planes of
/// the nearest seeds, in order of distance (then index), until no farther seed can cut the cell
/// (distance > twice the cell's radius). The bisector of seeds i < j gets the plane id `pair_id(i, j)`
/// supplied by the caller.
///
/// The seeds are binned on a uniform grid of about one seed per cell, and each cell meets its
/// neighbours shell by shell: all seeds within the shell's radius, sorted, then the next shell — the
/// same sequence of bisectors as sorting every seed by distance, at a cost that grows with the seeds
/// near a cell instead of all of them (a k-d tree would serve as well; the grid needs no crate and
/// suits the near-uniform seeds of a specimen).
pub fn voronoi_cells(
    domain: &Polyhedron,
    seeds: &[Vec3],
    eps: f64,
    mut pair_id: impl FnMut(usize, usize) -> u32,
) -> Vec<Option<Polyhedron>> {
    use rayon::prelude::*;
    debug_assert!(domain.faces.iter().all(|f| is_boundary(f.plane_id)), "a Voronoi domain has boundary faces only");
    let grid = SeedGrid::new(seeds);
    // Cells in parallel, each face's plane id the index of its bisector in the cell's list of bisectors
    // tried; then the ids are handed out serially in that order, cell after cell, which is the order of
    // the one-thread loop: the same ids, so the same model, on any core count.
    let made: Vec<CellAndBisectors> =
        (0..seeds.len()).into_par_iter().map(|i| voronoi_cell(domain, seeds, &grid, i, eps)).collect();
    made.into_iter()
        .map(|(cell, tried)| {
            let ids: Vec<u32> = tried.iter().map(|&(i, j)| pair_id(i, j)).collect();
            cell.map(|mut c| {
                for f in &mut c.faces {
                    if !is_boundary(f.plane_id) {
                        f.plane_id = ids[f.plane_id as usize];
                    }
                }
                c
            })
        })
        .collect()
}

/// A Voronoi cell (if not empty) with the seed pairs `(min, max)` of the bisectors tried in making it.
type CellAndBisectors = (Option<Polyhedron>, Vec<(usize, usize)>);

/// The Voronoi cell of seed `i` (see [`voronoi_cells`]), its faces' plane ids indices into the bisectors
/// tried, which are returned with it as seed pairs `(min, max)`.
fn voronoi_cell(domain: &Polyhedron, seeds: &[Vec3], grid: &SeedGrid, i: usize, eps: f64) -> CellAndBisectors {
    let p = &seeds[i];
    let mut tried = Vec::new();
    let mut shell: Vec<(f64, usize)> = Vec::new();
    let mut cell = Some(domain.clone());
    let mut inner = -1.0f64;
    'shells: for k in 0.. {
        let outer = grid.h * k as f64;
        shell.clear();
        grid.within(p, k, |j| {
            let d2 = (seeds[j] - p).norm_squared();
            let d = d2.sqrt();
            if j != i && d > inner && d <= outer {
                shell.push((d2, j));
            }
        });
        shell.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for &(d2, j) in shell.iter() {
            let Some(c) = cell.as_ref() else { break 'shells };
            let reach = c.verts.iter().map(|v| (v - p).norm()).fold(0.0, f64::max);
            if d2.sqrt() > 2.0 * reach + eps {
                break 'shells;
            }
            let q = seeds[j];
            let plane = Plane::through((p + q) * 0.5, q - p);
            let id = tried.len() as u32;
            tried.push((i.min(j), i.max(j)));
            cell = c.clip(&plane, id, eps);
        }
        let Some(c) = cell.as_ref() else { break };
        let reach = c.verts.iter().map(|v| (v - p).norm()).fold(0.0, f64::max);
        // Every seed beyond this shell is farther than `outer`: none can cut once outer passes the
        // reach (the full sort would stop at the next seed), or once the shell holds the whole grid.
        if outer > 2.0 * reach + eps || k > grid.span {
            break;
        }
        inner = outer;
    }
    (cell, tried)
}

/// Seeds binned on a uniform grid.
struct SeedGrid {
    lo: Vec3,
    h: f64,
    dims: [usize; 3],
    /// Largest shell index that still meets a cell of the grid.
    span: usize,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl SeedGrid {
    fn new(seeds: &[Vec3]) -> Self {
        let lo = seeds.iter().fold(Vec3::repeat(f64::INFINITY), |a, s| a.inf(s));
        let hi = seeds.iter().fold(Vec3::repeat(f64::NEG_INFINITY), |a, s| a.sup(s));
        let ext = if seeds.is_empty() { Vec3::repeat(1.0) } else { hi - lo };
        let vol = ext.iter().map(|e| e.max(1e-12 * ext.max().max(1e-300))).product::<f64>();
        let h = (vol / seeds.len().max(1) as f64).cbrt().max(1e-300);
        let dims = [0, 1, 2].map(|k| ((ext[k] / h) as usize + 1).min(1 << 10));
        let h = (0..3).map(|k| ext[k] / dims[k] as f64).fold(h, f64::max);
        let cell = |p: &Vec3| [0, 1, 2].map(|k| (((p[k] - lo[k]) / h) as usize).min(dims[k] - 1));
        let index = |c: [usize; 3]| (c[0] * dims[1] + c[1]) * dims[2] + c[2];
        let mut start = vec![0u32; dims.iter().product::<usize>() + 1];
        for p in seeds {
            start[index(cell(p)) + 1] += 1;
        }
        for k in 1..start.len() {
            start[k] += start[k - 1];
        }
        let mut fill = start.clone();
        let mut items = vec![0u32; seeds.len()];
        for (j, p) in seeds.iter().enumerate() {
            let c = index(cell(p));
            items[fill[c] as usize] = j as u32;
            fill[c] += 1;
        }
        let span = dims.iter().copied().max().unwrap_or(1);
        Self { lo, h, dims, span, start, items }
    }

    /// Calls `f` with every seed in the cells within `k` cells of `p`'s (every seed within distance
    /// `k·h` of `p` is among them).
    fn within(&self, p: &Vec3, k: usize, mut f: impl FnMut(usize)) {
        let c = [0, 1, 2].map(|a| ((p[a] - self.lo[a]) / self.h).floor() as i64);
        let range = |a: usize| {
            let lo = (c[a] - k as i64).max(0);
            let hi = (c[a] + k as i64).min(self.dims[a] as i64 - 1);
            lo..=hi
        };
        for x in range(0) {
            for y in range(1) {
                for z in range(2) {
                    let at = ((x as usize * self.dims[1] + y as usize) * self.dims[2]) + z as usize;
                    for &j in &self.items[self.start[at] as usize..self.start[at + 1] as usize] {
                        f(j as usize);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::rng::SplitMix64;

    /// The all-pairs search the grid replaces: every seed sorted by distance.
    fn voronoi_all_pairs(domain: &Polyhedron, seeds: &[Vec3], eps: f64) -> Vec<Option<Polyhedron>> {
        let mut cells = Vec::new();
        for (i, p) in seeds.iter().enumerate() {
            let mut order: Vec<(f64, usize)> =
                seeds.iter().enumerate().filter(|(j, _)| *j != i).map(|(j, q)| ((q - p).norm_squared(), j)).collect();
            order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let mut cell = Some(domain.clone());
            for &(d2, j) in order.iter() {
                let Some(c) = cell.as_ref() else { break };
                let reach = c.verts.iter().map(|v| (v - p).norm()).fold(0.0, f64::max);
                if d2.sqrt() > 2.0 * reach + eps {
                    break;
                }
                let id = (i.min(j) * 1000 + i.max(j)) as u32;
                cell = c.clip(&Plane::through((p + seeds[j]) * 0.5, seeds[j] - p), id, eps);
            }
            cells.push(cell);
        }
        cells
    }

    #[test]
    fn the_seed_grid_gives_the_cells_of_the_all_pairs_search() {
        let mut rng = SplitMix64(11);
        for (n, lo, hi) in
            [(200, Vec3::zeros(), Vec3::new(1.0, 1.0, 1.0)), (150, Vec3::zeros(), Vec3::new(4.0, 1.0, 0.3))]
        {
            let b = Polyhedron::cuboid(lo, hi);
            let seeds: Vec<Vec3> = (0..n)
                .map(|_| Vec3::new(rng.next_f64() * hi.x, rng.next_f64() * hi.y, rng.next_f64() * hi.z))
                .collect();
            let fast = voronoi_cells(&b, &seeds, 1e-10, |i, j| (i * 1000 + j) as u32);
            assert_eq!(fast, voronoi_all_pairs(&b, &seeds, 1e-10), "{n} seeds in {hi:?}");
        }
    }

    #[test]
    fn voronoi_fills_domain() {
        let b = Polyhedron::cuboid(Vec3::zeros(), Vec3::repeat(1.0));
        let mut rng = SplitMix64(3);
        let seeds: Vec<Vec3> = (0..30).map(|_| Vec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64())).collect();
        let cells = voronoi_cells(&b, &seeds, 1e-10, |i, j| (i * 1000 + j) as u32);
        let v: f64 = cells.iter().flatten().map(|c| c.volume()).sum();
        assert!((v - 1.0).abs() < 1e-10, "{v}");
    }
}
