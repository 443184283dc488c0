//! State columns, declared once.
//!
//! Every per-entity array of a subdomain — gridpoint positions, zone stresses, sub-contact joint states,
//! rigid-body rotations, and the constants and scratch beside them — is one line of a [`column_set!`](crate::column_set)
//! table: name, element type, unit, flags, the physics that needs it. The table generates the struct the
//! physics indexes (`sub.gp.x[i]`), a static list of [`ColumnInfo`] and type-erased access to each column
//! ([`ColumnSet`]). From those, once and for every column: cutting a subdomain out of the global state and
//! gathering it back (`subdomain.rs`), the HDF5 datasets of a checkpoint with units and checksums
//! (`io/checkpoint/`), `state_hash` (`io/summary.rs`), halo packing ([`pack`], [`unpack`]) and the memory
//! report by column (`granite bench --memory`).
//!
//! Flags: [`CKPT`] — written to checkpoints and restored from them (the evolving state); [`HASH`] — part
//! of `state_hash` (always also checkpointed: a restart restores everything the hash sees); [`HALO`] — may
//! be named in a halo exchange; [`CONST`] — built from the model, identical in every run of it; [`SCRATCH`] —
//! rewritten every step before it is read. A column's physics ([`ALWAYS`], [`HEAT`], [`MIXED`], [`LARGE`]) says when it
//! is allocated: a run without heat holds no heat scratch.
//!
//! A declaration may also say the name under which field frames write the column (`frame = "..."`)
//! and, for the evolving state, its value at the start of a run (`init = Init::...`, default zero): a
//! new column that is checkpointed, hashed, halo-exchanged and visualised is its declaration line and a
//! row in each of `docs/checkpoint.md` and `docs/fields.md` (tests hold both pages to the tables).
//!
//! Values travel as *lanes*: every element type is a fixed number of `f64` lanes ([`Lanes`]); `u8`, `bool`
//! and `u32` convert exactly. Checkpoints store `u8` columns as `u8` datasets, all others as `f64`.

use std::any::Any;

/// The kinds of entity that carry columns (and may have a halo plan).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Entity {
    /// Gridpoints (zone corners and rigid-block vertices).
    Gridpoint,
    /// Tetrahedral zones.
    Zone,
    /// Sub-contacts (joint integration points).
    SubContact,
    /// Rigid bodies.
    Body,
    /// Flow nodes on the joints that carry fluid (`model::flow`).
    FlowNode,
}

impl Entity {
    /// Every kind, in checkpoint and hash order.
    pub const ALL: [Entity; 5] = [Entity::Gridpoint, Entity::Zone, Entity::SubContact, Entity::Body, Entity::FlowNode];
    /// Index in [`Entity::ALL`].
    pub const fn index(self) -> usize {
        self as usize
    }
    /// HDF5 group name of the kind.
    pub const fn group(self) -> &'static str {
        match self {
            Entity::Gridpoint => "gridpoints",
            Entity::Zone => "zones",
            Entity::SubContact => "subcontacts",
            Entity::Body => "bodies",
            Entity::FlowNode => "flownodes",
        }
    }
}

/// Checkpointed (restored on restart).
pub const CKPT: u8 = 1;
/// In `state_hash` (implies [`CKPT`]).
pub const HASH: u8 = 2;
/// May be named in a halo exchange.
pub const HALO: u8 = 4;
/// Built from the model once.
pub const CONST: u8 = 8;
/// Rewritten every step before it is read.
pub const SCRATCH: u8 = 16;
/// The evolving state: checkpointed and hashed.
pub const STATE: u8 = CKPT | HASH;

/// Needed by every run.
pub const ALWAYS: u8 = 0;
/// Needed by runs with heat (a thermal stage or a thermal boundary condition).
pub const HEAT: u8 = 1;
/// Needed by the mixed discretisation.
pub const MIXED: u8 = 2;
/// Needed by the large-strain formulation (`mechanics.large_strain`).
pub const LARGE: u8 = 4;

/// Storage type of a column's lanes in a checkpoint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scalar {
    /// 64-bit floats.
    F64,
    /// Bytes (bit masks, flags).
    U8,
}

