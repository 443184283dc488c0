//! A subdomain: the entities one thread (or rank) owns, the ghosts it reads, and their evolving state,
//! in local indices with the global id of each entity beside it.
//!
//! Layout: owned entities first (`0..n_owned`), ghosts after. The gather lists (`zone_csr`, `sc_csr`) that
//! add zone and sub-contact forces into gridpoints are sorted by the contributing entity's global id, so a
//! gridpoint's force is the same sum in the same order whatever the partition: this is what makes results
//! bitwise independent of the subdomain count.
//!
//! Every per-entity array is declared once in the column tables of [`fields`](super::fields); cutting a
//! subdomain out of the [`GlobalState`], gathering it back, checkpoints, `state_hash` and halo packing all
//! follow from those tables.

use super::columns::{ColumnSet, Entity, Rows, CKPT, HEAT, LARGE, MIXED, SCRATCH};
pub use super::fields::{BodyFields, FlowFields, GridpointFields, SubContactFields, ZoneFields};
pub use super::state::{GlobalState, OwnedState};
use crate::laws::elastic::Elastic;
use crate::laws::joint::JointLaw;
use crate::model::geometry::{plane_basis, Vec3};
use crate::model::Model;

/// Constant settings of the steps, from the model (the one road by which physics reads settings).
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
    /// Large-strain formulation (`mechanics.large_strain`): zone gradients and volumes from the current
    /// positions with a Jaumann rotation of the stress, contact frames turned with their target triangles.
    pub large_strain: bool,
    /// Kinetic damping of free rigid bodies (`mechanics.body_damping = "kinetic"`).
    pub kinetic_bodies: bool,
    /// The fluid in the joints and its solver (`[flow]`, `Model::fluid`).
    pub fluid: crate::scenario::FlowSpec,
    /// The thermal solver (`[thermal]`, `Model::heat_solver`): safety factor, capacity scaling.
    pub heat_solver: crate::scenario::ThermalSpec,
    /// Time a second exchange round every mechanical step (`granite bench --second-round`).
    pub second_round: bool,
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
    /// Flow nodes.
    pub flow: FlowFields,
    /// Simulated fluid time of the hydro steps (s).
    pub flow_time: f64,
    /// Joint laws by definition index.
    pub laws: Vec<JointLaw>,
    /// Largest of k_n, k_s of each joint definition over the run (stages may change them), for the
    /// stable step (Pa/m).
    pub joint_k_max: Vec<f64>,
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
    /// Physics whose columns are allocated ([`HEAT`], [`MIXED`], [`LARGE`]).
    pub physics: u8,
    /// Wall time per stage (scratch).
    pub timers: crate::domain::timers::StageTimes,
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

/// The five column sets of a state or subdomain, in [`Entity::ALL`] order.
#[macro_export]
#[doc(hidden)]
macro_rules! column_sets {
    ($s:expr) => {
        [&$s.gp as &dyn ColumnSet, &$s.zones, &$s.sc, &$s.bodies, &$s.flow]
    };
}
/// Mutable access to the set of one entity kind.
#[macro_export]
#[doc(hidden)]
macro_rules! column_set_mut {
    ($s:expr, $e:expr) => {
        match $e {
            Entity::Gridpoint => &mut $s.gp as &mut dyn ColumnSet,
            Entity::Zone => &mut $s.zones,
            Entity::SubContact => &mut $s.sc,
            Entity::Body => &mut $s.bodies,
            Entity::FlowNode => &mut $s.flow,
        }
    };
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
    /// Owned flow nodes.
    pub owned_fn: Vec<u32>,
    /// Flow nodes read here but owned elsewhere.
    pub ghost_fn: Vec<u32>,
}

