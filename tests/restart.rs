//! Checkpoints and restarts: S steps in one run equal k steps, a checkpoint, and a restart to S — the same
//! `state_hash` and the same history rows, bitwise — on any thread count; damaged or foreign checkpoints
//! are refused with one line; a run killed at random moments while it writes checkpoints always leaves a
//! newest checkpoint that loads and continues to the same end state.

mod common;
use granite::io::checkpoint;
use granite::run::{CheckpointPolicy, RunOptions, Simulation};
use granite::scenario;
use std::path::{Path, PathBuf};
use std::process::Command;

fn sim(file: &Path) -> Simulation {
    let (sc, src) = scenario::load(file, &[]).expect("loads");
    Simulation::new(sc, &src).expect("builds")
}

fn opts(threads: usize, every: Option<u64>, restart: Option<PathBuf>) -> RunOptions {
    let checkpoints = CheckpointPolicy { every_steps: every, keep: 100, ..Default::default() };
    RunOptions { threads, checkpoints, restart, ..RunOptions::threads(threads) }
}

/// Reference run, then for each (a, b): run on a threads with checkpoints, restart from step `k` on b.
fn contract(file: &str, k: u64, every: u64, pairs: &[(usize, usize)]) {
    let path = common::scenario_path(file);
    let reference = common::scratch(&format!("ref-{file}"));
    let s_ref = sim(&path).run(&reference, granite::run::Progress::Off, 1).expect("reference run");
    let h_ref = std::fs::read(reference.join("history.csv")).expect("history");
    for &(a, b) in pairs {
        let first = common::scratch(&format!("first-{file}-{a}{b}"));
        let s_first = sim(&path).run_with(&first, &opts(a, Some(every), None)).expect("first run");
        assert_eq!(s_first.state_hash, s_ref.state_hash, "checkpointing changes nothing ({a} threads)");
        let ck = first.join("checkpoints").join(format!("ckpt-{k:012}.h5"));
        assert!(ck.exists(), "{ck:?}");
        // The second run continues in a copy of the first's directory, whose history runs past k.
        let second = common::scratch(&format!("second-{file}-{a}{b}"));
        std::fs::copy(first.join("history.csv"), second.join("history.csv")).expect("copy");
        let s2 = sim(&path).run_with(&second, &opts(b, None, Some(ck))).expect("restart");
        assert_eq!(s2.state_hash, s_ref.state_hash, "{file}: restart {a}→{b} threads at step {k}");
        assert_eq!(s2.steps, s_ref.steps);
        let h2 = std::fs::read(second.join("history.csv")).expect("history");
        assert!(h2 == h_ref, "{file}: history after restart {a}→{b} differs");
        assert_eq!(s2.stages.len(), s_ref.stages.len());
    }
}

fn sim_with(file: &Path, sets: &[&str]) -> Simulation {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let (sc, src) = scenario::load(file, &sets).expect("loads");
    Simulation::new(sc, &src).expect("builds")
}

/// Reference run on 1 thread; a run on 2 threads with a checkpoint every `every` steps; then a restart on
/// each of `threads` from the first checkpoint `pick` accepts: the same state hash and history, bitwise.
/// Returns the checkpoint used.
fn contract_mid_stage(
    file: &str,
    sets: &[&str],
    every: u64,
    pick: impl Fn(&checkpoint::Checkpoint) -> bool,
    threads: &[usize],
) -> checkpoint::Checkpoint {
    let path = common::scenario_path(file);
    let reference = common::scratch(&format!("mref-{file}"));
    let s_ref = sim_with(&path, sets).run(&reference, granite::run::Progress::Off, 1).expect("reference run");
    let h_ref = std::fs::read(reference.join("history.csv")).expect("history");
    let first = common::scratch(&format!("mfirst-{file}"));
    let s_first = sim_with(&path, sets).run_with(&first, &opts(2, Some(every), None)).expect("first run");
    assert_eq!(s_first.state_hash, s_ref.state_hash, "{file}: checkpointing on 2 threads changes nothing");
    let cks = checkpoint::list(&first.join("checkpoints")).expect("list");
    let (file_ck, ck) = cks
        .iter()
        .map(|f| (f.clone(), checkpoint::read(f).expect("reads")))
        .find(|(_, ck)| pick(ck))
        .unwrap_or_else(|| panic!("{file}: no checkpoint of the kind wanted among {}", cks.len()));
    for &b in threads {
        let second = common::scratch(&format!("msecond-{file}-{b}"));
        std::fs::copy(first.join("history.csv"), second.join("history.csv")).expect("copy");
        let s2 = sim_with(&path, sets).run_with(&second, &opts(b, None, Some(file_ck.clone()))).expect("restart");
        assert_eq!(s2.state_hash, s_ref.state_hash, "{file}: restart 2→{b} threads at step {}", ck.state.step);
        let h2 = std::fs::read(second.join("history.csv")).expect("history");
        assert!(h2 == h_ref, "{file}: history after restart 2→{b} differs");
        assert_eq!(
            serde_json::to_string(&s2.stages).expect("json"),
            serde_json::to_string(&s_ref.stages).expect("json"),
            "stage summaries"
        );
    }
    ck
}

