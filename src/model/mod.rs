//! The model: blocks, gridpoints, zones, rigid bodies, contacts and sub-contacts, with global ids that
//! never change (the index in these sets), built once from a scenario by [`build::build`].
//!
//! Everything here is reference geometry and constant properties. The evolving state (positions,
//! velocities, stresses, joint histories) lives in [`crate::domain::Subdomain`], which copies what it owns
//! and its ghosts out of the model in global-id order.

pub mod build;
mod contact_search;
pub use contact_search::coverage as contact_coverage;
mod delaunay;
pub mod flow;
pub mod geometry;
pub mod joints;
pub mod lattice;
pub mod mesh;
pub mod quality;
mod read;
pub mod rng;
pub mod subdivide;
pub mod tetmesh;
pub mod voronoi;

use crate::laws::elastic::Elastic;
use crate::laws::joint::JointLaw;
use geometry::{Polyhedron, Vec3};
use read::LastMade;
pub use read::{BlockView, Lumped};

/// Reference centroid of the tetrahedron with corners `x` (m), summed in corner order: a subdomain's
/// zone gives its model zone's bits.
pub fn centroid(x: [Vec3; 4]) -> Vec3 {
    x.iter().sum::<Vec3>() / 4.0
}

/// The axis-aligned box `(lo, hi)` of the points `pos` (`(∞, −∞)` of none).
fn bounds(pos: &[Vec3]) -> (Vec3, Vec3) {
    let inf = Vec3::repeat(f64::INFINITY);
    pos.iter().fold((inf, -inf), |(lo, hi), p| (lo.inf(p), hi.sup(p)))
}

/// Sentinel for "no rigid body" / "no entity".
pub const NONE: u32 = u32::MAX;

/// A joint definition after resolution.
#[derive(Clone, Debug)]
pub struct JointDef {
    /// Name from the scenario.
    pub name: String,
    /// Law and parameters.
    pub law: JointLaw,
    /// Heat conductance of the closed joint (W/(m²·K)).
    pub conductance: f64,
    /// Whether it carries fluid (flow nodes on its sub-contacts).
    pub flow: bool,
}

/// Thermal properties of the rock (0 where the scenario gives none).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ThermalRock {
    /// Conductivity k^T (W/(m·K)).
    pub conductivity: f64,
    /// Volumetric heat capacity ρ_s·C_s (J/(m³·K)).
    pub rho_c: f64,
    /// Linear expansion α_T (1/K).
    pub expansion: f64,
}

/// The blocks.
#[derive(Clone, Debug, Default)]
pub struct BlockSet {
    /// Shape of each block.
    pub poly: Vec<Polyhedron>,
    /// Whether each block is rigid.
    pub rigid: Vec<bool>,
    /// First gridpoint of each block (gridpoints of a block are contiguous), and one past the last.
    pub gp_start: Vec<u32>,
    /// First zone of each block, and one past the last (in `zone_start[b]..zone_start[b+1]`).
    pub zone_start: Vec<u32>,
    /// Rigid body of each block, or [`NONE`].
    pub body: Vec<u32>,
    /// Surface triangles of each block face, in global gridpoint ids (deformable blocks); for rigid
    /// blocks the fan `(v0, vi, vi+1)` of the face polygon.
    pub face_tris: Vec<Vec<Vec<[u32; 3]>>>,
    /// Whether each face of each block touches a contact.
    pub face_in_contact: Vec<Vec<bool>>,
    /// The smallest zone width normal to each face of each block (m): `3V/A` over the zones with a
    /// triangle on the face (deformable; found as the block is zoned), or the block's volume over the
    /// face's area (rigid). The joints' default stiffness reads it (eq 2.9).
    pub face_width: Vec<Vec<f64>>,
}

