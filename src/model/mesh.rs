//! Zoning of a convex block into constant-strain tetrahedra at a target edge length.
//!
//! Coarse mesh: every face is fanned from its centroid (triangular faces are kept whole) and each surface
//! triangle is joined to the block centroid. Then uniform red refinement (each tetrahedron into eight
//! through its edge midpoints, the inner octahedron split along its shortest diagonal) until the longest
//! coarse edge divided by 2^level is at most the target. Because a face's coarse triangulation depends only
//! on its polygon, two blocks that share a face and a level have identical meshes on it (sub-contacts then
//! pair gridpoints); where they differ the node-to-face sub-contacts of `contacts` take over.
//!
//! Hexahedral blocks are zoned structured instead (see [`structured_hex`]): each cell into the six path
//! ("Kuhn", Freudenthal) tetrahedra along one main diagonal. In a rectangular cell these are orthoschemes,
//! whose dihedral angles are all at most 90°, so every off-diagonal entry of the linear-tetrahedron
//! conduction matrix `V·k·∇N_i·∇N_j` (= −k·l_ij·cot θ_ij / 6, θ_ij the dihedral angle at the edge opposite
//! i–j) is ≤ 0: the explicit heat scheme of `physics::heat` then obeys the discrete maximum principle
//! (no temperature outside the initial and boundary values). The earlier 12-tetrahedra centre split had
//! a positive entry across every face diagonal and undershot a 20 K step by 0.5 K.

use super::geometry::{Polyhedron, Vec3};
pub use crate::scenario::Zoning;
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
    /// Whether it is the structured zoning ([`structured_hex`]): cheap enough to make again where its
    /// zones are read rather than hold them (`model::ZoneSet`).
    pub structured: bool,
}

