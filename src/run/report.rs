//! What `granite check` says of a scenario without stepping it: the model it builds (counts, the time
//! step, the zones' quality, the contacts' coverage, the joints as resolved, the flow network, the
//! groups) and the schedule as planned; and the warnings `run` and `check` print of what a scenario
//! accepts but most likely does not mean.

use super::Simulation;
use crate::error::{Error, Result};
use crate::model::geometry::Vec3;

impl Simulation {
    /// The report's lines: first `ok: <counts>, dt = …`, then one line per part, two spaces in.
    pub fn report(&mut self) -> Result<Vec<String>> {
        let dt = self.timestep()?;
        let plan = self.plan()?;
        let c = self.counts();
        let mut out = vec![format!(
            "ok: {} blocks, {} zones, {} gridpoints, {} contacts, {} sub-contacts, dt = {dt:.3e} s",
            c.blocks, c.zones, c.gridpoints, c.contacts, c.subcontacts
        )];
        let m = &self.model;
        if let (false, Some(h)) = (m.zones.is_empty(), self.scenario.model.zone_size) {
            let volume: f64 =
                (0..m.blocks.poly.len()).filter(|&b| !m.blocks.rigid[b]).map(|b| m.blocks.poly[b].volume()).sum();
            let q = crate::model::quality::quality_each(|f| m.each_zone(|_, _, x| f(x)), h, volume);
            let graded = if self.scenario.model.zone_regions.is_empty() { "" } else { " (graded: the base size)" };
            out.push(format!(
                "  zones: smallest dihedral angle {:.2}° (refused below model.min_dihedral = {}°), smallest/median \
                 zone step {:.3}, smallest zone step {:.3}× that of a regular tetrahedron of edge {h} m, {:.2}× the \
                 zones of ideal tetrahedra of that edge{graded}",
                q.min_dihedral, self.scenario.model.min_dihedral, q.step_ratio, q.ideal_step_ratio, q.count_ratio
            ));
        }
        let (covered, interior) = crate::model::contact_coverage(m);
        if interior > 0.0 {
            out.push(format!(
                "  contacts: cover {:.3} % of the {interior:.4e} m² of block faces inside the domain",
                100.0 * covered / interior
            ));
        }
        for j in &m.joints {
            let js = crate::io::summary::JointSummary::of(j);
            let openings = match (js.u_p, js.u_c) {
                (Some(p), Some(c)) => format!(", u_p = {p:.4e} m, u_c = {c:.4e} m"),
                _ => String::new(),
            };
            out.push(format!(
                "  joint '{}': {}, kn = {:.4e} Pa/m, ks = {:.4e} Pa/m{openings}",
                js.name, js.law, js.kn, js.ks
            ));
        }
        if !m.flow.pos.is_empty() {
            let area: f64 = m.flow.area.iter().sum();
            out.push(format!(
                "  flow: {} nodes, {} pipes, {area:.6e} m² of joints carrying fluid",
                m.flow.pos.len(),
                m.flow.pipes.len()
            ));
        }
        for g in &m.groups {
            let area: f64 = g
                .faces
                .iter()
                .map(|&(_, _, t)| {
                    let p = t.map(|k| m.position(k));
                    0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).norm()
                })
                .sum::<f64>()
                + 0.0; // an empty sum is -0
            let mut blocks: Vec<u32> = g.gridpoints.iter().map(|&k| m.gp_block(k as usize)).collect();
            blocks.sort_unstable();
            blocks.dedup();
            out.push(format!(
                "  group '{}': {} gridpoints of {} blocks, {} boundary triangles ({area:.6e} m²), {} rigid blocks",
                g.name,
                g.gridpoints.len(),
                blocks.len(),
                g.faces.len(),
                g.bodies.len()
            ));
        }
        for p in &plan {
            let cycle = if p.cycle > 0 { format!(" (cycle {})", p.cycle) } else { String::new() };
            let step =
                if p.step.is_finite() { format!("step {:.4e} s", p.step) } else { "nothing conducts heat".to_string() };
            let steps = match (p.steps, p.duration) {
                (Some(n), Some(d)) => format!(", {n} steps for {d} s"),
                (Some(n), None) => format!(", {n} steps ({:.4e} s)", n as f64 * p.step),
                _ => ", until its condition".to_string(),
            };
            out.push(format!("  stage '{}'{cycle}: {}, {step}{steps}", p.name, p.kind));
            if let Some(sv) = &self.scenario.stages[p.stage].servo {
                let past = match (sv.drop_to, sv.drop_above) {
                    (Some(f), Some(a)) => format!(
                        ", or past the peak at the first measured step whose load is below {:.0} % of the largest (once \
                         above {a:e} N)",
                        100.0 * f
                    ),
                    _ => String::new(),
                };
                out.push(format!(
                    "    servo: group '{}' along {}{} at most {:e} m/s, braking above an unbalanced force of {:e} N; \
                     ends at a displacement of {:e} m{past}, the steps its limit",
                    sv.group,
                    if sv.velocity < 0.0 { "-" } else { "+" },
                    sv.component,
                    sv.velocity.abs(),
                    sv.force,
                    sv.displacement
                ));
            }
        }
        Ok(out)
    }

    /// What in the scenario is accepted but most likely not what was meant, one line each, located in
    /// the file like an input error (`granite run` and `granite check` print them on stderr): a
    /// friction angle of at most 1° (a coefficient μ typed where degrees are meant), a point history
    /// whose nearest gridpoint (or flow node) lies farther than a zone from the point asked.
    pub fn warnings(&self) -> Vec<String> {
        use crate::scenario::{PathError, Quantity};
        let mut out = Vec::new();
        let mut say = |path: String, message: String| match self.source.locate(&PathError::new(path, message)) {
            Error::Input { location, message } => out.push(format!("warning: {location}: {message}")),
            e => out.push(format!("warning: {e}")),
        };
        let friction = |say: &mut dyn FnMut(String, String), path: String, phi: Option<f64>| {
            if let Some(phi) = phi.filter(|&p| p > 0.0 && p <= 1.0) {
                say(
                    path,
                    format!(
                        "{phi} is a friction angle in degrees; if the coefficient μ = {phi} was meant, the angle is \
                         atan({phi}) = {:.2}°",
                        phi.atan().to_degrees()
                    ),
                );
            }
        };
        for (i, j) in self.scenario.joints.iter().enumerate() {
            let s = j.law.slip();
            friction(&mut say, format!("joints.{i}.friction"), s.friction);
            friction(&mut say, format!("joints.{i}.friction_res"), s.friction_res);
        }
        // A joint no contact carries: most often a joint region whose box holds no contact face's centre
        // (regions take whole contact faces, chosen by their centres), which a user reads as a patch.
        let mut carried = vec![false; self.scenario.joints.len()];
        for &j in &self.model.contacts.joint {
            if let Some(c) = carried.get_mut(j as usize) {
                *c = true;
            }
        }
        for (i, j) in self.scenario.joints.iter().enumerate() {
            if !carried[i] {
                say(
                    format!("joints.{i}.name"),
                    format!(
                        "joint '{}' is on no contact: no cut names it, and no joint_regions box holds the centre \
                         of a contact face (a region takes whole faces between blocks, chosen by their centres; \
                         cut the blocks where the patch should end)",
                        j.name
                    ),
                );
            }
        }
        // A given gradient that gravity does not hold: the model moves at the first step.
        if let Some(g) = self.scenario.model.in_situ.as_ref().and_then(|s| s.gradient) {
            let rho = self.scenario.rock.density;
            let grav = self.scenario.model.gravity;
            for (k, name, c) in [(2, "zz", 2), (4, "yz", 1), (5, "zx", 0)] {
                let need = rho * grav[c];
                if (g[k] - need).abs() > 1e-9 * need.abs().max(g[k].abs()).max(1.0) {
                    say(
                        "model.in_situ.gradient".into(),
                        format!(
                            "the gradient's {name} entry is {} Pa/m but the rock's weight gives ρ·g = {need} Pa per metre \
                             of depth: the field is not in balance with gravity and the model will move from the first step",
                            g[k]
                        ),
                    );
                }
            }
        }
        for (i, st) in self.scenario.stages.iter().enumerate() {
            for (k, c) in st.joints.iter().enumerate() {
                friction(&mut say, format!("stages.{i}.joints.{k}.friction"), c.friction);
                friction(&mut say, format!("stages.{i}.joints.{k}.friction_res"), c.friction_res);
            }
        }
        // "Far": beyond the zone size, or 1 % of the model's extent in a rigid model.
        let (lo, hi) = self.model.extent();
        let far = self.scenario.model.zone_size.unwrap_or(0.01 * (hi - lo).norm());
        for (i, h) in self.scenario.history.iter().enumerate() {
            let Some(p) = h.point else { continue };
            let fluid =
                matches!(h.quantity, Quantity::FluidPressure | Quantity::FluidAperture | Quantity::FluidTemperature);
            let (what, at) = if fluid {
                match crate::io::history::nearest_flow_node(&self.model, p) {
                    Some(n) => ("flow node", self.model.flow.pos[n as usize]),
                    None => continue,
                }
            } else if self.model.gridpoints.is_empty() {
                continue;
            } else {
                ("gridpoint", self.model.position(crate::io::history::nearest_gridpoint(&self.model, p)))
            };
            let d = (at - Vec3::new(p[0], p[1], p[2])).norm();
            if d > far {
                say(
                    format!("history.{i}.point"),
                    format!(
                        "history '{}' records the {what} nearest to the point, {d:.4} m away at ({:.4}, {:.4}, {:.4}) \
                         (more than {far} m{})",
                        h.name,
                        at.x,
                        at.y,
                        at.z,
                        if self.scenario.model.zone_size.is_some() { ", the zone size" } else { ", 1 % of the model" }
                    ),
                );
            }
        }
        out
    }
}
