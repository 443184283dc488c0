//! Deformable-block mechanics against closed forms: uniaxial compression of one block (Young's modulus and
//! Poisson's ratio come back out), and of two blocks through a joint (joint compliance adds `σ/k_n`).

#![allow(clippy::needless_range_loop)]

mod common;
use granite::io::scenario;
use granite::run::{Progress, Simulation};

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

fn run(
    text: &str,
    name: &str,
) -> (
    Simulation,
    granite::io::summary::Summary,
    std::path::PathBuf,
) {
    let (sc, src) = scenario::load_str("column.toml", text, &[]).expect("loads");
    let mut sim = Simulation::new(sc, &src).expect("builds");
    let out = common::scratch(name);
    let s = sim.run(&out, Progress::Off).expect("runs");
    (sim, s, out)
}

#[test]
fn uniaxial_compression_of_one_block() {
    let (sim, s, out) = run(&column_text("", "coulomb"), "uniaxial");
    assert_eq!(s.stages[0].ended_by, "equilibrium", "{:?}", s.stages);
    let top = *common::column(&out, "top_z").last().expect("row");
    let expect = -1e6 * 1.0 / 50e9;
    eprintln!(
        "uniaxial: top {top:e} m vs {expect:e} m ({:.2e} relative)",
        (top - expect) / expect
    );
    assert!(
        (top - expect).abs() < 1e-3 * expect.abs(),
        "top {top} vs {expect}"
    );
    for st in &sim.sub.zones.stress {
        assert!((st[2] + 1e6).abs() < 1e-3 * 1e6, "szz {}", st[2]);
        assert!(st[0].abs() < 1e-3 * 1e6 && st[1].abs() < 1e-3 * 1e6);
    }
    // Lateral expansion ν·|ε_zz| at the free face x = 1.
    let m = &sim.model;
    let (mut sum, mut n) = (0.0, 0);
    for g in 0..m.gridpoints.pos.len() {
        if (m.gridpoints.pos[g].x - 1.0).abs() < 1e-9 {
            sum += sim.sub.gp.x[g].x - m.gridpoints.pos[g].x;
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
        eprintln!(
            "{law}: top {top:e} m vs {expect:e} m ({:.2e} relative)",
            (top - expect) / expect
        );

        assert!(
            (top - expect).abs() < 2e-3 * expect.abs(),
            "{law}: top {top} vs {expect}"
        );
        for st in &sim.sub.sc.state {
            assert!(
                (st.sigma_n + 1e6).abs() < 2e-3 * 1e6,
                "{law}: joint stress {}",
                st.sigma_n
            );
        }
    }
}
