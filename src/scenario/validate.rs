//! Checks of scenario values that need no geometry, reported by path (`joints.0.kn`) and located by
//! [`ScenarioSource::locate`](super::ScenarioSource::locate).

use super::*;

mod schedule;

pub(super) fn positive(path: String, v: f64, what: &str) -> std::result::Result<(), PathError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(PathError::new(path, format!("{what} must be a finite number > 0 (got {v})")))
    }
}

/// Largest coordinate or length a scenario may give (m): 10 000 km. Beyond it the geometry kernel's
/// tolerances and the zone estimates lose meaning (and huge extents made `check` spin).
pub const EXTENT_LIMIT: f64 = 1e7;
/// Most sectors of an annulus (each is a block).
pub const MAX_SECTORS: usize = 100_000;
/// Most Voronoi cells (each is a block).
pub const MAX_CELLS: u64 = 1_000_000;
/// Most blocks `model.random_planes` makes: each cut searches the largest block, so the build grows
/// faster than the count (measured by `granite check` with coarse zones on this 2-core machine: 50 000
/// blocks 5 s, 100 000 12 s; 10⁶ would take minutes before a single step).
pub const MAX_RANDOM_BLOCKS: u64 = 200_000;
/// Most radial bins of a profile.
pub const MAX_BINS: usize = 100_000;

/// A coordinate: finite and within ±[`EXTENT_LIMIT`].
pub(super) fn coordinate(path: String, v: &[f64]) -> std::result::Result<(), PathError> {
    match v.iter().find(|x| !(x.is_finite() && x.abs() <= EXTENT_LIMIT)) {
        Some(x) => {
            Err(PathError::new(path, format!("coordinates must be finite and within ±{EXTENT_LIMIT:e} m (got {x:e})")))
        }
        None => Ok(()),
    }
}

impl Scenario {
    /// Checks values that do not need the geometry, section by section in file order: the model and
    /// materials, the mechanics, the joints and what names them, the groups, the stages, the cycles,
    /// the histories. Geometry-dependent checks (empty blocks, empty groups, derived stiffness) are made
    /// by the model builder.
    pub fn validate(&self) -> std::result::Result<(), PathError> {
        self.check_model()?;
        self.check_mechanics()?;
        let joints = self.check_joints()?;
        let groups = self.check_groups()?;
        let names = Names { joints, groups };
        self.check_stages(&names)?;
        self.check_cycles()?;
        self.check_history(&names)
    }

