//! The MPI transport's contract (feature `mpi`; `.ci/run` runs `cargo test --features mpi --test mpi`):
//! `mpirun -np 2` and `-np 3` give the `state_hash` and the `history.csv` bytes of `--threads 1` on the
//! jointed box, the coarse hollow cylinder and the coarse PKN; ranks and threads mix (2 ranks × 2
//! threads); checkpoints cross between ranks and threads both ways, bitwise, and a job killed while
//! its ranks write a checkpoint together restarts from the newest file to the same bits; a rank that panics or
//! dies stops the job with a message naming it, a non-zero status and no hang; an error every rank meets
//! at the same step stops each rank with status 1 and one line, without an MPI abort.
#![cfg(feature = "mpi")]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_granite");

/// Runs `cmd`, killed after `limit` (a hang is a failure, not a stuck CI job).
fn run_limited(mut cmd: Command, limit: Duration) -> Output {
    let mut child = cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("starts");
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let out = child.wait_with_output().expect("output");
            panic!("no exit after {limit:?} (a hang): {}", String::from_utf8_lossy(&out.stderr));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// `granite run` under `mpirun -np ranks` (`ranks == 0`: no launcher at all).
fn granite(ranks: usize, args: &[&str]) -> Output {
    let mut cmd = if ranks == 0 {
        Command::new(BIN)
    } else {
        let mut c = Command::new("mpirun");
        c.args(["--allow-run-as-root", "--oversubscribe", "-np", &ranks.to_string(), BIN]);
        c
    };
    cmd.arg("run").args(args).arg("--quiet");
    run_limited(cmd, Duration::from_secs(300))
}

fn ok(o: &Output) {
    assert!(o.status.success(), "granite failed: {}", String::from_utf8_lossy(&o.stderr));
}

fn hash(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    v["state_hash"].as_str().expect("state_hash").to_string()
}

fn bytes(dir: &Path, file: &str) -> Vec<u8> {
    std::fs::read(dir.join(file)).unwrap_or_else(|e| panic!("{}: {e}", dir.join(file).display()))
}

/// Arguments of a run of `scenario` with `sets` into `out`.
fn args<'a>(scenario: &'a str, sets: &'a [&'a str], out: &'a str, extra: &'a [&'a str]) -> Vec<&'a str> {
    let mut a = vec![scenario, "--out", out];
    for s in sets {
        a.extend(["--set", s]);
    }
    a.extend(extra);
    a
}

/// The physics of `summary.json`: everything but what records the run itself (wall times, the split,
/// the command line, the outputs' digests, which name the layout's files too).
fn physics(dir: &Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary")).expect("json");
    let o = v.as_object_mut().expect("an object");
    for key in ["wall_seconds", "stepping_seconds", "stage_seconds", "subdomains", "phase_profile", "run", "outputs"] {
        assert!(o.remove(key).is_some(), "summary.json has {key}");
    }
    v
}

/// `--threads 1` against each `(ranks, threads per rank)` layout: the same state hash, history bytes,
/// summaries (rank 0 keeps only the end columns they read: `summary::reads`) and (when written)
/// profiles.
fn same_bits(name: &str, file: &str, sets: &[&str], layouts: &[(usize, usize)]) {
    let scenario = common::scenario_path(file);
    let scenario = scenario.to_str().expect("utf8");
    let reference = common::scratch(&format!("mpi-{name}-t1"));
    ok(&granite(0, &args(scenario, sets, reference.to_str().expect("utf8"), &["--threads", "1"])));
    for &(ranks, threads) in layouts {
        let out = common::scratch(&format!("mpi-{name}-np{ranks}x{threads}"));
        let t = threads.to_string();
        ok(&granite(ranks, &args(scenario, sets, out.to_str().expect("utf8"), &["--threads", &t])));
        assert_eq!(hash(&out), hash(&reference), "{name}: state_hash on {ranks} ranks x {threads} threads");
        assert!(bytes(&out, "history.csv") == bytes(&reference, "history.csv"), "{name}: history.csv bytes");
        assert_eq!(physics(&out), physics(&reference), "{name}: summary.json on {ranks} ranks x {threads} threads");
        for file in ["fracture.csv", "profile.csv"] {
            if reference.join(file).exists() {
                assert!(bytes(&out, file) == bytes(&reference, file), "{name}: {file}");
            }
        }
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary")).expect("json");
        assert_eq!(s["subdomains"]["count"].as_u64(), Some((ranks * threads) as u64), "{name}: subdomains");
        assert_eq!(s["run"]["ranks"].as_u64(), Some(ranks as u64), "{name}: ranks recorded");
        assert!(!out.join("rank").exists());
    }
}

#[test]
fn the_jointed_box_on_ranks_is_the_threads_bits() {
    same_bits("box", "blocks_shear.toml", &[], &[(2, 1), (3, 1), (2, 2)]);
}

#[test]
fn the_coarse_hollow_cylinder_on_ranks_is_the_threads_bits() {
    same_bits(
        "cylinder",
        "hollow_cylinder_tm.toml",
        &["model.zone_size=0.1", "output.profile.bins=10"],
        &[(2, 1), (3, 1)],
    );
}

#[test]
fn the_coarse_pkn_on_ranks_is_the_threads_bits() {
    let sets = ["model.zone_size=8", "model.zone_regions.0.zone_size=2", "stages.0.flow_interval=0.02"];
    same_bits("pkn", "pkn.toml", &sets, &[(2, 1), (3, 1)]);
}

/// The coarse reservoir's overrides: 5 040 zones, the stimulation, a short season of each kind.
const RESERVOIR: [&str; 7] = [
    "model.zone_size=12",
    "model.zone_regions.0.zone_size=4",
    "stages.3.duration=864000",
    "stages.4.duration=86400",
    "stages.5.duration=864000",
    "stages.6.duration=86400",
    "cycles.0.repeat=1",
];

/// The coarse reservoir (issue 32): wells, discs, in-situ stress with depth, two short seasons.
#[test]
fn the_coarse_reservoir_on_ranks_is_the_threads_bits() {
    same_bits("reservoir", "reservoir_ftes.toml", &RESERVOIR, &[(2, 1), (3, 1)]);
}

/// A season's checkpoint of the coarse reservoir restarts on another layout to the bits of one
/// thread: the end of the charge written by 3 ranks, continued on 2 threads; the end of the first rest
/// written by 2 threads (piece by piece), continued on 2 ranks.
#[test]
fn the_coarse_reservoir_restarts_from_a_season_across_ranks_and_threads() {
    let scenario = common::scenario_path("reservoir_ftes.toml");
    let scenario = scenario.to_str().expect("utf8");
    let whole = common::scratch("mpi-reservoir-whole");
    ok(&granite(0, &args(scenario, &RESERVOIR, whole.to_str().expect("utf8"), &["--threads", "1"])));
    for (name, writer, season, reader) in [
        ("mpi-reservoir-3ranks", (3, "1"), "phase-004-charge-c1.h5", (0, "2")),
        ("mpi-reservoir-2threads", (0, "2"), "phase-005-rest1-c1.h5", (2, "1")),
    ] {
        let dir = common::scratch(name);
        let d = dir.to_str().expect("utf8");
        ok(&granite(writer.0, &args(scenario, &RESERVOIR, d, &["--threads", writer.1])));
        let ck = dir.join("checkpoints").join(season);
        assert!(ck.exists(), "{} exists", ck.display());
        let ck = ck.to_str().expect("utf8");
        ok(&granite(reader.0, &args(scenario, &RESERVOIR, d, &["--threads", reader.1, "--restart", ck])));
        assert_eq!(hash(&dir), hash(&whole), "{name}: restart from {season}");
        assert!(bytes(&dir, "history.csv") == bytes(&whole, "history.csv"), "{name}: history after {season}");
    }
}

/// The checkpoint file at `step` in `dir`.
fn checkpoint_at(dir: &Path, step: u64) -> PathBuf {
    let f = dir.join("checkpoints").join(format!("ckpt-{step:012}.h5"));
    assert!(f.exists(), "{} exists", f.display());
    f
}

#[test]
fn checkpoints_cross_between_ranks_and_threads_both_ways() {
    let scenario = common::scenario_path("blocks_shear.toml");
    let scenario = scenario.to_str().expect("utf8");
    let whole = common::scratch("mpi-restart-whole");
    ok(&granite(0, &args(scenario, &[], whole.to_str().expect("utf8"), &["--threads", "1"])));
    let every = ["--checkpoint-every", "300", "--checkpoint-keep", "10"];
    // Written by 3 ranks, continued on 2 threads.
    let a = common::scratch("mpi-restart-3ranks");
    let a_s = a.to_str().expect("utf8");
    ok(&granite(3, &args(scenario, &[], a_s, &every)));
    let ck = checkpoint_at(&a, 600);
    let by_ranks = granite::io::checkpoint::read(&ck).expect("the 3 ranks' checkpoint reads back");
    ok(&granite(0, &args(scenario, &[], a_s, &["--threads", "2", "--restart", ck.to_str().expect("utf8")])));
    assert_eq!(hash(&a), hash(&whole), "3 ranks -> 2 threads");
    assert!(bytes(&a, "history.csv") == bytes(&whole, "history.csv"), "history after 3 ranks -> 2 threads");
    // Written on 1 thread, continued on 2 ranks.
    let b = common::scratch("mpi-restart-1thread");
    let b_s = b.to_str().expect("utf8");
    ok(&granite(0, &args(scenario, &[], b_s, &["--threads", "1", every[0], every[1], every[2], every[3]])));
    checkpoint_at(&b, 300);
    // The file the 3 ranks wrote together holds what the one thread wrote: every value, clock and
    // attribute (the files' bytes differ: parallel HDF5 lays them out otherwise).
    let by_thread = granite::io::checkpoint::read(&checkpoint_at(&b, 600)).expect("the thread's checkpoint");
    assert!(by_ranks == by_thread, "the checkpoint at step 600 written by 3 ranks differs from the thread's");
    // A checkpoint damaged in its data is refused by every rank alike (each checks every checksum a
    // slice at a time before it touches an output, then reads only its own rows). One line, status 1,
    // no abort.
    let damaged = b.join("damaged.h5");
    let mut data = std::fs::read(checkpoint_at(&b, 600)).expect("checkpoint");
    let at = data.len() / 2;
    data[at..at + 64].iter_mut().for_each(|x| *x ^= 0x5a);
    std::fs::write(&damaged, data).expect("write");
    let history = bytes(&b, "history.csv");
    let o = granite(2, &args(scenario, &[], b_s, &["--restart", damaged.to_str().expect("utf8")]));
    // Refused before any output is touched: the history keeps its rows past the checkpoint's step.
    assert!(bytes(&b, "history.csv") == history, "history.csv untouched by the refused restart");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "a damaged checkpoint is refused");
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(lines.len(), 1, "one line for the job: {err}");
    assert!(lines[0].contains("damaged.h5") && lines[0].contains("checksum mismatch"), "{err}");
    assert!(!lines[0].contains("rank") && !err.contains("MPI_ABORT"), "every rank met it: {err}");
    std::fs::remove_file(&damaged).expect("remove");
    // `latest` is the same file on every rank: the newest valid one, here the one at step 300. Each
    // rank reads only what its subdomains hold: less than the file's rows.
    for step in [600, 900, 1000] {
        std::fs::remove_file(checkpoint_at(&b, step)).expect("remove");
    }
    let o = granite(2, &args(scenario, &[], b_s, &["--restart", "latest"]));
    ok(&o);
    let summary: serde_json::Value = serde_json::from_slice(&bytes(&b, "summary.json")).expect("summary.json is JSON");
    let restart = &summary["run"]["restart"];
    let read: Vec<u64> = restart["rows_read_per_rank"]
        .as_array()
        .expect("rows_read_per_rank")
        .iter()
        .map(|n| n.as_u64().expect("a count"))
        .collect();
    let total = restart["rows_in_file"].as_u64().expect("rows_in_file");
    let line = restart.to_string();
    assert_eq!(read.len(), 2, "{line}");
    assert!(read.iter().all(|&n| n > 0 && n < total), "{line}");
    assert!(read.iter().sum::<u64>() >= total, "every row is read by some rank: {line}");
    // Every subdomain reports its rank's setup, the checkpoint's reading among it.
    let setup = summary["subdomains"]["stage_seconds"].as_array().expect("stage_seconds");
    for key in ["setup_build", "setup_read", "setup_partition", "setup_assemble", "setup_state"] {
        assert!(setup.iter().all(|t| t[key].as_f64().is_some_and(|x| x > 0.0)), "{key}: {setup:?}");
    }
    assert_eq!(hash(&b), hash(&whole), "1 thread -> 2 ranks");
    assert!(bytes(&b, "history.csv") == bytes(&whole, "history.csv"), "history after 1 thread -> 2 ranks");
}

