//! Quasi-static loading breaks only what it should: a step load on a block resting on a joint settles
//! without a large overshoot (rigid blocks: kinetic damping on top of local damping), ramped loads rise
//! without slip below the peak, a restart inside a ramp continues bitwise, and `free` keeps or stops the
//! released velocity as asked.

mod common;
use granite::run::{CheckpointPolicy, Progress, RunOptions, Simulation};
use granite::scenario;

/// A 1 m box cut at z = 0.5 (or a thin slab, the upper block 2 cm high), lower block fixed; stage
/// `press` applies a 2 MPa step pressure on top, stage `shear` a traction `shear` (Pa, along x).
fn text(rigid: bool, thin: bool, shear: f64, ramp: Option<u64>) -> String {
    let top = if thin { 0.52 } else { 1.0 };
    let zoning = if rigid { "rigid = true".to_string() } else { "zone_size = 0.25".to_string() };
    let ramp = ramp.map(|n| format!(", ramp = {n}")).unwrap_or_default();
    let shear_stage = if shear > 0.0 {
        format!(
            "[[stages]]\nname = \"shear\"\nsteps = 3000\napply = [{{ group = \"top\", kind = \"traction\", value = [{shear}, 0, 0]{ramp} }}]\n"
        )
    } else {
        String::new()
    };
    format!(
        r#"name = "step_load"
[model]
domain = {{ box = {{ lo = [0, 0, 0], hi = [1, 1, {top}] }} }}
{zoning}
cuts = [{{ joint = "j", point = [0, 0, 0.5], normal = [0, 0, 1] }}]
[rock]
density = 2700
young = 50e9
poisson = 0.25
[[joints]]
name = "j"
law = "coulomb"
kn = 6e11
ks = 6e10
tension = 1e7
cohesion = 1e6
friction = 40
[[groups]]
name = "lower"
blocks_in_box = [-1, -1, -1, 2, 2, 0.5]
[[groups]]
name = "top"
box = [-1, -1, {lo}, 2, 2, {hi}]
[[stages]]
name = "press"
steps = 3000
apply = [
  {{ group = "lower", kind = "fixed" }},
  {{ group = "top", kind = "pressure", value = 2e6 }},
]
{shear_stage}
[[history]]
name = "u_n"
quantity = "joint_opening"
joint = "j"
[[history]]
name = "slip"
quantity = "failed_past"
joint = "j"
flag = "slip"
[[history]]
name = "u_s"
quantity = "joint_shear"
joint = "j"
"#,
        lo = top - 0.001,
        hi = top + 0.001,
    )
}

fn run(text: &str, sets: &[&str], name: &str) -> std::path::PathBuf {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let (sc, src) = scenario::load_str("step.toml", text, &sets).expect("loads");
    let mut sim = Simulation::new(sc, &src).expect("builds");
    let out = common::scratch(name);
    sim.run(&out, Progress::Off, 1).expect("runs");
    out
}

/// Largest closure past the static one `p/kn` in the press stage, relative.
fn overshoot(out: &std::path::Path) -> f64 {
    let u = common::column(out, "u_n");
    let stat = -2e6 / 6e11;
    let worst = u[..3000].iter().cloned().fold(0.0f64, f64::min);
    assert!((u[2999] / stat - 1.0).abs() < 1e-6, "settles at the static closure: {}", u[2999] / stat);
    worst / stat - 1.0
}

#[test]
fn a_step_pressure_settles_without_a_large_overshoot() {
    let rigid = overshoot(&run(&text(true, false, 0.0, None), &[], "os-rigid"));
    let local = overshoot(&run(&text(true, false, 0.0, None), &["mechanics.body_damping=local"], "os-local"));
    let deformable = overshoot(&run(&text(false, false, 0.0, None), &[], "os-deformable"));
    let scaled = overshoot(&run(&text(true, false, 0.0, None), &["mechanics.density_scaling=true"], "os-scaled"));
    eprintln!(
        "overshoot: rigid {:.2} % (local damping only {:.2} %), deformable {:.2} %, rigid density-scaled {:.2} %",
        100.0 * rigid,
        100.0 * local,
        100.0 * deformable,
        100.0 * scaled
    );
    assert!(rigid < 0.05, "rigid {rigid}");
    assert!(deformable < 0.05, "deformable {deformable}");
    assert!(local > 0.3, "local damping alone overshoots (the case kinetic damping fixes): {local}");
    assert!(scaled < local + 0.25, "density-scaled {scaled}");
}

#[test]
fn a_shear_below_the_peak_never_slips_when_ramped_or_damped_kinetically() {
    // Peak τ = c + σ·tan φ = 1 MPa + 2 MPa·tan 40° on a slab thin enough that the shear's moment does not
    // unload the rear of the joint.
    let peak = 1e6 + 2e6 * 40f64.to_radians().tan();
    let slips = |out: &std::path::Path| common::column(out, "slip").iter().cloned().fold(0.0, f64::max);
    let ramped_local =
        run(&text(true, true, 0.9 * peak, Some(300)), &["mechanics.body_damping=local"], "shear-ramped-local");
    assert_eq!(slips(&ramped_local), 0.0, "ramped to 90 % of the peak with local damping");
    let step_kinetic = run(&text(true, true, 0.9 * peak, None), &[], "shear-step-kinetic");
    assert_eq!(slips(&step_kinetic), 0.0, "a step to 90 % of the peak, kinetic damping");
    let step_local = run(&text(true, true, 0.9 * peak, None), &["mechanics.body_damping=local"], "shear-step-local");
    assert!(slips(&step_local) > 0.0, "local damping alone: the step overshoots into slip");
    let us = *common::column(&ramped_local, "u_s").last().expect("rows");
    let elastic = 0.9 * peak / 6e10;
    assert!((us - elastic).abs() < 1e-3 * elastic, "the elastic shear displacement τ/ks: {us:e} vs {elastic:e}");
}

