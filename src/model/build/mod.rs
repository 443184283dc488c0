//! Builds a [`Model`] from a validated scenario: blocks by cutting and Voronoi, zoning, contacts and
//! sub-contacts, joint parameters (with eq 2.9's default `k_n`), and groups.
//!
//! Geometry-dependent input errors (a cut that leaves an empty block, a group that selects nothing) are
//! returned as [`PathError`]s so that the caller can point at the scenario line.

use super::geometry::{self, Plane, Polyhedron, Vec3, BOUNDARY_PLANE};
use super::mesh::Zoning;
use super::*;
use crate::scenario::{PathError, Scenario};
use std::collections::HashMap;
use zoning::{checks, on_faces, zone_one, Zoned};

mod zoning;

/// Relative tolerance of geometric tests (times the domain size).
const REL_EPS: f64 = 1e-9;

fn v3(a: [f64; 3]) -> Vec3 {
    Vec3::new(a[0], a[1], a[2])
}

fn plane_normal(normal: Option<[f64; 3]>, dip: Option<f64>, dip_dir: Option<f64>) -> Vec3 {
    match (normal, dip, dip_dir) {
        (Some(n), _, _) => v3(n).normalize(),
        (None, Some(d), Some(a)) => geometry::normal_from_dip(d, a),
        _ => Vec3::z(),
    }
}

