//! Checks of what stages apply — boundary and fluid conditions (`ApplySpec`) — and of the fluid
//! settings, hydro stages and fluid histories (`[flow]`), reported by path like the rest of
//! `validate.rs`.

use super::validate::positive;
use super::*;
use crate::scenario::source::PathError;

impl Scenario {
    /// `[flow]`, hydro stages and the joints that carry fluid.
    pub(super) fn validate_flow(&self) -> std::result::Result<(), PathError> {
        let f = &self.flow;
        positive("flow.bulk_modulus".into(), f.bulk_modulus, "bulk_modulus K_w (Pa)")?;
        positive("flow.viscosity".into(), f.viscosity, "viscosity η (Pa·s)")?;
        positive("flow.density".into(), f.density, "density (kg/m3)")?;
        positive("flow.residual_aperture".into(), f.residual_aperture, "residual_aperture (m)")?;
        positive("flow.max_aperture".into(), f.max_aperture, "max_aperture (m)")?;
        if f.residual_aperture > f.max_aperture {
            return Err(PathError::new(
                "flow.residual_aperture",
                format!(
                    "residual_aperture ({:e} m) must not exceed max_aperture ({:e} m)",
                    f.residual_aperture, f.max_aperture
                ),
            ));
        }
        if !(f.aperture_zero.is_finite() && f.aperture_zero >= 0.0) {
            return Err(PathError::new("flow.aperture_zero", "aperture_zero must be a finite number >= 0 (m)"));
        }
        if !f.dry_pressure.is_finite() {
            return Err(PathError::new("flow.dry_pressure", "dry_pressure must be finite (Pa)"));
        }
        if !(f.safety > 0.0 && f.safety <= 1.0) {
            return Err(PathError::new("flow.safety", "safety must be in (0, 1]"));
        }
        positive("flow.specific_heat".into(), f.specific_heat, "specific_heat c_f (J/(kg·K))")?;
        for (name, v) in [("conductivity", f.conductivity), ("heat_transfer", f.heat_transfer)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(PathError::new(format!("flow.{name}"), format!("{name} must be a finite number >= 0")));
            }
        }
        let carries = self.joints.iter().any(|j| j.flow);
        for (i, h) in self.history.iter().enumerate() {
            use Quantity::*;
            let fluid = matches!(
                h.quantity,
                FluidPressure
                    | FluidAperture
                    | FluidTemperature
                    | FluidInjected
                    | FluidOutflow
                    | FluidStored
                    | WetNodes
                    | FractureLength
            );
            if fluid && !carries {
                return Err(PathError::new(
                    format!("history.{i}.quantity"),
                    "fluid quantities need a joint that carries fluid: set `flow = true` on a [[joints]] entry",
                ));
            }
        }
        for (i, s) in self.stages.iter().enumerate() {
            let p = format!("stages.{i}");
            match (s.kind.rules().flows, s.flow_interval) {
                (true, Some(t)) => positive(format!("{p}.flow_interval"), t, "flow_interval (s)")?,
                (true, None) => {
                    return Err(PathError::new(
                        p,
                        "hydro stages need `flow_interval` (s): the fluid time of one step (a mechanical step, \
                         then the flow over it)",
                    ))
                }
                (false, Some(_)) => {
                    return Err(PathError::new(format!("{p}.flow_interval"), "flow_interval is for kind = \"hydro\""))
                }
                (false, None) => {}
            }
            if s.kind.rules().flows && !carries {
                return Err(PathError::new(
                    format!("{p}.kind"),
                    "a hydro stage needs a joint that carries fluid: set `flow = true` on a [[joints]] entry",
                ));
            }
            for (k, a) in s.apply.iter().enumerate() {
                let fluid = matches!(a.kind, ApplyKind::Injection | ApplyKind::FluidPressure | ApplyKind::FluidFree);
                if fluid && !carries {
                    return Err(PathError::new(
                        format!("{p}.apply.{k}.kind"),
                        "fluid conditions need a joint that carries fluid: set `flow = true` on a [[joints]] entry",
                    ));
                }
            }
        }
        Ok(())
    }
}