/// Gridpoints: zone corners of deformable blocks and vertices of rigid blocks, and their reference
/// positions (m). A gridpoint's block follows from `BlockSet::gp_start` ([`Model::gp_block`]) and its
/// lumped mass and heat capacity from its block's zones ([`Model::lumped`]), so neither is held.
///
/// Nor are the positions of most gridpoints of a block zoned structured: such a block holds only the
/// positions read one gridpoint at a time — on a block face (the contacts, the joints' faces, the flow
/// network), in a group, or the nearest to a history point — and the others are made again with its
/// zones when its block is read ([`Model::block`], [`Model::block_positions`]). Every other block holds
/// them all. The build adds a block's gridpoints holding only its faces' (`GridpointSet::push_block`),
/// and the groups' and history points' once it has found them (`GridpointSet::hold_also`): no rank
/// ever holds every gridpoint's position.
///
/// Why: every MPI rank builds the model, and the positions, masses, capacities and blocks were 44 B a
/// gridpoint of it (8 B a zone) on every rank through the run, and the positions 24 B a gridpoint
/// through the build.
#[derive(Clone, Debug, Default)]
pub struct GridpointSet {
    /// Number of gridpoints.
    count: usize,
    /// The positions held, in ascending id: every gridpoint's while `ids` is `None`, else those of `ids`.
    pos: Vec<Vec3>,
    /// The ids held, ascending, once some are not.
    ids: Option<Vec<u32>>,
    /// The box of every gridpoint's position, `(lo, hi)`, folded over them in id order as they were added.
    extent: Option<(Vec3, Vec3)>,
}

impl GridpointSet {
    /// Number of gridpoints.
    pub fn len(&self) -> usize {
        self.count
    }
    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }
    /// Adds the next block's gridpoints (the build), at positions `pos`, holding those whose block-local
    /// index `hold` says.
    pub(crate) fn push_block(&mut self, pos: &[Vec3], hold: impl Fn(usize) -> bool) {
        let (lo, hi) = self.extent.unwrap_or_else(|| bounds(&[]));
        self.extent = Some(pos.iter().fold((lo, hi), |(lo, hi), p| (lo.inf(p), hi.sup(p))));
        let g0 = self.count;
        self.count += pos.len();
        if self.ids.is_none() && (0..pos.len()).all(&hold) {
            self.pos.extend_from_slice(pos);
            return;
        }
        let ids = self.ids.get_or_insert_with(|| (0..g0 as u32).collect());
        for (k, p) in pos.iter().enumerate().filter(|(k, _)| hold(*k)) {
            ids.push((g0 + k) as u32);
            self.pos.push(*p);
        }
    }
    /// Adds the next block's `count` gridpoints, whose positions span `extent`, holding only those of
    /// `held` (gridpoint, position; ascending, among the block's).
    pub(crate) fn push_held(&mut self, count: usize, extent: (Vec3, Vec3), held: &[(u32, Vec3)]) {
        let (lo, hi) = self.extent.unwrap_or_else(|| bounds(&[]));
        self.extent = Some((lo.inf(&extent.0), hi.sup(&extent.1)));
        let g0 = self.count;
        self.count += count;
        if self.ids.is_none() && held.len() == count {
            self.pos.extend(held.iter().map(|h| h.1));
            return;
        }
        let ids = self.ids.get_or_insert_with(|| (0..g0 as u32).collect());
        for &(g, p) in held {
            ids.push(g);
            self.pos.push(p);
        }
    }
    /// Holds the positions `more` (gridpoint, position) too, ascending and not held yet (the build's end:
    /// the groups' and history points' gridpoints).
    pub(crate) fn hold_also(&mut self, more: &[(u32, Vec3)]) {
        let Some(ids) = &mut self.ids else { return };
        if more.is_empty() {
            return;
        }
        let old = std::mem::take(ids).into_iter().zip(std::mem::take(&mut self.pos));
        let mut merged: Vec<(u32, Vec3)> = Vec::with_capacity(old.len() + more.len());
        let mut more = more.iter().copied().peekable();
        for (g, p) in old {
            while let Some(m) = more.next_if(|m| m.0 < g) {
                merged.push(m);
            }
            merged.push((g, p));
        }
        merged.extend(more);
        (*ids, self.pos) = merged.into_iter().unzip();
    }
    /// The position of gridpoint `g` if held.
    pub fn held(&self, g: u32) -> Option<Vec3> {
        match &self.ids {
            None => self.pos.get(g as usize).copied(),
            Some(ids) => ids.binary_search(&g).ok().map(|i| self.pos[i]),
        }
    }
    /// The held positions of gridpoints `r` (a block's range, all held), in order.
    fn held_range(&self, r: std::ops::Range<usize>) -> &[Vec3] {
        match &self.ids {
            None => &self.pos[r],
            Some(ids) => {
                let a = ids.partition_point(|&g| (g as usize) < r.start);
                assert!(
                    ids.get(a + r.len().saturating_sub(1)).is_none_or(|&g| g as usize == r.end - 1),
                    "gridpoints {r:?} held"
                );
                &self.pos[a..a + r.len()]
            }
        }
    }
    /// Bytes of positions (and their ids) held.
    pub fn held_bytes(&self) -> usize {
        std::mem::size_of_val(self.pos.as_slice()) + self.ids.as_ref().map_or(0, |i| 4 * i.len())
    }
}