/// Signed volume of tetrahedron `t` over `p` (positive for a right-handed corner order).
pub(super) fn tet_volume(p: &[Vec3], t: &[u32; 4]) -> f64 {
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

/// The number of zones [`zone_block`] would make, without making them (to refuse a zone size that would
/// exhaust memory before trying).
/// Exact for structured and refined zonings; for the Delaunay zoning 1.5× the count of ideal tetrahedra
/// (it makes 0.87–1.3× that count on Voronoi cells).
pub fn estimate_zones(poly: &Polyhedron, target: f64, zoning: Zoning) -> f64 {
    if let Some(n) = hex_counts(poly, target).filter(|_| zoning == Zoning::Refine || is_box(poly)) {
        return 6.0 * (n[0] * n[1] * n[2]) as f64;
    }
    if zoning == Zoning::Delaunay {
        return (1.5 * poly.volume() * 6.0 * std::f64::consts::SQRT_2 / target.powi(3)).ceil().max(1.0);
    }
    let m = coarse(poly);
    let longest = m
        .tets
        .iter()
        .flat_map(|t| EDGES.iter().map(move |&(i, j)| (t[i], t[j])))
        .map(|(a, b)| (m.nodes[a as usize] - m.nodes[b as usize]).norm())
        .fold(0.0, f64::max);
    m.tets.len() as f64 * 8f64.powi(level_for(longest, target) as i32)
}

/// Cell counts of the structured zoning of a hexahedral block, `None` if the block is not one.
pub(super) fn hex_counts(poly: &Polyhedron, target: f64) -> Option<[usize; 3]> {
    hex_corners(poly).map(|c| {
        let x = |i: usize, j: usize, k: usize| poly.verts[c[i][j][k]];
        // A length that is a whole number of cells up to round-off (0.15 m cut from a plane may come out as
        // 0.15000000000000002) gets that number, so that blocks on either side of a joint agree.
        [0, 1, 2].map(|d| ((longest_edge(&x, d) / target * (1.0 - 1e-9)).ceil() as usize).clamp(1, 4096))
    })
}

/// Zones `poly` at edge length `target` (m): structured (see [`structured_hex`]) when the block is a
/// hexahedron, else by `zoning`: Delaunay ([`super::tetmesh`]) or centroid fans refined until no coarse
/// edge halved `level` times exceeds `target`.
pub fn zone_block(poly: &Polyhedron, target: f64, zoning: Zoning) -> BlockMesh {
    if let Some(m) = structured(poly, target, zoning) {
        return m;
    }
    if zoning == Zoning::Delaunay {
        return super::tetmesh::zone(poly, target);
    }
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

/// Whether every corner of every face is a right angle (a rectangular box, in any orientation).
fn is_box(poly: &Polyhedron) -> bool {
    poly.faces.len() == 6
        && poly.faces.iter().all(|f| {
            let n = f.verts.len();
            n == 4
                && (0..n).all(|k| {
                    let (a, b, c) =
                        (poly.verts[f.verts[k]], poly.verts[f.verts[(k + 1) % n]], poly.verts[f.verts[(k + 2) % n]]);
                    let (u, v) = (b - a, c - b);
                    u.dot(&v).abs() <= 1e-6 * u.norm() * v.norm()
                })
        })
}

/// The structured zoning where it applies: any hexahedron with `Refine`, only rectangular boxes with
/// `Delaunay` (a Voronoi cell that happens to be a hexahedron is a distorted one, whose structured cells
/// are slivers: 2.8° in a 400-cell specimen).
fn structured(poly: &Polyhedron, target: f64, zoning: Zoning) -> Option<BlockMesh> {
    if !structured_applies(poly, zoning) {
        return None;
    }
    structured_hex(poly, target)
}

/// Whether [`zone_block`] tries the structured zoning on `poly` ([`structured`]).
pub(super) fn structured_applies(poly: &Polyhedron, zoning: Zoning) -> bool {
    zoning != Zoning::Delaunay || is_box(poly)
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
    let mut m = BlockMesh { nodes, tets, face_tris, structured: false };
    orient(&mut m);
    m
}

fn orient(m: &mut BlockMesh) {
    orient_tets(&m.nodes, &mut m.tets);
}

/// Swaps two corners of every tetrahedron of `tets` (over `nodes`) whose volume is negative.
pub(super) fn orient_tets(nodes: &[Vec3], tets: &mut [[u32; 4]]) {
    for t in tets {
        if tet_volume(nodes, t) < 0.0 {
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
    let mut r = BlockMesh { nodes, tets, face_tris, structured: false };
    orient(&mut r);
    r
}

/// Lexicographic "less than" of positions with a tolerance, so that two blocks computing the same point
/// with different rounding still order it the same way.
fn lex_less(a: &Vec3, b: &Vec3, eps: f64) -> bool {
    for k in 0..3 {
        if (a[k] - b[k]).abs() > eps {
            return a[k] < b[k];
        }
    }
    false
}

/// The two triangles of quad `q` (cyclic order), split along the diagonal through its lexicographically
/// smallest corner: the choice depends only on the four positions, so both blocks sharing a face agree.
fn split_quad(q: [u32; 4], p: &[Vec3], eps: f64) -> [[u32; 3]; 2] {
    let mut k = 0;
    for i in 1..4 {
        if lex_less(&p[q[i] as usize], &p[q[k] as usize], eps) {
            k = i;
        }
    }
    let r = |i: usize| q[(k + i) % 4];
    [[r(0), r(1), r(2)], [r(0), r(2), r(3)]]
}

/// Corners `c[i][j][k]` of a hexahedral block (8 vertices, 6 quadrilateral faces): i along the first edge of
/// face 0, j along its last edge, k toward the opposite face. `None` if the block is not one.
pub(super) fn hex_corners(poly: &Polyhedron) -> Option<[[[usize; 2]; 2]; 2]> {
    if poly.verts.len() != 8 || poly.faces.len() != 6 || poly.faces.iter().any(|f| f.verts.len() != 4) {
        return None;
    }
    let bottom = &poly.faces[0].verts;
    let top_idx = (1..6).find(|&f| poly.faces[f].verts.iter().all(|v| !bottom.contains(v)))?;
    let top = &poly.faces[top_idx].verts;
    // Neighbour of a bottom vertex on the top face: the vertex joined to it by an edge of a side face.
    let up = |v: usize| -> Option<usize> {
        for f in &poly.faces {
            let n = f.verts.len();
            for i in 0..n {
                let (a, b) = (f.verts[i], f.verts[(i + 1) % n]);
                if a == v && top.contains(&b) {
                    return Some(b);
                }
                if b == v && top.contains(&a) {
                    return Some(a);
                }
            }
        }
        None
    };
    let c: [[[usize; 2]; 2]; 2] = {
        let (v0, v1, v2, v3) = (bottom[0], bottom[1], bottom[2], bottom[3]);
        // c[i][j][k]: i along v0→v1, j along v0→v3, k bottom→top.
        [[[v0, up(v0)?], [v3, up(v3)?]], [[v1, up(v1)?], [v2, up(v2)?]]]
    };
    Some(c)
}

/// The longest of the four edges of direction `d` of a hexahedron with corner positions `x(i, j, k)`.
fn longest_edge(x: &impl Fn(usize, usize, usize) -> Vec3, d: usize) -> f64 {
    let mut l: f64 = 0.0;
    for a in 0..2 {
        for b in 0..2 {
            let (p, q) = match d {
                0 => (x(0, a, b), x(1, a, b)),
                1 => (x(a, 0, b), x(a, 1, b)),
                _ => (x(a, b, 0), x(a, b, 1)),
            };
            l = l.max((q - p).norm());
        }
    }
    l
}

/// The corner (as bits along the three cell directions) whose main diagonal the cell's face splits admit:
/// every face diagonal must pass through it or through its opposite corner, so that the cell's six
/// path (Kuhn) tetrahedra have exactly these face triangles. `None` when no main diagonal fits (a cell
/// whose faces the lexicographic rule split inconsistently, as a strongly distorted hexahedron can give).
fn kuhn_corner(splits: &[[[u32; 3]; 2]; 6], h: &impl Fn(usize, usize, usize) -> u32) -> Option<[usize; 3]> {
    [[0, 0, 0], [0, 0, 1], [0, 1, 0], [0, 1, 1]].into_iter().find(|a| {
        let (p, q) = (h(a[0], a[1], a[2]), h(1 - a[0], 1 - a[1], 1 - a[2]));
        splits.iter().all(|s| {
            let (d0, d1) = (s[0][0], s[0][2]);
            d0 == p || d1 == p || d0 == q || d1 == q
        })
    })
}

/// Structured zoning of a hexahedral block (8 vertices, 6 quadrilateral faces): the trilinear map of its
/// corners is divided into `n_u × n_v × n_w` cells, `n = ceil(longest parallel edge / target)` in each
/// direction (so thin or elongated blocks are not over-refined). Each face quad is split along the
/// diagonal through its lexicographically smallest corner, so neighbouring blocks with the same counts on a
/// shared face zone it identically. Lexicographic order is translation invariant, so in a parallelepiped
/// cell the six face diagonals all meet one main diagonal (from the cell's smallest corner) and the cell
/// becomes its six Kuhn tetrahedra (no extra node). A cell whose face splits fit no main diagonal (a
/// strongly distorted trilinear cell) falls back to 12 tetrahedra around a centre node, which fit any face
/// splits. `None` when the block is not such a hexahedron.
pub fn structured_hex(poly: &Polyhedron, target: f64) -> Option<BlockMesh> {
    structured_hex_with(poly, target, tiles_for, Make::Whole)
}

/// What [`structured_hex_with`] makes.
#[derive(Clone, Copy, PartialEq)]
pub(super) enum Make {
    /// The whole mesh, checked.
    Whole,
    /// Only what a block's zones made again need (`model::ZoneSet`): the nodes and tetrahedra, without
    /// the face triangles and the volume check, which the build did (the tetrahedra are the same).
    Again,
}

/// The nodes and tetrahedra (block-local numbers) of the block [`zone_block`] zones structured, made
/// without the face triangles and the checks of a first zoning: for a block whose zoning
/// (`BlockMesh::structured`) is known, to make its gridpoints and zones again where they are read.
pub fn structured_again(poly: &Polyhedron, target: f64) -> Option<(Vec<Vec3>, Vec<[u32; 4]>)> {
    structured_hex_with(poly, target, tiles_for, Make::Again).map(|m| (m.nodes, m.tets))
}

/// Whether [`structured_hex`] zones a block of `nv × nw` cells a layer in column tiles ([`LAYER_BYTES`]).
pub(super) fn tiles_for(nv: usize, nw: usize) -> bool {
    nv > TILE && nv * nw * 6 * STAGED_BYTES > LAYER_BYTES
}

/// The lattice points of a hexahedral block of corners `c` ([`hex_corners`]) and `n` cells, node
/// `(i, j, k)` at `(i·(n₁+1) + j)·(n₂+1) + k`: the trilinear map of the corners.
fn lattice_points(poly: &Polyhedron, c: &[[[usize; 2]; 2]; 2], n: [usize; 3], nodes: &mut Vec<Vec3>) {
    let x = corner_points(poly, c);
    for i in 0..=n[0] {
        for j in 0..=n[1] {
            for k in 0..=n[2] {
                nodes.push(trilinear(&x, n, [i, j, k]));
            }
        }
    }
}

/// The positions of the corners `c` ([`hex_corners`]) of a hexahedral block, `x[i][j][k]`.
pub(super) fn corner_points(poly: &Polyhedron, c: &[[[usize; 2]; 2]; 2]) -> [[[Vec3; 2]; 2]; 2] {
    c.map(|a| a.map(|b| b.map(|v| poly.verts[v])))
}

/// Lattice point `p` of `n` cells in the hexahedron of corners `x`: the trilinear map of the corners
/// (every lattice point of a structured zoning is made by this, so the same bits wherever made).
pub(super) fn trilinear(x: &[[[Vec3; 2]; 2]; 2], n: [usize; 3], p: [usize; 3]) -> Vec3 {
    let (s, t, r) = (p[0] as f64 / n[0] as f64, p[1] as f64 / n[1] as f64, p[2] as f64 / n[2] as f64);
    let mut out = Vec3::zeros();
    for (a, wa) in [(0, 1.0 - s), (1, s)] {
        for (b, wb) in [(0, 1.0 - t), (1, t)] {
            for (cc, wc) in [(0, 1.0 - r), (1, r)] {
                out += x[a][b][cc] * (wa * wb * wc);
            }
        }
    }
    out
}

/// The orders of the axes of a cell's six path tetrahedra from a corner to its opposite, one
/// tetrahedron each, in the order the cell's zones come ([`kuhn_cell`]).
pub(super) const PATHS: [[usize; 3]; 6] = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];

/// How a structured cell is zoned ([`kuhn_cell`]).
pub(super) enum Cell {
    /// Its six path tetrahedra.
    Kuhn([[u32; 4]; 6]),
    /// Its face quads' splits, which admit no main diagonal (zoned around a centre node).
    Split([[[u32; 3]; 2]; 6]),
}

/// The six path (Kuhn) tetrahedra of the cell of corner ids `cid` (`cid[a][b][c]`, the corner at bits
/// `(a, b, c)` along the lattice's directions; positions `nodes[id]`) when its face quads' splits
/// (through each quad's lexicographically smallest corner) admit a main diagonal, else those splits.
pub(super) fn kuhn_cell(cid: &[[[u32; 2]; 2]; 2], nodes: &[Vec3], eps: f64) -> Cell {
    let h = |a: usize, b: usize, cc: usize| cid[a][b][cc];
    let quads = [
        [h(0, 0, 0), h(0, 1, 0), h(0, 1, 1), h(0, 0, 1)],
        [h(1, 0, 0), h(1, 1, 0), h(1, 1, 1), h(1, 0, 1)],
        [h(0, 0, 0), h(1, 0, 0), h(1, 0, 1), h(0, 0, 1)],
        [h(0, 1, 0), h(1, 1, 0), h(1, 1, 1), h(0, 1, 1)],
        [h(0, 0, 0), h(1, 0, 0), h(1, 1, 0), h(0, 1, 0)],
        [h(0, 0, 1), h(1, 0, 1), h(1, 1, 1), h(0, 1, 1)],
    ];
    let splits = quads.map(|q| split_quad(q, nodes, eps));
    let Some(a) = kuhn_corner(&splits, &h) else { return Cell::Split(splits) };
    Cell::Kuhn(PATHS.map(|order| {
        let mut bits = a;
        let mut t = [h(bits[0], bits[1], bits[2]); 4];
        for (s, &axis) in order.iter().enumerate() {
            bits[axis] ^= 1;
            t[s + 1] = h(bits[0], bits[1], bits[2]);
        }
        t
    }))
}

/// The side of the lattice of corners `c` ([`hex_corners`]) that each face of `poly` is: `(d, e)`, the
/// lattice points with coordinate `d` at `e·n_d`. `None` when a face is none.
pub(super) fn face_sides(poly: &Polyhedron, c: &[[[usize; 2]; 2]; 2]) -> Option<Vec<(usize, usize)>> {
    (poly.faces.iter())
        .map(|f| {
            let has = |v: usize| f.verts.contains(&v);
            (0..3).flat_map(|d| (0..2).map(move |e| (d, e))).find(|&(d, e)| {
                (0..2).all(|a| {
                    (0..2).all(|b| match d {
                        0 => has(c[e][a][b]),
                        1 => has(c[a][e][b]),
                        _ => has(c[a][b][e]),
                    })
                })
            })
        })
        .collect()
}

/// Calls `quad(q)` for each cell quad of side `(d, e)` ([`face_sides`]) of a lattice of `n` cells, its
/// four lattice points in cyclic order, in the order of the face's triangles.
pub(super) fn face_quads(n: [usize; 3], (d, e): (usize, usize), mut quad: impl FnMut([[usize; 3]; 4])) {
    let (m1, m2) = match d {
        0 => (n[1], n[2]),
        1 => (n[0], n[2]),
        _ => (n[0], n[1]),
    };
    let at = |a: usize, b: usize| match d {
        0 => [e * n[0], a, b],
        1 => [a, e * n[1], b],
        _ => [a, b, e * n[2]],
    };
    for a in 0..m1 {
        for b in 0..m2 {
            quad([at(a, b), at(a + 1, b), at(a + 1, b + 1), at(a, b + 1)]);
        }
    }
}

/// The two surface triangles of a face quad of corner positions `x` (cyclic order), in its corners'
/// indices: split as [`split_quad`] splits it, each counter-clockwise seen along `normal` (outward).
pub(super) fn face_triangles(x: &[Vec3; 4], normal: &Vec3, eps: f64) -> [[u32; 3]; 2] {
    split_quad([0, 1, 2, 3], x, eps).map(|mut t| {
        let (p0, p1, p2) = (x[t[0] as usize], x[t[1] as usize], x[t[2] as usize]);
        if (p1 - p0).cross(&(p2 - p0)).dot(normal) < 0.0 {
            t.swap(1, 2);
        }
        t
    })
}

/// The width of the zone of volume `volume` normal to its face triangle `p` (m): `3V/A`, the height
/// of the tetrahedron over that face (eq 2.9's Δz_min).
pub(crate) fn zone_width(volume: f64, p: [Vec3; 3]) -> f64 {
    let area = 0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).norm();
    3.0 * volume / area
}

/// [`structured_hex`] with the choice of tiles given.
pub(super) fn structured_hex_with(
    poly: &Polyhedron,
    target: f64,
    tiles: fn(usize, usize) -> bool,
    make: Make,
) -> Option<BlockMesh> {
    if target <= 0.0 {
        return None;
    }
    let c = hex_corners(poly)?;
    let n = hex_counts(poly, target)?;
    let eps = 1e-9 * poly.radius();
    let (nu, nv, nw) = (n[0], n[1], n[2]);
    let id = |i: usize, j: usize, k: usize| ((i * (nv + 1) + j) * (nw + 1) + k) as u32;
    let mut nodes = Vec::with_capacity((nu + 1) * (nv + 1) * (nw + 1) + nu * nv * nw);
    lattice_points(poly, &c, n, &mut nodes);
    let mut tets = Vec::with_capacity(6 * nu * nv * nw);
    let tiled = tiles(nv, nw);
    for (i, j) in columns(nu, nv, if tiled { TILE } else { nu.max(nv) }) {
        for k in 0..nw {
            // The cell's eight corner ids, computed once (24 quad corners and 24 tetrahedron corners read them).
            let cid: [[[u32; 2]; 2]; 2] =
                std::array::from_fn(|a| std::array::from_fn(|b| std::array::from_fn(|cc| id(i + a, j + b, k + cc))));
            let h = |a: usize, b: usize, cc: usize| cid[a][b][cc];
            let splits = match kuhn_cell(&cid, &nodes, eps) {
                Cell::Kuhn(six) => {
                    tets.extend_from_slice(&six);
                    continue;
                }
                Cell::Split(splits) => splits,
            };
            let centre = nodes.len() as u32;
            let mut cp = Vec3::zeros();
            for a in 0..2 {
                for b in 0..2 {
                    for cc in 0..2 {
                        cp += nodes[h(a, b, cc) as usize];
                    }
                }
            }
            nodes.push(cp / 8.0);
            for s in splits {
                for t in s {
                    tets.push([t[0], t[1], t[2], centre]);
                }
            }
        }
    }
    // Surface triangles of each polyhedron face: the cell quads on the matching side of the grid.
    let mut face_tris = Vec::with_capacity(6);
    if make == Make::Whole {
        let id = |p: [usize; 3]| id(p[0], p[1], p[2]);
        for (f, side) in poly.faces.iter().zip(face_sides(poly, &c)?) {
            let mut tris = Vec::new();
            face_quads(n, side, |q| {
                let x = q.map(|p| nodes[id(p) as usize]);
                tris.extend(face_triangles(&x, &f.normal, eps).map(|t| t.map(|k| id(q[k as usize]))));
            });
            face_tris.push(tris);
        }
    }
    let mut m = BlockMesh { nodes, tets, face_tris, structured: true };
    orient(&mut m);
    if make == Make::Whole && m.tets.iter().any(|t| tet_volume(&m.nodes, t) <= 0.0) {
        return None;
    }
    if tiled {
        number_by_last_zone(&mut m);
    }
    Some(m)
}

/// Cells a side of the column tiles of [`structured_hex`].
pub(super) const TILE: usize = 12;

/// Bytes of staged corner forces per zone (`ZoneFields::force`: four corners of three doubles).
const STAGED_BYTES: usize = 96;

/// A block is zoned in tiles when the staged corner forces of one layer of its cells (`nv·nw` columns'
/// worth: how far apart the lexicographic numbering puts the zones around a gridpoint) pass this: 4 MB,
/// a core's share of a server's last-level cache (this machine: 32 MB for 8 cores). Measured on the
/// single-block bench (benches/README.md, 2026-12-23): at 95³ cells (a 5.2 MB layer) the tiles run
/// 15–20 % faster; at 60³ (2.1 MB) no faster. Below it the tiles would only change a model's bits.
const LAYER_BYTES: usize = 4 << 20;

/// The cell columns `(i, j)` of an `nu × nv` grid in tiles of `tile × tile` columns, tile after tile
/// (`i` then `j` over the tiles, and inside each), so that the cells around a gridpoint are numbered
/// at most a tile's columns apart instead of a whole layer of the block (the staged corner forces a
/// gridpoint gathers then lie in the cache: `physics::step` gathers piece by piece). A grid of one tile
/// is the lexicographic order.
pub(super) fn columns(nu: usize, nv: usize, tile: usize) -> impl Iterator<Item = (usize, usize)> {
    let tile = tile.max(1);
    (0..nu.div_ceil(tile)).flat_map(move |ti| {
        (0..nv.div_ceil(tile)).flat_map(move |tj| {
            (ti * tile..((ti + 1) * tile).min(nu))
                .flat_map(move |i| (tj * tile..((tj + 1) * tile).min(nv)).map(move |j| (i, j)))
        })
    })
}

/// Renumbers the nodes of `m` by the last tetrahedron that uses each (ties by the old number): the
/// gridpoints of a piece of zones then follow the zones, so the mechanical step's pieces
/// (`Subdomain::pieces`) stay short in a tiled block.
fn number_by_last_zone(m: &mut BlockMesh) {
    let mut last = vec![0usize; m.nodes.len()];
    for (z, t) in m.tets.iter().enumerate() {
        for &n in t {
            last[n as usize] = z;
        }
    }
    let mut order: Vec<u32> = (0..m.nodes.len() as u32).collect();
    order.sort_by_key(|&n| (last[n as usize], n));
    let mut new_of = vec![0u32; m.nodes.len()];
    for (new, &old) in order.iter().enumerate() {
        new_of[old as usize] = new as u32;
    }
    m.nodes = order.iter().map(|&o| m.nodes[o as usize]).collect();
    for t in &mut m.tets {
        *t = t.map(|n| new_of[n as usize]);
    }
    for tris in &mut m.face_tris {
        for t in tris {
            *t = t.map(|n| new_of[n as usize]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::geometry::Plane;

    fn check(poly: &Polyhedron, target: f64) -> BlockMesh {
        let m = zone_block(poly, target, Zoning::Refine);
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
        // A cube is structured: 4 cells a side at 0.3 m, 6 (Kuhn) tetrahedra a cell, no centre nodes.
        let m = check(&b, 0.3);
        assert_eq!(m.tets.len(), 6 * 64);
        assert_eq!(m.nodes.len(), 125);
        // A thin slab is divided only where it is long.
        let slab = Polyhedron::cuboid(Vec3::zeros(), Vec3::new(1.0, 0.1, 0.05));
        assert_eq!(check(&slab, 0.1).tets.len(), 6 * 10);
        // Blocks that are not hexahedra use refined centroid fans.
        let prism = Polyhedron::prism(Vec3::zeros(), 0.5, 1.0, 5);
        let r = zone_block(&prism, 0.5, Zoning::Refine);
        assert!(!r.tets.is_empty());
        // The estimate used to refuse huge zonings is the exact count.
        assert_eq!(estimate_zones(&prism, 0.5, Zoning::Refine), r.tets.len() as f64);
        assert_eq!(estimate_zones(&b, 0.3, Zoning::Refine), m.tets.len() as f64);
        let (p, _) = b.split(&Plane::through(Vec3::new(0.4, 0.4, 0.4), Vec3::new(1.0, 2.0, 0.5)), 0, 1e-9);
        check(&p.unwrap(), 0.2);
        check(&Polyhedron::prism(Vec3::zeros(), 0.5, 1.0, 12), 0.25);
    }

    /// A block zoned in tiles: every cell column once, the cells around most gridpoints numbered a tile
    /// row apart (not a whole layer), the nodes numbered by their last zone; a block of one tile keeps
    /// the lexicographic order; the rule tiles only blocks whose layer of staged forces passes 4 MB.
    #[test]
    fn wide_blocks_are_numbered_in_tiles() {
        let cols: Vec<(usize, usize)> = columns(30, 17, TILE).collect();
        let mut sorted = cols.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), 30 * 17, "every column once");
        assert_eq!(cols.len(), 30 * 17);
        assert_eq!(&cols[..3], &[(0, 0), (0, 1), (0, 2)]);
        assert_eq!(cols[TILE], (1, 0), "the tile's next row");
        let small: Vec<(usize, usize)> = columns(5, 4, 5).collect();
        assert_eq!(small, (0..5).flat_map(|i| (0..4).map(move |j| (i, j))).collect::<Vec<_>>());
        let (n, nw) = (30usize, 20usize);
        let wide = Polyhedron::cuboid(Vec3::zeros(), Vec3::new(n as f64, n as f64, nw as f64));
        let m = structured_hex_with(&wide, 1.0, |_, _| true, Make::Whole).expect("a box");
        let v: f64 = m.tets.iter().map(|t| tet_volume(&m.nodes, t)).sum();
        assert!((v / wide.volume() - 1.0).abs() < 1e-12 && m.tets.iter().all(|t| tet_volume(&m.nodes, t) > 0.0));
        // The rule: a layer's staged forces over 4 MB (95³ cells: 5.2 MB) tile, 60³ (2.1 MB) does not.
        assert!(tiles_for(95, 95) && !tiles_for(60, 60) && !tiles_for(n, nw));
        let plain = check(&wide, 1.0);
        assert_ne!(plain.tets, m.tets, "below the rule's size the lexicographic numbering stays");
        let plain_last = |g: usize| plain.tets.iter().rposition(|t| t.contains(&(g as u32))).unwrap_or(0);
        assert!((1..plain.nodes.len()).any(|g| plain_last(g) < plain_last(g - 1)), "not by last zone");
        assert_eq!(m.tets.len(), 6 * n * n * nw);
        let mut last = vec![0usize; m.nodes.len()];
        let mut first = vec![usize::MAX; m.nodes.len()];
        for (z, t) in m.tets.iter().enumerate() {
            for &g in t {
                last[g as usize] = z;
                first[g as usize] = first[g as usize].min(z);
            }
        }
        assert!(last.windows(2).all(|w| w[0] <= w[1]), "nodes numbered by their last zone");
        // How far apart the zones around a gridpoint are numbered: lexicographically, the cells on either
        // side of a gridpoint in i lie a layer of n·nw columns' cells apart (3 600 zones here). In tiles,
        // a tile row's TILE·nw (1 440) for all but the gridpoints on the borders between rows of tiles
        // (one in TILE), which lie a row of tiles apart.
        let spread: Vec<usize> = (0..m.nodes.len()).map(|g| last[g] - first[g]).collect();
        let near = spread.iter().filter(|&&d| d <= 6 * nw * (TILE + 2)).count();
        assert!(near as f64 >= 0.85 * spread.len() as f64, "{near} of {} gridpoints near", spread.len());
        let far = spread.iter().copied().max().unwrap_or(0);
        assert!(far <= 6 * nw * (TILE * n + 2 * TILE), "{far}");
    }

    /// A box zoned structured below the tiles' size is numbered on its lattice: node `(i, j, k)` at id
    /// `(i·(n₁+1) + j)·(n₂+1) + k` at the trilinear map's point, and zone `z` a tetrahedron of cell
    /// `z / 6` (lexicographic) with its corners among that cell's (`model::lattice` reads it so, and
    /// checks the tiled numbering). A strongly distorted hexahedron with centre nodes has more nodes
    /// than its lattice (`Model::lattice` then refuses it).
    #[test]
    fn a_lattice_block_is_numbered_on_its_lattice() {
        let boxy = Polyhedron::cuboid(Vec3::new(0.1, -0.2, 0.3), Vec3::new(0.9, 0.4, 0.8));
        let (cut, _) = boxy.split(&Plane::through(Vec3::new(0.5, 0.1, 0.5), Vec3::new(1.0, 0.3, 0.0)), 0, 1e-9);
        let skew = cut.expect("a part");
        // The skewed part has cells zoned around a centre: more nodes and zones than its lattice's.
        let n = hex_counts(&skew, 0.13).expect("a hexahedron");
        let m = zone_block(&skew, 0.13, Zoning::Refine);
        assert!(m.structured && m.nodes.len() > (n[0] + 1) * (n[1] + 1) * (n[2] + 1), "{n:?}: {}", m.nodes.len());
        assert!(m.tets.len() > 6 * n[0] * n[1] * n[2]);
        for (poly, target) in [(&boxy, 0.11), (&boxy, 0.2)] {
            let n = hex_counts(poly, target).expect("a hexahedron");
            assert!(!tiles_for(n[1], n[2]));
            let m = zone_block(poly, target, Zoning::Refine);
            let nodes = (n[0] + 1) * (n[1] + 1) * (n[2] + 1);
            assert_eq!((m.nodes.len(), m.tets.len()), (nodes, 6 * n[0] * n[1] * n[2]), "{n:?}");
            let ijk = |g: u32| {
                let g = g as usize;
                [g / ((n[1] + 1) * (n[2] + 1)), (g / (n[2] + 1)) % (n[1] + 1), g % (n[2] + 1)]
            };
            for (z, t) in m.tets.iter().enumerate() {
                let c = z / 6;
                let cell = [c / (n[1] * n[2]), (c / n[2]) % n[1], c % n[2]];
                for &g in t {
                    let p = ijk(g);
                    assert!(
                        (0..3).all(|a| p[a] == cell[a] || p[a] == cell[a] + 1),
                        "zone {z}: node {p:?} of cell {cell:?}"
                    );
                }
            }
            assert!((1..m.nodes.len()).all(|g| ijk(g as u32) != ijk(g as u32 - 1)), "one node a lattice point");
        }
    }

    /// A side that is a whole number of cells up to round-off gets that number: two blocks cut from one
    /// box, one 0.15 m and one 0.15000000000000002 m wide, zone alike at 0.05 m (before, 3 and 4 cells:
    /// their shared faces no longer matched, and a uniform stress was out of balance across the joint).
    #[test]
    fn a_length_a_rounding_above_whole_cells_gets_whole_cells() {
        let a = Polyhedron::cuboid(Vec3::zeros(), Vec3::new(1.25, 0.15, 0.25));
        let b = Polyhedron::cuboid(Vec3::zeros(), Vec3::new(1.25, 0.15000000000000002, 0.25));
        assert_eq!(hex_counts(&a, 0.05), hex_counts(&b, 0.05));
        assert_eq!(zone_block(&a, 0.05, Zoning::Refine).tets.len(), zone_block(&b, 0.05, Zoning::Refine).tets.len());
        assert_eq!(zone_block(&b, 0.05, Zoning::Refine).tets.len(), 6 * 25 * 3 * 5);
    }

    /// The assembled conduction matrix `Σ V·∇N_i·∇N_j` of a structured brick (unequal cell sides) has no
    /// positive off-diagonal entry, the condition of the discrete maximum principle; the old centre split
    /// had +V/… across every face diagonal.
    #[test]
    fn structured_zoning_is_non_obtuse() {
        let brick = Polyhedron::cuboid(Vec3::new(-0.2, 0.1, 0.3), Vec3::new(1.0, 0.45, 0.7));
        let m = check(&brick, 0.15);
        assert!(m.tets.len() > 6 * 27, "{} zones", m.tets.len());
        assert_eq!(m.tets.len() % 6, 0, "every cell split into six");
        let mut k: HashMap<(u32, u32), f64> = HashMap::new();
        for t in &m.tets {
            let (vol, g) = crate::model::tetrahedron(t.map(|n| m.nodes[n as usize])).expect("zone");
            for a in 0..4 {
                for b in (a + 1)..4 {
                    let d: f64 = (0..3).map(|c| g[a][c] * g[b][c]).sum();
                    let key = (t[a].min(t[b]), t[a].max(t[b]));
                    *k.entry(key).or_default() += vol * d;
                }
            }
        }
        let worst = k.values().fold(f64::NEG_INFINITY, |w, &v| w.max(v));
        assert!(worst <= 1e-12, "positive off-diagonal conductance {worst}");
    }
}
