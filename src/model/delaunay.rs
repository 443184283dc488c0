//! 3D Delaunay tetrahedralization of a point set (Bowyer–Watson with an infinite vertex), the kernel of the
//! quality zoning of non-hexahedral blocks ([`super::mesh`]).
//!
//! Our own rather than a crate: the one pure-Rust candidate (`delaunay`, d-dimensional, with topology
//! validation layers) is built for generality over speed, and TetGen (through `tritet`) is AGPL. What is
//! needed here is small — a few hundred points per block, a million zones in a specimen — and exactness
//! matters more than features: the orientation and in-sphere tests are Shewchuk's adaptive exact
//! predicates (`robust` crate), so cospherical lattice points and coplanar face points need no jitter and
//! the result is the same bits on every machine.
//!
//! The hull is closed by ghost tetrahedra sharing one infinite vertex ([`INF`]), as in CGAL: a ghost is in
//! conflict with a point strictly outside its hull facet, or on the facet's plane and strictly inside the
//! circumcircle — which is the finite neighbour's circumsphere test on that plane. A new point's cavity
//! (every tetrahedron whose circumsphere strictly contains it) is then star-shaped from the point, so every
//! new tetrahedron is positively oriented; points already present are skipped. Orientation: a tetrahedron
//! `[a, b, c, d]` is positive when `(b − a)·((c − a) × (d − a)) > 0`.

use super::geometry::Vec3;
use std::collections::HashMap;

/// The infinite vertex of the ghost tetrahedra.
pub const INF: u32 = u32::MAX;
const NONE: u32 = u32::MAX;

/// Face opposite corner i, ordered so that corner i lies on its positive side.
const FACES: [[usize; 3]; 4] = [[1, 3, 2], [0, 2, 3], [0, 3, 1], [0, 1, 2]];

fn coord(p: &Vec3) -> robust::Coord3D<f64> {
    robust::Coord3D { x: p.x, y: p.y, z: p.z }
}

/// Exact sign of six times the volume of `[a, b, c, d]` (positive: `d` on the side of `(b−a)×(c−a)`).
pub fn orient(a: &Vec3, b: &Vec3, c: &Vec3, d: &Vec3) -> f64 {
    // Shewchuk's orient3d is positive when d lies below the plane of a, b, c seen counter-clockwise.
    -robust::orient3d(coord(a), coord(b), coord(c), coord(d))
}

/// Exact sign of "`e` strictly inside the circumsphere of the positive tetrahedron `[a, b, c, d]`".
pub fn in_sphere(a: &Vec3, b: &Vec3, c: &Vec3, d: &Vec3, e: &Vec3) -> f64 {
    // Shewchuk's insphere is positive inside for his positive (our negative) orientation.
    -robust::insphere(coord(a), coord(b), coord(c), coord(d), coord(e))
}

struct Tri<'a> {
    p: &'a [Vec3],
    tets: Vec<[u32; 4]>,
    nbr: Vec<[u32; 4]>,
    alive: Vec<bool>,
    free: Vec<u32>,
    last: u32,
    // Scratch of one insertion.
    mark: Vec<u32>,
    stamp: u32,
    cavity: Vec<u32>,
    stack: Vec<u32>,
    boundary: Vec<(u32, usize)>,
    /// Open faces through the new point while a cavity is filled, keyed by their edge: a short list (the
    /// cavity boundary's open edges), searched linearly — a hash map cost a tenth of the zoning.
    edges: Vec<((u32, u32), (u32, usize))>,
    rng: u64,
}

impl<'a> Tri<'a> {
    fn pt(&self, v: u32) -> &Vec3 {
        &self.p[v as usize]
    }

    fn is_ghost(&self, t: u32) -> bool {
        self.tets[t as usize].contains(&INF)
    }

    fn face(&self, t: u32, i: usize) -> [u32; 3] {
        let v = self.tets[t as usize];
        FACES[i].map(|k| v[k])
    }

    /// Whether tetrahedron `t` (finite or ghost) is in conflict with point `q`.
    fn conflict(&self, t: u32, q: &Vec3) -> bool {
        let v = self.tets[t as usize];
        match v.iter().position(|&x| x == INF) {
            None => {
                let [a, b, c, d] = v.map(|x| *self.pt(x));
                in_sphere(&a, &b, &c, &d, q) > 0.0
            }
            Some(k) => {
                let f = self.face(t, k);
                let o = orient(self.pt(f[0]), self.pt(f[1]), self.pt(f[2]), q);
                if o > 0.0 {
                    true
                } else if o < 0.0 {
                    false
                } else {
                    // On the hull facet's plane: inside its circumcircle, i.e. the finite neighbour's sphere.
                    let n = self.nbr[t as usize][k];
                    let [a, b, c, d] = self.tets[n as usize].map(|x| *self.pt(x));
                    in_sphere(&a, &b, &c, &d, q) > 0.0
                }
            }
        }
    }

