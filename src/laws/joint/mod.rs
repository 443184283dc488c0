//! Joint constitutive laws: pure kernels `update(params, old state, increment) -> (traction, new state)`.
//!
//! A law never sees the mesh, the halo or a file. Everything here is per unit area of a sub-contact:
//! displacements in m, stresses in Pa, stiffnesses in Pa/m.
//!
//! Sign conventions (SPEC.md, "Conventions"): the normal displacement `u_n` is positive in opening, the
//! normal stress `sigma_n` is positive in tension. The shear displacement `s` and shear stress `tau` are
//! 2-vectors in the contact's tangent basis. Effective stress with fluid pressure (`σ'_n = σ_n + p`) is
//! applied by the caller, not here.

pub mod cohesive;
pub mod coulomb;
pub mod spec;

pub use cohesive::CohesiveParams;
pub use coulomb::CoulombParams;
pub use spec::{JointLaw, LawKind, LawSpec};

/// Failure-state bits of a sub-contact. The same bits are used for the *now* and the *past* masks.
pub mod flags {
    /// On the softening envelope and opening (loading past the peak).
    pub const TENSION_LOAD: u8 = 1;
    /// Softened (0 < D < 1) and inside the envelope: unloading or reloading.
    pub const TENSION_SOFT: u8 = 2;
    /// Bond fully lost (D = 1, or brittle tensile failure) and the faces apart, carrying nothing.
    pub const TENSION_OPEN: u8 = 4;
    /// Shear stress at the (peak or residual) Coulomb strength this step.
    pub const SLIP: u8 = 8;
    /// Names of the bits, in bit order, as used in reports.
    pub const NAMES: [&str; 4] = ["tension_load", "tension_soft", "tension_open", "slip"];
}

/// Relative displacement increment of one sub-contact over one step (m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointIncrement {
    /// Normal displacement increment, positive in opening (m).
    pub du_n: f64,
    /// Shear displacement increment in the tangent basis (m).
    pub ds: [f64; 2],
}

/// Tractions on a sub-contact (Pa), acting on the face of the first block from the second.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Traction {
    /// Normal stress, tension positive (Pa).
    pub sigma_n: f64,
    /// Shear stress in the tangent basis (Pa).
    pub tau: [f64; 2],
}

/// History of one sub-contact. Checkpointed; bitwise part of `state_hash`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointState {
    /// Total normal displacement, opening positive (m).
    pub u_n: f64,
    /// Total shear displacement in the tangent basis (m).
    pub s: [f64; 2],
    /// Current normal stress, tension positive (Pa).
    pub sigma_n: f64,
    /// Current shear stress (Pa).
    pub tau: [f64; 2],
    /// Largest effective displacement δ reached (m): the paper's u_m in pure tension.
    pub delta_m: f64,
    /// Accumulated dilation opening (m): `Σ |Δs|·tan ψ` while slipping with `|s| < s_c`.
    pub u_dil: f64,
    /// Bond broken (slip failure, or brittle tension for `coulomb`): residual strengths from now on.
    pub broken: bool,
    /// Failure bits this step (see [`flags`]).
    pub now: u8,
    /// Failure bits ever set.
    pub past: u8,
}

impl JointState {
    /// Tensile damage `D` of this state for a law with peak `u_p` and critical `u_c` (eq 2.4), 1 once broken.
    pub fn damage(&self, u_p: f64, u_c: f64) -> f64 {
        if self.broken {
            1.0
        } else {
            ((self.delta_m - u_p) / (u_c - u_p)).clamp(0.0, 1.0)
        }
    }
}

/// Shear part shared by both laws (eqs 2.12–2.14): elastic trial, Coulomb peak then residual strength,
/// dilation while slipping below `s_c`.
///
/// Returns the new shear stress, whether it slipped this step, and the dilation increment (m).
/// `sigma_n` is the normal stress before dilation (tension positive); `intact` selects peak strength.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ShearParams {
    pub ks: f64,
    pub cohesion: f64,
    pub tan_friction: f64,
    pub cohesion_res: f64,
    pub tan_friction_res: f64,
    pub tan_dilation: f64,
    pub shear_crit: f64,
}

pub(crate) struct ShearResult {
    pub tau: [f64; 2],
    pub slipped: bool,
    pub first_failure: bool,
    pub du_dil: f64,
}

impl ShearParams {
    #[inline]
    pub(crate) fn update(&self, old: &JointState, inc: &JointIncrement, s_new: [f64; 2], sigma_n: f64) -> ShearResult {
        let trial = [old.tau[0] + self.ks * inc.ds[0], old.tau[1] + self.ks * inc.ds[1]];
        let mag = (trial[0] * trial[0] + trial[1] * trial[1]).sqrt();
        let sigma_c = (-sigma_n).max(0.0);
        let peak = self.cohesion + sigma_c * self.tan_friction;
        let residual = (self.cohesion_res + sigma_c * self.tan_friction_res).max(0.0);
        let (strength, first_failure) = if old.broken {
            (residual, false)
        } else if mag > peak {
            (residual, true)
        } else {
            (peak, false)
        };
        if mag > strength || first_failure {
            let scale = if mag > 0.0 { strength.min(mag) / mag } else { 0.0 };
            let s_mag = (s_new[0] * s_new[0] + s_new[1] * s_new[1]).sqrt();
            let ds_mag = (inc.ds[0] * inc.ds[0] + inc.ds[1] * inc.ds[1]).sqrt();
            let du_dil = if s_mag < self.shear_crit { ds_mag * self.tan_dilation } else { 0.0 };
            ShearResult { tau: [trial[0] * scale, trial[1] * scale], slipped: true, first_failure, du_dil }
        } else {
            ShearResult { tau: trial, slipped: false, first_failure, du_dil: 0.0 }
        }
    }
}

/// Validation of a law's parameters: the name of the offending parameter and what is allowed.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamError {
    /// Parameter name as in the scenario (`kn`, `lambda_u`, ...).
    pub key: &'static str,
    /// What is allowed, for the message.
    pub allowed: String,
}

pub(crate) fn check_range(key: &'static str, v: f64, ok: bool, allowed: &str) -> Result<(), ParamError> {
    if ok && v.is_finite() {
        Ok(())
    } else {
        Err(ParamError { key, allowed: format!("{allowed} (got {v})") })
    }
}
