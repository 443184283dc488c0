//! The stages of a scenario: `[[stages]]` (what each steps, its end condition, the boundary conditions and
//! joint properties it changes), `[[cycles]]`, and the schedule as run (stages with cycles repeated).

use super::Scenario;
use serde::{Deserialize, Serialize};

/// A group of consecutive stages, `first` to `last` (by name, in file order), run `repeat` times in a
/// row; the `cycle` history quantity and the stage summaries count the repetitions from 1.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CycleSpec {
    /// Name of the group's first stage.
    pub first: String,
    /// Name of the group's last stage (the same as `first` for a single stage).
    pub last: String,
    /// Number of repetitions, >= 1.
    pub repeat: u64,
}

/// One entry of the schedule as run: a stage, and its repetition within a `[[cycles]]` group (0 when
/// it is in none).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ScheduleEntry {
    /// Index into `stages`.
    pub stage: usize,
    /// Repetition, from 1; 0 outside any cycle.
    pub cycle: u64,
}

impl Scenario {
    /// The schedule as run: every stage in file order, the stages of each `[[cycles]]` group repeated
    /// (the scenario must have been validated).
    pub fn schedule(&self) -> Vec<ScheduleEntry> {
        let index = |n: &str| self.stages.iter().position(|s| s.name == n);
        let mut out = Vec::new();
        let mut i = 0;
        while i < self.stages.len() {
            let group = self.cycles.iter().find_map(|c| match (index(&c.first), index(&c.last)) {
                (Some(f), Some(l)) if f == i && l >= f => Some((l, c.repeat)),
                _ => None,
            });
            match group {
                Some((last, repeat)) => {
                    for cycle in 1..=repeat {
                        out.extend((i..=last).map(|stage| ScheduleEntry { stage, cycle }));
                    }
                    i = last + 1;
                }
                None => {
                    out.push(ScheduleEntry { stage: i, cycle: 0 });
                    i += 1;
                }
            }
        }
        out
    }
}

/// One stage of the schedule.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct StageSpec {
    /// Name, written in the `stage` column of `history.csv`.
    pub name: String,
    /// Run this many steps. Exclusive with `until` and `duration`.
    pub steps: Option<u64>,
    /// Run for this long (s): thermal stages in thermal time, their step shortened so that a whole number
    /// of steps lands on it; mechanical stages in mechanical time (`ceil(duration/dt)` steps; not with
    /// density scaling, whose time is fictitious). Exclusive with `steps` and `until`.
    pub duration: Option<f64>,
    /// `"equilibrium"`: run until the unbalanced-force ratio is below `ratio`.
    pub until: Option<Until>,
    /// Ratio for `until = "equilibrium"`, default `mechanics.equilibrium_ratio`.
    pub ratio: Option<f64>,
    /// Step limit for `until`, default 1 000 000. Reaching it above the ratio prints a warning, and by
    /// `on_limit` the run stops there (exit code 3) or goes on.
    pub max_steps: Option<u64>,
    /// `until` stages: what happens when the stage reaches `max_steps` without its ratio: `"stop"` (the
    /// default: the run ends after this stage with every output and its stage-end checkpoint written,
    /// `summary.json` `stopped_at` names it, and `granite run` exits with code 3) or `"continue"` (the
    /// schedule goes on; the warning and `stages[].ended_by = "max_steps"` stay).
    pub on_limit: Option<OnLimit>,
    /// Record a history row every this many steps (≥ 1), default 1; the stage's last step is always recorded.
    #[serde(default = "super::one")]
    pub record_every: u64,
    /// Boundary conditions changed at the start of this stage (they persist into later stages).
    #[serde(default)]
    pub apply: Vec<ApplySpec>,
    /// Joint properties changed at the start of this stage (strength reduction, weakening by a fluid);
    /// they persist into later stages.
    #[serde(default)]
    pub joints: Vec<JointChangeSpec>,
    /// `mechanical` (default): mechanical steps; `thermal`: thermal steps (their own time step), with
    /// the mechanics relaxed to equilibrium under the thermal strains at the end (and every
    /// `relax_every` thermal steps).
    #[serde(default)]
    pub kind: StageKind,
    /// Thermal stages: relax the mechanics every this many thermal steps (default: only at the end).
    pub relax_every: Option<u64>,
    /// Thermal stages: relax the mechanics whenever some zone's temperature has changed by this much (K)
    /// since its thermal strain was last applied: a schedule set by the heating itself, the same on any
    /// zoning (where `relax_every` counts steps, whose length falls with the zone size squared).
    pub relax_temperature: Option<f64>,
    /// Thermal stages: unbalanced-force ratio of each relaxation, default `mechanics.equilibrium_ratio`.
    pub relax_ratio: Option<f64>,
    /// Thermal stages: step limit of each relaxation, default 1 000 000.
    pub relax_max_steps: Option<u64>,
    /// Thermal stages: `false` to skip the mechanical relaxation.
    #[serde(default = "yes")]
    pub relax: bool,
    /// Thermal stages: enter each relaxation's thermal strain in this many equal increments, each relaxed
    /// to equilibrium (default: automatic, so that no zone's thermal stress changes by more than a tenth
    /// of the smallest tensile strength of the joints per increment; at most 1000).
    pub thermal_increments: Option<u64>,
    /// Hydro stages: the fluid time each step advances (s): one mechanical step, then flow sub-steps
    /// (each within the stable flow step) over this interval. Required for `kind = "hydro"`.
    pub flow_interval: Option<f64>,
    /// Mechanical stages: a servo-controlled platen ([`ServoSpec`]); `steps` is then the stage's step
    /// limit, and the stage ends earlier when the platen has travelled to `servo.displacement`.
    pub servo: Option<ServoSpec>,
}

