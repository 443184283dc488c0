//! The flow network on the joints (issue 9; paper Section 3.2, eqs 3.8–3.9; SPEC.md "Rock and fluids"):
//! where fluid can be stored in and move along the fractures, built once from the model.
//!
//! Nodes: one flow node per position of a sub-contact's gridpoint (side a of its contact) on the joints
//! that carry flow. Sub-contacts of neighbouring contacts on one plane, and of intersecting planes, whose
//! gridpoints coincide (within 1e-9 of the model size) share one node, so fluid crosses from block face
//! to block face and from plane to plane where joints intersect. A node's area (m²) is the sum of its
//! sub-contacts' area shares; its fluid volume is that area times the hydraulic aperture.
//!
//! Pipes: between the nodes of each surface triangle of side a's face, with the geometric factor of the
//! linear (P1) finite-element Laplacian on that triangle, `g_ij = −A_t·∇N_i·∇N_j = (cot θ_k)/2` summed over
//! the triangles sharing the edge (θ_k the angle opposite edge i–j): the cubic-law flow rate from j to i
//! is then `Q = g_ij·b³/(12η)·(p_j − p_i)` (m³/s), with `b` the pipe's hydraulic aperture. This is the
//! "width over length" of a pipe (for a right isosceles triangle: 1/2 along each leg, 0 across the
//! hypotenuse) chosen so that a linear pressure field carries exactly the parallel-plate flow `b³/(12η)·∇p`
//! per unit width on any triangulation; on triangles without an obtuse angle every `g_ij ≥ 0`, so the
//! explicit pressure update is monotone. Sign conventions: flow positive into a node, pressure in Pa.

use super::geometry::Vec3;
use super::{Model, NONE};
use std::collections::HashMap;

/// The flow network: nodes on the joints and the pipes between them.
#[derive(Clone, Debug, Default)]
pub struct FlowNetwork {
    /// Position of each node (m).
    pub pos: Vec<Vec3>,
    /// Area of each node (m²): the sum of its sub-contacts' shares.
    pub area: Vec<f64>,
    /// Joint definition of each node (that of its primary sub-contact).
    pub joint: Vec<u32>,
    /// Primary sub-contact of each node: its lowest-id one, whose normal opening gives the node's
    /// aperture and whose owner owns the node. Where planes intersect, the node's aperture is that of
    /// the plane of its primary sub-contact (the others meet it along a line).
    pub primary: Vec<u32>,
    /// Flow node of each sub-contact ([`NONE`] where its joint carries no flow).
    pub of_sub: Vec<u32>,
    /// Pipes: the two nodes, lower id first.
    pub pipes: Vec<[u32; 2]>,
    /// Geometric factor of each pipe (-): `Q = factor·b³/(12η)·Δp`.
    pub factor: Vec<f64>,
    /// CSR offsets into `adj`, per node.
    pub adj_start: Vec<u32>,
    /// `(neighbour, factor)` of each node's pipes, by neighbour id.
    pub adj: Vec<(u32, f64)>,
    /// The node of each well (`groups.N.well`, in group order).
    pub wells: Vec<u32>,
}

/// Merges positions that agree within `tol` into one index: a hash grid of cell `tol`, each lookup
/// searching the neighbouring cells, so two positions rounded differently still meet.
struct PointMerge {
    tol: f64,
    cells: HashMap<[i64; 3], Vec<u32>>,
}

impl PointMerge {
    fn cell(&self, p: &Vec3) -> [i64; 3] {
        [0, 1, 2].map(|k| (p[k] / self.tol).floor() as i64)
    }

    /// The index of a known position within `tol` of `p`, or `fresh` (then recorded at `p`).
    fn find_or_insert(&mut self, p: &Vec3, pos: &[Vec3], fresh: u32) -> u32 {
        let c = self.cell(p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(list) = self.cells.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) {
                        if let Some(&i) = list.iter().find(|&&i| (pos[i as usize] - p).norm() <= self.tol) {
                            return i;
                        }
                    }
                }
            }
        }
        self.cells.entry(c).or_default().push(fresh);
        fresh
    }
}

