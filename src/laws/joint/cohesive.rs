//! The paper's cohesive crack joint law (Section 2, eqs 2.1–2.21, with SPEC.md's readings).
//!
//! Normal behaviour in opening (`u ≥ 0`), written as `σ_n = (u/δ)·T(δ, δ_m)` where `T` is the pure-mode
//! effective traction:
//! - pre-peak (`δ_m ≤ u_p`): `T = k_n·δ·exp(−δ/u_p)`, so `σ_n = k_n·u·exp(−δ/u_p)` (eqs 2.2–2.3), peak `f_t` at
//!   `u = u_p = e·f_t/k_n` (eq 2.6);
//! - on the envelope (`δ = δ_m`, `u_p < δ_m < u_c`): `T = f_t·λ(D)` (eq 2.11) with `D` from eq 2.4;
//! - inside it (`δ < δ_m`): `T = max(0, f_t·λ(D) − k_ndec·(δ_m − δ))`, `k_ndec = k_n/e` (eq 2.7; SPEC.md reading A);
//! - `D = 1`: `T = 0`.
//!
//! In pure tension `u/δ = 1` and this is exactly SPEC.md's law. The factor `u/δ` is our mixed-mode reading
//! (SPEC.md is silent on it): it is what the pre-peak branch `k_n·u·exp(−δ/u_p)` already is, and it keeps
//! the normal stress continuous at `δ = u_p` when shear is present (the literal `f_t·λ(D)` would jump from
//! `k_n·u/e` to `f_t` there).
//!
//! Compression (`u < 0`): `σ_n = k_n·u` while never softened, `k_ndec·u` once softened. Dilation adds a
//! compressive `k_n·u_dil` (eq 2.14) while the faces still touch: `σ_n = min(0, k·u − k_n·u_dil)` once the
//! bond is broken. Shear: elastic `k_s`, Coulomb peak then residual (eqs 2.12–2.13), dilation below `s_c`;
//! slip failure breaks the bond (D = 1). A fully open contact (D = 1, no compression) carries no shear.
//!
//! Units: Pa, m, Pa/m; tension and opening positive.

use super::spec::{number, KeyKind, KeyValue, RockInput, SetError, SlipSpec};
use super::{check_range, flags, JointIncrement, JointState, ParamError, ShearParams, Traction};
use serde::{Deserialize, Serialize};

/// Fracture toughness K_IC (Pa·m^0.5) of Table 1, the cohesive law's `k_ic` when neither it nor
/// `lambda_u` is given.
pub const K_IC_TABLE1: f64 = 1.5e6;

/// Plane strain or plane stress, for G_IC (eq 2.17).
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum PlaneKind {
    /// Plane strain: `G_IC = (1−ν²)K_IC²/E`.
    #[default]
    Strain,
    /// Plane stress: `G_IC = K_IC²/E`.
    Stress,
}

/// The cohesive law as a scenario gives it (`law = "cohesive"`): the shared keys and its own, each
/// default held here once.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CohesiveSpec {
    /// Stiffnesses and the Coulomb shear part; `shear_crit` defaults to `5·u_c` here.
    #[serde(flatten)]
    pub slip: SlipSpec,
    /// Softening constant c1 (-), default 3.
    pub c1: f64,
    /// Softening constant c2 (-), default 8.
    pub c2: f64,
    /// `u_c = lambda_u·u_p`, ≥ 1 (exclusive with `k_ic`).
    pub lambda_u: Option<f64>,
    /// Fracture toughness K_IC (Pa·m^0.5) giving `u_c = u_p + C(c1,c2)·G_IC/f_t`; [`K_IC_TABLE1`] when
    /// `lambda_u` is not given.
    pub k_ic: Option<f64>,
    /// How G_IC follows from K_IC (eq 2.17), default plane strain.
    pub toughness_plane: PlaneKind,
}

impl Default for CohesiveSpec {
    fn default() -> Self {
        Self {
            slip: SlipSpec::default(),
            c1: 3.0,
            c2: 8.0,
            lambda_u: None,
            k_ic: None,
            toughness_plane: PlaneKind::Strain,
        }
    }
}

