//! A subdomain: the entities one thread (or rank) owns, the ghosts it reads, and their evolving state,
//! in local indices with the global id of each entity beside it.
//!
//! Layout: owned entities first (`0..n_owned`), ghosts after. The gather lists (`zone_csr`, `sc_csr`) that
//! add zone and sub-contact forces into gridpoints are sorted by the contributing entity's global id, so a
//! gridpoint's force is the same sum in the same order whatever the partition: this is what makes results
//! bitwise independent of the subdomain count. Scratch buffers (`*_force`) are never checkpointed or hashed.

use crate::laws::elastic::Elastic;
use crate::laws::joint::JointState;
use crate::model::geometry::{plane_basis, Vec3};
use crate::model::{JointLaw, Model};

/// Gridpoint columns.
#[derive(Clone, Debug, Default)]
pub struct GridpointFields {
    /// Global id of each local gridpoint.
    pub global: Vec<u32>,
    /// Number of owned gridpoints (the first ones).
    pub n_owned: usize,
    /// Position (m).
    pub x: Vec<Vec3>,
    /// Velocity at the half step (m/s).
    pub v: Vec<Vec3>,
    /// Inertial mass (kg), density-scaled if enabled; 0 for rigid-block vertices.
    pub mass: Vec<f64>,
    /// Real mass (kg), for gravity.
    pub real_mass: Vec<f64>,
    /// Local rigid body of the gridpoint, or `NONE`.
    pub body: Vec<u32>,
    /// Bit mask of velocity components held (bit 0 = x).
    pub fix: Vec<u8>,
    /// Held velocity values (m/s) for the components in `fix`.
    pub vfix: Vec<Vec3>,
    /// Applied forces from tractions and pressures (N).
    pub load: Vec<Vec3>,
    /// Scratch: total force of this step (N).
    pub force: Vec<Vec3>,
    /// Scratch: sum of force magnitudes, for the unbalanced-force ratio (N).
    pub scale: Vec<f64>,
    /// Temperature (K).
    pub temp: Vec<f64>,
    /// Lumped heat capacity (J/K), capacity-scaled if enabled.
    pub capacity: Vec<f64>,
    /// Temperature held (thermal boundary condition).
    pub tfix: Vec<bool>,
    /// Held temperature (K).
    pub tfix_val: Vec<f64>,
    /// Applied heat flow from heat fluxes (W).
    pub heat_load: Vec<f64>,
    /// Convection: Σ h·A share (W/K); the flow is `conv_ht − conv_h·T`.
    pub conv_h: Vec<f64>,
    /// Convection: Σ h·A share·T_ext (W).
    pub conv_ht: Vec<f64>,
    /// Scratch: net heat flow of this thermal step (W).
    pub heat: Vec<f64>,
    /// Scratch: nodal mean volumetric strain increment (mixed discretisation).
    pub ev: Vec<f64>,
    /// CSR offsets into `zone_csr`.
    pub zone_start: Vec<u32>,
    /// `zone·4 + corner` entries contributing to each gridpoint, by zone global id.
    pub zone_csr: Vec<u32>,
    /// CSR offsets into `sc_csr`.
    pub sc_start: Vec<u32>,
    /// `(sub-contact, factor)` entries: the gridpoint receives `factor·force(sub-contact)`.
    pub sc_csr: Vec<(u32, f64)>,
}

/// Zone columns.
#[derive(Clone, Debug, Default)]
pub struct ZoneFields {
    /// Global id.
    pub global: Vec<u32>,
    /// Number owned.
    pub n_owned: usize,
    /// Local corner gridpoints.
    pub nodes: Vec<[u32; 4]>,
    /// Shape-function gradients (1/m).
    pub grad: Vec<[[f64; 3]; 4]>,
    /// Volume (m³).
    pub volume: Vec<f64>,
    /// Stress `[xx, yy, zz, xy, yz, zx]` (Pa, tension positive).
    pub stress: Vec<[f64; 6]>,
    /// Zone temperature (K) when thermal strains were last applied.
    pub t_ref: Vec<f64>,
    /// Scratch: corner heat flows (W).
    pub heat: Vec<[f64; 4]>,
    /// Scratch: strain increments (mixed discretisation).
    pub de: Vec<[f64; 6]>,
    /// Scratch: corner forces (N).
    pub force: Vec<[[f64; 3]; 4]>,
}