    fn next_rand(&mut self) -> u64 {
        self.rng ^= self.rng << 13;
        self.rng ^= self.rng >> 7;
        self.rng ^= self.rng << 17;
        self.rng
    }

    /// A tetrahedron in conflict with `q`: a visibility walk from the last one made (faces tried from a
    /// random start, so that the walk cannot cycle), ending in the finite tetrahedron holding `q` or in the
    /// ghost beyond the hull facet `q` lies outside of.
    fn locate(&mut self, q: &Vec3) -> Option<u32> {
        let mut t = self.last;
        if !self.alive[t as usize] || self.is_ghost(t) {
            t = (0..self.tets.len() as u32).find(|&k| self.alive[k as usize] && !self.is_ghost(k))?;
        }
        let limit = 4 * self.tets.len() + 64;
        for _ in 0..limit {
            let start = (self.next_rand() % 4) as usize;
            let mut moved = false;
            for s in 0..4 {
                let i = (start + s) % 4;
                let f = self.face(t, i);
                if orient(self.pt(f[0]), self.pt(f[1]), self.pt(f[2]), q) < 0.0 {
                    t = self.nbr[t as usize][i];
                    moved = true;
                    break;
                }
            }
            if !moved {
                return Some(t);
            }
            if self.is_ghost(t) {
                return Some(t);
            }
        }
        // Never seen; a full scan keeps the answer exact if it ever happens.
        (0..self.tets.len() as u32).find(|&k| self.alive[k as usize] && self.conflict(k, q))
    }

    fn alloc(&mut self, v: [u32; 4]) -> u32 {
        if let Some(t) = self.free.pop() {
            self.tets[t as usize] = v;
            self.nbr[t as usize] = [NONE; 4];
            self.alive[t as usize] = true;
            self.mark[t as usize] = 0;
            t
        } else {
            self.tets.push(v);
            self.nbr.push([NONE; 4]);
            self.alive.push(true);
            self.mark.push(0);
            (self.tets.len() - 1) as u32
        }
    }

    /// Inserts point `qi`; false if it is already a vertex (or no conflict was found).
    fn insert(&mut self, qi: u32) -> bool {
        let q = *self.pt(qi);
        let Some(start) = self.locate(&q) else { return false };
        if !self.conflict(start, &q) {
            return false; // q coincides with a vertex
        }
        self.stamp += 1;
        let stamp = self.stamp;
        self.cavity.clear();
        self.boundary.clear();
        self.stack.clear();
        self.stack.push(start);
        self.mark[start as usize] = stamp;
        while let Some(t) = self.stack.pop() {
            self.cavity.push(t);
            for i in 0..4 {
                let n = self.nbr[t as usize][i];
                if self.mark[n as usize] == stamp {
                    continue;
                }
                if self.conflict(n, &q) {
                    self.mark[n as usize] = stamp;
                    self.stack.push(n);
                } else {
                    self.boundary.push((t, i));
                }
            }
        }
        let faces = std::mem::take(&mut self.boundary);
        let cavity = std::mem::take(&mut self.cavity);
        for &t in &cavity {
            self.alive[t as usize] = false;
        }
        self.edges.clear();
        let mut newest = NONE;
        // The cavity's slots are freed only after the new tetrahedra are linked, so that an outside
        // tetrahedron's pointer to a cavity tetrahedron names that one alone.
        for &(t, i) in &faces {
            let f = self.face(t, i);
            let outside = self.nbr[t as usize][i];
            let nt = self.alloc([f[0], f[1], f[2], qi]);
            self.nbr[nt as usize][3] = outside;
            if let Some(k) = self.nbr[outside as usize].iter().position(|&x| x == t) {
                self.nbr[outside as usize][k] = nt;
            }
            // Faces through qi: opposite corner m of nt, keyed by the edge of f that remains.
            for m in 0..3 {
                let (u, w) = match m {
                    0 => (f[1], f[2]),
                    1 => (f[0], f[2]),
                    _ => (f[0], f[1]),
                };
                let key = (u.min(w), u.max(w));
                if let Some(at) = self.edges.iter().position(|e| e.0 == key) {
                    let (ot, om) = self.edges.swap_remove(at).1;
                    self.nbr[nt as usize][m] = ot;
                    self.nbr[ot as usize][om] = nt;
                } else {
                    self.edges.push((key, (nt, m)));
                }
            }
            if !f.contains(&INF) {
                newest = nt;
            }
        }
        self.free.extend(cavity.iter().copied());
        debug_assert!(self.edges.is_empty(), "cavity boundary not closed");
        self.boundary = faces;
        self.boundary.clear();
        self.cavity = cavity;
        self.cavity.clear();
        if newest != NONE {
            self.last = newest;
        }
        true
    }
}

