//! The evolving state in global-id order (or the owned rows of one subdomain): what subdomains are cut
//! from and gathered back into, what a checkpoint stores and what `state_hash` hashes. Its columns are
//! the checkpointed columns of the tables in `fields.rs`.

use super::columns::{lanes_of, ColumnSet, Entity, Init, CKPT};
use super::subdomain::{BodyFields, FlowFields, GridpointFields, SubContactFields, Subdomain, ZoneFields};
use crate::model::Model;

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
            Entity::Gridpoint => model.gridpoints.pos.len(),
            Entity::Zone => model.zones.nodes.len(),
            Entity::SubContact => model.subcontacts.node.len(),
            Entity::Body => model.bodies.block.len(),
            Entity::FlowNode => model.flow.pos.len(),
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
                let col = set.column_mut(k);
                match c.init {
                    Init::Zero => {}
                    Init::Temperature => col.set_lanes(&vec![t0; col.len() * c.lanes]),
                    Init::Model(f) => col.set_lanes(&f(model)),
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
            (g.step, g.time, g.dt, g.dt_th, g.thermal_time, g.flow_time) =
                (s.step, s.time, s.settings.dt, s.settings.dt_th, s.thermal_time, s.flow_time);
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
            (g.step, g.time, g.dt, g.dt_th, g.thermal_time, g.flow_time) =
                (first.step, first.time, first.dt, first.dt_th, first.thermal_time, first.flow_time);
        }
        for p in parts {
            g.scatter(p.sets());
        }
        g
    }
}

/// The joint states a run starts from (lanes, global order): at rest, or, under an in-situ stress, every
/// sub-contact carrying the traction `σ·n` on its plane — normal and shear stress in its frame, with
/// the elastic displacements `σ_n/k_n`, `τ/k_s` that its law maps back to them.
pub(super) fn initial_joint_states(model: &Model) -> Vec<f64> {
    let mut states = vec![crate::laws::joint::JointState::default(); model.subcontacts.node.len()];
    if model.initial_stress == [0.0; 6] {
        return lanes_of(&states);
    }
    let [xx, yy, zz, xy, yz, zx] = model.initial_stress;
    let s = nalgebra::Matrix3::new(xx, xy, zx, xy, yy, yz, zx, yz, zz);
    for (k, st) in states.iter_mut().enumerate() {
        let c = model.subcontacts.contact[k] as usize;
        let n = model.contacts.normal[c];
        let (t1, t2) = crate::model::geometry::plane_basis(&n);
        let t = s * n;
        let law = &model.joints[model.contacts.joint[c] as usize].law;
        st.sigma_n = n.dot(&t);
        st.tau = [t1.dot(&t), t2.dot(&t)];
        st.u_n = st.sigma_n / law.kn();
        st.s = [st.tau[0] / law.ks(), st.tau[1] / law.ks()];
    }
    lanes_of(&states)
}