/// The value a checkpointed column starts a run with ([`GlobalState::initial`](super::state::GlobalState::initial)).
#[derive(Clone, Copy, Debug)]
pub enum Init {
    /// The default of its type (zero, false).
    Zero,
    /// The run's initial temperature, `thermal.initial_temperature` (K), in every lane.
    Temperature,
    /// Rows built from the model, as lanes in global order.
    Model(fn(&crate::model::Model) -> Vec<f64>),
    /// The rows of the given global ids built from the model, as lanes in their order: for the large
    /// columns, so that a subdomain computes only its own rows and no process holds the whole column.
    Rows(fn(&crate::model::Model, &[u32]) -> Vec<f64>),
    /// Gridpoint rows: the reference positions (`Model::positions_of`: a block's made again where not
    /// held), each subdomain's read once, as lanes.
    Positions,
    /// Gridpoint rows from the lumped mass and heat capacity (`Model::lumped`: made from the blocks'
    /// zones, not held), given as `f(mass, capacity)`; a subdomain sums its blocks' once for all such
    /// columns.
    Lumped(fn(f64, f64) -> f64),
    /// Zone rows built from the zones' reference centroids (given in row order), as lanes: a subdomain
    /// computes them from its own zones, so that the model's zones are not needed (`Model::release_zones`).
    Centroids(fn(&crate::model::Model, &[crate::model::geometry::Vec3]) -> Vec<f64>),
}

/// The lanes of `rows`, in order: what an [`Init::Model`] function returns.
pub fn lanes_of<T: Lanes>(rows: &[T]) -> Vec<f64> {
    let mut out = vec![0.0; rows.len() * T::LANES];
    for (k, x) in rows.iter().enumerate() {
        x.put(&mut out[k * T::LANES..]);
    }
    out
}

/// The declaration of one column.
#[derive(Clone, Copy, Debug)]
pub struct ColumnInfo {
    /// Name: the struct field, the dataset name, the name a halo exchange uses.
    pub name: &'static str,
    /// Unit of every lane (SI), `-` for none.
    pub unit: &'static str,
    /// Description (the field's doc comment).
    pub doc: &'static str,
    /// [`CKPT`], [`HASH`], [`HALO`], [`CONST`], [`SCRATCH`].
    pub flags: u8,
    /// Physics that needs it ([`ALWAYS`], or any of [`HEAT`], [`MIXED`], [`LARGE`]: allocated when one is used).
    pub physics: u8,
    /// Lanes per element.
    pub lanes: usize,
    /// Storage type.
    pub scalar: Scalar,
    /// Bytes per element in memory.
    pub bytes: usize,
    /// The array name under which field frames (`io::vtkhdf`, `docs/fields.md`) write the column as it
    /// is, lane by lane; `None`: not written (or written only through a derived array).
    pub frame: Option<&'static str>,
    /// Its value at the start of a run (checkpointed columns).
    pub init: Init,
}

impl ColumnInfo {
    /// Whether the flag is set.
    pub const fn has(&self, flag: u8) -> bool {
        self.flags & flag != 0
    }
    /// Whether a run with the physics `used` allocates it.
    pub const fn allocated(&self, used: u8) -> bool {
        self.physics == ALWAYS || self.physics & used != 0
    }
}

/// An element type stored as a fixed number of `f64` lanes.
pub trait Lanes: Copy + Default + std::fmt::Debug + Send + Sync + 'static {
    /// Lanes per element.
    const LANES: usize;
    /// Checkpoint storage type.
    const SCALAR: Scalar = Scalar::F64;
    /// Writes the lanes into `out[..LANES]`.
    fn put(&self, out: &mut [f64]);
    /// Reads an element from `l[..LANES]`.
    fn get(l: &[f64]) -> Self;
}

impl Lanes for f64 {
    const LANES: usize = 1;
    fn put(&self, out: &mut [f64]) {
        out[0] = *self;
    }
    fn get(l: &[f64]) -> Self {
        l[0]
    }
}

impl Lanes for u8 {
    const LANES: usize = 1;
    const SCALAR: Scalar = Scalar::U8;
    fn put(&self, out: &mut [f64]) {
        out[0] = f64::from(*self);
    }
    fn get(l: &[f64]) -> Self {
        l[0] as u8
    }
}

impl Lanes for bool {
    const LANES: usize = 1;
    const SCALAR: Scalar = Scalar::U8;
    fn put(&self, out: &mut [f64]) {
        out[0] = f64::from(u8::from(*self));
    }
    fn get(l: &[f64]) -> Self {
        l[0] != 0.0
    }
}