#[test]
fn restart_in_the_middle_of_a_thermal_stage_is_bitwise() {
    // Capacity scaling: the thermal step of the stage and the scaled capacities come from the checkpoint.
    // The stage stopped at 1 200 of its ~8 000 steps to steady (on_limit = continue): the checkpoint at 250
    // lies inside it all the same, and the test takes a quarter of the time.
    let sets = [
        "model.zone_size=0.1",
        "output.profile.bins=10",
        "stages.0.relax_every=200",
        "thermal.scheme=explicit",
        "stages.0.max_steps=1200",
        "stages.0.on_limit=continue",
    ];
    let ck = contract_mid_stage("hollow_cylinder_tm.toml", &sets, 250, |ck| ck.stage_step % 200 != 0, &[1, 3]);
    assert_eq!(ck.stage, 0, "inside the thermal stage");
    assert!(ck.state.dt_th > 0.0, "the stage's thermal step is in the checkpoint");
}

#[test]
fn restart_inside_a_repeated_cycle_is_bitwise() {
    let sets = [
        "stages.0.steps=10",
        "stages.1.steps=10",
        "stages.0.relax_every=5",
        "stages.1.relax_every=5",
        "stages.0.relax_ratio=1e-2",
        "stages.1.relax_ratio=1e-2",
        "cycles.0.repeat=2",
    ];
    let ck = contract_mid_stage("cylinder_cycles.toml", &sets, 200, |ck| ck.cycle == 2 && ck.stage_step > 0, &[1]);
    assert_eq!(ck.stages_done.len() as u64, ck.stage, "entries finished before the one in progress");
    assert!(ck.stages_done.iter().map(|s| s.cycle).eq([1, 1, 2].into_iter().take(ck.stage as usize)));
}

#[test]
fn restart_of_the_jointed_box_is_bitwise_on_any_thread_count() {
    contract("blocks_shear.toml", 500, 250, &[(1, 1), (1, 2), (2, 3), (3, 1)]);
}

/// A threaded run writes its checkpoints piece by piece (every subdomain sends a slice of one dataset
/// at a time): cut into pieces of 7 rows of the model on 3 subdomains, every checkpoint holds exactly
/// the state the one-thread run writes whole at the same step, and passes the reader's checksums.
#[test]
fn checkpoints_written_in_pieces_hold_the_whole_state() {
    let path = common::scenario_path("blocks_shear.toml");
    let dirs = [common::scratch("pieces-1"), common::scratch("pieces-3")];
    for (dir, (threads, piece_rows)) in dirs.iter().zip([(1, 1 << 16), (3, 7)]) {
        let mut o = opts(threads, Some(250), None);
        o.checkpoints.piece_rows = piece_rows;
        sim(&path).run_with(dir, &o).expect("run");
    }
    let [whole, pieces] = dirs.map(|d| checkpoint::list(&d.join("checkpoints")).expect("listed"));
    assert!(whole.len() >= 3, "{whole:?}");
    assert_eq!(whole.len(), pieces.len());
    for (a, b) in whole.iter().zip(&pieces) {
        let (a, b) = (checkpoint::read(a).expect("reads"), checkpoint::read(b).expect("reads"));
        assert!(a.state.gp.x.len() > 7 && a.state.sc.state.len() > 7, "more rows than a piece");
        assert_eq!(a.state.step, b.state.step);
        assert!(a.state == b.state, "step {}: the pieces' state differs from the whole", a.state.step);
    }
}

