//! The per-entity columns, declared once: one [`column_set!`] table per entity kind (name, type, unit,
//! flags, physics; see [`columns`](super::columns)). Cutting subdomains out of the [`GlobalState`]
//! (`subdomain.rs`), gathering them back, checkpoints, `state_hash` and halo packing all follow from
//! these tables, and so do the state a run starts from (`init`) and the arrays field frames write
//! (`frame`). Adding a column is one line here (plus a `docs/checkpoint.md` row if checkpointed, a
//! `docs/fields.md` row if written to frames).
//!
//! [`GlobalState`]: super::state::GlobalState

use super::columns::{lanes_of, Entity, Init, ALWAYS, CONST, HALO, HEAT, LARGE, MIXED, SCRATCH, STATE};
use crate::column_set;
use crate::laws::joint::JointState;
use crate::model::geometry::Vec3;

column_set! {
    /// Gridpoint columns.
    pub struct GridpointFields(Entity::Gridpoint) {
        columns {
            /// Position.
            x: Vec3, "m", STATE | HALO, ALWAYS,
                init = Init::Positions;
            /// Velocity at the half step.
            v: Vec3, "m/s", STATE | HALO, ALWAYS, frame = "velocity";
            /// Inertial mass, density-scaled if enabled; 0 for rigid-block vertices.
            mass: f64, "kg", STATE, ALWAYS,
                init = Init::Lumped(|mass, _| mass);
            /// Real mass, for gravity.
            real_mass: f64, "kg", CONST, ALWAYS;
            /// Local rigid body of the gridpoint, or `NONE`.
            body: u32, "-", CONST, ALWAYS;
            /// Bit mask of velocity components held (bit 0 = x).
            fix: u8, "-", STATE, ALWAYS;
            /// Held velocity values for the components in `fix`.
            vfix: Vec3, "m/s", STATE, ALWAYS;
            /// Applied forces from tractions and pressures.
            load: Vec3, "N", STATE, ALWAYS;
            /// Total force of this step.
            force: Vec3, "N", SCRATCH, ALWAYS;
            /// Sum of force magnitudes, for the unbalanced-force ratio.
            scale: f64, "N", SCRATCH, ALWAYS;
            /// Temperature.
            temp: f64, "K", STATE | HALO, ALWAYS, frame = "temperature", init = Init::Temperature;
            /// Lumped heat capacity, capacity-scaled if enabled.
            capacity: f64, "J/K", STATE, ALWAYS,
                init = Init::Lumped(|_, capacity| capacity);
            /// Temperature held (thermal boundary condition).
            tfix: bool, "-", STATE, ALWAYS;
            /// Held temperature.
            tfix_val: f64, "K", STATE, ALWAYS;
            /// Applied heat flow from heat fluxes.
            heat_load: f64, "W", STATE, ALWAYS;
            /// Convection: sum of h·A shares; the flow is `conv_ht − conv_h·T`.
            conv_h: f64, "W/K", STATE, ALWAYS;
            /// Convection: sum of h·A shares times T_ext.
            conv_ht: f64, "W", STATE, ALWAYS;
            /// Temperature at the start of the run (the reference of the heat balance).
            t0: f64, "K", STATE, ALWAYS, init = Init::Temperature;
            /// Heat that entered through the thermal boundary conditions (held temperature, heat flux,
            /// convection) so far.
            heat_bc: f64, "J", STATE, ALWAYS;
            /// Net heat flow of this thermal step.
            heat: f64, "W", SCRATCH, HEAT;
            /// Implicit conduction (`physics::implicit_heat`): the temperature increment of the step;
            /// RKL2 (`physics::rkl_heat`, all the `cg_` columns but `cg_r` are its scratch): `Y_{j−2}`.
            cg_x: f64, "K", SCRATCH, HEAT;
            /// Implicit conduction: the residual heat flow of the linear system.
            cg_r: f64, "W", SCRATCH, HEAT;
            /// Implicit conduction: the search direction (ghosts need it for the product); RKL2: `Y_{j−1}`.
            cg_p: f64, "K", SCRATCH | HALO, HEAT;
            /// Implicit conduction: the system matrix times the search direction; RKL2: `Y_j` (K).
            cg_q: f64, "W", SCRATCH, HEAT;
            /// Implicit conduction: the diagonal of the system matrix (the preconditioner); RKL2: `Δt·M(Y_0)`
            /// (K).
            cg_d: f64, "W/K", SCRATCH, HEAT;
            /// Nodal mean volumetric strain increment (mixed discretisation), or of ΔT.
            ev: f64, "-", SCRATCH | HALO, HEAT | MIXED;
        }
        /// CSR offsets into `zone_csr`.
        zone_start: Vec<u32>,
        /// `zone·4 + corner` entries contributing to each gridpoint, by zone global id.
        zone_csr: Vec<u32>,
        /// The same entries as `zone_csr`, as `slot·4 + corner` into the flattened staging buffers
        /// (`ZoneFields::force`, `ZoneFields::heat`) of the gridpoint's block chunk: the gathers index
        /// them directly instead of recomputing the slot of every entry.
        stage_csr: Vec<u32>,
        /// CSR offsets into `sc_csr`.
        sc_start: Vec<u32>,
        /// `(sub-contact, factor)` entries: the gridpoint receives `factor·force(sub-contact)`.
        sc_csr: Vec<(u32, f64)>,
    }
}

