//! Deformable-block mechanics against closed forms: uniaxial compression of one block (Young's modulus and
//! Poisson's ratio come back out), and of two blocks through a joint (joint compliance adds `σ/k_n`).

#![allow(clippy::needless_range_loop)]

mod common;
use granite::run::{Progress, Simulation};
use granite::scenario;

fn column_text(cut: &str, joint_law: &str) -> String {
    format!(
        r#"name = "column"
[model]
domain = {{ box = {{ lo = [0, 0, 0], hi = [1, 1, 1] }} }}
zone_size = 0.3
{cut}
[rock]
density = 2700
young = 50e9
poisson = 0.25
[[joints]]
name = "j"
law = "{joint_law}"
kn = 1e12
tension = 1e6
cohesion = 1e6
friction = 30
[mechanics]
density_scaling = true
[[groups]]
name = "bottom"
box = [-1, -1, -0.01, 2, 2, 0.01]
[[groups]]
name = "origin"
box = [-0.01, -0.01, -0.01, 0.01, 0.01, 0.01]
[[groups]]
name = "x0"
box = [-0.01, -1, -0.01, 0.01, 2, 0.01]
[[groups]]
name = "top"
box = [-1, -1, 0.99, 2, 2, 1.01]
[[stages]]
name = "press"
until = "equilibrium"
ratio = 1e-7
max_steps = 200000
apply = [
  {{ group = "bottom", kind = "fixed", components = ["z"] }},
  {{ group = "origin", kind = "fixed" }},
  {{ group = "x0", kind = "fixed", components = ["x"] }},
  {{ group = "top", kind = "pressure", value = 1e6 }},
]
[[history]]
name = "top_z"
quantity = "displacement"
group = "top"
component = "z"
"#
    )
}

fn run(text: &str, name: &str) -> (Simulation, granite::io::summary::Summary, std::path::PathBuf) {
    let (sc, src) = scenario::load_str("column.toml", text, &[]).expect("loads");
    let mut sim = Simulation::new(sc, &src).expect("builds");
    let out = common::scratch(name);
    let s = sim.run(&out, Progress::Off, 1).expect("runs");
    (sim, s, out)
}

#[test]
fn uniaxial_compression_with_mixed_discretisation() {
    // A uniform strain field is reproduced exactly by the nodal averaging too.
    let text = column_text("", "coulomb").replace("density_scaling = true", "density_scaling = true\nmixed = true");
    let (sim, s, out) = run(&text, "uniaxial-mixed");
    assert_eq!(s.stages[0].ended_by, "equilibrium");
    let top = *common::column(&out, "top_z").last().expect("row");
    assert!((top + 2e-5).abs() < 1e-3 * 2e-5, "top {top}");
    for st in &sim.state.zones.stress {
        assert!((st[2] + 1e6).abs() < 1e-3 * 1e6, "szz {}", st[2]);
    }
}

#[test]
fn uniaxial_compression_of_one_block() {
    let (sim, s, out) = run(&column_text("", "coulomb"), "uniaxial");
    assert_eq!(s.stages[0].ended_by, "equilibrium", "{:?}", s.stages);
    let top = *common::column(&out, "top_z").last().expect("row");
    let expect = -1e6 * 1.0 / 50e9;
    eprintln!("uniaxial: top {top:e} m vs {expect:e} m ({:.2e} relative)", (top - expect) / expect);
    assert!((top - expect).abs() < 1e-3 * expect.abs(), "top {top} vs {expect}");
    for st in &sim.state.zones.stress {
        assert!((st[2] + 1e6).abs() < 1e-3 * 1e6, "szz {}", st[2]);
        assert!(st[0].abs() < 1e-3 * 1e6 && st[1].abs() < 1e-3 * 1e6);
    }
    // Lateral expansion ν·|ε_zz| at the free face x = 1.
    let m = &sim.model;
    let (mut sum, mut n) = (0.0, 0);
    for g in 0..m.gridpoints.len() {
        if (m.position(g as u32).x - 1.0).abs() < 1e-9 {
            sum += sim.state.gp.x[g].x - m.position(g as u32).x;
            n += 1;
        }
    }
    let ux = sum / n as f64;
    assert!((ux - 0.25 * 2e-5).abs() < 1e-3 * 5e-6, "ux {ux}");
}