impl Lists {
    /// Everything owned: the model as one subdomain.
    pub fn whole(model: &Model) -> Self {
        Lists {
            owned_gp: (0..model.gridpoints.pos.len() as u32).collect(),
            owned_zones: (0..model.zones.nodes.len() as u32).collect(),
            owned_sc: (0..model.subcontacts.node.len() as u32).collect(),
            owned_bodies: (0..model.bodies.block.len() as u32).collect(),
            owned_fn: (0..model.flow.pos.len() as u32).collect(),
            ..Default::default()
        }
    }
}

/// Local index of global id `g` in a list that is sorted in its owned part and in its ghost part.
fn local_in(global: &[u32], n_owned: usize, g: u32) -> Option<usize> {
    let (own, ghost) = global.split_at(n_owned.min(global.len()));
    own.binary_search(&g).ok().or_else(|| ghost.binary_search(&g).ok().map(|k| n_owned + k))
}

impl ZoneFields {
    /// Where zone `k`'s corner forces are staged while the block chunk starting at owned zone
    /// `chunk_start` is stepped: owned zones relative to their chunk, ghost zones after `chunk_cap`.
    #[inline(always)]
    pub fn slot(&self, k: usize, chunk_start: usize) -> usize {
        if k < self.n_owned {
            k - chunk_start
        } else {
            self.chunk_cap + (k - self.n_owned)
        }
    }
}

impl GridpointFields {
    /// Local index of global gridpoint `g`, if held here (owned or ghost; binary search).
    pub fn local(&self, g: u32) -> Option<usize> {
        local_in(&self.global, self.n_owned, g)
    }
}

impl FlowFields {
    /// Local index of global flow node `n`, if held here (owned or ghost; binary search).
    pub fn local(&self, n: u32) -> Option<usize> {
        local_in(&self.global, self.n_owned, n)
    }
}

impl Subdomain {
    /// The column sets, in [`Entity::ALL`] order.
    pub fn sets(&self) -> [&dyn ColumnSet; 5] {
        crate::column_sets!(self)
    }
    /// The set of one kind.
    pub fn set_mut(&mut self, e: Entity) -> &mut dyn ColumnSet {
        crate::column_set_mut!(self, e)
    }

    /// Cuts subdomain `id` holding `lists` out of the global `state`: [`Subdomain::skeleton`], then the
    /// checkpointed columns copied from `state`.
    pub fn assemble(
        model: &Model,
        state: &GlobalState,
        lists: &Lists,
        id: u32,
        damping: f64,
        physics: u8,
    ) -> Subdomain {
        let mut sub = Self::skeleton(model, state, lists, id, damping, physics);
        for (e, src) in Entity::ALL.into_iter().zip(state.sets()) {
            let dst = sub.set_mut(e);
            let ids = dst.global().to_vec();
            for (k, c) in dst.infos().iter().enumerate() {
                if c.has(CKPT) {
                    dst.column_mut(k).cut_from(src.column(k), Rows::Ids(&ids));
                }
            }
        }
        sub
    }

    /// Moves the global `state` into `subs` (skeletons of one decomposition): column by column, each
    /// global column released as soon as every subdomain has its rows, so that at most one column is
    /// held twice.
    pub fn distribute(mut state: GlobalState, subs: &mut [Subdomain]) {
        for e in Entity::ALL {
            let n = state.set_mut(e).infos().len();
            for k in 0..n {
                let src = state.set_mut(e);
                if !src.infos()[k].has(CKPT) {
                    continue;
                }
                for sub in subs.iter_mut() {
                    let dst = sub.set_mut(e);
                    let ids = dst.global().to_vec();
                    dst.column_mut(k).cut_from(src.column(k), Rows::Ids(&ids));
                }
                src.column_mut(k).reset(0);
            }
        }
    }