    /// The domain, the cuts and generators, the outputs' geometry, the rock and the thermal settings.
    fn check_model(&self) -> std::result::Result<(), PathError> {
        let d = &self.model.domain;
        if let Some(b) = &d.cuboid {
            coordinate("model.domain.box.lo".into(), &b.lo)?;
            coordinate("model.domain.box.hi".into(), &b.hi)?;
        }
        if let Some(p) = &d.prism {
            coordinate("model.domain.prism.center".into(), &p.center)?;
            coordinate("model.domain.prism.radius".into(), &[p.radius])?;
            coordinate("model.domain.prism.height".into(), &[p.height])?;
            if p.sides > MAX_SECTORS {
                return Err(PathError::new("model.domain.prism.sides", format!("sides must be <= {MAX_SECTORS}")));
            }
        }
        if let Some(a) = &d.annulus {
            coordinate("model.domain.annulus.center".into(), &a.center)?;
            for (k, v) in [("inner", a.inner), ("outer", a.outer), ("height", a.height)] {
                coordinate(format!("model.domain.annulus.{k}"), &[v])?;
            }
            if a.sectors > MAX_SECTORS {
                return Err(PathError::new(
                    "model.domain.annulus.sectors",
                    format!("sectors must be <= {MAX_SECTORS} (each is a block)"),
                ));
            }
        }
        for (i, c) in self.model.cuts.iter().enumerate() {
            coordinate(format!("model.cuts.{i}.point"), &c.point)?;
        }
        for (i, c) in self.model.joint_sets.iter().enumerate() {
            coordinate(format!("model.joint_sets.{i}.origin"), &c.origin)?;
        }
        if !(0.0..=60.0).contains(&self.model.min_dihedral) {
            return Err(PathError::new(
                "model.min_dihedral",
                format!(
                    "min_dihedral is an angle in degrees from 0 (accept any zone) to 60 (got {}; a regular tetrahedron \
                     has 70.5°, the Kuhn zoning 45°)",
                    self.model.min_dihedral
                ),
            ));
        }
        if let Some(v) = &self.model.voronoi {
            if v.cells as u64 > MAX_CELLS.min(self.model.max_zones) {
                return Err(PathError::new(
                    "model.voronoi.cells",
                    format!(
                        "cells must be <= {} (each is a block; model.max_zones bounds it too)",
                        MAX_CELLS.min(self.model.max_zones)
                    ),
                ));
            }
        }
        if let Some(r) = &self.model.random_planes {
            if r.blocks as u64 > MAX_RANDOM_BLOCKS.min(self.model.max_zones) {
                return Err(PathError::new(
                    "model.random_planes.blocks",
                    format!(
                        "blocks must be <= {} (model.max_zones bounds it too)",
                        MAX_RANDOM_BLOCKS.min(self.model.max_zones)
                    ),
                ));
            }
        }
        if let Some(p) = &self.output.profile {
            coordinate("output.profile.center".into(), &p.center)?;
            if p.bins > MAX_BINS {
                return Err(PathError::new("output.profile.bins", format!("bins must be <= {MAX_BINS}")));
            }
        }
        if !self.model.gravity.iter().all(|g| g.is_finite()) {
            return Err(PathError::new("model.gravity", "gravity must be finite"));
        }
        match (&d.cuboid, &d.prism) {
            (Some(b), None) => {
                for k in 0..3 {
                    if b.hi[k] <= b.lo[k] || !b.hi[k].is_finite() || !b.lo[k].is_finite() {
                        return Err(PathError::new("model.domain.box.hi", "the box needs hi > lo in every component"));
                    }
                }
            }
            (None, Some(p)) => {
                positive("model.domain.prism.radius".into(), p.radius, "radius (m)")?;
                positive("model.domain.prism.height".into(), p.height, "height (m)")?;
                if p.sides < 3 {
                    return Err(PathError::new(
                        "model.domain.prism.sides",
                        format!("sides must be >= 3 (got {})", p.sides),
                    ));
                }
            }
            (None, None) if d.annulus.is_some() => {
                let a = d.annulus.as_ref().ok_or_else(|| PathError::new("model.domain", "annulus"))?;
                positive("model.domain.annulus.inner".into(), a.inner, "inner radius (m)")?;
                positive("model.domain.annulus.height".into(), a.height, "height (m)")?;
                if a.outer <= a.inner {
                    return Err(PathError::new("model.domain.annulus.outer", "outer must be > inner"));
                }
                if a.inner < 1e-3 * a.outer {
                    return Err(PathError::new(
                        "model.domain.annulus.inner",
                        "inner must be at least outer/1000 (a thinner core gives degenerate sectors and millions of \
                         sliver zones)",
                    ));
                }
                if !(a.to > a.from && a.to <= a.from + 180.0) {
                    return Err(PathError::new("model.domain.annulus.to", "need from < to <= from + 180 (degrees)"));
                }
                if a.sectors == 0 || (a.to - a.from) / (a.sectors as f64) > 30.0 {
                    return Err(PathError::new(
                        "model.domain.annulus.sectors",
                        "sectors must be >= 1, each at most 30 degrees",
                    ));
                }
                match &a.joint {
                    Some(j) if !self.joints.iter().any(|x| &x.name == j) => {
                        return Err(PathError::new("model.domain.annulus.joint", format!("no joint named '{j}'")))
                    }
                    None if a.sectors > 1 => {
                        return Err(PathError::new("model.domain.annulus", "`joint` is required when sectors > 1"))
                    }
                    _ => {}
                }
            }
            _ => return Err(PathError::new("model.domain", "give exactly one of `box`, `prism` or `annulus`")),
        }
        if (d.cuboid.is_some() || d.prism.is_some()) && d.annulus.is_some() {
            return Err(PathError::new("model.domain", "give exactly one of `box`, `prism` or `annulus`"));
        }
        for (k, v) in [("conductivity", self.rock.conductivity), ("heat_capacity", self.rock.heat_capacity)] {
            if let Some(v) = v {
                positive(format!("rock.{k}"), v, k)?;
            }
        }
        if !self.rock.expansion.is_finite() || self.rock.expansion < 0.0 {
            return Err(PathError::new("rock.expansion", "expansion must be >= 0 (1/K)"));
        }
        let th = &self.thermal;
        positive("thermal.initial_temperature".into(), th.initial_temperature, "initial_temperature (K)")?;
        if !(th.safety > 0.0 && th.safety <= 1.0) {
            return Err(PathError::new("thermal.safety", "safety must be in (0, 1]"));
        }
        positive("thermal.steady_ratio".into(), th.steady_ratio, "steady_ratio")?;
        if !(1.0..=1e4).contains(&th.step_factor) {
            return Err(PathError::new(
                "thermal.step_factor",
                format!("step_factor must be a number in [1, 1e4] (got {})", th.step_factor),
            ));
        }
        if let Some(step) = th.step {
            positive("thermal.step".into(), step, "step (s)")?;
            if th.scheme != ThermalScheme::Implicit {
                return Err(PathError::new(
                    "thermal.step",
                    "a step in seconds is for scheme = \"implicit\" (the RKL2 super-step is step_factor stable steps)",
                ));
            }
        }
        if !(th.tolerance > 0.0 && th.tolerance <= 1e-3) {
            return Err(PathError::new(
                "thermal.tolerance",
                format!("tolerance must be in (0, 1e-3] (got {})", th.tolerance),
            ));
        }
        let thermal_used = self.stages.iter().any(|s| s.kind.rules().conducts);
        if thermal_used && (self.rock.conductivity.is_none() || self.rock.heat_capacity.is_none()) {
            return Err(PathError::new(
                "rock",
                "thermal stages need rock.conductivity (W/(m K)) and rock.heat_capacity (J/(kg K))",
            ));
        }
        self.validate_flow()?;
        if let Some(st) = &self.model.initial_stress {
            if st.iter().any(|x| !x.is_finite() || x.abs() > 1e12) {
                return Err(PathError::new("model.initial_stress", "stress components must be finite, |σ| <= 1e12 Pa"));
            }
        }
        if let Some(is) = &self.model.in_situ {
            self.validate_in_situ(is)?;
        }
        if let Some(f) = &self.output.fields {
            if f.every == Some(0) {
                return Err(PathError::new("output.fields.every", "must be at least 1 (steps between frames)"));
            }
        }
        if let Some(fs) = &self.output.failure_section {
            coordinate("output.failure_section.point".into(), &fs.point)?;
            coordinate("output.failure_section.normal".into(), &fs.normal)?;
            if fs.normal.iter().all(|&c| c == 0.0) {
                return Err(PathError::new("output.failure_section.normal", "the normal must not be zero"));
            }
            positive("output.failure_section.half_width".into(), fs.half_width, "half_width (m)")?;
        }
        if let Some(fp) = &self.output.fracture_profile {
            coordinate("output.fracture_profile.point".into(), &fp.point)?;
            if !matches!(fp.component.as_str(), "x" | "y" | "z") {
                return Err(PathError::new(
                    "output.fracture_profile.component",
                    "component must be \"x\", \"y\" or \"z\"",
                ));
            }
            if !self.joints.iter().any(|j| j.flow) {
                return Err(PathError::new(
                    "output.fracture_profile",
                    "a fracture profile needs a joint that carries fluid (`flow = true`)",
                ));
            }
        }
        match self.model.zone_size {
            Some(z) => positive("model.zone_size".into(), z, "zone_size (m)")?,
            None if !self.model.rigid => {
                return Err(PathError::new(
                    "model",
                    "zone_size (m) is required for deformable blocks (or set rigid = true)",
                ))
            }
            None => {}
        }
        positive("rock.density".into(), self.rock.density, "density (kg/m3)")?;
        positive("rock.young".into(), self.rock.young, "young (Pa)")?;
        if !(1.0..=1e15).contains(&self.rock.young) {
            // Beyond, the stiffnesses derived from it (joints, stable step) leave f64's range.
            return Err(PathError::new(
                "rock.young",
                format!("young must be in [1, 1e15] Pa (got {:e})", self.rock.young),
            ));
        }
        if !(self.rock.poisson > -1.0 && self.rock.poisson < 0.5) {
            return Err(PathError::new(
                "rock.poisson",
                format!("poisson must be in (-1, 0.5) (got {})", self.rock.poisson),
            ));
        }
        Ok(())
    }