/// A platen driven by a servo (`stages.N.servo`): the velocity of one component of a group's gridpoints
/// (and rigid bodies), held like a `velocity` condition, is set each step from the largest unbalanced
/// force of the step before, so that a test can follow its post-peak branch quasi-statically (PFC and
/// 3DEC users bound the unbalanced force of such a loading too). With the speed fraction `s ∈ [0, 1]` (0
/// at the stage start), the largest unbalanced force `F` on a free component after step n
/// (a maximum over every subdomain: the same on any split) and the bound `F_t`:
///
/// `s ← clamp(s + gain·(1 − F/F_t), 0, 1)`, the held velocity `s·velocity`.
///
/// Below the bound the platen accelerates by at most `gain·velocity` a step; above it, it brakes in
/// proportion to the excess (at F = 10 F_t by nine times that), and stops while a failure runs on. An
/// absolute force, not the unbalanced-force ratio: a model at rest or barely loaded has a ratio near 1
/// whatever the platen's speed, so a servo on the ratio never starts. The history quantity
/// `unbalanced_force` shows what a loading at a known quasi-static rate has, to choose `force` from. `s`
/// is state: a checkpoint holds it (`servo_speed`), and so is the stage's largest load (`servo_peak`), what
/// `drop_to` ends the stage against. At the stage's end the component stays held, at rest.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ServoSpec {
    /// The group the servo drives (its gridpoints and rigid bodies).
    pub group: String,
    /// The component it drives: "x", "y" or "z".
    pub component: String,
    /// The fastest platen velocity (m/s; per step with density scaling), its sign the direction.
    pub velocity: f64,
    /// The bound on the largest unbalanced force (N) the servo keeps the model under.
    pub force: f64,
    /// The stage ends when the group's mean displacement along `component`, from the model's reference
    /// positions, reaches this (m, the sign of `velocity`).
    pub displacement: f64,
    /// The speed fraction's largest rise a step (default 1e-3: from rest to full speed in 1 000 steps).
    pub gain: Option<f64>,
    /// A post-peak end, as laboratories stop a test past its peak: the stage ends once the platen's load
    /// (the group's reaction along `component`, positive against the platen's motion) has fallen below
    /// this fraction (0 to 1) of the largest load of the stage so far, that largest above `drop_above`.
    pub drop_to: Option<f64>,
    /// The load (N) the stage's largest must pass before `drop_to` can end it: above the start's noise,
    /// below the expected peak. Required with `drop_to`.
    pub drop_above: Option<f64>,
}

