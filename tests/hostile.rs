//! Hostile use of the output directory and the disk: two runs into one `--out` (one is refused, the other's
//! files are whole), a stale lock left by a killed run (taken over), a full disk or a file-size limit
//! during a checkpoint write (one line, no temporary file left, the lock released).

mod common;
use std::path::Path;
use std::process::{Command, Stdio};

fn granite() -> Command {
    Command::new(env!("CARGO_BIN_EXE_granite"))
}

fn scen(file: &str) -> String {
    common::scenario_path(file).to_str().expect("utf8").to_string()
}

fn leftovers(dir: &Path) -> Vec<String> {
    let mut v = Vec::new();
    for d in [dir.to_path_buf(), dir.join("checkpoints")] {
        if let Ok(rd) = std::fs::read_dir(&d) {
            for e in rd.flatten() {
                let n = e.file_name().to_string_lossy().to_string();
                if n.ends_with(".tmp") || n.starts_with(".granite.lock") {
                    v.push(n);
                }
            }
        }
    }
    v
}

#[test]
fn a_second_run_into_one_directory_is_refused() {
    // Long enough (about 2 s) that the second run reaches the lock while the first holds it.
    let longer = ["--set", "stages.1.steps=4000"];
    let reference = common::scratch("lock-ref");
    let o = granite()
        .args(["run", &scen("blocks_shear.toml"), "--out"])
        .arg(&reference)
        .arg("--quiet")
        .args(longer)
        .output();
    assert!(o.expect("runs").status.success());
    let out = common::scratch("lock-two");
    let spawn = || {
        granite()
            .args(["run", &scen("blocks_shear.toml"), "--out"])
            .arg(&out)
            .args(["--quiet", "--checkpoint-every", "500"])
            .args(longer)
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn")
    };
    let (a, b) = (spawn(), spawn());
    let (a, b) = (a.wait_with_output().expect("a"), b.wait_with_output().expect("b"));
    let errs: Vec<String> = [&a, &b].iter().map(|o| String::from_utf8_lossy(&o.stderr).to_string()).collect();
    let ok = [&a, &b].iter().filter(|o| o.status.success()).count();
    assert_eq!(ok, 1, "exactly one run proceeds: {errs:?}");
    let refused = errs.iter().find(|e| e.contains("another granite run")).expect("the other is refused");
    assert_eq!(refused.trim().lines().count(), 1, "{refused}");
    assert!(
        std::fs::read(out.join("history.csv")).expect("h") == std::fs::read(reference.join("history.csv")).expect("h"),
        "the history of the run that proceeded is whole"
    );
    assert!(leftovers(&out).is_empty(), "{:?}", leftovers(&out));
}

#[test]
fn a_live_lock_refuses_and_a_stale_one_is_taken_over() {
    let out = common::scratch("lock-stale");
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default().trim().to_string();
    // This test process is alive: its lock holds.
    std::fs::write(out.join(".granite.lock"), format!("pid {} host {host}\n", std::process::id())).expect("w");
    let o = granite().args(["run", &scen("cube_tension_rigid.toml"), "--out"]).arg(&out).arg("--quiet").output();
    let o = o.expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains(&format!("pid {}", std::process::id())), "{err}");
    // A pid that does not run: a killed run's lock, taken over with a note.
    std::fs::write(out.join(".granite.lock"), format!("pid 4000000000 host {host}\n")).expect("w");
    let o = granite().args(["run", &scen("cube_tension_rigid.toml"), "--out"]).arg(&out).arg("--quiet").output();
    let o = o.expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("taking over the lock"), "{err}");
    assert!(leftovers(&out).is_empty(), "{:?}", leftovers(&out));
}

fn assert_one_line_failure(o: std::process::Output, words: &str, out: &Path) {
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(err.contains("checkpoint ckpt-") && err.contains(words), "'{words}' in: {err}");
    assert!(!err.contains("18446744073709551615"), "{err}");
    assert!(leftovers(out).is_empty(), "temporary file or lock left: {:?}", leftovers(out));
}

