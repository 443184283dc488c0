//! Contact detection of the model as built: the faces of different blocks on one plane that overlap,
//! and for each such contact its sub-contacts — every gridpoint of side a's face inside side b's face,
//! with the triangle of side b it lies on, its barycentric weights and its area share. The contacts are
//! searched in parallel (rayon, collected in pair order: the same model on any core count), the target
//! triangle through a grid of side b's triangles (the exhaustive scan's choice, at O(n + m) per face).

use super::geometry::{self, Polyhedron, Vec3};
use super::Model;
use rayon::prelude::*;
use std::collections::HashMap;

/// Nodal area shares of one face: `(gridpoint, area)` sorted by gridpoint.
fn face_nodes(tris: &[[u32; 3]], pos: &impl Fn(u32) -> Vec3, normal: &Vec3) -> Vec<(u32, f64)> {
    let mut acc: HashMap<u32, f64> = HashMap::new();
    for t in tris {
        let p: Vec<Vec3> = t.iter().map(|&i| pos(i)).collect();
        let a = 0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).dot(normal);
        for &i in t {
            *acc.entry(i).or_insert(0.0) += a / 3.0;
        }
    }
    let mut v: Vec<(u32, f64)> = acc.into_iter().collect();
    v.sort_by_key(|x| x.0);
    v
}

/// Rigid faces give each vertex half of the two centroid-fan triangles it bounds.
fn polygon_nodes(poly: &Polyhedron, f: usize, gp0: u32) -> Vec<(u32, f64)> {
    let face = &poly.faces[f];
    let pts: Vec<Vec3> = face.verts.iter().map(|&i| poly.verts[i]).collect();
    let (_, c) = geometry::polygon_area_centroid(&pts, &face.normal);
    let n = pts.len();
    let mut share = vec![0.0; n];
    for k in 0..n {
        let a = 0.5 * (pts[k] - c).cross(&(pts[(k + 1) % n] - c)).dot(&face.normal);
        share[k] += a / 2.0;
        share[(k + 1) % n] += a / 2.0;
    }
    let mut v: Vec<(u32, f64)> = face.verts.iter().zip(share).map(|(&i, s)| (gp0 + i as u32, s)).collect();
    v.sort_by_key(|x| x.0);
    v
}

fn barycentric(p: &Vec3, t: [Vec3; 3], n: &Vec3) -> [f64; 3] {
    let area = |a: &Vec3, b: &Vec3, c: &Vec3| 0.5 * (b - a).cross(&(c - a)).dot(n);
    let total = area(&t[0], &t[1], &t[2]);
    [area(p, &t[1], &t[2]) / total, area(&t[0], p, &t[2]) / total, area(&t[0], &t[1], p) / total]
}

/// `(block, face)`.
type FaceRef = (u32, u32);

/// Whether face `x` is zoned clearly finer than face `y` (both deformable, over 1.5× the triangles per
/// unit area): the finer face is then side a, whose gridpoints become the sub-contacts. Side a's nodal
/// areas are the quadrature of the joint traction against side b's linear triangles: fine points on
/// coarse triangles integrate a uniform traction exactly where the zonings nest, while coarse points on
/// fine triangles load only the fine nodes next to them, and a uniform in-situ stress is then out of
/// balance at every graded interface (the FTES model at 0.025 m inside 0.05 m softened 290 weak
/// sub-contacts before any fluid came). Faces zoned alike keep the block order.
fn finer(m: &Model, x: FaceRef, y: FaceRef) -> bool {
    let density = |(b, f): FaceRef| {
        let (b, f) = (b as usize, f as usize);
        if m.blocks.rigid[b] {
            return None;
        }
        let (area, _) = m.blocks.poly[b].face_area_centroid(f);
        Some(m.blocks.face_tris[b][f].len() as f64 / area.abs())
    };
    match (density(x), density(y)) {
        (Some(dx), Some(dy)) => dx > 1.5 * dy,
        _ => false,
    }
}

