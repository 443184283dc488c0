//! Convex polyhedral blocks: construction (box, N-gon prism), cutting by planes, 3D Voronoi cells by
//! half-space clipping, and the measures (volume, centroid, face areas) the rest of the model needs.
//!
//! Our own half-space clipping is used rather than a Voronoi crate: the same clip cuts blocks by joint
//! planes and builds Voronoi cells, so there is one geometry kernel, and each face remembers the plane that
//! made it (`plane_id`), which is how coincident faces of neighbouring blocks are paired into contacts
//! without a geometric broad phase. Lengths in m; face normals point out of the block; faces are counter-
//! clockwise seen from outside.

use nalgebra::Vector3;

/// The one vector type of the physics.
pub type Vec3 = Vector3<f64>;

/// Plane id of faces that lie on the outer boundary of the domain.
pub const BOUNDARY_PLANE: u32 = u32::MAX;
/// Ids from here up are boundary faces (never contacts); those below [`BOUNDARY_PLANE`] name a surface
/// of a generated domain (the annulus's walls), so that groups can select the faces that made it.
pub const NAMED_BOUNDARY: u32 = u32::MAX - 16;

/// Whether a face of this plane id is on the model's boundary (never in contact).
pub fn is_boundary(plane_id: u32) -> bool {
    plane_id >= NAMED_BOUNDARY
}

/// A plane `normal·x = offset`, `normal` of unit length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// Unit normal.
    pub normal: Vec3,
    /// Offset (m).
    pub offset: f64,
}

impl Plane {
    /// The plane through `point` with normal `normal` (normalised here; must be non-zero).
    pub fn through(point: Vec3, normal: Vec3) -> Self {
        let n = normal.normalize();
        Self { normal: n, offset: n.dot(&point) }
    }

    /// Signed distance of `p` (positive on the side the normal points to).
    pub fn distance(&self, p: &Vec3) -> f64 {
        self.normal.dot(p) - self.offset
    }
}

/// Unit normal from dip and dip direction in degrees (x east, y north, z up).
pub fn normal_from_dip(dip_deg: f64, dip_direction_deg: f64) -> Vec3 {
    let (d, a) = (dip_deg.to_radians(), dip_direction_deg.to_radians());
    Vec3::new(d.sin() * a.sin(), d.sin() * a.cos(), d.cos())
}

/// One planar convex face of a polyhedron.
#[derive(Clone, Debug, PartialEq)]
pub struct Face {
    /// Vertex indices, counter-clockwise seen from outside.
    pub verts: Vec<usize>,
    /// Outward unit normal.
    pub normal: Vec3,
    /// Id of the plane that made this face (a cut or a Voronoi bisector), or [`BOUNDARY_PLANE`].
    pub plane_id: u32,
}

/// A convex polyhedron.
#[derive(Clone, Debug, PartialEq)]
pub struct Polyhedron {
    /// Vertex positions (m).
    pub verts: Vec<Vec3>,
    /// Faces.
    pub faces: Vec<Face>,
}

impl Polyhedron {
    /// Axis-aligned box from `lo` to `hi`; all faces on the boundary plane.
    pub fn cuboid(lo: Vec3, hi: Vec3) -> Self {
        let v = |x: f64, y: f64, z: f64| Vec3::new(x, y, z);
        let verts = vec![
            v(lo.x, lo.y, lo.z),
            v(hi.x, lo.y, lo.z),
            v(hi.x, hi.y, lo.z),
            v(lo.x, hi.y, lo.z),
            v(lo.x, lo.y, hi.z),
            v(hi.x, lo.y, hi.z),
            v(hi.x, hi.y, hi.z),
            v(lo.x, hi.y, hi.z),
        ];
        let quads: [([usize; 4], Vec3); 6] = [
            ([0, 3, 2, 1], -Vec3::z()),
            ([4, 5, 6, 7], Vec3::z()),
            ([0, 1, 5, 4], -Vec3::y()),
            ([2, 3, 7, 6], Vec3::y()),
            ([1, 2, 6, 5], Vec3::x()),
            ([0, 4, 7, 3], -Vec3::x()),
        ];
        let faces =
            quads.iter().map(|(q, n)| Face { verts: q.to_vec(), normal: *n, plane_id: BOUNDARY_PLANE }).collect();
        Self { verts, faces }
    }

