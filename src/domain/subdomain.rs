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

use super::columns::{ColumnSet, Entity, Rows, CKPT};
pub use super::fields::{BodyFields, FlowFields, GridpointFields, SubContactFields, ZoneFields};
pub use super::state::{GlobalState, OwnedState, ServoState};
use crate::laws::elastic::Elastic;
use crate::laws::joint::JointLaw;
use crate::model::geometry::Vec3;
use crate::model::Model;
use std::ops::Range;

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
    /// Kinetic damping of the deformable gridpoints in a relaxation (`mechanics.relaxation_kinetic`,
    /// set by the thermal stages for their relaxations): every velocity starts again from rest after
    /// each peak of the model's kinetic energy.
    pub kinetic_relaxation: bool,
    /// The next step starts every free gridpoint velocity from rest (set at a kinetic-energy peak,
    /// cleared by the step; never set between steps that a checkpoint separates).
    pub reset_velocities: bool,
    /// RKL2 conduction: the stage count of the thermal stage running, 0 until its first step sets it
    /// (`physics::rkl_heat::stage_count`).
    pub rkl_stages: usize,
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
    /// The running stage's servo (`scenario::ServoSpec`), the same on every subdomain; at rest outside
    /// servo stages.
    pub servo: ServoState,
    /// Joint laws by definition index.
    pub laws: Vec<JointLaw>,
    /// Largest of k_n, k_s of each joint definition over the run (stages may change them), for the
    /// stable step (Pa/m).
    pub joint_k_max: Vec<f64>,
    /// Joint heat conductances by definition index (W/(m²·K)).
    pub conductance: Vec<f64>,
    /// Simulated time of the thermal steps (s).
    pub thermal_time: f64,
    /// Iterations of the implicit conduction's solves so far (`physics::implicit_heat`; a count for the
    /// profile, not state).
    pub thermal_iterations: u64,
    /// Step settings.
    pub settings: MechSettings,
    /// Steps taken.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// Physics whose columns are allocated ([`HEAT`](super::columns::HEAT), [`MIXED`](super::columns::MIXED), [`LARGE`](super::columns::LARGE)).
    pub physics: u8,
    /// Wall time per stage (scratch).
    pub timers: crate::domain::timers::StageTimes,
    /// Owned work in block order: `(zones, gridpoints)` local ranges of one block each. A block's zones
    /// act only on its own gridpoints, so each chunk's zone forces can be gathered while still in cache.
    pub chunks: Vec<(std::ops::Range<usize>, std::ops::Range<usize>)>,
    /// The chunks cut into pieces of about [`PIECE_ZONES`] zones for the mechanical step: `(chunk's first
    /// zone, zones, gridpoints)`, in order. Every owned zone of a piece's block that acts on one of the
    /// piece's gridpoints lies in this piece or an earlier one, so a piece's gridpoints are gathered and
    /// moved right after its zones (while their staged forces are in cache), and no later zone reads a
    /// velocity they changed. A block of a few thousand zones is one piece; one of a million is
    /// hundreds, where the staged forces of a whole block would not stay in cache until its gather.
    pub pieces: Vec<(usize, std::ops::Range<usize>, std::ops::Range<usize>)>,
    /// The force round of `mechanics.ghost_zones = "receive"` (`domain::forces`): `None` when the
    /// subdomain computes its ghost zones.
    pub round: Option<super::forces::ForceRound>,
}

/// Zones in a piece of [`Subdomain::pieces`]: their staged corner forces (96 B a zone) and the
/// gridpoints they act on stay within a core's second-level cache.
pub const PIECE_ZONES: usize = 2048;

/// An initial column's lanes for a range of a subdomain's rows.
type RowsOf<'a> = dyn Fn(&Subdomain, Range<usize>) -> Vec<f64> + 'a;

/// Rows of an initial column built at a time (`Subdomain::distribute` of a fresh state).
const INIT_SLICE: usize = 16_384;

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
    /// The owning subdomain of each ghost zone.
    pub ghost_zone_owner: Vec<u32>,
    /// The owning subdomain of each ghost gridpoint.
    pub ghost_gp_owner: Vec<u32>,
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
            owned_gp: (0..model.gridpoints.len() as u32).collect(),
            owned_zones: (0..model.zones.len() as u32).collect(),
            owned_sc: (0..model.subcontacts.node.len() as u32).collect(),
            owned_bodies: (0..model.bodies.block.len() as u32).collect(),
            owned_fn: (0..model.flow.pos.len() as u32).collect(),
            ..Default::default()
        }
    }
}