pub(super) fn find_contacts(m: &mut Model, plane_joint: &[u32], eps: f64) {
    let mut by_plane: HashMap<u32, Vec<(u32, u32)>> = HashMap::new();
    for (b, poly) in m.blocks.poly.iter().enumerate() {
        for (f, face) in poly.faces.iter().enumerate() {
            if !geometry::is_boundary(face.plane_id) {
                by_plane.entry(face.plane_id).or_default().push((b as u32, f as u32));
            }
        }
    }
    let mut planes: Vec<u32> = by_plane.keys().copied().collect();
    planes.sort_unstable();
    let mut pairs: Vec<(FaceRef, FaceRef, f64)> = Vec::new();
    for pid in planes {
        let faces = &by_plane[&pid];
        for (i, &(ba, fa)) in faces.iter().enumerate() {
            for &(bb, fb) in &faces[i + 1..] {
                let (pa, pb) = (&m.blocks.poly[ba as usize], &m.blocks.poly[bb as usize]);
                let (na, nb) = (pa.faces[fa as usize].normal, pb.faces[fb as usize].normal);
                if na.dot(&nb) > -0.999 {
                    continue;
                }
                let qa: Vec<Vec3> = pa.faces[fa as usize].verts.iter().map(|&k| pa.verts[k]).collect();
                let mut qb: Vec<Vec3> = pb.faces[fb as usize].verts.iter().map(|&k| pb.verts[k]).collect();
                qb.reverse();
                let area = geometry::overlap_area(&qa, &qb, &na);
                if area > (1e3 * eps).powi(2) {
                    let (mut a, mut b) = if ba < bb { ((ba, fa), (bb, fb)) } else { ((bb, fb), (ba, fa)) };
                    if finer(m, b, a) {
                        std::mem::swap(&mut a, &mut b);
                    }
                    pairs.push((a, b, area));
                }
            }
        }
    }
    pairs.sort_by_key(|p| (p.0, p.1));
    // Each pair's sub-contacts depend only on the model as built so far: found in parallel, appended in
    // the pairs' order (the same model on any core count).
    // A partial overlap (faces of blocks cut one at a time, `model.random_planes`) may hold none of side
    // a's gridpoints but some of side b's: the pair is then taken the other way round.
    let found: Vec<Option<(FaceRef, FaceRef, Vec<SubRow>)>> = {
        let m = &*m;
        pairs
            .par_iter()
            .map(|&(a, b, area)| {
                contact_rows(m, a, b, area, eps)
                    .map(|r| (a, b, r))
                    .or_else(|| contact_rows(m, b, a, area, eps).map(|r| (b, a, r)))
            })
            .collect()
    };
    // The pool's threads start on first use and allocate as they start: make every one of them run a job
    // now, so that none is still starting (allocating) once the step loop runs, which allocates nothing.
    rayon::broadcast(|_| ());
    for ((_, _, area), found) in pairs.into_iter().zip(found) {
        let Some((a, b, rows)) = found else { continue };
        let pa = &m.blocks.poly[a.0 as usize];
        let n = pa.faces[a.1 as usize].normal;
        let pid = pa.faces[a.1 as usize].plane_id;
        let start = m.subcontacts.node.len();
        let ci = m.contacts.a.len() as u32;
        for r in rows {
            m.subcontacts.contact.push(ci);
            m.subcontacts.node.push(r.node);
            m.subcontacts.target.push(r.target);
            m.subcontacts.weight.push(r.weight);
            m.subcontacts.area.push(r.area);
        }
        m.blocks.face_in_contact[a.0 as usize][a.1 as usize] = true;
        m.blocks.face_in_contact[b.0 as usize][b.1 as usize] = true;
        m.contacts.sub_start.push(start as u32);
        m.contacts.a.push(a);
        m.contacts.b.push(b);
        m.contacts.normal.push(n);
        m.contacts.area.push(area);
        m.contacts.joint.push(plane_joint[pid as usize]);
    }
    m.contacts.sub_start.push(m.subcontacts.node.len() as u32);
}

