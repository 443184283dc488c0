//! Coulomb slip joint with residual strength, dilation and brittle tension (`coulomb`): the comparison law
//! of the paper (3DEC's built-in Coulomb slip joint; SPEC.md "Coulomb slip with residual strength").
//!
//! Normal: linear elastic `σ_n = k_n·u` (tension positive, opening positive). Brittle tension: when
//! `σ_n > f_t` the bond breaks; from then on tension is 0 and cohesion is residual (friction stays at its
//! peak until the joint slips).
//! Shear: elastic `k_s`, Coulomb peak `c + σ_c·tan φ` then residual `c_res + σ_c·tan φ_res` (eqs 2.12–2.13);
//! slip also breaks the bond. Dilation (eq 2.14) while slipping below `s_c`: `σ_n = min(0, k_n·(u − u_dil))`.
//! An open broken joint (no compression) carries no shear. Units: Pa, m, Pa/m.

use super::spec::{KeyKind, KeyValue, RockInput, SetError, SlipSpec};
use super::{check_range, flags, JointIncrement, JointState, ParamError, ShearParams, Traction};
use serde::Serialize;

/// The Coulomb slip law as a scenario gives it (`law = "coulomb"`): the shared keys only
/// (`shear_crit` infinite unless given; required with `dilation > 0`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct CoulombSpec {
    /// Stiffnesses and the Coulomb shear part.
    #[serde(flatten)]
    pub slip: SlipSpec,
}

impl CoulombSpec {
    /// The keys of this law besides the shared ones: none.
    pub const KEYS: &'static [(&'static str, KeyKind)] = &[];

    /// Sets `key`.
    pub fn set(&mut self, key: &str, v: &KeyValue) -> Result<(), SetError> {
        self.slip.set(key, v)
    }

    /// The parameters, against the rock and the smallest zone height `dz` on the joint's faces.
    pub fn resolve(&self, rock: &RockInput, dz: f64) -> Result<CoulombParams, ParamError> {
        let s = &self.slip;
        CoulombParams::resolve(
            s.normal_stiffness(rock.p_modulus, dz),
            s.ks,
            s.tension.unwrap_or(0.0),
            s.cohesion.unwrap_or(0.0),
            s.friction.unwrap_or(0.0),
            s.cohesion_res,
            s.friction_res(),
            s.dilation,
            s.shear_crit,
        )
    }
}

/// Resolved parameters of the Coulomb slip law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoulombParams {
    /// Normal stiffness `k_n` (Pa/m).
    pub kn: f64,
    /// Shear stiffness `k_s` (Pa/m); default `k_n/10`.
    pub ks: f64,
    /// Tensile strength `f_t` (Pa), ≥ 0; residual tension is 0.
    pub tension: f64,
    /// Peak cohesion (Pa).
    pub cohesion: f64,
    /// Peak friction angle (rad).
    pub friction: f64,
    /// Residual cohesion (Pa).
    pub cohesion_res: f64,
    /// Residual friction angle (rad).
    pub friction_res: f64,
    /// Dilation angle (rad).
    pub dilation: f64,
    /// Shear displacement beyond which dilation stops (m); infinite when not given.
    pub shear_crit: f64,
    /// The shear part: intact, after a tensile failure (residual cohesion, peak friction), after slip
    /// (residual cohesion and friction); tangents computed once.
    pub(crate) shear_intact: ShearParams,
    pub(crate) shear_opened: ShearParams,
    pub(crate) shear_broken: ShearParams,
}