/// Sets rows of a checkpointed column into the subdomains that hold them as they arrive, consecutive
/// runs of a sorted list of global ids (`held`, the union of the subdomains' ids of the kind; a
/// restart's rows, `checkpoint::read_part_into`): no column is held whole or twice. Each subdomain's
/// rows are found by their place in `held` once per kind, at its first column.
#[derive(Debug)]
pub struct RowPlacer {
    /// The kind whose places are held.
    kind: Option<Entity>,
    /// Per subdomain, `(place in held, local row)` ascending.
    places: Vec<Vec<(u32, u32)>>,
    /// Per subdomain, the next of its places to fill in the column being set.
    cursor: Vec<usize>,
    locals: Vec<u32>,
    buf: Vec<f64>,
}

impl RowPlacer {
    /// A placer for `n` subdomains.
    pub fn new(n: usize) -> Self {
        Self { kind: None, places: vec![Vec::new(); n], cursor: vec![0; n], locals: Vec::new(), buf: Vec::new() }
    }

    /// Sets the rows `lanes` of column `k` of kind `e` — those of `held` from place `first` on — into
    /// every subdomain of `subs` holding some of them; `first == 0` starts the column (each subdomain's
    /// column reset to its rows).
    pub fn place(&mut self, subs: &mut [Subdomain], held: &[u32], e: Entity, k: usize, first: usize, lanes: &[f64]) {
        if self.kind != Some(e) {
            for (p, sub) in self.places.iter_mut().zip(subs.iter()) {
                let at = |g: &u32| held.binary_search(g).map(|p| p as u32).unwrap_or(u32::MAX);
                *p = sub.sets()[e.index()].global().iter().enumerate().map(|(l, g)| (at(g), l as u32)).collect();
                p.sort_unstable();
            }
            self.kind = Some(e);
        }
        for (i, sub) in subs.iter_mut().enumerate() {
            let set = sub.set_mut(e);
            let l = set.infos()[k].lanes.max(1);
            if first == 0 {
                let n = set.global().len();
                set.column_mut(k).reset(n);
                self.cursor[i] = 0;
            }
            let end = (first + lanes.len() / l) as u32;
            let mine = &self.places[i];
            self.locals.clear();
            self.buf.clear();
            while self.cursor[i] < mine.len() && mine[self.cursor[i]].0 < end {
                let (at, row) = mine[self.cursor[i]];
                let r = at as usize - first;
                self.locals.push(row);
                self.buf.extend_from_slice(&lanes[r * l..(r + 1) * l]);
                self.cursor[i] += 1;
            }
            set.column_mut(k).unpack(&self.locals, &self.buf);
        }
    }
}

/// Local index of global id `g` in a list that is sorted in its owned part and in its ghost part.
pub(super) fn local_in(global: &[u32], n_owned: usize, g: u32) -> Option<usize> {
    let (own, ghost) = global.split_at(n_owned.min(global.len()));
    own.binary_search(&g).ok().or_else(|| ghost.binary_search(&g).ok().map(|k| n_owned + k))
}

impl ZoneFields {
    /// The four shape-function gradients of zone `k`: corner 0's as `model::tetrahedron` computes it,
    /// `((0 − ∇N_1) − ∇N_2) − ∇N_3` (the same operations, so the same bits as the model's), then the
    /// stored three.
    #[inline(always)]
    pub fn grads(&self, k: usize) -> [[f64; 3]; 4] {
        let g = self.grad[k];
        let g0 = std::array::from_fn(|c| ((0.0 - g[0][c]) - g[1][c]) - g[2][c]);
        [g0, g[0], g[1], g[2]]
    }

    /// Where zone `k`'s corner forces are staged while the block chunk starting at owned zone
    /// `chunk_start` is stepped: owned zones in the ring by their place in the chunk (four zones from a
    /// multiple of four of it take four consecutive slots), ghost zones after the ring.
    #[inline(always)]
    pub fn slot(&self, k: usize, chunk_start: usize) -> usize {
        if k < self.n_owned {
            (k - chunk_start) & (self.ring - 1)
        } else {
            self.ring + (k - self.n_owned)
        }
    }

