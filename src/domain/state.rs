//! The evolving state in global-id order (or the owned rows of one subdomain): what subdomains are cut
//! from and gathered back into, what a checkpoint stores and what `state_hash` hashes. Its columns are
//! the checkpointed columns of the tables in `fields.rs`.

use super::columns::{lanes_of, ColumnSet, Entity, Init, CKPT};
use super::subdomain::{BodyFields, FlowFields, GridpointFields, SubContactFields, Subdomain, ZoneFields};
use crate::model::geometry::Vec3;
use crate::model::Model;

/// A stage's servo as a checkpoint holds it: its speed fraction and the largest platen load of the stage
/// so far, what its `drop_to` end is measured against (`run::kinds`). The same on every subdomain.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ServoState {
    /// The speed fraction `s ∈ [0, 1]`.
    pub speed: f64,
    /// The largest load of the stage so far (N): the group's reaction along the driven component, signed
    /// positive against the platen's motion.
    pub peak: f64,
}

/// The evolving state — every [`CKPT`] column of every entity kind, and the clocks — independent of any
/// partition: what a subdomain is cut from, what a checkpoint stores and what a restart repartitions.
/// In global-id order when the sets' `global` lists are empty; otherwise (an [`OwnedState`]) the rows
/// of the entities those lists name. Columns that are not checkpointed are empty here.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GlobalState {
    /// Steps taken.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// Time step (s).
    pub dt: f64,
    /// Thermal time step of the thermal stage in progress (s).
    pub dt_th: f64,
    /// Simulated time of the thermal steps (s).
    pub thermal_time: f64,
    /// Simulated fluid time of the hydro steps (s).
    pub flow_time: f64,
    /// The running stage's servo (`scenario::ServoSpec`), at rest outside servo stages.
    pub servo: ServoState,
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
    /// A fresh run's state before its subdomains exist ([`GlobalState::pending`]): no column is filled,
    /// and this is the initial temperature. Each subdomain then computes its own rows of
    /// [`GlobalState::initial`], one column at a time (`Subdomain::distribute`), so that no process
    /// holds the whole initial state while it partitions the model (on an MPI rank that was the
    /// setup's peak: the state's 90 B per zone beside METIS's graph).
    pub pending: Option<f64>,
}

/// The owned part of one subdomain's state, keyed by the global ids in each set's `global` list: what a
/// subdomain sends to the writer of a checkpoint.
pub type OwnedState = GlobalState;

impl GlobalState {
    /// The column sets, in [`Entity::ALL`] order.
    pub fn sets(&self) -> [&dyn ColumnSet; 5] {
        crate::column_sets!(self)
    }
    /// The set of one kind.
    pub fn set_mut(&mut self, e: Entity) -> &mut dyn ColumnSet {
        crate::column_set_mut!(self, e)
    }

    /// Entities of kind `e` in the model.
    pub fn count(model: &Model, e: Entity) -> usize {
        match e {
            Entity::Gridpoint => model.gridpoints.len(),
            Entity::Zone => model.zones.len(),
            Entity::SubContact => model.subcontacts.node.len(),
            Entity::Body => model.bodies.block.len(),
            Entity::FlowNode => model.flow.pos.len(),
        }
    }

    /// The clocks of `c` (step, time, steps, thermal and fluid times, the servo) copied into this state.
    pub fn copy_clocks(&mut self, c: &GlobalState) {
        (self.step, self.time, self.dt, self.dt_th, self.thermal_time, self.flow_time, self.servo) =
            (c.step, c.time, c.dt, c.dt_th, c.thermal_time, c.flow_time, c.servo);
    }

    /// The state before the first step, not yet filled: [`GlobalState::initial`] computed by the
    /// subdomains for their own rows (`Subdomain::distribute`), or whole by [`GlobalState::materialise`].
    pub fn pending(t0: f64) -> Self {
        GlobalState { pending: Some(t0), ..Default::default() }
    }

    /// A [`GlobalState::pending`] state filled whole (any other state is left as it is).
    pub fn materialise(&mut self, model: &Model) {
        if let Some(t0) = self.pending {
            *self = Self::initial(model, t0);
        }
    }