/// Constant-strain tetrahedral zones, block by block (a block's zones are `BlockSet::zone_start[b]..
/// zone_start[b + 1]`). The corners of a block zoned structured ([`mesh::structured_hex`]: any box,
/// any hexahedron with `Refine`) are not held: they are made again from the block when read
/// ([`Model::block_zones`]), the same call on the same polyhedron, so the same bits. Only the other
/// blocks' corners are held (Delaunay and refined zonings, whose making is slower than a read); a run
/// releases those once its subdomains hold their zones and nothing later reads them
/// ([`Model::release_zones`]). The count stays. A zone's volume and gradients follow from its corners
/// and the reference positions ([`tetrahedron`]), its block from `zone_start` ([`Model::zone_block`]).
///
/// Why: every MPI rank builds the model, and the corners were 16 B a zone of it on every rank from the
/// build to the subdomains' assembly (1.6 GB a rank at 100 M zones); made again, the largest block's
/// are held at a time, by the reader that asked.
#[derive(Clone, Debug, Default)]
pub struct ZoneSet {
    /// Corners of the held blocks' zones, in zone order.
    held: Vec<[u32; 4]>,
    /// For each block, where its held zones start in `held`, and one past the last block's end.
    held_start: Vec<u32>,
    /// For each block, the zone size (m) it is made again with (`mesh::structured_again`), or
    /// `None` when it is held (or rigid: no zones).
    remake: Vec<Option<f64>>,
    /// The zone count.
    count: usize,
    /// Whether the held corners were released.
    released: bool,
}

impl ZoneSet {
    /// Number of zones of the model (also after [`Model::release_zones`]).
    pub fn len(&self) -> usize {
        self.count
    }
    /// Whether the model has no zone.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }
    /// Whether the held corners were released ([`Model::release_zones`]).
    pub fn is_released(&self) -> bool {
        self.released
    }
    /// Bytes of corners held (the blocks not made again).
    pub fn held_bytes(&self) -> usize {
        std::mem::size_of_val(self.held.as_slice())
    }
    /// The zone size (m) block `b` is made again at when read (`mesh::structured_again`), or
    /// `None` when its corners are held (or it has none).
    pub fn remade_at(&self, b: usize) -> Option<f64> {
        self.remake.get(b).copied().flatten()
    }
    /// Adds the next block's `count` zones, made again when read from its structured zoning at zone
    /// size `size` (m).
    pub(crate) fn push_remade(&mut self, count: usize, size: f64) {
        if self.held_start.is_empty() {
            self.held_start.push(0);
        }
        self.held_start.push(self.held.len() as u32);
        self.remake.push(Some(size));
        self.count += count;
    }
    /// Adds the next block's zones (global corners): held, or with `remake` the zone size its structured
    /// zoning was made at, to be made again when read.
    pub(crate) fn push_block(&mut self, tets: &[[u32; 4]], remake: Option<f64>) {
        if self.held_start.is_empty() {
            self.held_start.push(0);
        }
        if remake.is_none() {
            self.held.extend_from_slice(tets);
        }
        self.held_start.push(self.held.len() as u32);
        self.remake.push(remake);
        self.count += tets.len();
    }
}

/// Whether point `c` lies in `b = [xmin, ymin, zmin, xmax, ymax, zmax]` (bounds included).
pub fn in_box(c: &geometry::Vec3, b: &[f64; 6]) -> bool {
    (0..3).all(|k| c[k] >= b[k] && c[k] <= b[k + 3])
}

/// The four faces of a tetrahedron with corners `n`, each as its three gridpoints sorted (a key that the
/// neighbouring tetrahedron sharing the face gives too); face `k` is the one opposite corner `k`.
pub fn tet_faces(n: [u32; 4]) -> [[u32; 3]; 4] {
    [0, 1, 2, 3].map(|skip| {
        let mut f = [0u32; 3];
        let mut k = 0;
        for (i, &g) in n.iter().enumerate() {
            if i != skip {
                f[k] = g;
                k += 1;
            }
        }
        f.sort_unstable();
        f
    })
}

