//! One model split into subdomains on threads gives the same bits as one subdomain: equal `state_hash`
//! and byte-identical `history.csv` on a jointed model whose cuts cross blocks and contacts, compressed
//! and sheared until joints fail. Failures and bad thread counts end cleanly.

mod common;
use granite::run::{Progress, Simulation};
use granite::scenario;
use std::process::Command;

#[test]
fn jointed_box_is_bitwise_equal_on_1_2_3_4_7_subdomains() {
    let file = common::scenario_path("blocks_shear.toml");
    let mut first: Option<(String, Vec<u8>)> = None;
    for t in [1usize, 2, 3, 4, 7] {
        let out = common::scratch(&format!("blocks-{t}"));
        let (_, s) = common::run_threads(&file, &[], &out, t);
        assert_eq!(s.subdomains.count, t);
        assert!(s.counts.blocks >= 50 && s.counts.contacts > 100);
        assert!(
            s.failure_past["slip"] > 0 && s.failure_past["tension_open"] > 0,
            "joints failed: {:?}",
            s.failure_past
        );
        if t > 1 {
            assert!(s.subdomains.ghost_gridpoints.iter().all(|&g| g > 0), "cuts cross the model");
            assert!(s.subdomains.ghost_subcontacts.iter().any(|&g| g > 0), "cuts cross contacts");
            assert!(s.subdomains.imbalance < 1.3, "imbalance {}", s.subdomains.imbalance);
        }
        let hist = std::fs::read(out.join("history.csv")).expect("history");
        match &first {
            None => first = Some((s.state_hash.clone(), hist)),
            Some((h, bytes)) => {
                assert_eq!(&s.state_hash, h, "{t} subdomains");
                assert!(bytes == &hist, "history.csv differs on {t} subdomains");
            }
        }
    }
}

#[test]
fn rigid_blocks_split_and_clamp() {
    let file = common::scenario_path("cube_tension_rigid.toml");
    let (a, b) = (common::scratch("rigid-1"), common::scratch("rigid-7"));
    let (_, s1) = common::run_threads(&file, &[], &a, 1);
    let (_, s7) = common::run_threads(&file, &[], &b, 7);
    // Two rigid blocks hold at most two subdomains: 7 is clamped, and reported as such.
    assert_eq!(s7.subdomains.count, 2);
    assert_eq!(s7.subdomains.requested, 7);
    assert_eq!(s1.state_hash, s7.state_hash);
    assert_eq!(std::fs::read(a.join("history.csv")).ok(), std::fs::read(b.join("history.csv")).ok());
}

#[test]
fn a_panicking_subdomain_ends_the_run_without_deadlock() {
    let file = common::scenario_path("blocks_shear.toml");
    let (sc, src) = scenario::load(&file, &[]).expect("loads");
    let mut sim = Simulation::new(sc, &src).expect("builds");
    sim.inject_panic = Some((1, 50));
    let out = common::scratch("panic");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let r = sim.run(&out, Progress::Off, 3);
        let _ = tx.send(r.map(|_| ()).map_err(|e| e.to_string()));
    });
    let r = rx.recv_timeout(std::time::Duration::from_secs(120)).expect("the run ended (no deadlock)");
    let msg = r.expect_err("the run fails");
    assert!(msg.contains("subdomain 1 panicked") && msg.contains("injected failure at step 50"), "{msg}");
}