column_set! {
    /// Zone columns.
    pub struct ZoneFields(Entity::Zone) {
        columns {
            /// Local corner gridpoints.
            nodes: [u32; 4], "-", CONST, ALWAYS;
            /// Shape-function gradients of corners 1–3 (corner 0's follows from them, as
            /// `model::tetrahedron` sums it: [`ZoneFields::grads`]; 72 B a zone instead of 96).
            grad: [[f64; 3]; 3], "1/m", CONST, ALWAYS;
            /// Volume.
            volume: f64, "m^3", CONST, ALWAYS;
            /// Stress `[xx, yy, zz, xy, yz, zx]`, tension positive.
            stress: [f64; 6], "Pa", STATE, ALWAYS, frame = "stress",
                init = Init::Centroids(|m, c| lanes_of(&c.iter().map(|c| m.in_situ.at(c)).collect::<Vec<_>>()));
            /// Zone temperature when thermal strains were last applied.
            t_ref: f64, "K", STATE, ALWAYS, init = Init::Temperature;
            /// Strain increments of the mixed discretisation (with it, also ΔT of the thermal strain).
            de: [f64; 6], "-", SCRATCH, MIXED;
        }
        /// Staging buffer of corner forces (N): a ring of `ring` slots for the owned zones of the block
        /// being stepped, then every ghost zone. A piece's zone forces are gathered into its gridpoints
        /// right after they are computed, so the ring needs only to reach from the earliest zone a
        /// piece's gridpoints read to the piece's last (see [`ZoneFields::slot`]).
        force: Vec<[[f64; 3]; 4]>,
        /// Staging buffer of corner heat flows (W), laid out like `force`; allocated in runs with heat.
        heat: Vec<[f64; 4]>,
        /// Slots of the owned zones' ring: a power of two, at least 4 and at least the widest reach of a
        /// piece (`Subdomain::cut_pieces`).
        ring: usize,
    }
}