/// Sub-contact columns, sorted into batches of one joint definition each.
#[derive(Clone, Debug, Default)]
pub struct SubContactFields {
    /// Global id.
    pub global: Vec<u32>,
    /// Number owned.
    pub n_owned: usize,
    /// Local gridpoint of side a.
    pub node: Vec<u32>,
    /// Local gridpoints of side b.
    pub target: Vec<[u32; 3]>,
    /// Weights of the targets.
    pub weight: Vec<[f64; 3]>,
    /// Area share (m²).
    pub area: Vec<f64>,
    /// Contact frame `[n, t1, t2]`, n out of side a.
    pub frame: Vec<[Vec3; 3]>,
    /// Joint definition of each sub-contact.
    pub joint: Vec<u32>,
    /// Joint history.
    pub state: Vec<JointState>,
    /// Scratch: force on side a (N).
    pub force: Vec<Vec3>,
    /// Scratch: heat flow into side a (W).
    pub heat: Vec<f64>,
    /// `(joint definition, start, end)`: runs of one law.
    pub batches: Vec<(u32, u32, u32)>,
}

/// Rigid-body columns.
#[derive(Clone, Debug, Default)]
pub struct BodyFields {
    /// Global id.
    pub global: Vec<u32>,
    /// Number owned.
    pub n_owned: usize,
    /// Centroid position (m).
    pub x: Vec<Vec3>,
    /// Velocity (m/s).
    pub v: Vec<Vec3>,
    /// Angular velocity (rad/s).
    pub w: Vec<Vec3>,
    /// Accumulated rotation vector (rad), small-rotation bookkeeping.
    pub rot: Vec<Vec3>,
    /// Inertial mass (kg).
    pub mass: Vec<f64>,
    /// Real mass (kg), for gravity.
    pub real_mass: Vec<f64>,
    /// Inverse inertia tensor (1/(kg·m²)), world frame, constant (small rotations).
    pub inv_inertia: Vec<nalgebra::Matrix3<f64>>,
    /// Local gridpoints (vertices) of each body: `gp_range[b].0..gp_range[b].1`.
    pub gp_range: Vec<(u32, u32)>,
    /// Translation components held (bit mask); any held body also has its rotation held.
    pub fix: Vec<u8>,
    /// Held velocity values.
    pub vfix: Vec<Vec3>,
}

/// Constant settings of the mechanical step.
#[derive(Clone, Debug)]
pub struct MechSettings {
    /// Local damping coefficient.
    pub damping: f64,
    /// Time step (s).
    pub dt: f64,
    /// Gravity (m/s²).
    pub gravity: Vec3,
    /// Rock elasticity.
    pub elastic: Elastic,
    /// Thermal properties of the rock.
    pub thermal: crate::model::ThermalRock,
    /// Thermal time step (s), set at the start of each thermal stage.
    pub dt_th: f64,
    /// Mixed discretisation of the volumetric strain.
    pub mixed: bool,
}

/// One subdomain.
#[derive(Clone, Debug)]
pub struct Subdomain {
    /// Subdomain index.
    pub id: u32,
    /// Gridpoints.
    pub gp: GridpointFields,
    /// Zones.
    pub zones: ZoneFields,
    /// Sub-contacts.
    pub sc: SubContactFields,
    /// Rigid bodies.
    pub bodies: BodyFields,
    /// Joint laws by definition index.
    pub laws: Vec<JointLaw>,
    /// Joint heat conductances by definition index (W/(m²·K)).
    pub conductance: Vec<f64>,
    /// Simulated time of the thermal steps (s).
    pub thermal_time: f64,
    /// Step settings.
    pub settings: MechSettings,
    /// Steps taken.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// Wall time per stage (scratch).
    pub timers: crate::physics::StageTimes,
    /// Owned work in block order: `(zones, gridpoints)` local ranges of one block each. A block's zones
    /// act only on its own gridpoints, so each chunk's zone forces can be gathered while still in cache.
    pub chunks: Vec<(std::ops::Range<usize>, std::ops::Range<usize>)>,
}

