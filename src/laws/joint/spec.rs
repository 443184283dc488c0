//! Joint laws as the scenario gives them ([`LawSpec`], one variant per law, tagged by `law`) and as the
//! step uses them ([`JointLaw`], the resolved parameters). Each law's spec — its keys, their defaults
//! (held once, in its `Default`), how a key is set, how it resolves to parameters — is in the law's own
//! file (`cohesive.rs`, `coulomb.rs`) beside its `update`; this file only dispatches. A new law is one
//! file plus an arm in each `match` here (the compiler lists them).
//!
//! Keys shared by every law (stiffness and the Coulomb shear part, eqs 2.9, 2.12–2.14) are [`SlipSpec`].
//! Units as in scenarios: stiffnesses Pa/m, strengths Pa, angles degrees, lengths m.

use super::cohesive::CohesiveSpec;
use super::coulomb::CoulombSpec;
use super::{CohesiveParams, CoulombParams, ParamError};
use serde::{Deserialize, Serialize};

/// The law selector of a joint (`law = "..."`).
#[derive(Clone, Copy, Debug, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum LawKind {
    /// The paper's cohesive crack model.
    Cohesive,
    /// Coulomb slip with residual strength and brittle tension.
    Coulomb,
}

/// What a law's scenario key holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KeyKind {
    /// A number, in the unit given.
    Number(&'static str),
    /// One of these words.
    Word(&'static [&'static str]),
}

/// A value read for a law's key.
#[derive(Clone, Debug, PartialEq)]
pub enum KeyValue {
    /// A number.
    Number(f64),
    /// A word.
    Word(String),
}

/// Why a key cannot be set on a law.
#[derive(Clone, Debug, PartialEq)]
pub enum SetError {
    /// The law does not take this key.
    NotOfThisLaw,
    /// The value is not one the key takes (the message says what is allowed).
    Refused(String),
}

/// The keys every law takes: stiffnesses and the Coulomb shear part.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SlipSpec {
    /// Normal stiffness (Pa/m); `None`: eq 2.9, `kn_factor·max(K + 4G/3)/Δz_min`.
    pub kn: Option<f64>,
    /// Shear stiffness (Pa/m); `None`: `kn/10`.
    pub ks: Option<f64>,
    /// N of eq 2.9 (-).
    pub kn_factor: f64,
    /// Tensile strength f_t (Pa); required.
    pub tension: Option<f64>,
    /// Cohesion c (Pa); required.
    pub cohesion: Option<f64>,
    /// Friction angle φ (deg); required.
    pub friction: Option<f64>,
    /// Residual cohesion (Pa).
    pub cohesion_res: f64,
    /// Residual friction angle (deg); `None`: `friction`.
    pub friction_res: Option<f64>,
    /// Dilation angle ψ (deg).
    pub dilation: f64,
    /// Critical shear displacement s_c (m); `None`: the law's default.
    pub shear_crit: Option<f64>,
}

impl Default for SlipSpec {
    fn default() -> Self {
        Self {
            kn: None,
            ks: None,
            kn_factor: 5.0,
            tension: None,
            cohesion: None,
            friction: None,
            cohesion_res: 0.0,
            friction_res: None,
            dilation: 0.0,
            shear_crit: None,
        }
    }
}

/// The keys of [`SlipSpec`], with their units.
pub const SLIP_KEYS: &[(&str, KeyKind)] = &[
    ("kn", KeyKind::Number("Pa/m")),
    ("ks", KeyKind::Number("Pa/m")),
    ("kn_factor", KeyKind::Number("-")),
    ("tension", KeyKind::Number("Pa")),
    ("cohesion", KeyKind::Number("Pa")),
    ("friction", KeyKind::Number("degrees")),
    ("cohesion_res", KeyKind::Number("Pa")),
    ("friction_res", KeyKind::Number("degrees")),
    ("dilation", KeyKind::Number("degrees")),
    ("shear_crit", KeyKind::Number("m")),
];

/// The keys a joint must give, whatever its law.
pub const REQUIRED: [&str; 3] = ["tension", "cohesion", "friction"];

/// The number a [`KeyKind::Number`] key was given (the parser reads each key as its kind says).
pub(crate) fn number(key: &str, v: &KeyValue) -> Result<f64, SetError> {
    match v {
        KeyValue::Number(x) => Ok(*x),
        KeyValue::Word(w) => Err(SetError::Refused(format!("`{key}` takes a number, not \"{w}\""))),
    }
}

impl SlipSpec {
    /// Sets `key`; [`SetError::NotOfThisLaw`] when it is not one of [`SLIP_KEYS`].
    pub fn set(&mut self, key: &str, v: &KeyValue) -> Result<(), SetError> {
        let x = number(key, v);
        match key {
            "kn" => self.kn = Some(x?),
            "ks" => self.ks = Some(x?),
            "kn_factor" => self.kn_factor = x?,
            "tension" => self.tension = Some(x?),
            "cohesion" => self.cohesion = Some(x?),
            "friction" => self.friction = Some(x?),
            "cohesion_res" => self.cohesion_res = x?,
            "friction_res" => self.friction_res = Some(x?),
            "dilation" => self.dilation = x?,
            "shear_crit" => self.shear_crit = Some(x?),
            _ => return Err(SetError::NotOfThisLaw),
        }
        Ok(())
    }