#[test]
fn compression_through_a_joint_adds_its_compliance() {
    let cut = r#"cuts = [{ joint = "j", point = [0, 0, 0.5], normal = [0, 0, 1] }]"#;
    for law in ["coulomb", "cohesive"] {
        let (sim, s, out) = run(&column_text(cut, law), &format!("joint-{law}"));
        assert_eq!(s.stages[0].ended_by, "equilibrium");
        let top = *common::column(&out, "top_z").last().expect("row");
        let expect = -1e6 / 50e9 - 1e6 / 1e12;
        eprintln!("{law}: top {top:e} m vs {expect:e} m ({:.2e} relative)", (top - expect) / expect);

        assert!((top - expect).abs() < 2e-3 * expect.abs(), "{law}: top {top} vs {expect}");
        for st in &sim.state.sc.state {
            assert!((st.sigma_n + 1e6).abs() < 2e-3 * 1e6, "{law}: joint stress {}", st.sigma_n);
        }
    }
}

/// A column under its own weight: σ_zz = −ρ·g·(H − z) at every zone centroid (lateral faces on rollers,
/// so the stress is exact for linear elements up to the lumped-mass load split).
#[test]
fn deformable_column_under_gravity() {
    let text = r#"name = "gravity"
[model]
domain = { box = { lo = [0, 0, 0], hi = [1, 1, 2] } }
zone_size = 0.3
gravity = [0, 0, -10]
[rock]
density = 2500
young = 20e9
poisson = 0.2
[mechanics]
density_scaling = true
[[groups]]
name = "bottom"
plane = { point = [0, 0, 0], normal = [0, 0, 1] }
[[groups]]
name = "x_sides"
box = [-0.001, -1, -1, 0.001, 2, 3]
[[groups]]
name = "x_sides_far"
plane = { point = [1, 0, 0], normal = [1, 0, 0] }
[[groups]]
name = "y_sides"
box = [-1, -0.001, -1, 2, 0.001, 3]
[[groups]]
name = "y_sides_far"
plane = { point = [0, 1, 0], normal = [0, 1, 0] }
[[stages]]
name = "settle"
until = "equilibrium"
ratio = 1e-8
max_steps = 200000
apply = [
  { group = "bottom", kind = "fixed" },
  { group = "x_sides", kind = "fixed", components = ["x"] },
  { group = "x_sides_far", kind = "fixed", components = ["x"] },
  { group = "y_sides", kind = "fixed", components = ["y"] },
  { group = "y_sides_far", kind = "fixed", components = ["y"] },
]
"#;
    let (sim, s, _) = run(text, "gravity");
    assert_eq!(s.stages[0].ended_by, "equilibrium");
    let m = &sim.model;
    let mut corners = Vec::new();
    m.each_zone(|_, _, x| corners.push(x));
    let mut worst: f64 = 0.0;
    for (z, st) in sim.state.zones.stress.iter().enumerate() {
        let zc: f64 = corners[z].iter().map(|p| p.z).sum::<f64>() / 4.0;
        let expect = -2500.0 * 10.0 * (2.0 - zc);
        worst = worst.max((st[2] - expect).abs());
    }
    // Volume-weighted means over the layers of cells (7 of 2/7 m at zone_size 0.3) carry the weight above.
    let mut slabs = [(0.0f64, 0.0f64, 0.0f64); 7];
    for (z, st) in sim.state.zones.stress.iter().enumerate() {
        let zc: f64 = corners[z].iter().map(|p| p.z).sum::<f64>() / 4.0;
        let k = ((zc / 2.0 * 7.0) as usize).min(6);
        let v = granite::model::tetrahedron(corners[z]).unwrap_or_default().0;
        slabs[k].0 += v * st[2];
        slabs[k].1 += v * zc;
        slabs[k].2 += v;
    }
    let mut worst_slab: f64 = 0.0;
    for (sz, zz, v) in slabs {
        worst_slab = worst_slab.max((sz / v + 2500.0 * 10.0 * (2.0 - zz / v)).abs());
    }
    eprintln!("gravity column: worst zone |szz - exact| = {worst:.1} Pa, worst slab mean {worst_slab:.1} Pa, of rho*g*H = 50000 Pa");
    assert!(worst < 0.05 * 50_000.0, "worst {worst}");
    assert!(worst_slab < 0.01 * 50_000.0, "worst slab {worst_slab}");
}