    /// The mechanical solver settings.
    fn check_mechanics(&self) -> std::result::Result<(), PathError> {
        let m = &self.mechanics;
        if !(0.0..1.0).contains(&m.damping) {
            return Err(PathError::new("mechanics.damping", format!("damping must be in [0, 1) (got {})", m.damping)));
        }
        if let Some(d) = m.relaxation_damping.filter(|d| !(0.0..1.0).contains(d)) {
            return Err(PathError::new(
                "mechanics.relaxation_damping",
                format!("relaxation_damping must be in [0, 1) (got {d})"),
            ));
        }
        if !(m.safety > 0.0 && m.safety <= 1.0) {
            return Err(PathError::new("mechanics.safety", format!("safety must be in (0, 1] (got {})", m.safety)));
        }
        if let Some(t) = m.timestep {
            positive("mechanics.timestep".into(), t, "timestep (s)")?;
        }
        positive("mechanics.equilibrium_ratio".into(), m.equilibrium_ratio, "equilibrium_ratio")?;
        if m.large_strain && m.mixed {
            return Err(PathError::new(
                "mechanics.large_strain",
                "large_strain cannot yet be combined with mixed = true (the mixed passes use the reference \
                 gradients); set one of them to false",
            ));
        }
        if m.mixed && m.ghost_zones == super::GhostZones::Receive {
            return Err(PathError::new(
                "mechanics.ghost_zones",
                "ghost_zones = \"receive\" cannot yet be combined with mixed = true (the nodal means need every \
                 zone at a gridpoint); use \"auto\" or \"compute\"",
            ));
        }
        if m.large_strain && self.model.rigid {
            return Err(PathError::new(
                "mechanics.large_strain",
                "large_strain is for deformable blocks: rigid blocks still turn by small rotations (set \
                 model.rigid = false with a zone_size, or large_strain = false)",
            ));
        }
        Ok(())
    }