/// What an MPI rank's restart reads (`checkpoint::read_part`, run without MPI here): two "ranks" that
/// own the even and the odd global ids of every kind and each also hold a third of the other's rows
/// (a halo) get exactly the whole read's values for the rows they hold; their owned rows' sums add up
/// to every dataset's checksum; a sum that is off, or a row of the file changed, is named.
#[test]
fn a_partial_read_holds_its_rows_and_its_sums_add_up_to_the_checksums() {
    let path = common::scenario_path("blocks_shear.toml");
    let dir = common::scratch("partial-read");
    sim(&path).run_with(&dir, &opts(2, Some(250), None)).expect("run");
    let ck = checkpoint::list(&dir.join("checkpoints")).expect("listed").into_iter().next().expect("a checkpoint");
    let whole = checkpoint::read(&ck).expect("reads");
    let rows: Vec<usize> = whole.state.sets().iter().map(|s| s.n_owned()).collect();
    let want = |parity: u32| {
        let mut w = checkpoint::Want::default();
        for (k, &n) in rows.iter().enumerate() {
            let n = n as u32;
            w.owned[k] = (0..n).filter(|g| g % 2 == parity).collect();
            w.held[k] = (0..n).filter(|g| g % 2 == parity || g % 3 == 0).collect();
        }
        w
    };
    let (wa, wb) = (want(0), want(1));
    let (a, pa) = checkpoint::read_part(&ck, &wa).expect("rank a reads");
    let (b, pb) = checkpoint::read_part(&ck, &wb).expect("rank b reads");
    assert_eq!(pa.rows.to_vec(), rows, "the file's rows per kind");
    for (part, w) in [(&a, &wa), (&b, &wb)] {
        assert_eq!((part.state.step, part.state.time), (whole.state.step, whole.state.time), "clocks");
        for (k, (p, full)) in part.state.sets().iter().zip(whole.state.sets()).enumerate() {
            assert_eq!(p.global(), &w.held[k][..], "kind {k}: the ids held");
            for (c, info) in full.infos().iter().enumerate() {
                if !info.has(granite::domain::columns::CKPT) {
                    continue;
                }
                let (mine, all) = (p.column(c).to_lanes(), full.column(c).to_lanes());
                let l = info.lanes;
                for (r, &g) in w.held[k].iter().enumerate() {
                    let g = g as usize;
                    assert!(
                        mine[r * l..(r + 1) * l]
                            .iter()
                            .zip(&all[g * l..(g + 1) * l])
                            .all(|(x, y)| x.to_bits() == y.to_bits()),
                        "kind {k}, {}: row {g}",
                        info.name
                    );
                }
            }
        }
    }
    let totals: Vec<u64> = pa.sums.iter().zip(&pb.sums).map(|(x, y)| x.4.wrapping_add(y.4)).collect();
    assert!(pa.sums.len() > 10 && pa.mismatched(&totals).is_empty(), "the two ranks' sums are the file's");
    let mut off = totals.clone();
    off[3] = off[3].wrapping_add(1);
    assert_eq!(pa.mismatched(&off), vec![pa.sums[3].0.as_str()], "a sum that is off names its dataset");
    // One rank alone does not make the file's sums (each owns half the rows of every dataset that has
    // rows; this model has no rigid bodies and no flow network).
    let alone: Vec<u64> = pa.sums.iter().map(|x| x.4).collect();
    let with_rows: Vec<&str> = pa.sums.iter().filter(|x| x.1 > 1).map(|x| x.0.as_str()).collect();
    assert!(with_rows.len() > 10, "{with_rows:?}");
    assert_eq!(pa.mismatched(&alone), with_rows, "half the rows are not the file");
    // A row past the file's (a model the file does not belong to) is refused in a line, not a panic.
    let mut past = checkpoint::Want::default();
    past.held[1] = vec![rows[1] as u32];
    let e = checkpoint::read_part(&ck, &past).expect_err("a row past the file").to_string();
    assert!(e.contains(&format!("has {} rows", rows[1])) && !e.contains('\n'), "{e}");
}