/// Merges the owned zones and owned gridpoints, both sorted by block, into per-block ranges.
fn block_chunks(
    nz: usize,
    ng: usize,
    zb: impl Fn(usize) -> u32,
    gb: impl Fn(usize) -> u32,
) -> Vec<(std::ops::Range<usize>, std::ops::Range<usize>)> {
    let mut out = Vec::new();
    let (mut z, mut g) = (0usize, 0usize);
    while z < nz || g < ng {
        let b = match (z < nz, g < ng) {
            (true, true) => zb(z).min(gb(g)),
            (true, false) => zb(z),
            _ => gb(g),
        };
        let (z0, g0) = (z, g);
        while z < nz && zb(z) == b {
            z += 1;
        }
        while g < ng && gb(g) == b {
            g += 1;
        }
        out.push((z0..z, g0..g));
    }
    out
}

/// The complete evolving state in global-id order, independent of any partition: what a subdomain is
/// cut from, what a checkpoint stores and what a restart repartitions.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GlobalState {
    /// Steps taken.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// Time step (s).
    pub dt: f64,
    /// Gridpoint positions (m).
    pub gp_x: Vec<Vec3>,
    /// Gridpoint velocities (m/s).
    pub gp_v: Vec<Vec3>,
    /// Inertial masses (kg).
    pub gp_mass: Vec<f64>,
    /// Held components.
    pub gp_fix: Vec<u8>,
    /// Held values (m/s).
    pub gp_vfix: Vec<Vec3>,
    /// Applied loads (N).
    pub gp_load: Vec<Vec3>,
    /// Zone stresses (Pa).
    pub zone_stress: Vec<[f64; 6]>,
    /// Gridpoint temperatures (K).
    pub gp_temp: Vec<f64>,
    /// Heat capacities (J/K), capacity-scaled if enabled.
    pub gp_capacity: Vec<f64>,
    /// Zone reference temperatures of the thermal strain (K).
    pub zone_tref: Vec<f64>,
    /// Simulated time of the thermal steps (s).
    pub thermal_time: f64,
    /// Joint states of sub-contacts.
    pub sc_state: Vec<JointState>,
    /// Rigid-body centroids (m).
    pub body_x: Vec<Vec3>,
    /// Rigid-body velocities (m/s).
    pub body_v: Vec<Vec3>,
    /// Angular velocities (rad/s).
    pub body_w: Vec<Vec3>,
    /// Rotation vectors (rad).
    pub body_rot: Vec<Vec3>,
    /// Inertial masses (kg).
    pub body_mass: Vec<f64>,
    /// Inverse inertia (world frame).
    pub body_inv_inertia: Vec<nalgebra::Matrix3<f64>>,
    /// Held translation components.
    pub body_fix: Vec<u8>,
    /// Held values (m/s).
    pub body_vfix: Vec<Vec3>,
}

impl GlobalState {
    /// The state before the first step: reference positions, at rest, real masses, nothing held.
    pub fn initial(model: &Model, t0: f64) -> Self {
        let ng = model.gridpoints.pos.len();
        let nb = model.bodies.block.len();
        GlobalState {
            step: 0,
            time: 0.0,
            dt: 0.0,
            gp_x: model.gridpoints.pos.clone(),
            gp_v: vec![Vec3::zeros(); ng],
            gp_mass: model.gridpoints.mass.clone(),
            gp_fix: vec![0; ng],
            gp_vfix: vec![Vec3::zeros(); ng],
            gp_load: vec![Vec3::zeros(); ng],
            zone_stress: vec![[0.0; 6]; model.zones.nodes.len()],
            gp_temp: vec![t0; ng],
            gp_capacity: model.gridpoints.capacity.clone(),
            zone_tref: vec![t0; model.zones.nodes.len()],
            thermal_time: 0.0,
            sc_state: vec![JointState::default(); model.subcontacts.node.len()],
            body_x: model.bodies.centroid.clone(),
            body_v: vec![Vec3::zeros(); nb],
            body_w: vec![Vec3::zeros(); nb],
            body_rot: vec![Vec3::zeros(); nb],
            body_mass: model.bodies.mass.clone(),
            body_inv_inertia: model
                .bodies
                .inertia
                .iter()
                .map(|i| i.try_inverse().unwrap_or_else(nalgebra::Matrix3::zeros))
                .collect(),
            body_fix: vec![0; nb],
            body_vfix: vec![Vec3::zeros(); nb],
        }
    }