impl CohesiveSpec {
    /// The keys of this law besides the shared ones.
    pub const KEYS: &'static [(&'static str, KeyKind)] = &[
        ("c1", KeyKind::Number("-")),
        ("c2", KeyKind::Number("-")),
        ("lambda_u", KeyKind::Number("-")),
        ("k_ic", KeyKind::Number("Pa·m^0.5")),
        ("toughness_plane", KeyKind::Word(&["strain", "stress"])),
    ];

    /// Sets `key`.
    pub fn set(&mut self, key: &str, v: &KeyValue) -> Result<(), SetError> {
        match key {
            "c1" => self.c1 = number(key, v)?,
            "c2" => self.c2 = number(key, v)?,
            "lambda_u" => self.lambda_u = Some(number(key, v)?),
            "k_ic" => self.k_ic = Some(number(key, v)?),
            "toughness_plane" => {
                self.toughness_plane = match v {
                    KeyValue::Word(w) if w == "strain" => PlaneKind::Strain,
                    KeyValue::Word(w) if w == "stress" => PlaneKind::Stress,
                    KeyValue::Word(w) => {
                        return Err(SetError::Refused(format!("unknown variant `{w}`, expected `strain` or `stress`")))
                    }
                    KeyValue::Number(x) => {
                        return Err(SetError::Refused(format!("`toughness_plane` takes `strain` or `stress`, not {x}")))
                    }
                }
            }
            _ => return self.slip.set(key, v),
        }
        Ok(())
    }

    /// `lambda_u` and `k_ic` are exclusive.
    pub fn check(&self) -> Result<(), ParamError> {
        if self.lambda_u.is_some() && self.k_ic.is_some() {
            return Err(ParamError { key: "k_ic", allowed: "give either `lambda_u` or `k_ic`, not both".into() });
        }
        Ok(())
    }

    /// The parameters, against the rock and the smallest zone height `dz` on the joint's faces.
    pub fn resolve(&self, rock: &RockInput, dz: f64) -> Result<CohesiveParams, ParamError> {
        let s = &self.slip;
        let critical = match (self.lambda_u, self.k_ic) {
            (Some(l), _) => CriticalOpening::Lambda(l),
            (None, k) => {
                let k = k.unwrap_or(K_IC_TABLE1);
                if k.is_nan() || k <= 0.0 {
                    return Err(ParamError { key: "k_ic", allowed: format!("k_ic must be > 0 Pa·m^0.5 (got {k})") });
                }
                let e_prime = match self.toughness_plane {
                    PlaneKind::Strain => rock.young / (1.0 - rock.poisson * rock.poisson),
                    PlaneKind::Stress => rock.young,
                };
                CriticalOpening::FractureEnergy(k * k / e_prime)
            }
        };
        CohesiveParams::resolve(&CohesiveInput {
            kn: s.normal_stiffness(rock.p_modulus, dz),
            ks: s.ks,
            tension: s.tension.unwrap_or(0.0),
            cohesion: s.cohesion.unwrap_or(0.0),
            friction_deg: s.friction.unwrap_or(0.0),
            cohesion_res: s.cohesion_res,
            friction_res_deg: s.friction_res(),
            dilation_deg: s.dilation,
            shear_crit: s.shear_crit,
            c1: self.c1,
            c2: self.c2,
            critical,
        })
    }
}

/// Resolved parameters of the cohesive law. All derived values (`u_p`, `u_c`) are filled in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CohesiveParams {
    /// Normal stiffness `k_n` (Pa/m); default eq 2.9 with N = 5.
    pub kn: f64,
    /// Shear stiffness `k_s` (Pa/m); default `k_n/10`.
    pub ks: f64,
    /// Tensile strength `f_t` (Pa).
    pub tension: f64,
    /// Peak cohesion `c` (Pa).
    pub cohesion: f64,
    /// Peak friction angle φ (rad).
    pub friction: f64,
    /// Residual cohesion `c_res` (Pa).
    pub cohesion_res: f64,
    /// Residual friction angle φ_res (rad).
    pub friction_res: f64,
    /// Dilation angle ψ (rad).
    pub dilation: f64,
    /// Shear displacement `s_c` beyond which dilation stops (m); default `5·u_c`.
    pub shear_crit: f64,
    /// Softening constant c1 (-); default 3.
    pub c1: f64,
    /// Softening constant c2 (-); default 8.
    pub c2: f64,
    /// Peak opening `u_p = e·f_t/k_n` (m).
    pub u_p: f64,
    /// Critical opening `u_c` (m): `λ_u·u_p` or `u_p + C(c1,c2)·G_IC/f_t`.
    pub u_c: f64,
    /// The shear part with its tangents computed once (not per sub-contact and step).
    pub(crate) shear: ShearParams,
}

/// How the critical opening is given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CriticalOpening {
    /// `u_c = λ_u·u_p` (eq 2.21), λ_u ≥ 1.
    Lambda(f64),
    /// `u_c = u_p + C(c1,c2)·G_IC/f_t` with fracture energy `G_IC` (J/m²) (eqs 2.17–2.19).
    FractureEnergy(f64),
}

