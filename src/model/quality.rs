//! The quality of a tetrahedral zoning: dihedral angles, and how far a block's zones fall below ideal
//! ones of the same size in stable time step and count (`granite check` reports it). Angles in degrees.

use super::geometry::Vec3;

/// Outward-ish (unnormalised) normals of the faces opposite each corner of tetrahedron `t`.
fn face_normals(nodes: &[Vec3], t: &[u32; 4]) -> [Vec3; 4] {
    normals_of(t.map(|i| nodes[i as usize]))
}

/// [`face_normals`] of the tetrahedron with corners `p`.
fn normals_of(p: [Vec3; 4]) -> [Vec3; 4] {
    [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]].map(|f| (p[f[1]] - p[f[0]]).cross(&(p[f[2]] - p[f[0]])))
}

/// The smallest dihedral angle (degrees) between faces of normals `n` (a degenerate face skipped).
fn dihedral_of(n: &[Vec3; 4]) -> f64 {
    let mut worst = f64::INFINITY;
    for i in 0..4 {
        for j in i + 1..4 {
            let c = -n[i].dot(&n[j]) / (n[i].norm() * n[j].norm());
            if c.is_finite() {
                worst = worst.min(c.clamp(-1.0, 1.0).acos().to_degrees());
            }
        }
    }
    worst
}

/// Smallest dihedral angle (degrees) of tetrahedron `t` over `nodes`: 70.5° for a regular one, towards 0
/// for a sliver (0 for a flat one).
pub fn min_dihedral(nodes: &[Vec3], t: &[u32; 4]) -> f64 {
    let d = dihedral_of(&face_normals(nodes, t));
    if d.is_finite() {
        d
    } else {
        0.0
    }
}

/// Shape quality of a zoning (issue 11): what limits the time step and the accuracy of the zones.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quality {
    /// Smallest dihedral angle of any zone (degrees; 70.5° for a regular tetrahedron, 45° for the
    /// Kuhn orthoschemes of a cube; slivers approach 0).
    pub min_dihedral: f64,
    /// The smallest zone altitude `3V/A_max` over the median's: the ratio of the smallest zone's stable
    /// step to the median zone's (the step scales with the altitude at a given wave speed).
    pub step_ratio: f64,
    /// Zones over `Σ V_block / V_ideal`, `V_ideal = h³/(6√2)` the regular tetrahedron of edge `h`.
    pub count_ratio: f64,
    /// The smallest zone altitude over that of the regular tetrahedron of edge `h`, `h·√(2/3)`: how far
    /// the smallest zone's stable step falls below that of ideal zones of the target size (the step
    /// scales with the altitude at a given wave speed; without density scaling it is the model's step).
    pub ideal_step_ratio: f64,
}

/// The [`Quality`] of zones `tets` over `nodes`, for the target edge `h` and the zoned volume `volume`.
pub fn quality(nodes: &[Vec3], tets: &[[u32; 4]], h: f64, volume: f64) -> Quality {
    quality_each(|f| tets.iter().for_each(|t| f(t.map(|i| nodes[i as usize]))), h, volume)
}

/// [`quality`] of the tetrahedra (their corners' positions) that `tets` hands its argument one at a
/// time (a model's, a block at a time: `Model::each_zone`).
pub fn quality_each(tets: impl FnOnce(&mut dyn FnMut([Vec3; 4])), h: f64, volume: f64) -> Quality {
    let mut min_dihedral = f64::INFINITY;
    let mut heights = Vec::new();
    tets(&mut |p| {
        let n = normals_of(p);
        let area_max = n.iter().map(|v| 0.5 * v.norm()).fold(0.0, f64::max);
        let v = super::mesh::tet_volume(&p, &[0, 1, 2, 3]).abs();
        heights.push(if area_max > 0.0 { 3.0 * v / area_max } else { 0.0 });
        min_dihedral = min_dihedral.min(dihedral_of(&n));
    });
    heights.sort_by(f64::total_cmp);
    let median = heights.get(heights.len() / 2).copied().unwrap_or(f64::NAN);
    let ideal = h.powi(3) / (6.0 * std::f64::consts::SQRT_2);
    Quality {
        min_dihedral,
        step_ratio: heights.first().copied().unwrap_or(f64::NAN) / median,
        count_ratio: heights.len() as f64 / (volume / ideal),
        ideal_step_ratio: heights.first().copied().unwrap_or(f64::NAN) / (h * (2.0f64 / 3.0).sqrt()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::geometry::Polyhedron;
    use crate::model::mesh::{zone_block, Zoning};

    #[test]
    fn quality_of_known_zonings() {
        // A cube in Kuhn tetrahedra: smallest dihedral angle 45°, every zone alike (ratio 1).
        let cube = Polyhedron::cuboid(Vec3::zeros(), Vec3::repeat(1.0));
        let m = zone_block(&cube, 0.25, Zoning::Refine);
        let q = quality(&m.nodes, &m.tets, 0.25, 1.0);
        assert!((q.min_dihedral - 45.0).abs() < 1e-9, "{q:?}");
        assert!((q.step_ratio - 1.0).abs() < 1e-12, "{q:?}");
        // 384 zones against 1/(0.25³/(6√2)) = 543 ideal ones.
        assert!((q.count_ratio - 384.0 / 543.058).abs() < 1e-3, "{q:?}");
        // A Kuhn tetrahedron of the 0.25 m cube's cells: altitude 3V/A_max = 0.25/√2 over 0.25·√(2/3).
        assert!((q.ideal_step_ratio - (0.75f64).sqrt()).abs() < 1e-12, "{q:?}");
        // A regular tetrahedron: 70.53°.
        let s = 1.0 / 2f64.sqrt();
        let nodes = [
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(1.0, -1.0, -1.0),
            Vec3::new(-1.0, 1.0, -1.0),
            Vec3::new(-1.0, -1.0, 1.0),
        ]
        .map(|v| v * s);
        let q = quality(&nodes, &[[0, 1, 2, 3]], 2.0, 1.0);
        assert!((q.min_dihedral - (1.0f64 / 3.0).acos().to_degrees()).abs() < 1e-9, "{q:?}");
        assert!((q.ideal_step_ratio - 1.0).abs() < 1e-12, "the regular tetrahedron is the ideal: {q:?}");
    }
}
