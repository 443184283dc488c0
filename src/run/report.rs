//! What `granite check` says of a scenario without stepping it: the model it builds (counts, the time
//! step, the zones' quality, the contacts' coverage, the joints as resolved, the flow network, the
//! groups) and the schedule as planned.

use super::Simulation;
use crate::error::Result;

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
        if let (false, Some(h)) = (m.zones.nodes.is_empty(), self.scenario.model.zone_size) {
            let volume: f64 =
                (0..m.blocks.poly.len()).filter(|&b| !m.blocks.rigid[b]).map(|b| m.blocks.poly[b].volume()).sum();
            let q = crate::model::quality::quality(&m.gridpoints.pos, &m.zones.nodes, h, volume);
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
                    let p = t.map(|k| m.gridpoints.pos[k as usize]);
                    0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).norm()
                })
                .sum::<f64>()
                + 0.0; // an empty sum is -0
            let mut blocks: Vec<u32> = g.gridpoints.iter().map(|&k| m.gridpoints.block[k as usize]).collect();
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
}
