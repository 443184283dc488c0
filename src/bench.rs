//! The generated benchmark assembly of `granite bench` and `cargo bench`: a box cut by three orthogonal
//! joint sets into unit blocks, zoned at two refinement levels (1536 zones per block), bottom fixed and the
//! top pressed down slowly so that every contact carries load.

use crate::error::Result;
use crate::io::scenario;
use crate::run::Simulation;
use std::time::Instant;

/// Result of one benchmark run, printed as JSON.
#[derive(Clone, Debug, serde::Serialize)]
pub struct BenchResult {
    /// Blocks.
    pub blocks: usize,
    /// Zones.
    pub zones: usize,
    /// Gridpoints.
    pub gridpoints: usize,
    /// Sub-contacts.
    pub subcontacts: usize,
    /// Steps timed.
    pub steps: u64,
    /// Threads requested.
    pub threads: usize,
    /// Wall seconds of the timed steps.
    pub seconds: f64,
    /// zones × steps / seconds.
    pub zone_steps_per_s: f64,
    /// Seconds per stage of the step over the timed steps.
    pub stage_seconds: crate::physics::StageTimes,
}

/// Blocks along x, y, z for at least `zones` zones at 1536 zones per unit block.
pub fn dims_for(zones: usize) -> [usize; 3] {
    let blocks = zones.div_ceil(1536).max(1);
    let mut d = [1usize; 3];
    let mut axis = 0;
    while d[0] * d[1] * d[2] < blocks {
        d[axis] += 1;
        axis = (axis + 1) % 3;
    }
    d
}

/// The scenario text of the benchmark assembly.
pub fn scenario_text(zones: usize, steps: u64) -> String {
    let [nx, ny, nz] = dims_for(zones);
    format!(
        r#"name = "bench"
[model]
domain = {{ box = {{ lo = [0, 0, 0], hi = [{nx}, {ny}, {nz}] }} }}
zone_size = 0.26
joint_sets = [
  {{ joint = "j", origin = [0, 0, 0], normal = [1, 0, 0], spacing = 1.0 }},
  {{ joint = "j", origin = [0, 0, 0], normal = [0, 1, 0], spacing = 1.0 }},
  {{ joint = "j", origin = [0, 0, 0], normal = [0, 0, 1], spacing = 1.0 }},
]
[rock]
density = 2700
young = 50e9
poisson = 0.25
[[joints]]
name = "j"
law = "cohesive"
tension = 10e6
cohesion = 20e6
friction = 50
lambda_u = 3
[[groups]]
name = "bottom"
box = [-1, -1, -0.001, {bx}, {by}, 0.001]
[[groups]]
name = "top"
box = [-1, -1, {ztop0}, {bx}, {by}, {ztop1}]
[[stages]]
name = "press"
steps = {steps}
record_every = {steps}
apply = [
  {{ group = "bottom", kind = "fixed" }},
  {{ group = "top", kind = "velocity", z = -1e-3 }},
]
"#,
        bx = nx + 1,
        by = ny + 1,
        ztop0 = nz as f64 - 0.001,
        ztop1 = nz as f64 + 0.001,
    )
}

/// Builds the assembly and times `steps` steps (after 5 warm-up steps).
pub fn run(zones: usize, steps: u64, threads: usize) -> Result<BenchResult> {
    let text = scenario_text(zones, steps);
    let (sc, src) = scenario::load_str("bench", &text, &[])?;
    let mut sim = Simulation::new(sc, &src)?;
    let c = sim.counts();
    let mut t = crate::domain::Serial;
    for _ in 0..5 {
        crate::physics::step(&mut sim.sub, &mut t, false);
    }
    sim.sub.timers = Default::default();
    let start = Instant::now();
    for _ in 0..steps {
        crate::physics::step(&mut sim.sub, &mut t, false);
    }
    let seconds = start.elapsed().as_secs_f64();
    Ok(BenchResult {
        blocks: c.blocks,
        zones: c.zones,
        gridpoints: c.gridpoints,
        subcontacts: c.subcontacts,
        steps,
        threads,
        seconds,
        zone_steps_per_s: c.zones as f64 * steps as f64 / seconds,
        stage_seconds: sim.sub.timers,
    })
}