column_set! {
    /// Sub-contact columns, sorted into batches of one joint definition each.
    pub struct SubContactFields(Entity::SubContact) {
        columns {
            /// Local gridpoint of side a.
            node: u32, "-", CONST, ALWAYS;
            /// Local gridpoints of side b.
            target: [u32; 3], "-", CONST, ALWAYS;
            /// Weights of the targets.
            weight: [f64; 3], "-", CONST, ALWAYS;
            /// Area share.
            area: f64, "m^2", CONST, ALWAYS;
            /// Contact frame `[n, t1, t2]`, n out of side a, in the reference configuration.
            frame: [Vec3; 3], "-", CONST, ALWAYS;
            /// Unit normal of the target triangle (side b) in the reference configuration: with
            /// `mechanics.large_strain` the frame turns by the rotation that takes it to the triangle's
            /// current normal (`physics::contacts::current_frame`).
            tri_n0: Vec3, "-", CONST, LARGE;
            /// Joint definition of each sub-contact.
            joint: u32, "-", CONST, ALWAYS;
            /// Joint history: u_n, s1, s2 (m), sigma_n, tau1, tau2 (Pa), delta_m, u_dil (m), broken, now, past.
            state: JointState, "m|Pa|-", STATE, ALWAYS, init = Init::Model(super::state::initial_joint_states);
            /// Force on side a.
            force: Vec3, "N", SCRATCH, ALWAYS;
            /// Heat flow into side a (conduction across the joint, and from the fluid).
            heat: f64, "W", SCRATCH, HEAT;
            /// Heat flow into side b's points (minus the conduction into a, plus the fluid's share).
            heat_b: f64, "W", SCRATCH, HEAT;
            /// Whether the sub-contact is the primary of its flow node: the fluid exchanges heat with the
            /// rock through it (`physics::fluid_heat`).
            fprimary: bool, "-", CONST, ALWAYS;
            /// Local flow node whose pressure acts on the sub-contact, or `NONE`.
            fnode: u32, "-", CONST, ALWAYS;
        }
        /// `(joint definition, start, end)`: runs of one law.
        batches: Vec<(u32, u32, u32)>,
    }
}

column_set! {
    /// Rigid-body columns.
    pub struct BodyFields(Entity::Body) {
        columns {
            /// Centroid position.
            x: Vec3, "m", STATE, ALWAYS, init = Init::Model(|m| lanes_of(&m.bodies.centroid));
            /// Velocity.
            v: Vec3, "m/s", STATE, ALWAYS;
            /// Angular velocity.
            w: Vec3, "rad/s", STATE, ALWAYS;
            /// Accumulated rotation vector, small-rotation bookkeeping.
            rot: Vec3, "rad", STATE, ALWAYS;
            /// Inertial mass.
            mass: f64, "kg", STATE, ALWAYS, init = Init::Model(|m| lanes_of(&m.bodies.mass));
            /// Real mass, for gravity.
            real_mass: f64, "kg", CONST, ALWAYS;
            /// Inverse inertia tensor, world frame, constant (small rotations).
            inv_inertia: nalgebra::Matrix3<f64>, "1/(kg*m^2)", STATE, ALWAYS, init = Init::Model(|m| {
                let inv = |i: &nalgebra::Matrix3<f64>| i.try_inverse().unwrap_or_else(nalgebra::Matrix3::zeros);
                lanes_of(&m.bodies.inertia.iter().map(inv).collect::<Vec<_>>())
            });
            /// Local gridpoints (vertices) of each body: `gp_range[b].0..gp_range[b].1`.
            gp_range: (u32, u32), "-", CONST, ALWAYS;
            /// Translation components held (bit mask); any held body also has its rotation held.
            fix: u8, "-", STATE, ALWAYS;
            /// Held velocity values.
            vfix: Vec3, "m/s", STATE, ALWAYS;
            /// Kinetic energy after the last step (kinetic damping: a drop resets the body's velocity).
            ke: f64, "J", STATE, ALWAYS;
        }
    }
}