#[test]
fn a_restart_inside_a_ramp_is_bitwise() {
    let peak = 1e6 + 2e6 * 40f64.to_radians().tan();
    let t = text(true, true, 0.8 * peak, Some(500));
    let (sc, src) = scenario::load_str("ramp.toml", &t, &[]).expect("loads");
    let reference = common::scratch("ramp-ref");
    let s_ref = Simulation::new(sc.clone(), &src).expect("builds").run(&reference, Progress::Off, 1).expect("runs");
    let first = common::scratch("ramp-first");
    let checkpoints = CheckpointPolicy { every_steps: Some(3200), keep: 10, ..Default::default() };
    let opts = RunOptions { threads: 2, checkpoints, ..RunOptions::threads(2) };
    Simulation::new(sc.clone(), &src).expect("builds").run_with(&first, &opts).expect("runs");
    let ck = first.join("checkpoints").join("ckpt-000000003200.h5");
    let c = granite::io::checkpoint::read(&ck).expect("reads");
    assert_eq!((c.stage, c.stage_step), (1, 200), "inside the shear stage's 500-step ramp");
    let second = common::scratch("ramp-second");
    std::fs::copy(first.join("history.csv"), second.join("history.csv")).expect("copy");
    let opts = RunOptions { restart: Some(ck), ..RunOptions::threads(1) };
    let s2 = Simulation::new(sc, &src).expect("builds").run_with(&second, &opts).expect("restart");
    assert_eq!(s2.state_hash, s_ref.state_hash);
    assert!(
        std::fs::read(second.join("history.csv")).expect("h")
            == std::fs::read(reference.join("history.csv")).expect("h")
    );
}

#[test]
fn free_keeps_the_velocity_unless_told_to_stop() {
    // A frictionless, cohesionless joint without pressure: the upper block slides freely once released.
    let base = text(true, false, 0.0, None)
        .replace("tension = 1e7\ncohesion = 1e6\nfriction = 40", "tension = 0\ncohesion = 0\nfriction = 0")
        .replace("{ group = \"top\", kind = \"pressure\", value = 2e6 },", "")
        .replace("steps = 3000", "steps = 10")
        .replacen(
            "[[history]]",
            "[[stages]]\nname = \"push\"\nsteps = 50\napply = [{ group = \"top\", kind = \"velocity\", x = 1e-3 }]\n\
             [[stages]]\nname = \"release\"\nsteps = 50\napply = [{ group = \"top\", kind = \"free\", components = [\"x\"] }]\n\
             [[history]]\nname = \"dx\"\nquantity = \"displacement\"\ngroup = \"top\"\ncomponent = \"x\"\n[[history]]",
            1,
        );
    assert!(base.contains("friction = 0") && !base.contains("pressure"), "{base}");
    // Local damping only: kinetic damping would stop the body at its first energy peak (quasi-static).
    let local = "mechanics.body_damping=local";
    let keep = common::column(&run(&base, &[local], "free-keep"), "dx");
    let stop = common::column(&run(&base, &[local, "stages.2.apply.0.stop=true"], "free-stop"), "dx");
    let n = keep.len();
    let (pushed, kept) = (keep[n - 51], keep[n - 1]);
    let (pushed_s, stopped) = (stop[n - 51], stop[n - 1]);
    assert!(
        pushed > 0.0 && (pushed - pushed_s).abs() <= 1e-12 * pushed,
        "pushed {pushed:e} {pushed_s:e} kept {kept:e} stopped {stopped:e}"
    );
    assert!((kept - 2.0 * pushed).abs() < 1e-6 * pushed, "released, it keeps its velocity: {pushed:e} → {kept:e}");
    assert!((stopped - pushed_s).abs() < 1e-6 * pushed, "released and stopped: {pushed_s:e} → {stopped:e}");
}

#[test]
fn block_displacement_and_rotation_histories() {
    // A shear traction on the top of the upper rigid block tilts it about y on its joint.
    let t = text(true, false, 1e6, None)
        + "[[groups]]\nname = \"upper\"\nblocks_in_box = [-1, -1, 0.5, 2, 2, 2]\n\
           [[history]]\nname = \"bx\"\nquantity = \"block_displacement\"\ngroup = \"upper\"\ncomponent = \"x\"\n\
           [[history]]\nname = \"ry\"\nquantity = \"block_rotation\"\ngroup = \"upper\"\ncomponent = \"y\"\n";
    let (sc, src) = scenario::load_str("tilt.toml", &t, &[]).expect("loads");
    let mut sim = Simulation::new(sc, &src).expect("builds");
    let out = common::scratch("tilt");
    sim.run(&out, Progress::Off, 1).expect("runs");
    let (bx, ry) =
        (*common::column(&out, "bx").last().expect("rows"), *common::column(&out, "ry").last().expect("rows"));
    let b = sim.model.bodies.centroid.iter().position(|c| c.z > 0.5).expect("upper body");
    assert_eq!(ry, sim.state.bodies.rot[b].y, "the body's rotation vector");
    assert_eq!(bx, sim.state.bodies.x[b].x - sim.model.bodies.centroid[b].x);
    assert!(ry > 0.0 && bx > 0.0, "pushed along +x at the top: tilts about +y ({ry:e}), moves along +x ({bx:e})");
}