impl CoulombParams {
    /// Checks ranges; angles in degrees. `shear_crit` is required when `dilation > 0`.
    #[allow(clippy::too_many_arguments)]
    pub fn resolve(
        kn: f64,
        ks: Option<f64>,
        tension: f64,
        cohesion: f64,
        friction_deg: f64,
        cohesion_res: f64,
        friction_res_deg: f64,
        dilation_deg: f64,
        shear_crit: Option<f64>,
    ) -> Result<Self, ParamError> {
        check_range("kn", kn, kn > 0.0, "kn must be > 0 Pa/m")?;
        let ks = ks.unwrap_or(kn / 10.0);
        check_range("ks", ks, ks > 0.0, "ks must be > 0 Pa/m")?;
        check_range("tension", tension, tension >= 0.0, "tension must be >= 0 Pa")?;
        check_range("cohesion", cohesion, cohesion >= 0.0, "cohesion must be >= 0 Pa")?;
        check_range("cohesion_res", cohesion_res, cohesion_res >= 0.0, "cohesion_res must be >= 0 Pa")?;
        for (k, v) in [("friction", friction_deg), ("friction_res", friction_res_deg), ("dilation", dilation_deg)] {
            check_range(k, v, (0.0..90.0).contains(&v), "angles are in degrees, 0 <= angle < 90")?;
        }
        let shear_crit = match shear_crit {
            Some(v) => {
                check_range("shear_crit", v, v > 0.0, "shear_crit must be > 0 m")?;
                v
            }
            None if dilation_deg > 0.0 => {
                return Err(ParamError {
                    key: "shear_crit",
                    allowed: "shear_crit (m) is required for law coulomb when dilation > 0".into(),
                })
            }
            None => f64::INFINITY,
        };
        let shear = |c: f64, phi: f64| ShearParams {
            ks,
            cohesion: c,
            tan_friction: phi.to_radians().tan(),
            cohesion_res,
            tan_friction_res: friction_res_deg.to_radians().tan(),
            tan_dilation: dilation_deg.to_radians().tan(),
            shear_crit,
        };
        Ok(Self {
            kn,
            ks,
            tension,
            cohesion,
            friction: friction_deg.to_radians(),
            cohesion_res,
            friction_res: friction_res_deg.to_radians(),
            dilation: dilation_deg.to_radians(),
            shear_crit,
            shear_intact: shear(cohesion, friction_deg),
            shear_opened: shear(cohesion_res, friction_deg),
            shear_broken: shear(cohesion_res, friction_res_deg),
        })
    }

    /// The kernel: new tractions and state after the increment `inc` from state `old`. Inlined into
    /// the contact loop of every codegen unit (`physics::contacts`): the law is chosen once per batch
    /// and this is its innermost call.
    #[inline]
    pub fn update(&self, old: &JointState, inc: &JointIncrement) -> (Traction, JointState) {
        let u = old.u_n + inc.du_n;
        let s = [old.s[0] + inc.ds[0], old.s[1] + inc.ds[1]];
        let mut broken = old.broken;
        let mut sigma = self.kn * (u - old.u_dil);
        if !broken && sigma > self.tension {
            broken = true;
        }
        if broken {
            sigma = sigma.min(0.0);
        }
        // SPEC.md: a tensile failure drops tension and cohesion to residual; the friction drops to its
        // residual only once the joint slips (eq 2.13).
        let slipped = broken && old.past & flags::SLIP != 0;
        let shear = match (broken, slipped) {
            (false, _) => self.shear_intact,
            (true, false) => self.shear_opened,
            (true, true) => self.shear_broken,
        };
        let probe = JointState { broken: slipped, ..*old };
        let sh = shear.update(&probe, inc, s, sigma);
        if sh.first_failure {
            broken = true;
            sigma = sigma.min(0.0);
        }
        let u_dil = old.u_dil + sh.du_dil;
        if sh.du_dil > 0.0 {
            sigma = (self.kn * (u - u_dil)).min(0.0);
        }
        let open = broken && sigma >= 0.0 && u >= 0.0;
        let tau = if open { [0.0, 0.0] } else { sh.tau };
        let mut now = 0u8;
        if open && u > 0.0 {
            now |= flags::TENSION_OPEN;
        }
        if sh.slipped && !open {
            now |= flags::SLIP;
        }
        let new = JointState {
            u_n: u,
            s,
            sigma_n: sigma,
            tau,
            delta_m: old.delta_m,
            u_dil,
            broken,
            now,
            past: old.past | now,
        };
        (Traction { sigma_n: sigma, tau }, new)
    }
}