/// Builds the flow network on the joints `carries(joint)` says carry fluid (nodes in the order of their
/// primary sub-contacts), with each well of `wells` (segments) one node: the nodes nearest its crossings
/// of the flow-carrying planes merged ([`join_wells`]). A well that crosses none is `Err((well, why))`.
pub fn build_network(
    m: &Model,
    carries: &dyn Fn(u32) -> bool,
    wells: &[(Vec3, Vec3)],
) -> Result<FlowNetwork, (usize, String)> {
    let sc = &m.subcontacts;
    // The largest coordinate's magnitude of any gridpoint: that of a corner of their box.
    let (lo, hi) = m.extent();
    let scale = if m.gridpoints.is_empty() { 0.0f64 } else { lo.amax().max(hi.amax()) }.max(1.0);
    let mut merge = PointMerge { tol: 1e-9 * scale, cells: HashMap::new() };
    let mut net = FlowNetwork { of_sub: vec![NONE; sc.node.len()], ..Default::default() };
    for k in 0..sc.node.len() {
        let c = sc.contact[k] as usize;
        let j = m.contacts.joint[c];
        if !carries(j) {
            continue;
        }
        let p = m.position(sc.node[k]);
        let n = merge.find_or_insert(&p, &net.pos, net.pos.len() as u32);
        if n as usize == net.pos.len() {
            net.pos.push(p);
            net.area.push(0.0);
            net.joint.push(j);
            net.primary.push(k as u32);
        }
        net.area[n as usize] += sc.area[k];
        net.of_sub[k] = n;
    }
    join_wells(m, &mut net, wells)?;
    // Pipes from the triangles of side a's face of every flow-carrying contact — of every run of
    // contacts between the same two faces (a contact split by a fracture disc: fluid crosses its rim).
    let mut pipes: HashMap<[u32; 2], f64> = HashMap::new();
    let cs = &m.contacts;
    let mut c = 0;
    while c < cs.a.len() {
        let mut e = c + 1;
        while e < cs.a.len() && cs.a[e] == cs.a[c] && cs.b[e] == cs.b[c] {
            e += 1;
        }
        let (s0, s1) = (cs.sub_start[c] as usize, cs.sub_start[e] as usize);
        let first = c;
        c = e;
        let node_of: HashMap<u32, u32> =
            (s0..s1).filter(|&k| net.of_sub[k] != NONE).map(|k| (sc.node[k], net.of_sub[k])).collect();
        if node_of.is_empty() {
            continue;
        }
        let (b, f) = cs.a[first];
        for t in &m.blocks.face_tris[b as usize][f as usize] {
            let (Some(&n0), Some(&n1), Some(&n2)) = (node_of.get(&t[0]), node_of.get(&t[1]), node_of.get(&t[2])) else {
                continue;
            };
            let x = t.map(|g| m.position(g));
            let nodes = [n0, n1, n2];
            let twice_area = (x[1] - x[0]).cross(&(x[2] - x[0])).norm();
            if twice_area <= 0.0 {
                continue;
            }
            // g_ij = cot(θ_k)/2 = (e_ki·e_kj)/(2·|e_ki × e_kj|), k the third corner.
            for (i, j, k) in [(0, 1, 2), (1, 2, 0), (2, 0, 1)] {
                let (a, bb) = (x[i] - x[k], x[j] - x[k]);
                let g = a.dot(&bb) / (2.0 * twice_area);
                let (p, q) = (nodes[i].min(nodes[j]), nodes[i].max(nodes[j]));
                if p != q {
                    *pipes.entry([p, q]).or_default() += g;
                }
            }
        }
    }
    let mut list: Vec<([u32; 2], f64)> = pipes.into_iter().collect();
    list.sort_unstable_by_key(|(k, _)| *k);
    net.pipes = list.iter().map(|(k, _)| *k).collect();
    net.factor = list.iter().map(|(_, g)| *g).collect();
    let mut per: Vec<Vec<(u32, f64)>> = vec![Vec::new(); net.pos.len()];
    for &([a, b], g) in &list {
        per[a as usize].push((b, g));
        per[b as usize].push((a, g));
    }
    net.adj_start.push(0);
    for mut l in per {
        l.sort_unstable_by_key(|e| e.0);
        net.adj.extend_from_slice(&l);
        net.adj_start.push(net.adj.len() as u32);
    }
    Ok(net)
}