/// `(covered, interior)`: the area of block faces inside the domain (not on its boundary) that contacts
/// cover, and their whole area (m², each face counted once, so twice the joint area). Faces made by one
/// plane meet whole in a Voronoi tessellation or across persistent cuts; blocks cut one at a time
/// (`model.random_planes`) meet on partial overlaps, and an overlap that holds no gridpoint of either face
/// gets no contact.
pub fn coverage(m: &Model) -> (f64, f64) {
    let interior: f64 = m
        .blocks
        .poly
        .iter()
        .flat_map(|p| {
            (0..p.faces.len())
                .filter(|&f| !geometry::is_boundary(p.faces[f].plane_id))
                .map(|f| p.face_area_centroid(f).0)
        })
        .sum();
    (2.0 * m.contacts.area.iter().sum::<f64>(), interior)
}

/// One sub-contact of a contact as found: side a's gridpoint, side b's triangle and weights, area share.
struct SubRow {
    node: u32,
    target: [u32; 3],
    weight: [f64; 3],
    area: f64,
}

/// Side b's face triangles binned on a grid in the face plane, so that a point meets only the triangles
/// whose bounding box (grown by `tol`) holds it: the target search of a face with n nodes and m triangles
/// costs O(n + m) instead of O(n·m). Chosen over parry's BVH: the faces are planar and their triangles
/// near-uniform in size, which a uniform grid serves with no tree to build (measured in the closing note
/// of issue 11).
struct TriangleGrid {
    origin: [f64; 2],
    cell: f64,
    dims: [usize; 2],
    start: Vec<u32>,
    items: Vec<u32>,
    axes: [Vec3; 2],
}

impl TriangleGrid {
    fn new(tris: &[[u32; 3]], pos: &impl Fn(u32) -> Vec3, n: &Vec3, tol: f64) -> Self {
        let (t1, t2) = geometry::plane_basis(n);
        let uv = |p: &Vec3| [p.dot(&t1), p.dot(&t2)];
        let boxes: Vec<[f64; 4]> = tris
            .iter()
            .map(|t| {
                let q: Vec<[f64; 2]> = t.iter().map(|&g| uv(&pos(g))).collect();
                let (lo0, hi0) =
                    q.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p[0]), b.max(p[0])));
                let (lo1, hi1) =
                    q.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p[1]), b.max(p[1])));
                [lo0 - tol, lo1 - tol, hi0 + tol, hi1 + tol]
            })
            .collect();
        let lo = boxes.iter().fold([f64::INFINITY; 2], |a, b| [a[0].min(b[0]), a[1].min(b[1])]);
        let hi = boxes.iter().fold([f64::NEG_INFINITY; 2], |a, b| [a[0].max(b[2]), a[1].max(b[3])]);
        let mean = boxes.iter().map(|b| (b[2] - b[0]).max(b[3] - b[1])).sum::<f64>() / boxes.len().max(1) as f64;
        let cell = mean.max(1e-300);
        let dims = [0, 1].map(|k| (((hi[k] - lo[k]) / cell).ceil() as usize).clamp(1, 4096));
        let index = |k: usize, v: f64| (((v - lo[k]) / cell) as usize).min(dims[k] - 1);
        let mut count = vec![0u32; dims[0] * dims[1] + 1];
        let cells_of = |b: &[f64; 4]| {
            let (i0, i1, j0, j1) = (index(0, b[0]), index(0, b[2]), index(1, b[1]), index(1, b[3]));
            (i0..=i1).flat_map(move |i| (j0..=j1).map(move |j| i * dims[1] + j))
        };
        for b in &boxes {
            for c in cells_of(b) {
                count[c + 1] += 1;
            }
        }
        for k in 1..count.len() {
            count[k] += count[k - 1];
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; *count.last().unwrap_or(&0) as usize];
        for (t, b) in boxes.iter().enumerate() {
            for c in cells_of(b) {
                items[fill[c] as usize] = t as u32;
                fill[c] += 1;
            }
        }
        Self { origin: lo, cell, dims, start: count, items, axes: [t1, t2] }
    }

    /// Triangles whose grown box may hold `p`, in increasing index order (as the full scan meets them).
    fn near(&self, p: &Vec3) -> &[u32] {
        let uv = [p.dot(&self.axes[0]), p.dot(&self.axes[1])];
        let mut ij = [0usize; 2];
        for k in 0..2 {
            let f = (uv[k] - self.origin[k]) / self.cell;
            if !(0.0..(self.dims[k] as f64)).contains(&f) {
                return &[];
            }
            ij[k] = f as usize;
        }
        let c = ij[0] * self.dims[1] + ij[1];
        &self.items[self.start[c] as usize..self.start[c + 1] as usize]
    }
}