/// Builds the model. The scenario must have passed [`Scenario::validate`].
pub fn build(scenario: &Scenario) -> Result<Model, PathError> {
    let d = &scenario.model.domain;
    let domain = match (&d.cuboid, &d.prism, &d.annulus) {
        (Some(b), _, _) => Polyhedron::cuboid(v3(b.lo), v3(b.hi)),
        (None, Some(p), _) => Polyhedron::prism(v3(p.center), p.radius, p.height, p.sides),
        (None, None, Some(a)) => {
            let c = v3(a.center);
            let r = a.outer + 1.0;
            Polyhedron::cuboid(c - Vec3::new(r, r, 0.0), c + Vec3::new(r, r, a.height))
        }
        _ => return Err(PathError::new("model.domain", "give exactly one of `box`, `prism` or `annulus`")),
    };
    let size = domain.radius();
    let eps = REL_EPS * size;
    let domain_volume = domain.volume();
    let eps = if d.annulus.is_some() { REL_EPS * d.annulus.as_ref().map(|a| a.outer).unwrap_or(1.0) } else { eps };
    let joint_index: HashMap<&str, u32> =
        scenario.joints.iter().enumerate().map(|(i, j)| (j.name.as_str(), i as u32)).collect();

    // Plane id → joint definition.
    let mut plane_joint: Vec<u32> = Vec::new();
    let mut blocks: Vec<Polyhedron> = vec![domain.clone()];
    let mut domain_volume = domain_volume;
    if let Some(a) = &d.annulus {
        blocks = annulus_blocks(a, &mut plane_joint, &joint_index, eps)?;
        domain_volume = blocks.iter().map(|b| b.volume()).sum();
    }

    if let Some(v) = &scenario.model.voronoi {
        let (lo, hi) = domain.bounds();
        let mut rng = rng::SplitMix64(v.rng_seed);
        let mut seeds = Vec::with_capacity(v.cells);
        let mut tries = 0usize;
        while seeds.len() < v.cells {
            tries += 1;
            if tries > 1000 * v.cells + 1000 {
                return Err(PathError::new("model.voronoi", "could not place the seed points inside the domain"));
            }
            let p = Vec3::new(
                lo.x + (hi.x - lo.x) * rng.next_f64(),
                lo.y + (hi.y - lo.y) * rng.next_f64(),
                lo.z + (hi.z - lo.z) * rng.next_f64(),
            );
            let inside = domain.faces.iter().all(|f| f.normal.dot(&(p - domain.verts[f.verts[0]])) < -1e-6 * size);
            if inside {
                seeds.push(p);
            }
        }
        let joint = joint_index[v.joint.as_str()];
        let mut pair_ids: HashMap<(usize, usize), u32> = HashMap::new();
        let cells = voronoi::voronoi_cells(&domain, &seeds, eps, |i, j| {
            let n = plane_joint.len() as u32;
            *pair_ids.entry((i, j)).or_insert_with(|| {
                plane_joint.push(joint);
                n
            })
        });
        blocks = cells.into_iter().flatten().collect();
    }

    if let Some(r) = &scenario.model.random_planes {
        if r.blocks <= blocks.len() {
            return Err(PathError::new(
                "model.random_planes.blocks",
                format!("the domain is already {} blocks: ask for more", blocks.len()),
            ));
        }
        let mut rng = rng::SplitMix64(r.rng_seed);
        let joint = joint_index[r.joint.as_str()];
        blocks = super::subdivide::random_subdivision(blocks, r.blocks, &mut rng, eps, || {
            plane_joint.push(joint);
            plane_joint.len() as u32 - 1
        })
        .map_err(|m| PathError::new("model.random_planes", m))?;
    }

    let mut discs: Vec<Fracture> = Vec::new();
    for (i, c) in scenario.model.cuts.iter().enumerate() {
        let normal = plane_normal(c.normal, c.dip, c.dip_direction);
        let plane = Plane::through(v3(c.point), normal);
        let id = plane_joint.len() as u32;
        plane_joint.push(joint_index[c.joint.as_str()]);
        if let Some(d) = &c.disc {
            let joint = joint_index[d.joint.as_str()];
            discs.push(Fracture {
                name: d.name.clone().unwrap_or_else(|| format!("cuts.{i}")),
                plane: id,
                centre: v3(c.point),
                normal: normal.normalize(),
                radius: d.radius,
                joint,
            });
        }
        let (next, cut_any) = split_all(&blocks, &plane, id, eps, domain_volume)
            .map_err(|m| PathError::new(format!("model.cuts.{i}"), m))?;
        if !cut_any {
            return Err(PathError::new(
                format!("model.cuts.{i}"),
                "this cut does not pass through the inside of any block: it would leave an empty block (move `point` inside the domain)",
            ));
        }
        blocks = next;
    }
    for (i, s) in scenario.model.joint_sets.iter().enumerate() {
        let n = plane_normal(s.normal, s.dip, s.dip_direction);
        let o = n.dot(&v3(s.origin));
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in &domain.verts {
            lo = lo.min(n.dot(v));
            hi = hi.max(n.dot(v));
        }
        // Counted in floating point first: a tiny spacing must not overflow the integer range (it did, and
        // the loop below then ran for ever).
        let (f0, f1) = (((lo - o) / s.spacing).floor(), ((hi - o) / s.spacing).ceil());
        if (f1 - f0).is_nan() || f1 - f0 > 100_000.0 {
            return Err(PathError::new(
                format!("model.joint_sets.{i}.spacing"),
                format!("spacing {:e} m gives more than 100000 planes across the domain", s.spacing),
            ));
        }
        let (k0, k1) = (f0 as i64, f1 as i64);
        for k in k0..=k1 {
            let off = o + k as f64 * s.spacing;
            if off <= lo + 1e-6 * size || off >= hi - 1e-6 * size {
                continue;
            }
            let plane = Plane { normal: n, offset: off };
            let id = plane_joint.len() as u32;
            plane_joint.push(joint_index[s.joint.as_str()]);
            let (next, _) = split_all(&blocks, &plane, id, eps, domain_volume)
                .map_err(|m| PathError::new(format!("model.joint_sets.{i}"), m))?;
            blocks = next;
        }
    }

    let elastic = crate::laws::elastic::Elastic::from_young_poisson(scenario.rock.young, scenario.rock.poisson);
    let rho = scenario.rock.density;
    let rigid = scenario.model.rigid;
    let thermal = ThermalRock {
        conductivity: scenario.rock.conductivity.unwrap_or(0.0),
        rho_c: rho * scenario.rock.heat_capacity.unwrap_or(0.0),
        expansion: scenario.rock.expansion,
    };
    let mut m = Model {
        elastic,
        density: rho,
        gravity: v3(scenario.model.gravity),
        domain_volume,
        thermal,
        ..Default::default()
    };

    // The zone size of each block: that of the first zone region holding its centroid, else zone_size.
    let in_box = |b: &[f64; 6], p: &Vec3| (0..3).all(|k| p[k] >= b[k] && p[k] <= b[k + 3]);
    let zone_of = |poly: &Polyhedron| {
        let c = poly.centroid();
        scenario
            .model
            .zone_regions
            .iter()
            .find(|r| in_box(&r.cuboid, &c))
            .map(|r| r.zone_size)
            .unwrap_or(scenario.model.zone_size.unwrap_or(size))
    };
    let generated = scenario.model.voronoi.is_some() || scenario.model.random_planes.is_some();
    let zoning = scenario.model.zoning.unwrap_or(if generated { Zoning::Delaunay } else { Zoning::Refine });
    if !rigid {
        let target = scenario.model.zone_size.unwrap_or(size);
        let estimate: f64 = blocks.iter().map(|b| super::mesh::estimate_zones(b, zone_of(b), zoning)).sum();
        if estimate > scenario.model.max_zones as f64 {
            return Err(PathError::new(
                "model.zone_size",
                format!(
                    "zone_size = {target} m would make about {estimate:.3e} zones, more than model.max_zones = {} (raise it, or use a larger zone_size)",
                    scenario.model.max_zones
                ),
            ));
        }
    }
    // Zoned in parallel, as many blocks at a time as there are threads (collected in block order: the
    // same model on any core count), and each batch's meshes dropped once the model has their
    // gridpoints: the whole model's meshes at once were its build's peak (the structured blocks' zones
    // are not kept, `ZoneSet`). Gridpoints and zones, block by block; the flattest zone (angle, zone,
    // block, centroid) for `model.min_dihedral`.
    let mut flattest = (f64::INFINITY, 0usize, 0u32, Vec3::zeros());
    let batch = rayon::current_num_threads().max(1);
    let degenerate = || PathError::new("model.zone_size", "zoning produced a degenerate tetrahedron");
    for polys in blocks.chunks(batch) {
        let mut zoned: Vec<Option<Zoned>> = if rigid {
            polys.iter().map(|_| None).collect()
        } else {
            use rayon::prelude::*;
            polys.par_iter().map(|poly| Some(zone_one(poly, zone_of(poly), zoning))).collect()
        };
        for (poly, zoned) in polys.iter().zip(zoned.iter_mut()) {
            let b = m.blocks.poly.len() as u32;
            let gp0 = m.gridpoints.len() as u32;
            m.blocks.gp_start.push(gp0);
            m.blocks.zone_start.push(m.zones.len() as u32);
            m.blocks.rigid.push(rigid);
            let offset = |ft: &Vec<Vec<[u32; 3]>>| -> Vec<Vec<[u32; 3]>> {
                ft.iter().map(|ft| ft.iter().map(|t| t.map(|k| gp0 + k)).collect()).collect()
            };
            match zoned.take() {
                None => {
                    m.blocks.body.push(m.bodies.block.len() as u32);
                    m.bodies.block.push(b);
                    m.bodies.mass.push(rho * poly.volume());
                    m.bodies.centroid.push(poly.centroid());
                    m.bodies.inertia.push(poly.inertia(rho));
                    m.gridpoints.push_block(&poly.verts, |_| true);
                    let tris = poly
                        .faces
                        .iter()
                        .map(|f| {
                            f.verts[1..]
                                .windows(2)
                                .map(|w| [gp0 + f.verts[0] as u32, gp0 + w[0] as u32, gp0 + w[1] as u32])
                                .collect()
                        })
                        .collect();
                    m.blocks.face_tris.push(tris);
                    let width = (0..poly.faces.len()).map(|f| poly.volume() / poly.face_area_centroid(f).0).collect();
                    m.blocks.face_width.push(width);
                    m.zones.push_block(&[], None);
                }
                Some(Zoned::Lattice(z)) => {
                    // Zoned on its lattice, a range of cells at a time: its zones and interior
                    // gridpoints are made again where read (`model::lattice`).
                    m.blocks.body.push(NONE);
                    if z.degenerate.is_some() {
                        return Err(degenerate());
                    }
                    let (angle, zone, c) = z.flattest;
                    if angle < flattest.0 {
                        flattest = (angle, m.zones.len() + zone, b, c);
                    }
                    let held: Vec<(u32, Vec3)> = z.face_nodes.iter().map(|&(g, x)| (gp0 + g, x)).collect();
                    m.gridpoints.push_held(z.lattice.node_count(), z.extent, &held);
                    m.zones.push_remade(z.lattice.zone_count(), zone_of(poly));
                    m.blocks.face_width.push(z.face_width.clone());
                    m.blocks.face_tris.push(offset(&z.face_tris));
                }
                Some(Zoned::Whole(mesh)) => {
                    m.blocks.body.push(NONE);
                    // A block made again where read (structured) holds its faces' positions only.
                    let on_face = on_faces(&mesh);
                    m.gridpoints.push_block(&mesh.nodes, |k| on_face[k]);
                    let (width, (angle, zone, c)) = checks(&mesh, &on_face).map_err(|_| degenerate())?;
                    if angle < flattest.0 {
                        flattest = (angle, m.zones.len() + zone, b, c);
                    }
                    let tets: Vec<[u32; 4]> = mesh.tets.iter().map(|t| t.map(|k| gp0 + k)).collect();
                    m.zones.push_block(&tets, mesh.structured.then_some(zone_of(poly)));
                    m.blocks.face_width.push(width);
                    m.blocks.face_tris.push(offset(&mesh.face_tris));
                }
            }
            m.blocks.face_in_contact.push(vec![false; poly.faces.len()]);
            m.blocks.poly.push(poly.clone());
        }
    }
    m.blocks.gp_start.push(m.gridpoints.len() as u32);
    m.blocks.zone_start.push(m.zones.len() as u32);
    let (angle, zone, block, c) = flattest;
    if angle < scenario.model.min_dihedral {
        let at = if scenario.model.zoning.is_some() { "model.zoning" } else { "model.zone_size" };
        return Err(PathError::new(
            at,
            format!(
                "block {block} has a zone whose smallest dihedral angle is {angle:.3}° (zone {zone}, centroid ({:.4}, \
                 {:.4}, {:.4}) m), below model.min_dihedral = {}°: such a sliver has almost no stiffness across \
                 its thickness and a stable step near zero, and the model does not settle. Zone it otherwise \
                 (another zone_size or zoning), or set model.min_dihedral = 0 to run it anyway",
                c.x, c.y, c.z, scenario.model.min_dihedral
            ),
        ));
    }

    super::contact_search::find_contacts(&mut m, &plane_joint, eps);
    for c in 0..m.contacts.a.len() {
        let (b, f) = m.contacts.a[c];
        let centre = m.blocks.poly[b as usize].face_area_centroid(f as usize).1;
        if let Some(r) = scenario.model.joint_regions.iter().find(|r| in_box(&r.cuboid, &centre)) {
            m.contacts.joint[c] = joint_index[r.joint.as_str()];
        }
    }
    split_discs(&mut m, &discs);
    m.fractures = discs;
    super::joints::resolve_joints(&mut m, scenario)?;
    m.fluid = scenario.flow;
    m.heat_solver = scenario.thermal;
    m.in_situ = in_situ(&m, scenario)?;
    let carries: Vec<bool> = m.joints.iter().map(|j| j.flow).collect();
    let wells: Vec<(usize, Vec3, Vec3)> = (scenario.groups.iter().enumerate())
        .filter_map(|(i, g)| g.well.as_ref().map(|w| (i, v3(w.from), v3(w.to))))
        .collect();
    let segments: Vec<(Vec3, Vec3)> = wells.iter().map(|w| (w.1, w.2)).collect();
    m.flow = super::flow::build_network(&m, &|j| carries.get(j as usize).copied().unwrap_or(false), &segments)
        .map_err(|(w, why)| PathError::new(format!("groups.{}.well", wells[w].0), why))?;
    build_groups(&mut m, scenario)?;
    // A zone_stress box that holds no zone centroid would record 0/0 (issue 35): refused like an empty group.
    for (i, h) in scenario.history.iter().enumerate() {
        if let (crate::scenario::Quantity::ZoneStress, Some(b)) = (h.quantity, &h.cuboid) {
            let mut any = false;
            m.each_zone(|_, _, x| any |= super::in_box(&super::centroid(x), b));
            if !any {
                let why = if m.zones.is_empty() {
                    "the model has no zones (rigid blocks carry no zone stress)".to_string()
                } else {
                    let (lo, hi) = m.extent();
                    format!(
                        "no zone centroid lies in it (the model spans [{:.4}, {:.4}, {:.4}] to [{:.4}, {:.4}, {:.4}] m)",
                        lo.x, lo.y, lo.z, hi.x, hi.y, hi.z
                    )
                };
                return Err(PathError::new(
                    format!("history.{i}.box"),
                    format!("the zone_stress box of history '{}' selects nothing: {why}", h.name),
                ));
            }
        }
    }
    for (i, st) in scenario.stages.iter().enumerate() {
        for (k, a) in st.apply.iter().enumerate() {
            use crate::scenario::ApplyKind::{FluidFree, FluidPressure, Injection};
            if !matches!(a.kind, Injection | FluidPressure | FluidFree) {
                continue;
            }
            if let Some(g) = m.group(&a.group) {
                if super::flow::group_nodes(&m, g).is_empty() {
                    return Err(PathError::new(
                        format!("stages.{i}.apply.{k}.group"),
                        format!(
                            "group '{}' selects no flow node: none of its gridpoints lies on a joint that carries \
                             fluid (`flow = true`)",
                            a.group
                        ),
                    ));
                }
            }
        }
    }
    keep_positions(&mut m, scenario);
    Ok(m)
}

