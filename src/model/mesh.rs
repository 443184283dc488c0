//! Zoning of a convex block into constant-strain tetrahedra at a target edge length.
//!
//! Coarse mesh: every face is fanned from its centroid (triangular faces are kept whole) and each surface
//! triangle is joined to the block centroid. Then uniform red refinement (each tetrahedron into eight
//! through its edge midpoints, the inner octahedron split along its shortest diagonal) until the longest
//! coarse edge divided by 2^level is at most the target. Because a face's coarse triangulation depends only
//! on its polygon, two blocks that share a face and a level have identical meshes on it (sub-contacts then
//! pair gridpoints); where they differ the node-to-face sub-contacts of `contacts` take over.

use super::geometry::{Polyhedron, Vec3};
use std::collections::HashMap;

/// The zoning of one block, in block-local node numbers.
#[derive(Clone, Debug, Default)]
pub struct BlockMesh {
    /// Node positions (m).
    pub nodes: Vec<Vec3>,
    /// Tetrahedra, positively oriented.
    pub tets: Vec<[u32; 4]>,
    /// Surface triangles of each polyhedron face (same order as `Polyhedron::faces`), counter-clockwise
    /// seen from outside.
    pub face_tris: Vec<Vec<[u32; 3]>>,
}

fn tet_volume(p: &[Vec3], t: &[u32; 4]) -> f64 {
    let (a, b, c, d) = (p[t[0] as usize], p[t[1] as usize], p[t[2] as usize], p[t[3] as usize]);
    (b - a).dot(&(c - a).cross(&(d - a))) / 6.0
}

/// Refinement level needed so that `longest / 2^level <= target`.
pub fn level_for(longest: f64, target: f64) -> u32 {
    if target <= 0.0 || longest <= target {
        0
    } else {
        (longest / target).log2().ceil().min(12.0) as u32
    }
}

/// Zones `poly` so that no edge of the coarse mesh, halved `level` times, exceeds `target` (m).
pub fn zone_block(poly: &Polyhedron, target: f64) -> BlockMesh {
    let mut m = coarse(poly);
    let longest = m
        .tets
        .iter()
        .flat_map(|t| EDGES.iter().map(move |&(i, j)| (t[i], t[j])))
        .map(|(a, b)| (m.nodes[a as usize] - m.nodes[b as usize]).norm())
        .fold(0.0, f64::max);
    for _ in 0..level_for(longest, target) {
        m = refine(&m);
    }
    m
}

const EDGES: [(usize, usize); 6] = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];

fn coarse(poly: &Polyhedron) -> BlockMesh {
    let mut nodes = poly.verts.clone();
    let centre = nodes.len() as u32;
    nodes.push(poly.centroid());
    let mut tets = Vec::new();
    let mut face_tris = Vec::with_capacity(poly.faces.len());
    for f in &poly.faces {
        let mut tris = Vec::new();
        let v: Vec<u32> = f.verts.iter().map(|&i| i as u32).collect();
        if v.len() == 3 {
            tris.push([v[0], v[1], v[2]]);
        } else {
            let c = nodes.len() as u32;
            let pts: Vec<Vec3> = f.verts.iter().map(|&i| poly.verts[i]).collect();
            nodes.push(super::geometry::polygon_area_centroid(&pts, &f.normal).1);
            for k in 0..v.len() {
                tris.push([c, v[k], v[(k + 1) % v.len()]]);
            }
        }
        for t in &tris {
            // Outward triangle (a, b, c) and the interior centre: (a, c, b, centre) is positive.
            tets.push([t[0], t[2], t[1], centre]);
        }
        face_tris.push(tris);
    }
    let mut m = BlockMesh { nodes, tets, face_tris };
    orient(&mut m);
    m
}

fn orient(m: &mut BlockMesh) {
    for t in &mut m.tets {
        if tet_volume(&m.nodes, t) < 0.0 {
            t.swap(1, 2);
        }
    }
}