impl ServoSpec {
    /// The default `gain`.
    pub const GAIN: f64 = 1e-3;

    /// The component's index (0, 1, 2); the spec must have been validated.
    pub fn axis(&self) -> usize {
        match self.component.as_str() {
            "x" => 0,
            "y" => 1,
            _ => 2,
        }
    }
}

pub(super) fn yes() -> bool {
    true
}

/// New values for properties of a named joint definition, from a stage on. Derived values (u_p, u_c, the
/// default k_n) are resolved again from the changed definition.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JointChangeSpec {
    /// The joint definition.
    pub name: String,
    /// Normal stiffness (Pa/m).
    pub kn: Option<f64>,
    /// Shear stiffness (Pa/m).
    pub ks: Option<f64>,
    /// Tensile strength (Pa).
    pub tension: Option<f64>,
    /// Peak cohesion (Pa).
    pub cohesion: Option<f64>,
    /// Peak friction angle (degrees).
    pub friction: Option<f64>,
    /// Residual cohesion (Pa).
    pub cohesion_res: Option<f64>,
    /// Residual friction angle (degrees).
    pub friction_res: Option<f64>,
    /// Dilation angle (degrees).
    pub dilation: Option<f64>,
}

impl JointChangeSpec {
    /// The keys this change gives, with their values (each a key of every law, `laws::joint::spec`).
    pub fn values(&self) -> impl Iterator<Item = (&'static str, f64)> {
        [
            ("kn", self.kn),
            ("ks", self.ks),
            ("tension", self.tension),
            ("cohesion", self.cohesion),
            ("friction", self.friction),
            ("cohesion_res", self.cohesion_res),
            ("friction_res", self.friction_res),
            ("dilation", self.dilation),
        ]
        .into_iter()
        .filter_map(|(k, v)| v.map(|v| (k, v)))
    }
}

/// What a stage steps.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum StageKind {
    /// Mechanical steps.
    #[default]
    Mechanical,
    /// Thermal steps, then mechanical relaxation.
    Thermal,
    /// Coupled hydro-mechanical steps: a mechanical step with the fluid pressure on the joints, then
    /// the flow over `flow_interval` (`physics::flow`). `duration` is in fluid time.
    Hydro,
}

/// What a kind of stage takes and does, for validation and for the run: every kind says each in one
/// exhaustive `match` ([`StageKind::rules`]), so a new kind is asked for all of them by the compiler.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct KindRules {
    /// The `until` it stops on.
    pub until: Until,
    /// It conducts heat: needs `rock.conductivity` and `rock.heat_capacity`, allocates the heat columns.
    pub conducts: bool,
    /// It relaxes the mechanics between its steps: takes `relax_*` and `thermal_increments`.
    pub relaxes: bool,
    /// It runs the fluid over an interval each step: needs `flow_interval` and a joint that carries fluid.
    pub flows: bool,
    /// Its boundary conditions may ramp (`apply.N.ramp`).
    pub ramps: bool,
    /// Its `duration` is mechanical time (refused with density scaling, whose time is fictitious).
    pub mechanical_time: bool,
    /// It may drive a platen by a servo (`servo`).
    pub servo: bool,
}

impl StageKind {
    /// The rules of this kind.
    pub fn rules(self) -> KindRules {
        match self {
            StageKind::Mechanical => KindRules {
                until: Until::Equilibrium,
                conducts: false,
                relaxes: false,
                flows: false,
                ramps: true,
                mechanical_time: true,
                servo: true,
            },
            StageKind::Thermal => KindRules {
                until: Until::Steady,
                conducts: true,
                relaxes: true,
                flows: false,
                ramps: false,
                mechanical_time: false,
                servo: false,
            },
            StageKind::Hydro => KindRules {
                until: Until::Equilibrium,
                conducts: false,
                relaxes: false,
                flows: true,
                ramps: false,
                mechanical_time: false,
                servo: false,
            },
        }
    }
}