/// The sub-contacts of the contact between face `a` and face `b` (overlap `area`), or `None` when no
/// node of side a falls inside side b's face.
fn contact_rows(m: &Model, a: FaceRef, b: FaceRef, area: f64, eps: f64) -> Option<Vec<SubRow>> {
    let pa = &m.blocks.poly[a.0 as usize];
    let pb = &m.blocks.poly[b.0 as usize];
    let n = pa.faces[a.1 as usize].normal;
    // The faces' gridpoints, whose positions every block holds.
    let pos = |g: u32| m.position(g);
    let nodes = if m.blocks.rigid[a.0 as usize] {
        polygon_nodes(pa, a.1 as usize, m.blocks.gp_start[a.0 as usize])
    } else {
        face_nodes(&m.blocks.face_tris[a.0 as usize][a.1 as usize], &pos, &n)
    };
    // Side b's face polygon, seen with side a's normal (so counter-clockwise about n).
    let mut qb: Vec<Vec3> = pb.faces[b.1 as usize].verts.iter().map(|&k| pb.verts[k]).collect();
    qb.reverse();
    let tol = 1e3 * eps;
    let inside = |p: &Vec3| {
        (0..qb.len()).all(|k| {
            let (s, e) = (qb[k], qb[(k + 1) % qb.len()]);
            n.cross(&(e - s)).normalize().dot(&(p - s)) >= -tol
        })
    };
    let tris_b = &m.blocks.face_tris[b.0 as usize][b.1 as usize];
    let grid = TriangleGrid::new(tris_b, &pos, &n, tol);
    let best_of = |p: &Vec3, candidates: &mut dyn Iterator<Item = usize>| {
        let mut best: Option<([u32; 3], [f64; 3], f64)> = None;
        for k in candidates {
            let t = tris_b[k];
            let tp = [pos(t[0]), pos(t[1]), pos(t[2])];
            let w = barycentric(p, tp, &-n);
            let worst = w[0].min(w[1]).min(w[2]);
            if best.as_ref().map(|b| worst > b.2).unwrap_or(true) {
                best = Some((t, w, worst));
            }
        }
        best
    };
    let mut rows = Vec::new();
    for (g, share) in nodes {
        let p = pos(g);
        if !inside(&p) {
            continue;
        }
        // The grid's candidates hold every triangle that contains p (up to tol), the full scan's choice
        // when one does; otherwise (p outside every triangle by more than tol) the full scan decides.
        let near = best_of(&p, &mut grid.near(&p).iter().map(|&k| k as usize)).filter(|b| b.2 >= 0.0);
        let Some((t, w, _)) = near.or_else(|| best_of(&p, &mut (0..tris_b.len()))) else { continue };
        let wc = [w[0].max(0.0), w[1].max(0.0), w[2].max(0.0)];
        let s = wc[0] + wc[1] + wc[2];
        rows.push(SubRow { node: g, target: t, weight: [wc[0] / s, wc[1] / s, wc[2] / s], area: share });
    }
    if rows.is_empty() {
        return None;
    }
    // Area shares of nodes on the rim of a partial overlap are whole nodal areas; rescale so that the
    // shares sum to the overlap area.
    let total: f64 = rows.iter().map(|r| r.area).sum();
    for r in &mut rows {
        r.area *= area / total;
    }
    Some(rows)
}
