//! Scenario files (TOML): the schema (here; the model's geometry — domain, cuts, joint sets, Voronoi and
//! random-plane blocks, zoning — in `model.rs`; the joint definitions, read key by key, in `joints.rs`),
//! loading with `--set` overrides and locating bad values by path (`source.rs`), the stages and their
//! schedule (`stages.rs`), and the checks of values (`validate.rs`, the schedule's in
//! `validate/schedule.rs`; those of stage conditions and the fluid in `conditions.rs`).
//!
//! The structs map one to one onto the TOML (`deny_unknown_fields`); `scenarios/README.md` documents the
//! schema with units. Loading is in three steps: the text is parsed into an editable document and the
//! `--set KEY=VALUE` overrides are applied by dotted path (`joints.0.tension`); the result is
//! deserialised (syntax, unknown keys, wrong types are reported with file:line:column); then
//! [`Scenario::validate`] and the model builder check values and report them by path, which
//! [`ScenarioSource::locate`] turns back into file:line:column.

mod conditions;
mod fixed;
mod joints;
mod model;
mod reference;
mod source;
mod stages;
mod validate;

pub use joints::JointSpec;
pub use model::*;
pub use reference::ReferenceSpec;
pub use source::{load, load_str, PathError, ScenarioSource};
pub use stages::*;

use serde::{Deserialize, Serialize};

/// A whole scenario.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name, reported in `summary.json`.
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Geometry and zoning.
    pub model: ModelSpec,
    /// Intact rock of the blocks.
    pub rock: RockSpec,
    /// Joint definitions, referenced by name from cuts, joint sets and Voronoi.
    #[serde(default)]
    pub joints: Vec<JointSpec>,
    /// Mechanical solver settings.
    #[serde(default)]
    pub mechanics: MechanicsSpec,
    /// Named selections of gridpoints, faces or blocks for boundary conditions and histories.
    #[serde(default)]
    pub groups: Vec<GroupSpec>,
    /// The staged schedule, run in order.
    pub stages: Vec<StageSpec>,
    /// Groups of consecutive stages run several times (heating–cooling cycles).
    #[serde(default)]
    pub cycles: Vec<CycleSpec>,
    /// Columns of `history.csv` after `step,time,stage`.
    #[serde(default)]
    pub history: Vec<HistorySpec>,
    /// Thermal settings.
    #[serde(default)]
    pub thermal: ThermalSpec,
    /// Fluid in the joints (`joints.N.flow = true`): properties and the flow solver (`physics::flow`).
    #[serde(default)]
    pub flow: FlowSpec,
    /// Extra outputs.
    #[serde(default)]
    pub output: OutputSpec,
    /// The closed form this scenario is a reference problem for (`granite validate`, `granite plot`);
    /// changes nothing in the run.
    #[serde(default)]
    pub reference: Option<ReferenceSpec>,
}

/// Thermal solver settings (`physics::heat`, `physics::implicit_heat`).
#[derive(Clone, Copy, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ThermalSpec {
    /// Initial temperature of every gridpoint (K), default 293.15.
    pub initial_temperature: f64,
    /// Safety factor on the stable thermal step, (0, 1], default 0.8.
    pub safety: f64,
    /// Default unbalanced-heat ratio for `until = "steady"`, default 1e-6.
    pub steady_ratio: f64,
    /// Scale every heat capacity so that each gridpoint has the same stable step: reaches a steady state
    /// sooner; transients are then not physical. For `until = "steady"` runs.
    pub capacity_scaling: bool,
    /// Time integration of the conduction: `"explicit"` (forward Euler at the stable step, the default),
    /// `"implicit"` (backward Euler at `step_factor` stable steps) or `"rkl2"` (super-steps of
    /// `step_factor` stable steps in about `2·sqrt(step_factor)` explicit stages); benches/README.md says
    /// when each pays.
    pub scheme: ThermalScheme,
    /// Implicit and RKL2 schemes: the thermal step as a multiple of the explicit stable step (≥ 1, at most
    /// 1e4), default 10.
    pub step_factor: f64,
    /// Implicit scheme: the thermal step in seconds instead (at least the explicit stable step, at most
    /// the fluid exchange's limit): a step chosen for the accuracy of a season's transient, the same on
    /// any zoning.
    pub step: Option<f64>,
    /// Implicit scheme: the solve stops when the largest residual heat flow at a gridpoint is at most this
    /// times the mean summed magnitude of the flows at a gridpoint, (0, 1e-3], default 1e-10.
    pub tolerance: f64,
}