    /// Collects the owned entities of all subdomains back into global order.
    pub fn gather(model: &Model, subs: &[&Subdomain]) -> Self {
        let parts: Vec<OwnedState> = subs.iter().map(|s| s.owned_state()).collect();
        Self::from_parts(model, &parts)
    }

    /// Assembles the global state from the owned parts of all subdomains.
    pub fn from_parts(model: &Model, parts: &[OwnedState]) -> Self {
        let mut g = GlobalState::initial(model, 0.0);
        if let Some(first) = parts.first() {
            g.step = first.step;
            g.time = first.time;
            g.dt = first.dt;
            g.thermal_time = first.thermal_time;
        }
        for p in parts {
            for (k, &i) in p.gp.iter().enumerate() {
                let i = i as usize;
                g.gp_x[i] = p.gp_x[k];
                g.gp_v[i] = p.gp_v[k];
                g.gp_mass[i] = p.gp_mass[k];
                g.gp_fix[i] = p.gp_fix[k];
                g.gp_vfix[i] = p.gp_vfix[k];
                g.gp_load[i] = p.gp_load[k];
                g.gp_temp[i] = p.gp_temp[k];
                g.gp_capacity[i] = p.gp_capacity[k];
            }
            for (k, &i) in p.zones.iter().enumerate() {
                g.zone_stress[i as usize] = p.zone_stress[k];
                g.zone_tref[i as usize] = p.zone_tref[k];
            }
            for (k, &i) in p.sc.iter().enumerate() {
                g.sc_state[i as usize] = p.sc_state[k];
            }
            for (k, &i) in p.bodies.iter().enumerate() {
                let i = i as usize;
                g.body_x[i] = p.body_x[k];
                g.body_v[i] = p.body_v[k];
                g.body_w[i] = p.body_w[k];
                g.body_rot[i] = p.body_rot[k];
                g.body_mass[i] = p.body_mass[k];
                g.body_inv_inertia[i] = p.body_inv_inertia[k];
                g.body_fix[i] = p.body_fix[k];
                g.body_vfix[i] = p.body_vfix[k];
            }
        }
        g
    }
}

/// The owned part of one subdomain's state, keyed by global ids: what a subdomain sends to the writer of
/// a checkpoint.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OwnedState {
    /// Steps taken.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// Time step (s).
    pub dt: f64,
    /// Gridpoint global ids.
    pub gp: Vec<u32>,
    /// Positions.
    pub gp_x: Vec<Vec3>,
    /// Velocities.
    pub gp_v: Vec<Vec3>,
    /// Inertial masses.
    pub gp_mass: Vec<f64>,
    /// Held components.
    pub gp_fix: Vec<u8>,
    /// Held values.
    pub gp_vfix: Vec<Vec3>,
    /// Loads.
    pub gp_load: Vec<Vec3>,
    /// Temperatures.
    pub gp_temp: Vec<f64>,
    /// Heat capacities.
    pub gp_capacity: Vec<f64>,
    /// Zone global ids.
    pub zones: Vec<u32>,
    /// Stresses.
    pub zone_stress: Vec<[f64; 6]>,
    /// Zone reference temperatures.
    pub zone_tref: Vec<f64>,
    /// Thermal time (s).
    pub thermal_time: f64,
    /// Sub-contact global ids.
    pub sc: Vec<u32>,
    /// Joint states.
    pub sc_state: Vec<JointState>,
    /// Body global ids.
    pub bodies: Vec<u32>,
    /// Centroids.
    pub body_x: Vec<Vec3>,
    /// Velocities.
    pub body_v: Vec<Vec3>,
    /// Angular velocities.
    pub body_w: Vec<Vec3>,
    /// Rotations.
    pub body_rot: Vec<Vec3>,
    /// Inertial masses.
    pub body_mass: Vec<f64>,
    /// Inverse inertia.
    pub body_inv_inertia: Vec<nalgebra::Matrix3<f64>>,
    /// Held components.
    pub body_fix: Vec<u8>,
    /// Held values.
    pub body_vfix: Vec<Vec3>,
}