/// The end of the build: the gridpoints whose positions are read one at a time hold them
/// (`GridpointSet`). The blocks' face triangles' (the contacts, sub-contacts and joints' faces, the
/// flow network) and every gridpoint of a block not made again were held as the blocks were zoned;
/// here the groups' and the nearest to each history point's are added, read from their blocks. The
/// others' are made again with their block's zones where read.
fn keep_positions(m: &mut Model, scenario: &Scenario) {
    let points: Vec<[f64; 3]> = scenario.history.iter().filter_map(|h| h.point).collect();
    let nearest = m.nearest_each(&points);
    m.probes = points.into_iter().zip(nearest).collect();
    let mut more: Vec<u32> = m.groups.iter().flat_map(|g| g.gridpoints.iter().copied()).collect();
    more.extend(m.probes.iter().map(|p| p.1));
    more.sort_unstable();
    more.dedup();
    more.retain(|&g| m.gridpoints.held(g).is_none());
    let mut found = Vec::with_capacity(more.len());
    m.positions_of(&more, |i, x| found.push((more[i], x)));
    m.gridpoints.hold_also(&found);
}

/// Splits every block by `plane`. Returns the new list and whether any block was actually cut.
fn split_all(
    blocks: &[Polyhedron],
    plane: &Plane,
    id: u32,
    eps: f64,
    domain_volume: f64,
) -> Result<(Vec<Polyhedron>, bool), String> {
    let mut out = Vec::with_capacity(blocks.len() * 2);
    let mut cut_any = false;
    for b in blocks {
        match b.split(plane, id, eps) {
            (Some(n), Some(p)) => {
                for part in [&n, &p] {
                    if part.volume() < 1e-9 * domain_volume {
                        return Err(format!(
                            "this cut leaves an empty block (volume {:.3e} m3): move it away from other planes",
                            part.volume()
                        ));
                    }
                }
                cut_any = true;
                out.push(n);
                out.push(p);
            }
            (Some(n), None) => out.push(n),
            (None, Some(p)) => out.push(p),
            (None, None) => return Err("this cut leaves an empty block".into()),
        }
    }
    Ok((out, cut_any))
}

