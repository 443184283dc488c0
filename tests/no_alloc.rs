//! The step loop allocates nothing: a counting global allocator sees no allocation across many steps of a
//! model with deformable blocks, contacts and rigid blocks; and a whole run on two threads, recording a
//! history row every step, allocates the same with twice the steps.

#![allow(clippy::needless_range_loop)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static A: Counting = Counting;

/// One test function: the counter is global, and the test harness allocates when it reports a test
/// that finished, so no other test of this file may run meanwhile.
#[test]
fn nothing_allocates_per_step() {
    step_does_not_allocate();
    fluid_steps_do_not_allocate();
    run_loop_allocates_nothing_per_step_on_two_threads();
}

fn step_does_not_allocate() {
    for (name, sets) in [("cube_tension.toml", vec![]), ("cube_tension_rigid.toml", vec![])] {
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join(name);
        let sets: Vec<String> = sets;
        let (sc, src) = granite::scenario::load(&file, &sets).expect("loads");
        let mut sim = granite::run::Simulation::new(sc, &src).expect("builds");
        let (_, mut subs) = sim.decompose(1).expect("one subdomain");
        let sub = &mut subs[0];
        let mut t = granite::domain::Serial;
        // Hold the upper block moving so that the joint law runs through its branches.
        for k in 0..sub.gp.fix.len() {
            sub.gp.fix[k] = 0b100;
            let blk = sim.model.gp_block(k) as usize;
            let up = sim.model.blocks.poly[blk].centroid().z > 0.5;
            sub.gp.vfix[k].z = if up { 1e-8 } else { 0.0 };
        }
        for b in 0..sub.bodies.fix.len() {
            sub.bodies.fix[b] = 0b111;
            sub.bodies.vfix[b].z = if sim.model.bodies.centroid[b].z > 0.5 { 4e-8 } else { 0.0 };
        }
        granite::physics::step(sub, &mut t, true);
        let before = ALLOCS.load(Ordering::SeqCst);
        for k in 0..3000 {
            granite::physics::step(sub, &mut t, k % 7 == 0);
        }
        let after = ALLOCS.load(Ordering::SeqCst);
        assert_eq!(after - before, 0, "{name}: {} allocations in 3000 steps", after - before);
        assert!(sub.sc.state.iter().any(|s| s.past != 0), "{name}: the joint was loaded");
    }
}

/// The fluid: hydro steps (a mechanical step, an explicit flow interval carrying heat) and thermal steps
/// (an implicit flow step with the fluid heat, then the rock's conduction), on the FTES model with its strip wet, water
/// injected at one node and held at another.
fn fluid_steps_do_not_allocate() {
    let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join("ftes_50c.toml");
    // At 0.05 m throughout, where the 100 s thermal step below is stable (109 s).
    let coarse = ["model.zone_regions.0.zone_size=0.05".to_string()];
    let (sc, src) = granite::scenario::load(&file, &coarse).expect("loads");
    let mut sim = granite::run::Simulation::new(sc, &src).expect("builds");
    let (_, mut subs) = sim.decompose(1).expect("one subdomain");
    let sub = &mut subs[0];
    let mut t = granite::domain::Serial;
    let n = sub.flow.p.len();
    sub.flow.wet.fill(granite::physics::coupling::WET);
    sub.flow.q_src[0] = 1e-7;
    sub.flow.t_in[0] = 323.15;
    (sub.flow.pfix[n - 1], sub.flow.pfix_val[n - 1]) = (true, 0.0);
    sub.settings.dt_th = 100.0;
    let mut work = |sub: &mut granite::domain::Subdomain| {
        granite::physics::hydro_step(sub, &mut t, 1e-3, true).1.expect("interval");
        granite::physics::thermal_step(sub, &mut t, true).1.expect("implicit step");
    };
    work(sub);
    let before = ALLOCS.load(Ordering::SeqCst);
    for _ in 0..200 {
        work(sub);
    }
    let after = ALLOCS.load(Ordering::SeqCst);
    assert_eq!(after - before, 0, "{} allocations in 200 fluid steps", after - before);
    assert!(sub.flow.tf[0] > 293.15 + 1.0, "the hot water went in: {}", sub.flow.tf[0]);
}

/// Allocations of a whole run of `file` with `sets`, on `threads` subdomains, recording every step.
fn allocations_of_run(file: &str, sets: &[String], threads: usize) -> usize {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join(file);
    let (sc, src) = granite::scenario::load(&path, sets).expect("loads");
    let mut sim = granite::run::Simulation::new(sc, &src).expect("builds");
    let out = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("no-alloc-{}", std::process::id()));
    let before = ALLOCS.load(Ordering::SeqCst);
    sim.run(&out, granite::run::Progress::Off, threads).expect("runs");
    ALLOCS.load(Ordering::SeqCst) - before
}

fn run_loop_allocates_nothing_per_step_on_two_threads() {
    // The same run with twice the steps of every stage, recording every step on two subdomains: set-up,
    // thread start, stage starts and the end of the run allocate, the steps and their rows do not.
    for (file, stages) in [("cube_tension.toml", 4), ("blocks_shear.toml", 2)] {
        let sets = |n: u64| -> Vec<String> {
            (0..stages).flat_map(|s| [format!("stages.{s}.steps={n}"), format!("stages.{s}.record_every=1")]).collect()
        };
        let short = allocations_of_run(file, &sets(150), 2);
        let long = allocations_of_run(file, &sets(300), 2);
        // 150 more steps in each stage on two threads: one allocation per step or per row would add hundreds.
        // A few may come and go with thread timing (crossbeam registers a blocked receiver in a list that
        // grows when more threads wait at once than ever before), so a handful is allowed.
        let extra = long as i64 - short as i64;
        assert!(extra.abs() <= 8, "{file}: {extra} more allocations for 150 more steps per stage ({stages} stages)");
    }
}