/// Time integration of the heat conduction (`thermal.scheme`).
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum ThermalScheme {
    /// Forward Euler at the stable step (`physics::heat`).
    #[default]
    Explicit,
    /// Backward Euler at `step_factor` times the stable step (`physics::implicit_heat`).
    Implicit,
    /// Runge–Kutta–Legendre super-steps of `step_factor` stable steps (`physics::rkl_heat`).
    Rkl2,
}

impl Default for ThermalSpec {
    fn default() -> Self {
        Self {
            initial_temperature: 293.15,
            safety: 0.8,
            steady_ratio: 1e-6,
            capacity_scaling: false,
            scheme: ThermalScheme::Explicit,
            step_factor: 10.0,
            step: None,
            tolerance: 1e-10,
        }
    }
}

/// The fluid in the joints and its solver (`physics::flow`, `model::flow`).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct FlowSpec {
    /// Fluid bulk modulus K_w (Pa), default 2e9 (Table 1). A smaller value lengthens the explicit flow
    /// step (`∝ 1/K_w`) and changes the answer little while the fluid's storage `b/K_w` stays small
    /// against the fracture's own compliance (quasi-static runs; say so in the scenario).
    pub bulk_modulus: f64,
    /// Dynamic viscosity η (Pa·s), default 1e-3 (Table 1).
    pub viscosity: f64,
    /// Density ρ_w (kg/m³), default 1000 (Table 1); reported, not yet used (no gravity in the fluid).
    pub density: f64,
    /// Hydraulic aperture at zero normal displacement b_0 (m), default 0: `b = b_0 + u_n`, clipped.
    pub aperture_zero: f64,
    /// Residual (smallest) hydraulic aperture b_res (m), default 5e-5 (the paper).
    pub residual_aperture: f64,
    /// Largest hydraulic aperture b_max (m), default 0.01.
    pub max_aperture: f64,
    /// "Crack flow": fluid enters only nodes whose sub-contact has broken (`physics::coupling::broken`) and
    /// that touch a wet node or a source; default true. `false`: every node is wet from the start.
    pub crack_flow: bool,
    /// Pressure of dry nodes and initial pressure of every node (Pa), default 0.
    pub dry_pressure: f64,
    /// Safety factor on the stable flow step, (0, 1], default 0.8.
    pub safety: f64,
    /// Specific heat of the fluid c_f (J/(kg·K)), default 4180 (Table 1).
    pub specific_heat: f64,
    /// Thermal conductivity of the fluid k_f^T (W/(m·K)), default 0.6 (Table 1): conduction along the
    /// fracture, through the cross-section `b` of each pipe.
    pub conductivity: f64,
    /// Fluid–rock heat-transfer coefficient h (W/(m²·K)), default 2 (Table 1): `h·(T_f − T_s)` per unit
    /// area of each face (eq 3.7).
    pub heat_transfer: f64,
    /// How a hydro stage moves the fluid over each interval: `explicit` (default), sub-steps within the
    /// stable flow step; `implicit`, one backward-Euler pressure solve per interval
    /// (`physics::flow::implicit_flow_step`, as thermal stages do), whose cost does not grow with the
    /// stiffness `K_w·Σc/V` of the finest nodes. Thermal stages always solve implicitly.
    pub scheme: FlowScheme,
}

/// The time integration of the flow in hydro stages ([`FlowSpec::scheme`]).
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum FlowScheme {
    /// Explicit sub-steps within the stable step.
    #[default]
    Explicit,
    /// One backward-Euler solve per interval.
    Implicit,
}

impl Default for FlowSpec {
    fn default() -> Self {
        Self {
            bulk_modulus: 2e9,
            viscosity: 1e-3,
            density: 1000.0,
            aperture_zero: 0.0,
            residual_aperture: 5e-5,
            max_aperture: 0.01,
            crack_flow: true,
            dry_pressure: 0.0,
            safety: 0.8,
            specific_heat: 4180.0,
            conductivity: 0.6,
            heat_transfer: 2.0,
            scheme: FlowScheme::Explicit,
        }
    }
}

