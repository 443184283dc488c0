//! Quality zoning of a convex polyhedron that is not a hexahedron (Voronoi cells, wedges, cut blocks):
//! well-spaced points on the block's vertices, edges and faces and on a body-centred cubic lattice inside,
//! their Delaunay tetrahedralization (`model::delaunay`), then the flat tetrahedra of coplanar face
//! points removed.
//!
//! Why this and not the centroid fans with red refinement it replaces: refinement is driven by the
//! longest coarse edge and keeps every coarse sliver's shape (200 Voronoi cells at 1 m: 87× the ideal
//! zone count, smallest dihedral angle 0.00°), whereas here every zone is made near the target edge `h`
//! whatever the block's shape — the count follows the volume, and short features are absorbed:
//!
//! - Block vertices closer than `MERGE·h` to an earlier kept vertex are not used (short Voronoi edges and
//!   tiny faces disappear from the zoning). The zoned volume is the hull of the points kept, inside the
//!   block and within `MERGE·h` of its surface; a surface triangle within `MERGE·h` of a block face is
//!   assigned to that face (so contacts keep their area), others are free surface.
//! - Points are accepted in the order vertices, edge points, face points, lattice points, each only if it
//!   is at least `SEPARATION·h` from every point accepted before; face points keep `INSET·h` from their
//!   face's edges, lattice points `INSET·h` from every face.
//!
//! Two blocks sharing a face zone it independently (their gridpoints need not pair): the node-to-face
//! sub-contacts of `contact_search` join them, as they join blocks zoned at different sizes. Lengths in m.

use super::delaunay::tetrahedralize;
use super::geometry::{plane_basis, Plane, Polyhedron, Vec3};
use super::mesh::{tet_volume, BlockMesh};
use super::quality::min_dihedral;
use super::tet_faces;
use std::collections::HashMap;

/// Block vertices within this many target edges of a kept vertex are merged into it.
pub const MERGE: f64 = 0.3;
/// Smallest distance between two points of the zoning, in target edges.
const SEPARATION: f64 = 0.5;
/// Distance of face points from their face's edges, and of lattice points from the faces, in target edges.
const INSET: f64 = 0.45;
/// Body-centred cubic lattice spacing, in target edges: with it the interior zones have about the volume
/// of the regular tetrahedron of edge `h` (a BCC cell of side `a` holds 12 zones of volume a³/12).
const LATTICE: f64 = 1.12;

/// Uniform grid of accepted points, for the separation test.
struct Spacing {
    cell: f64,
    bins: HashMap<[i64; 3], Vec<u32>>,
}

impl Spacing {
    fn key(&self, p: &Vec3) -> [i64; 3] {
        [p.x, p.y, p.z].map(|c| (c / self.cell).floor() as i64)
    }

    fn clear_of(&self, pts: &[Vec3], p: &Vec3, r: f64) -> bool {
        let k = self.key(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(v) = self.bins.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                        if v.iter().any(|&i| (pts[i as usize] - p).norm_squared() < r * r) {
                            return false;
                        }
                    }
                }
            }
        }
        true
    }

    fn add(&mut self, pts: &mut Vec<Vec3>, p: Vec3) {
        let k = self.key(&p);
        self.bins.entry(k).or_default().push(pts.len() as u32);
        pts.push(p);
    }
}

/// Where a point of the zoning lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Kind {
    /// A block vertex.
    Vertex,
    /// On a block edge.
    Edge,
    /// Inside a block face.
    Face,
    /// Inside the block.
    Lattice,
}

/// The points of the zoning of `poly` at target edge `h`, block vertices first, with their kinds.
pub fn points(poly: &Polyhedron, h: f64) -> (Vec<Vec3>, Vec<Kind>) {
    points_shifted(poly, h, 0.0)
}