    /// The ring's slots and the ghost zones': the staging a force round's kept copies follow.
    #[inline(always)]
    pub fn staged_slots(&self) -> usize {
        self.ring + self.global.len() - self.n_owned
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
    /// Reference centroids of local zones `r` (m), the bits of `model::centroid` of their model
    /// zones, from the blocks' gridpoints alone (`Model::block_positions`, each block once for a run of
    /// zones in it; after `Model::release_zones` too). `held` keeps the last block's between calls.
    pub fn zone_centroids<'m>(
        &self,
        model: &'m Model,
        r: Range<usize>,
        held: &mut Option<(usize, std::borrow::Cow<'m, [Vec3]>)>,
    ) -> Vec<Vec3> {
        r.map(|l| {
            let n = self.zones.nodes[l].map(|g| self.gp.global[g as usize]);
            let b = model.gp_block(n[0] as usize) as usize;
            if held.as_ref().is_none_or(|h| h.0 != b) {
                *held = Some((b, model.block_positions(b)));
            }
            let pos = held.as_ref().map(|h| &h.1[..]).unwrap_or_default();
            let g0 = model.blocks.gp_start[b];
            crate::model::centroid(n.map(|g| pos[(g - g0) as usize]))
        })
        .collect()
    }

    /// Cuts the block chunks into the pieces of [`Subdomain::pieces`], of at least `size` zones where the
    /// gridpoints allow ([`PIECE_ZONES`] when built; any size gives the same bits, only cache use changes).
    /// Before the transports are made: a force round's messages (`domain::forces`) name staging slots.
    pub fn cut_pieces(&mut self, size: usize) {
        let heat = !self.zones.heat.is_empty();
        self.stage(size, heat);
    }

    /// Cuts the pieces and sizes the staging to them: the ring as wide as the widest reach of a piece
    /// (from the earliest owned zone its gridpoints read to its last zone) rounded up to a power of two,
    /// the buffers (heat flows too with `heat`), and each gather entry's slot (`stage_csr`).
    pub(super) fn stage(&mut self, size: usize, heat: bool) {
        self.pieces = super::skeleton::pieces(&self.chunks, &self.gp, self.zones.n_owned, size.max(1));
        let (gp, zones) = (&mut self.gp, &mut self.zones);
        let n_owned = zones.n_owned;
        let mut reach = 0;
        for (_, zr, gr) in &self.pieces {
            let entries = gp.zone_start[gr.start] as usize..gp.zone_start[gr.end] as usize;
            let first = gp.zone_csr[entries].iter().map(|&e| (e / 4) as usize).filter(|&k| k < n_owned).min();
            reach = reach.max(zr.end - first.unwrap_or(zr.start).min(zr.start));
        }
        zones.ring = reach.max(4).next_power_of_two();
        let staged = zones.staged_slots();
        // One slot more than the slots: a four-wide load of the last corner's three components
        // (`physics::lanes::gather_forces`) stays inside the buffer.
        zones.force = vec![[[0.0; 3]; 4]; staged + 1];
        zones.heat = if heat { vec![[0.0; 4]; staged] } else { Vec::new() };
        let mut stage_csr = vec![0u32; gp.zone_csr.len()];
        for (chunk, _, gr) in &self.pieces {
            let entries = gp.zone_start[gr.start] as usize..gp.zone_start[gr.end] as usize;
            for i in entries {
                let e = gp.zone_csr[i];
                stage_csr[i] = (zones.slot((e / 4) as usize, *chunk) * 4) as u32 + e % 4;
            }
        }
        gp.stage_csr = stage_csr;
        self.plan_round();
    }

    /// The force round's tables for the staging just made, and the kept copies' room after the ghost
    /// slots (then the slot a four-wide load may touch).
    fn plan_round(&mut self) {
        let Some(round) = &mut self.round else { return };
        let kept = round.plan(&self.gp, &self.zones, &self.pieces);
        self.zones.force.resize(self.zones.staged_slots() + kept.div_ceil(4) + 1, [[0.0; 3]; 4]);
    }

    /// From now on, the corner forces of the ghost zones are received from their owners instead of
    /// computed here (`domain::forces`), `gp_owner` and `zone_owner` the owners of the ghost gridpoints
    /// and zones (`Lists`). Before the transports are made: they take the round's messages.
    pub fn receive_ghost_forces(&mut self, gp_owner: Vec<u32>, zone_owner: Vec<u32>) {
        self.round = Some(super::forces::ForceRound::new(gp_owner, zone_owner));
        self.plan_round();
    }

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
    /// held twice. A [`GlobalState::pending`] state is computed here instead, one whole column at a time
    /// cut into the subdomains and dropped: the whole initial state never exists.
    pub fn distribute(model: &Model, mut state: GlobalState, subs: &mut [Subdomain]) {
        if let Some(t0) = state.pending {
            return Self::distribute_initial(model, t0, subs);
        }
        for e in Entity::ALL {
            // Each subdomain's rows of the source: its global ids in a whole state; in a partial one
            // (`checkpoint::read_part`), the positions of those ids among its sorted `global()`.
            let held = state.set_mut(e).global().to_vec();
            let rows: Vec<Vec<u32>> = subs
                .iter_mut()
                .map(|sub| {
                    let mut ids = sub.set_mut(e).global().to_vec();
                    if !held.is_empty() {
                        for g in &mut ids {
                            *g = held.binary_search(g).map(|r| r as u32).unwrap_or_else(|_| {
                                unreachable!("a partial state holds every row its subdomains hold")
                            });
                        }
                    }
                    ids
                })
                .collect();
            let n = state.set_mut(e).infos().len();
            for k in 0..n {
                let src = state.set_mut(e);
                if !src.infos()[k].has(CKPT) {
                    continue;
                }
                for (sub, ids) in subs.iter_mut().zip(&rows) {
                    sub.set_mut(e).column_mut(k).cut_from(src.column(k), Rows::Ids(ids));
                }
                src.column_mut(k).reset(0);
            }
        }
    }

    /// [`Subdomain::distribute`] of the state before the first step.
    fn distribute_initial(model: &Model, t0: f64, subs: &mut [Subdomain]) {
        let mut scratch = GlobalState::default();
        // Each subdomain's gridpoints' reference positions, lumped masses and capacities (`Init::Positions`,
        // `Init::Lumped`), read and summed once from its blocks when the first such column asks.
        type GpRows = (Vec<f64>, Vec<f64>, Vec<f64>);
        let mut lumped: Vec<Option<GpRows>> = vec![None; subs.len()];
        // The block whose positions the zone centroids of the last slice read (`Init::Centroids`).
        let held = std::cell::RefCell::new(None);
        for e in Entity::ALL {
            let n = scratch.set_mut(e).infos().len();
            for k in 0..n {
                if !scratch.set_mut(e).infos()[k].has(CKPT) {
                    continue;
                }
                let info = scratch.set_mut(e).infos()[k];
                // Each subdomain's own rows, and only those: the large columns' (`Init::Rows`) and the
                // uniform temperatures (a zone's `t_ref` alone was 8 B a zone of the whole model).
                use super::columns::Init;
                if matches!(info.init, Init::Positions | Init::Lumped(_)) {
                    for (sub, l) in subs.iter_mut().zip(lumped.iter_mut()) {
                        let (x, mass, capacity) = l.get_or_insert_with(|| {
                            let ids = sub.set_mut(e).global();
                            let mut out = (vec![0.0; 3 * ids.len()], vec![0.0; ids.len()], vec![0.0; ids.len()]);
                            model.lumped_of(ids, |i, x, m, c| {
                                super::columns::Lanes::put(&x, &mut out.0[3 * i..]);
                                (out.1[i], out.2[i]) = (m, c);
                            });
                            out
                        });
                        let lanes: Vec<f64> = match info.init {
                            Init::Lumped(f) => mass.iter().zip(capacity.iter()).map(|(&m, &c)| f(m, c)).collect(),
                            // The positions' lanes are taken, not copied: the column asks once.
                            _ => std::mem::take(x),
                        };
                        let col = sub.set_mut(e).column_mut(k);
                        col.start_rows(lanes.len());
                        col.extend_lanes(&lanes);
                    }
                    continue;
                }
                let rows_of = |f: &fn(&Model, &[u32]) -> Vec<f64>, sub: &Subdomain, r: Range<usize>| {
                    f(model, &sub.sets()[e.index()].global()[r])
                };
                let own: Option<&RowsOf<'_>> = match info.init {
                    Init::Rows(ref f) => Some(&move |sub, r| rows_of(f, sub, r)),
                    Init::Temperature => Some(&|_, r| vec![t0; r.len() * info.lanes]),
                    Init::Centroids(ref f) => {
                        Some(&|sub, r| f(model, &sub.zone_centroids(model, r, &mut held.borrow_mut())))
                    }
                    _ => None,
                };
                if let Some(f) = own {
                    for sub in subs.iter_mut() {
                        *held.borrow_mut() = None;
                        // In slices of rows, into a column reserved once: the rows' lanes are built
                        // a slice at a time, not beside the whole column (48 B a zone for the stress).
                        let n = sub.set_mut(e).global().len();
                        sub.set_mut(e).column_mut(k).start_rows(n);
                        for r in (0..n).step_by(INIT_SLICE) {
                            let lanes = f(sub, r..(r + INIT_SLICE).min(n));
                            sub.set_mut(e).column_mut(k).extend_lanes(&lanes);
                        }
                    }
                    continue;
                }
                let Some(lanes) = GlobalState::initial_lanes(model, t0, e, k) else {
                    for sub in subs.iter_mut() {
                        let set = sub.set_mut(e);
                        let rows = set.global().len();
                        set.column_mut(k).reset(rows);
                    }
                    continue;
                };
                let src = scratch.set_mut(e);
                src.column_mut(k).set_lanes(&lanes);
                drop(lanes);
                for sub in subs.iter_mut() {
                    let set = sub.set_mut(e);
                    let ids = set.global().to_vec();
                    set.column_mut(k).cut_from(src.column(k), Rows::Ids(&ids));
                }
                src.column_mut(k).reset(0);
            }
        }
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
            servo: self.servo,
            ..Default::default()
        }
    }

    /// A copy of the owned part of the state (allocates: for checkpoints, not for steps).
    pub fn owned_state(&self) -> OwnedState {
        self.part(|_| false)
    }

    /// What an MPI rank's field frame needs of this subdomain: its owned rows of every kind, and its
    /// ghost rows too of the gridpoints (the joints' polygons are made of the positions of gridpoints
    /// around a sub-contact's, which its owner holds) and of the flow nodes (every subdomain holds the
    /// network whole). The owned rows come first, as in the subdomain (`n_owned`).
    pub fn frame_part(&self) -> OwnedState {
        self.part(|e| matches!(e, Entity::Gridpoint | Entity::FlowNode))
    }

    /// The checkpointed columns of the owned rows, and of the ghost rows of the kinds `held` names.
    fn part(&self, held: impl Fn(Entity) -> bool) -> OwnedState {
        let mut o = self.clocks();
        for (e, src) in Entity::ALL.into_iter().zip(self.sets()) {
            let dst = o.set_mut(e);
            let n = src.n_owned();
            let rows = if held(e) { src.global().len() } else { n };
            dst.set_global(src.global()[..rows].to_vec(), n);
            for (k, c) in src.infos().iter().enumerate() {
                if c.has(CKPT) {
                    dst.column_mut(k).cut_from(src.column(k), Rows::Prefix(rows));
                }
            }
        }
        o
    }

    /// The owned rows of entity `e` in the order of their global ids (local indices): what
    /// [`Subdomain::owned_range`] cuts from.
    pub fn owned_by_id(&self, e: Entity) -> Vec<u32> {
        let set = self.sets()[e.index()];
        let global = set.global();
        let mut order: Vec<u32> = (0..set.n_owned() as u32).collect();
        order.sort_unstable_by_key(|&r| global[r as usize]);
        order
    }

    /// The owned rows of entity `e` whose global ids lie in `lo..hi` (global ids and the checkpointed
    /// columns of that entity only, by global id), with `order` = [`Subdomain::owned_by_id`]: what a
    /// subdomain sends for a checkpoint written a range of rows at a time (`io::checkpoint::RowWriter`).
    pub fn owned_range(&self, e: Entity, order: &[u32], lo: u32, hi: u32) -> OwnedState {
        let mut o = GlobalState::default();
        let src = self.sets()[e.index()];
        let global = src.global();
        let a = order.partition_point(|&r| global[r as usize] < lo);
        let b = order.partition_point(|&r| global[r as usize] < hi);
        let rows = &order[a..b];
        let dst = o.set_mut(e);
        dst.set_global(rows.iter().map(|&r| global[r as usize]).collect(), rows.len());
        for (k, c) in src.infos().iter().enumerate() {
            if c.has(CKPT) {
                dst.column_mut(k).cut_from(src.column(k), Rows::Ids(rows));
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
        (self.flow.well_pipe, self.flow.is_well) = Default::default();
        self.flow.work = Default::default();
        self.chunks = Vec::new();
        self.pieces = Vec::new();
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