column_set! {
    /// Flow-node columns (`model::flow`, `physics::flow`): owned nodes first, then ghosts — every other
    /// node of the network (each subdomain holds it whole, see `domain::plan`).
    pub struct FlowFields(Entity::FlowNode) {
        columns {
            /// Area (sum of the node's sub-contact shares).
            area: f64, "m^2", CONST, ALWAYS;
            /// Local primary sub-contact (its normal opening gives the aperture); `NONE` for ghosts.
            primary: u32, "-", CONST, ALWAYS;
            /// Fluid pressure.
            p: f64, "Pa", STATE | HALO, ALWAYS, frame = "pressure",
                init = Init::Model(|m| vec![m.fluid.dry_pressure; m.flow.pos.len()]);
            /// Hydraulic aperture of the last flow interval, `b_0 + u_n` clipped to `[b_res, b_max]`.
            b: f64, "m", STATE | HALO, ALWAYS, frame = "aperture", init = Init::Model(|m| {
                let f = &m.fluid;
                vec![f.aperture_zero.clamp(f.residual_aperture, f.max_aperture); m.flow.pos.len()]
            });
            /// 0 dry, 1 wet (full, its pressure evolves), 2 filling at the dry pressure (`physics::flow`).
            wet: u8, "-", STATE | HALO, ALWAYS;
            /// Fluid a filling node holds.
            fill: f64, "m^3", STATE | HALO, ALWAYS;
            /// Injection rate of the node.
            q_src: f64, "m^3/s", STATE, ALWAYS;
            /// Pressure held.
            pfix: bool, "-", STATE, ALWAYS;
            /// Held pressure.
            pfix_val: f64, "Pa", STATE, ALWAYS;
            /// Volume injected into the node so far.
            injected: f64, "m^3", STATE, ALWAYS;
            /// Volume that left through the node while its pressure was held.
            outflow: f64, "m^3", STATE, ALWAYS;
            /// Volume stored since the node became wet: aperture change plus compression `V·Δp/K_w`.
            stored: f64, "m^3", STATE, ALWAYS;
            /// Fluid the node held when it became wet (`area·b`, at the pressure it then took).
            seeded: f64, "m^3", STATE, ALWAYS;
            /// Volume received through its pipes from a well's node so far.
            well_in: f64, "m^3", STATE, ALWAYS;
            /// Volume given through its pipes to a well's node so far.
            well_out: f64, "m^3", STATE, ALWAYS;
            /// Aperture change of this interval times area.
            dv: f64, "m^3", SCRATCH | HALO, ALWAYS;
            /// Net flow into the node of this sub-step (pipes and source).
            q: f64, "m^3/s", SCRATCH, ALWAYS;
            /// Fluid temperature (`physics::fluid_heat`).
            tf: f64, "K", STATE, ALWAYS, frame = "fluid_temperature", init = Init::Temperature;
            /// Temperature of fluid entering at the node: injected, or drawn in at a held pressure.
            t_in: f64, "K", STATE, ALWAYS, init = Init::Temperature;
            /// Fluid content the heat equation carries (its heat is `ρ_f·c_f·mf·tf`).
            mf: f64, "m^3", STATE | HALO, ALWAYS;
            /// Heat (enthalpy from 0 K) that entered at the node: injected, or drawn in at a held pressure.
            heat_in: f64, "J", STATE, ALWAYS;
            /// Heat that left with the fluid at a held pressure.
            heat_out: f64, "J", STATE, ALWAYS;
            /// Fluid volume that entered with `heat_in` (injected, or drawn in at a held pressure).
            v_in: f64, "m^3", STATE, ALWAYS;
            /// Fluid volume that left with `heat_out`.
            v_out: f64, "m^3", STATE, ALWAYS;
            /// Heat the fluid gave to the rock of both faces.
            heat_x: f64, "J", STATE, ALWAYS;
            /// Heat of the content of nodes made wet at once (`seeded`), at their fluid temperature.
            heat_seed: f64, "J", STATE, ALWAYS;
            /// Face temperature of the primary sub-contact's side a at the thermal step's start.
            ta: f64, "K", SCRATCH | HALO, ALWAYS;
            /// Face temperature of the primary sub-contact's side b at the thermal step's start.
            tb: f64, "K", SCRATCH | HALO, ALWAYS;
            /// Fluid–rock exchange coefficient of one face over the last thermal step, `h·A` (0 when none).
            hx: f64, "W/K", SCRATCH, ALWAYS;
        }
        /// CSR offsets into `pipes`, per local node.
        pipe_start: Vec<u32>,
        /// `(local neighbour, geometric factor)` of each node's pipes, by neighbour global id.
        pipes: Vec<(u32, f64)>,
        /// Conductance of each of those pipes over the current flow interval (m³/(Pa·s)), scratch.
        cond: Vec<f64>,
        /// Fluid volume through each of those pipes into its node over the interval (m³), scratch.
        pvol: Vec<f64>,
        /// Whether each of those pipes comes from a well's node into a node that is not one (empty when
        /// the model has no well): what `q_well` sums.
        well_pipe: Vec<bool>,
        /// Whether each local node is a well's (empty when the model has no well): the wellbore
        /// exchanges no heat with the rock, the fractures do.
        is_well: Vec<bool>,
        /// Local nodes in global-id order: the order of every sum over the network that is not a node's
        /// own (dot products of the implicit solve), so that it is the same on every subdomain.
        by_global: Vec<u32>,
        /// Buffers of the implicit flow solve and the fluid heat, kept between calls so that a step
        /// allocates nothing once they have grown to the network's size.
        work: FlowWork,
    }
}