/// Splits every contact on a disc's plane into the part outside the disc (its joint as found) and the
/// part inside (the disc's joint), each a contact of its own with its sub-contacts, whose gridpoint
/// decides (distance from the centre in the plane ≤ radius). The two follow each other in contact order,
/// their areas the sums of their sub-contacts' shares; a contact wholly on one side is kept as it was.
fn split_discs(m: &mut Model, discs: &[Fracture]) {
    if discs.is_empty() {
        return;
    }
    let old = std::mem::take(&mut m.contacts);
    let subs = std::mem::take(&mut m.subcontacts);
    let (cs, sc, gridpoints) = (&mut m.contacts, &mut m.subcontacts, &m.gridpoints);
    for c in 0..old.a.len() {
        let (s0, s1) = (old.sub_start[c] as usize, old.sub_start[c + 1] as usize);
        let (b, f) = old.a[c];
        let plane = m.blocks.poly[b as usize].faces[f as usize].plane_id;
        let inside = |k: usize, d: &Fracture| {
            let r = gridpoints.held(subs.node[k]).unwrap_or_else(|| panic!("sub-contact {k}'s node held")) - d.centre;
            let along = r.dot(&d.normal);
            r.norm_squared() - along * along <= d.radius * d.radius * (1.0 + 1e-12)
        };
        let parts: Vec<(u32, Vec<usize>)> = match discs.iter().find(|d| d.plane == plane) {
            None => vec![(old.joint[c], (s0..s1).collect())],
            Some(d) => {
                let (inner, outer): (Vec<usize>, Vec<usize>) = (s0..s1).partition(|&k| inside(k, d));
                [(old.joint[c], outer), (d.joint, inner)].into_iter().filter(|p| !p.1.is_empty()).collect()
            }
        };
        let whole = parts.len() == 1;
        for (joint, list) in parts {
            let id = cs.a.len() as u32;
            cs.a.push(old.a[c]);
            cs.b.push(old.b[c]);
            cs.normal.push(old.normal[c]);
            cs.area.push(if whole { old.area[c] } else { list.iter().map(|&k| subs.area[k]).sum() });
            cs.joint.push(joint);
            cs.sub_start.push(sc.node.len() as u32);
            for k in list {
                sc.contact.push(id);
                sc.node.push(subs.node[k]);
                sc.target.push(subs.target[k]);
                sc.weight.push(subs.weight[k]);
                sc.area.push(subs.area[k]);
            }
        }
    }
    cs.sub_start.push(sc.node.len() as u32);
}