    /// The joint definitions, and every reference to one from the model; returns their names.
    fn check_joints(&self) -> std::result::Result<Vec<&str>, PathError> {
        let joint_names: Vec<&str> = self.joints.iter().map(|j| j.name.as_str()).collect();
        for (i, j) in self.joints.iter().enumerate() {
            if joint_names[..i].contains(&j.name.as_str()) {
                return Err(PathError::new(
                    format!("joints.{i}.name"),
                    format!("joint name '{}' is used twice", j.name),
                ));
            }
            j.validate(&format!("joints.{i}"))?;
        }
        let check_joint = |path: String, name: &str| named(path, name, &joint_names, "joint");
        for (i, r) in self.model.joint_regions.iter().enumerate() {
            check_joint(format!("model.joint_regions.{i}.joint"), &r.joint)?;
            coordinate(format!("model.joint_regions.{i}.box"), &r.cuboid)?;
        }
        for (i, r) in self.model.zone_regions.iter().enumerate() {
            positive(format!("model.zone_regions.{i}.zone_size"), r.zone_size, "zone_size (m)")?;
            coordinate(format!("model.zone_regions.{i}.box"), &r.cuboid)?;
        }
        for (i, c) in self.model.cuts.iter().enumerate() {
            check_joint(format!("model.cuts.{i}.joint"), &c.joint)?;
            if let Some(d) = &c.disc {
                check_joint(format!("model.cuts.{i}.disc.joint"), &d.joint)?;
                positive(format!("model.cuts.{i}.disc.radius"), d.radius, "the disc's radius (m)")?;
                if d.radius > EXTENT_LIMIT {
                    return Err(PathError::new(
                        format!("model.cuts.{i}.disc.radius"),
                        format!("radius must be <= {EXTENT_LIMIT:e} m"),
                    ));
                }
            }
            orientation(&format!("model.cuts.{i}"), c.normal, c.dip, c.dip_direction)?;
        }
        for (i, c) in self.model.joint_sets.iter().enumerate() {
            check_joint(format!("model.joint_sets.{i}.joint"), &c.joint)?;
            orientation(&format!("model.joint_sets.{i}"), c.normal, c.dip, c.dip_direction)?;
            positive(format!("model.joint_sets.{i}.spacing"), c.spacing, "spacing (m)")?;
        }
        if let Some(v) = &self.model.voronoi {
            if self.model.domain.annulus.is_some() {
                return Err(PathError::new(
                    "model.voronoi",
                    "voronoi cannot tessellate an annulus domain (it would fill its bounding box); use a box or a \
                     prism",
                ));
            }
            check_joint("model.voronoi.joint".into(), &v.joint)?;
            if v.cells < 2 {
                return Err(PathError::new("model.voronoi.cells", "cells must be >= 2"));
            }
        }
        if let Some(r) = &self.model.random_planes {
            if self.model.voronoi.is_some() {
                return Err(PathError::new(
                    "model.random_planes",
                    "give either voronoi or random_planes: both fill the domain with blocks",
                ));
            }
            check_joint("model.random_planes.joint".into(), &r.joint)?;
            if r.blocks < 2 {
                return Err(PathError::new("model.random_planes.blocks", "blocks must be >= 2"));
            }
        }
        Ok(joint_names)
    }