    /// Right prism with a regular `sides`-gon section of circumradius `radius` around the vertical axis
    /// through `center` (the bottom centre), height `height`: a cylinder approximation.
    pub fn prism(center: Vec3, radius: f64, height: f64, sides: usize) -> Self {
        let mut verts = Vec::with_capacity(2 * sides);
        for k in 0..2 {
            for i in 0..sides {
                let a = 2.0 * std::f64::consts::PI * i as f64 / sides as f64;
                verts.push(center + Vec3::new(radius * a.cos(), radius * a.sin(), k as f64 * height));
            }
        }
        let mut faces = vec![
            Face { verts: (0..sides).rev().collect(), normal: -Vec3::z(), plane_id: BOUNDARY_PLANE },
            Face { verts: (sides..2 * sides).collect(), normal: Vec3::z(), plane_id: BOUNDARY_PLANE },
        ];
        for i in 0..sides {
            let j = (i + 1) % sides;
            let a = 2.0 * std::f64::consts::PI * (i as f64 + 0.5) / sides as f64;
            faces.push(Face {
                verts: vec![i, j, sides + j, sides + i],
                normal: Vec3::new(a.cos(), a.sin(), 0.0),
                plane_id: BOUNDARY_PLANE,
            });
        }
        Self { verts, faces }
    }

    /// A length scale of the polyhedron: the largest vertex distance from the centroid.
    pub fn radius(&self) -> f64 {
        let c = self.centroid();
        self.verts.iter().map(|v| (v - c).norm()).fold(0.0, f64::max)
    }

    /// Axis-aligned bounding box `(lo, hi)`.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        for v in &self.verts {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
        (lo, hi)
    }

    /// Area (m²) and centroid of face `f`.
    pub fn face_area_centroid(&self, f: usize) -> (f64, Vec3) {
        polygon_area_centroid(
            &self.faces[f].verts.iter().map(|&i| self.verts[i]).collect::<Vec<_>>(),
            &self.faces[f].normal,
        )
    }

    /// Volume (m³).
    pub fn volume(&self) -> f64 {
        self.volume_centroid().0
    }

    /// Centroid of the solid.
    pub fn centroid(&self) -> Vec3 {
        self.volume_centroid().1
    }

    /// Volume and centroid, by tetrahedra from an interior reference point to the fanned faces.
    pub fn volume_centroid(&self) -> (f64, Vec3) {
        let r = self.verts.iter().sum::<Vec3>() / self.verts.len() as f64;
        let mut vol = 0.0;
        let mut c = Vec3::zeros();
        for f in &self.faces {
            let p0 = self.verts[f.verts[0]];
            for w in f.verts[1..].windows(2) {
                let (p1, p2) = (self.verts[w[0]], self.verts[w[1]]);
                let v = (p0 - r).dot(&(p1 - r).cross(&(p2 - r))) / 6.0;
                vol += v;
                c += v * (r + p0 + p1 + p2) / 4.0;
            }
        }
        (vol, if vol > 0.0 { c / vol } else { r })
    }

    /// Inertia tensor about the centroid for density `rho` (kg·m²), by tetrahedra.
    pub fn inertia(&self, rho: f64) -> nalgebra::Matrix3<f64> {
        let c = self.centroid();
        let mut cov = nalgebra::Matrix3::zeros();
        for f in &self.faces {
            let p0 = self.verts[f.verts[0]] - c;
            for w in f.verts[1..].windows(2) {
                let (p1, p2) = (self.verts[w[0]] - c, self.verts[w[1]] - c);
                let det = p0.dot(&p1.cross(&p2));
                // Covariance of a tetrahedron with one vertex at the origin (canonical formula).
                let s = p0 + p1 + p2;
                let mut m = s * s.transpose();
                m += p0 * p0.transpose() + p1 * p1.transpose() + p2 * p2.transpose();
                cov += m * (det / 120.0);
            }
        }
        let cov = cov * rho;
        nalgebra::Matrix3::identity() * cov.trace() - cov
    }

    /// The part of this polyhedron on the negative side of `plane` (`distance ≤ 0`), with the new cap face
    /// tagged `plane_id`. `None` if nothing of volume is left. `eps` is the length below which a vertex
    /// counts as lying on the plane.
    pub fn clip(&self, plane: &Plane, plane_id: u32, eps: f64) -> Option<Polyhedron> {
        let dist: Vec<f64> = self.verts.iter().map(|v| plane.distance(v)).collect();
        if dist.iter().all(|&d| d <= eps) {
            return Some(self.clone());
        }
        if dist.iter().all(|&d| d >= -eps) {
            return None;
        }
        let mut verts: Vec<Vec3> = Vec::new();
        let mut map = vec![usize::MAX; self.verts.len()];
        let mut on_cap: Vec<usize> = Vec::new();
        for (i, &d) in dist.iter().enumerate() {
            if d <= eps {
                map[i] = verts.len();
                if d >= -eps {
                    on_cap.push(verts.len());
                }
                verts.push(self.verts[i]);
            }
        }
        let mut edge_points: std::collections::HashMap<(usize, usize), usize> = std::collections::HashMap::new();
        let mut faces = Vec::with_capacity(self.faces.len() + 1);
        for f in &self.faces {
            let n = f.verts.len();
            let mut out: Vec<usize> = Vec::with_capacity(n + 2);
            for k in 0..n {
                let (a, b) = (f.verts[k], f.verts[(k + 1) % n]);
                if dist[a] <= eps {
                    out.push(map[a]);
                }
                let crosses = (dist[a] < -eps && dist[b] > eps) || (dist[a] > eps && dist[b] < -eps);
                if crosses {
                    let key = (a.min(b), a.max(b));
                    let idx = *edge_points.entry(key).or_insert_with(|| {
                        let (p, q) = (key.0, key.1);
                        let t = dist[p] / (dist[p] - dist[q]);
                        verts.push(self.verts[p] + (self.verts[q] - self.verts[p]) * t);
                        on_cap.push(verts.len() - 1);
                        verts.len() - 1
                    });
                    out.push(idx);
                }
            }
            out.dedup();
            if out.len() > 1 && out[0] == out[out.len() - 1] {
                out.pop();
            }
            if out.len() >= 3 {
                let all_on = out.iter().all(|i| on_cap.contains(i));
                if all_on && f.normal.dot(&plane.normal) > 0.0 {
                    // An existing face lies in the cutting plane: it is the cap already.
                    continue;
                }
                faces.push(Face { verts: out, normal: f.normal, plane_id: f.plane_id });
            }
        }
        on_cap.sort_unstable();
        on_cap.dedup();
        if on_cap.len() >= 3 {
            let c = on_cap.iter().map(|&i| verts[i]).sum::<Vec3>() / on_cap.len() as f64;
            let (e1, e2) = plane_basis(&plane.normal);
            let mut ang: Vec<(f64, usize)> = on_cap
                .iter()
                .map(|&i| {
                    let d = verts[i] - c;
                    (d.dot(&e2).atan2(d.dot(&e1)), i)
                })
                .collect();
            ang.sort_by(|a, b| a.0.total_cmp(&b.0));
            let cap: Vec<usize> = ang.into_iter().map(|(_, i)| i).collect();
            let (area, _) = polygon_area_centroid(&cap.iter().map(|&i| verts[i]).collect::<Vec<_>>(), &plane.normal);
            if area > eps * eps {
                faces.push(Face { verts: cap, normal: plane.normal, plane_id });
            }
        }
        let poly = Polyhedron { verts, faces }.compact();
        if poly.faces.len() < 4 || poly.volume() <= eps * eps * eps {
            None
        } else {
            Some(poly)
        }
    }

    /// Splits by `plane` into the negative and the positive part (either may be `None`).
    pub fn split(&self, plane: &Plane, plane_id: u32, eps: f64) -> (Option<Polyhedron>, Option<Polyhedron>) {
        let neg = self.clip(plane, plane_id, eps);
        let flipped = Plane { normal: -plane.normal, offset: -plane.offset };
        let pos = self.clip(&flipped, plane_id, eps);
        (neg, pos)
    }

    /// Drops unused vertices and renumbers.
    fn compact(self) -> Polyhedron {
        let mut used = vec![usize::MAX; self.verts.len()];
        let mut verts = Vec::new();
        let mut faces = self.faces;
        for f in &mut faces {
            for v in &mut f.verts {
                if used[*v] == usize::MAX {
                    used[*v] = verts.len();
                    verts.push(self.verts[*v]);
                }
                *v = used[*v];
            }
        }
        Polyhedron { verts, faces }
    }
}