/// The plane (`Face::plane_id` of side a) a flow node lies on, through its primary sub-contact.
pub fn node_plane(m: &Model, net: &FlowNetwork, n: usize) -> u32 {
    let c = m.subcontacts.contact[net.primary[n] as usize] as usize;
    let (b, f) = m.contacts.a[c];
    m.blocks.poly[b as usize].faces[f as usize].plane_id
}

/// Merges, for each well, the node nearest its crossing of every flow-carrying plane it crosses (within
/// the node's size, `√area`) into one node: the lowest-id one survives with the sum of their areas and
/// the lowest primary sub-contact; the nodes after it are renumbered in order. Records the well nodes
/// in `net.wells`.
fn join_wells(m: &Model, net: &mut FlowNetwork, wells: &[(Vec3, Vec3)]) -> Result<(), (usize, String)> {
    if wells.is_empty() {
        return Ok(());
    }
    let mut alias: Vec<u32> = (0..net.pos.len() as u32).collect();
    let mut chosen: Vec<Vec<u32>> = Vec::new();
    for (w, &(a, b)) in wells.iter().enumerate() {
        // Per plane, the nearest node to the crossing: (plane, distance, node).
        let mut best: Vec<(u32, f64, u32)> = Vec::new();
        for n in 0..net.pos.len() {
            let c = m.subcontacts.contact[net.primary[n] as usize] as usize;
            let normal = m.contacts.normal[c];
            let p = net.pos[n];
            let (sa, sb) = ((a - p).dot(&normal), (b - p).dot(&normal));
            if sa * sb > 0.0 || sa == sb {
                continue;
            }
            let x = a + (b - a) * (sa / (sa - sb));
            let d = (x - p).norm();
            if d > net.area[n].sqrt() {
                continue;
            }
            let plane = node_plane(m, net, n);
            match best.iter_mut().find(|e| e.0 == plane) {
                Some(e) if d < e.1 => *e = (plane, d, n as u32),
                Some(_) => {}
                None => best.push((plane, d, n as u32)),
            }
        }
        if best.is_empty() {
            return Err((
                w,
                format!(
                    "the well from ({}, {}, {}) to ({}, {}, {}) crosses no joint that carries fluid within a zone of \
                     a flow node (a fracture disc it misses, or a segment that stops short of the plane)",
                    a.x, a.y, a.z, b.x, b.y, b.z
                ),
            ));
        }
        let mut nodes: Vec<u32> = best.iter().map(|e| e.2).collect();
        nodes.sort_unstable();
        for (v, other) in chosen.iter().enumerate() {
            if let Some(n) = nodes.iter().find(|n| other.contains(n)) {
                let p = net.pos[*n as usize];
                return Err((w, format!("the well meets well {v} at the flow node at ({}, {}, {})", p.x, p.y, p.z)));
            }
        }
        for &n in &nodes[1..] {
            alias[n as usize] = nodes[0];
        }
        chosen.push(nodes);
    }
    // Renumber: survivors in order, merged nodes onto their survivor.
    let mut new_id = vec![NONE; net.pos.len()];
    let mut next = 0u32;
    for n in 0..net.pos.len() {
        if alias[n] == n as u32 {
            new_id[n] = next;
            next += 1;
        }
    }
    let mut out = FlowNetwork { of_sub: net.of_sub.clone(), ..Default::default() };
    for n in 0..net.pos.len() {
        if alias[n] == n as u32 {
            out.pos.push(net.pos[n]);
            out.area.push(0.0);
            out.joint.push(net.joint[n]);
            out.primary.push(net.primary[n]);
        }
    }
    for n in 0..net.pos.len() {
        let s = new_id[alias[n] as usize] as usize;
        out.area[s] += net.area[n];
        if net.primary[n] < out.primary[s] {
            out.primary[s] = net.primary[n];
            out.joint[s] = net.joint[n];
        }
    }
    for k in out.of_sub.iter_mut().filter(|k| **k != NONE) {
        *k = new_id[alias[*k as usize] as usize];
    }
    out.wells = chosen.iter().map(|nodes| new_id[nodes[0] as usize]).collect();
    *net = out;
    Ok(())
}