    /// Subdomain `id` holding `lists`, without its checkpointed columns (see [`Subdomain::distribute`]):
    /// global ids, constants built from the model, scratch of the physics `physics` ([`HEAT`], [`MIXED`], [`LARGE`])
    /// allocated zeroed, gather lists, block chunks, and the clocks of `state`. Local order: owned
    /// entities by global id, then ghosts by global id (sub-contacts: by joint definition, then global
    /// id, within each of the two ranges). Gather lists are sorted by the contributor's global id.
    pub fn skeleton(
        model: &Model,
        state: &GlobalState,
        lists: &Lists,
        id: u32,
        damping: f64,
        physics: u8,
    ) -> Subdomain {
        let gp_ids: Vec<u32> = lists.owned_gp.iter().chain(&lists.ghost_gp).copied().collect();
        let n_owned_gp = lists.owned_gp.len();
        let lg = |g: u32| -> u32 { local_in(&gp_ids, n_owned_gp, g).map(|l| l as u32).unwrap_or(u32::MAX) };
        let body_of_block = &model.blocks.body;
        let local_body = |b: u32| lists.owned_bodies.binary_search(&b).ok().map(|l| l as u32);
        let mut gp = GridpointFields {
            real_mass: gp_ids.iter().map(|&g| model.gridpoints.mass[g as usize]).collect(),
            body: gp_ids
                .iter()
                .map(|&g| {
                    let b = body_of_block[model.gridpoints.block[g as usize] as usize];
                    if b == crate::model::NONE {
                        crate::model::NONE
                    } else {
                        local_body(b).unwrap_or(crate::model::NONE - 1)
                    }
                })
                .collect(),
            ..Default::default()
        };
        let zone_ids: Vec<u32> = lists.owned_zones.iter().chain(&lists.ghost_zones).copied().collect();
        let mut zones = ZoneFields {
            nodes: zone_ids.iter().map(|&z| model.zones.nodes[z as usize].map(lg)).collect(),
            grad: zone_ids.iter().map(|&z| model.zones.grad(z as usize, &model.gridpoints.pos)).collect(),
            volume: zone_ids.iter().map(|&z| model.zones.volume[z as usize]).collect(),
            ..Default::default()
        };
        let ms = &model.subcontacts;
        let joint_of = |s: u32| model.contacts.joint[ms.contact[s as usize] as usize];
        let mut owned_sc = lists.owned_sc.clone();
        owned_sc.sort_by_key(|&s| (joint_of(s), s));
        let mut ghost_sc = lists.ghost_sc.clone();
        ghost_sc.sort_by_key(|&s| (joint_of(s), s));
        let mut sc = SubContactFields::default();
        for &s in owned_sc.iter().chain(&ghost_sc) {
            let k = s as usize;
            let c = ms.contact[k] as usize;
            let n = model.contacts.normal[c];
            let (t1, t2) = plane_basis(&n);
            sc.node.push(lg(ms.node[k]));
            sc.target.push(ms.target[k].map(lg));
            sc.weight.push(ms.weight[k]);
            sc.area.push(ms.area[k]);
            sc.frame.push([n, t1, t2]);
            if physics & LARGE != 0 {
                sc.tri_n0.push(crate::model::geometry::triangle_normal(&model.gridpoints.pos, ms.target[k]));
            }
            sc.joint.push(model.contacts.joint[c]);
        }
        let sc_ids: Vec<u32> = owned_sc.iter().chain(&ghost_sc).copied().collect();
        let mut bodies = BodyFields::default();
        for &b in &lists.owned_bodies {
            let i = b as usize;
            let blk = model.bodies.block[i] as usize;
            bodies.real_mass.push(model.bodies.mass[i]);
            let (s0, s1) = (model.blocks.gp_start[blk], model.blocks.gp_start[blk + 1]);
            // A body's vertices are owned with it and contiguous in global order, so also locally.
            bodies.gp_range.push((lg(s0), lg(s0) + (s1 - s0)));
        }
        // Flow nodes: owned then ghosts, each range by global id; the owned nodes' pipes as a CSR list
        // by neighbour global id; each held sub-contact's node.
        let net = &model.flow;
        let fn_ids: Vec<u32> = lists.owned_fn.iter().chain(&lists.ghost_fn).copied().collect();
        let n_owned_fn = lists.owned_fn.len();
        let lf = |n: u32| local_in(&fn_ids, n_owned_fn, n).map(|l| l as u32).unwrap_or(crate::model::NONE);
        let mut sc_local: Vec<(u32, u32)> = sc_ids.iter().enumerate().map(|(l, &g)| (g, l as u32)).collect();
        sc_local.sort_unstable();
        let sc_of =
            |g: u32| sc_local.binary_search_by_key(&g, |e| e.0).map(|k| sc_local[k].1).unwrap_or(crate::model::NONE);
        let mut flow = FlowFields {
            area: fn_ids.iter().map(|&n| net.area[n as usize]).collect(),
            primary: fn_ids
                .iter()
                .enumerate()
                .map(|(l, &n)| if l < n_owned_fn { sc_of(net.primary[n as usize]) } else { crate::model::NONE })
                .collect(),
            ..Default::default()
        };
        flow.pipe_start.push(0);
        for &n in lists.owned_fn.iter().chain(&lists.ghost_fn) {
            let (a, b) = (net.adj_start[n as usize] as usize, net.adj_start[n as usize + 1] as usize);
            flow.pipes.extend(net.adj[a..b].iter().map(|&(m, g)| (lf(m), g)));
            flow.pipe_start.push(flow.pipes.len() as u32);
        }
        flow.cond = vec![0.0; flow.pipes.len()];
        flow.pvol = vec![0.0; flow.pipes.len()];
        sc.fprimary = sc_ids
            .iter()
            .map(|&k| match net.of_sub.get(k as usize) {
                Some(&n) if n != crate::model::NONE => net.primary[n as usize] == k,
                _ => false,
            })
            .collect();
        sc.fnode = sc_ids
            .iter()
            .map(|&k| match net.of_sub.get(k as usize) {
                Some(&n) if n != crate::model::NONE => lf(n),
                _ => crate::model::NONE,
            })
            .collect();
        flow.by_global = (0..fn_ids.len() as u32).collect();
        flow.by_global.sort_unstable_by_key(|&l| fn_ids[l as usize]);
        flow.set_global(fn_ids, n_owned_fn);
        gp.set_global(gp_ids, n_owned_gp);
        zones.set_global(zone_ids, lists.owned_zones.len());
        sc.set_global(sc_ids, owned_sc.len());
        bodies.set_global(lists.owned_bodies.clone(), lists.owned_bodies.len());
        let mut sub = Subdomain {
            id,
            gp,
            zones,
            sc,
            bodies,
            flow,
            flow_time: state.flow_time,
            laws: model.joints.iter().map(|j| j.law).collect(),
            joint_k_max: (0..model.joints.len())
                .map(|j| {
                    let law = &model.joints[j].law;
                    let later =
                        model.stage_laws.iter().flatten().filter(|c| c.0 as usize == j).map(|c| c.1.kn().max(c.1.ks()));
                    // The fluid in a flow-carrying joint is a further normal spring of K_w/b per area.
                    let fluid = if model.joints[j].flow {
                        model.fluid.bulk_modulus / model.fluid.residual_aperture
                    } else {
                        0.0
                    };
                    later.fold(law.kn().max(law.ks()), f64::max) + fluid
                })
                .collect(),
            conductance: model.joints.iter().map(|j| j.conductance).collect(),
            thermal_time: state.thermal_time,
            settings: MechSettings {
                damping,
                dt: state.dt,
                gravity: model.gravity,
                elastic: model.elastic,
                thermal: model.thermal,
                dt_th: state.dt_th,
                mixed: physics & MIXED != 0,
                large_strain: physics & LARGE != 0,
                kinetic_bodies: true,
                fluid: model.fluid,
                heat_solver: model.heat_solver,
                second_round: false,
            },
            step: state.step,
            time: state.time,
            physics,
            timers: Default::default(),
            chunks: Vec::new(),
        };
        // Scratch zeroed, for every declared column of the physics in use.
        for e in Entity::ALL {
            let dst = sub.set_mut(e);
            let n = dst.global().len();
            for (k, c) in dst.infos().iter().enumerate() {
                if c.has(SCRATCH) {
                    dst.column_mut(k).reset(if c.allocated(physics) { n } else { 0 });
                }
            }
        }
        let sc = &mut sub.sc;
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
        // Gather lists for owned gridpoints, sorted by the contributor's global id: counted, filled in
        // local order, then each gridpoint's short list sorted in place (no per-gridpoint allocation).
        let (gp, zones, sc) = (&mut sub.gp, &sub.zones, &sub.sc);
        let n_owned = gp.n_owned;
        let owned = |g: u32| (g as usize) < n_owned;
        let mut zone_start = vec![0u32; n_owned + 1];
        for n in &zones.nodes {
            for &g in n.iter().filter(|&&g| owned(g)) {
                zone_start[g as usize + 1] += 1;
            }
        }
        let mut sc_start = vec![0u32; n_owned + 1];
        for i in 0..sc.node.len() {
            if owned(sc.node[i]) {
                sc_start[sc.node[i] as usize + 1] += 1;
            }
            for t in 0..3 {
                if sc.weight[i][t] != 0.0 && owned(sc.target[i][t]) {
                    sc_start[sc.target[i][t] as usize + 1] += 1;
                }
            }
        }
        for g in 0..n_owned {
            zone_start[g + 1] += zone_start[g];
            sc_start[g + 1] += sc_start[g];
        }
        let mut cursor: Vec<u32> = zone_start[..n_owned].to_vec();
        let mut zone_csr = vec![0u32; zone_start[n_owned] as usize];
        for (z, n) in zones.nodes.iter().enumerate() {
            for (c, &g) in n.iter().enumerate().filter(|(_, &g)| owned(g)) {
                zone_csr[cursor[g as usize] as usize] = (z * 4 + c) as u32;
                cursor[g as usize] += 1;
            }
        }
        cursor.copy_from_slice(&sc_start[..n_owned]);
        let mut sc_csr = vec![(0u32, 0.0f64); sc_start[n_owned] as usize];
        for i in 0..sc.node.len() {
            let mut put = |g: u32, f: f64| {
                sc_csr[cursor[g as usize] as usize] = (i as u32, f);
                cursor[g as usize] += 1;
            };
            if owned(sc.node[i]) {
                put(sc.node[i], 1.0);
            }
            for t in 0..3 {
                if sc.weight[i][t] != 0.0 && owned(sc.target[i][t]) {
                    put(sc.target[i][t], -sc.weight[i][t]);
                }
            }
        }
        drop(cursor);
        for g in 0..n_owned {
            let (a, b) = (zone_start[g] as usize, zone_start[g + 1] as usize);
            zone_csr[a..b].sort_unstable_by_key(|&e| (zones.global[(e / 4) as usize], e));
            let (a, b) = (sc_start[g] as usize, sc_start[g + 1] as usize);
            sc_csr[a..b]
                .sort_by(|x, y| sc.global[x.0 as usize].cmp(&sc.global[y.0 as usize]).then(x.1.total_cmp(&y.1)));
        }
        (gp.zone_start, gp.zone_csr, gp.sc_start, gp.sc_csr) = (zone_start, zone_csr, sc_start, sc_csr);
        let block_of_zone = |l: usize| model.zones.block[zones.global[l] as usize];
        let block_of_gp = |l: usize| model.gridpoints.block[gp.global[l] as usize];
        sub.chunks = block_chunks(zones.n_owned, gp.n_owned, block_of_zone, block_of_gp);
        let zones = &mut sub.zones;
        zones.chunk_cap = sub.chunks.iter().map(|c| c.0.len()).max().unwrap_or(0);
        let staged = zones.chunk_cap + zones.global.len() - zones.n_owned;
        zones.force = vec![[[0.0; 3]; 4]; staged];
        zones.heat = if physics & HEAT != 0 { vec![[0.0; 4]; staged] } else { Vec::new() };
        let gp = &mut sub.gp;
        let mut stage_csr = vec![0u32; gp.zone_csr.len()];
        for (zr, gr) in &sub.chunks {
            let entries = gp.zone_start[gr.start] as usize..gp.zone_start[gr.end] as usize;
            for i in entries {
                let e = gp.zone_csr[i];
                stage_csr[i] = (zones.slot((e / 4) as usize, zr.start) * 4) as u32 + e % 4;
            }
        }
        gp.stage_csr = stage_csr;
        sub
    }

