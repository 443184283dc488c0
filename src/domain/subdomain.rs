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
    /// Step settings.
    pub settings: MechSettings,
    /// Steps taken.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// Wall time per stage (scratch).
    pub timers: crate::physics::StageTimes,
}

impl Subdomain {
    /// The whole model as one subdomain (every entity owned, no ghosts). The time step is filled in by
    /// [`crate::physics::timestep`].
    pub fn whole(model: &Model, damping: f64) -> Subdomain {
        let ng = model.gridpoints.pos.len();
        let nz = model.zones.nodes.len();
        let nb = model.bodies.block.len();
        let mut gp = GridpointFields {
            global: (0..ng as u32).collect(),
            n_owned: ng,
            x: model.gridpoints.pos.clone(),
            v: vec![Vec3::zeros(); ng],
            mass: model.gridpoints.mass.clone(),
            real_mass: model.gridpoints.mass.clone(),
            body: model
                .gridpoints
                .block
                .iter()
                .map(|&b| model.blocks.body[b as usize])
                .collect(),
            fix: vec![0; ng],
            vfix: vec![Vec3::zeros(); ng],
            load: vec![Vec3::zeros(); ng],
            force: vec![Vec3::zeros(); ng],
            scale: vec![0.0; ng],
            ..Default::default()
        };
        let zones = ZoneFields {
            global: (0..nz as u32).collect(),
            n_owned: nz,
            nodes: model.zones.nodes.clone(),
            grad: model.zones.grad.clone(),
            volume: model.zones.volume.clone(),
            stress: vec![[0.0; 6]; nz],
            force: vec![[[0.0; 3]; 4]; nz],
        };
        // Sub-contacts in batches of one joint definition; global ids keep the model's order.
        let ms = &model.subcontacts;
        let mut order: Vec<u32> = (0..ms.node.len() as u32).collect();
        order.sort_by_key(|&s| (model.contacts.joint[ms.contact[s as usize] as usize], s));
        let mut sc = SubContactFields {
            n_owned: order.len(),
            ..Default::default()
        };
        for &s in &order {
            let s = s as usize;
            let c = ms.contact[s] as usize;
            let n = model.contacts.normal[c];
            let (t1, t2) = plane_basis(&n);
            sc.global.push(s as u32);
            sc.node.push(ms.node[s]);
            sc.target.push(ms.target[s]);
            sc.weight.push(ms.weight[s]);
            sc.area.push(ms.area[s]);
            sc.frame.push([n, t1, t2]);
            sc.joint.push(model.contacts.joint[c]);
        }
        sc.state = vec![JointState::default(); order.len()];
        sc.force = vec![Vec3::zeros(); order.len()];
        let mut k = 0;
        while k < sc.joint.len() {
            let j = sc.joint[k];
            let mut e = k;
            while e < sc.joint.len() && sc.joint[e] == j {
                e += 1;
            }
            sc.batches.push((j, k as u32, e as u32));
            k = e;
        }
        // Gather lists, sorted by the contributor's global id.
        let mut zc: Vec<Vec<u32>> = vec![Vec::new(); ng];
        for (z, n) in zones.nodes.iter().enumerate() {
            for (c, &g) in n.iter().enumerate() {
                zc[g as usize].push((z * 4 + c) as u32);
            }
        }
        let mut scc: Vec<Vec<(u32, u32, f64)>> = vec![Vec::new(); ng];
        for i in 0..sc.node.len() {
            let gid = sc.global[i];
            scc[sc.node[i] as usize].push((gid, i as u32, 1.0));
            for t in 0..3 {
                if sc.weight[i][t] != 0.0 {
                    scc[sc.target[i][t] as usize].push((gid, i as u32, -sc.weight[i][t]));
                }
            }
        }
        gp.zone_start.push(0);
        gp.sc_start.push(0);
        for g in 0..ng {
            // Zone ids are global ids here; keep the sort for when they are not.
            let mut l = std::mem::take(&mut zc[g]);
            l.sort_by_key(|&e| (zones.global[(e / 4) as usize], e % 4));
            gp.zone_csr.extend_from_slice(&l);
            gp.zone_start.push(gp.zone_csr.len() as u32);
            let mut s = std::mem::take(&mut scc[g]);
            s.sort_by(|a, b| a.0.cmp(&b.0).then(a.2.total_cmp(&b.2)));
            gp.sc_csr.extend(s.iter().map(|e| (e.1, e.2)));
            gp.sc_start.push(gp.sc_csr.len() as u32);
        }
        let mut bodies = BodyFields {
            global: (0..nb as u32).collect(),
            n_owned: nb,
            ..Default::default()
        };
        for b in 0..nb {
            let blk = model.bodies.block[b] as usize;
            bodies.x.push(model.bodies.centroid[b]);
            bodies.v.push(Vec3::zeros());
            bodies.w.push(Vec3::zeros());
            bodies.rot.push(Vec3::zeros());
            bodies.mass.push(model.bodies.mass[b]);
            bodies.real_mass.push(model.bodies.mass[b]);
            bodies.inv_inertia.push(
                model.bodies.inertia[b]
                    .try_inverse()
                    .unwrap_or_else(nalgebra::Matrix3::zeros),
            );
            bodies
                .gp_range
                .push((model.blocks.gp_start[blk], model.blocks.gp_start[blk + 1]));
            bodies.fix.push(0);
            bodies.vfix.push(Vec3::zeros());
        }
        Subdomain {
            id: 0,
            gp,
            zones,
            sc,
            bodies,
            laws: model.joints.iter().map(|j| j.law).collect(),
            settings: MechSettings {
                damping,
                dt: 0.0,
                gravity: model.gravity,
                elastic: model.elastic,
            },
            step: 0,
            time: 0.0,
            timers: Default::default(),
        }
    }
}
