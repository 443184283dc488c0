//! The `[model]` table of a scenario: the outer shape, the cuts and joint sets that divide it into
//! blocks (planes, Voronoi cells, random planes), and the zoning. Lengths in m, angles in degrees.

use super::one;
use serde::{Deserialize, Serialize};

/// Geometry of the block assembly.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// The outer shape.
    pub domain: DomainSpec,
    /// Rigid (6-DOF) blocks instead of zoned deformable ones.
    #[serde(default)]
    pub rigid: bool,
    /// Target tetrahedron edge length (m) for deformable blocks; required unless `rigid`.
    pub zone_size: Option<f64>,
    /// How blocks that are not hexahedra are zoned: `"delaunay"` (well-spaced points, Delaunay
    /// tetrahedra, slivers repaired: zones near `zone_size` whatever the block's shape) or `"refine"`
    /// (centroid fans refined until the longest coarse edge is `zone_size`). Default: `"delaunay"` in a
    /// model with `voronoi`, else `"refine"`. Hexahedral blocks are always zoned structured.
    pub zoning: Option<Zoning>,
    /// Single planar cuts.
    #[serde(default)]
    pub cuts: Vec<CutSpec>,
    /// Families of parallel cuts.
    #[serde(default)]
    pub joint_sets: Vec<JointSetSpec>,
    /// Voronoi tessellation of the domain (applied before the cuts and joint sets, which then cut the
    /// cells).
    pub voronoi: Option<VoronoiSpec>,
    /// Subdivision of the domain by randomly oriented planes (instead of `voronoi`; applied before the
    /// cuts and joint sets).
    pub random_planes: Option<RandomPlanesSpec>,
    /// Gravity acceleration (m/s²).
    #[serde(default)]
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub gravity: [f64; 3],
    /// Largest number of zones the model may have (a zone size that would need more is refused before
    /// meshing), default 20 000 000: a mechanical run holds about 0.4 kB per zone (414 MB peak measured for
    /// 1.09 M zones on one thread), so about 8 GB.
    #[serde(default = "default_max_zones")]
    pub max_zones: u64,
    /// Smallest dihedral angle (degrees) a zone may have, default 1: a zoning with a flatter zone (a
    /// sliver: its stable step and stiffness go to zero, and the model never settles) is refused before
    /// any step, naming the block. 0 accepts any zone that has a volume.
    #[serde(default = "default_min_dihedral")]
    pub min_dihedral: f64,
    /// In-situ stress `[xx, yy, zz, xy, yz, zx]` (Pa, tension positive) the run starts from: every zone
    /// holds it, and every joint carries its traction on the joint's plane (normal and shear stress with
    /// the matching elastic displacements). Give the boundary loads that hold it.
    #[serde(default, deserialize_with = "crate::scenario::fixed::option")]
    pub initial_stress: Option<[f64; 6]>,
    /// An in-situ stress that grows with depth below a ground surface (`[model.in_situ]`), added to
    /// `initial_stress` (then the stress at the surface).
    pub in_situ: Option<InSituSpec>,
    /// Graded zoning: blocks whose centroid lies in a region's box take its `zone_size` (the first region
    /// that holds it); others `zone_size`. Blocks of different sizes meet through node-to-face
    /// sub-contacts.
    #[serde(default)]
    pub zone_regions: Vec<ZoneRegionSpec>,
    /// Contacts whose face centroid lies in a region's box take its joint definition instead of that of
    /// the plane that made them (the first region that holds it): a fracture plane that exists only in
    /// part of the model (a layer), the rest of the plane glued.
    #[serde(default)]
    pub joint_regions: Vec<JointRegionSpec>,
}

/// The zoning of non-hexahedral blocks (`model.zoning`).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Zoning {
    /// `model::tetmesh`: Delaunay tetrahedra of well-spaced points, slivers repaired.
    Delaunay,
    /// Centroid fans with red refinement (`model::mesh`).
    Refine,
}

/// A box of the model zoned at its own size.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ZoneRegionSpec {
    /// `[xmin, ymin, zmin, xmax, ymax, zmax]` (m).
    #[serde(rename = "box")]
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub cuboid: [f64; 6],
    /// Target edge length there (m).
    pub zone_size: f64,
}

/// An in-situ stress that varies with depth `d = surface − z` (m): `σ(z) = initial_stress + g·d`, with
/// the gradient `g` (Pa per metre of depth) given, or from the weight of the rock and ratios K0 of the
/// horizontal to the vertical stress. With `k0` the vertical stress is the weight of the column above,
/// `σ_zz = −∫ρ|g_z| dz` (tension positive, so negative): the overburden between the surface and the model's
/// top at `overburden_density`, the model's own rock below it at `rock.density` — so the field is in
/// balance with gravity inside the model. `σ_xx = k0[0]·σ_zz`, `σ_yy = k0[1]·σ_zz`, no shear.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct InSituSpec {
    /// z of the ground surface (m), where the depth is 0; with `k0` at or above the model's top.
    pub surface: f64,
    /// `[K0_x, K0_y]`: the horizontal stresses as fractions of the vertical one (needs gravity along −z).
    #[serde(default, deserialize_with = "crate::scenario::fixed::option")]
    pub k0: Option<[f64; 2]>,
    /// Or the gradient `[xx, yy, zz, xy, yz, zx]` (Pa per metre of depth, tension positive: compression
    /// growing with depth is negative). In balance with gravity when its zz, yz and zx entries are
    /// ρ·g_z, ρ·g_y and ρ·g_x (a warning says when they are not).
    #[serde(default, deserialize_with = "crate::scenario::fixed::option")]
    pub gradient: Option<[f64; 6]>,
    /// With `k0`: density (kg/m³) of the ground between the surface and the model's top; default the
    /// rock's.
    pub overburden_density: Option<f64>,
}