/// Extra outputs written at the end of a run.
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSpec {
    /// `DIR/profile.csv`: radial profile of temperature and cylindrical stresses.
    pub profile: Option<ProfileSpec>,
    /// `DIR/fracture.csv`: aperture and pressure of the flow nodes along a line of a fracture.
    pub fracture_profile: Option<FractureProfileSpec>,
    /// Keep the checkpoint of every stage end as `DIR/checkpoints/phase-<entry>-<stage>-c<cycle>.h5`,
    /// outside the rotation of `--checkpoint-keep` (a phase of a cyclic schedule to restart from).
    #[serde(default)]
    pub phase_checkpoints: bool,
    /// `DIR/fields/blocks.vtkhdf` and `joints.vtkhdf`: fields for ParaView (`io::vtkhdf`).
    pub fields: Option<FieldsSpec>,
    /// `granite plot DIR`: a map of the failure states on a section of the model, per phase checkpoint
    /// (`io::failure_map`).
    pub failure_section: Option<FailureSectionSpec>,
}

/// A section of the model for `granite plot`'s failure maps: the sub-contacts whose gridpoint (side a)
/// lies, in the reference configuration, within `half_width` of the plane through `point` normal to
/// `normal`, drawn on the two coordinate axes along which `normal` is smallest.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FailureSectionSpec {
    /// A point of the plane (m).
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub point: [f64; 3],
    /// The plane's normal (any length but zero).
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub normal: [f64; 3],
    /// Half the thickness of the slab drawn (m).
    pub half_width: f64,
}

/// When field frames are written: the initial state, every `every` steps of the run's step counter,
/// at the end of every stage (each schedule entry) unless `at_stage_end = false`, and the run's last
/// state always.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FieldsSpec {
    /// A frame whenever the step counter passes a multiple of this.
    pub every: Option<u64>,
    /// A frame at the end of every stage, default true (`false`: only the `every` frames, the first
    /// and the run's last).
    #[serde(default = "stages::yes")]
    pub at_stage_end: bool,
}

impl Default for FieldsSpec {
    fn default() -> Self {
        Self { every: None, at_stage_end: true }
    }
}

/// The flow nodes on the line through `point` along `component`: `s,width,pressure,temperature` (m from
/// the point along the axis, hydraulic aperture in m, fluid pressure in Pa, fluid temperature in K),
/// sorted by s.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FractureProfileSpec {
    /// A point of the line (m).
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub point: [f64; 3],
    /// The line's direction: "x", "y" or "z".
    pub component: String,
    /// Confining stress normal to the fracture (Pa, compression positive), for `summary.json`
    /// `flow.well.net_pressure_well`; default 0.
    #[serde(default)]
    pub confining_stress: f64,
}

/// Radial profile around an axis: one row per zone (`bins = 0`) or volume-weighted means in `bins`
/// equal radial bins between `r_min` and `r_max`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileSpec {
    /// A point of the axis (m).
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub center: [f64; 3],
    /// Temperature subtracted in the `T` column (K), default `thermal.initial_temperature`.
    pub reference_temperature: Option<f64>,
    /// Number of radial bins; 0 = one row per zone.
    #[serde(default)]
    pub bins: usize,
    /// Bin range (m).
    pub r_min: Option<f64>,
    /// Bin range (m).
    pub r_max: Option<f64>,
}

/// The coordinate index (0, 1, 2) of a `component` of "x", "y" or "z"; `None` for anything else.
pub fn axis(component: Option<&str>) -> Option<usize> {
    match component {
        Some("x") => Some(0),
        Some("y") => Some(1),
        Some("z") => Some(2),
        _ => None,
    }
}

pub(super) fn one() -> u64 {
    1
}

