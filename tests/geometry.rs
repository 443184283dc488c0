//! Blocks fill the domain, zones fill the blocks, sub-contact areas sum to their contact's area, and
//! coincident faces zoned alike pair their gridpoints.

#![allow(clippy::needless_range_loop)]

use granite::model::{build, Model};
use granite::scenario;

fn model(geometry: &str, rigid: bool) -> Model {
    model_with(geometry, rigid, &[])
}

fn model_with(geometry: &str, rigid: bool, sets: &[&str]) -> Model {
    model_and(geometry, rigid, sets, "")
}

/// The model of `geometry` with the tables `extra` after the rest (groups, histories).
fn model_and(geometry: &str, rigid: bool, sets: &[&str], extra: &str) -> Model {
    let text = format!(
        r#"name = "g"
[model]
{geometry}
rigid = {rigid}
zone_size = 0.3
[rock]
density = 2700
young = 50e9
poisson = 0.25
[[joints]]
name = "j"
law = "coulomb"
tension = 0
cohesion = 0
friction = 30
[[stages]]
name = "s"
steps = 1
{extra}"#
    );
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let (sc, src) = scenario::load_str("g.toml", &text, &sets).expect("loads");
    build::build(&sc).map_err(|e| src.locate(&e)).expect("builds")
}

fn check(m: &Model) {
    check_zoned(m, 1e-9);
}

