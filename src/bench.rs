//! The generated benchmark assemblies of `granite bench` and `cargo bench`: a box cut by three orthogonal
//! joint sets into unit blocks, zoned structurally, 5 × 5 × 5 cells of 6 tetrahedra (750 zones per block),
//! bottom fixed and the top pressed down slowly so that every contact carries load; or
//! (`--single-block`) one jointless cube of n³ cells, the zone work alone, comparable with the serial C
//! kernel `../shared/bench/tet4.c` (which zones its cells into 12 tetrahedra about a centre node).

use crate::error::Result;
use crate::run::{Progress, Simulation};
use crate::scenario;
use std::time::Instant;

/// Which assembly a benchmark steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Assembly {
    /// Unit blocks cut by three joint sets (zones, contacts and sub-contacts).
    Blocks,
    /// One deformable cube without joints (zones only).
    SingleBlock,
}

/// Result of one benchmark run, printed as JSON.
#[derive(Clone, Debug, serde::Serialize)]
pub struct BenchResult {
    /// The assembly stepped.
    pub assembly: Assembly,
    /// Whether the zones took the large-strain loop (`--large-strain`, `mechanics.large_strain`).
    pub large_strain: bool,
    /// The small-strain zone kernel this processor takes: `avx` (four zones a lane,
    /// `physics::lanes`) or `portable` (also under `GRANITE_ZONE_KERNEL=portable`).
    pub zone_kernel: &'static str,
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
    /// Seconds per stage of the step over the timed steps (subdomain 0).
    pub stage_seconds: crate::domain::timers::StageTimes,
    /// Load imbalance (max/mean work).
    pub imbalance: f64,
    /// Ghost over owned gridpoints.
    pub halo_fraction: f64,
    /// MPI ranks (1 without MPI); `threads` counts the subdomains of all ranks.
    pub ranks: usize,
    /// Bytes of halo one subdomain sends per mechanical step (positions and velocities of the
    /// gridpoints its neighbours hold as ghosts, 48 B each), largest over subdomains; a rank of
    /// one thread sends exactly this, besides an all-reduce of 4.7 kB every 10 steps.
    pub halo_bytes_per_step: usize,
    /// How the ghost zones' forces arrived (`mechanics.ghost_zones` as run: `compute` or `receive`).
    pub ghost_forces: &'static str,
    /// Bytes of corner forces one subdomain sends per mechanical step in the force round (24 B each),
    /// largest over subdomains; 0 when the ghost zones are computed.
    pub force_bytes_per_step: usize,
}

/// The small-strain zone kernel this processor takes (see [`BenchResult::zone_kernel`]).
pub fn zone_kernel() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    return crate::physics::lanes::kernel_name();
    #[cfg(not(target_arch = "x86_64"))]
    "portable"
}

/// Blocks along x, y, z for at least `zones` zones at 750 zones per unit block.
pub fn dims_for(zones: usize) -> [usize; 3] {
    let blocks = zones.div_ceil(750).max(1);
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
    let joints = r#"joint_sets = [
  { joint = "j", origin = [0, 0, 0], normal = [1, 0, 0], spacing = 1.0 },
  { joint = "j", origin = [0, 0, 0], normal = [0, 1, 0], spacing = 1.0 },
  { joint = "j", origin = [0, 0, 0], normal = [0, 0, 1], spacing = 1.0 },
]
"#;
    let law = r#"[[joints]]
name = "j"
law = "cohesive"
tension = 10e6
cohesion = 20e6
friction = 50
lambda_u = 3
"#;
    pressed_box("bench", [nx, ny, nz], 0.2, joints, law, steps)
}

/// The scenario text of one jointless cube of `n³` structured cells (6 tetrahedra each), `n` the
/// smallest for at least `zones` zones, bottom fixed and the top pressed down slowly.
pub fn single_block_text(zones: usize, steps: u64) -> String {
    let mut n = 1usize;
    while 6 * n * n * n < zones {
        n += 1;
    }
    pressed_box("bench-single-block", [n, n, n], 1.0, "", "", steps)
}

