//! The terms that couple the fluid in the joints to the rock and the joints (SPEC.md "Rock and fluids";
//! paper eqs 3.5–3.16), shared by the flow (`physics::flow`), the fluid heat (`physics::fluid_heat`)
//! and the rock's conduction (`physics::heat`), so each is written once:
//!
//! - the state of a flow node (dry, wet, filling), which every fluid module reads;
//! - joint → fluid: whether a joint has broken for the fluid ([`broken`], crack flow);
//! - rock → fluid: the face temperatures of a sub-contact ([`face_temperatures`], K), the same
//!   expression on both sides of the exchange `h·(T_f − T_s)`, so what the fluid gives the rock gets;
//! - the fluid's volumetric heat capacity ρ_f·c_f ([`capacity`], J/(m³·K)).
//!
//! The fluid → joint term (the pressure on the faces, `σ_n − p`, tension positive) is applied where the
//! joint force is made (`physics::contacts`).

use crate::domain::subdomain::SubContactFields;
use crate::scenario::FlowSpec;

/// A node without fluid that flows.
pub const DRY: u8 = 0;
/// A node full of fluid whose pressure evolves.
pub const WET: u8 = 1;
/// A node filling at the dry pressure (the fluid front): it takes what its wet neighbours send until
/// its volume is full, then turns wet.
pub const FILLING: u8 = 2;

/// Whether a sub-contact's joint has broken for the fluid (crack flow): it has been on the tensile
/// envelope (`tension_load`), fully open or slipping, or it is softened and its faces are apart now. A
/// closed joint softened only by the shear part of the effective displacement (under compression,
/// `δ = |s|`: with Table 1's weak set, `u_c − u_p` is under a nanometre, which any shear noise exceeds) has
/// not: fluid does not enter a joint that the confining stress holds shut.
#[inline]
pub fn broken(st: &crate::laws::joint::JointState) -> bool {
    use crate::laws::joint::flags;
    st.past & (flags::TENSION_LOAD | flags::TENSION_OPEN | flags::SLIP) != 0
        || (st.past & flags::TENSION_SOFT != 0 && st.u_n > 0.0)
}

/// Volumetric heat capacity of the fluid ρ_f·c_f (J/(m³·K)).
#[inline]
pub fn capacity(f: &FlowSpec) -> f64 {
    f.density * f.specific_heat
}

/// Face temperatures of sub-contact `k` (K): side a's gridpoint, side b's barycentric point. The rock's
/// exchange and the fluid's use this one expression, so they agree to the bit.
#[inline]
pub fn face_temperatures(sc: &SubContactFields, k: usize, temp: &[f64]) -> (f64, f64) {
    let (t, w) = (sc.target[k], sc.weight[k]);
    let tb = temp[t[0] as usize] * w[0] + temp[t[1] as usize] * w[1] + temp[t[2] as usize] * w[2];
    (temp[sc.node[k] as usize], tb)
}