/// Softening function λ(D) (eq 2.11).
pub fn softening(c1: f64, c2: f64, d: f64) -> f64 {
    let cd = c1 * d;
    (1.0 + cd * cd * cd) * (-c2 * d).exp() - d * (1.0 + c1 * c1 * c1) * (-c2).exp()
}

/// `C(c1, c2) = 1 / ∫₀¹ λ(D) dD`, by composite Gauss–Legendre quadrature (64 panels × 5 points; λ is smooth,
/// so this is exact to rounding). C(3,8) = 6.3237.
pub fn energy_constant(c1: f64, c2: f64) -> f64 {
    const X: [f64; 5] =
        [0.0, -0.538_469_310_105_683_1, 0.538_469_310_105_683_1, -0.906_179_845_938_664, 0.906_179_845_938_664];
    const W: [f64; 5] = [
        0.568_888_888_888_888_9,
        0.478_628_670_499_366_5,
        0.478_628_670_499_366_5,
        0.236_926_885_056_189_1,
        0.236_926_885_056_189_1,
    ];
    let panels = 64;
    let h = 1.0 / panels as f64;
    let mut sum = 0.0;
    for p in 0..panels {
        let mid = (p as f64 + 0.5) * h;
        for k in 0..5 {
            sum += W[k] * 0.5 * h * softening(c1, c2, mid + 0.5 * h * X[k]);
        }
    }
    1.0 / sum
}

/// Inputs of the cohesive law before derived values are filled in. Angles in degrees, as in scenarios.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CohesiveInput {
    /// `k_n` (Pa/m), > 0.
    pub kn: f64,
    /// `k_s` (Pa/m), > 0; `None` → `k_n/10`.
    pub ks: Option<f64>,
    /// `f_t` (Pa), > 0.
    pub tension: f64,
    /// `c` (Pa), ≥ 0.
    pub cohesion: f64,
    /// φ (deg), in [0, 90).
    pub friction_deg: f64,
    /// `c_res` (Pa), ≥ 0.
    pub cohesion_res: f64,
    /// φ_res (deg), in [0, 90).
    pub friction_res_deg: f64,
    /// ψ (deg), in [0, 90).
    pub dilation_deg: f64,
    /// `s_c` (m) > 0; `None` → `5·u_c`.
    pub shear_crit: Option<f64>,
    /// c1 (-), > 0.
    pub c1: f64,
    /// c2 (-), > 0.
    pub c2: f64,
    /// How `u_c` is given.
    pub critical: CriticalOpening,
}

impl CohesiveParams {
    /// Checks ranges and fills in `u_p`, `u_c`, `k_s` and `s_c`.
    pub fn resolve(i: &CohesiveInput) -> Result<Self, ParamError> {
        check_range("kn", i.kn, i.kn > 0.0, "kn must be > 0 Pa/m")?;
        let ks = i.ks.unwrap_or(i.kn / 10.0);
        check_range("ks", ks, ks > 0.0, "ks must be > 0 Pa/m")?;
        check_range("tension", i.tension, i.tension > 0.0, "tension must be > 0 Pa for the cohesive law")?;
        check_range("cohesion", i.cohesion, i.cohesion >= 0.0, "cohesion must be >= 0 Pa")?;
        check_range("cohesion_res", i.cohesion_res, i.cohesion_res >= 0.0, "cohesion_res must be >= 0 Pa")?;
        for (k, v) in [("friction", i.friction_deg), ("friction_res", i.friction_res_deg), ("dilation", i.dilation_deg)]
        {
            check_range(k, v, (0.0..90.0).contains(&v), "angles are in degrees, 0 <= angle < 90")?;
        }
        check_range("c1", i.c1, i.c1 > 0.0, "c1 must be > 0")?;
        check_range("c2", i.c2, i.c2 > 0.0, "c2 must be > 0")?;
        let u_p = std::f64::consts::E * i.tension / i.kn;
        let u_c = match i.critical {
            CriticalOpening::Lambda(l) => {
                check_range("lambda_u", l, l >= 1.0, "lambda_u must be >= 1")?;
                l * u_p
            }
            CriticalOpening::FractureEnergy(g) => {
                check_range("k_ic", g, g > 0.0, "k_ic must be > 0 Pa·m^0.5")?;
                u_p + energy_constant(i.c1, i.c2) * g / i.tension
            }
        };
        let shear_crit = i.shear_crit.unwrap_or(5.0 * u_c);
        check_range("shear_crit", shear_crit, shear_crit > 0.0, "shear_crit must be > 0 m")?;
        Ok(Self {
            kn: i.kn,
            ks,
            tension: i.tension,
            cohesion: i.cohesion,
            friction: i.friction_deg.to_radians(),
            cohesion_res: i.cohesion_res,
            friction_res: i.friction_res_deg.to_radians(),
            dilation: i.dilation_deg.to_radians(),
            shear_crit,
            c1: i.c1,
            c2: i.c2,
            u_p,
            u_c,
            shear: ShearParams {
                ks,
                cohesion: i.cohesion,
                tan_friction: i.friction_deg.to_radians().tan(),
                cohesion_res: i.cohesion_res,
                tan_friction_res: i.friction_res_deg.to_radians().tan(),
                tan_dilation: i.dilation_deg.to_radians().tan(),
                shear_crit,
            },
        })
    }