/// Stage end condition.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Until {
    /// Unbalanced-force ratio below the limit (mechanical stages).
    Equilibrium,
    /// Unbalanced-heat ratio below the limit (thermal stages): the largest net heat flow into a free
    /// gridpoint over the mean of the summed magnitudes of the heat flows at each gridpoint.
    Steady,
}

/// What an `until` stage that reaches its step limit does (`stages.N.on_limit`).
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum OnLimit {
    /// End the run after the stage (exit code 3).
    #[default]
    Stop,
    /// Go on with the schedule.
    Continue,
}

/// Boundary condition kinds.
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum ApplyKind {
    /// Velocity components fixed at zero (`components`, default all).
    Fixed,
    /// Velocity components prescribed (`x`, `y`, `z` in m/s; at least one).
    Velocity,
    /// Remove fixed/velocity conditions from `components` (default all), and the group's traction and
    /// pressure.
    Free,
    /// Traction `value = [tx, ty, tz]` (Pa) on the group's boundary faces.
    Traction,
    /// Pressure `value = p` (Pa, compressive, along the inward normal) on the group's boundary faces.
    Pressure,
    /// The traction of the run's in-situ stress field on the group's boundary faces, `σ(x)·n` (no
    /// `value`): what holds `model.initial_stress` and `model.in_situ` on a face left free to move.
    /// It is the group's traction (a later `traction` replaces it, `free` removes it).
    #[serde(rename = "in_situ")]
    InSitu,
    /// Temperature held at `value` (K) on the group's gridpoints.
    Temperature,
    /// Heat flux `value` (W/m², into the rock) on the group's boundary faces.
    #[serde(rename = "heat_flux")]
    HeatFlux,
    /// Convection `h·(T_ext − T)` on the group's boundary faces: `h` (W/(m²·K)), `value` = T_ext (K).
    Convection,
    /// Remove the thermal conditions (held temperature, flux, convection) of the group.
    Insulated,
    /// Fluid injected at `value` (m³/s, ≥ 0) into the flow nodes of the group's gridpoints, shared by
    /// node area; 0 shuts in. Those nodes are wet from then on (the well). `temperature` (K): of the
    /// injected fluid.
    Injection,
    /// Fluid pressure held at `value` (Pa) at the flow nodes of the group's gridpoints (wet).
    #[serde(rename = "fluid_pressure")]
    FluidPressure,
    /// Release the held fluid pressure and the injection of the group's flow nodes.
    #[serde(rename = "fluid_free")]
    FluidFree,
}

/// A boundary condition on a group.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ApplySpec {
    /// Group name.
    pub group: String,
    /// What to apply.
    pub kind: ApplyKind,
    /// Components for `fixed` / `free`: any of "x", "y", "z".
    pub components: Option<Vec<String>>,
    /// Prescribed x velocity (m/s).
    pub x: Option<f64>,
    /// Prescribed y velocity (m/s).
    pub y: Option<f64>,
    /// Prescribed z velocity (m/s).
    pub z: Option<f64>,
    /// Traction vector (Pa), pressure (Pa), temperature (K), heat flux (W/m²) or external temperature (K).
    pub value: Option<toml::Value>,
    /// Convection coefficient (W/(m²·K)).
    pub h: Option<f64>,
    /// `traction` and `pressure`: rise linearly from the group's previous load to this one over this
    /// many steps of the stage (≥ 1; mechanical stages), instead of at once.
    pub ramp: Option<u64>,
    /// `injection` and `fluid_pressure`: temperature (K) of the fluid that enters there (injected, or
    /// drawn in at the held pressure); default: what it was (at first the initial temperature).
    pub temperature: Option<f64>,
    /// `free`: also set the released velocity components to zero (default false: they keep the velocity
    /// they had, as a released body keeps its momentum).
    pub stop: Option<bool>,
}