/// The in-situ field of `model.initial_stress` and `model.in_situ` (see `InSituSpec`): with `k0`, the
/// vertical stress at the model's top is the overburden's weight, and below it the rock's.
fn in_situ(m: &Model, scenario: &Scenario) -> Result<super::InSitu, PathError> {
    let stress = scenario.model.initial_stress.unwrap_or([0.0; 6]);
    let Some(spec) = &scenario.model.in_situ else {
        return Ok(super::InSitu { stress, ..Default::default() });
    };
    let Some(k0) = spec.k0 else {
        let gradient = spec.gradient.unwrap_or([0.0; 6]);
        return Ok(super::InSitu { stress, gradient, reference: spec.surface });
    };
    let top = m.extent().1.z;
    if top > spec.surface + 1e-9 * spec.surface.abs().max(1.0) {
        return Err(PathError::new(
            "model.in_situ.surface",
            format!(
                "the model reaches z = {top} m, above the ground surface at z = {} m: with k0 the vertical stress \
                 is the weight of the ground above, so the surface must be at or above the model's top",
                spec.surface
            ),
        ));
    }
    // g_z < 0 (validated): ρ·g_z is the vertical stress's change per metre of depth, compressive.
    let g = scenario.model.gravity[2];
    let rho_over = spec.overburden_density.unwrap_or(scenario.rock.density);
    let sv_top = rho_over * g * (spec.surface - top).max(0.0);
    let dv = scenario.rock.density * g;
    let mut out = super::InSitu { stress, gradient: [k0[0] * dv, k0[1] * dv, dv, 0.0, 0.0, 0.0], reference: top };
    for (k, f) in [k0[0], k0[1], 1.0].into_iter().enumerate() {
        out.stress[k] += f * sv_top;
    }
    Ok(out)
}