    /// The clocks alone (a state with no rows).
    pub fn clocks(&self) -> GlobalState {
        GlobalState {
            step: self.step,
            time: self.time,
            dt: self.settings.dt,
            dt_th: self.settings.dt_th,
            thermal_time: self.thermal_time,
            flow_time: self.flow_time,
            ..Default::default()
        }
    }

    /// A copy of the owned part of the state (allocates: for checkpoints, not for steps).
    pub fn owned_state(&self) -> OwnedState {
        let mut o = self.clocks();
        for (e, src) in Entity::ALL.into_iter().zip(self.sets()) {
            let dst = o.set_mut(e);
            let n = src.n_owned();
            dst.set_global(src.global()[..n].to_vec(), n);
            for (k, c) in src.infos().iter().enumerate() {
                if c.has(CKPT) {
                    dst.column_mut(k).cut_from(src.column(k), Rows::Prefix(n));
                }
            }
        }
        o
    }

    /// Frees everything but the checkpointed columns and the global ids (constants, scratch, gather
    /// lists): a finished subdomain about to be gathered into the global state.
    pub fn release(&mut self) {
        for e in Entity::ALL {
            let set = self.set_mut(e);
            for (k, c) in set.infos().iter().enumerate() {
                if !c.has(CKPT) {
                    set.column_mut(k).reset(0);
                }
            }
        }
        let gp = &mut self.gp;
        (gp.zone_start, gp.zone_csr, gp.stage_csr, gp.sc_start, gp.sc_csr) = Default::default();
        self.zones.force = Vec::new();
        self.zones.heat = Vec::new();
        (self.flow.pipe_start, self.flow.pipes, self.flow.cond, self.flow.pvol, self.flow.by_global) =
            Default::default();
        self.flow.work = Default::default();
        self.chunks = Vec::new();
    }

    /// Local index of global gridpoint `g`, if held here (owned or ghost).
    pub fn local_gridpoint(&self, g: u32) -> Option<usize> {
        self.gp.local(g)
    }

    /// Local index of global rigid body `b`, if owned here.
    pub fn local_body(&self, b: u32) -> Option<usize> {
        self.bodies.global.binary_search(&b).ok()
    }

    /// Allocated bytes by entity kind and column: `(kind, column, bytes)`, the extra (CSR) fields as
    /// `csr`.
    pub fn bytes_by_column(&self) -> Vec<(&'static str, &'static str, usize)> {
        let mut out = Vec::new();
        for s in self.sets() {
            let g = s.entity().group();
            out.push((g, "global", s.global().len() * 4));
            for (name, b) in super::columns::bytes_by_column(s) {
                out.push((g, name, b));
            }
        }
        let gp = &self.gp;
        out.push((
            "gridpoints",
            "csr",
            (gp.zone_start.capacity() + gp.zone_csr.capacity() + gp.stage_csr.capacity() + gp.sc_start.capacity()) * 4
                + gp.sc_csr.capacity() * 16,
        ));
        out
    }
}