/// `zoned`: the largest fraction of a block's volume its zones may miss (the Delaunay zoning merges block
/// vertices closer than 0.3 zone sizes, and its zones fill the hull of the points kept).
fn check_zoned(m: &Model, zoned: f64) {
    let vol: f64 = m.blocks.poly.iter().map(|p| p.volume()).sum();
    assert!((vol - m.domain_volume).abs() < 1e-9 * m.domain_volume, "blocks {vol} vs domain {}", m.domain_volume);
    for b in 0..m.blocks.poly.len() {
        // Each zone's block is the one whose range holds it (`Model::zone_block`).
        let range = m.blocks.zone_start[b] as usize..m.blocks.zone_start[b + 1] as usize;
        assert!(range.clone().all(|z| m.zone_block(z) as usize == b), "block {b}'s zones");
        if m.blocks.rigid[b] {
            continue;
        }
        let view = m.block(b);
        let vols: Vec<f64> =
            view.zones.iter().map(|&n| granite::model::tetrahedron(view.corners(n)).unwrap_or_default().0).collect();
        let zv: f64 = vols.iter().sum();
        let v = m.blocks.poly[b].volume();
        assert!(zv <= v * (1.0 + 1e-9) && zv >= v * (1.0 - zoned), "block {b}: zones {zv} of {v}");
        assert!(vols.iter().all(|&v| v > 0.0));
    }
    zones_are_the_builds(m);
    assert!(!m.contacts.a.is_empty());
    for c in 0..m.contacts.a.len() {
        let s0 = m.contacts.sub_start[c] as usize;
        let s1 = m.contacts.sub_start[c + 1] as usize;
        assert!(s1 > s0);
        let a: f64 = m.subcontacts.area[s0..s1].iter().sum();
        assert!((a - m.contacts.area[c]).abs() < 1e-9 * a, "contact {c}: {a} vs {}", m.contacts.area[c]);
        for w in &m.subcontacts.weight[s0..s1] {
            assert!(w.iter().all(|&x| x >= 0.0) && (w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }
}

/// The zones the model gives, made again or held (`Model::block_zones`), are the build's, and the
/// gridpoints' lumped masses and capacities (`Model::lumped`, not held) are their sums: the masses
/// summed again here from the zones read, in zone order, are `lumped`'s bit for bit, and they add up to
/// the blocks' mass. Returns how many deformable blocks were made again and how many held.
fn zones_are_the_builds(m: &Model) -> (usize, usize) {
    let mut mass = vec![0.0f64; m.gridpoints.len()];
    let mut count = 0;
    let mut whole: Vec<([u32; 4], [granite::model::geometry::Vec3; 4])> = Vec::with_capacity(m.zones.len());
    m.each_zone(|_, n, x| whole.push((n, x)));
    m.each_zone(|z, n, x| {
        assert_eq!(z, count, "zones in order");
        count += 1;
        let b = m.zone_block(z) as usize;
        let gp = m.blocks.gp_start[b]..m.blocks.gp_start[b + 1];
        assert!(n.iter().all(|g| gp.contains(g)), "zone {z}'s corners are its block's gridpoints");
        for (k, &g) in n.iter().enumerate() {
            // The positions a built model holds (faces, groups; every one of a block not made again) are
            // the build's.
            if let Some(p) = m.gridpoints.held(g) {
                assert!(x[k] == p, "zone {z}'s corner {g} read at {:?}, held at {p:?}", x[k]);
            }
        }
        let vol = granite::model::tetrahedron(x).unwrap_or_default().0;
        for g in n {
            mass[g as usize] += m.density * vol / 4.0;
        }
    });
    assert_eq!(count, m.zones.len());
    let ids: Vec<u32> = (0..mass.len() as u32).collect();
    let mut seen = 0;
    m.lumped_of(&ids, |i, _, lm, lc| {
        assert_eq!(i, seen, "gridpoints in order");
        seen += 1;
        assert_eq!(mass[i].to_bits(), lm.to_bits(), "gridpoint {i}: mass {} from the zones read, {lm} lumped", mass[i]);
        let c = lm * m.thermal.rho_c / m.density;
        assert!((lc - c).abs() <= 1e-12 * c.abs(), "gridpoint {i}: capacity {lc}, ρc/ρ of its mass {c}");
        let b = m.gp_block(i) as usize;
        assert!(m.blocks.gp_start[b] as usize <= i && i < m.blocks.gp_start[b + 1] as usize, "gridpoint {i}'s block");
        assert_eq!(
            lm == 0.0,
            m.blocks.rigid[b],
            "gridpoint {i}: mass {lm} in a rigid block or none in a deformable one"
        );
    });
    assert_eq!(seen, mass.len());
    // A block's middle third of zones, and of gridpoints, read alone (a lattice block's cell columns,
    // `model::lattice::Lattice`; any other block whole) give the whole block's corners, positions and masses.
    for b in 0..m.blocks.poly.len() {
        let third = |r: std::ops::Range<u32>| {
            let n = r.end - r.start;
            (r.start + n / 3..r.start + (2 * n).div_ceil(3).max(n / 3 + 1).min(n)).collect::<Vec<u32>>()
        };
        let zones = third(m.blocks.zone_start[b]..m.blocks.zone_start[b + 1]);
        m.zones_of(&zones, |i, n, x| {
            assert_eq!((n, x), whole[zones[i] as usize], "block {b}'s zone {} read alone", zones[i]);
        });
        let gps = third(m.blocks.gp_start[b]..m.blocks.gp_start[b + 1]);
        m.lumped_of(&gps, |i, x, lm, _| {
            let g = gps[i];
            assert_eq!(lm.to_bits(), mass[g as usize].to_bits(), "block {b}'s gridpoint {g}'s mass read alone");
            assert_eq!(x, m.position(g), "block {b}'s gridpoint {g}'s position read alone");
        });
    }
    // A structured zoning fills its block exactly (a Delaunay one may leave slivers of the hull out).
    for b in (0..m.blocks.poly.len()).filter(|&b| m.zones.remade_at(b).is_some()) {
        let want = m.blocks.poly[b].volume();
        let got = m.lumped(b).mass.iter().sum::<f64>() / m.density;
        assert!(
            (got - want).abs() <= 1e-9 * want,
            "block {b}: its gridpoints' masses sum to {got} m³ of rock, it holds {want}"
        );
    }
    // A block made again gives the zones of its whole structured zoning, face triangles and checks
    // included (the build's path), in the same order.
    for b in (0..m.blocks.poly.len()).filter(|&b| m.zones.remade_at(b).is_some()) {
        let size = m.zones.remade_at(b).unwrap_or_default();
        let whole = granite::model::mesh::structured_hex(&m.blocks.poly[b], size).expect("a structured block");
        let g0 = m.blocks.gp_start[b];
        let want: Vec<[u32; 4]> = whole.tets.iter().map(|t| t.map(|n| n + g0)).collect();
        assert!(*m.block_zones(b) == want[..], "block {b} made again as zoned");
        assert!(*m.block_positions(b) == whole.nodes[..], "block {b}'s gridpoints made again where zoned");
        assert!(*m.block(b).pos == whole.nodes[..] && *m.block(b).zones == want[..], "block {b} read whole");
    }
    // What is read a gridpoint at a time is held: the faces' and the groups' gridpoints; a block not
    // made again holds all of its own, and one made again none of its interior.
    let faces = m.blocks.face_tris.iter().flatten().flatten().flatten();
    for &g in faces.chain(m.groups.iter().flat_map(|g| &g.gridpoints)) {
        assert!(m.gridpoints.held(g).is_some(), "gridpoint {g} of a face or a group held");
    }
    let mut on_face = vec![false; m.gridpoints.len()];
    m.blocks.face_tris.iter().flatten().flatten().flatten().for_each(|&g| on_face[g as usize] = true);
    m.groups.iter().flat_map(|g| &g.gridpoints).for_each(|&g| on_face[g as usize] = true);
    m.probes.iter().for_each(|p| on_face[p.1 as usize] = true);
    for g in 0..m.gridpoints.len() {
        let made = m.zones.remade_at(m.gp_block(g) as usize).is_some();
        assert_eq!(m.gridpoints.held(g as u32).is_some(), on_face[g] || !made, "gridpoint {g} held or made again");
    }
    let deformable = (0..m.blocks.poly.len()).filter(|&b| !m.blocks.rigid[b]);
    let remade = deformable.clone().filter(|&b| m.zones.remade_at(b).is_some()).count();
    (remade, deformable.count() - remade)
}

#[test]
fn box_cut_by_three_joint_sets() {
    let m = model(
        r#"domain = { box = { lo = [0, 0, 0], hi = [2, 1.5, 1] } }
joint_sets = [
  { joint = "j", origin = [0.1, 0, 0], normal = [1, 0, 0], spacing = 0.5 },
  { joint = "j", origin = [0, 0, 0.2], dip = 30, dip_direction = 90, spacing = 0.4 },
  { joint = "j", origin = [0, 0.3, 0], dip = 70, dip_direction = 10, spacing = 0.6 },
]"#,
        false,
    );
    assert!(m.blocks.poly.len() > 50, "{} blocks", m.blocks.poly.len());
    check(&m);
    let (remade, held) = zones_are_the_builds(&m);
    assert!(remade > 0 && held > 0, "hexahedra made again ({remade}), the other blocks held ({held})");
    assert_eq!(
        m.zones.held_bytes(),
        16 * (0..m.blocks.poly.len())
            .filter(|&b| m.zones.remade_at(b).is_none())
            .map(|b| (m.blocks.zone_start[b + 1] - m.blocks.zone_start[b]) as usize)
            .sum::<usize>()
    );
}

/// A block wide enough to be zoned in column tiles (its gridpoints renumbered by their last zone,
/// `mesh::structured_hex`: 91 × 91 cells a layer) is made again with the same numbering. The block is
/// thin along each axis in turn, so that one of the three is thin across its layers, whichever face
/// the zoning starts from.
#[test]
fn a_tiled_block_is_made_again_as_built() {
    let mut tiled = 0;
    for hi in ["[0.022, 1, 1]", "[1, 0.022, 1]", "[1, 1, 0.022]"] {
        let m = model_with(
            &format!("domain = {{ box = {{ lo = [0, 0, 0], hi = {hi} }} }}"),
            false,
            &["model.zone_size=0.011"],
        );
        assert_eq!(m.zones.len(), 6 * 91 * 91 * 2, "91 × 91 × 2 cells");
        assert_eq!(zones_are_the_builds(&m), (1, 0));
        assert_eq!(m.zones.held_bytes(), 0);
        let lattice = m.lattice(0).expect("a block zoned on its lattice");
        tiled += usize::from(lattice.is_tiled());
    }
    // The block thin across its layers is tiled, and read by its lattice's tiled numbering.
    assert!(tiled >= 1, "a tiled block");
}

#[test]
fn persistent_orthogonal_joints_pair_gridpoints() {
    let m = model(
        r#"domain = { box = { lo = [0, 0, 0], hi = [1, 1, 1] } }
joint_sets = [
  { joint = "j", origin = [0, 0, 0], normal = [1, 0, 0], spacing = 0.5 },
  { joint = "j", origin = [0, 0, 0], normal = [0, 0, 1], spacing = 0.5 },
]"#,
        false,
    );
    assert_eq!(m.blocks.poly.len(), 4);
    assert_eq!(m.contacts.a.len(), 4);
    check(&m);
    let sc = &m.subcontacts;
    for k in 0..sc.node.len() {
        let j = sc.weight[k].iter().position(|&w| w > 1.0 - 1e-9).expect("one-hot weight");
        let d = m.position(sc.node[k]) - m.position(sc.target[k][j]);
        assert!(d.norm() < 1e-12);
    }
    // Each contact face is the full 0.5 × 1 interface.
    for &a in &m.contacts.area {
        assert!((a - 0.5).abs() < 1e-12);
    }
}

#[test]
fn voronoi_cells_of_a_prism() {
    // The refine zoning of Voronoi cells leaves slivers (0.18° here; scenarios/README.md): accepted for
    // this check of volumes.
    let m = model_with(
        r#"domain = { prism = { center = [0, 0, 0], radius = 0.5, height = 1.0, sides = 12 } }
voronoi = { joint = "j", cells = 25, rng_seed = 7 }
cuts = [{ joint = "j", point = [0, 0, 0.5], normal = [0, 0, 1] }]
zoning = "refine""#,
        false,
        &["model.min_dihedral=0"],
    );
    assert!(m.blocks.poly.len() >= 25);
    check(&m);
    // The Delaunay zoning (the default with voronoi), at about 3 zones across a cell: the whole volume
    // within 1 %, each block's within 10 % (a block smaller than the zone size, cut off by the plane, loses
    // the most: 4.5 % here).
    let m = model_with(
        r#"domain = { prism = { center = [0, 0, 0], radius = 0.5, height = 1.0, sides = 12 } }
voronoi = { joint = "j", cells = 25, rng_seed = 7 }
cuts = [{ joint = "j", point = [0, 0, 0.5], normal = [0, 0, 1] }]"#,
        false,
        &["model.zone_size=0.1"],
    );
    check_zoned(&m, 0.10);
    let mut zoned = 0.0;
    m.each_zone(|_, _, x| zoned += granite::model::tetrahedron(x).unwrap_or_default().0);
    assert!(zoned >= 0.99 * m.domain_volume, "zoned {zoned} of {}", m.domain_volume);
}

#[test]
fn rigid_blocks_use_face_vertices() {
    let m = model(
        r#"domain = { box = { lo = [0, 0, 0], hi = [1, 1, 1] } }
voronoi = { joint = "j", cells = 12, rng_seed = 3 }"#,
        true,
    );
    check(&m);
    assert!(m.zones.is_empty());
    let nv: usize = m.blocks.poly.iter().map(|p| p.verts.len()).sum();
    assert_eq!(m.gridpoints.len(), nv);
}

/// The fraction of the interior face area (each block face not on the domain boundary) that the
/// contacts cover, and the largest face area left uncovered by more than 1e-6 of it. The cuts of
/// `random_planes` end at the block they divide, so neighbours meet on partly overlapping faces; an
/// overlap with no gridpoint of either face inside the other has no sub-contact and is not covered.
fn faces_covered(m: &Model) -> (f64, f64) {
    let mut covered: std::collections::HashMap<(u32, u32), f64> = Default::default();
    for c in 0..m.contacts.a.len() {
        *covered.entry(m.contacts.a[c]).or_default() += m.contacts.area[c];
        *covered.entry(m.contacts.b[c]).or_default() += m.contacts.area[c];
    }
    let (mut total, mut got_total, mut worst) = (0.0, 0.0, 0.0f64);
    for (b, poly) in m.blocks.poly.iter().enumerate() {
        for (f, face) in poly.faces.iter().enumerate() {
            if granite::model::geometry::is_boundary(face.plane_id) {
                continue;
            }
            let area = poly.face_area_centroid(f).0;
            let got = covered.get(&(b as u32, f as u32)).copied().unwrap_or(0.0);
            assert!(got <= area * (1.0 + 1e-6), "block {b} face {f}: contacts cover {got} of {area} m2");
            if got < area * (1.0 - 1e-6) {
                worst = worst.max(area);
            }
            total += area;
            got_total += got;
        }
    }
    (got_total / total, worst)
}

#[test]
fn random_planes_subdivide_a_prism() {
    let geometry = r#"domain = { prism = { center = [0, 0, 0], radius = 0.5, height = 1.0, sides = 12 } }
random_planes = { joint = "j", blocks = 150, rng_seed = 11 }"#;
    // Contacts cover the interior faces but for overlaps that hold no gridpoint of either face: measured
    // 99.987 % deformable at 5 cm zones (the largest face short of full is 0.11 m², short by 1e-3 of
    // it), 99.06 % rigid (only the face vertices are contact points).
    let m = model_with(geometry, false, &["model.zone_size=0.05"]);
    let (covered, _) = faces_covered(&m);
    assert!(covered > 0.999, "deformable: contacts cover {covered} of the interior faces");
    let (c, i) = granite::model::contact_coverage(&m);
    assert!((c / i - covered).abs() < 1e-9, "the check's coverage {} against {covered}", c / i);
    let m = model(geometry, true);
    let (covered, _) = faces_covered(&m);
    assert!(covered > 0.985, "rigid: contacts cover {covered} of the interior faces");
    assert_eq!(m.blocks.poly.len(), 150);
    check(&m);
    // Sizes and shapes stay close to one another (the largest block is always the one cut, compactly):
    // measured largest/smallest volume 3.13, smallest equivalent/largest diameter 0.359.
    let vols: Vec<f64> = m.blocks.poly.iter().map(|p| p.volume()).collect();
    let (vmin, vmax) = vols.iter().fold((f64::INFINITY, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
    assert!(vmax / vmin < 5.0, "volumes {vmin:.3e}..{vmax:.3e} m3");
    for (b, p) in m.blocks.poly.iter().enumerate() {
        // Equivalent-sphere diameter against the largest vertex distance: 1 for a ball, 0.55 for a cube.
        let mut diameter: f64 = 0.0;
        for (i, x) in p.verts.iter().enumerate() {
            for y in &p.verts[i + 1..] {
                diameter = diameter.max((x - y).norm());
            }
        }
        let d_eq = (6.0 * p.volume() / std::f64::consts::PI).cbrt();
        assert!(d_eq / diameter > 0.33, "block {b}: equivalent diameter {d_eq} of {diameter}");
    }
    // The seed decides the blocks, and only the seed.
    let same = model(geometry, true);
    assert_eq!(format!("{:?}", m.blocks.poly), format!("{:?}", same.blocks.poly));
    let other = model(&geometry.replace("rng_seed = 11", "rng_seed = 12"), true);
    assert_ne!(format!("{:?}", m.blocks.poly), format!("{:?}", other.blocks.poly));
    // Deformable: the Delaunay zoning (the default here too) fills the blocks, and the faces stay covered.
    let m = model_with(&geometry.replace("blocks = 150", "blocks = 40"), false, &["model.zone_size=0.1"]);
    check_zoned(&m, 0.10);
    let (covered, _) = faces_covered(&m);
    assert!(covered > 0.999, "40 blocks at 0.1 m zones: contacts cover {covered} of the interior faces");
}

/// A block made again keeps the positions of its inner gridpoints that are read one at a time — a
/// group's inside it and the one nearest a history point — and `Model::position` gives the bits the
/// block gives when made again.
#[test]
fn inner_gridpoints_read_one_at_a_time_are_held() {
    let m = model_and(
        "domain = { box = { lo = [0, 0, 0], hi = [1, 1, 1] } }",
        false,
        &["model.zone_size=0.25"],
        r#"[[groups]]
name = "core"
box = [0.4, 0.4, 0.4, 0.6, 0.6, 0.6]
[[history]]
name = "u"
quantity = "point_displacement"
point = [0.3, 0.26, 0.74]
component = "x"
"#,
    );
    assert_eq!(zones_are_the_builds(&m), (1, 0), "one block, made again");
    let all = m.positions();
    let inner = |g: u32| (0..3).all(|c| all[g as usize][c] > 0.0 && all[g as usize][c] < 1.0);
    let core = &m.groups[m.group("core").expect("the group")].gridpoints;
    assert!(!core.is_empty() && core.iter().all(|&g| inner(g)), "the group is inside the block");
    let probe = granite::io::history::nearest_gridpoint(&m, [0.3, 0.26, 0.74]);
    assert_eq!(probe, m.nearest([0.3, 0.26, 0.74]), "the probe is the nearest gridpoint");
    assert!(inner(probe), "the history point's gridpoint is inside the block");
    for &g in core.iter().chain([&probe]) {
        assert!(m.gridpoints.held(g).is_some(), "gridpoint {g} held");
        assert!(m.position(g) == all[g as usize], "gridpoint {g}'s position");
    }
    let interior = (0..all.len() as u32).filter(|&g| inner(g)).count();
    let held = (0..all.len() as u32).filter(|&g| m.gridpoints.held(g).is_some()).count();
    assert_eq!(held, all.len() - interior + core.len() + 1, "the faces', the group's and the probe's held");
    // One not held is made again with its block.
    let other = (0..all.len() as u32).find(|&g| inner(g) && m.gridpoints.held(g).is_none()).expect("one not held");
    assert!(m.position(other) == all[other as usize]);
    assert!(m.position(other + 1) == all[other as usize + 1], "the block made again for the first, kept");
}