#[test]
fn restart_of_the_cube_inside_softening_is_bitwise() {
    // Step 6000 of the load stage: opening 3.0e-5 m > u_p = 2.27e-5 m, the joint is softening.
    contract("cube_tension.toml", 6000, 3000, &[(1, 2)]);
    let ck =
        checkpoint::read(&common::scratch_path("first-cube_tension.toml-12").join("checkpoints/ckpt-000000006000.h5"))
            .expect("reads");
    assert_eq!(ck.stage, 0);
    assert!(ck.state.sc.state.iter().all(|s| s.past & granite::laws::joint::flags::TENSION_LOAD != 0));
}

fn granite(args: &[&str]) -> (i32, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_granite")).args(args).output().expect("runs");
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(!err.contains("panicked"), "{err}");
    (o.status.code().unwrap_or(-1), err)
}

fn refused(file: &Path, words: &str) {
    let f = file.to_str().expect("utf8");
    let (code, err) = granite(&["inspect", f]);
    assert_ne!(code, 0, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(err.contains(words), "'{words}' in: {err}");
    let scen = common::scenario_path("blocks_shear.toml");
    let out = common::scratch("refused-run");
    let (code, err) = granite(&[
        "run",
        scen.to_str().expect("utf8"),
        "--out",
        out.to_str().expect("utf8"),
        "--quiet",
        "--restart",
        f,
    ]);

    assert_ne!(code, 0);
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(err.contains(words), "'{words}' in: {err}");
}

#[test]
fn damaged_and_foreign_checkpoints_are_refused() {
    let path = common::scenario_path("blocks_shear.toml");
    let dir = common::scratch("damage");
    sim(&path).run_with(&dir, &opts(1, None, None)).expect("run");
    let good = checkpoint::latest(&dir.join("checkpoints")).expect("a checkpoint");
    let (code, text) = {
        let o = Command::new(env!("CARGO_BIN_EXE_granite")).arg("inspect").arg(&good).output().expect("runs");
        (o.status.code(), String::from_utf8_lossy(&o.stdout).to_string())
    };
    assert_eq!(code, Some(0));
    let zones = sim(&path).counts().zones;
    assert!(text.contains("scenario 'blocks_shear'"), "{text}");
    assert!(text.contains(&format!("/zones/stress: [{zones}, 6]")) && text.contains("checksums verified"), "{text}");

    let bytes = std::fs::read(&good).expect("read");
    let truncated = dir.join("truncated.h5");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).expect("write");
    refused(&truncated, "not a valid granite checkpoint");

    // Flip bytes inside the zone stresses: the dataset checksum catches it.
    let offset = hdf5::File::open(&good).and_then(|f| f.dataset("zones/stress")).map(|d| d.offset()).expect("dataset");
    let at = offset.expect("contiguous dataset") as usize + 1000;
    let mut flipped = bytes.clone();
    for b in &mut flipped[at..at + 4] {
        *b ^= 0x5a;
    }
    let fp = dir.join("flipped.h5");
    std::fs::write(&fp, &flipped).expect("write");
    refused(&fp, "checksum mismatch");
    // `verify`, which `--restart latest` uses (a slice of a dataset at a time), refuses it too, and
    // `latest` passes over it to the older intact file.
    let e = checkpoint::verify(&fp).map(|_| ()).expect_err("a damaged dataset");
    assert!(e.to_string().contains("zones/stress: checksum mismatch"), "{e}");
    assert_eq!(
        checkpoint::verify(&good).map(|c| c.state.step).ok(),
        checkpoint::read(&good).map(|c| c.state.step).ok()
    );
    let pick = dir.join("pick");
    std::fs::create_dir_all(&pick).expect("dir");
    std::fs::copy(&good, pick.join("ckpt-000000000100.h5")).expect("copy");
    std::fs::write(pick.join("ckpt-000000000200.h5"), &flipped).expect("write");
    assert_eq!(checkpoint::latest(&pick).ok(), Some(pick.join("ckpt-000000000100.h5")));

    let mut header = bytes.clone();
    for b in &mut header[0..8] {
        *b ^= 0xff;
    }
    let hp = dir.join("header.h5");
    std::fs::write(&hp, &header).expect("write");
    refused(&hp, "not a valid granite checkpoint");

    let vp = dir.join("version.h5");
    std::fs::copy(&good, &vp).expect("copy");
    {
        let f = hdf5::File::open_rw(&vp).expect("open");
        f.attr("format_version").and_then(|a| a.write_scalar(&99u32)).expect("edit");
    }
    refused(&vp, "format version 99");

    // A root attribute edited (with a valid HDF5 file): the metadata checksum catches it.
    for (attr, what) in [("step", "u64"), ("stage_step", "u64"), ("time", "f64"), ("dt", "f64")] {
        let ap = dir.join(format!("attr-{attr}.h5"));
        std::fs::copy(&good, &ap).expect("copy");
        {
            let f = hdf5::File::open_rw(&ap).expect("open");
            let a = f.attr(attr).expect("attribute");
            match what {
                "u64" => a.write_scalar(&(a.read_scalar::<u64>().expect("read") ^ 1)).expect("edit"),
                _ => a.write_scalar(&(a.read_scalar::<f64>().expect("read") * 1.5)).expect("edit"),
            }
        }
        refused(&ap, "metadata checksum mismatch");
    }

    // A metadata string (a u8 dataset under meta/, never a variable-length attribute) edited: the
    // metadata checksum catches it.
    for name in ["scenario_name", "scenario_text", "stages_done"] {
        let tp = dir.join(format!("text-{name}.h5"));
        std::fs::copy(&good, &tp).expect("copy");
        {
            let f = hdf5::File::open_rw(&tp).expect("open");
            let d = f.dataset(&format!("meta/{name}")).expect("meta string");
            let mut b = d.read_raw::<u8>().expect("read");
            b[0] ^= 1;
            d.write_raw(&b).expect("edit");
        }
        // The JSON of stages_done may fail to parse before its checksum is compared.
        refused(&tp, if name == "stages_done" { "stages_done" } else { "metadata checksum mismatch" });
    }

    // A dataset's shape damaged in its header (rows 2^56): refused from the stored byte count, before
    // anything of that size is allocated.
    let rows = (zones as u64).to_le_bytes();
    let six = 6u64.to_le_bytes();
    let pattern: Vec<u8> = rows.iter().chain(six.iter()).copied().collect();
    let at = bytes.windows(16).position(|w| w == pattern.as_slice()).expect("the shape of zones/stress in the file");
    let mut shape = bytes.clone();
    shape[at + 7] = 1;
    let shp = dir.join("shape.h5");
    std::fs::write(&shp, &shape).expect("write");
    refused(&shp, "not a valid granite checkpoint");

    // Two datasets of one shape swapped, each with its own checksum: bound to its name, the checksum no
    // longer matches.
    let sp = dir.join("swapped.h5");
    std::fs::copy(&good, &sp).expect("copy");
    {
        let f = hdf5::File::open_rw(&sp).expect("open");
        let g = f.group("gridpoints").expect("group");
        let read = |n: &str| {
            let d = g.dataset(n).expect("dataset");
            (d.read_raw::<f64>().expect("read"), d.attr("xxh3").and_then(|a| a.read_scalar::<u64>()).expect("sum"))
        };
        let ((x, sx), (v, sv)) = (read("x"), read("v"));
        for (n, data, sum) in [("x", &v, sv), ("v", &x, sx)] {
            let d = g.dataset(n).expect("dataset");
            d.write_raw(data).expect("write");
            d.attr("xxh3").and_then(|a| a.write_scalar(&sum)).expect("sum");
        }
    }
    refused(&sp, "gridpoints/x: checksum mismatch");

    // A checkpoint of another scenario.
    let cube = common::scratch("cube-ck");
    sim(&common::scenario_path("cube_tension.toml")).run_with(&cube, &opts(1, None, None)).expect("run");
    let other = checkpoint::latest(&cube.join("checkpoints")).expect("a checkpoint");
    let out = common::scratch("foreign");
    let (code, err) = granite(&[
        "run",
        path.to_str().expect("utf8"),
        "--out",
        out.to_str().expect("utf8"),
        "--restart",
        other.to_str().expect("utf8"),
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("checkpoint of scenario 'cube_tension'"), "{err}");
    let (code, err) =
        granite(&["run", path.to_str().expect("utf8"), "--out", out.to_str().expect("utf8"), "--restart", "latest"]);
    assert_ne!(code, 0);
    assert!(err.contains("no valid checkpoint"), "{err}");
}

#[test]
fn sigkill_while_writing_checkpoints_never_loses_the_newest() {
    let path = common::scenario_path("blocks_shear.toml");
    let p = path.to_str().expect("utf8");
    let reference = common::scratch("kill-ref");
    let s_ref = sim(&path).run(&reference, granite::run::Progress::Off, 1).expect("reference");
    // Reproducible "random" moments: a fixed linear congruential sequence over 0.12–0.72 s (the whole
    // run takes about 0.9 s here, writing a checkpoint every 20 steps).

    let mut seed: u64 = 0x2545_f491_4f6c_dd1d;
    let mut resumed = 0;
    for trial in 0..10 {
        seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        let ms = 120 + (seed >> 33) % 600;
        let out = common::scratch(&format!("kill-{trial}"));
        let o = out.to_str().expect("utf8");
        let mut child = Command::new(env!("CARGO_BIN_EXE_granite"))
            .args([
                "run",
                p,
                "--out",
                o,
                "--quiet",
                "--threads",
                "2",
                "--checkpoint-every",
                "20",
                "--checkpoint-keep",
                "2",
            ])
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("spawn");
        std::thread::sleep(std::time::Duration::from_millis(ms));
        let _ = child.kill();
        let _ = child.wait();
        let cks = checkpoint::list(&out.join("checkpoints")).expect("list");
        if cks.is_empty() {
            continue;
        }
        let newest = cks.last().expect("one");
        let tmp_left = std::fs::read_dir(out.join("checkpoints"))
            .map(|d| d.filter_map(|e| e.ok()).any(|e| e.file_name().to_string_lossy().ends_with(".tmp")))
            .unwrap_or(false);
        eprintln!("trial {trial}: killed after {ms} ms, newest {newest:?}, interrupted write left behind: {tmp_left}");

        checkpoint::read(newest).unwrap_or_else(|e| panic!("trial {trial} ({ms} ms): newest checkpoint broken: {e}"));
        let (code, err) = granite(&["run", p, "--out", o, "--quiet", "--threads", "1", "--restart", "latest"]);
        assert_eq!(code, 0, "trial {trial}: {err}");
        let summary = std::fs::read_to_string(out.join("summary.json")).expect("summary");
        assert!(summary.contains(&s_ref.state_hash), "trial {trial} ({ms} ms): a different end state");
        let h = std::fs::read(out.join("history.csv")).expect("history");
        assert!(h == std::fs::read(reference.join("history.csv")).expect("history"), "trial {trial}: history");
        resumed += 1;
    }
    assert!(resumed >= 5, "only {resumed} of 10 kills left a checkpoint to resume from");
}

#[test]
fn checkpoints_by_wall_time_also_restart_bitwise() {
    let path = common::scenario_path("blocks_shear.toml");
    let reference = common::scratch("time-ref");
    let s_ref = sim(&path).run(&reference, granite::run::Progress::Off, 1).expect("reference");
    let out = common::scratch("time-ck");
    let checkpoints = CheckpointPolicy { every_seconds: Some(0.02), keep: 1000, ..Default::default() };
    let o = RunOptions { threads: 2, checkpoints, ..RunOptions::threads(2) };
    sim(&path).run_with(&out, &o).expect("run");
    let all = checkpoint::list(&out.join("checkpoints")).expect("list");
    assert!(all.len() > 2, "checkpoints besides the two stage ends: {}", all.len());
    let mid = &all[all.len() / 2];
    let again = common::scratch("time-restart");
    let s = sim(&path).run_with(&again, &opts(1, None, Some(mid.clone()))).expect("restart");
    assert_eq!(s.state_hash, s_ref.state_hash);
}

#[test]
fn a_restart_with_other_physics_is_refused_unless_only_stages_are_appended() {
    let path = common::scenario_path("blocks_shear.toml");
    let dir = common::scratch("physics");
    sim(&path).run_with(&dir, &opts(1, Some(200), None)).expect("run");
    let ck = dir.join("checkpoints").join("ckpt-000000000600.h5");
    let (p, c) = (path.to_str().expect("utf8"), ck.to_str().expect("utf8"));
    let run = |scenario: &str, extra: &[&str]| {
        let out = common::scratch("physics-restart");
        let o = out.to_str().expect("utf8").to_string();
        let mut args = vec!["run", scenario, "--out", &o, "--quiet", "--restart", c];
        args.extend_from_slice(extra);
        granite(&args)
    };
    let (code, err) = run(p, &["--set", "mechanics.damping=0.7"]);
    assert_eq!(code, 1);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("mechanics.damping: checkpoint 0.8, scenario 0.7"), "{err}");
    let (code, err) = run(p, &["--set", "joints.0.friction=15"]);
    assert_eq!(code, 1);
    assert!(err.contains("joints.0.friction: checkpoint"), "{err}");
    // An appended stage: refused plainly, accepted with --restart-force, which still refuses other physics.
    let longer = dir.join("longer.toml");
    let text = std::fs::read_to_string(&path).expect("scenario");
    std::fs::write(&longer, format!("{text}\n[[stages]]\nname = \"more\"\nsteps = 20\n")).expect("write");
    let l = longer.to_str().expect("utf8");
    let (code, err) = run(l, &[]);
    assert_eq!(code, 1);
    assert!(err.contains("stages (entries): checkpoint 2, scenario 3"), "{err}");
    let (code, err) = run(l, &["--restart-force"]);
    assert_eq!(code, 0, "{err}");
    let (code, err) = run(l, &["--restart-force", "--set", "rock.young=40e9"]);
    assert_eq!(code, 1);
    assert!(err.contains("rock.young"), "{err}");
    // The same scenario restarts.
    let (code, err) = run(p, &[]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn restart_in_the_middle_of_an_injection_is_bitwise() {
    // The coarse PKN for 40 s of fluid time: the crack and its fluid front move through the restart.
    let sets = [
        "model.zone_size=8",
        "model.zone_regions.0.zone_size=2",
        "stages.0.flow_interval=0.02",
        "stages.0.duration=40",
        "stages.0.record_every=20",
    ];
    let ck = contract_mid_stage("pkn.toml", &sets, 700, |ck| ck.stage_step > 0, &[1, 3]);
    assert!(ck.state.flow_time > 0.0, "fluid time in the checkpoint");
    assert!(ck.state.flow.wet.iter().filter(|&&w| w == 1).count() > 11, "the fracture grew before the checkpoint");
}

#[test]
fn restart_under_large_strain_is_bitwise_and_a_switch_of_formulation_is_refused() {
    // The frames and zone gradients of the large-strain formulation follow from the positions: they are not
    // checkpointed, and a restart must rebuild them to the bit, on any thread count.
    let sets = ["mechanics.large_strain=true"];
    contract_mid_stage("blocks_shear.toml", &sets, 400, |ck| ck.stage_step > 0, &[1, 3]);
    // Against small strain: the same scenario, its shear history different but close (small motions).
    let path = common::scenario_path("blocks_shear.toml");
    sim(&path).run(&common::scratch("large-vs-small"), granite::run::Progress::Off, 1).expect("runs");
    let (a, b) = (
        common::column(&common::scratch_path("mref-blocks_shear.toml"), "strong_shear"),
        common::column(&common::scratch_path("large-vs-small"), "strong_shear"),
    );
    let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let peak = b.iter().map(|y| y.abs()).fold(0.0, f64::max);
    eprintln!("large against small strain, strong joint shear: worst {worst:.6e} of peak {peak:.6e}");
    assert!(worst > 0.0, "large strain changes the motion");
    assert!(worst < 0.05 * peak, "small motions: the two formulations agree closely ({worst} of {peak})");
    // A checkpoint of one formulation does not continue under the other.
    let first = common::scratch_path("mfirst-blocks_shear.toml");
    let ck = checkpoint::list(&first.join("checkpoints")).expect("list")[0].clone();
    let out = common::scratch("large-switch");
    let (p, c, o) = (path.to_str().expect("utf8"), ck.to_str().expect("utf8"), out.to_str().expect("utf8"));
    let (code, err) = granite(&["run", p, "--out", o, "--quiet", "--restart", c]);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("mechanics.large_strain: checkpoint true, scenario false"), "{err}");
}

/// How the ghost zones' forces arrive (`mechanics.ghost_zones`) changes no bit, so a restart may switch
/// it: a checkpoint written computing them on 2 threads continues receiving them on 3, and one written
/// receiving them on 3 continues computing them on 2 — the one-thread run's state hash and history both
/// times.
#[test]
fn a_restart_may_switch_how_ghost_forces_arrive() {
    let path = common::scenario_path("blocks_shear.toml");
    let reference = common::scratch("ghost-switch-ref");
    let s_ref = sim(&path).run(&reference, granite::run::Progress::Off, 1).expect("reference run");
    let h_ref = std::fs::read(reference.join("history.csv")).expect("history");
    for (first_mode, a, then_mode, b) in [("compute", 2, "receive", 3), ("receive", 3, "compute", 2)] {
        let first = common::scratch(&format!("ghost-switch-{first_mode}"));
        let set = |m: &str| format!("mechanics.ghost_zones={m}");
        let s1 = sim_with(&path, &[&set(first_mode)]).run_with(&first, &opts(a, Some(400), None)).expect("first");
        assert_eq!(s1.subdomains.ghost_forces, first_mode);
        let ck = checkpoint::list(&first.join("checkpoints")).expect("list")[0].clone();
        let second = common::scratch(&format!("ghost-switch-{first_mode}-then"));
        std::fs::copy(first.join("history.csv"), second.join("history.csv")).expect("copy");
        let s2 = sim_with(&path, &[&set(then_mode)]).run_with(&second, &opts(b, None, Some(ck))).expect("restart");
        assert_eq!(s2.subdomains.ghost_forces, then_mode);
        assert_eq!(s2.state_hash, s_ref.state_hash, "{first_mode} on {a} then {then_mode} on {b}");
        let h2 = std::fs::read(second.join("history.csv")).expect("history");
        assert!(h2 == h_ref, "history after {first_mode} on {a} then {then_mode} on {b}");
    }
}

/// A damaged checkpoint named on the command line is refused before any output is touched: the rows
/// of a restart are read after the history is resumed, so the file's checksums are checked first, and
/// the run directory's `history.csv` keeps every row, byte for byte.
#[test]
fn a_damaged_checkpoint_is_refused_before_the_history_is_touched() {
    let path = common::scenario_path("blocks_shear.toml");
    let dir = common::scratch("damaged-keeps-history");
    sim(&path).run_with(&dir, &opts(1, Some(250), None)).expect("run");
    let ck = dir.join("checkpoints").join(format!("ckpt-{:012}.h5", 250));
    let offset = hdf5::File::open(&ck).and_then(|f| f.dataset("zones/stress")).map(|d| d.offset()).expect("dataset");
    let at = offset.expect("contiguous dataset") as usize + 1000;
    let mut bytes = std::fs::read(&ck).expect("read");
    for b in &mut bytes[at..at + 4] {
        *b ^= 0x5a;
    }
    let bad = common::scratch("damaged-keeps-history-ck").join("bad.h5");
    std::fs::write(&bad, &bytes).expect("write");
    let before = std::fs::read(dir.join("history.csv")).expect("history");
    let (p, o, b) = (path.to_str().expect("utf8"), dir.to_str().expect("utf8"), bad.to_str().expect("utf8"));
    let (code, err) = granite(&["run", p, "--out", o, "--quiet", "--restart", b]);
    assert_eq!(code, 1, "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(err.contains("zones/stress: checksum mismatch"), "{err}");
    assert!(std::fs::read(dir.join("history.csv")).expect("history") == before, "history.csv untouched");
    assert!(!dir.join("history.csv.damaged").exists());
}