impl Lanes for u32 {
    const LANES: usize = 1;
    fn put(&self, out: &mut [f64]) {
        out[0] = f64::from(*self);
    }
    fn get(l: &[f64]) -> Self {
        l[0] as u32
    }
}

impl<T: Lanes, const N: usize> Lanes for [T; N]
where
    [T; N]: Default,
{
    const LANES: usize = N * T::LANES;
    const SCALAR: Scalar = T::SCALAR;
    fn put(&self, out: &mut [f64]) {
        for (k, x) in self.iter().enumerate() {
            x.put(&mut out[k * T::LANES..]);
        }
    }
    fn get(l: &[f64]) -> Self {
        let mut a = Self::default();
        for (k, x) in a.iter_mut().enumerate() {
            *x = T::get(&l[k * T::LANES..]);
        }
        a
    }
}

impl Lanes for nalgebra::Vector3<f64> {
    const LANES: usize = 3;
    fn put(&self, out: &mut [f64]) {
        out[..3].copy_from_slice(self.as_slice());
    }
    fn get(l: &[f64]) -> Self {
        nalgebra::Vector3::new(l[0], l[1], l[2])
    }
}

impl Lanes for nalgebra::Matrix3<f64> {
    const LANES: usize = 9;
    fn put(&self, out: &mut [f64]) {
        out[..9].copy_from_slice(self.as_slice());
    }
    fn get(l: &[f64]) -> Self {
        nalgebra::Matrix3::from_column_slice(&l[..9])
    }
}

impl Lanes for (u32, u32) {
    const LANES: usize = 2;
    fn put(&self, out: &mut [f64]) {
        out[0] = f64::from(self.0);
        out[1] = f64::from(self.1);
    }
    fn get(l: &[f64]) -> Self {
        (l[0] as u32, l[1] as u32)
    }
}

impl Lanes for crate::laws::joint::JointState {
    const LANES: usize = 11;
    fn put(&self, o: &mut [f64]) {
        o[..11].copy_from_slice(&[
            self.u_n,
            self.s[0],
            self.s[1],
            self.sigma_n,
            self.tau[0],
            self.tau[1],
            self.delta_m,
            self.u_dil,
            f64::from(u8::from(self.broken)),
            f64::from(self.now),
            f64::from(self.past),
        ]);
    }
    fn get(a: &[f64]) -> Self {
        Self {
            u_n: a[0],
            s: [a[1], a[2]],
            sigma_n: a[3],
            tau: [a[4], a[5]],
            delta_m: a[6],
            u_dil: a[7],
            broken: a[8] != 0.0,
            now: a[9] as u8,
            past: a[10] as u8,
        }
    }
}

/// Which rows of a column an operation takes.
#[derive(Clone, Copy, Debug)]
pub enum Rows<'a> {
    /// The first `n` rows.
    Prefix(usize),
    /// These rows, in this order.
    Ids(&'a [u32]),
}

impl Rows<'_> {
    fn len(&self) -> usize {
        match self {
            Rows::Prefix(n) => *n,
            Rows::Ids(v) => v.len(),
        }
    }
    fn at(&self, k: usize) -> usize {
        match self {
            Rows::Prefix(_) => k,
            Rows::Ids(v) => v[k] as usize,
        }
    }
}

/// One column, type-erased: what the generic operations need.
pub trait Column: Send + Sync {
    /// Rows.
    fn len(&self) -> usize;
    /// Whether it has no rows.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Replaces the contents by the rows `rows` of `src` (a column of the same declaration).
    fn cut_from(&mut self, src: &dyn Column, rows: Rows);
    /// Writes `src`'s rows into rows `ids[k]` of this column.
    fn scatter_from(&mut self, ids: &[u32], src: &dyn Column);
    /// Resizes to `n` default rows (an empty column when 0, its memory released).
    fn reset(&mut self, n: usize);
    /// The lanes of every row, in order.
    fn to_lanes(&self) -> Vec<f64>;
    /// Replaces the contents by rows read from lanes.
    fn set_lanes(&mut self, lanes: &[f64]);
    /// Empties the column and reserves exactly `rows` rows, for [`Column::extend_lanes`].
    fn start_rows(&mut self, rows: usize);
    /// Appends rows read from lanes.
    fn extend_lanes(&mut self, lanes: &[f64]);
    /// Appends the lanes of `rows` to `out` (halo packing).
    fn pack(&self, rows: &[u32], out: &mut Vec<f64>);
    /// Sets `rows` from consecutive lanes of `buf`; returns the lanes consumed.
    fn unpack(&mut self, rows: &[u32], buf: &[f64]) -> usize;
    /// Bytes allocated.
    fn bytes(&self) -> usize;
    /// For downcasts between columns of the same declaration.
    fn as_any(&self) -> &dyn Any;
}

