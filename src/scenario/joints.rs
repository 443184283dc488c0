//! Joint definitions as a scenario gives them (`[[joints]]`): a name, a law with its keys (each law's
//! keys and defaults in its own file of `laws::joint`), and what belongs to the joint whatever its law.
//! Units as in scenarios: stiffnesses Pa/m, strengths Pa, angles degrees, conductances W/(m²·K).

use crate::laws::joint::spec::{KeyKind, KeyValue, SetError};
use crate::laws::joint::{LawKind, LawSpec};
use serde::{Deserialize, Serialize};

/// A joint definition: a name, a law with its keys (`law = "cohesive"` or `"coulomb"`; each law's keys and
/// defaults are in its own file of `laws::joint`), and what belongs to the joint whatever its law.
///
/// Read by hand rather than as a serde-tagged enum: serde buffers a tagged table before it knows the
/// variant, and TOML's spans are lost with the buffer (every error inside a joint would point at its
/// `[[joints]]` line). Here each value is read as its key says, where it stands, so a wrong type is
/// reported at the value; a key no law takes, or one of another law, is kept in `stray` and refused by
/// [`Scenario::validate`](super::Scenario::validate) at its own line.
#[derive(Clone, Debug, Serialize)]
pub struct JointSpec {
    /// Name referenced by cuts, joint sets and Voronoi.
    pub name: String,
    /// The law and its keys.
    #[serde(flatten)]
    pub law: LawSpec,
    /// Heat conductance of the closed joint (W/(m²·K)); default `k^T/Δz_min`, one zone layer.
    pub conductance: Option<f64>,
    /// The joint carries fluid: flow nodes on its sub-contacts (`[flow]`), default false.
    pub flow: bool,
    /// Keys the law refused: `(key, why)`, in file order (reported by validation).
    #[serde(skip)]
    pub stray: Vec<(String, String)>,
}

/// The keys of a joint table that are the joint's, not its law's.
const JOINT_KEYS: [&str; 4] = ["name", "law", "conductance", "flow"];

/// A key of a joint table as read: a value of the kind some law gives the key, or a key no law takes.
enum JointEntry {
    Value(KeyValue),
    Unknown,
}

impl<'de> Deserialize<'de> for JointSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = JointSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a joint table (name, law and the law's keys)")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> std::result::Result<JointSpec, A::Error> {
                let (mut name, mut law, mut conductance, mut flow) = (None, None, None, false);
                let mut entries: Vec<(String, JointEntry)> = Vec::new();
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "name" => name = Some(map.next_value::<String>()?),
                        "law" => law = Some(map.next_value::<LawKind>()?),
                        "conductance" => conductance = Some(map.next_value::<f64>()?),
                        "flow" => flow = map.next_value::<bool>()?,
                        _ => {
                            let entry = match LawSpec::kind_of(&key) {
                                Some(KeyKind::Number(_)) => JointEntry::Value(KeyValue::Number(map.next_value()?)),
                                Some(KeyKind::Word(_)) => JointEntry::Value(KeyValue::Word(map.next_value()?)),
                                None => {
                                    map.next_value::<serde::de::IgnoredAny>()?;
                                    JointEntry::Unknown
                                }
                            };
                            entries.push((key, entry));
                        }
                    }
                }
                let name = name.ok_or_else(|| serde::de::Error::missing_field("name"))?;
                let mut law = LawSpec::new(law.ok_or_else(|| serde::de::Error::missing_field("law"))?);
                let mut stray = Vec::new();
                for (key, entry) in entries {
                    let why = match entry {
                        JointEntry::Unknown => {
                            let keys: Vec<&str> = JOINT_KEYS.into_iter().chain(law.keys().map(|(k, _)| *k)).collect();
                            format!("unknown field `{key}`, expected one of {}", keys.join(", "))
                        }
                        JointEntry::Value(v) => match law.set(&key, &v) {
                            Ok(()) => continue,
                            Err(SetError::Refused(why)) => why,
                            Err(SetError::NotOfThisLaw) => format!(
                                "`{key}` belongs to law \"{}\", not \"{}\"",
                                LawSpec::law_of(&key).unwrap_or("?"),
                                law.name()
                            ),
                        },
                    };
                    stray.push((key, why));
                }
                Ok(JointSpec { name, law, conductance, flow, stray })
            }
        }
        d.deserialize_map(Visit)
    }
}