/// Volume (m³, positive for a right-handed corner order) and shape-function gradients ∇N_i (1/m) of
/// the tetrahedron with corners `x`; `None` when it is degenerate. Inlined: the large-strain zone loop
/// calls it for every zone and step.
#[inline]
pub fn tetrahedron(x: [geometry::Vec3; 4]) -> Option<(f64, [[f64; 3]; 4])> {
    let j = jacobian(x);
    let vol = j.determinant() / 6.0;
    let inv = j.try_inverse()?;
    let mut grad = [[0.0; 3]; 4];
    for k in 0..3 {
        let r = inv.row(k);
        grad[k + 1] = [r[0], r[1], r[2]];
        for c in 0..3 {
            grad[0][c] -= r[c];
        }
    }
    Some((vol, grad))
}

/// The edges from corner 0 of the tetrahedron with corners `x`, as columns.
#[inline]
fn jacobian(x: [geometry::Vec3; 4]) -> nalgebra::Matrix3<f64> {
    nalgebra::Matrix3::from_columns(&[x[1] - x[0], x[2] - x[0], x[3] - x[0]])
}

/// The volume [`tetrahedron`] gives (the same operations), without the gradients.
#[inline]
pub fn tet_volume(x: [geometry::Vec3; 4]) -> f64 {
    jacobian(x).determinant() / 6.0
}

/// Rigid bodies.
#[derive(Clone, Debug, Default)]
pub struct BodySet {
    /// Block of each body.
    pub block: Vec<u32>,
    /// Mass (kg).
    pub mass: Vec<f64>,
    /// Centroid (m).
    pub centroid: Vec<Vec3>,
    /// Inertia tensor about the centroid (kg·m²).
    pub inertia: Vec<nalgebra::Matrix3<f64>>,
}

/// Contacts: pairs of coincident faces of two blocks.
#[derive(Clone, Debug, Default)]
pub struct ContactSet {
    /// `(block, face)` of the first side (the lower block id).
    pub a: Vec<(u32, u32)>,
    /// `(block, face)` of the second side.
    pub b: Vec<(u32, u32)>,
    /// Unit normal, out of side a into side b.
    pub normal: Vec<Vec3>,
    /// Overlap area (m²).
    pub area: Vec<f64>,
    /// Joint definition.
    pub joint: Vec<u32>,
    /// First sub-contact of each contact, and one past the last.
    pub sub_start: Vec<u32>,
}

/// Sub-contacts: one gridpoint of side a against a point of side b's face.
#[derive(Clone, Debug, Default)]
pub struct SubContactSet {
    /// Contact of each sub-contact.
    pub contact: Vec<u32>,
    /// Gridpoint of side a.
    pub node: Vec<u32>,
    /// Three gridpoints of side b spanning the opposite point.
    pub target: Vec<[u32; 3]>,
    /// Their weights (sum 1).
    pub weight: Vec<[f64; 3]>,
    /// Area share (m²); the shares of a contact sum to its area.
    pub area: Vec<f64>,
}

/// Named selections.
#[derive(Clone, Debug, Default)]
pub struct Group {
    /// Name.
    pub name: String,
    /// Selected gridpoints (sorted global ids).
    pub gridpoints: Vec<u32>,
    /// Selected rigid bodies.
    pub bodies: Vec<u32>,
    /// Selected boundary triangles: `(block, face, three gridpoints)`.
    pub faces: Vec<(u32, u32, [u32; 3])>,
}