impl ApplySpec {
    pub(super) fn validate(&self, p: &str) -> std::result::Result<(), PathError> {
        let comps_ok =
            self.components.as_ref().map(|c| c.iter().all(|s| matches!(s.as_str(), "x" | "y" | "z"))).unwrap_or(true);
        if !comps_ok {
            return Err(PathError::new(format!("{p}.components"), "components are any of \"x\", \"y\", \"z\""));
        }
        let vel = self.x.is_some() || self.y.is_some() || self.z.is_some();
        if self.stop.is_some() && self.kind != ApplyKind::Free {
            return Err(PathError::new(format!("{p}.stop"), "stop is for `free` (release and stop)"));
        }
        match self.ramp {
            Some(0) => return Err(PathError::new(format!("{p}.ramp"), "ramp must be >= 1 (steps)")),
            Some(_) if !matches!(self.kind, ApplyKind::Traction | ApplyKind::Pressure) => {
                return Err(PathError::new(format!("{p}.ramp"), "ramp is for `traction` and `pressure` loads"))
            }
            _ => {}
        }
        if let Some(t) = self.temperature {
            if !matches!(self.kind, ApplyKind::Injection | ApplyKind::FluidPressure) {
                return Err(PathError::new(
                    format!("{p}.temperature"),
                    "`temperature` is the temperature of entering fluid: only for `injection` and `fluid_pressure` \
                     (a held rock temperature is kind = \"temperature\" with `value`)",
                ));
            }
            if !(t.is_finite() && t > 0.0) {
                return Err(PathError::new(
                    format!("{p}.temperature"),
                    format!("the fluid temperature must be a finite number > 0 K (got {t})"),
                ));
            }
        }
        match self.kind {
            ApplyKind::Fixed | ApplyKind::Free if vel || self.value.is_some() => {
                return Err(PathError::new(p.to_string(), "`fixed` and `free` take only `components`"));
            }
            ApplyKind::Velocity => {
                if !vel {
                    return Err(PathError::new(p.to_string(), "`velocity` needs at least one of `x`, `y`, `z` (m/s)"));
                }
                if self.components.is_some() || self.value.is_some() {
                    return Err(PathError::new(p.to_string(), "`velocity` takes only `x`, `y`, `z`"));
                }
            }
            ApplyKind::Traction => {
                self.traction().map_err(|m| PathError::new(format!("{p}.value"), m))?;
            }
            ApplyKind::InSitu if vel || self.value.is_some() || self.components.is_some() => {
                return Err(PathError::new(
                    p.to_string(),
                    "`in_situ` takes no value: the traction is the model's in-situ stress (model.initial_stress, \
                     model.in_situ) on each face",
                ));
            }
            ApplyKind::Temperature | ApplyKind::HeatFlux => {
                self.pressure().map_err(|_| {
                    PathError::new(format!("{p}.value"), "needs `value` (K for temperature, W/m2 for heat_flux)")
                })?;
            }
            ApplyKind::Convection => {
                self.pressure()
                    .map_err(|_| PathError::new(format!("{p}.value"), "convection needs `value` = T_ext (K)"))?;
                match self.h {
                    Some(h) if h > 0.0 && h.is_finite() => {}
                    _ => return Err(PathError::new(format!("{p}.h"), "convection needs `h` > 0 (W/(m2 K))")),
                }
            }
            ApplyKind::Injection => {
                let q = self.pressure().map_err(|_| {
                    PathError::new(format!("{p}.value"), "injection needs `value` = rate (m3/s, a number)")
                })?;
                if !(q.is_finite() && q >= 0.0) {
                    return Err(PathError::new(
                        format!("{p}.value"),
                        format!("the injection rate must be a finite number >= 0 m3/s (got {q})"),
                    ));
                }
            }
            ApplyKind::FluidPressure => {
                let v = self.pressure().map_err(|_| {
                    PathError::new(format!("{p}.value"), "fluid_pressure needs `value` = p (Pa, a number)")
                })?;
                if !v.is_finite() {
                    return Err(PathError::new(format!("{p}.value"), format!("the pressure must be finite (got {v})")));
                }
            }
            ApplyKind::Pressure => {
                self.pressure().map_err(|m| PathError::new(format!("{p}.value"), m))?;
            }
            _ => {}
        }
        Ok(())
    }

    /// The traction vector of a `traction` condition.
    pub fn traction(&self) -> std::result::Result<[f64; 3], String> {
        let arr = self.value.as_ref().and_then(|v| v.as_array()).ok_or("traction needs `value = [tx, ty, tz]` (Pa)")?;
        let v: Vec<f64> =
            arr.iter().filter_map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64))).collect();
        if v.len() != 3 || arr.len() != 3 {
            return Err("traction needs `value = [tx, ty, tz]` (Pa), three numbers".into());
        }
        Ok([v[0], v[1], v[2]])
    }

    /// The pressure of a `pressure` condition.
    pub fn pressure(&self) -> std::result::Result<f64, String> {
        self.value
            .as_ref()
            .and_then(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
            .ok_or_else(|| "pressure needs `value = p` (Pa, a number)".to_string())
    }

    /// Component mask (bit 0 = x) for `fixed` / `free`.
    pub fn mask(&self) -> u8 {
        match &self.components {
            None => 0b111,
            Some(c) => c.iter().fold(0, |m, s| {
                m | match s.as_str() {
                    "x" => 1,
                    "y" => 2,
                    _ => 4,
                }
            }),
        }
    }
}