/// Scratch buffers of `physics::flow::implicit_flow_step` and `physics::fluid_heat` (one at a time).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FlowWork {
    /// Node order of a sweep or solve.
    pub order: Vec<u32>,
    /// Whether each node's pressure is an unknown of the implicit solve.
    pub unknown: Vec<bool>,
    /// Per-node values, `n` each.
    pub v: [Vec<f64>; 7],
    /// The implicit solve's matrix over its unknowns alone, rows in `order`: row `r`'s off-diagonal
    /// entries are `start[r]..start[r + 1]` of `col` and `val`.
    pub start: Vec<u32>,
    /// Each off-diagonal entry's column (a row of `order`).
    pub col: Vec<u32>,
    /// Each off-diagonal entry's value `Δt·c_ij` (the matrix holds `−val`).
    pub val: Vec<f64>,
    /// Each node's row in `order`, `u32::MAX` for a node that is not an unknown.
    pub row_of: Vec<u32>,
}

impl FlowWork {
    /// Every per-node buffer cleared to `n` zeros (no allocation once it has held `n`).
    pub fn reset(&mut self, n: usize) {
        for v in &mut self.v {
            v.clear();
            v.resize(n, 0.0);
        }
        self.unknown.clear();
        self.unknown.resize(n, false);
        self.order.clear();
        self.row_of.clear();
        self.row_of.resize(n, u32::MAX);
        for v in [&mut self.start, &mut self.col] {
            v.clear();
        }
        self.val.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::columns::CKPT;

    #[test]
    fn every_hashed_column_is_checkpointed_and_state_is_never_scratch() {
        for s in [
            GridpointFields::COLUMNS,
            ZoneFields::COLUMNS,
            SubContactFields::COLUMNS,
            BodyFields::COLUMNS,
            FlowFields::COLUMNS,
        ] {
            for c in s {
                assert!(!c.has(super::super::columns::HASH) || c.has(CKPT), "{}", c.name);
                assert!(!(c.has(CKPT) && (c.has(SCRATCH) || c.has(CONST))), "{}", c.name);
                assert!(c.has(CKPT) || c.has(SCRATCH) || c.has(CONST), "{}: say what it is", c.name);
                assert!(c.has(CKPT) && c.physics == ALWAYS || !c.has(CKPT), "{}: state is always allocated", c.name);
                assert!(c.lanes <= 16, "{}: the halo packer stages at most 16 lanes", c.name);
                let _ = HEAT;
            }
        }
    }
}