/// The Delaunay tetrahedra of `points` (positive, finite), inserting in the order given after the first
/// four points that span a volume. Empty if the points are coplanar. Duplicates are skipped.
pub fn tetrahedralize(points: &[Vec3]) -> Vec<[u32; 4]> {
    let n = points.len();
    if n < 4 {
        return Vec::new();
    }
    // Four points spanning a volume, in input order where possible.
    let a = 0usize;
    let Some(b) = (1..n).find(|&i| points[i] != points[a]) else { return Vec::new() };
    let Some(c) = (b + 1..n).find(|&i| (points[b] - points[a]).cross(&(points[i] - points[a])).norm_squared() > 0.0)
    else {
        return Vec::new();
    };
    let Some(d) = (c + 1..n).find(|&i| orient(&points[a], &points[b], &points[c], &points[i]) != 0.0) else {
        return Vec::new();
    };
    let first = if orient(&points[a], &points[b], &points[c], &points[d]) > 0.0 { [a, b, c, d] } else { [a, c, b, d] }
        .map(|x| x as u32);
    let mut tri = Tri {
        p: points,
        tets: Vec::with_capacity(7 * n),
        nbr: Vec::with_capacity(7 * n),
        alive: Vec::with_capacity(7 * n),
        free: Vec::new(),
        last: 0,
        mark: Vec::with_capacity(7 * n),
        stamp: 0,
        cavity: Vec::new(),
        stack: Vec::new(),
        boundary: Vec::new(),
        edges: Vec::new(),
        rng: 0x2545_F491_4F6C_DD1D,
    };
    tri.alloc(first);
    for i in 0..4 {
        let f = FACES[i].map(|k| first[k]);
        // The ghost sees the facet reversed, with the infinite vertex on its positive side.
        tri.alloc([f[0], f[2], f[1], INF]);
    }
    // Link the five by their shared faces.
    let mut by_face: HashMap<[u32; 3], (u32, usize)> = HashMap::new();
    for t in 0..5u32 {
        for i in 0..4 {
            let mut key = tri.face(t, i);
            key.sort_unstable();
            if let Some((ot, oi)) = by_face.remove(&key) {
                tri.nbr[t as usize][i] = ot;
                tri.nbr[ot as usize][oi] = t;
            } else {
                by_face.insert(key, (t, i));
            }
        }
    }
    let used = [a, b, c, d];
    for i in insertion_order(points) {
        if !used.contains(&(i as usize)) {
            tri.insert(i);
        }
    }
    let mut tets: Vec<[u32; 4]> = (0..tri.tets.len())
        .filter(|&t| tri.alive[t] && !tri.tets[t].contains(&INF))
        .map(|t| canonical(tri.tets[t]))
        .collect();
    tets.sort_unstable();
    tets
}

/// The points in Z order (Morton order of their positions on a 2^21 grid over their bounding box, ties
/// by index). Neighbours in space are inserted one after another, so each walk from the last new
/// tetrahedron is short; and a lattice's sub-lattices are interleaved: inserted one sub-lattice after
/// the other, every cube of the first was cospherical until the second filled it, and the exact
/// arithmetic of those in-sphere tests was two thirds of the zoning.
fn insertion_order(points: &[Vec3]) -> Vec<u32> {
    let (mut lo, mut hi) = (points[0], points[0]);
    for p in points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let spread = hi - lo;
    let cells = f64::from(1u32 << 21) - 1.0;
    let spread_bits = |x: u64| {
        // The 21 bits of x spread to every third bit.
        let mut x = x & 0x1f_ffff;
        x = (x | x << 32) & 0x1f_0000_0000_ffff;
        x = (x | x << 16) & 0x1f_0000_ff00_00ff;
        x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
        x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
        (x | x << 2) & 0x1249_2492_4924_9249
    };
    let key = |p: &Vec3| {
        let q = |a: usize| {
            if spread[a] > 0.0 {
                (((p[a] - lo[a]) / spread[a]) * cells) as u64
            } else {
                0
            }
        };
        spread_bits(q(0)) | spread_bits(q(1)) << 1 | spread_bits(q(2)) << 2
    };
    let mut order: Vec<(u64, u32)> = points.iter().enumerate().map(|(i, p)| (key(p), i as u32)).collect();
    order.sort_unstable();
    order.into_iter().map(|(_, i)| i).collect()
}