    /// The normal stiffness (Pa/m): as given, else eq 2.9 from the rock's P-wave modulus `k + 4G/3`
    /// (Pa) and the smallest zone height `dz` (m) on the joint's faces; any positive value (1) when no
    /// contact uses the joint (`dz` infinite).
    pub fn normal_stiffness(&self, p_modulus: f64, dz: f64) -> f64 {
        match self.kn {
            Some(k) => k,
            None if !dz.is_finite() => 1.0,
            None => self.kn_factor * p_modulus / dz,
        }
    }

    /// The first required key not given.
    pub fn missing(&self) -> Option<&'static str> {
        REQUIRED
            .into_iter()
            .zip([self.tension, self.cohesion, self.friction])
            .find(|(_, v)| v.is_none())
            .map(|(k, _)| k)
    }

    /// Residual friction (deg): as given, else the peak friction.
    pub fn friction_res(&self) -> f64 {
        self.friction_res.or(self.friction).unwrap_or(0.0)
    }
}

/// The rock a law is resolved against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RockInput {
    /// Young's modulus E (Pa).
    pub young: f64,
    /// Poisson's ratio ν (-).
    pub poisson: f64,
    /// P-wave modulus `K + 4G/3` (Pa), for eq 2.9.
    pub p_modulus: f64,
}

/// A joint law as the scenario gives it: the `law` tag and that law's keys with their defaults.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "law", rename_all = "lowercase")]
pub enum LawSpec {
    /// `law = "cohesive"`.
    Cohesive(CohesiveSpec),
    /// `law = "coulomb"`.
    Coulomb(CoulombSpec),
}

/// Every law, for the messages that name the law a key belongs to.
const ALL: [LawKind; 2] = [LawKind::Cohesive, LawKind::Coulomb];

impl LawSpec {
    /// The law `kind` with every key at its default.
    pub fn new(kind: LawKind) -> Self {
        match kind {
            LawKind::Cohesive => LawSpec::Cohesive(CohesiveSpec::default()),
            LawKind::Coulomb => LawSpec::Coulomb(CoulombSpec::default()),
        }
    }

    /// The law's name, as `law = "..."` writes it.
    pub fn name(&self) -> &'static str {
        match self {
            LawSpec::Cohesive(_) => "cohesive",
            LawSpec::Coulomb(_) => "coulomb",
        }
    }

    /// The keys the law takes besides [`SLIP_KEYS`].
    pub fn own_keys(&self) -> &'static [(&'static str, KeyKind)] {
        match self {
            LawSpec::Cohesive(_) => CohesiveSpec::KEYS,
            LawSpec::Coulomb(_) => CoulombSpec::KEYS,
        }
    }

    /// The keys the law takes.
    pub fn keys(&self) -> impl Iterator<Item = &'static (&'static str, KeyKind)> {
        SLIP_KEYS.iter().chain(self.own_keys())
    }

    /// What `key` holds in whichever law takes it (`None`: no law does), so a parser can read it
    /// before it knows the law.
    pub fn kind_of(key: &str) -> Option<KeyKind> {
        ALL.iter().flat_map(|&k| LawSpec::new(k).keys().collect::<Vec<_>>()).find(|(n, _)| *n == key).map(|(_, k)| *k)
    }

    /// The name of the first law that takes `key`.
    pub fn law_of(key: &str) -> Option<&'static str> {
        ALL.iter().map(|&k| LawSpec::new(k)).find(|l| l.keys().any(|(n, _)| *n == key)).map(|l| l.name())
    }

    /// The shared keys.
    pub fn slip(&self) -> &SlipSpec {
        match self {
            LawSpec::Cohesive(s) => &s.slip,
            LawSpec::Coulomb(s) => &s.slip,
        }
    }

    /// Sets `key` to `v`.
    pub fn set(&mut self, key: &str, v: &KeyValue) -> Result<(), SetError> {
        match self {
            LawSpec::Cohesive(s) => s.set(key, v),
            LawSpec::Coulomb(s) => s.set(key, v),
        }
    }

    /// Checks of the keys together, before the model is built: the key at fault and why.
    pub fn check(&self) -> Result<(), ParamError> {
        match self {
            LawSpec::Cohesive(s) => s.check(),
            LawSpec::Coulomb(_) => Ok(()),
        }
    }

    /// The resolved law, against the rock and the smallest zone height `dz` (m) on the joint's faces
    /// (infinite when no contact uses it). Errors name the key at fault.
    pub fn resolve(&self, rock: &RockInput, dz: f64) -> Result<JointLaw, ParamError> {
        Ok(match self {
            LawSpec::Cohesive(s) => JointLaw::Cohesive(s.resolve(rock, dz)?),
            LawSpec::Coulomb(s) => JointLaw::Coulomb(s.resolve(rock, dz)?),
        })
    }
}

/// A resolved joint law: the parameters the step's contact loop uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointLaw {
    /// The paper's cohesive crack model.
    Cohesive(CohesiveParams),
    /// Coulomb slip with residual strength.
    Coulomb(CoulombParams),
}

impl JointLaw {
    /// Normal stiffness (Pa/m), for the time step.
    pub fn kn(&self) -> f64 {
        match self {
            JointLaw::Cohesive(p) => p.kn,
            JointLaw::Coulomb(p) => p.kn,
        }
    }
    /// Shear stiffness (Pa/m).
    pub fn ks(&self) -> f64 {
        match self {
            JointLaw::Cohesive(p) => p.ks,
            JointLaw::Coulomb(p) => p.ks,
        }
    }
    /// Tensile strength f_t (Pa).
    pub fn tension(&self) -> f64 {
        match self {
            JointLaw::Cohesive(p) => p.tension,
            JointLaw::Coulomb(p) => p.tension,
        }
    }
}