/// A rigid block resting on a fixed rigid block under gravity: the joint carries its weight.
#[test]
fn rigid_block_rests_on_a_joint() {
    let text = r#"name = "rest"
[model]
domain = { box = { lo = [0, 0, 0], hi = [1, 1, 1] } }
rigid = true
gravity = [0, 0, -10]
cuts = [{ joint = "j", point = [0, 0, 0.4], normal = [0, 0, 1] }]
[rock]
density = 2500
young = 20e9
poisson = 0.2
[[joints]]
name = "j"
law = "coulomb"
tension = 0
cohesion = 0
friction = 30
[mechanics]
density_scaling = true
[[groups]]
name = "lower"
blocks_in_box = [-1, -1, -1, 2, 2, 0.4]
[[stages]]
name = "settle"
until = "equilibrium"
ratio = 1e-7
max_steps = 100000
apply = [{ group = "lower", kind = "fixed" }]
[[history]]
name = "sigma_n"
quantity = "joint_stress"
joint = "j"
"#;
    let (_, s, out) = run(text, "rest");
    assert_eq!(s.stages[0].ended_by, "equilibrium");
    let sig = *common::column(&out, "sigma_n").last().expect("row");
    let expect = -2500.0 * 10.0 * 0.6;
    eprintln!("rigid rest: sigma_n {sig} vs {expect}");
    assert!((sig - expect).abs() < 1e-4 * expect.abs(), "{sig} vs {expect}");
    assert_eq!(s.failure_now["slip"], 0);
}

/// A 12-sided prism of deformable blocks made by `blocks` (a `[model]` line), with cohesive joints,
/// pulled from the top at 2e-7 m per step for 1 500 steps, its bottom held.
fn pulled_prism(name: &str, blocks: &str, zone_size: f64) -> String {
    format!(
        r#"name = "{name}"
[model]
domain = {{ prism = {{ center = [0, 0, 0], radius = 0.25, height = 1.0, sides = 12 }} }}
zone_size = {zone_size}
{blocks}
[rock]
density = 2700
young = 50e9
poisson = 0.25
[[joints]]
name = "g"
law = "cohesive"
tension = 10e6
cohesion = 20e6
friction = 50
lambda_u = 30
[mechanics]
density_scaling = true
[[groups]]
name = "bottom"
box = [-1, -1, -0.001, 1, 1, 0.001]
[[groups]]
name = "top"
box = [-1, -1, 0.999, 1, 1, 1.001]
[[stages]]
name = "pull"
steps = 1500
record_every = 100
apply = [{{ group = "bottom", kind = "fixed" }}, {{ group = "top", kind = "velocity", x = 0, y = 0, z = 2e-7 }}]
[[history]]
name = "ratio"
quantity = "unbalanced_ratio"
"#
    )
}