/// Intact rock (Table 1).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RockSpec {
    /// Density ρ_s (kg/m³) > 0.
    pub density: f64,
    /// Young's modulus E (Pa) > 0.
    pub young: f64,
    /// Poisson's ratio ν in (-1, 0.5).
    pub poisson: f64,
    /// Thermal conductivity k^T (W/(m·K)) > 0; required for thermal stages.
    pub conductivity: Option<f64>,
    /// Specific heat capacity C_s (J/(kg·K)) > 0; required for thermal stages.
    pub heat_capacity: Option<f64>,
    /// Linear thermal expansion coefficient α_T (1/K), default 0.
    #[serde(default)]
    pub expansion: f64,
}

/// Mechanical solver settings.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct MechanicsSpec {
    /// Local non-viscous damping coefficient in [0, 1), default 0.8.
    pub damping: f64,
    /// Local damping of the relaxations of thermal stages (the mechanics brought to equilibrium under a
    /// thermal-strain increment) in [0, 1), default `damping`. Those relaxations are quasi-static: less
    /// damping reaches their equilibrium in fewer steps (benches/README.md, issue 29).
    pub relaxation_damping: Option<f64>,
    /// Kinetic damping in the relaxations of thermal stages, default false: besides the local damping,
    /// every gridpoint velocity starts again from rest after each peak of the model's kinetic energy.
    pub relaxation_kinetic: bool,
    /// Safety factor on the stable time step in (0, 1], default 0.8.
    pub safety: f64,
    /// Fixed time step (s) instead of the automatic one (refused if above the stable step).
    pub timestep: Option<f64>,
    /// Density scaling for quasi-static runs: every gridpoint's inertial mass is set so that its own
    /// stable step is the model's time step of 1 s (gravity keeps the real mass). Time is then fictitious.
    pub density_scaling: bool,
    /// Default unbalanced-force ratio for stages run to equilibrium, default 1e-5.
    pub equilibrium_ratio: f64,
    /// Mixed discretisation of the volumetric strain (nodal averaging, after 3DEC), default false.
    pub mixed: bool,
    /// Large-strain formulation, default false (small displacements): zone shape-function gradients and
    /// volumes from the current positions every step with a Jaumann rotation of the stress, and contact
    /// frames turned with the current orientation of their target triangles. Contacts are not searched
    /// again: each sub-contact keeps its target point, so sliding must stay small against the zones.
    pub large_strain: bool,
    /// Damping of free rigid bodies: `kinetic` (default: local damping, and the velocities reset when
    /// the body's kinetic energy passes a peak) or `local` (local damping only).
    pub body_damping: BodyDamping,
    /// How a subdomain has the corner forces of the zones another subdomain owns at its gridpoints:
    /// `auto` (default: `receive` once the ghost zones are 15 % of the owned ones, unless a process has
    /// more subdomains than cores), `compute` or
    /// `receive`. The same bits either way; not compared at a restart.
    pub ghost_zones: GhostZones,
}

/// How the corner forces of ghost zones reach the owned gridpoints they touch (`mechanics.ghost_zones`).
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum GhostZones {
    /// `Receive` when the ghost zones are at least [`GhostZones::RECEIVE_FROM`] of the owned zones over
    /// every subdomain, the discretisation is not mixed and no process runs more subdomains than it
    /// has cores; else `Compute`.
    #[default]
    Auto,
    /// Every subdomain computes its ghost zones again from identical inputs (one message round a step).
    Compute,
    /// The owner of a zone sends the corner forces at other subdomains' gridpoints (a second message
    /// round a step, no ghost zone computed in a mechanical step).
    Receive,
}

impl GhostZones {
    /// Ghost over owned zones from which `auto` receives: the break-even of the projection in
    /// `benches/README.md` (the redundant work against a second message round).
    pub const RECEIVE_FROM: f64 = 0.15;
}

/// How free rigid bodies are damped.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum BodyDamping {
    /// Local damping and kinetic damping (velocity reset at each kinetic-energy peak).
    #[default]
    Kinetic,
    /// Local damping only.
    Local,
}

impl Default for MechanicsSpec {
    fn default() -> Self {
        Self {
            damping: 0.8,
            relaxation_damping: None,
            relaxation_kinetic: false,
            safety: 0.8,
            timestep: None,
            density_scaling: false,
            equilibrium_ratio: 1e-5,
            mixed: false,
            large_strain: false,
            body_damping: BodyDamping::Kinetic,
            ghost_zones: GhostZones::Auto,
        }
    }
}

