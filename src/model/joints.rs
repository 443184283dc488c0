//! Joint definitions resolved against the built model: the default normal stiffness of eq 2.9 from the
//! smallest zone height on each joint's faces, the laws' derived openings (u_p, u_c), heat conductances,
//! and the laws each stage sets (`stages.N.joints`). Stiffnesses in Pa/m, strengths in Pa, angles as given
//! (degrees) in the scenario.

use super::*;
use crate::laws::joint::spec::{KeyValue, RockInput};
use crate::scenario::{JointSpec, PathError, Scenario};

pub(super) fn resolve_joints(m: &mut Model, scenario: &Scenario) -> Result<(), PathError> {
    let mut dz = vec![f64::INFINITY; scenario.joints.len()];
    for c in 0..m.contacts.a.len() {
        let j = m.contacts.joint[c] as usize;
        for (b, f) in [m.contacts.a[c], m.contacts.b[c]] {
            dz[j] = dz[j].min(m.blocks.face_width[b as usize][f as usize]);
        }
    }
    for (i, j) in scenario.joints.iter().enumerate() {
        let p = format!("joints.{i}");
        let law = resolve_law(m, scenario, j, dz[i], &p)?;
        let conductance = match j.conductance {
            Some(h) if h >= 0.0 && h.is_finite() => h,
            Some(h) => {
                return Err(PathError::new(
                    format!("{p}.conductance"),
                    format!("conductance must be >= 0 W/(m2 K) (got {h})"),
                ))
            }
            None if dz[i].is_finite() => m.thermal.conductivity / dz[i],
            None => 0.0,
        };
        m.joints.push(JointDef { name: j.name.clone(), law, conductance, flow: j.flow });
    }
    resolve_stage_laws(m, scenario, &dz)
}

/// The law of joint definition `j` (errors at path `p`): its stiffness from eq 2.9 with the smallest
/// adjoining zone height `dz` unless given, its strengths, and for the cohesive law the openings.
fn resolve_law(m: &Model, scenario: &Scenario, j: &JointSpec, dz: f64, p: &str) -> Result<JointLaw, PathError> {
    let rock =
        RockInput { young: scenario.rock.young, poisson: scenario.rock.poisson, p_modulus: m.elastic.p_modulus() };
    j.law.resolve(&rock, dz).map_err(|e| PathError::new(format!("{p}.{}", e.key), e.allowed))
}

/// The joint laws each stage sets (`stages.N.joints`): the definition as the scenario gives it with every
/// change of this and earlier stages applied, resolved like the definitions themselves.
fn resolve_stage_laws(m: &mut Model, scenario: &Scenario, dz: &[f64]) -> Result<(), PathError> {
    let mut current: Vec<JointSpec> = scenario.joints.clone();
    for (s, stage) in scenario.stages.iter().enumerate() {
        let mut laws = Vec::new();
        for (k, c) in stage.joints.iter().enumerate() {
            let p = format!("stages.{s}.joints.{k}");
            let Some(i) = scenario.joints.iter().position(|j| j.name == c.name) else {
                return Err(PathError::new(format!("{p}.name"), format!("no joint named '{}'", c.name)));
            };
            let j = &mut current[i];
            for (key, v) in c.values() {
                // Every key of a change is one every law takes.
                j.law
                    .set(key, &KeyValue::Number(v))
                    .map_err(|_| PathError::new(format!("{p}.{key}"), "not a joint key"))?;
            }
            laws.push((i as u32, resolve_law(m, scenario, j, dz[i], &p)?));
        }
        m.stage_laws.push(laws);
    }
    Ok(())
}
