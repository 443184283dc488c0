//! Checks of the schedule: the stages (what each runs for, the keys of its kind, its loads), the
//! cycles and the histories, reported by path like the rest of [`super`].

use super::*;

impl Scenario {
    /// The stages: what each runs for, the keys of its kind, its loads.
    pub(super) fn check_stages(&self, names: &Names) -> std::result::Result<(), PathError> {
        if self.stages.is_empty() {
            return Err(PathError::new("stages", "at least one [[stages]] is required"));
        }
        for (i, s) in self.stages.iter().enumerate() {
            let p = format!("stages.{i}");
            // The name is a field of history.csv, sweep.csv and fos.csv, written as it is.
            if s.name.is_empty() || s.name.contains([',', '"']) || s.name.chars().any(char::is_control) {
                return Err(PathError::new(
                    format!("{p}.name"),
                    "a stage name is a CSV field: give one that is not empty and has no comma, quote or control \
                     character",
                ));
            }
            match (s.steps, s.until, s.duration) {
                (Some(_), None, None) | (None, Some(_), None) | (None, None, Some(_)) => {}
                _ => return Err(PathError::new(p.clone(), "give exactly one of `steps`, `until` or `duration`")),
            }
            if let Some(d) = s.duration {
                positive(format!("{p}.duration"), d, "duration (s)")?;
                if s.kind.rules().mechanical_time && self.mechanics.density_scaling {
                    return Err(PathError::new(
                        format!("{p}.duration"),
                        "a mechanical stage's duration needs physical time; with mechanics.density_scaling the time \
                         step is a fictitious 1 s: give `steps`",
                    ));
                }
            }
            match s.until {
                Some(u) if u != s.kind.rules().until => {
                    let why = match u {
                        Until::Steady => {
                            "until = \"steady\" is for kind = \"thermal\" stages; mechanical stages use \"equilibrium\""
                        }
                        Until::Equilibrium => {
                            "thermal stages run until = \"steady\"; their mechanics always relaxes to equilibrium"
                        }
                    };
                    return Err(PathError::new(format!("{p}.until"), why));
                }
                _ => {}
            }
            if !s.kind.rules().relaxes
                && (s.relax_every.is_some()
                    || s.relax_temperature.is_some()
                    || s.relax_ratio.is_some()
                    || s.relax_max_steps.is_some())
            {
                return Err(PathError::new(p.clone(), "relax_* keys belong to kind = \"thermal\" stages"));
            }
            if s.on_limit.is_some() && s.until.is_none() {
                return Err(PathError::new(
                    format!("{p}.on_limit"),
                    "on_limit says what a stage run `until` a ratio does at max_steps; this stage has no `until`",
                ));
            }
            if s.thermal_increments == Some(0) || s.thermal_increments.is_some_and(|n| n > 1000) {
                return Err(PathError::new(format!("{p}.thermal_increments"), "thermal_increments must be 1 to 1000"));
            }
            if !s.kind.rules().relaxes && s.thermal_increments.is_some() {
                return Err(PathError::new(
                    format!("{p}.thermal_increments"),
                    "thermal_increments is for kind = \"thermal\"",
                ));
            }
            if s.relax_every == Some(0) {
                return Err(PathError::new(format!("{p}.relax_every"), "relax_every must be >= 1"));
            }
            if let Some(t) = s.relax_temperature {
                positive(format!("{p}.relax_temperature"), t, "relax_temperature (K)")?;
            }
            if let Some(r) = s.ratio {
                positive(format!("{p}.ratio"), r, "ratio")?;
            }
            if s.record_every == 0 {
                return Err(PathError::new(format!("{p}.record_every"), "record_every must be >= 1"));
            }
            if let Some(sv) = &s.servo {
                self.check_servo(&p, s, sv, names)?;
            }
            for (k, a) in s.apply.iter().enumerate() {
                let ap = format!("{p}.apply.{k}");
                if a.ramp.is_some() && !s.kind.rules().ramps {
                    return Err(PathError::new(format!("{ap}.ramp"), "ramps are for kind = \"mechanical\" stages"));
                }
                names.group(format!("{ap}.group"), &a.group)?;
                a.validate(&ap)?;
                // Loads of one kind on one group replace each other across stages; within one stage two
                // of the same kind would leave it to the order of the entries: refused.
                // (`in_situ` is a traction.)
                let slot = |k: ApplyKind| if k == ApplyKind::InSitu { ApplyKind::Traction } else { k };
                let load = matches!(
                    slot(a.kind),
                    ApplyKind::Traction | ApplyKind::Pressure | ApplyKind::HeatFlux | ApplyKind::Convection
                );
                if let Some(j) =
                    s.apply[..k].iter().position(|b| load && b.group == a.group && slot(b.kind) == slot(a.kind))
                {
                    return Err(PathError::new(
                        format!("{ap}.kind"),
                        format!(
                            "group '{}' already has a {:?} load in this stage (apply.{j}); give one per group and \
                             kind (a traction and a pressure on one group add)",
                            a.group, a.kind
                        )
                        .to_lowercase(),
                    ));
                }
            }
        }
        Ok(())
    }