/// Two unit vectors spanning the plane normal to `n`, with `e1 × e2 = n`.
pub fn plane_basis(n: &Vec3) -> (Vec3, Vec3) {
    let a = if n.x.abs() < 0.6 {
        Vec3::x()
    } else if n.y.abs() < 0.6 {
        Vec3::y()
    } else {
        Vec3::z()
    };
    let e1 = (a - n * n.dot(&a)).normalize();
    let e2 = n.cross(&e1);
    (e1, e2)
}

/// Area and centroid of a planar polygon with normal `n` (vertices in order).
pub fn polygon_area_centroid(p: &[Vec3], n: &Vec3) -> (f64, Vec3) {
    let mut area = 0.0;
    let mut c = Vec3::zeros();
    for w in p[1..].windows(2) {
        let a = 0.5 * (w[0] - p[0]).cross(&(w[1] - p[0])).dot(n);
        area += a;
        c += a * (p[0] + w[0] + w[1]) / 3.0;
    }
    let centroid = if area.abs() > 0.0 { c / area } else { p.iter().sum::<Vec3>() / p.len() as f64 };
    (area, centroid)
}

/// Area of the intersection of two coplanar convex polygons (both given counter-clockwise about `n`).
pub fn overlap_area(a: &[Vec3], b: &[Vec3], n: &Vec3) -> f64 {
    let mut poly: Vec<Vec3> = a.to_vec();
    let m = b.len();
    for k in 0..m {
        if poly.len() < 3 {
            return 0.0;
        }
        let (p, q) = (b[k], b[(k + 1) % m]);
        // Inside: to the left of the edge p→q about n.
        let inward = n.cross(&(q - p));
        let side = |x: &Vec3| inward.dot(&(x - p));
        let mut out = Vec::with_capacity(poly.len() + 1);
        for i in 0..poly.len() {
            let (s, e) = (poly[i], poly[(i + 1) % poly.len()]);
            let (ds, de) = (side(&s), side(&e));
            if ds >= 0.0 {
                out.push(s);
            }
            if (ds >= 0.0) != (de >= 0.0) {
                out.push(s + (e - s) * (ds / (ds - de)));
            }
        }
        poly = out;
    }
    if poly.len() < 3 {
        0.0
    } else {
        polygon_area_centroid(&poly, n).0
    }
}