    /// The groups (and the surfaces an annulus names); returns every group name.
    fn check_groups(&self) -> std::result::Result<Vec<&str>, PathError> {
        let mut group_names: Vec<&str> = self.groups.iter().map(|g| g.name.as_str()).collect();
        for (i, g) in self.groups.iter().enumerate() {
            if g.name.starts_with("annulus_") {
                return Err(PathError::new(
                    format!("groups.{i}.name"),
                    "names starting with annulus_ are reserved for the annulus's own surfaces",
                ));
            }
            if group_names[..i].contains(&g.name.as_str()) {
                return Err(PathError::new(
                    format!("groups.{i}.name"),
                    format!("group name '{}' is used twice", g.name),
                ));
            }
            let n = g.cuboid.is_some() as u8
                + g.plane.is_some() as u8
                + g.blocks_in_box.is_some() as u8
                + g.cylinder.is_some() as u8
                + g.well.is_some() as u8;
            if n != 1 {
                return Err(PathError::new(
                    format!("groups.{i}"),
                    "give exactly one of `box`, `plane`, `blocks_in_box`, `cylinder` or `well`",
                ));
            }
            if let Some(w) = &g.well {
                coordinate(format!("groups.{i}.well.from"), &w.from)?;
                coordinate(format!("groups.{i}.well.to"), &w.to)?;
                if w.from == w.to {
                    return Err(PathError::new(format!("groups.{i}.well.to"), "a well needs `to` != `from`"));
                }
                if !self.joints.iter().any(|j| j.flow) {
                    return Err(PathError::new(
                        format!("groups.{i}.well"),
                        "a well joins the fractures that carry fluid, and no joint does (give a joint flow = true)",
                    ));
                }
            }
            if let Some(c) = &g.cylinder {
                positive(format!("groups.{i}.cylinder.radius"), c.radius, "radius (m)")?;
                positive(format!("groups.{i}.cylinder.tolerance"), c.tolerance, "tolerance (m)")?;
                if c.axis.iter().all(|x| *x == 0.0) {
                    return Err(PathError::new(format!("groups.{i}.cylinder.axis"), "axis must not be zero"));
                }
            }
            if let Some(p) = &g.plane {
                positive(format!("groups.{i}.plane.tolerance"), p.tolerance, "tolerance (m)")?;
                if p.normal.iter().all(|x| *x == 0.0) {
                    return Err(PathError::new(format!("groups.{i}.plane.normal"), "normal must not be zero"));
                }
            }
        }
        if self.model.domain.annulus.is_some() {
            group_names.extend(super::ANNULUS_SURFACES);
        }
        Ok(group_names)
    }
}

/// The joint and group names a scenario defines, for the checks of what refers to them.
struct Names<'a> {
    joints: Vec<&'a str>,
    groups: Vec<&'a str>,
}

impl Names<'_> {
    fn joint(&self, path: String, name: &str) -> std::result::Result<(), PathError> {
        named(path, name, &self.joints, "joint")
    }
    fn group(&self, path: String, name: &str) -> std::result::Result<(), PathError> {
        named(path, name, &self.groups, "group")
    }
}