    /// The value of checkpointed column `k` of kind `e` before the first step, whole, as lanes (`None`:
    /// zero, the default).
    pub fn initial_lanes(model: &Model, t0: f64, e: Entity, k: usize) -> Option<Vec<f64>> {
        let mut probe = GlobalState::default();
        let set = probe.set_mut(e);
        let c = &set.infos()[k];
        match c.init {
            Init::Zero => None,
            Init::Temperature => Some(vec![t0; Self::count(model, e) * c.lanes]),
            Init::Model(f) => Some(f(model)),
            Init::Rows(f) => Some(f(model, &(0..Self::count(model, e) as u32).collect::<Vec<_>>())),
            Init::Positions => {
                let mut x = vec![crate::model::geometry::Vec3::zeros(); Self::count(model, e)];
                model.positions_of(&(0..x.len() as u32).collect::<Vec<_>>(), |i, p| x[i] = p);
                Some(lanes_of(&x))
            }
            Init::Lumped(f) => {
                let mut lanes = vec![0.0; Self::count(model, e)];
                model.lumped_of(&(0..lanes.len() as u32).collect::<Vec<_>>(), |i, _, m, c| lanes[i] = f(m, c));
                Some(lanes)
            }
            Init::Centroids(f) => {
                let mut c = Vec::with_capacity(model.zones.len());
                model.each_zone(|_, _, x| c.push(crate::model::centroid(x)));
                Some(f(model, &c))
            }
        }
    }

    /// The state before the first step: every checkpointed column at its declared initial value
    /// (`init` in `domain::fields`: reference positions, real masses, the in-situ stress, every
    /// temperature `t0`, ...), the rest at its default (zero: at rest, nothing held).
    pub fn initial(model: &Model, t0: f64) -> Self {
        let mut g = Self::sized(model);
        for e in Entity::ALL {
            let set = g.set_mut(e);
            for (k, c) in set.infos().iter().enumerate() {
                if !c.has(CKPT) {
                    continue;
                }
                if let Some(lanes) = Self::initial_lanes(model, t0, e, k) {
                    set.column_mut(k).set_lanes(&lanes);
                }
            }
        }
        g
    }

    /// A state of the model's size with every checkpointed column at its default, to be filled.
    fn sized(model: &Model) -> Self {
        let mut g = GlobalState::default();
        for e in Entity::ALL {
            let n = Self::count(model, e);
            let set = g.set_mut(e);
            for (k, c) in set.infos().iter().enumerate() {
                if c.has(CKPT) {
                    set.column_mut(k).reset(n);
                }
            }
            set.set_global(Vec::new(), n);
        }
        g
    }

    /// Scatters the owned rows of `sets` (keyed by their global ids) into this global-order state.
    fn scatter(&mut self, sets: [&dyn ColumnSet; 5]) {
        for (e, src) in Entity::ALL.into_iter().zip(sets) {
            let ids = &src.global()[..src.n_owned()];
            let dst = self.set_mut(e);
            for (k, c) in src.infos().iter().enumerate() {
                if c.has(CKPT) {
                    dst.column_mut(k).scatter_from(ids, src.column(k));
                }
            }
        }
    }

    /// Scatters one subdomain's owned state (keyed by its global ids) into this global-order state.
    pub fn scatter_part(&mut self, part: &OwnedState) {
        self.scatter(part.sets());
    }

    /// Collects the owned entities of all subdomains back into global order (no intermediate copy).
    pub fn gather(model: &Model, subs: &[&Subdomain]) -> Self {
        let mut g = Self::sized(model);
        if let Some(s) = subs.first() {
            g.copy_clocks(&s.clocks());
        }
        for s in subs {
            g.scatter(s.sets());
        }
        g
    }

    /// Assembles the global state from the owned parts of all subdomains.
    pub fn from_parts(model: &Model, parts: &[OwnedState]) -> Self {
        let mut g = Self::sized(model);
        if let Some(first) = parts.first() {
            g.copy_clocks(first);
        }
        for p in parts {
            g.scatter(p.sets());
        }
        g
    }
}