/// A box `[0, dims]` zoned at `zone_size`, with the `[model]` lines `model_extra` (joint sets) and
/// the `[[joints]]` tables `joints`, its bottom fixed and its top pressed down at 1 mm/s for `steps`
/// steps (one history row at the end): both benchmark assemblies.
fn pressed_box(name: &str, dims: [usize; 3], zone_size: f64, model_extra: &str, joints: &str, steps: u64) -> String {
    let [nx, ny, nz] = dims;
    format!(
        r#"name = "{name}"
[model]
domain = {{ box = {{ lo = [0, 0, 0], hi = [{nx}, {ny}, {nz}] }} }}
zone_size = {zone_size:?}
{model_extra}[rock]
density = 2700
young = 50e9
poisson = 0.25
{joints}[[groups]]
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

/// Builds the assembly and runs its one stage of `steps` steps on `threads` subdomains (one thread each)
/// through [`Simulation::run`], the same path as `granite run`; the outputs go to a scratch directory.
pub fn run(zones: usize, steps: u64, threads: usize) -> Result<BenchResult> {
    run_ranked(zones, steps, threads, None, false, Assembly::Blocks, &[])?
        .ok_or_else(|| crate::Error::Runtime("no result".into()))
}

/// [`run`] on the ranks of an MPI job (`threads` per rank): the result on rank 0, `None` on the others.
/// With `second_round`, every step also pays for a second exchange round
/// ([`crate::domain::timers::StageTimes::second_round`]); `sets` are overrides of the assembly's
/// scenario, as `granite run --set` takes them (`mechanics.large_strain=true`: the large-strain loop;
/// `mechanics.ghost_zones=receive`: the force round).
pub fn run_ranked(
    zones: usize,
    steps: u64,
    threads: usize,
    ranks: Option<std::sync::Arc<dyn crate::domain::Ranks>>,
    second_round: bool,
    assembly: Assembly,
    sets: &[String],
) -> Result<Option<BenchResult>> {
    let text = match assembly {
        Assembly::Blocks => scenario_text(zones, steps),
        Assembly::SingleBlock => single_block_text(zones, steps),
    };
    let (sc, src) = scenario::load_str("bench", &text, sets)?;
    let large_strain = sc.mechanics.large_strain;
    let mut sim = Simulation::new(sc, &src)?;
    let c = sim.counts();
    let out = std::env::temp_dir().join(format!("granite-bench-{}", std::process::id()));
    let n_ranks = ranks.as_ref().map(|r| r.size()).unwrap_or(1);
    let opts = crate::run::RunOptions {
        progress: Progress::Off,
        checkpoints: crate::run::CheckpointPolicy::none(),
        ranks,
        second_round,
        ..crate::run::RunOptions::threads(threads)
    };
    let summary = sim.run_ranked(&out, &opts);
    let _ = std::fs::remove_dir_all(&out);
    let Some(summary) = summary? else { return Ok(None) };
    let seconds = summary.stepping_seconds;
    Ok(Some(BenchResult {
        assembly,
        large_strain,
        zone_kernel: zone_kernel(),
        blocks: c.blocks,
        zones: c.zones,
        gridpoints: c.gridpoints,
        subcontacts: c.subcontacts,
        steps,
        threads: summary.subdomains.count,
        seconds,
        zone_steps_per_s: c.zones as f64 * steps as f64 / seconds,
        stage_seconds: summary.stage_seconds,
        imbalance: summary.subdomains.imbalance,
        halo_fraction: summary.subdomains.halo_fraction,
        ranks: n_ranks,
        halo_bytes_per_step: summary.subdomains.halo_sent.iter().max().copied().unwrap_or(0) * 48,
        ghost_forces: summary.subdomains.ghost_forces,
        force_bytes_per_step: summary.subdomains.forces_sent.iter().max().copied().unwrap_or(0) * 24,
    }))
}

/// Halo fraction of the bench assembly of at least `zones` zones split into each of `parts`, without
/// stepping: the projection of halo traffic to many nodes.
pub fn halo_projection(zones: usize, parts: &[usize]) -> Result<Vec<serde_json::Value>> {
    let text = scenario_text(zones, 1);
    let (sc, src) = scenario::load_str("bench", &text, &[])?;
    let sim = Simulation::new(sc, &src)?;
    let c = sim.counts();
    let mut out = Vec::new();
    for &p in parts {
        let start = Instant::now();
        let dec = crate::domain::plan::decompose(&sim.model, p)?;
        let owned_zones: usize = dec.lists.iter().map(|l| l.owned_zones.len()).sum();
        let ghost_zones: usize = dec.lists.iter().map(|l| l.ghost_zones.len()).sum();
        // What a reverse exchange of partial forces would send instead of computing the ghost zones:
        // one force (3 numbers) per corner of a ghost zone at an owned gridpoint, each sent by the zone's
        // owner in an order both sides know (so the owner still sums every contribution in global-id
        // order, bitwise, with no exact accumulator).
        let corners: usize = dec
            .lists
            .iter()
            .map(|l| {
                let mut n = 0;
                sim.model.zones_of(&l.ghost_zones, |_, c, _| {
                    n += c.iter().filter(|g| l.owned_gp.binary_search(g).is_ok()).count();
                });
                n
            })
            .sum();
        let ghost_gp: usize = dec.lists.iter().map(|l| l.ghost_gp.len()).sum();
        let n = dec.len().max(1) as f64;
        out.push(serde_json::json!({
            "zones": c.zones,
            "gridpoints": c.gridpoints,
            "subdomains": dec.len(),
            "halo_fraction_gridpoints": dec.halo(crate::domain::Entity::Gridpoint).map(|h| h.halo_fraction()).unwrap_or(0.0),
            "ghost_zone_fraction": ghost_zones as f64 / owned_zones.max(1) as f64,
            "forward_bytes_per_step": ghost_gp as f64 * 48.0 / n,
            "reverse_force_bytes_per_step": corners as f64 * 24.0 / n,
            "imbalance": dec.imbalance(),
            "partition_seconds": start.elapsed().as_secs_f64(),
        }));
    }
    Ok(out)
}

/// Checkpoint write and read of the bench assembly of at least `zones` zones, against the cost of a step
/// (one thread): MB/s, bytes per zone and how many steps one checkpoint write costs.
pub fn checkpoint_bench(zones: usize) -> Result<serde_json::Value> {
    use crate::io::checkpoint::{self, Checkpoint};
    let text = scenario_text(zones, 20);
    let (sc, src) = scenario::load_str("bench", &text, &[])?;
    let sim = Simulation::new(sc, &src)?;
    let c = sim.counts();
    let ck = Checkpoint {
        granite_version: env!("CARGO_PKG_VERSION").into(),
        scenario_name: sim.scenario.name.clone(),
        scenario_text: sim.scenario_text.clone(),
        model_fingerprint: checkpoint::fingerprint(&sim.model),
        stage: 0,
        stage_step: 0,
        cycle: 0,
        ratio: 0.0,
        stages_done: vec![],
        history: None,
        state: {
            let mut st = sim.state.clone();
            st.materialise(&sim.model);
            st
        },
    };
    let dir = std::env::temp_dir().join(format!("granite-ckbench-{}", std::process::id()));
    let t0 = Instant::now();
    let path = checkpoint::write(&dir, &ck, 1)?;
    let write_s = t0.elapsed().as_secs_f64();
    let bytes = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    let t1 = Instant::now();
    let back = checkpoint::read(&path)?;
    let read_s = t1.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&dir);
    if back.state != ck.state {
        return Err(crate::Error::Runtime("checkpoint did not read back equal".into()));
    }
    let steps = run(zones, 20, 1)?;
    let step_s = steps.seconds / steps.steps as f64;
    let mb = bytes as f64 / 1e6;
    Ok(serde_json::json!({
        "zones": c.zones,
        "gridpoints": c.gridpoints,
        "subcontacts": c.subcontacts,
        "bytes": bytes,
        "bytes_per_zone": bytes as f64 / c.zones as f64,
        "write_seconds": write_s,
        "read_seconds": read_s,
        "write_mb_per_s": mb / write_s,
        "read_mb_per_s": mb / read_s,
        "step_seconds_one_thread": step_s,
        "write_cost_in_steps": write_s / step_s,
    }))
}

/// Thermal throughput on the bench assembly of at least `zones` zones (one thread): the top held 60 K
/// hotter than the rest, the same simulated time run twice — `steps` explicit steps at the stable step,
/// implicit steps at `thermal.step_factor` (default 10) times it and RKL2 steps at 20 times it (the FTES
/// files' choice) — each as simulated seconds
/// per wall second, with the largest gap between their mean and extreme temperatures and the explicit
/// run's at the end.
pub fn thermal_bench(zones: usize, steps: u64) -> Result<serde_json::Value> {
    let mut text = scenario_text(zones, steps);
    text = text.replace("[rock]\n", "[rock]\nconductivity = 2.5\nheat_capacity = 1000\nexpansion = 8e-6\n");
    text = text.replace(
        "[[stages]]\nname = \"press\"",
        &format!(
            "[[stages]]\nname = \"heat\"\nkind = \"thermal\"\nrelax = false\nsteps = {steps}\nrecord_every = {steps}\napply = [{{ group = \"top\", kind = \"temperature\", value = 353.15 }}]\n\n[[stages]]\nname = \"press\""
        ),
    );
    text = text.replacen(
        &format!("steps = {steps}\nrecord_every = {steps}\napply = [\n"),
        "steps = 1\nrecord_every = 1\napply = [\n",
        1,
    );
    let factor = crate::scenario::ThermalSpec::default().step_factor;
    let implicit_steps = ((steps as f64 / factor).round() as u64).max(1);
    let run = |scheme: &str, n: u64, factor: f64| -> Result<serde_json::Value> {
        let text = text.replace(
            &format!("kind = \"thermal\"\nrelax = false\nsteps = {steps}"),
            &format!("kind = \"thermal\"\nrelax = false\nsteps = {n}"),
        );
        let sets = [format!("thermal.scheme={scheme}"), format!("thermal.step_factor={factor}")];
        let (sc, src) = scenario::load_str("thermal-bench", &text, &sets)?;
        let mut sim = Simulation::new(sc, &src)?;
        let c = sim.counts();
        let out = std::env::temp_dir().join(format!("granite-thbench-{}-{scheme}", std::process::id()));
        let t0 = Instant::now();
        let summary = sim.run(&out, Progress::Off, 1);
        let wall = t0.elapsed().as_secs_f64();
        let _ = std::fs::remove_dir_all(&out);
        let summary = summary?;
        let heat = summary.phase_profile.iter().find(|p| p.stage == "heat");
        Ok(serde_json::json!({
            "zones": c.zones,
            "gridpoints": c.gridpoints,
            "thermal_steps": n,
            "thermal_timestep": sim.state.thermal_time / n as f64,
            "seconds": wall,
            "simulated_seconds_per_wall_second": sim.state.thermal_time / wall,
            "iterations": heat.map(|p| p.thermal_iterations),
            "temperature": summary.temperature,
        }))
    };
    let explicit = run("explicit", steps, factor)?;
    let implicit = run("implicit", implicit_steps, factor)?;
    // RKL2 at the FTES files' 20 stable steps a super-step.
    let rkl2_factor = 20.0;
    let rkl2 = run("rkl2", ((steps as f64 / rkl2_factor).round() as u64).max(1), rkl2_factor)?;
    let gap_to = |other: &serde_json::Value| {
        ["min", "max", "mean"]
            .iter()
            .map(|k| {
                let t = |r: &serde_json::Value| r["temperature"][k].as_f64().unwrap_or(f64::NAN);
                (t(&explicit) - t(other)).abs()
            })
            .fold(0.0f64, f64::max)
    };
    let gap = gap_to(&implicit);
    let speed = |r: &serde_json::Value| r["simulated_seconds_per_wall_second"].as_f64().unwrap_or(f64::NAN);
    Ok(serde_json::json!({
        "zones": explicit["zones"],
        "gridpoints": explicit["gridpoints"],
        "explicit": explicit,
        "implicit": implicit,
        "implicit_speedup": speed(&implicit) / speed(&explicit),
        "temperature_gap_kelvin": gap,
        "rkl2_step_factor": rkl2_factor,
        "rkl2_stages": crate::physics::rkl_heat::stages(rkl2_factor),
        "rkl2_speedup": speed(&rkl2) / speed(&explicit),
        "rkl2_temperature_gap_kelvin": gap_to(&rkl2),
        "rkl2": rkl2,
    }))
}

/// Peak and current resident memory of this process (bytes), from `/proc/self/status` (0 elsewhere).
pub fn resident() -> (u64, u64) {
    let text = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let field = |name: &str| {
        text.lines()
            .find(|l| l.starts_with(name))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse::<u64>().ok())
            .map(|kb| kb * 1024)
            .unwrap_or(0)
    };
    (field("VmHWM:"), field("VmRSS:"))
}