impl<T: Lanes> Column for Vec<T> {
    fn len(&self) -> usize {
        Vec::len(self)
    }
    fn cut_from(&mut self, src: &dyn Column, rows: Rows) {
        let Some(src) = src.as_any().downcast_ref::<Vec<T>>() else {
            unreachable!("columns of one declaration have one type")
        };
        self.clear();
        self.extend((0..rows.len()).map(|k| src[rows.at(k)]));
    }
    fn scatter_from(&mut self, ids: &[u32], src: &dyn Column) {
        let Some(src) = src.as_any().downcast_ref::<Vec<T>>() else {
            unreachable!("columns of one declaration have one type")
        };
        for (&i, x) in ids.iter().zip(src) {
            self[i as usize] = *x;
        }
    }
    fn reset(&mut self, n: usize) {
        if n == 0 {
            *self = Vec::new();
        } else {
            self.clear();
            self.resize(n, T::default());
        }
    }
    fn to_lanes(&self) -> Vec<f64> {
        let mut out = vec![0.0; self.len() * T::LANES];
        for (k, x) in self.iter().enumerate() {
            x.put(&mut out[k * T::LANES..]);
        }
        out
    }
    fn set_lanes(&mut self, lanes: &[f64]) {
        self.clear();
        self.extend_lanes(lanes);
    }
    fn start_rows(&mut self, rows: usize) {
        *self = Vec::with_capacity(rows);
    }
    fn extend_lanes(&mut self, lanes: &[f64]) {
        self.extend(lanes.chunks_exact(T::LANES).map(T::get));
    }
    fn pack(&self, rows: &[u32], out: &mut Vec<f64>) {
        let mut l = [0.0f64; 16];
        for &r in rows {
            self[r as usize].put(&mut l);
            out.extend_from_slice(&l[..T::LANES]);
        }
    }
    fn unpack(&mut self, rows: &[u32], buf: &[f64]) -> usize {
        for (k, &r) in rows.iter().enumerate() {
            self[r as usize] = T::get(&buf[k * T::LANES..]);
        }
        rows.len() * T::LANES
    }
    fn bytes(&self) -> usize {
        self.capacity() * std::mem::size_of::<T>()
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// The columns of one entity kind, type-erased.
pub trait ColumnSet {
    /// The kind.
    fn entity(&self) -> Entity;
    /// The declarations, in order.
    fn infos(&self) -> &'static [ColumnInfo];
    /// Column `k` of [`ColumnSet::infos`].
    fn column(&self, k: usize) -> &dyn Column;
    /// Column `k`, mutable.
    fn column_mut(&mut self, k: usize) -> &mut dyn Column;
    /// Global id of each row (empty in a state kept in global order).
    fn global(&self) -> &[u32];
    /// Sets the global ids and the owned count.
    fn set_global(&mut self, global: Vec<u32>, n_owned: usize);
    /// Rows owned (the first ones).
    fn n_owned(&self) -> usize;
}

const fn str_eq(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// Columns of one entity kind named for a halo exchange: resolved at compile time from names
/// (`Fields::of(Entity::Gridpoint, GridpointFields::COLUMNS, &["x", "v"])`), so an exchange looks up nothing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fields {
    /// The kind.
    pub entity: Entity,
    /// Bit k: column k of the kind's declaration.
    pub mask: u64,
}

impl Fields {
    /// The columns `names` of `cols`; a name that is not declared, or not declared [`HALO`], stops the
    /// build (the constant is evaluated at compile time).
    pub const fn of(entity: Entity, cols: &'static [ColumnInfo], names: &[&str]) -> Fields {
        let mut mask = 0u64;
        let mut n = 0;
        while n < names.len() {
            let mut k = 0;
            let mut found = false;
            while k < cols.len() {
                if str_eq(cols[k].name, names[n]) {
                    assert!(cols[k].flags & HALO != 0, "column is not declared HALO");
                    mask |= 1 << k;
                    found = true;
                }
                k += 1;
            }
            assert!(found, "no such column");
            n += 1;
        }
        Fields { entity, mask }
    }
    /// The selected column indices.
    pub fn iter(self) -> impl Iterator<Item = usize> {
        (0..64).filter(move |k| self.mask >> k & 1 != 0)
    }
    /// Lanes per row of the selection.
    pub fn lanes(self, cols: &[ColumnInfo]) -> usize {
        self.iter().map(|k| cols[k].lanes).sum()
    }
}

/// Appends the selected columns of `rows` to `out`, column after column (the halo wire format).
pub fn pack(set: &dyn ColumnSet, fields: Fields, rows: &[u32], out: &mut Vec<f64>) {
    for k in fields.iter() {
        set.column(k).pack(rows, out);
    }
}

/// Reads what [`pack`] wrote for the same rows back into the selected columns.
pub fn unpack(set: &mut dyn ColumnSet, fields: Fields, rows: &[u32], buf: &[f64]) {
    let mut at = 0;
    for k in fields.iter() {
        at += set.column_mut(k).unpack(rows, &buf[at..]);
    }
}

/// Allocated bytes per column of a set: `(name, bytes)`.
pub fn bytes_by_column(set: &dyn ColumnSet) -> Vec<(&'static str, usize)> {
    set.infos().iter().enumerate().map(|(k, c)| (c.name, set.column(k).bytes())).collect()
}

/// Declares the columns of one entity kind: generates the struct (fields `global`, `n_owned`, one `Vec`
/// per column, then the extra fields), its `COLUMNS` table and its [`ColumnSet`] implementation. Each
/// column is `name: type, unit, flags, physics`, optionally followed by `, frame = "array name"` and
/// `, init = Init::...` (in that order).
///
/// ```ignore
/// column_set! {
///     /// Gridpoint columns.
///     pub struct GridpointFields(Entity::Gridpoint) {
///         columns {
///             /// Position.
///             x: Vec3, "m", STATE | HALO, ALWAYS, init = Init::Positions;
///             /// Temperature: written to field frames as `temperature`, starting at the initial one.
///             temp: f64, "K", STATE | HALO, ALWAYS, frame = "temperature", init = Init::Temperature;
///         }
///         /// CSR offsets.
///         zone_start: Vec<u32>,
///     }
/// }
/// ```
#[macro_export]
macro_rules! column_set {
    (
        $(#[$smeta:meta])*
        pub struct $name:ident($entity:expr) {
            columns {
                $( $(#[doc = $doc:literal])* $col:ident : $ty:ty, $unit:literal, $flags:expr, $phys:expr
                    $(, frame = $frame:literal)? $(, init = $init:expr)?; )*
            }
            $( $(#[$fmeta:meta])* $field:ident : $fty:ty, )*
        }
    ) => {
        $(#[$smeta])*
        #[derive(Clone, Debug, Default, PartialEq)]
        pub struct $name {
            /// Global id of each local entity (empty in a state kept in global order).
            pub global: Vec<u32>,
            /// Number owned (the first ones).
            pub n_owned: usize,
            $( $(#[doc = $doc])* pub $col: Vec<$ty>, )*
            $( $(#[$fmeta])* pub $field: $fty, )*
        }

        impl $name {
            /// The column declarations, in field order.
            pub const COLUMNS: &'static [$crate::domain::columns::ColumnInfo] = &[
                $( $crate::domain::columns::ColumnInfo {
                    name: stringify!($col),
                    unit: $unit,
                    doc: concat!($($doc),*),
                    flags: $flags,
                    physics: $phys,
                    lanes: <$ty as $crate::domain::columns::Lanes>::LANES,
                    scalar: <$ty as $crate::domain::columns::Lanes>::SCALAR,
                    bytes: std::mem::size_of::<$ty>(),
                    frame: {
                        #[allow(unused_variables)]
                        let f: Option<&'static str> = None;
                        $( let f = Some($frame); )?
                        f
                    },
                    init: {
                        #[allow(unused_variables)]
                        let i = $crate::domain::columns::Init::Zero;
                        $( let i = $init; )?
                        i
                    },
                }, )*
            ];
        }

        impl $crate::domain::columns::ColumnSet for $name {
            fn entity(&self) -> $crate::domain::columns::Entity {
                $entity
            }
            fn infos(&self) -> &'static [$crate::domain::columns::ColumnInfo] {
                Self::COLUMNS
            }
            #[allow(unused_assignments)]
            fn column(&self, k: usize) -> &dyn $crate::domain::columns::Column {
                let mut i = 0;
                $( if k == i { return &self.$col; } i += 1; )*
                panic!("column {k} of {} columns", i)
            }
            #[allow(unused_assignments)]
            fn column_mut(&mut self, k: usize) -> &mut dyn $crate::domain::columns::Column {
                let mut i = 0;
                $( if k == i { return &mut self.$col; } i += 1; )*
                panic!("column {k} of {} columns", i)
            }
            fn global(&self) -> &[u32] {
                &self.global
            }
            fn set_global(&mut self, global: Vec<u32>, n_owned: usize) {
                self.global = global;
                self.n_owned = n_owned;
            }
            fn n_owned(&self) -> usize {
                self.n_owned
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::laws::joint::JointState;

    crate::column_set! {
        /// A column set as a new physics would declare it.
        pub struct ProbeFields(Entity::Zone) {
            columns {
                /// Pressure.
                p: f64, "Pa", STATE | HALO, ALWAYS, frame = "pressure", init = Init::Temperature;
                /// A staging vector.
                q: nalgebra::Vector3<f64>, "m", SCRATCH, HEAT;
                /// History of a joint.
                j: JointState, "m|Pa|-", STATE | HALO, ALWAYS;
            }
            /// An extra field.
            extra: usize,
        }
    }

    #[test]
    fn one_declaration_gives_the_table_and_the_halo_packing() {
        let c = ProbeFields::COLUMNS;
        assert_eq!(c.iter().map(|c| c.name).collect::<Vec<_>>(), ["p", "q", "j"]);
        assert_eq!((c[0].unit, c[0].lanes, c[2].lanes, c[1].bytes), ("Pa", 1, 11, 24));
        assert_eq!(c[0].doc.trim(), "Pressure.");
        assert_eq!((c[0].frame, c[1].frame), (Some("pressure"), None));
        assert!(matches!((c[0].init, c[2].init), (Init::Temperature, Init::Zero)));
        assert!(c[0].has(CKPT) && c[0].has(HASH) && !c[1].has(CKPT) && !c[1].allocated(ALWAYS));
        const PJ: Fields = Fields::of(Entity::Zone, ProbeFields::COLUMNS, &["j", "p"]);
        assert_eq!(PJ.mask, 0b101);
        assert_eq!(PJ.lanes(c), 12);
        let mut a = ProbeFields { p: vec![1.0, 2.0, 3.0], ..Default::default() };
        a.j = vec![JointState { u_n: 4.0, now: 3, ..Default::default() }; 3];
        let mut buf = Vec::new();
        pack(&a, PJ, &[2, 0], &mut buf);
        assert_eq!(buf.len(), 2 * 12);
        let mut b = ProbeFields { p: vec![0.0; 2], j: vec![JointState::default(); 2], ..Default::default() };
        unpack(&mut b, PJ, &[1, 0], &buf);
        assert_eq!(b.p, [1.0, 3.0]);
        assert_eq!(b.j[0], a.j[0]);
        // Generic cut and scatter through the type-erased columns.
        let mut cut = ProbeFields::default();
        cut.column_mut(0).cut_from(a.column(0), Rows::Ids(&[2, 1]));
        assert_eq!(cut.p, [3.0, 2.0]);
        a.column_mut(0).scatter_from(&[0], cut.column(0));
        assert_eq!(a.p, [3.0, 2.0, 3.0]);
        assert_eq!(a.extra, 0);
    }

    #[test]
    fn lanes_round_trip_exactly() {
        let j = JointState { u_n: 1.5e-5, s: [-2.0, 3.0], broken: true, now: 9, past: 13, ..Default::default() };
        let mut l = [0.0; 11];
        j.put(&mut l);
        assert_eq!(JointState::get(&l), j);
        let m = nalgebra::Matrix3::new(1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, f64::MIN_POSITIVE);
        let mut l = [0.0; 9];
        m.put(&mut l);
        assert_eq!(<nalgebra::Matrix3<f64> as Lanes>::get(&l), m);
        let a = [[1.0, -0.0, f64::NAN]; 4];
        let mut l = [0.0; 12];
        a.put(&mut l);
        let b = <[[f64; 3]; 4]>::get(&l);
        assert_eq!(a.map(|r| r.map(f64::to_bits)), b.map(|r| r.map(f64::to_bits)));
        assert_eq!(<[[f64; 3]; 4]>::LANES, 12);
        assert_eq!(u8::get(&[255.0]), 255);
    }
}