/// The flow nodes of group `g`: those of the sub-contacts whose gridpoint (side a) the group selects,
/// sorted.
pub fn group_nodes(m: &Model, g: usize) -> Vec<u32> {
    let sel = &m.groups[g].gridpoints;
    let sc = &m.subcontacts;
    let mut out: Vec<u32> = (0..sc.node.len())
        .filter(|&k| m.flow.of_sub.get(k).is_some_and(|&n| n != NONE) && sel.binary_search(&sc.node[k]).is_ok())
        .map(|k| m.flow.of_sub[k])
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario;

    fn model(text: &str) -> Model {
        let (sc, _) = scenario::load_str("flow.toml", text, &[]).expect("loads");
        crate::model::build::build(&sc).expect("builds")
    }

    /// Steady flow across the network with p = 1 on nodes at x ≤ 1e-9 and p = 0 at x ≥ 1 − 1e-9 (a
    /// Gauss–Seidel solve of the pipe Laplacian), returning the flow out through x = 1 per unit `b³/(12η)`.
    fn through_flow(net: &FlowNetwork) -> f64 {
        let n = net.pos.len();
        let fixed: Vec<Option<f64>> = net
            .pos
            .iter()
            .map(|p| {
                if p.x <= 1e-9 {
                    Some(1.0)
                } else if p.x >= 1.0 - 1e-9 {
                    Some(0.0)
                } else {
                    None
                }
            })
            .collect();
        let mut adj: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        for (k, &[a, b]) in net.pipes.iter().enumerate() {
            adj[a as usize].push((b as usize, net.factor[k]));
            adj[b as usize].push((a as usize, net.factor[k]));
        }
        let mut p: Vec<f64> = fixed.iter().map(|f| f.unwrap_or(0.5)).collect();
        for _ in 0..20000 {
            for i in 0..n {
                if fixed[i].is_none() {
                    let (s, w) = adj[i].iter().fold((0.0, 0.0), |(s, w), &(j, g)| (s + g * p[j], w + g));
                    if w > 0.0 {
                        p[i] = s / w;
                    }
                }
            }
        }
        (0..n)
            .filter(|&i| fixed[i] == Some(0.0))
            .map(|i| adj[i].iter().map(|&(j, g)| g * (p[j] - p[i])).sum::<f64>())
            .sum()
    }

    const ROCK: &str = "[rock]\ndensity = 2700\nyoung = 50e9\npoisson = 0.25\n[[joints]]\nname = \"j\"\nlaw = \"coulomb\"\ntension = 1e6\ncohesion = 1e6\nfriction = 30\n\
                        [[stages]]\nname = \"s\"\nsteps = 1\n";

    /// A 1 m square fracture: areas sum to 1 m², and a linear pressure drop of 1 over 1 m carries exactly
    /// the parallel-plate flow of 1 m width (factor 1), at two zonings (4 and 3 cells a side).
    #[test]
    fn a_planar_fracture_carries_the_parallel_plate_flow() {
        for zoning in ["zone_size = 0.25", "zone_size = 0.4"] {
            let text = format!(
                "name = \"f\"\n[model]\ndomain = {{ box = {{ lo = [0, 0, 0], hi = [1, 1, 1] }} }}\n{zoning}\n\
                 cuts = [{{ joint = \"j\", point = [0, 0, 0.5], normal = [0, 0, 1] }}]\n{ROCK}"
            );
            let m = model(&text);
            let net = build_network(&m, &|_| true, &[]).expect("network");
            let area: f64 = net.area.iter().sum();
            assert!((area - 1.0).abs() < 1e-12, "area {area}");
            assert!(net.factor.iter().all(|&g| g >= -1e-12), "structured faces give no negative pipe");
            let q = through_flow(&net);
            assert!((q - 1.0).abs() < 1e-9, "{zoning}: flow {q} per unit b³/12η, expected 1");
        }
    }

    /// A fracture disc of radius 0.3 on the plane z = 0.5 of a 1 m cube (zones 0.1 m): its sub-contacts
    /// are those whose node lies within 0.3 m of the centre, their area πr² to the staircase of the
    /// zoning, the rest of the plane keeps the cut's joint; and with both joints carrying fluid the
    /// plane's network is the unsplit one — the parallel-plate flow crosses the disc's rim.
    #[test]
    fn a_fracture_disc_takes_its_part_of_the_plane() {
        let text = format!(
            "name = \"f\"\n[model]\ndomain = {{ box = {{ lo = [0, 0, 0], hi = [1, 1, 1] }} }}\nzone_size = 0.1\n\
             cuts = [{{ joint = \"j\", point = [0.5, 0.5, 0.5], normal = [0, 0, 1], disc = {{ radius = 0.3, joint = \"d\" }} }}]\n\
             {ROCK}[[joints]]\nname = \"d\"\nlaw = \"coulomb\"\ntension = 0\ncohesion = 0\nfriction = 30\n"
        );
        let m = model(&text);
        let (mut disc, mut rest) = (0.0, 0.0);
        for k in 0..m.subcontacts.node.len() {
            let c = m.subcontacts.contact[k] as usize;
            let p = m.position(m.subcontacts.node[k]);
            let r = ((p.x - 0.5).powi(2) + (p.y - 0.5).powi(2)).sqrt();
            let joint = m.joints[m.contacts.joint[c] as usize].name.as_str();
            assert_eq!(joint == "d", r <= 0.3 + 1e-12, "sub-contact {k} at r = {r} has joint {joint}");
            *(if joint == "d" { &mut disc } else { &mut rest }) += m.subcontacts.area[k];
        }
        let exact = std::f64::consts::PI * 0.09;
        assert!(
            (disc - exact).abs() < 0.5 * 2.0 * std::f64::consts::PI * 0.3 * 0.1,
            "disc area {disc} against {exact}"
        );
        assert!((disc + rest - 1.0).abs() < 1e-12, "the plane's area {}", disc + rest);
        let contact_area: f64 = m.contacts.area.iter().sum();
        assert!((contact_area - 1.0).abs() < 1e-12, "contact areas {contact_area}");
        let net = build_network(&m, &|_| true, &[]).expect("network");
        let q = through_flow(&net);
        assert!((q - 1.0).abs() < 1e-9, "flow {q} across the disc's rim, expected 1");
        // Only the disc carries fluid: its network holds its sub-contacts and no more.
        let d = m.joint("d").expect("disc joint") as u32;
        let net = build_network(&m, &|j| j == d, &[]).expect("network");
        let area: f64 = net.area.iter().sum();
        assert!((area - disc).abs() < 1e-12, "disc network area {area} against {disc}");
    }

    /// Two joints crossing at x = 0.5 (four blocks): the horizontal plane is two contacts whose seam
    /// nodes merge (else no flow would cross x = 0.5), and it meets the vertical plane along a line.
    #[test]
    fn fluid_crosses_contact_seams_and_joint_intersections() {
        let text = format!(
            "name = \"f\"\n[model]\ndomain = {{ box = {{ lo = [0, 0, 0], hi = [1, 1, 1] }} }}\nzone_size = 0.25\n\
             cuts = [{{ joint = \"j\", point = [0, 0, 0.5], normal = [0, 0, 1] }}, \
             {{ joint = \"j\", point = [0.5, 0, 0], normal = [1, 0, 0] }}]\n{ROCK}"
        );
        let m = model(&text);
        let net = build_network(&m, &|_| true, &[]).expect("network");
        let area: f64 = net.area.iter().sum();
        assert!((area - 2.0).abs() < 1e-12, "two 1 m² planes: {area}");
        // Nodes on the intersection line x = 0.5, z = 0.5 belong to both planes: 5 of them, merged.
        let on_line = net.pos.iter().filter(|p| (p.x - 0.5).abs() < 1e-9 && (p.z - 0.5).abs() < 1e-9).count();
        assert_eq!(on_line, 5);
        let q = through_flow(&net);
        assert!((q - 1.0).abs() < 1e-9, "flow {q} across the seam, expected 1");
    }
}