/// A named selection: exactly one of `box` (gridpoints, rigid-block vertices and boundary faces inside the
/// box), `plane` (the same within `tolerance` of a plane) or `blocks_in_box` (everything of the blocks whose
/// centroid lies in the box).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GroupSpec {
    /// Name referenced by stages and histories.
    pub name: String,
    /// `[xmin, ymin, zmin, xmax, ymax, zmax]` (m).
    #[serde(rename = "box")]
    #[serde(default, deserialize_with = "crate::scenario::fixed::option")]
    pub cuboid: Option<[f64; 6]>,
    /// A plane selection.
    pub plane: Option<PlaneGroupSpec>,
    /// `[xmin, ymin, zmin, xmax, ymax, zmax]` (m) for block centroids.
    #[serde(default, deserialize_with = "crate::scenario::fixed::option")]
    pub blocks_in_box: Option<[f64; 6]>,
    /// Points at `radius` from an axis, within `tolerance`.
    pub cylinder: Option<CylinderGroupSpec>,
    /// A well: the segment `from`–`to` and the fractures it crosses (see [`WellGroupSpec`]).
    pub well: Option<WellGroupSpec>,
}

/// A well through the fractures (`groups.N.well`): the segment from `from` to `to` (m). On every plane
/// of flow-carrying joints it crosses, the flow node nearest the crossing point (within the node's own
/// size, the square root of its area) joins the well, and the well's nodes are merged into one flow node
/// — the wellbore, one pressure along its length (its own flow resistance neglected: a 0.1 m bore over
/// 10 m conducts π r⁴/(8ηL) ≈ 4e-3 m³/(Pa·s), some 10⁷ times a 0.1 mm fracture's b³/12η), whose pipes are
/// those of every fracture at its crossing. An `injection` or `fluid_pressure` on the group enters there,
/// and the network itself shares it among the fractures. The group selects the gridpoints of that node's
/// sub-contacts.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WellGroupSpec {
    /// One end (m).
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub from: [f64; 3],
    /// The other end (m).
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub to: [f64; 3],
}

/// Selection of the points at a distance `radius` from the axis through `center` along `axis`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderGroupSpec {
    /// A point of the axis (m).
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub center: [f64; 3],
    /// Axis direction, default z.
    #[serde(default = "z_axis")]
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub axis: [f64; 3],
    /// Radius (m).
    pub radius: f64,
    /// Distance (m), default 1e-6.
    #[serde(default = "default_tol")]
    pub tolerance: f64,
}

fn z_axis() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

/// Selection within `tolerance` of a plane.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneGroupSpec {
    /// A point of the plane (m).
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub point: [f64; 3],
    /// Its normal.
    #[serde(deserialize_with = "crate::scenario::fixed::array")]
    pub normal: [f64; 3],
    /// Distance (m), default 1e-6.
    #[serde(default = "default_tol")]
    pub tolerance: f64,
}

fn default_tol() -> f64 {
    1e-6
}