#[test]
fn a_checkpoint_that_cannot_be_written_fails_in_one_line_and_leaves_nothing() {
    // A file-size limit: every write past 200 KiB fails with EFBIG (SIGXFSZ is ignored).
    let out = common::scratch("fsize");
    let cmd = format!(
        "ulimit -f 200; exec '{}' run '{}' --out '{}' --quiet",
        env!("CARGO_BIN_EXE_granite"),
        scen("blocks_shear.toml"),
        out.display()
    );
    let o = Command::new("bash").args(["-c", &cmd]).output().expect("bash");
    assert_one_line_failure(o, "file too large", &out);
    // A full file system, where this machine lets a test mount one (root, tmpfs).
    let full = common::scratch("full");
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=300k", "tmpfs"])
        .arg(&full)
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if !mounted {
        eprintln!("no tmpfs mount here: the full-disk case is covered by the file-size limit only");
        return;
    }
    let o = granite().args(["run", &scen("blocks_shear.toml"), "--out"]).arg(&full).arg("--quiet").output();
    let left = leftovers(&full);
    let _ = Command::new("umount").arg(&full).status();
    let o = o.expect("runs");
    assert!(left.is_empty(), "{left:?}");
    assert_one_line_failure(o, "no space left on device", &full);
    // Field frames on a full disk (issue 36): one line with the system's reason, not HDF5's stack.
    let fields = common::scratch("full-fields");
    let mounted = Command::new("mount").args(["-t", "tmpfs", "-o", "size=300k", "tmpfs"]).arg(&fields).status();
    assert!(mounted.is_ok_and(|s| s.success()), "mounted once, mounts again");
    let o = granite()
        .args(["run", &scen("blocks_shear.toml"), "--out"])
        .arg(&fields)
        .args(["--quiet", "--no-checkpoints", "--fields-every", "50"])
        .output();
    let left = leftovers(&fields);
    let _ = Command::new("umount").arg(&fields).status();
    let o = o.expect("runs");
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(err.contains("no space left on device") && !err.contains("HDF5-DIAG"), "{err}");
    assert!(left.is_empty(), "nothing left behind, no lock: {left:?}");
}

#[test]
fn a_fifo_in_place_of_a_checkpoint_is_refused_without_blocking() {
    let dir = common::scratch("fifo");
    let ck = dir.join("checkpoints");
    std::fs::create_dir_all(&ck).expect("dir");
    let fifo = ck.join("ckpt-000000000300.h5");
    assert!(Command::new("mkfifo").arg(&fifo).status().expect("mkfifo").success());
    let run = |args: &[&str]| {
        let mut child = granite().args(args).stderr(Stdio::piped()).spawn().expect("spawn");
        let start = std::time::Instant::now();
        while child.try_wait().expect("wait").is_none() {
            if start.elapsed().as_secs() > 20 {
                let _ = child.kill();
                panic!("granite {args:?} hangs on a FIFO");
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let o = child.wait_with_output().expect("output");
        (o.status.code(), String::from_utf8_lossy(&o.stderr).to_string())
    };
    let f = fifo.to_str().expect("utf8");
    let d = dir.to_str().expect("utf8");
    let (code, err) = run(&["inspect", f]);
    assert_eq!(code, Some(1));
    assert!(err.contains("not a regular file"), "{err}");
    let s = scen("blocks_shear.toml");
    let (code, err) = run(&["run", &s, "--out", d, "--quiet", "--restart", f]);
    assert_eq!(code, Some(1));
    assert!(err.contains("not a regular file"), "{err}");
    let (code, err) = run(&["run", &s, "--out", d, "--quiet", "--restart", "latest"]);
    assert_eq!(code, Some(1));
    assert!(err.contains("no valid checkpoint"), "{err}");
}

#[test]
fn a_killed_run_leaves_its_history_rows() {
    // The rows of a run killed mid-stage are on disk up to about a second before its death, each whole
    // and the same bits as those of a run that finished.
    let reference = common::scratch("killed-ref");
    let o = granite()
        .args(["run", &scen("blocks_shear.toml"), "--out"])
        .arg(&reference)
        .args(["--quiet", "--no-checkpoints", "--set", "stages.1.steps=4000"])
        .output();
    assert!(o.expect("runs").status.success());
    let want = std::fs::read_to_string(reference.join("history.csv")).expect("history");
    let out = common::scratch("killed");
    let mut child = granite()
        .args(["run", &scen("blocks_shear.toml"), "--out"])
        .arg(&out)
        .args(["--quiet", "--no-checkpoints", "--set", "stages.1.steps=100000000"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    let path = out.join("history.csv");
    let start = std::time::Instant::now();
    while std::fs::read_to_string(&path).map(|h| h.lines().count()).unwrap_or(0) < 40 {
        assert!(start.elapsed().as_secs() < 60, "no history rows after 60 s");
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    child.kill().expect("kill");
    let _ = child.wait();
    let got = std::fs::read_to_string(&path).expect("history");
    assert!(got.ends_with('\n'), "the last row is whole: {:?}", got.lines().last());
    let rows: Vec<&str> = got.lines().collect();
    assert!(rows.len() >= 40, "{} lines", rows.len());
    // The rows both have, i.e. those before the reference run's final one.
    let common_rows: Vec<&str> = want.lines().collect();
    let n = rows.len().min(common_rows.len() - 1);
    assert_eq!(rows[..n], common_rows[..n]);
}