#[test]
fn a_rank_that_panics_or_dies_stops_the_job() {
    let scenario = common::scenario_path("blocks_shear.toml");
    let scenario = scenario.to_str().expect("utf8");
    let out = common::scratch("mpi-panic");
    let o =
        granite(3, &args(scenario, &[], out.to_str().expect("utf8"), &["--threads", "2", "--inject-panic", "3:500"]));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "a panic fails the job");
    assert!(err.contains("rank 1: subdomain 3 panicked: injected failure at step 500"), "{err}");
    let out = common::scratch("mpi-death");
    let o =
        granite(2, &args(scenario, &[], out.to_str().expect("utf8"), &["--inject-panic", "1:500", "--inject-abort"]));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "a dead rank fails the job");
    assert!(err.contains("rank 1") && err.contains("signal 6"), "mpirun names the dead rank: {err}");
}

/// Field frames written by every rank into the same files (parallel HDF5: each rank its own rows)
/// hold the values one thread writes: the jointed box on 3 ranks and on 2 ranks × 2 threads, rigid
/// blocks (their faces are cells) on 2 ranks, the coarse PKN's flow nodes on 3 ranks; and a run on 2
/// ranks restarted from a checkpoint on 3 cuts the files back and continues them to the same values.
#[test]
fn field_frames_on_ranks_hold_the_threads_values() {
    // (name, scenario, overrides, run options, layouts as (ranks, threads per rank))
    type Case<'a> = (&'a str, &'a str, &'a [&'a str], &'a [&'a str], &'a [(usize, usize)]);
    let cases: [Case; 3] = [
        ("box", "blocks_shear.toml", &[], &["--fields-every", "250"], &[(3, 1), (2, 2)]),
        ("rigid", "cube_tension_rigid.toml", &["output.fields.every=2000"], &[], &[(2, 1)]),
        (
            "pkn",
            "pkn.toml",
            &[
                "model.zone_size=8",
                "model.zone_regions.0.zone_size=2",
                "stages.0.flow_interval=0.02",
                "output.fields.every=400",
            ],
            &[],
            &[(3, 1)],
        ),
    ];
    for (name, file, sets, extra, layouts) in cases {
        let scenario = common::scenario_path(file);
        let scenario = scenario.to_str().expect("utf8");
        let one = common::scratch(&format!("mpi-fields-{name}-t1"));
        let mut with = vec!["--threads", "1", "--no-checkpoints"];
        with.extend(extra);
        ok(&granite(0, &args(scenario, sets, one.to_str().expect("utf8"), &with)));
        assert!(bytes(&one, "fields/blocks.vtkhdf").len() > 10_000, "{name}: frames written");
        for &(ranks, threads) in layouts {
            let out = common::scratch(&format!("mpi-fields-{name}-np{ranks}x{threads}"));
            let t = threads.to_string();
            let mut with = vec!["--threads", &t, "--no-checkpoints"];
            with.extend(extra);
            ok(&granite(ranks, &args(scenario, sets, out.to_str().expect("utf8"), &with)));
            common::same_fields(&one, &out, &format!("{name}: 1 thread vs {ranks} ranks x {threads} threads"));
        }
    }

    // Written on 2 ranks with checkpoints, then continued from the one at step 500 on 3 ranks in a copy
    // of the directory whose field files run past it.
    let scenario = common::scenario_path("blocks_shear.toml");
    let scenario = scenario.to_str().expect("utf8");
    let first = common::scratch("mpi-fields-first");
    let fields = ["--fields-every", "250", "--checkpoint-every", "500", "--checkpoint-keep", "10"];
    ok(&granite(2, &args(scenario, &[], first.to_str().expect("utf8"), &fields)));
    let second = common::scratch("mpi-fields-second");
    std::fs::create_dir_all(second.join("fields")).expect("dir");
    for f in ["history.csv", "fields/blocks.vtkhdf", "fields/joints.vtkhdf"] {
        std::fs::copy(first.join(f), second.join(f)).expect("copy");
    }
    let ck = checkpoint_at(&first, 500);
    let ck = ck.to_str().expect("utf8");
    ok(&granite(3, &args(scenario, &[], second.to_str().expect("utf8"), &["--fields-every", "250", "--restart", ck])));
    common::same_fields(&common::scratch_path("mpi-fields-box-t1"), &second, "2 ranks, restarted at step 500 on 3");
}

#[test]
fn a_run_that_cannot_start_on_every_rank_says_why_and_exits() {
    // Rank 0 cannot create the output directory (a file is in the way); the others learn it from the
    // start-up agreement instead of waiting for rank 0 forever.
    let scenario = common::scenario_path("blocks_shear.toml");
    let scenario = scenario.to_str().expect("utf8");
    let dir = common::scratch("mpi-blocked");
    let blocked = dir.join("out");
    std::fs::write(&blocked, "not a directory").expect("file");
    let o = granite(2, &args(scenario, &[], blocked.to_str().expect("utf8"), &[]));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "fails");
    assert!(err.contains(blocked.to_str().expect("utf8")), "rank 0 names the path: {err}");
    assert!(err.contains("another MPI rank could not start the run"), "rank 1 says why it stops: {err}");
    // Two rigid blocks are two subdomains at most: three ranks are refused, on every rank alike.
    let rigid = common::scenario_path("cube_tension_rigid.toml");
    let out = common::scratch("mpi-too-many-ranks");
    let o = granite(3, &args(rigid.to_str().expect("utf8"), &[], out.to_str().expect("utf8"), &[]));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "fails");
    assert!(err.contains("fewer than the 3 MPI ranks"), "{err}");
}