/// A box of the model whose contacts take another joint definition.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct JointRegionSpec {
    /// `[xmin, ymin, zmin, xmax, ymax, zmax]` (m).
    #[serde(rename = "box")]
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub cuboid: [f64; 6],
    /// Joint definition of the contacts there.
    pub joint: String,
}

fn default_max_zones() -> u64 {
    20_000_000
}

fn default_min_dihedral() -> f64 {
    1.0
}

/// The domain: exactly one of `box` or `prism`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DomainSpec {
    /// Axis-aligned box.
    #[serde(rename = "box")]
    pub cuboid: Option<BoxSpec>,
    /// Regular N-gon prism approximating a vertical cylinder.
    pub prism: Option<PrismSpec>,
    /// A sector of a hollow vertical cylinder, made of convex blocks (one per angular sector) joined by
    /// radial joints.
    pub annulus: Option<AnnulusSpec>,
}

/// The named surfaces of an annulus domain, in the order of their plane ids (`model::build`): a group
/// of each name exists in every annulus model (inner, outer, bottom, top, and the two radial ends).
pub const ANNULUS_SURFACES: [&str; 6] =
    ["annulus_inner", "annulus_outer", "annulus_bottom", "annulus_top", "annulus_start", "annulus_end"];

/// A hollow-cylinder sector: `sectors` convex blocks between radii `inner` and `outer` (their curved
/// faces are chords of the circles through their corners) from angle `from` to `to` (deg, from +x toward
/// +y), height `height` above `center`; neighbouring blocks share a radial face with joint `joint`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AnnulusSpec {
    /// Centre of the bottom (m).
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub center: [f64; 3],
    /// Inner radius (m) > 0.
    pub inner: f64,
    /// Outer radius (m) > inner.
    pub outer: f64,
    /// Height (m) > 0.
    pub height: f64,
    /// Start angle (deg).
    #[serde(default)]
    pub from: f64,
    /// End angle (deg), from < to ≤ from + 180.
    pub to: f64,
    /// Number of blocks, ≥ 1; each spans at most 30°.
    pub sectors: usize,
    /// Joint definition of the radial faces between blocks (required if sectors > 1).
    pub joint: Option<String>,
}

/// Axis-aligned box (m).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Lower corner (m).
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub lo: [f64; 3],
    /// Upper corner (m).
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub hi: [f64; 3],
}

/// Vertical N-gon prism.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PrismSpec {
    /// Centre of the bottom face (m).
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub center: [f64; 3],
    /// Circumradius (m).
    pub radius: f64,
    /// Height (m).
    pub height: f64,
    /// Number of sides, ≥ 3.
    pub sides: usize,
}

/// One planar cut: a point and either a normal or dip / dip direction (degrees).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CutSpec {
    /// Joint definition of the faces this cut makes.
    pub joint: String,
    /// A point of the plane (m).
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub point: [f64; 3],
    /// Plane normal (any length > 0).
    #[serde(default, deserialize_with = "crate::scenario::fixed::option")]
    pub normal: Option<[f64; 3]>,
    /// Dip (deg), with `dip_direction`.
    pub dip: Option<f64>,
    /// Dip direction (deg, clockwise from north = +y).
    pub dip_direction: Option<f64>,
    /// A finite fracture on the plane: where the cut's faces lie within the disc, they take its joint.
    pub disc: Option<DiscSpec>,
}

/// A fracture disc on a cut's plane, centred at the cut's `point`: the sub-contacts whose gridpoint lies
/// within `radius` of it (measured in the plane) take `joint` — the fracture — and the rest of the plane
/// keeps the cut's own joint (an intact bond, Table 1's `*`, so that stimulation can extend the disc).
/// The disc's edge follows the zoning: a sub-contact is in when its node is.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DiscSpec {
    /// Name in `summary.json` `fractures` (default `cuts.N`).
    pub name: Option<String>,
    /// Radius (m).
    pub radius: f64,
    /// Joint definition inside the disc.
    pub joint: String,
}

/// A family of parallel planes at `spacing` through `origin`, spanning the domain.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct JointSetSpec {
    /// Joint definition of the faces.
    pub joint: String,
    /// One plane of the set passes through this point (m).
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub origin: [f64; 3],
    /// Plane normal.
    #[serde(default, deserialize_with = "crate::scenario::fixed::option")]
    pub normal: Option<[f64; 3]>,
    /// Dip (deg).
    pub dip: Option<f64>,
    /// Dip direction (deg).
    pub dip_direction: Option<f64>,
    /// Spacing (m) > 0.
    pub spacing: f64,
}

/// Voronoi cells of random seeds.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct VoronoiSpec {
    /// Joint definition of the cell faces.
    pub joint: String,
    /// Number of seed points (cells), ≥ 2.
    pub cells: usize,
    /// Seed of the deterministic generator.
    #[serde(default = "one")]
    pub rng_seed: u64,
}

/// Blocks made by cutting the largest block by a randomly oriented plane until there are `blocks`
/// ([`crate::model::subdivide::random_subdivision`]).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RandomPlanesSpec {
    /// Joint definition of the cut faces.
    pub joint: String,
    /// Number of blocks, ≥ 2.
    pub blocks: usize,
    /// Seed of the deterministic generator.
    #[serde(default = "one")]
    pub rng_seed: u64,
}