/// [`points`] with the interior lattice's origin moved `shift` lattice spacings along [`SHIFT_DIRECTION`].
fn points_shifted(poly: &Polyhedron, h: f64, shift: f64) -> (Vec<Vec3>, Vec<Kind>) {
    let sep = SEPARATION * h;
    let mut grid = Spacing { cell: sep.max(MERGE * h), bins: HashMap::new() };
    let mut pts = Vec::new();
    let mut kinds = Vec::new();
    for v in &poly.verts {
        if grid.clear_of(&pts, v, MERGE * h) {
            grid.add(&mut pts, *v);
            kinds.push(Kind::Vertex);
        }
    }
    let mut accept = |pts: &mut Vec<Vec3>, p: Vec3, kind: Kind| {
        if grid.clear_of(pts, &p, sep) {
            grid.add(pts, p);
            kinds.push(kind);
        }
    };
    // Edges, each once, divided into segments of about h (points on an edge with a merged end keep
    // their separation from the vertex it merged into).
    let mut edges: Vec<(usize, usize)> = poly
        .faces
        .iter()
        .flat_map(|f| (0..f.verts.len()).map(move |k| (f.verts[k], f.verts[(k + 1) % f.verts.len()])))
        .map(|(a, b)| (a.min(b), a.max(b)))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    for &(a, b) in &edges {
        let (pa, pb) = (poly.verts[a], poly.verts[b]);
        let n = ((pb - pa).norm() / h).round().max(1.0) as usize;
        for k in 1..n {
            accept(&mut pts, pa + (pb - pa) * (k as f64 / n as f64), Kind::Edge);
        }
    }
    // Faces: a triangular lattice of side h in the face's plane, from its centroid.
    for f in &poly.faces {
        let poly_pts: Vec<Vec3> = f.verts.iter().map(|&i| poly.verts[i]).collect();
        let (_, c) = super::geometry::polygon_area_centroid(&poly_pts, &f.normal);
        let (e1, e2) = plane_basis(&f.normal);
        // In-plane inward normals of the edges, with their offsets.
        let sides: Vec<(Vec3, f64)> = (0..poly_pts.len())
            .map(|k| {
                let (a, b) = (poly_pts[k], poly_pts[(k + 1) % poly_pts.len()]);
                let inward = f.normal.cross(&(b - a)).normalize();
                (inward, inward.dot(&a))
            })
            .collect();
        let reach = poly_pts.iter().map(|p| (p - c).norm()).fold(0.0, f64::max);
        let m = (reach / h).ceil() as i64 + 1;
        let row = 0.75f64.sqrt() * h;
        for j in -m..=m {
            for i in -m..=m {
                let p = c + e1 * ((i as f64 + 0.5 * j as f64) * h) + e2 * (j as f64 * row);
                if sides.iter().all(|(n, o)| n.dot(&p) - o >= INSET * h) {
                    accept(&mut pts, p, Kind::Face);
                }
            }
        }
    }
    // Inside: a body-centred cubic lattice from the centroid.
    let a = LATTICE * h;
    let (lo, hi) = poly.bounds();
    let c = poly.centroid() + Vec3::from(SHIFT_DIRECTION) * (shift * a);
    let planes = face_planes(poly);
    let range = |l: f64, u: f64, o: f64, s: f64| ((l - o) / a - s).floor() as i64..=((u - o) / a - s).ceil() as i64;
    for s in [0.0, 0.5] {
        for k in range(lo.z, hi.z, c.z, s) {
            for j in range(lo.y, hi.y, c.y, s) {
                for i in range(lo.x, hi.x, c.x, s) {
                    let p = c + Vec3::new(i as f64 + s, j as f64 + s, k as f64 + s) * a;
                    if planes.iter().all(|pl| -pl.distance(&p) >= INSET * h) {
                        accept(&mut pts, p, Kind::Lattice);
                    }
                }
            }
        }
    }
    (pts, kinds)
}

/// Outward faces of a positive tetrahedron, opposite corners 0 to 3 (the order of `model::tet_faces`).
const FACES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

/// How many of `tets` share each face, by its sorted corners (1: a surface face).
fn face_counts(tets: &[[u32; 4]]) -> HashMap<[u32; 3], u32> {
    let mut count = HashMap::with_capacity(2 * tets.len());
    for t in tets {
        for key in tet_faces(*t) {
            *count.entry(key).or_insert(0) += 1;
        }
    }
    count
}

/// Each face's plane (outward normal, offset).
fn face_planes(poly: &Polyhedron) -> Vec<Plane> {
    poly.faces.iter().map(|f| Plane::through(poly.verts[f.verts[0]], f.normal)).collect()
}

/// Zones below this smallest dihedral angle (degrees) are repaired: a lattice or face point of theirs
/// is removed and the block retriangulated, then those left on the surface peeled off.
pub const REPAIR_BELOW: f64 = 10.0;
const ROUNDS: usize = 24;
/// A block whose zoning still has a zone below this dihedral angle (degrees) after the repair rounds is
/// zoned again with its interior lattice shifted, and the zoning whose smallest angle is largest is
/// kept. Every other block keeps its first zoning (and its bits).
pub const RETRY_BELOW: f64 = 1.0;
/// The lattice shifts tried, in lattice spacings, in this order until one reaches [`RETRY_BELOW`].
const LATTICE_SHIFTS: [f64; 4] = [0.5, 0.25, 0.75, 1.0];
/// The direction of the shifts: no lattice vector, so that a shift never maps the lattice onto itself.
const SHIFT_DIRECTION: [f64; 3] = [0.31, 0.17, 0.43];