fn build_groups(m: &mut Model, scenario: &Scenario) -> Result<(), PathError> {
    let size = m.domain_volume.cbrt();
    let tol = 1e-6 * size;
    let in_box = |b: &[f64; 6], p: &Vec3| (0..3).all(|k| p[k] >= b[k] - tol && p[k] <= b[k + 3] + tol);
    // The groups chosen by position (a box, a plane, a cylinder): every block's positions read once
    // for all of them, the gridpoints taken in ascending id.
    let mut chosen: Vec<Vec<u32>> = vec![Vec::new(); scenario.groups.len()];
    let by_position: Vec<usize> = (0..scenario.groups.len())
        .filter(|&i| {
            let g = &scenario.groups[i];
            g.cuboid.is_some() || g.plane.is_some() || g.cylinder.is_some()
        })
        .collect();
    if !by_position.is_empty() {
        let planes: Vec<Option<Plane>> = (scenario.groups.iter())
            .map(|g| g.plane.as_ref().map(|pl| Plane::through(v3(pl.point), v3(pl.normal))))
            .collect();
        let holds = |i: usize, p: &Vec3| {
            let g = &scenario.groups[i];
            if let Some(b) = &g.cuboid {
                in_box(b, p)
            } else if let (Some(pl), Some(plane)) = (&g.plane, &planes[i]) {
                plane.distance(p).abs() <= pl.tolerance
            } else if let Some(cy) = &g.cylinder {
                let axis = v3(cy.axis).normalize();
                let d = p - v3(cy.center);
                let r = (d - axis * d.dot(&axis)).norm();
                (r - cy.radius).abs() <= cy.tolerance
            } else {
                false
            }
        };
        for b in 0..m.blocks.poly.len() {
            let g0 = m.blocks.gp_start[b];
            let pos = m.block_positions(b);
            for (k, p) in pos.iter().enumerate() {
                for &i in &by_position {
                    if holds(i, p) {
                        chosen[i].push(g0 + k as u32);
                    }
                }
            }
        }
    }
    for (i, g) in scenario.groups.iter().enumerate() {
        let mut gridpoints = std::mem::take(&mut chosen[i]);
        if by_position.contains(&i) {
            // Chosen above.
        } else if g.well.is_some() {
            let w = scenario.groups[..i].iter().filter(|g| g.well.is_some()).count();
            let node = m.flow.wells[w];
            for (k, &n) in m.flow.of_sub.iter().enumerate() {
                if n == node {
                    gridpoints.push(m.subcontacts.node[k]);
                }
            }
            gridpoints.sort_unstable();
            gridpoints.dedup();
        } else if let Some(b) = &g.blocks_in_box {
            for (blk, poly) in m.blocks.poly.iter().enumerate() {
                if in_box(b, &poly.centroid()) {
                    gridpoints.extend(m.blocks.gp_start[blk]..m.blocks.gp_start[blk + 1]);
                }
            }
        }
        let sel = |k: u32| gridpoints.binary_search(&k).is_ok();
        let mut bodies: Vec<u32> =
            gridpoints.iter().map(|&k| m.blocks.body[m.gp_block(k as usize) as usize]).filter(|&b| b != NONE).collect();
        bodies.dedup();
        let mut faces = Vec::new();
        for (blk, tris) in m.blocks.face_tris.iter().enumerate() {
            for (f, ft) in tris.iter().enumerate() {
                if m.blocks.face_in_contact[blk][f] {
                    continue;
                }
                for t in ft {
                    if t.iter().all(|&k| sel(k)) {
                        faces.push((blk as u32, f as u32, *t));
                    }
                }
            }
        }
        if gridpoints.is_empty() {
            let why =
                if g.blocks_in_box.is_some() { "no block centroid lies in the box" } else { "no gridpoint lies in it" };
            return Err(PathError::new(format!("groups.{i}"), format!("group '{}' selects nothing: {why}", g.name)));
        }
        m.groups.push(Group { name: g.name.clone(), gridpoints, bodies, faces });
    }
    if scenario.model.domain.annulus.is_some() {
        for (k, name) in crate::scenario::ANNULUS_SURFACES.into_iter().enumerate() {
            let id = annulus_plane(k);
            let mut faces = Vec::new();
            let mut gridpoints = Vec::new();
            for (blk, tris) in m.blocks.face_tris.iter().enumerate() {
                for (f, ft) in tris.iter().enumerate() {
                    if m.blocks.poly[blk].faces[f].plane_id != id || m.blocks.face_in_contact[blk][f] {
                        continue;
                    }
                    for t in ft {
                        faces.push((blk as u32, f as u32, *t));
                        gridpoints.extend_from_slice(t);
                    }
                }
            }
            gridpoints.sort_unstable();
            gridpoints.dedup();
            let mut bodies: Vec<u32> = gridpoints
                .iter()
                .map(|&k| m.blocks.body[m.gp_block(k as usize) as usize])
                .filter(|&b| b != NONE)
                .collect();
            bodies.sort_unstable();
            bodies.dedup();
            m.groups.push(Group { name: name.to_string(), gridpoints, bodies, faces });
        }
    }
    Ok(())
}