/// The global ids a subdomain holds; each list sorted, owned and ghost lists disjoint.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Lists {
    /// Owned gridpoints.
    pub owned_gp: Vec<u32>,
    /// Ghost gridpoints.
    pub ghost_gp: Vec<u32>,
    /// Owned zones.
    pub owned_zones: Vec<u32>,
    /// Zones computed here but owned elsewhere.
    pub ghost_zones: Vec<u32>,
    /// Owned sub-contacts.
    pub owned_sc: Vec<u32>,
    /// Sub-contacts computed here but owned elsewhere.
    pub ghost_sc: Vec<u32>,
    /// Owned rigid bodies.
    pub owned_bodies: Vec<u32>,
}

impl Lists {
    /// Everything owned: the model as one subdomain.
    pub fn whole(model: &Model) -> Self {
        Lists {
            owned_gp: (0..model.gridpoints.pos.len() as u32).collect(),
            owned_zones: (0..model.zones.nodes.len() as u32).collect(),
            owned_sc: (0..model.subcontacts.node.len() as u32).collect(),
            owned_bodies: (0..model.bodies.block.len() as u32).collect(),
            ..Default::default()
        }
    }
}

impl Subdomain {
    /// Cuts subdomain `id` holding `lists` out of the global `state`. Local order: owned entities by
    /// global id, then ghosts by global id (sub-contacts: by joint definition, then global id, within
    /// each of the two ranges). Gather lists are sorted by the contributor's global id.
    pub fn assemble(model: &Model, state: &GlobalState, lists: &Lists, id: u32, damping: f64) -> Subdomain {
        let gp_ids: Vec<u32> = lists.owned_gp.iter().chain(&lists.ghost_gp).copied().collect();
        let mut local_gp = std::collections::HashMap::with_capacity(gp_ids.len());
        for (l, &g) in gp_ids.iter().enumerate() {
            local_gp.insert(g, l as u32);
        }
        let lg = |g: u32| -> u32 { local_gp.get(&g).copied().unwrap_or(u32::MAX) };
        let ng = gp_ids.len();
        let body_of_block = &model.blocks.body;
        let mut local_body = std::collections::HashMap::new();
        for (l, &b) in lists.owned_bodies.iter().enumerate() {
            local_body.insert(b, l as u32);
        }
        let mut gp = GridpointFields {
            global: gp_ids.clone(),
            n_owned: lists.owned_gp.len(),
            x: gp_ids.iter().map(|&g| state.gp_x[g as usize]).collect(),
            v: gp_ids.iter().map(|&g| state.gp_v[g as usize]).collect(),
            mass: gp_ids.iter().map(|&g| state.gp_mass[g as usize]).collect(),
            real_mass: gp_ids.iter().map(|&g| model.gridpoints.mass[g as usize]).collect(),
            body: gp_ids
                .iter()
                .map(|&g| {
                    let b = body_of_block[model.gridpoints.block[g as usize] as usize];
                    if b == crate::model::NONE {
                        crate::model::NONE
                    } else {
                        local_body.get(&b).copied().unwrap_or(crate::model::NONE - 1)
                    }
                })
                .collect(),
            fix: gp_ids.iter().map(|&g| state.gp_fix[g as usize]).collect(),
            vfix: gp_ids.iter().map(|&g| state.gp_vfix[g as usize]).collect(),
            load: gp_ids.iter().map(|&g| state.gp_load[g as usize]).collect(),
            force: vec![Vec3::zeros(); ng],
            scale: vec![0.0; ng],
            temp: gp_ids.iter().map(|&g| state.gp_temp[g as usize]).collect(),
            capacity: gp_ids.iter().map(|&g| state.gp_capacity[g as usize]).collect(),
            tfix: vec![false; ng],
            tfix_val: vec![0.0; ng],
            heat_load: vec![0.0; ng],
            conv_h: vec![0.0; ng],
            conv_ht: vec![0.0; ng],
            heat: vec![0.0; ng],
            ev: vec![0.0; ng],
            ..Default::default()
        };
        let zone_ids: Vec<u32> = lists.owned_zones.iter().chain(&lists.ghost_zones).copied().collect();
        let zones = ZoneFields {
            global: zone_ids.clone(),
            n_owned: lists.owned_zones.len(),
            nodes: zone_ids.iter().map(|&z| model.zones.nodes[z as usize].map(lg)).collect(),
            grad: zone_ids.iter().map(|&z| model.zones.grad[z as usize]).collect(),
            volume: zone_ids.iter().map(|&z| model.zones.volume[z as usize]).collect(),
            stress: zone_ids.iter().map(|&z| state.zone_stress[z as usize]).collect(),
            force: vec![[[0.0; 3]; 4]; zone_ids.len()],
            t_ref: zone_ids.iter().map(|&z| state.zone_tref[z as usize]).collect(),
            heat: vec![[0.0; 4]; zone_ids.len()],
            de: vec![[0.0; 6]; zone_ids.len()],
        };
        let ms = &model.subcontacts;
        let joint_of = |s: u32| model.contacts.joint[ms.contact[s as usize] as usize];
        let mut owned_sc = lists.owned_sc.clone();
        owned_sc.sort_by_key(|&s| (joint_of(s), s));
        let mut ghost_sc = lists.ghost_sc.clone();
        ghost_sc.sort_by_key(|&s| (joint_of(s), s));
        let mut sc = SubContactFields { n_owned: owned_sc.len(), ..Default::default() };
        for &s in owned_sc.iter().chain(&ghost_sc) {
            let k = s as usize;
            let c = ms.contact[k] as usize;
            let n = model.contacts.normal[c];
            let (t1, t2) = plane_basis(&n);
            sc.global.push(s);
            sc.node.push(lg(ms.node[k]));
            sc.target.push(ms.target[k].map(lg));
            sc.weight.push(ms.weight[k]);
            sc.area.push(ms.area[k]);
            sc.frame.push([n, t1, t2]);
            sc.joint.push(model.contacts.joint[c]);
            sc.state.push(state.sc_state[k]);
        }
        sc.force = vec![Vec3::zeros(); sc.global.len()];
        sc.heat = vec![0.0; sc.global.len()];
        let mut k = 0;
        while k < sc.joint.len() {
            let j = sc.joint[k];
            let mut e = k + 1;
            while e < sc.joint.len() && sc.joint[e] == j && (e < sc.n_owned) == (k < sc.n_owned) {
                e += 1;
            }
            sc.batches.push((j, k as u32, e as u32));
            k = e;
        }
        // Gather lists for owned gridpoints, sorted by the contributor's global id.
        let n_owned = gp.n_owned;
        let mut zc: Vec<Vec<(u32, u32)>> = vec![Vec::new(); n_owned];
        for (z, n) in zones.nodes.iter().enumerate() {
            for (c, &g) in n.iter().enumerate() {
                if (g as usize) < n_owned {
                    zc[g as usize].push((zones.global[z], (z * 4 + c) as u32));
                }
            }
        }
        let mut scc: Vec<Vec<(u32, u32, f64)>> = vec![Vec::new(); n_owned];
        for i in 0..sc.node.len() {
            let gid = sc.global[i];
            if (sc.node[i] as usize) < n_owned {
                scc[sc.node[i] as usize].push((gid, i as u32, 1.0));
            }
            for t in 0..3 {
                let g = sc.target[i][t] as usize;
                if sc.weight[i][t] != 0.0 && g < n_owned {
                    scc[g].push((gid, i as u32, -sc.weight[i][t]));
                }
            }
        }
        gp.zone_start.push(0);
        gp.sc_start.push(0);
        for g in 0..n_owned {
            let mut l = std::mem::take(&mut zc[g]);
            l.sort_unstable();
            gp.zone_csr.extend(l.iter().map(|e| e.1));
            gp.zone_start.push(gp.zone_csr.len() as u32);
            let mut s = std::mem::take(&mut scc[g]);
            s.sort_by(|a, b| a.0.cmp(&b.0).then(a.2.total_cmp(&b.2)));
            gp.sc_csr.extend(s.iter().map(|e| (e.1, e.2)));
            gp.sc_start.push(gp.sc_csr.len() as u32);
        }
        let block_of_zone = |l: usize| model.zones.block[zones.global[l] as usize];
        let block_of_gp = |l: usize| model.gridpoints.block[gp.global[l] as usize];
        let chunks = block_chunks(zones.n_owned, gp.n_owned, block_of_zone, block_of_gp);
        let nb = lists.owned_bodies.len();
        let mut bodies = BodyFields { global: lists.owned_bodies.clone(), n_owned: nb, ..Default::default() };
        for &b in &lists.owned_bodies {
            let i = b as usize;
            let blk = model.bodies.block[i] as usize;
            bodies.x.push(state.body_x[i]);
            bodies.v.push(state.body_v[i]);
            bodies.w.push(state.body_w[i]);
            bodies.rot.push(state.body_rot[i]);
            bodies.mass.push(state.body_mass[i]);
            bodies.real_mass.push(model.bodies.mass[i]);
            bodies.inv_inertia.push(state.body_inv_inertia[i]);
            let (s0, s1) = (model.blocks.gp_start[blk], model.blocks.gp_start[blk + 1]);
            // A body's vertices are owned with it and contiguous in global order, so also locally.
            bodies.gp_range.push((lg(s0), lg(s0) + (s1 - s0)));
            bodies.fix.push(state.body_fix[i]);
            bodies.vfix.push(state.body_vfix[i]);
        }
        Subdomain {
            id,
            gp,
            zones,
            sc,
            bodies,
            laws: model.joints.iter().map(|j| j.law).collect(),
            conductance: model.joints.iter().map(|j| j.conductance).collect(),
            thermal_time: state.thermal_time,
            settings: MechSettings {
                damping,
                dt: state.dt,
                gravity: model.gravity,
                elastic: model.elastic,
                thermal: model.thermal,
                dt_th: 0.0,
                mixed: false,
            },
            step: state.step,
            time: state.time,
            timers: Default::default(),
            chunks,
        }
    }