    /// Decayed stiffness `k_ndec = k_n/e` (eq 2.7), Pa/m.
    pub fn kn_dec(&self) -> f64 {
        self.kn / std::f64::consts::E
    }

    fn shear(&self) -> ShearParams {
        self.shear
    }

    /// Normal stress from the law for opening `u`, effective displacement `delta`, history `delta_m`
    /// (already including `delta`), `on_envelope` when loading, `broken` after slip failure. No dilation.
    fn normal(&self, u: f64, delta: f64, delta_m: f64, on_envelope: bool, broken: bool) -> f64 {
        let softened = broken || delta_m > self.u_p;
        if u < 0.0 {
            return if softened { self.kn_dec() * u } else { self.kn * u };
        }
        if broken || delta_m >= self.u_c {
            return 0.0;
        }
        if !softened {
            return self.kn * u * (-delta / self.u_p).exp();
        }
        if delta <= 0.0 {
            return 0.0;
        }
        let d = (delta_m - self.u_p) / (self.u_c - self.u_p);
        let envelope = self.tension * softening(self.c1, self.c2, d);
        let t = if on_envelope { envelope } else { (envelope - self.kn_dec() * (delta_m - delta)).max(0.0) };
        t * (u / delta)
    }

    /// The kernel: new tractions and state after the increment `inc` from state `old`. Inlined into
    /// the contact loop of every codegen unit (`physics::contacts`): the law is chosen once per batch
    /// and this is its innermost call.
    #[inline]
    pub fn update(&self, old: &JointState, inc: &JointIncrement) -> (Traction, JointState) {
        let u = old.u_n + inc.du_n;
        let s = [old.s[0] + inc.ds[0], old.s[1] + inc.ds[1]];
        let s_mag = (s[0] * s[0] + s[1] * s[1]).sqrt();
        let delta = if u >= 0.0 { (u * u + s_mag * s_mag).sqrt() } else { s_mag };
        let on_envelope = delta >= old.delta_m && delta > self.u_p;
        let delta_m = old.delta_m.max(delta);
        let mut sigma = self.normal(u, delta, delta_m, on_envelope, old.broken);
        // Dilation (only after slip, so the bond is broken): the faces touch while u < u_dil, with the
        // compressive stiffness below u = 0 and k_n above (as the Coulomb law's min(0, k_n·(u − u_dil))).
        let dilated = |sigma: f64, u_dil: f64| {
            let elastic = if u >= 0.0 { self.kn * u } else { sigma };
            (elastic - self.kn * u_dil).min(0.0)
        };
        let sigma_before = if old.u_dil > 0.0 { dilated(sigma, old.u_dil) } else { sigma };
        let sh = self.shear().update(old, inc, s, sigma_before);
        let broken = old.broken || sh.first_failure;
        if sh.first_failure {
            sigma = self.normal(u, delta, delta_m, on_envelope, true);
        }
        let u_dil = old.u_dil + sh.du_dil;
        if u_dil > 0.0 {
            sigma = dilated(sigma, u_dil);
        }
        let d = if broken { 1.0 } else { ((delta_m - self.u_p) / (self.u_c - self.u_p)).clamp(0.0, 1.0) };
        let open = d >= 1.0 && sigma >= 0.0;
        let tau = if open && u >= 0.0 { [0.0, 0.0] } else { sh.tau };
        let mut now = 0u8;
        if d > 0.0 && d < 1.0 && u >= 0.0 {
            now |= if on_envelope { flags::TENSION_LOAD } else { flags::TENSION_SOFT };
        } else if d > 0.0 && d < 1.0 {
            now |= flags::TENSION_SOFT;
        }
        if open && u > 0.0 {
            now |= flags::TENSION_OPEN;
        }
        if sh.slipped && !(open && u >= 0.0) {
            now |= flags::SLIP;
        }
        let new = JointState { u_n: u, s, sigma_n: sigma, tau, delta_m, u_dil, broken, now, past: old.past | now };
        (Traction { sigma_n: sigma, tau }, new)
    }
}
