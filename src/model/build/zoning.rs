//! How the build zones one deformable block ([`zone_one`]): a block zoned on its own lattice a range
//! of cell columns at a time (`model::lattice::zone`), any other whole (`mesh::zone_block`), with the
//! whole zoning's face widths (3V/A, m: eq 2.9's Δz_min) and flattest zone ([`checks`]).

use crate::model::geometry::{Polyhedron, Vec3};
use crate::model::mesh::{zone_block, BlockMesh, Zoning};
use std::collections::HashMap;

/// A deformable block's zoning as the build takes it: streamed from its lattice, or whole.
pub(super) enum Zoned {
    /// Zoned on its lattice alone (`lattice::zone`): never held whole.
    Lattice(Box<crate::model::lattice::Zoned>),
    /// Any other zoning (`mesh::zone_block`).
    Whole(BlockMesh),
}

/// Zones one block at `target`: streamed when it is zoned on its lattice alone, else whole.
pub(super) fn zone_one(poly: &Polyhedron, target: f64, zoning: Zoning) -> Zoned {
    let streamed =
        crate::model::mesh::structured_applies(poly, zoning).then(|| crate::model::lattice::zone(poly, target));
    match streamed.flatten() {
        Some(z) => Zoned::Lattice(Box::new(z)),
        None => Zoned::Whole(zone_block(poly, target, zoning)),
    }
}

/// Which of a block's nodes are on its faces (a corner of a face triangle); every node of a zoning
/// not made again where read (not structured).
pub(super) fn on_faces(mesh: &BlockMesh) -> Vec<bool> {
    let mut on_face = vec![!mesh.structured; mesh.nodes.len()];
    mesh.face_tris.iter().flatten().flatten().for_each(|&k| on_face[k as usize] = true);
    on_face
}

/// Each face's smallest zone width (3V/A of the zone on each of its triangles) and the flattest zone
/// (smallest dihedral angle in degrees, block-local zone, centroid) of a block zoned whole; `Err(z)` at
/// its first degenerate zone `z`.
#[allow(clippy::type_complexity)]
pub(super) fn checks(mesh: &BlockMesh, on_face: &[bool]) -> Result<(Vec<f64>, (f64, usize, Vec3)), usize> {
    // The volume of the zone on each face triangle (its corners sorted: a face triangle is a face of
    // exactly one zone, one with three corners on the faces), for `face_width`.
    let on_tri = |t: &[u32; 3]| {
        let mut key = *t;
        key.sort_unstable();
        key
    };
    let mut tri_volume: HashMap<[u32; 3], f64> =
        mesh.face_tris.iter().flatten().map(|t| (on_tri(t), f64::NAN)).collect();
    let mut flattest = (f64::INFINITY, 0usize, Vec3::zeros());
    for (z, t) in mesh.tets.iter().enumerate() {
        let x = t.map(|k| mesh.nodes[k as usize]);
        // The masses and capacities are summed from these zones where read (`Model::lumped`).
        let (volume, _) = crate::model::tetrahedron(x).ok_or(z)?;
        if t.iter().filter(|&&k| on_face[k as usize]).count() >= 3 {
            for key in crate::model::tet_faces(*t) {
                if let Some(v) = tri_volume.get_mut(&key) {
                    *v = volume;
                }
            }
        }
        let angle = crate::model::quality::min_dihedral(&mesh.nodes, t);
        if angle < flattest.0 {
            flattest = (angle, z, crate::model::centroid(x));
        }
    }
    let width = |tris: &Vec<[u32; 3]>| {
        let mut w = f64::INFINITY;
        for t in tris {
            if let Some(&v) = tri_volume.get(&on_tri(t)).filter(|v| !v.is_nan()) {
                w = w.min(crate::model::mesh::zone_width(v, t.map(|k| mesh.nodes[k as usize])));
            }
        }
        w
    };
    Ok((mesh.face_tris.iter().map(width).collect(), flattest))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::geometry::Plane;

    /// A block zoned on its lattice and streamed (`lattice::zone`) gives the build what its whole
    /// zoning gives: the same face triangles, face gridpoints and their positions, bounds, face widths
    /// and flattest zone, bit for bit — on a box, a hexahedron whose cells differ (a box cut
    /// obliquely) and a plate zoned in tiles. A block with cells zoned around a centre node is not
    /// streamed (it is zoned whole).
    #[test]
    fn a_streamed_lattice_block_is_its_whole_zoning() {
        let boxy = Polyhedron::cuboid(Vec3::new(0.1, -0.2, 0.3), Vec3::new(3.1, 1.5, 0.8));
        let cut = |normal: Vec3| boxy.split(&Plane::through(Vec3::new(2.0, 0.0, 0.5), normal), 0, 1e-9).0;
        let oblique = cut(Vec3::new(1.0, 0.05, 0.02)).expect("a part");
        let plate = Polyhedron::cuboid(Vec3::zeros(), Vec3::new(1.0, 0.022, 1.0));
        let mut tiled = 0;
        for (poly, target) in [(&boxy, 0.13), (&oblique, 0.11), (&plate, 0.011)] {
            let z = crate::model::lattice::zone(poly, target).expect("zoned on its lattice");
            let mesh = zone_block(poly, target, Zoning::Refine);
            assert!(mesh.structured);
            assert_eq!((z.lattice.zone_count(), z.lattice.node_count()), (mesh.tets.len(), mesh.nodes.len()));
            let on_face = on_faces(&mesh);
            let (width, flattest) = checks(&mesh, &on_face).expect("no degenerate zone");
            assert_eq!(z.face_tris, mesh.face_tris, "face triangles");
            let bits = |w: &[f64]| w.iter().map(|w| w.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&z.face_width), bits(&width), "face widths");
            assert_eq!(
                (z.flattest.0.to_bits(), z.flattest.1, z.flattest.2),
                (flattest.0.to_bits(), flattest.1, flattest.2)
            );
            let held: Vec<(u32, Vec3)> =
                (0..mesh.nodes.len()).filter(|&k| on_face[k]).map(|k| (k as u32, mesh.nodes[k])).collect();
            assert_eq!(z.face_nodes, held, "the faces' gridpoints and positions");
            assert_eq!(z.extent, crate::model::bounds(&mesh.nodes), "the bounds");
            assert_eq!(z.degenerate, None);
            tiled += usize::from(z.lattice.is_tiled());
        }
        assert_eq!(tiled, 1, "the plate is zoned in tiles");
        let skew = cut(Vec3::new(1.0, 0.3, 0.0)).expect("a part");
        assert!(zone_block(&skew, 0.13, Zoning::Refine).structured, "structured");
        assert!(crate::model::lattice::zone(&skew, 0.13).is_none(), "cells around centre nodes: zoned whole");
    }
}