    /// A copy of the owned part of the state (allocates: for checkpoints, not for steps).
    pub fn owned_state(&self) -> OwnedState {
        let (g, z, c, b) = (self.gp.n_owned, self.zones.n_owned, self.sc.n_owned, self.bodies.n_owned);
        OwnedState {
            step: self.step,
            time: self.time,
            dt: self.settings.dt,
            gp: self.gp.global[..g].to_vec(),
            gp_x: self.gp.x[..g].to_vec(),
            gp_v: self.gp.v[..g].to_vec(),
            gp_mass: self.gp.mass[..g].to_vec(),
            gp_fix: self.gp.fix[..g].to_vec(),
            gp_vfix: self.gp.vfix[..g].to_vec(),
            gp_load: self.gp.load[..g].to_vec(),
            gp_temp: self.gp.temp[..g].to_vec(),
            gp_capacity: self.gp.capacity[..g].to_vec(),
            zones: self.zones.global[..z].to_vec(),
            zone_stress: self.zones.stress[..z].to_vec(),
            zone_tref: self.zones.t_ref[..z].to_vec(),
            thermal_time: self.thermal_time,
            sc: self.sc.global[..c].to_vec(),
            sc_state: self.sc.state[..c].to_vec(),
            bodies: self.bodies.global[..b].to_vec(),
            body_x: self.bodies.x[..b].to_vec(),
            body_v: self.bodies.v[..b].to_vec(),
            body_w: self.bodies.w[..b].to_vec(),
            body_rot: self.bodies.rot[..b].to_vec(),
            body_mass: self.bodies.mass[..b].to_vec(),
            body_inv_inertia: self.bodies.inv_inertia[..b].to_vec(),
            body_fix: self.bodies.fix[..b].to_vec(),
            body_vfix: self.bodies.vfix[..b].to_vec(),
        }
    }

    /// Local index of every global gridpoint id held here (`u32::MAX` where absent).
    pub fn gridpoint_lookup(&self, n_global: usize) -> Vec<u32> {
        let mut v = vec![u32::MAX; n_global];
        for (l, &g) in self.gp.global.iter().enumerate() {
            v[g as usize] = l as u32;
        }
        v
    }
}