/// Zones `poly` at target edge `h` (see the module doc). The repair rounds can run out with a sliver
/// left: four interior lattice points coplanar to rounding (a flat zone of 2e-16·h³ in one of the 2 083
/// random-plane blocks at 1 cm, after 24 rounds had taken 262 points down to 164). Such a block is
/// zoned again with its lattice shifted ([`RETRY_BELOW`]).
pub fn zone(poly: &Polyhedron, h: f64) -> BlockMesh {
    let first = zone_shifted(poly, h, 0.0);
    let mut best = (smallest_dihedral(&first), first);
    for shift in LATTICE_SHIFTS {
        if best.0 >= RETRY_BELOW {
            break;
        }
        let m = zone_shifted(poly, h, shift);
        let angle = smallest_dihedral(&m);
        if angle > best.0 {
            best = (angle, m);
        }
    }
    best.1
}

/// The smallest dihedral angle of a zoning (degrees; infinite without zones).
fn smallest_dihedral(m: &BlockMesh) -> f64 {
    m.tets.iter().map(|t| min_dihedral(&m.nodes, t)).fold(f64::INFINITY, f64::min)
}

/// [`zone`] with the interior lattice shifted by `shift` spacings.
fn zone_shifted(poly: &Polyhedron, h: f64, shift: f64) -> BlockMesh {
    let (mut nodes, mut kinds) = points_shifted(poly, h, shift);
    let planes = face_planes(poly);
    let scale = poly.radius().max(h);
    let on = |p: &Vec3, f: usize, tol: f64| planes[f].distance(p).abs() <= tol;
    let flat = 1e-9 * scale;
    let triangulate = |nodes: &[Vec3]| {
        let mut tets = tetrahedralize(nodes);
        // Four points of one face (coplanar up to round-off) make a flat tetrahedron on the hull: drop it.
        tets.retain(|t| {
            tet_volume(nodes, t) > 1e-6 * h * h * h / 6.0
                || !(0..planes.len()).any(|f| t.iter().all(|&v| on(&nodes[v as usize], f, flat)))
        });
        tets
    };
    let mut tets = triangulate(&nodes);
    for _ in 0..ROUNDS {
        let mut drop = vec![false; nodes.len()];
        for t in &tets {
            if min_dihedral(&nodes, t) < REPAIR_BELOW {
                // The corner latest in the order lattice, face (ties: the highest index).
                if let Some(&v) =
                    t.iter().filter(|&&v| kinds[v as usize] >= Kind::Face).max_by_key(|&&v| (kinds[v as usize], v))
                {
                    drop[v as usize] = true;
                }
            }
        }
        if !drop.iter().any(|&d| d) {
            break;
        }
        let mut k = 0;
        nodes.retain(|_| {
            k += 1;
            !drop[k - 1]
        });
        let mut k = 0;
        kinds.retain(|_| {
            k += 1;
            !drop[k - 1]
        });
        tets = triangulate(&nodes);
    }
    // Peel: a poor zone with a face on the surface and every corner on the block's surface goes.
    let on_surface: Vec<bool> = nodes.iter().map(|p| (0..planes.len()).any(|f| on(p, f, flat))).collect();
    loop {
        let count = face_counts(&tets);
        let before = tets.len();
        tets.retain(|t| {
            let exposed = tet_faces(*t).iter().any(|key| count[key] == 1);
            !(exposed && t.iter().all(|&v| on_surface[v as usize]) && min_dihedral(&nodes, t) < REPAIR_BELOW)
        });
        if tets.len() == before {
            break;
        }
    }
    // Surface: faces of one tetrahedron only (outward), assigned to the block face they lie nearest to.
    let count = face_counts(&tets);
    let mut surface: Vec<[u32; 3]> = tets
        .iter()
        .flat_map(|t| tet_faces(*t).into_iter().zip(FACES).map(move |(key, f)| (key, f.map(|k| t[k]))))
        .filter(|(key, _)| count[key] == 1)
        .map(|(_, tri)| tri)
        .collect();
    let mut face_tris = vec![Vec::new(); poly.faces.len()];
    surface.sort_unstable();
    for tri in surface {
        let p = tri.map(|v| nodes[v as usize]);
        let normal = (p[1] - p[0]).cross(&(p[2] - p[0])).normalize();
        // The face it lies nearest to, within MERGE·h and facing the same way (within 60°).
        let best = (0..planes.len())
            .filter(|&f| normal.dot(&planes[f].normal) > 0.5)
            .map(|f| (p.iter().map(|q| planes[f].distance(q).abs()).fold(0.0, f64::max), f))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((d, f)) = best {
            if d <= MERGE * h {
                face_tris[f].push(tri);
            }
        }
    }
    // Unused points (none expected) would be gridpoints without mass: compact.
    let mut used = vec![u32::MAX; nodes.len()];
    let mut kept = Vec::with_capacity(nodes.len());
    for t in &tets {
        for &v in t {
            if used[v as usize] == u32::MAX {
                used[v as usize] = kept.len() as u32;
                kept.push(nodes[v as usize]);
            }
        }
    }
    let remap = |v: u32| used[v as usize];
    BlockMesh {
        nodes: kept,
        tets: tets.iter().map(|t| t.map(remap)).collect(),
        face_tris: face_tris.into_iter().map(|ts| ts.into_iter().map(|t| t.map(remap)).collect()).collect(),
        structured: false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::geometry::polygon_area_centroid;
    use crate::model::mesh::{zone_block, Zoning};
    use crate::model::quality::quality;
    use crate::model::rng::SplitMix64;
    use crate::model::voronoi::voronoi_cells;

    fn tri_area(m: &BlockMesh, t: &[u32; 3]) -> f64 {
        let p = t.map(|v| m.nodes[v as usize]);
        0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).norm()
    }

    /// Issue 11's bound on the zoning of Voronoi cells: 300 random cells in a unit cube, at 3 and 5 target
    /// edges per cell size (the paper's specimen has about 4.5). Measured (2026-12-16): smallest dihedral
    /// angle 4.95° and 1.75°, smallest/median zone step 0.120 and 0.078, 0.87 and 0.91 of the ideal count,
    /// 99.61 % and 99.88 % of the volume and 99.65 % and 99.76 % of the face area zoned. The refined
    /// centroid fans on 60 of these cells at h = 0.05: 0.035°, a step ratio of 0.002, 88× the ideal count.
    #[test]
    fn delaunay_zoning_of_voronoi_cells_is_bounded() {
        let domain = Polyhedron::cuboid(Vec3::zeros(), Vec3::repeat(1.0));
        let mut rng = SplitMix64(11);
        let seeds: Vec<Vec3> = (0..300).map(|_| Vec3::new(rng.next_f64(), rng.next_f64(), rng.next_f64())).collect();
        let cells: Vec<Polyhedron> =
            voronoi_cells(&domain, &seeds, 1e-9, |i, j| (i * 1000 + j) as u32).into_iter().flatten().collect();
        assert_eq!(cells.len(), 300);
        for h in [0.05, 0.03] {
            let (mut nodes, mut tets) = (Vec::new(), Vec::new());
            let (mut volume, mut zoned, mut area, mut area_zoned) = (0.0, 0.0, 0.0, 0.0);
            for c in &cells {
                let m = zone_block(c, h, Zoning::Delaunay);
                let base = nodes.len() as u32;
                for t in &m.tets {
                    let v = tet_volume(&m.nodes, t);
                    assert!(v > 0.0, "negative zone");
                    zoned += v;
                    tets.push(t.map(|k| k + base));
                }
                nodes.extend(m.nodes.iter().copied());
                volume += c.volume();
                for (f, tris) in c.faces.iter().zip(&m.face_tris) {
                    let pts: Vec<Vec3> = f.verts.iter().map(|&i| c.verts[i]).collect();
                    area += polygon_area_centroid(&pts, &f.normal).0;
                    area_zoned += tris.iter().map(|t| tri_area(&m, t)).sum::<f64>();
                    // Every surface triangle assigned to a face faces out through it.
                    for t in tris {
                        let p = t.map(|v| m.nodes[v as usize]);
                        assert!((p[1] - p[0]).cross(&(p[2] - p[0])).dot(&f.normal) > 0.0, "inward surface triangle");
                    }
                }
            }
            let q = quality(&nodes, &tets, h, volume);
            eprintln!(
                "h = {h}: {} zones, {q:?}, volume {:.5}, face area {:.5}",
                tets.len(),
                zoned / volume,
                area_zoned / area
            );
            assert!(q.min_dihedral >= 1.5, "h = {h}: {q:?}");
            assert!(q.step_ratio >= 0.06, "h = {h}: {q:?}");
            assert!((0.7..=1.5).contains(&q.count_ratio), "h = {h}: {q:?}");
            assert!(zoned / volume >= 0.995 && zoned / volume <= 1.0 + 1e-12, "h = {h}: volume {}", zoned / volume);
            assert!(
                area_zoned / area >= 0.995 && area_zoned / area <= 1.0 + 1e-9,
                "h = {h}: area {}",
                area_zoned / area
            );
        }
        // The refined fans on the same cells, for the record.
        let (mut nodes, mut tets, mut volume) = (Vec::new(), Vec::new(), 0.0);
        for c in cells.iter().take(60) {
            let m = zone_block(c, 0.05, Zoning::Refine);
            let base = nodes.len() as u32;
            tets.extend(m.tets.iter().map(|t| t.map(|k| k + base)));
            nodes.extend(m.nodes.iter().copied());
            volume += c.volume();
        }
        let q = quality(&nodes, &tets, 0.05, volume);
        eprintln!("refined fans, 60 cells at h = 0.05: {} zones, {q:?}", tets.len());
        assert!(q.min_dihedral < 1.0 && q.count_ratio > 10.0, "the refined fans were expected to be poor: {q:?}");
    }

    /// Block 1131 of `random_planes_ucs.toml` at 1 cm (its vertices and faces bit for bit,
    /// `testdata/sliver_block.txt`): its first zoning keeps a flat zone of four lattice points after
    /// the 24 repair rounds; the shifted lattice zones it with every angle above [`RETRY_BELOW`], and
    /// the zoning still fills the block.
    #[test]
    fn a_block_left_with_a_sliver_is_zoned_again_with_its_lattice_shifted() {
        let text = include_str!("testdata/sliver_block.txt");
        let bits = |w: &str| f64::from_bits(u64::from_str_radix(w, 16).expect("hex"));
        let mut poly = Polyhedron { verts: Vec::new(), faces: Vec::new() };
        let mut h = 0.0;
        for line in text.lines() {
            let w: Vec<&str> = line.split_whitespace().collect();
            match w.first() {
                Some(&"DUMP") => h = bits(w[1].trim_start_matches("h=")),
                Some(&"V") => poly.verts.push(Vec3::new(bits(w[1]), bits(w[2]), bits(w[3]))),
                Some(&"F") => poly.faces.push(crate::model::geometry::Face {
                    normal: Vec3::new(bits(w[1]), bits(w[2]), bits(w[3])),
                    plane_id: w[4].parse().expect("plane id"),
                    verts: w[5..].iter().map(|v| v.parse().expect("vertex")).collect(),
                }),
                _ => {}
            }
        }
        assert_eq!(h, 0.01);
        assert!(smallest_dihedral(&zone_shifted(&poly, h, 0.0)) < 0.01, "the first zoning keeps its sliver");
        let m = zone(&poly, h);
        let angle = smallest_dihedral(&m);
        assert!(angle >= RETRY_BELOW, "smallest dihedral angle {angle}°");
        let volume: f64 = m.tets.iter().map(|t| tet_volume(&m.nodes, t)).sum();
        assert!(m.tets.iter().all(|t| tet_volume(&m.nodes, t) > 0.0));
        assert!((volume / poly.volume() - 1.0).abs() < 0.02, "zoned volume {volume} of {}", poly.volume());
    }

    /// Blocks of simple shapes: every zone positive, the volume filled exactly where no vertex merges.
    #[test]
    fn delaunay_zoning_fills_simple_blocks() {
        let prism = Polyhedron::prism(Vec3::zeros(), 0.5, 1.0, 7);
        let cube = Polyhedron::cuboid(Vec3::zeros(), Vec3::repeat(1.0));
        let (wedge, _) =
            cube.split(&crate::model::geometry::Plane::through(Vec3::repeat(0.5), Vec3::new(1.0, 1.0, 0.3)), 0, 1e-9);
        for (name, b) in [("prism", prism), ("wedge", wedge.expect("a wedge"))] {
            for h in [0.3, 0.1] {
                let m = zone(&b, h);
                let v: f64 = m.tets.iter().map(|t| tet_volume(&m.nodes, t)).sum();
                assert!(m.tets.iter().all(|t| tet_volume(&m.nodes, t) > 0.0), "{name}");
                assert!((v - b.volume()).abs() < 1e-9 * b.volume(), "{name} at {h}: {v} of {}", b.volume());
                let q = quality(&m.nodes, &m.tets, h, b.volume());
                assert!(q.min_dihedral > 5.0, "{name} at {h}: {q:?}");
            }
        }
    }
}