/// Deterministic SplitMix64 generator for seed points (no external RNG so that a scenario's `rng_seed`
/// gives the same blocks on every platform and crate version).
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// Next uniform number in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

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

/// Unit normal `(x1 − x0) × (x2 − x0)` of the triangle `t` (indices into `x`), or zero if degenerate.
pub fn triangle_normal(x: &[Vec3], t: [u32; 3]) -> Vec3 {
    let (a, b, c) = (x[t[0] as usize], x[t[1] as usize], x[t[2] as usize]);
    let m = (b - a).cross(&(c - a));
    let len = m.norm();
    if len > 0.0 {
        m / len
    } else {
        Vec3::zeros()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cuboid_measures() {
        let b = Polyhedron::cuboid(Vec3::zeros(), Vec3::new(1.0, 2.0, 3.0));
        assert!((b.volume() - 6.0).abs() < 1e-12);
        assert!((b.centroid() - Vec3::new(0.5, 1.0, 1.5)).norm() < 1e-12);
        let total: f64 = (0..6).map(|f| b.face_area_centroid(f).0).sum();
        assert!((total - 22.0).abs() < 1e-12);
    }

    #[test]
    fn split_conserves_volume_and_tags_cap() {
        let b = Polyhedron::cuboid(Vec3::zeros(), Vec3::repeat(1.0));
        let pl = Plane::through(Vec3::new(0.3, 0.5, 0.5), Vec3::new(1.0, 0.4, 0.2));
        let (a, c) = b.split(&pl, 7, 1e-9);
        let (a, c) = (a.unwrap(), c.unwrap());
        assert!((a.volume() + c.volume() - 1.0).abs() < 1e-12);
        assert_eq!(a.faces.iter().filter(|f| f.plane_id == 7).count(), 1);
        assert_eq!(c.faces.iter().filter(|f| f.plane_id == 7).count(), 1);
        let fa = a.faces.iter().position(|f| f.plane_id == 7).unwrap();
        let fc = c.faces.iter().position(|f| f.plane_id == 7).unwrap();
        assert!((a.face_area_centroid(fa).0 - c.face_area_centroid(fc).0).abs() < 1e-12);
    }

    #[test]
    fn plane_outside_leaves_nothing() {
        let b = Polyhedron::cuboid(Vec3::zeros(), Vec3::repeat(1.0));
        let pl = Plane::through(Vec3::new(0.0, 0.0, 1.0), Vec3::z());
        let (a, c) = b.split(&pl, 1, 1e-9);
        assert!(a.is_some() && c.is_none());
    }

    #[test]
    fn prism_volume_approaches_cylinder() {
        let p = Polyhedron::prism(Vec3::zeros(), 1.0, 2.0, 64);
        let exact = 0.5 * 64.0 * (2.0 * std::f64::consts::PI / 64.0).sin() * 2.0;
        assert!((p.volume() - exact).abs() < 1e-12);
    }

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

    #[test]
    fn overlap_of_shifted_squares() {
        let sq = |x0: f64| {
            vec![
                Vec3::new(x0, 0.0, 0.0),
                Vec3::new(x0 + 1.0, 0.0, 0.0),
                Vec3::new(x0 + 1.0, 1.0, 0.0),
                Vec3::new(x0, 1.0, 0.0),
            ]
        };
        assert!((overlap_area(&sq(0.0), &sq(0.25), &Vec3::z()) - 0.75).abs() < 1e-12);
    }

    #[test]
    fn inertia_of_cube() {
        let b = Polyhedron::cuboid(Vec3::zeros(), Vec3::repeat(1.0));
        let i = b.inertia(6.0);
        assert!((i[(0, 0)] - 1.0).abs() < 1e-12 && i[(0, 1)].abs() < 1e-12);
    }
}