/// The whole model.
#[derive(Clone, Debug, Default)]
pub struct Model {
    /// Blocks.
    pub blocks: BlockSet,
    /// Gridpoints.
    pub gridpoints: GridpointSet,
    /// Zones.
    pub zones: ZoneSet,
    /// Rigid bodies.
    pub bodies: BodySet,
    /// Contacts.
    pub contacts: ContactSet,
    /// Sub-contacts.
    pub subcontacts: SubContactSet,
    /// Joint definitions.
    pub joints: Vec<JointDef>,
    /// For each stage, the joint laws it sets: `(joint definition, law)` (`stages.N.joints`).
    pub stage_laws: Vec<Vec<(u32, JointLaw)>>,
    /// Groups.
    pub groups: Vec<Group>,
    /// Rock elasticity.
    pub elastic: Elastic,
    /// Rock density (kg/m³).
    pub density: f64,
    /// Gravity (m/s²).
    pub gravity: Vec3,
    /// Volume of the domain (m³).
    pub domain_volume: f64,
    /// Thermal properties of the rock.
    pub thermal: ThermalRock,
    /// Flow network on the joints that carry fluid (empty when none does).
    pub flow: flow::FlowNetwork,
    /// The fluid and its solver settings (`[flow]`).
    pub fluid: crate::scenario::FlowSpec,
    /// The thermal solver settings (`[thermal]`).
    pub heat_solver: crate::scenario::ThermalSpec,
    /// In-situ stress the run starts from.
    pub in_situ: InSitu,
    /// The fracture discs (`model.cuts.N.disc`), in cut order.
    pub fractures: Vec<Fracture>,
    /// The scenario's history points and the gridpoint nearest to each (`history::nearest_gridpoint`),
    /// found while every position was held.
    pub probes: Vec<([f64; 3], u32)>,
    /// The last block [`Model::position`] made again for a gridpoint not held.
    pub(crate) last_made: LastMade,
}

/// A fracture disc on a cut's plane.
#[derive(Clone, Debug, Default)]
pub struct Fracture {
    /// Its name (`disc.name`, default `cuts.N`).
    pub name: String,
    /// The plane id of its cut (`Face::plane_id` of the faces it made).
    pub plane: u32,
    /// Centre (m).
    pub centre: Vec3,
    /// Unit normal.
    pub normal: Vec3,
    /// Radius (m).
    pub radius: f64,
    /// Joint definition inside the disc.
    pub joint: u32,
}

/// The in-situ stress field a run starts from (`model.initial_stress`, `model.in_situ`), linear in
/// depth: `σ(z) = stress + gradient·(reference − z)`, components `[xx, yy, zz, xy, yz, zx]` (Pa, tension
/// positive; the gradient in Pa per metre below `reference`, m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct InSitu {
    /// The stress at `z = reference` (Pa).
    pub stress: [f64; 6],
    /// Its change per metre of depth (Pa/m).
    pub gradient: [f64; 6],
    /// The z where it is `stress` (m).
    pub reference: f64,
}

impl InSitu {
    /// Whether the run starts at rest (no stress anywhere).
    pub fn is_zero(&self) -> bool {
        self.stress == [0.0; 6] && self.gradient == [0.0; 6]
    }
    /// The stress at a point (Pa): exactly `stress` when there is no gradient.
    pub fn at(&self, p: &geometry::Vec3) -> [f64; 6] {
        if self.gradient == [0.0; 6] {
            return self.stress;
        }
        let d = self.reference - p.z;
        std::array::from_fn(|k| self.stress[k] + self.gradient[k] * d)
    }
    /// The stress tensor at a point.
    pub fn tensor(&self, p: &geometry::Vec3) -> nalgebra::Matrix3<f64> {
        let [xx, yy, zz, xy, yz, zx] = self.at(p);
        nalgebra::Matrix3::new(xx, xy, zx, xy, yy, yz, zx, yz, zz)
    }
}

impl Model {
    /// The axis-aligned box `(lo, hi)` of the gridpoints' reference positions (m).
    pub fn extent(&self) -> (geometry::Vec3, geometry::Vec3) {
        self.gridpoints.extent.unwrap_or_else(|| bounds(&[]))
    }
    /// Drops the held zones' corners (16 B a zone of the blocks not made again), keeping the count:
    /// what a run does once its subdomains are built, when no output reads them (field frames, the
    /// stress profile). The zones are then the subdomains' (`ZoneFields`), and a second split of this
    /// model is refused.
    pub fn release_zones(&mut self) {
        self.zones.held = Vec::new();
        self.zones.released = true;
    }
    /// The block of zone `z` (a block's zones are consecutive: `BlockSet::zone_start`).
    pub fn zone_block(&self, z: usize) -> u32 {
        (self.blocks.zone_start.partition_point(|&s| s as usize <= z) - 1) as u32
    }
    /// The block of gridpoint `g` (a block's gridpoints are consecutive: `BlockSet::gp_start`).
    pub fn gp_block(&self, g: usize) -> u32 {
        (self.blocks.gp_start.partition_point(|&s| s as usize <= g) - 1) as u32
    }
    /// Group by name.
    pub fn group(&self, name: &str) -> Option<usize> {
        self.groups.iter().position(|g| g.name == name)
    }
    /// Joint definition by name.
    pub fn joint(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }
}