/// Tetrahedron `t` with its smallest corner first and the smallest of the rest second, by an even
/// permutation (the same orientation): the output is then sorted, so it does not depend on the order
/// in which the cavities happened to free and reuse slots.
fn canonical(t: [u32; 4]) -> [u32; 4] {
    let m = (0..4).min_by_key(|&i| t[i]).unwrap_or(0);
    let [a, b, c, d] = match m {
        0 => t,
        1 => [t[1], t[0], t[3], t[2]],
        2 => [t[2], t[3], t[0], t[1]],
        _ => [t[3], t[2], t[1], t[0]],
    };
    // A cyclic turn of the last three is even too.
    if b <= c && b <= d {
        [a, b, c, d]
    } else if c <= d {
        [a, c, d, b]
    } else {
        [a, d, b, c]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::rng::SplitMix64;

    fn volume(p: &[Vec3], t: &[u32; 4]) -> f64 {
        let [a, b, c, d] = t.map(|i| p[i as usize]);
        (b - a).dot(&(c - a).cross(&(d - a))) / 6.0
    }

    #[test]
    fn predicates_follow_our_orientation() {
        let o = Vec3::zeros();
        let (x, y, z) = (Vec3::x(), Vec3::y(), Vec3::z());
        assert!(orient(&o, &x, &y, &z) > 0.0);
        assert!(orient(&o, &y, &x, &z) < 0.0);
        assert!(in_sphere(&o, &x, &y, &z, &Vec3::repeat(0.25)) > 0.0);
        assert!(in_sphere(&o, &x, &y, &z, &Vec3::repeat(2.0)) < 0.0);
        assert_eq!(in_sphere(&o, &x, &y, &z, &Vec3::new(1.0, 1.0, 0.0)), 0.0);
    }

    /// Random points, a lattice (cospherical everywhere) and a cube's face points (coplanar on the hull):
    /// positive tetrahedra that fill the hull, and empty circumspheres.
    #[test]
    fn delaunay_of_random_lattice_and_coplanar_points() {
        let mut rng = SplitMix64(3);
        let random: Vec<Vec3> = (0..300).map(|_| Vec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64())).collect();
        let mut lattice = Vec::new();
        for i in 0..5 {
            for j in 0..5 {
                for k in 0..5 {
                    lattice.push(Vec3::new(i as f64, j as f64, k as f64) * 0.25);
                }
            }
        }
        // Cube corners first, then points on its faces and inside.
        let mut faces: Vec<Vec3> =
            lattice.iter().filter(|p| p.iter().all(|&c| c == 0.0 || c == 1.0)).copied().collect();
        for _ in 0..200 {
            let (u, v) = (rng.next_f64(), rng.next_f64());
            let k = (rng.next_f64() * 6.0) as usize;
            let s = (k % 2) as f64;
            faces.push(match k / 2 {
                0 => Vec3::new(s, u, v),
                1 => Vec3::new(u, s, v),
                _ => Vec3::new(u, v, s),
            });
        }
        for _ in 0..100 {
            faces.push(Vec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64()));
        }
        for (name, pts, hull) in
            [("random", &random, None), ("lattice", &lattice, Some(1.0)), ("faces", &faces, Some(1.0))]
        {
            let tets = tetrahedralize(pts);
            assert!(!tets.is_empty(), "{name}");
            let mut total = 0.0;
            for t in &tets {
                let v = volume(pts, t);
                assert!(v > 0.0, "{name}: tetrahedron {t:?} of volume {v}");
                total += v;
                let [a, b, c, d] = t.map(|i| pts[i as usize]);
                for (k, q) in pts.iter().enumerate() {
                    if !t.contains(&(k as u32)) {
                        assert!(in_sphere(&a, &b, &c, &d, q) <= 0.0, "{name}: point {k} inside {t:?}");
                    }
                }
            }
            if let Some(h) = hull {
                assert!((total - h).abs() < 1e-12, "{name}: volume {total}");
            }
            // Every vertex used.
            let mut used = vec![false; pts.len()];
            for t in &tets {
                for &v in t {
                    used[v as usize] = true;
                }
            }
            if name != "random" {
                assert!(used.iter().all(|&u| u), "{name}: a point left out");
            }
        }
    }
}