#[test]
fn an_error_every_rank_meets_stops_each_rank_without_an_abort() {
    // The viscous penny under 10 MPa at 0.8 m zones: the fluid pressure runs away in the first
    // intervals (the crack cannot leave its notch), on every subdomain alike (each runs the whole
    // network). Every rank stops with status 1; rank 0 says why once; no MPI_Abort.
    let scenario = common::scenario_path("penny_viscosity.toml");
    let scenario = scenario.to_str().expect("utf8");
    let sets = [
        "model.zone_regions.0.zone_size=0.8",
        "model.zone_regions.1.zone_size=2.0",
        "model.zone_size=6",
        "model.initial_stress=[0, 0, -1e7, 0, 0, 0]",
    ];
    let out = common::scratch("mpi-collective");
    let o = granite(0, &args(scenario, &sets, out.to_str().expect("utf8"), &["--threads", "1", "--no-checkpoints"]));
    let alone = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(1), "{alone}");
    assert!(alone.contains("the coupled flow has gone unstable"), "{alone}");
    for (ranks, threads) in [(2, 1), (2, 2)] {
        let out = common::scratch(&format!("mpi-collective-np{ranks}x{threads}"));
        let t = threads.to_string();
        let o =
            granite(ranks, &args(scenario, &sets, out.to_str().expect("utf8"), &["--threads", &t, "--no-checkpoints"]));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "fails: {err}");
        assert!(!err.contains("MPI_ABORT"), "no abort: {err}");
        let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("error:")).collect();
        assert_eq!(lines.len(), 1, "one line for the job: {err}");
        assert!(
            lines[0].contains("stage 'inject'") && lines[0].contains("the coupled flow has gone unstable"),
            "{err}"
        );
        assert!(!lines[0].contains("rank"), "every rank met it: {err}");
        assert!(err.contains("Exit code:    1"), "status 1: {err}");
    }
}

