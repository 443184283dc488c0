//! The build's zoning of a block zoned on its own lattice ([`zone`]): the structured zoning's face
//! triangles and face gridpoints, the bounds of its positions, each face's smallest zone width (eq 2.9's
//! Δz_min, m) and every zone's checks, found a range of cell columns at a time — the whole zoning's
//! bits (`mesh::structured_hex`), without its mesh held whole.

use super::{bits, local, Cache, Lattice};
use crate::model::geometry::{Polyhedron, Vec3};
use crate::model::mesh;

/// What the build keeps of a block zoned on its lattice ([`zone`]): the structured zoning's
/// (`mesh::structured_hex`) face triangles and face gridpoints, the bounds of its gridpoints, each
/// face's smallest zone width and its flattest zone — found a range of cell columns at a time, so that
/// the block's zones and gridpoints are never held whole.
#[derive(Clone, Debug)]
pub struct Zoned {
    /// The lattice.
    pub lattice: Lattice,
    /// The gridpoints on the block's faces (block-local ids, ascending) and their positions.
    pub face_nodes: Vec<(u32, Vec3)>,
    /// The surface triangles of each polyhedron face, as `mesh::BlockMesh::face_tris` (block-local).
    pub face_tris: Vec<Vec<[u32; 3]>>,
    /// Each face's smallest zone width (m): 3V/A of the zone on each of its triangles.
    pub face_width: Vec<f64>,
    /// The bounds of every gridpoint's position (m).
    pub extent: (Vec3, Vec3),
    /// The zone of the smallest dihedral angle: the angle (degrees), the zone (block-local, the first
    /// of equals) and its centroid.
    pub flattest: (f64, usize, Vec3),
    /// The first zone that is degenerate (`model::tetrahedron`), if any.
    pub degenerate: Option<usize>,
}

/// Cells a [`Cache`] of [`zone`] holds at a time, about (whole cell columns): 6.3 MB of cells and as
/// much of positions.
const ZONING_CELLS: usize = 1 << 18;

/// The structured zoning of `poly` at `target` streamed ([`Zoned`]), when it is zoned on its lattice
/// alone: a hexahedron every cell of which is six path tetrahedra of positive volume, and whose faces
/// are its lattice's. `None` otherwise (the caller zones it whole, `mesh::zone_block`: a cell around a
/// centre node, or a zoning `mesh::structured_hex` refuses). The same zones, checks and bits as the
/// whole zoning's (`model::build` checks it against that).
pub fn zone(poly: &Polyhedron, target: f64) -> Option<Zoned> {
    let lattice = Lattice::of(poly, target)?;
    let n = lattice.n;
    let face_sides = mesh::face_sides(poly, &lattice.c)?;
    let mut flattest = (f64::INFINITY, 0usize, Vec3::zeros());
    let mut degenerate = None;
    let (mut lo, mut hi) = (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY));
    let columns = lattice.column_count();
    let chunk_columns = (ZONING_CELLS / n[2]).max(1);
    for chunk in (0..columns).step_by(chunk_columns) {
        let mut cache = Cache::new(&lattice);
        for p in chunk..(chunk + chunk_columns).min(columns) {
            let ij = lattice.column(p);
            for k in 0..n[2] {
                let six = cache.cells(p)[k]?;
                let x = cache.corners(ij, k);
                let z0 = lattice.first_zone([ij[0], ij[1], k]);
                for (s, t) in six.iter().enumerate() {
                    let t = t.map(u32::from);
                    if mesh::tet_volume(&x, &t) <= 0.0 {
                        return None;
                    }
                    let corners = t.map(|c| x[c as usize]);
                    if crate::model::tetrahedron(corners).is_none() {
                        degenerate = degenerate.or(Some(z0 + s));
                    }
                    let angle = crate::model::quality::min_dihedral(&x, &t);
                    if angle < flattest.0 {
                        flattest = (angle, z0 + s, crate::model::centroid(corners));
                    }
                }
            }
        }
        for x in &cache.pos {
            (lo, hi) = (lo.inf(x), hi.sup(x));
        }
    }
    // The faces: each cell quad on a face's side split as the zoning splits it, the zone on each
    // triangle the one of the cell behind it.
    let eps = lattice.eps;
    let mut face_tris = Vec::with_capacity(poly.faces.len());
    let mut face_width = Vec::with_capacity(poly.faces.len());
    let mut face_nodes = Vec::new();
    for (f, &side) in poly.faces.iter().zip(&face_sides) {
        let (mut tris, mut width, mut whole) = (Vec::new(), f64::INFINITY, true);
        mesh::face_quads(n, side, |q| {
            let x = q.map(|p| lattice.point(p));
            let ids = q.map(|p| lattice.gp(p));
            // The cell behind the quad: its lowest corner.
            let cell: [usize; 3] = std::array::from_fn(|c| q.iter().map(|p| p[c]).min().unwrap_or(0).min(n[c] - 1));
            let cx: [Vec3; 8] = std::array::from_fn(|l| {
                let b = bits(l as u8);
                lattice.point([cell[0] + b[0], cell[1] + b[1], cell[2] + b[2]])
            });
            let Some(six) = lattice.kuhn(&cx) else {
                whole = false;
                return;
            };
            let local_of = |p: [usize; 3]| u32::from(local(p[0] - cell[0], p[1] - cell[1], p[2] - cell[2]));
            for t in mesh::face_triangles(&x, &f.normal, eps) {
                // The zone on the triangle: the cell's tetrahedron with its three corners.
                let corners = t.map(|c| local_of(q[c as usize]));
                match six.iter().find(|z| corners.iter().all(|c| z.contains(c))) {
                    Some(zone) => {
                        if let Some((volume, _)) = crate::model::tetrahedron(zone.map(|c| cx[c as usize])) {
                            width = width.min(mesh::zone_width(volume, t.map(|c| x[c as usize])));
                        }
                    }
                    None => whole = false,
                }
                tris.push(t.map(|c| ids[c as usize]));
            }
            face_nodes.extend(ids.into_iter().zip(x));
        });
        if !whole {
            return None;
        }
        face_tris.push(tris);
        face_width.push(width);
    }
    face_nodes.sort_unstable_by_key(|e| e.0);
    face_nodes.dedup_by_key(|e| e.0);
    Some(Zoned { lattice, face_nodes, face_tris, face_width, extent: (lo, hi), flattest, degenerate })
}