/// `name` is one of `names` (of kind `what`), or an error at `path` listing them.
fn named(path: String, name: &str, names: &[&str], what: &str) -> std::result::Result<(), PathError> {
    if names.contains(&name) {
        Ok(())
    } else {
        Err(PathError::new(path, format!("no {what} named '{name}'; defined: {}", joint_list(names))))
    }
}

fn joint_list(names: &[&str]) -> String {
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

fn orientation(
    path: &str,
    normal: Option<[f64; 3]>,
    dip: Option<f64>,
    dip_dir: Option<f64>,
) -> std::result::Result<(), PathError> {
    match (normal, dip, dip_dir) {
        (Some(n), None, None) => {
            if n.iter().all(|x| *x == 0.0) || n.iter().any(|x| !x.is_finite()) {
                Err(PathError::new(format!("{path}.normal"), "normal must be finite and not zero"))
            } else {
                Ok(())
            }
        }
        (None, Some(d), Some(a)) => {
            if !(0.0..=90.0).contains(&d) || !a.is_finite() {
                Err(PathError::new(format!("{path}.dip"), format!("dip must be in [0, 90] degrees (got {d})")))
            } else {
                Ok(())
            }
        }
        _ => Err(PathError::new(path.to_string(), "give either `normal` or both `dip` and `dip_direction` (degrees)")),
    }
}

impl JointSpec {
    fn validate(&self, p: &str) -> std::result::Result<(), PathError> {
        if let Some((key, why)) = self.stray.first() {
            return Err(PathError::new(format!("{p}.{key}"), why.clone()));
        }
        if let Some(k) = self.law.slip().missing() {
            return Err(PathError::new(p.to_string(), format!("joint '{}' needs `{k}` ({})", self.name, unit_of(k))));
        }
        self.law.check().map_err(|e| PathError::new(format!("{p}.{}", e.key), e.allowed))?;
        positive(format!("{p}.kn_factor"), self.law.slip().kn_factor, "kn_factor")?;
        Ok(())
    }
}

fn unit_of(k: &str) -> &'static str {
    match k {
        "friction" => "degrees",
        _ => "Pa",
    }
}

impl Scenario {
    /// `[model.in_situ]`: a surface, exactly one of `k0` and `gradient`, values in range. Where the model
    /// lies against the surface is checked when it is built (`model::build`).
    fn validate_in_situ(&self, is: &InSituSpec) -> std::result::Result<(), PathError> {
        coordinate("model.in_situ.surface".into(), &[is.surface])?;
        match (&is.k0, &is.gradient) {
            (Some(k), None) => {
                if k.iter().any(|k| !(k.is_finite() && (0.0..=10.0).contains(k))) {
                    return Err(PathError::new(
                        "model.in_situ.k0",
                        format!("k0 = [K0_x, K0_y] must each be in [0, 10] (got {k:?})"),
                    ));
                }
                let g = self.model.gravity;
                if !(g[0] == 0.0 && g[1] == 0.0 && g[2] < 0.0) {
                    return Err(PathError::new(
                        "model.in_situ.k0",
                        format!(
                            "k0 takes the vertical stress from the weight of the rock, which needs model.gravity = \
                             [0, 0, -g] with g > 0 (got {g:?}); give `gradient` instead for another field"
                        ),
                    ));
                }
                if let Some(rho) = is.overburden_density {
                    positive("model.in_situ.overburden_density".into(), rho, "overburden_density (kg/m3)")?;
                }
            }
            (None, Some(g)) => {
                if g.iter().any(|x| !x.is_finite() || x.abs() > 1e9) {
                    return Err(PathError::new(
                        "model.in_situ.gradient",
                        "gradient components must be finite, |dσ/dd| <= 1e9 Pa/m",
                    ));
                }
                if is.overburden_density.is_some() {
                    return Err(PathError::new(
                        "model.in_situ.overburden_density",
                        "overburden_density goes with k0 (a gradient is given whole)",
                    ));
                }
            }
            _ => {
                return Err(PathError::new(
                    "model.in_situ",
                    "give exactly one of `k0` (horizontal/vertical ratios, the vertical stress from gravity) and \
                     `gradient` (Pa per metre of depth, six components)",
                ))
            }
        }
        Ok(())
    }
}