fn refine(m: &BlockMesh) -> BlockMesh {
    let mut nodes = m.nodes.clone();
    let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
    let mut midpoint = |a: u32, b: u32, nodes: &mut Vec<Vec3>| -> u32 {
        let key = (a.min(b), a.max(b));
        *mid.entry(key).or_insert_with(|| {
            nodes.push((nodes[a as usize] + nodes[b as usize]) * 0.5);
            (nodes.len() - 1) as u32
        })
    };
    let mut tets = Vec::with_capacity(m.tets.len() * 8);
    for t in &m.tets {
        let [a, b, c, d] = *t;
        let ab = midpoint(a, b, &mut nodes);
        let ac = midpoint(a, c, &mut nodes);
        let ad = midpoint(a, d, &mut nodes);
        let bc = midpoint(b, c, &mut nodes);
        let bd = midpoint(b, d, &mut nodes);
        let cd = midpoint(c, d, &mut nodes);
        tets.extend_from_slice(&[[a, ab, ac, ad], [ab, b, bc, bd], [ac, bc, c, cd], [ad, bd, cd, d]]);
        // Inner octahedron: split along the shortest of its three diagonals.
        let diags = [(ab, cd), (ac, bd), (ad, bc)];
        let len = |(p, q): (u32, u32)| (nodes[p as usize] - nodes[q as usize]).norm_squared();
        let k = (0..3).min_by(|&i, &j| len(diags[i]).total_cmp(&len(diags[j]))).unwrap_or(0);
        let (p, q) = diags[k];
        // The four octahedron vertices around the diagonal, in cyclic order.
        let ring: [u32; 4] = match k {
            0 => [ac, ad, bd, bc],
            1 => [ab, ad, cd, bc],
            _ => [ab, ac, cd, bd],
        };
        for i in 0..4 {
            tets.push([p, q, ring[i], ring[(i + 1) % 4]]);
        }
    }
    let mut face_tris = Vec::with_capacity(m.face_tris.len());
    for tris in &m.face_tris {
        let mut out = Vec::with_capacity(tris.len() * 4);
        for &[a, b, c] in tris {
            let ab = midpoint(a, b, &mut nodes);
            let bc = midpoint(b, c, &mut nodes);
            let ca = midpoint(c, a, &mut nodes);
            out.extend_from_slice(&[[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
        }
        face_tris.push(out);
    }
    let mut r = BlockMesh { nodes, tets, face_tris };
    orient(&mut r);
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::geometry::Plane;

    fn check(poly: &Polyhedron, target: f64) -> BlockMesh {
        let m = zone_block(poly, target);
        let v: f64 = m.tets.iter().map(|t| tet_volume(&m.nodes, t)).sum();
        assert!((v - poly.volume()).abs() < 1e-10 * poly.volume().max(1.0), "{v} vs {}", poly.volume());
        assert!(m.tets.iter().all(|t| tet_volume(&m.nodes, t) > 0.0));
        for (f, tris) in m.face_tris.iter().enumerate() {
            let a: f64 = tris
                .iter()
                .map(|t| {
                    let p: Vec<Vec3> = t.iter().map(|&i| m.nodes[i as usize]).collect();
                    0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).dot(&poly.faces[f].normal)
                })
                .sum();
            assert!((a - poly.face_area_centroid(f).0).abs() < 1e-10);
        }
        m
    }

    #[test]
    fn zones_fill_blocks() {
        let b = Polyhedron::cuboid(Vec3::zeros(), Vec3::repeat(1.0));
        let m = check(&b, 0.3);
        assert!(m.tets.len() >= 24 * 64);
        let (p, _) = b.split(&Plane::through(Vec3::new(0.4, 0.4, 0.4), Vec3::new(1.0, 2.0, 0.5)), 0, 1e-9);
        check(&p.unwrap(), 0.2);
        check(&Polyhedron::prism(Vec3::zeros(), 0.5, 1.0, 12), 0.25);
    }
}