#[test]
fn zero_threads_is_refused() {
    let file = common::scenario_path("cube_tension.toml");
    let out = common::scratch("zero");
    let o = Command::new(env!("CARGO_BIN_EXE_granite"))
        .arg("run")
        .arg(&file)
        .arg("--out")
        .arg(&out)
        .args(["--threads", "0"])
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--threads"));
    let o = Command::new(env!("CARGO_BIN_EXE_granite"))
        .args(["bench", "--zones", "2000", "--steps", "2", "--threads", "0"])
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn halo_plan_of_a_real_model_is_consistent() {
    let file = common::scenario_path("blocks_shear.toml");
    let (sc, src) = scenario::load(&file, &[]).expect("loads");
    let sim = Simulation::new(sc, &src).expect("builds");
    let dec = granite::domain::plan::decompose(&sim.model, 4).expect("decomposes");
    let ng = sim.model.gridpoints.len();
    let mut owners = vec![0u32; ng];
    for l in &dec.lists {
        for &g in &l.owned_gp {
            owners[g as usize] += 1;
        }
    }
    assert!(owners.iter().all(|&c| c == 1), "every gridpoint owned once");
    let nz = sim.model.zones.len();
    let owned_z: usize = dec.lists.iter().map(|l| l.owned_zones.len()).sum();
    assert_eq!(owned_z, nz);
    // Every zone acting on an owned gridpoint is held by that subdomain.
    for (p, l) in dec.lists.iter().enumerate() {
        let mine: std::collections::HashSet<u32> = l.owned_gp.iter().copied().collect();
        let held: std::collections::HashSet<u32> = l.owned_zones.iter().chain(&l.ghost_zones).copied().collect();
        sim.model.each_zone(|z, n, _| {
            if n.iter().any(|g| mine.contains(g)) {
                assert!(held.contains(&(z as u32)), "subdomain {p} misses zone {z}");
            }
        });
        assert_eq!(dec.halo(granite::domain::Entity::Gridpoint).expect("gridpoint halo").parts[p].ghosts, l.ghost_gp);
    }
}

#[test]
fn mixed_discretisation_is_bitwise_equal_on_1_and_3_subdomains() {
    let file = common::scenario_path("blocks_shear.toml");
    let (a, b) = (common::scratch("mixed-1"), common::scratch("mixed-3"));
    let (_, s1) = common::run_threads(&file, &["mechanics.mixed=true"], &a, 1);
    let (_, s3) = common::run_threads(&file, &["mechanics.mixed=true"], &b, 3);
    let (_, plain) = common::run_threads(&file, &[], &common::scratch("mixed-off"), 1);
    assert_eq!(s1.state_hash, s3.state_hash);
    assert_ne!(s1.state_hash, plain.state_hash, "the option changes the mechanics");
    assert_eq!(std::fs::read(a.join("history.csv")).ok(), std::fs::read(b.join("history.csv")).ok());
}

/// `granite bench --single-block` steps one jointless cube of n³ cells (6 zones each, the smallest n
/// for the zones asked) and says so, with the zone kernel the processor takes; it splits into subdomains
/// like the jointed assembly.
#[test]
fn the_single_block_bench_is_one_cube_of_zones_only() {
    let bench = |threads: &str| -> serde_json::Value {
        let o = Command::new(env!("CARGO_BIN_EXE_granite"))
            .args(["bench", "--single-block", "--zones", "1300", "--steps", "3", "--threads", threads])
            .output()
            .expect("runs");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice(&o.stdout).expect("one JSON object")
    };
    let r = bench("1");
    assert_eq!(r["assembly"], "single_block");
    // 6·6³ = 1296 < 1300 ≤ 6·7³ = 2058 zones; (7 + 1)³ gridpoints; no contact.
    assert_eq!(
        (r["zones"].as_u64(), r["gridpoints"].as_u64(), r["subcontacts"].as_u64()),
        (Some(2058), Some(512), Some(0))
    );
    assert_eq!(bench("2")["threads"], 2);
}

/// `granite run` releases the model's zone arrays once the subdomains hold their zones
/// (`RunOptions::release_zones`): the in-situ stress each zone starts from (its centroid, now from the
/// subdomain) and a `zone_stress` box (the same) must give the bits of a run that keeps them, on one
/// subdomain and on three; the count stays, and a second split of the released model is refused.
#[test]
fn releasing_the_models_zones_changes_no_bit() {
    let text = r#"name = "released"
[model]
domain = { box = { lo = [0, 0, -520], hi = [10, 10, -500] } }
zone_size = 2.5
gravity = [0, 0, -9.81]
in_situ = { surface = 0, k0 = [0.8, 0.6] }
cuts = [{ joint = "weak", point = [0, 0, -510], normal = [0, 0, 1] }]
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
[[groups]]
name = "bottom"
plane = { point = [0, 0, -520], normal = [0, 0, 1] }
[[history]]
name = "szz"
quantity = "zone_stress"
box = [0, 0, -515, 10, 10, -505]
component = "zz"
[[stages]]
name = "settle"
steps = 200
record_every = 10
apply = [{ group = "bottom", kind = "fixed" }]
"#;
    // Each subdomain's first stress is the model's field at the model's centroid of the zone, bit for bit.
    let (sc, src) = scenario::load_str("released.toml", text, &[]).expect("loads");
    let mut sim = Simulation::new(sc, &src).expect("builds");
    let (_, subs) = sim.decompose(3).expect("splits");
    for sub in &subs {
        let mut corners = vec![[granite::model::geometry::Vec3::zeros(); 4]; sub.zones.global.len()];
        sim.model.zones_of(&sub.zones.global, |l, _, x| corners[l] = x);
        for (l, st) in sub.zones.stress.iter().enumerate() {
            let want = sim.model.in_situ.at(&granite::model::centroid(corners[l]));
            assert!(st.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()), "zone {l}: {st:?} {want:?}");
            assert!(want[2] < -1e6, "a stress with depth");
        }
    }
    let mut first: Option<(String, Vec<u8>)> = None;
    for (threads, release) in [(1, false), (1, true), (3, true), (3, false)] {
        let (sc, src) = scenario::load_str("released.toml", text, &[]).expect("loads");
        let mut sim = Simulation::new(sc, &src).expect("builds");
        let zones = sim.model.zones.len();
        let out = common::scratch(&format!("released-{threads}-{release}"));
        let opts = granite::run::RunOptions { release_zones: release, ..granite::run::RunOptions::threads(threads) };
        let s = sim.run_with(&out, &opts).expect("runs");
        assert_eq!(sim.model.zones.is_released(), release);
        assert_eq!((sim.model.zones.len(), s.counts.zones, sim.state.zones.stress.len()), (zones, zones, zones));
        // Each subdomain carries its process's setup times: built, partitioned, assembled, its state set;
        // nothing read (no restart).
        for t in &s.subdomains.stage_seconds {
            assert!(t.setup_build > 0.0 && t.setup_assemble > 0.0 && t.setup_state > 0.0, "{t:?}");
            assert!(t.setup_partition > 0.0 && t.setup_read == 0.0, "{t:?}");
        }
        let hist = std::fs::read(out.join("history.csv")).expect("history");
        let szz = common::column(&out, "szz");
        assert!(szz[0] < -1e6, "the box holds stressed zones: {}", szz[0]);
        match &first {
            None => first = Some((s.state_hash.clone(), hist)),
            Some((h, bytes)) => {
                assert_eq!(&s.state_hash, h, "{threads} subdomains, release {release}");
                assert!(bytes == &hist, "history.csv differs: {threads} subdomains, release {release}");
            }
        }
        if release {
            let again = sim.run_with(&common::scratch("released-again"), &opts).map(|_| ()).map_err(|e| e.to_string());
            assert!(again.as_ref().is_err_and(|e| e.contains("zones released")), "{again:?}");
        }
    }
}