/// The plane id of the faces of the annulus surface named `scenario::ANNULUS_SURFACES[k]`: groups of
/// those names exist in every annulus model, selecting exactly the faces that make each surface (no
/// distance tolerance).
const fn annulus_plane(k: usize) -> u32 {
    geometry::NAMED_BOUNDARY + k as u32
}

/// The blocks of an annulus sector: each angular sector is a box clipped by its outer and inner chord
/// planes and its two radial planes; the radial planes between sectors carry the joint.
fn annulus_blocks(
    a: &crate::scenario::AnnulusSpec,
    plane_joint: &mut Vec<u32>,
    joint_index: &HashMap<&str, u32>,
    eps: f64,
) -> Result<Vec<Polyhedron>, PathError> {
    let c = v3(a.center);
    let r = a.outer + 1.0;
    let slab = Polyhedron::cuboid(c - Vec3::new(r, r, 0.0), c + Vec3::new(r, r, a.height));
    let n = a.sectors;
    let joint = a.joint.as_deref().and_then(|j| joint_index.get(j).copied());
    // Plane ids of the radial planes between sectors 1..n; the first and last are named boundaries.
    let mut radial = vec![BOUNDARY_PLANE; n + 1];
    radial[0] = annulus_plane(4);
    radial[n] = annulus_plane(5);
    for slot in radial.iter_mut().take(n).skip(1) {
        *slot = plane_joint.len() as u32;
        plane_joint.push(joint.unwrap_or(0));
    }
    let ang = |k: usize| (a.from + (a.to - a.from) * k as f64 / n as f64).to_radians();
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let (t0, t1) = (ang(k), ang(k + 1));
        let tm = 0.5 * (t0 + t1);
        let half = 0.5 * (t1 - t0);
        let m = Vec3::new(tm.cos(), tm.sin(), 0.0);
        let planes = [
            (Plane { normal: m, offset: m.dot(&c) + a.outer * half.cos() }, annulus_plane(1)),
            (Plane { normal: -m, offset: -(m.dot(&c) + a.inner * half.cos()) }, annulus_plane(0)),
            (Plane::through(c, Vec3::new(t0.sin(), -t0.cos(), 0.0)), radial[k]),
            (Plane::through(c, Vec3::new(-t1.sin(), t1.cos(), 0.0)), radial[k + 1]),
        ];
        let mut b = Some(slab.clone());
        for (pl, id) in planes {
            b = b.and_then(|p| p.clip(&pl, id, eps));
        }
        match b {
            Some(mut b) => {
                // The slab's ends: bottom and top of the annulus.
                for f in &mut b.faces {
                    if f.plane_id == BOUNDARY_PLANE && f.normal.z.abs() > 0.999 {
                        f.plane_id = if f.normal.z < 0.0 { annulus_plane(2) } else { annulus_plane(3) };
                    }
                }
                out.push(b)
            }
            None => return Err(PathError::new("model.domain.annulus", "a sector came out empty")),
        }
    }
    Ok(out)
}