    /// A stage's servo: a mechanical stage with a step limit, a group and a component that no other
    /// condition of the stage holds, a direction and a displacement that agree.
    fn check_servo(&self, p: &str, s: &StageSpec, sv: &ServoSpec, names: &Names) -> std::result::Result<(), PathError> {
        let sp = format!("{p}.servo");
        if !s.kind.rules().servo {
            return Err(PathError::new(sp, "a servo drives a platen in kind = \"mechanical\" stages"));
        }
        if s.steps.is_none() {
            return Err(PathError::new(
                sp,
                "a servo stage ends at servo.displacement, with `steps` as its limit: give `steps` (not `until` or \
                 `duration`)",
            ));
        }
        names.group(format!("{sp}.group"), &sv.group)?;
        if !matches!(sv.component.as_str(), "x" | "y" | "z") {
            return Err(PathError::new(format!("{sp}.component"), "component must be \"x\", \"y\" or \"z\""));
        }
        if !(sv.velocity.is_finite() && sv.velocity != 0.0) {
            return Err(PathError::new(
                format!("{sp}.velocity"),
                format!(
                    "velocity is the platen's fastest, its sign the direction: a finite number, not 0 (got {})",
                    sv.velocity
                ),
            ));
        }
        positive(format!("{sp}.force"), sv.force, "force (N, the bound on the unbalanced force)")?;
        if !(sv.displacement.is_finite() && sv.displacement != 0.0 && sv.displacement.signum() == sv.velocity.signum())
        {
            return Err(PathError::new(
                format!("{sp}.displacement"),
                format!(
                    "displacement (m, from the reference positions) must be finite, not 0, and have the sign of velocity \
                     ({:e}; got {})",
                    sv.velocity, sv.displacement
                ),
            ));
        }
        if let Some(g) = sv.gain {
            if !(g > 0.0 && g <= 1.0) {
                return Err(PathError::new(format!("{sp}.gain"), format!("gain must be in (0, 1] (got {g})")));
            }
        }
        match (sv.drop_to, sv.drop_above) {
            (Some(f), Some(above)) => {
                if !(f > 0.0 && f < 1.0) {
                    return Err(PathError::new(
                        format!("{sp}.drop_to"),
                        format!("drop_to is a fraction of the stage's largest load, in (0, 1) (got {f})"),
                    ));
                }
                positive(format!("{sp}.drop_above"), above, "drop_above (N, the load that arms drop_to)")?;
            }
            (Some(_), None) => {
                return Err(PathError::new(
                    format!("{sp}.drop_to"),
                    "drop_to needs drop_above: the load (N) past which the largest load counts as a peak (above the \
                     start's noise, below the expected peak)",
                ))
            }
            (None, Some(_)) => {
                return Err(PathError::new(
                    format!("{sp}.drop_above"),
                    "drop_above arms drop_to: give drop_to (the fraction of the peak load that ends the stage) too",
                ))
            }
            (None, None) => {}
        }
        let bit = 1u8 << sv.axis();
        for (k, a) in s.apply.iter().enumerate() {
            let holds = match a.kind {
                ApplyKind::Fixed | ApplyKind::Free => a.mask() & bit != 0,
                ApplyKind::Velocity => [a.x, a.y, a.z][sv.axis()].is_some(),
                _ => false,
            };
            if holds && a.group == sv.group {
                return Err(PathError::new(
                    format!("{p}.apply.{k}"),
                    format!(
                        "the stage's servo drives {} of group '{}'; a {} condition on it in the same stage would fight it",
                        sv.component,
                        sv.group,
                        format!("{:?}", a.kind).to_lowercase()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The `[[cycles]]` groups: existing stages in order, not overlapping.
    pub(super) fn check_cycles(&self) -> std::result::Result<(), PathError> {
        let mut covered = vec![false; self.stages.len()];
        for (i, c) in self.cycles.iter().enumerate() {
            let p = format!("cycles.{i}");
            let find = |key: &str, name: &str| -> std::result::Result<usize, PathError> {
                let hits: Vec<usize> =
                    self.stages.iter().enumerate().filter(|(_, s)| s.name == name).map(|(k, _)| k).collect();
                match hits[..] {
                    [k] => Ok(k),
                    [] => Err(PathError::new(format!("{p}.{key}"), format!("no stage named '{name}'"))),
                    _ => Err(PathError::new(
                        format!("{p}.{key}"),
                        format!("stage name '{name}' is used {} times; a cycle needs unique names", hits.len()),
                    )),
                }
            };
            let (f, l) = (find("first", &c.first)?, find("last", &c.last)?);
            if l < f {
                return Err(PathError::new(
                    format!("{p}.last"),
                    format!("stage '{}' comes before '{}' in the file", c.last, c.first),
                ));
            }
            if c.repeat == 0 {
                return Err(PathError::new(format!("{p}.repeat"), "repeat must be >= 1"));
            }
            if covered[f..=l].iter().any(|&x| x) {
                return Err(PathError::new(p, "cycles must not overlap"));
            }
            covered[f..=l].iter_mut().for_each(|x| *x = true);
        }
        Ok(())
    }

    /// The history columns: the joints, groups and components they name.
    pub(super) fn check_history(&self, names: &Names) -> std::result::Result<(), PathError> {
        for (i, h) in self.history.iter().enumerate() {
            let p = format!("history.{i}");
            if let Some(f) = h.scale {
                if !f.is_finite() || f == 0.0 {
                    return Err(PathError::new(
                        format!("{p}.scale"),
                        format!("scale must be finite and non-zero (got {f})"),
                    ));
                }
            }
            use Quantity::*;
            match h.quantity {
                JointOpening | JointStress | JointShear | JointShearStress => match &h.joint {
                    Some(j) => names.joint(format!("{p}.joint"), j)?,
                    None => return Err(PathError::new(p, "joint quantities need `joint`")),
                },
                Displacement => {
                    match &h.group {
                        Some(g) => names.group(format!("{p}.group"), g)?,
                        None => return Err(PathError::new(p, "displacement needs `group`")),
                    }
                    match h.component.as_deref() {
                        Some("x" | "y" | "z") => {}
                        _ => {
                            return Err(PathError::new(
                                format!("{p}.component"),
                                "component must be \"x\", \"y\" or \"z\"",
                            ))
                        }
                    }
                }
                FailedNow | FailedPast => {
                    if let Some(j) = &h.joint {
                        names.joint(format!("{p}.joint"), j)?;
                    }
                    match h.flag.as_deref() {
                        Some(f) if crate::laws::joint::flags::NAMES.contains(&f) => {}
                        _ => {
                            return Err(PathError::new(
                                format!("{p}.flag"),
                                "flag must be one of tension_load, tension_soft, tension_open, slip",
                            ))
                        }
                    }
                }
                UnbalancedRatio | UnbalancedForce | ThermalTime | Cycle | FlowTime => {}
                UnbalancedAt => {
                    if !matches!(h.component.as_deref(), Some("x" | "y" | "z")) {
                        return Err(PathError::new(
                            format!("{p}.component"),
                            "unbalanced_at needs component = \"x\", \"y\" or \"z\"",
                        ));
                    }
                }
                FractureLength => {
                    match &h.point {
                        Some(x) => coordinate(format!("{p}.point"), x)?,
                        None => return Err(PathError::new(p, "fracture_length needs `point` = [x, y, z] (the well)")),
                    }
                    if !matches!(h.component.as_deref(), None | Some("x" | "y" | "z")) {
                        return Err(PathError::new(
                            format!("{p}.component"),
                            "component must be \"x\", \"y\" or \"z\"",
                        ));
                    }
                }
                FluidPressure | FluidAperture | FluidTemperature => match &h.point {
                    Some(x) => coordinate(format!("{p}.point"), x)?,
                    None => return Err(PathError::new(p, "point quantities need `point` = [x, y, z]")),
                },
                FluidInjected | FluidOutflow | FluidStored | WetNodes => {
                    if let Some(g) = &h.group {
                        names.group(format!("{p}.group"), g)?;
                    }
                }
                Temperature => match &h.group {
                    Some(g) => names.group(format!("{p}.group"), g)?,
                    None => return Err(PathError::new(p, "temperature needs `group`")),
                },
                ZoneStress => {
                    match &h.cuboid {
                        Some(b) => coordinate(format!("{p}.box"), b)?,
                        None => {
                            return Err(PathError::new(
                                p,
                                "zone_stress needs `box` = [xmin, ymin, zmin, xmax, ymax, zmax]",
                            ))
                        }
                    }
                    const STRESS: [&str; 10] =
                        ["xx", "yy", "zz", "xy", "yz", "zx", "mean", "von_mises", "max_principal", "min_principal"];
                    if !h.component.as_deref().is_some_and(|c| STRESS.contains(&c)) {
                        return Err(PathError::new(
                            format!("{p}.component"),
                            "component must be one of xx, yy, zz, xy, yz, zx, mean, von_mises, max_principal, min_principal",
                        ));
                    }
                }
                Reaction | BlockDisplacement | BlockRotation | PointDisplacement | PointVelocity | PointTemperature => {
                    let point = matches!(h.quantity, PointDisplacement | PointVelocity | PointTemperature);
                    if point {
                        match &h.point {
                            Some(x) => coordinate(format!("{p}.point"), x)?,
                            None => return Err(PathError::new(p, "point quantities need `point` = [x, y, z]")),
                        }
                    } else {
                        match &h.group {
                            Some(g) => names.group(format!("{p}.group"), g)?,
                            None => return Err(PathError::new(p, "this quantity needs `group`")),
                        }
                    }
                    if h.quantity != PointTemperature && !matches!(h.component.as_deref(), Some("x" | "y" | "z")) {
                        return Err(PathError::new(
                            format!("{p}.component"),
                            "component must be \"x\", \"y\" or \"z\"",
                        ));
                    }
                }
            }
        }
        Ok(())
    }
}