/// `granite bench --memory`: builds the assembly, splits it into `threads` subdomains and reports the
/// bytes per zone of every column summed over the subdomains (`kind/column`), their total, and the peak
/// resident memory after building the model and after splitting (per zone). With `file` (a loaded
/// scenario) that model instead of the benchmark's blocks of `zones`.
pub fn memory_bench(
    zones: usize,
    threads: usize,
    file: Option<(scenario::Scenario, scenario::ScenarioSource)>,
) -> Result<serde_json::Value> {
    let (sc, src) = match file {
        Some(loaded) => loaded,
        None => scenario::load_str("bench", &scenario_text(zones, 1), &[])?,
    };
    let mut sim = Simulation::new(sc, &src)?;
    let nz = sim.counts().zones as f64;
    let (built, _) = resident();
    let (_, subs) = sim.decompose(threads)?;
    let (split, now) = resident();
    let mut by: std::collections::BTreeMap<String, f64> = Default::default();
    for s in &subs {
        for (kind, col, b) in s.bytes_by_column() {
            *by.entry(format!("{kind}/{col}")).or_default() += b as f64 / nz;
        }
    }
    let total: f64 = by.values().sum();
    by.retain(|_, v| *v > 0.0);
    Ok(serde_json::json!({
        "zones": nz,
        "subdomains": subs.len(),
        "subdomain_bytes_per_zone": total,
        "by_column_bytes_per_zone": by,
        "peak_rss_after_build_bytes_per_zone": built as f64 / nz,
        "peak_rss_after_split_bytes_per_zone": split as f64 / nz,
        "rss_after_split_bytes_per_zone": now as f64 / nz,
    }))
}