/// One MPI rank's field-frame parts ([`Subdomain::frame_part`]) as one state, and the ids it owns of
/// each kind ([`Entity::ALL`] order, sorted). Every kind's rows are those of all the parts in global-id
/// order, each id once (`global` sorted, all rows counted owned): an owner's row before a copy held as
/// a ghost, which has the same bits.
pub fn merge_parts(parts: &[OwnedState]) -> (GlobalState, [Vec<u32>; 5]) {
    let mut st = GlobalState::default();
    if let Some(f) = parts.first() {
        st.copy_clocks(f);
    }
    let mut owned: [Vec<u32>; 5] = Default::default();
    let mut tmp = GlobalState::default();
    for e in Entity::ALL {
        // (id, held as a ghost, part, row): sorted, an owner's row first.
        let mut rows: Vec<(u32, bool, u32, u32)> = Vec::new();
        for (pi, p) in parts.iter().enumerate() {
            let set = p.sets()[e.index()];
            let n = set.n_owned();
            rows.extend(set.global().iter().enumerate().map(|(r, &g)| (g, r >= n, pi as u32, r as u32)));
        }
        rows.sort_unstable();
        rows.dedup_by_key(|r| r.0);
        owned[e.index()] = rows.iter().filter(|r| !r.1).map(|r| r.0).collect();
        let n = rows.len();
        // Each part's rows that are kept, and where they go.
        let mut moves: Vec<(Vec<u32>, Vec<u32>)> = vec![(Vec::new(), Vec::new()); parts.len()];
        for (at, r) in rows.iter().enumerate() {
            let m = &mut moves[r.2 as usize];
            m.0.push(r.3);
            m.1.push(at as u32);
        }
        let dst = st.set_mut(e);
        dst.set_global(rows.iter().map(|r| r.0).collect(), n);
        for (k, c) in dst.infos().iter().enumerate() {
            if !c.has(CKPT) {
                continue;
            }
            dst.column_mut(k).reset(n);
            for (p, (src_rows, dst_rows)) in parts.iter().zip(&moves) {
                let t = tmp.set_mut(e).column_mut(k);
                t.cut_from(p.sets()[e.index()].column(k), super::columns::Rows::Ids(src_rows));
                dst.column_mut(k).scatter_from(dst_rows, tmp.sets()[e.index()].column(k));
            }
        }
    }
    (st, owned)
}

/// The joint states a run starts from (lanes, global order): at rest, or, under an in-situ stress, every
/// sub-contact carrying the traction `σ·n` on its plane — normal and shear stress in its frame, with
/// the elastic displacements `σ_n/k_n`, `τ/k_s` that its law maps back to them. A stress that varies
/// with depth is taken where side a's zones are loaded by it: at the node's consistent point
/// `Σ A_t·(2x_i + x_j + x_k)/4 / Σ A_t` over its face triangles, so that the sub-contact's force
/// `A_i·σ(x̄_i)·n` is the integral `∫ N_i σ·n dA` its zones balance (exact for a linear field on
/// deformable blocks; rigid ones take the node).
pub(super) fn initial_joint_states(model: &Model) -> Vec<f64> {
    let mut states = vec![crate::laws::joint::JointState::default(); model.subcontacts.node.len()];
    let field = model.in_situ;
    if field.is_zero() {
        return lanes_of(&states);
    }
    let sc = &model.subcontacts;
    for c in 0..model.contacts.a.len() {
        let n = model.contacts.normal[c];
        let (t1, t2) = crate::model::geometry::plane_basis(&n);
        let law = &model.joints[model.contacts.joint[c] as usize].law;
        let (blk, face) = model.contacts.a[c];
        let points = consistent_points(model, blk as usize, face as usize, field.gradient != [0.0; 6]);
        for k in model.contacts.sub_start[c] as usize..model.contacts.sub_start[c + 1] as usize {
            let g = sc.node[k];
            let at = points.binary_search_by_key(&g, |e| e.0).map_or_else(|_| model.position(g), |i| points[i].1);
            let t = field.tensor(&at) * n;
            let st = &mut states[k];
            st.sigma_n = n.dot(&t);
            st.tau = [t1.dot(&t), t2.dot(&t)];
            st.u_n = st.sigma_n / law.kn();
            st.s = [st.tau[0] / law.ks(), st.tau[1] / law.ks()];
        }
    }
    lanes_of(&states)
}

/// The consistent point of every gridpoint of a deformable block's face (none for a rigid block or
/// without a gradient, where the node's own position serves).
fn consistent_points(model: &Model, blk: usize, face: usize, graded: bool) -> Vec<(u32, Vec3)> {
    if !graded || model.blocks.rigid[blk] {
        return Vec::new();
    }
    let mut acc: std::collections::HashMap<u32, (f64, Vec3)> = std::collections::HashMap::new();
    for t in &model.blocks.face_tris[blk][face] {
        let p = t.map(|i| model.position(i));
        let area = 0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).norm();
        for k in 0..3 {
            let x = (p[k] * 2.0 + p[(k + 1) % 3] + p[(k + 2) % 3]) / 4.0;
            let e = acc.entry(t[k]).or_insert((0.0, Vec3::zeros()));
            e.0 += area;
            e.1 += x * area;
        }
    }
    let mut out: Vec<(u32, Vec3)> = acc.into_iter().map(|(g, (a, x))| (g, x / a)).collect();
    out.sort_unstable_by_key(|e| e.0);
    out
}