/// Voronoi blocks have sliver zones (a face with a 36 µm edge here) whose mode the stable-step bound fits
/// tightly; with local damping amplifying opposing forces by 1 + α the step must allow for it, or the run
/// grows without bound within a few hundred steps (the regression this guards).
#[test]
fn voronoi_specimen_with_sliver_zones_stays_stable() {
    let text = pulled_prism("vor", r#"voronoi = { joint = "g", cells = 60, rng_seed = 5 }"#, 0.3);
    let (sim, s, out) = run(&text, "voronoi");
    assert_eq!(sim.model.blocks.poly.len(), 60);
    assert!(s.failure_past["tension_load"] > 0, "joints are loaded into softening: {:?}", s.failure_past);
    let ratio = common::column(&out, "ratio");
    assert!(ratio.iter().all(|r| r.is_finite() && *r < 10.0), "{ratio:?}");
}

/// The same pull on blocks cut by random planes: their faces meet on partial overlaps (node-to-face
/// contacts across them), and the run loads the joints into softening and stays bounded.
#[test]
fn random_planes_specimen_is_pulled_into_softening() {
    let text = pulled_prism("rp", r#"random_planes = { joint = "g", blocks = 60, rng_seed = 5 }"#, 0.1);
    let (sim, s, out) = run(&text, "random-planes");
    assert_eq!(sim.model.blocks.poly.len(), 60);
    let (covered, interior) = granite::model::contact_coverage(&sim.model);
    assert!(covered > 0.99 * interior, "contacts cover {covered} of {interior} m2");
    assert!(s.failure_past["tension_load"] > 0, "joints are loaded into softening: {:?}", s.failure_past);
    let ratio = common::column(&out, "ratio");
    assert!(ratio.iter().all(|r| r.is_finite() && *r < 10.0), "{ratio:?}");
}

#[test]
fn a_traction_and_a_pressure_on_one_group_add_and_free_removes_both() {
    // 1 MPa pressure plus an upward traction of 0.4 MPa on the top: the net compression is 0.6 MPa, so
    // the top moves down 0.6·L/E (before the fix the traction replaced the pressure and the block was
    // pulled up by 0.4 MPa).
    let both = column_text("", "coulomb").replace(
        "{ group = \"top\", kind = \"pressure\", value = 1e6 },",
        "{ group = \"top\", kind = \"pressure\", value = 1e6 },\n  { group = \"top\", kind = \"traction\", value = [0, 0, 0.4e6] },",
    );
    assert_ne!(both, column_text("", "coulomb"));
    let (_, s, out) = run(&both, "traction-plus-pressure");
    assert_eq!(s.stages[0].ended_by, "equilibrium");
    let top = *common::column(&out, "top_z").last().expect("rows");
    let expect = -0.6e6 * 1.0 / 50e9;
    assert!((top - expect).abs() < 1e-3 * expect.abs(), "top {top:e}, expected {expect:e}");
    // `free` on the top then removes both loads: the column springs back to zero displacement.
    let freed = both.replace(
        "[[history]]",
        "[[stages]]\nname = \"release\"\nuntil = \"equilibrium\"\nratio = 1e-7\nmax_steps = 200000\napply = [{ group = \"top\", kind = \"free\", components = [] }]\n[[history]]",
    );
    let (_, s, out) = run(&freed, "free-removes-loads");
    assert_eq!(s.stages[1].ended_by, "equilibrium");
    let top = *common::column(&out, "top_z").last().expect("rows");
    assert!(top.abs() < 1e-3 * expect.abs(), "after free: top {top:e}");
}

#[test]
fn reactions_zone_stresses_and_point_probes_in_the_history() {
    let text = column_text("", "coulomb")
        + r#"
[[history]]
name = "R_bottom"
quantity = "reaction"
group = "bottom"
component = "z"
[[history]]
name = "szz"
quantity = "zone_stress"
box = [-1, -1, -1, 2, 2, 2]
component = "zz"
[[history]]
name = "mises"
quantity = "zone_stress"
box = [-1, -1, -1, 2, 2, 2]
component = "von_mises"
[[history]]
name = "s3"
quantity = "zone_stress"
box = [-1, -1, -1, 2, 2, 2]
component = "min_principal"
[[history]]
name = "s1"
quantity = "zone_stress"
box = [-1, -1, -1, 2, 2, 2]
component = "max_principal"
[[history]]
name = "corner_dz"
quantity = "point_displacement"
point = [1.0, 1.0, 1.02]
component = "z"
"#;
    let (_, s, out) = run(&text, "reactions");
    assert_eq!(s.stages[0].ended_by, "equilibrium");
    let last = |c: &str| *common::column(&out, c).last().expect("rows");
    // 1 MPa on the 1 m² top: the bottom's held z components push back with 1 MN.
    let (r, szz, mises, dz) = (last("R_bottom"), last("szz"), last("mises"), last("corner_dz"));
    assert!((r - 1e6).abs() < 1e-3 * 1e6, "reaction {r}");
    assert!((szz + 1e6).abs() < 1e-3 * 1e6, "mean zone σ_zz {szz}");
    assert!((mises - 1e6).abs() < 2e-3 * 1e6, "von Mises of uniaxial stress {mises}");
    let (s1, s3) = (last("s1"), last("s3"));
    assert!((s3 + 1e6).abs() < 2e-3 * 1e6 && s1.abs() < 2e-3 * 1e6, "principal stresses {s3}, {s1}");
    let expect = -1e6 * 1.0 / 50e9;
    assert!((dz - expect).abs() < 1e-3 * expect.abs(), "corner gridpoint dz {dz:e}");
    assert!(s.history_points.iter().any(|p| p.column == "corner_dz" && (p.position[2] - 1.0).abs() < 1e-12));
}

/// Graded zoning under a uniform in-situ stress: two blocks zoned 0.25 m and 0.125 m meet on a weak
/// cohesive joint (Table 1's fracture set: 10 kPa tension, ~nm to full opening), with the boundary
/// loads that hold the stress. The joint tractions must balance the zones' stress on both sides, so
/// the model is at equilibrium at once and no sub-contact fails — whichever block is the finer one.
/// (Coarse gridpoints on fine triangles, the former choice when the coarse block came first, left the
/// fine side's nodes out of balance: the FTES model at 0.025 m in 0.05 m softened 290 sub-contacts.)
#[test]
fn graded_zoning_holds_a_uniform_in_situ_stress() {
    for fine in [[-1.0, -1.0, 0.5, 2.0, 2.0, 2.0], [-1.0, -1.0, -1.0, 2.0, 2.0, 0.5]] {
        let text = format!(
            r#"name = "graded"
[model]
domain = {{ box = {{ lo = [0, 0, 0], hi = [1, 1, 1] }} }}
zone_size = 0.25
zone_regions = [{{ box = {fine:?}, zone_size = 0.125 }}]
initial_stress = [-3.3333333333333333e5, -3.3333333333333333e5, -1e6, 0, 0, 0]
cuts = [{{ joint = "weak", point = [0, 0, 0.5], normal = [0, 0, 1] }}]
[rock]
density = 2700
young = 50e9
poisson = 0.25
[[joints]]
name = "weak"
law = "cohesive"
tension = 1e4
cohesion = 1e5
friction = 30
lambda_u = 1.27
[mechanics]
density_scaling = true
[[groups]]
name = "x0"
plane = {{ point = [0, 0, 0], normal = [1, 0, 0] }}
[[groups]]
name = "x1"
plane = {{ point = [1, 0, 0], normal = [1, 0, 0] }}
[[groups]]
name = "y0"
plane = {{ point = [0, 0, 0], normal = [0, 1, 0] }}
[[groups]]
name = "y1"
plane = {{ point = [0, 1, 0], normal = [0, 1, 0] }}
[[groups]]
name = "bottom"
plane = {{ point = [0, 0, 0], normal = [0, 0, 1] }}
[[groups]]
name = "top"
plane = {{ point = [0, 0, 1], normal = [0, 0, 1] }}
[[stages]]
name = "confine"
until = "equilibrium"
apply = [
  {{ group = "x0", kind = "fixed", components = ["x"] }},
  {{ group = "x1", kind = "fixed", components = ["x"] }},
  {{ group = "y0", kind = "fixed", components = ["y"] }},
  {{ group = "y1", kind = "fixed", components = ["y"] }},
  {{ group = "bottom", kind = "fixed", components = ["z"] }},
  {{ group = "top", kind = "pressure", value = 1e6 }},
]
"#
        );
        let (_, s, _) = run(&text, &format!("graded-in-situ-{}", fine[2]));
        assert!(s.counts.zones == 1728, "two zonings: {} zones", s.counts.zones);
        let failed: usize = s.failure_past.values().sum();
        assert_eq!(failed, 0, "fine block {fine:?}: failures {:?} after {} steps", s.failure_past, s.steps);
        assert!(s.steps <= 50, "fine block {fine:?}: {} steps to equilibrium", s.steps);
    }
}

/// A column 500–520 m deep under gravity, cut by a horizontal and a vertical weak joint, starting from
/// the stress of its depth (`model.in_situ` with K0): every zone must hold `σ_zz = −ρ g d`,
/// `σ_xx = 0.8 σ_zz`, `σ_yy = 0.6 σ_zz` at its centroid (computed here, not by the code), and with the
/// in-situ traction on the faces that move and rollers on the others the model must be at rest from
/// the first step: no gridpoint moves by more than 1e-9 of what the column settles under its own weight
/// from rest (which the same model, started at rest, shows), no sub-contact fails.
/// The column of the depth tests, with `in_situ` in its `[model]`.
fn depth_column(in_situ: &str) -> String {
    format!(
        r#"name = "at depth"
[model]
domain = {{ box = {{ lo = [0, 0, -520], hi = [10, 10, -500] }} }}
zone_size = 2.5
gravity = [0, 0, -9.81]
{in_situ}
cuts = [{{ joint = "weak", point = [0, 0, -510], normal = [0, 0, 1] }},
        {{ joint = "weak", point = [5, 0, 0], normal = [1, 0, 0] }}]
[rock]
density = 2700
young = 50e9
poisson = 0.25
[[joints]]
name = "weak"
law = "cohesive"
tension = 1e4
cohesion = 1e5
friction = 30
lambda_u = 1.27
[mechanics]
density_scaling = true
[[groups]]
name = "x0"
plane = {{ point = [0, 0, 0], normal = [1, 0, 0] }}
[[groups]]
name = "x1"
plane = {{ point = [10, 0, 0], normal = [1, 0, 0] }}
[[groups]]
name = "y"
plane = {{ point = [0, 0, 0], normal = [0, 1, 0] }}
[[groups]]
name = "y1"
plane = {{ point = [0, 10, 0], normal = [0, 1, 0] }}
[[groups]]
name = "bottom"
plane = {{ point = [0, 0, -520], normal = [0, 0, 1] }}
[[groups]]
name = "top"
plane = {{ point = [0, 0, -500], normal = [0, 0, 1] }}
[[history]]
name = "ratio"
quantity = "unbalanced_ratio"
[[stages]]
name = "hold"
steps = 300
record_every = 1
apply = [
  {{ group = "x0", kind = "in_situ" }},
  {{ group = "x1", kind = "in_situ" }},
  {{ group = "y", kind = "fixed", components = ["y"] }},
  {{ group = "y1", kind = "fixed", components = ["y"] }},
  {{ group = "bottom", kind = "fixed", components = ["z"] }},
  {{ group = "top", kind = "in_situ" }},
]
"#
    )
}

#[test]
fn a_stress_that_grows_with_depth_is_in_balance_from_the_first_step() {
    let moved = |sim: &Simulation| {
        let (x, x0) = (&sim.state.gp.x, &sim.model.positions());
        x.iter().zip(x0).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max)
    };
    // At rest, the top held by the overburden's weight: the column settles under its own.
    let (rest, _, _) = run(
        &depth_column("").replace(
            r#"{ group = "top", kind = "in_situ" }"#,
            r#"{ group = "top", kind = "pressure", value = 13243500.0 }"#,
        ),
        "depth-from-rest",
    );
    let settle = moved(&rest);
    assert!(settle > 1e-6, "from rest the column settles: {settle} m");

    let (sim, s, out) = run(&depth_column("in_situ = { surface = 0, k0 = [0.8, 0.6] }"), "depth-in-situ");
    let mut centroids = Vec::new();
    sim.model.each_zone(|_, _, x| centroids.push(granite::model::centroid(x)));
    for (z, st) in sim.state.zones.stress.iter().enumerate() {
        let c = centroids[z];
        let szz = -2700.0 * 9.81 * (0.0 - c.z);
        let want = [0.8 * szz, 0.6 * szz, szz, 0.0, 0.0, 0.0];
        for k in 0..6 {
            assert!((st[k] - want[k]).abs() < 1e-9 * szz.abs(), "zone {z} σ[{k}] {} against {}", st[k], want[k]);
        }
    }
    let held = moved(&sim);
    assert!(held < 1e-9 * settle, "in-situ start moved {held} m (from rest {settle} m)");
    let ratio = common::column(&out, "ratio");
    assert!(ratio[0] < 1e-10, "unbalanced ratio at the first step {}", ratio[0]);
    let failed: usize = s.failure_past.values().sum();
    assert_eq!(failed, 0, "failures {:?}", s.failure_past);
    assert!(s.counts.subcontacts > 0);
}

/// What is wrong in an in-situ field is named at its key: k0 without gravity, both forms, a surface
/// below the model's top, a value given to `in_situ`, a k0 of one entry; a gradient that gravity does
/// not hold is accepted with a warning that says so.
#[test]
fn a_stress_with_depth_refuses_what_it_cannot_mean() {
    let error = |text: String| match scenario::load_str("column.toml", &text, &[]) {
        Err(e) => e.to_string(),
        Ok((sc, src)) => match Simulation::new(sc, &src) {
            Err(e) => e.to_string(),
            Ok(_) => String::new(),
        },
    };
    let ok = "in_situ = { surface = 0, k0 = [0.8, 0.6] }";
    for (text, want) in [
        (depth_column(ok).replace("gravity = [0, 0, -9.81]", ""), "needs model.gravity"),
        (depth_column("in_situ = { surface = 0, k0 = [1, 1], gradient = [0, 0, -2.6e4, 0, 0, 0] }"), "exactly one"),
        (depth_column("in_situ = { surface = -505, k0 = [1, 1] }"), "above the ground surface"),
        (depth_column("in_situ = { surface = 0, k0 = [0.8] }"), "exactly"),
        (depth_column("in_situ = { surface = 0, k0 = [-1, 1] }"), "in [0, 10]"),
        (depth_column("in_situ = { surface = 0, k0 = [1, 1], overburden_density = 0 }"), "overburden_density"),
        (depth_column(ok).replace(r#"kind = "in_situ" }"#, r#"kind = "in_situ", value = 1 }"#), "takes no value"),
    ] {
        let e = error(text);
        assert!(e.contains(want), "want '{want}': {e}");
        assert!(e.contains("column.toml:"), "located in the file: {e}");
    }
    let (sc, src) = scenario::load_str(
        "column.toml",
        &depth_column("in_situ = { surface = 0, gradient = [-2e4, -2e4, -2e4, 0, 0, 0] }"),
        &[],
    )
    .expect("loads");
    let sim = Simulation::new(sc, &src).expect("builds");
    let w = sim.warnings();
    assert!(w.iter().any(|w| w.contains("not in balance") && w.contains("column.toml:")), "{w:?}");
    let (sc, src) = scenario::load_str(
        "column.toml",
        &depth_column("in_situ = { surface = 0, gradient = [-2e4, -2e4, -26487, 0, 0, 0] }"),
        &[],
    )
    .expect("loads");
    assert!(Simulation::new(sc, &src).expect("builds").warnings().iter().all(|w| !w.contains("not in balance")));
}
