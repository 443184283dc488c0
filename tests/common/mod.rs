//! Helpers shared by the integration tests.
#![allow(dead_code)]

use granite::run::{Progress, Simulation};
use granite::scenario;
use std::path::{Path, PathBuf};

/// A fresh scratch directory under the target directory.
pub fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// The path `scratch(name)` uses, without clearing it.
pub fn scratch_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}-{}", std::process::id()))
}

/// The path of a shipped scenario.
pub fn scenario_path(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join(file)
}

/// Loads and runs a scenario with overrides into `out`, on one subdomain.
pub fn run(file: &Path, sets: &[&str], out: &Path) -> (Simulation, granite::io::summary::Summary) {
    run_threads(file, sets, out, 1)
}

/// Loads and runs a scenario with overrides into `out`, on `threads` subdomains.
pub fn run_threads(
    file: &Path,
    sets: &[&str],
    out: &Path,
    threads: usize,
) -> (Simulation, granite::io::summary::Summary) {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let (sc, src) = scenario::load(file, &sets).expect("scenario loads");
    let mut sim = Simulation::new(sc, &src).expect("model builds");
    let s = sim.run(out, Progress::Off, threads).expect("run");
    (sim, s)
}

/// Column `name` of a history file.
pub fn column(out: &Path, name: &str) -> Vec<f64> {
    let (h, rows) = granite::io::history::read(&out.join("history.csv")).expect("history");
    let i = h.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name} in {h:?}"));
    rows.iter().map(|r| r.0[i]).collect()
}

/// Runs `cmd` (stderr captured; stdin and stdout closed, so that no full pipe can stall it) with a time limit: `None` when it had to be
/// killed — a hang.
pub fn run_limited(cmd: &mut std::process::Command, limit: std::time::Duration) -> Option<std::process::Output> {
    use std::process::Stdio;
    let mut child = cmd.stdin(Stdio::null()).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().expect("spawn");
    let start = std::time::Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return Some(child.wait_with_output().expect("output"));
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            return None;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
}

/// Every dataset of an HDF5 file, by path, as its values' bits (floats) or integers.
pub fn datasets(path: &Path) -> Vec<(String, Vec<u64>)> {
    fn walk(g: &hdf5::Group, at: &str, out: &mut Vec<(String, Vec<u64>)>) {
        for name in g.member_names().expect("members") {
            let here = format!("{at}/{name}");
            if let Ok(ds) = g.dataset(&name) {
                let bits: Vec<u64> = match ds.dtype().and_then(|t| t.to_descriptor()) {
                    Ok(hdf5::types::TypeDescriptor::Float(_)) => {
                        ds.read_raw::<f64>().expect("f64").iter().map(|x| x.to_bits()).collect()
                    }
                    Ok(hdf5::types::TypeDescriptor::Unsigned(_)) => ds.read_raw::<u64>().expect("u64"),
                    _ => ds.read_raw::<i64>().expect("i64").iter().map(|&x| x as u64).collect(),
                };
                out.push((here, bits));
            } else if let Ok(sub) = g.group(&name) {
                walk(&sub, &here, out);
            }
        }
    }
    let f = hdf5::File::open(path).expect("opens");
    let mut out = Vec::new();
    walk(&f, "", &mut out);
    out
}

/// The field files of two runs hold the same values in every dataset, and the same frame count.
pub fn same_fields(a: &Path, b: &Path, what: &str) {
    for name in ["blocks.vtkhdf", "joints.vtkhdf"] {
        let (da, db) = (datasets(&a.join("fields").join(name)), datasets(&b.join("fields").join(name)));
        assert_eq!(da.len(), db.len(), "{what}: {name}: datasets");
        for ((pa, va), (pb, vb)) in da.iter().zip(&db) {
            assert_eq!(pa, pb, "{what}: {name}");
            assert!(va == vb, "{what}: {name}{pa} differs ({} vs {} values)", va.len(), vb.len());
        }
        let n = |d: &Path| {
            let f = hdf5::File::open(d.join("fields").join(name)).expect("opens");
            f.group("VTKHDF/Steps").and_then(|g| g.attr("NSteps")).and_then(|a| a.read_scalar::<i64>()).expect("NSteps")
        };
        assert_eq!(n(a), n(b), "{what}: {name}: NSteps");
    }
}