/// `mechanics.ghost_zones = "receive"` (`domain::forces`): no subdomain computes a zone it does not own;
/// each owner sends the corner forces at other subdomains' gridpoints, every step. The bits must be
/// one subdomain's — `state_hash` and `history.csv` — on 2 and 3 subdomains, in small and large strain,
/// with the round reported (its forces sent, its time) and no ghost zone computed.
#[test]
fn received_ghost_forces_give_the_bits_of_one_subdomain() {
    let file = common::scenario_path("blocks_shear.toml");
    for large in ["mechanics.large_strain=false", "mechanics.large_strain=true"] {
        let one = common::scratch(&format!("receive-1-{large}"));
        let (_, s1) = common::run_threads(&file, &[large, "mechanics.ghost_zones=receive"], &one, 1);
        assert_eq!(s1.subdomains.ghost_forces, "compute", "one subdomain has no ghost zone");
        let h1 = std::fs::read(one.join("history.csv")).expect("history");
        for t in [2usize, 3] {
            let out = common::scratch(&format!("receive-{t}-{large}"));
            let (_, s) = common::run_threads(&file, &[large, "mechanics.ghost_zones=receive"], &out, t);
            let d = &s.subdomains;
            assert_eq!((d.count, d.ghost_forces), (t, "receive"));
            assert!(d.ghost_zones.iter().all(|&z| z > 0), "ghost zones there are: {:?}", d.ghost_zones);
            assert!(d.forces_sent.len() == t && d.forces_sent.iter().all(|&f| f > 0), "{:?}", d.forces_sent);
            for st in &d.stage_seconds {
                assert!(st.force_round > 0.0 && st.ghost_zones == 0.0, "{st:?}");
            }
            assert_eq!(s.state_hash, s1.state_hash, "{t} subdomains, {large}");
            let h = std::fs::read(out.join("history.csv")).expect("history");
            assert!(h == h1, "history.csv differs on {t} subdomains, {large}");
        }
    }
}

/// Under `auto` (the default) the subdomains receive their ghost zones' forces exactly when the ghost
/// zones are at least 15 % of the owned ones over the model and no process runs more subdomains than
/// it has cores, and compute them otherwise: the jointed box on 2 subdomains has 8.6 % ghost zones, the
/// cube of 0.3 m zones 25 %, the box on 7 subdomains 20 %. `receive` with the mixed discretisation is
/// refused.
#[test]
fn auto_receives_ghost_forces_from_fifteen_percent_ghost_zones() {
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let mut seen = Vec::new();
    for (file, sets, t) in [
        ("blocks_shear.toml", vec![], 2usize),
        ("cube_tension.toml", vec!["model.zone_size=0.3"], 2),
        ("blocks_shear.toml", vec![], 7),
    ] {
        let out = common::scratch(&format!("auto-{file}-{t}"));
        let (_, s) = common::run_threads(&common::scenario_path(file), &sets, &out, t);
        let d = &s.subdomains;
        let share = d.ghost_zones.iter().sum::<usize>() as f64 / d.owned_zones.iter().sum::<usize>() as f64;
        let want = if share >= 0.15 && t <= cores { "receive" } else { "compute" };
        assert_eq!(
            d.ghost_forces, want,
            "{file} on {t} subdomains, ghost zones {share:.3} of the owned, {cores} cores"
        );
        assert_eq!(d.forces_sent.is_empty(), want == "compute");
        seen.push((share >= 0.15, d.ghost_forces));
    }
    assert!(seen.iter().any(|s| !s.0) && seen.iter().any(|s| s.0), "both sides of the line: {seen:?}");
    if cores >= 2 {
        assert!(seen.contains(&(true, "receive")), "receiving where the cores allow: {seen:?}");
    }
    let file = common::scenario_path("blocks_shear.toml");
    let sets = vec!["mechanics.mixed=true".to_string(), "mechanics.ghost_zones=receive".to_string()];
    let err = scenario::load(&file, &sets).map(|_| ()).expect_err("refused");
    let err = err.to_string();
    assert!(err.contains("mechanics.ghost_zones") && err.contains("mixed"), "{err}");
}
