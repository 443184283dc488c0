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
