//! Convex polyhedral blocks: construction (box, N-gon prism), cutting by planes (the one clipping kernel
//! that `voronoi` also builds its cells with), and the measures (volume, centroid, face areas, overlaps,
//! triangle normals) the rest of the model needs.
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

/// Unit normal `(x1 − x0) × (x2 − x0)` of the triangle `t` (indices into `x`), or zero if degenerate.
/// Inline: the contact loop of `physics::contacts` calls it (large strain) and was laid out around it
/// when it lived there; called across modules, it left a call in that loop and the small-strain path
/// 45 % slower (measured, benches/README.md).
#[inline]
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
