//! The step loop allocates nothing: a counting global allocator sees no allocation across many steps of a
//! model with deformable blocks, contacts and rigid blocks.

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

#[test]
fn step_does_not_allocate() {
    for (name, sets) in [("cube_tension.toml", vec![]), ("cube_tension_rigid.toml", vec![])] {
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join(name);
        let sets: Vec<String> = sets;
        let (sc, src) = granite::io::scenario::load(&file, &sets).expect("loads");
        let sim = granite::run::Simulation::new(sc, &src).expect("builds");
        let (_, mut subs) = sim.decompose(1).expect("one subdomain");
        let sub = &mut subs[0];
        let mut t = granite::domain::Serial;
        // Hold the upper block moving so that the joint law runs through its branches.
        for k in 0..sub.gp.fix.len() {
            sub.gp.fix[k] = 0b100;
            let blk = sim.model.gridpoints.block[k] as usize;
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