#[test]
fn a_job_killed_while_its_ranks_write_checkpoints_restarts_bitwise() {
    // The whole job — mpirun and both ranks — killed at once (a node lost, a scheduler's SIGKILL) at
    // reproducible "random" moments while the ranks write a checkpoint every 20 steps together: the
    // newest complete file reads back, and a restart from it on 2 ranks ends with the bits of an
    // uninterrupted run.
    let scenario = common::scenario_path("blocks_shear.toml");
    let scenario = scenario.to_str().expect("utf8");
    let whole = common::scratch("mpi-kill-whole");
    ok(&granite(0, &args(scenario, &[], whole.to_str().expect("utf8"), &["--threads", "1"])));
    let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
    let (mut resumed, mut tried) = (0, 0);
    for trial in 0..6 {
        seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        let ms = 400 + (seed >> 33) % 1200;
        let out = common::scratch(&format!("mpi-kill-{trial}"));
        let o = out.to_str().expect("utf8");
        let mut child = Command::new("mpirun")
            .args(["--allow-run-as-root", "--oversubscribe", "-np", "2", BIN, "run", scenario, "--out", o, "--quiet"])
            .args(["--checkpoint-every", "20", "--checkpoint-keep", "2"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn mpirun");
        std::thread::sleep(Duration::from_millis(ms));
        let finished = child.try_wait().expect("wait").is_some();
        // SIGKILL to mpirun and its ranks (each in a process group of its own) in one `kill`.
        let job = processes_naming(o);
        let list: Vec<String> = job.iter().map(|p| p.to_string()).collect();
        let _ = Command::new("sh").args(["-c", &format!("kill -KILL {} 2>/dev/null", list.join(" "))]).status();
        let _ = child.wait();
        let gone = Instant::now();
        while job.iter().any(|p| Path::new(&format!("/proc/{p}")).exists()) {
            assert!(gone.elapsed() < Duration::from_secs(20), "trial {trial}: killed ranks still run");
            std::thread::sleep(Duration::from_millis(20));
        }
        if finished {
            continue;
        }
        tried += 1;
        let cks = granite::io::checkpoint::list(&out.join("checkpoints")).expect("list");
        let tmp_left = std::fs::read_dir(out.join("checkpoints"))
            .map(|d| d.filter_map(|e| e.ok()).any(|e| e.file_name().to_string_lossy().ends_with(".tmp")))
            .unwrap_or(false);
        eprintln!("trial {trial}: killed after {ms} ms, newest {:?}, interrupted write left: {tmp_left}", cks.last());
        let Some(newest) = cks.last() else { continue };
        granite::io::checkpoint::read(newest)
            .unwrap_or_else(|e| panic!("trial {trial} ({ms} ms): the newest checkpoint is broken: {e}"));
        ok(&granite(2, &args(scenario, &[], o, &["--restart", "latest"])));
        assert_eq!(hash(&out), hash(&whole), "trial {trial} ({ms} ms): a different end state");
        assert!(bytes(&out, "history.csv") == bytes(&whole, "history.csv"), "trial {trial}: history");
        resumed += 1;
    }
    assert!(tried >= 3, "only {tried} of 6 kills caught the job running: the run is too short for the test");
    assert!(resumed >= 3, "only {resumed} of {tried} kills left a checkpoint to resume from");
}

/// The pids of the processes whose command line contains `needle` (from `/proc`).
fn processes_naming(needle: &str) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").expect("/proc").flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else { continue };
        if let Ok(cmd) = std::fs::read(e.path().join("cmdline")) {
            if String::from_utf8_lossy(&cmd).contains(needle) {
                out.push(pid);
            }
        }
    }
    out
}

/// The force round (`mechanics.ghost_zones = "receive"`, `domain::forces`) across ranks, and across
/// ranks and threads at once: the owners' corner forces sent as messages of their own give the bits of
/// `--threads 1`, and the summary says the ghost forces were received.
#[test]
fn received_ghost_forces_on_ranks_are_the_threads_bits() {
    same_bits("box-receive", "blocks_shear.toml", &["mechanics.ghost_zones=receive"], &[(2, 1), (3, 1), (2, 2)]);
    for layout in ["np3x1", "np2x2"] {
        let dir = common::scratch_path(&format!("mpi-box-receive-{layout}"));
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary")).expect("json");
        assert_eq!(s["subdomains"]["ghost_forces"], "receive", "{layout}");
        let sent = s["subdomains"]["forces_sent"].as_array().expect("forces_sent");
        assert!(sent.iter().all(|f| f.as_u64().is_some_and(|f| f > 0)), "{layout}: {sent:?}");
    }
}