/// History quantities.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Area-weighted mean normal displacement of the joint's sub-contacts (m, opening positive).
    JointOpening,
    /// Area-weighted mean normal stress on the joint (Pa, tension positive).
    JointStress,
    /// Area-weighted mean shear displacement magnitude u_s (m).
    JointShear,
    /// Area-weighted mean shear traction magnitude τ (Pa).
    JointShearStress,
    /// Mean displacement component of the group's gridpoints (m); needs `component`.
    Displacement,
    /// Mean temperature of the group's gridpoints (K).
    Temperature,
    /// Simulated time of the thermal steps (s); the `time` column is that of the mechanical steps.
    ThermalTime,
    /// Repetition of the `[[cycles]]` group being run (1, 2, ...; 0 outside any cycle).
    Cycle,
    /// Unbalanced-force ratio (-).
    UnbalancedRatio,
    /// The largest unbalanced force on a free degree of freedom (N): what a servo (`stages.N.servo`)
    /// bounds. The heat one (W) during thermal steps.
    UnbalancedForce,
    /// Where the largest unbalanced force of the last step is: the reference position `component` (m)
    /// of the deformable gridpoint (or the rigid block's reference centroid) that carries it, the lowest
    /// global id among equal forces — the place a model does not settle (a sliver, a loose block).
    UnbalancedAt,
    /// Volume-weighted mean of a stress `component` of the zones in `box` (Pa, tension positive):
    /// `xx`, `yy`, `zz`, `xy`, `yz`, `zx`, `mean` (σ_kk/3), `von_mises`, `max_principal` or
    /// `min_principal` (per zone, then averaged).
    ZoneStress,
    /// The force the held velocity components of the group exert, summed, along `component` (N): a
    /// platen's load. From the forces of the last step.
    Reaction,
    /// Displacement `component` (m) of the gridpoint nearest to `point`.
    PointDisplacement,
    /// Velocity `component` (m/s) of the gridpoint nearest to `point`.
    PointVelocity,
    /// Temperature (K) of the gridpoint nearest to `point`.
    PointTemperature,
    /// Mean centroid displacement `component` (m) of the group's rigid blocks.
    BlockDisplacement,
    /// Mean rotation-vector `component` (rad) of the group's rigid blocks (small rotations).
    BlockRotation,
    /// Number of sub-contacts of the joint (all joints if none) with `flag` set now.
    FailedNow,
    /// Number with `flag` ever set.
    FailedPast,
    /// Fluid pressure (Pa) at the flow node nearest to `point` (reported in `summary.json`).
    FluidPressure,
    /// Hydraulic aperture (m) at the flow node nearest to `point`.
    FluidAperture,
    /// Fluid temperature (K) at the flow node nearest to `point` (`physics::fluid_heat`).
    FluidTemperature,
    /// Volume injected so far (m³), into the group's flow nodes (all without `group`).
    FluidInjected,
    /// Volume out through held-pressure nodes so far (m³), of the group (all without `group`).
    FluidOutflow,
    /// Volume stored in wet nodes since they became wet (m³), of the group (all without `group`).
    FluidStored,
    /// Number of wet flow nodes (of the group; all without `group`).
    WetNodes,
    /// Fracture length (m): the largest distance from `point` of a wet flow node that is not a source
    /// or held node — along `component` (x, y or z) when given, else straight — in the reference
    /// configuration; 0 while no such node is wet.
    FractureLength,
    /// Simulated fluid time of the hydro steps (s).
    FlowTime,
}

impl Quantity {
    /// The unit of the column (SI, as `history.csv` holds it; "" for counts and ratios).
    pub fn unit(self) -> &'static str {
        use Quantity::*;
        match self {
            JointOpening | JointShear | Displacement | PointDisplacement | BlockDisplacement | FluidAperture
            | FractureLength | UnbalancedAt => "m",
            JointStress | JointShearStress | ZoneStress | FluidPressure => "Pa",
            Temperature | PointTemperature | FluidTemperature => "K",
            ThermalTime | FlowTime => "s",
            Reaction | UnbalancedForce => "N",
            PointVelocity => "m/s",
            BlockRotation => "rad",
            FluidInjected | FluidOutflow | FluidStored => "m³",
            Cycle | UnbalancedRatio | FailedNow | FailedPast | WetNodes => "",
        }
    }
}

/// One history column.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct HistorySpec {
    /// Column name.
    pub name: String,
    /// What is recorded.
    pub quantity: Quantity,
    /// Joint definition, for joint quantities.
    pub joint: Option<String>,
    /// Group, for `displacement`.
    pub group: Option<String>,
    /// "x", "y" or "z", for `displacement`.
    pub component: Option<String>,
    /// "tension_load", "tension_soft", "tension_open" or "slip", for `failed_*`.
    pub flag: Option<String>,
    /// A point (m), for `point_*`: the nearest gridpoint is recorded (reported in `summary.json`).
    #[serde(default, deserialize_with = "crate::scenario::fixed::option")]
    pub point: Option<[f64; 3]>,
    /// `[xmin, ymin, zmin, xmax, ymax, zmax]` (m), for `zone_stress`: the zones whose centroid lies in it.
    #[serde(rename = "box")]
    #[serde(default, deserialize_with = "crate::scenario::fixed::option")]
    pub cuboid: Option<[f64; 6]>,
    /// Factor the measured value is multiplied by in `history.csv` (a unit change, or force to stress:
    /// `1/area`), default 1.
    pub scale: Option<f64>,
}
