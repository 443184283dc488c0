//! One run per output directory: `DIR/.granite.lock`, created exclusively, holding the process id and
//! host name of the run that owns the directory, removed when the run ends (also on error or panic,
//! through `Drop`). A second run into the same directory is refused with the owner's pid and host. A lock
//! left by a killed run is stale when its host is this one and no process with its pid runs: it is taken
//! over with a note on stderr. A lock from another host is never taken over (the directory may be on a
//! shared file system); remove it by hand if that run is known to be gone.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Name of the lock file in the output directory.
pub const LOCK_FILE: &str = ".granite.lock";

/// An output directory held by this process; released on drop.
#[derive(Debug)]
pub struct DirLock {
    path: PathBuf,
}

fn host() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "unknown-host".into())
}

/// Whether a process with this pid runs on this machine (`/proc`; elsewhere: assume it does).
fn alive(pid: u32) -> bool {
    if !Path::new("/proc/self").exists() {
        return true;
    }
    Path::new(&format!("/proc/{pid}")).exists()
}

impl DirLock {
    /// Takes the lock of `dir` (which must exist).
    pub fn acquire(dir: &Path) -> Result<Self> {
        let path = dir.join(LOCK_FILE);
        let me = format!("pid {} host {}\n", std::process::id(), host());
        // The lock appears whole or not at all: written to a file of this process, then hard-linked to
        // the lock's name (which fails if the lock exists). With a plain exclusive create, a second run
        // could read the lock between its creation and its write, find it empty and take it over.
        let tmp = dir.join(format!("{LOCK_FILE}.{}", std::process::id()));
        let linked = std::fs::File::create(&tmp)
            .and_then(|mut f| f.write_all(me.as_bytes()).and_then(|_| f.sync_all()))
            .map(|_| ());
        for _attempt in 0..3 {
            let attempt = match &linked {
                Ok(()) => std::fs::hard_link(&tmp, &path).map(|_| None),
                // No file of our own (or no hard links here): an exclusive create and write.
                Err(_) => std::fs::OpenOptions::new().write(true).create_new(true).open(&path).map(Some),
            };
            match attempt {
                Ok(file) => {
                    if let Some(mut f) = file {
                        if let Err(e) = f.write_all(me.as_bytes()).and_then(|_| f.sync_all()) {
                            // A full disk: neither our file nor an empty lock is left behind.
                            let _ = std::fs::remove_file(&tmp);
                            let _ = std::fs::remove_file(&path);
                            return Err(Error::io(&path, e));
                        }
                    }
                    let _ = std::fs::remove_file(&tmp);
                    return Ok(DirLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let text = std::fs::read_to_string(&path).unwrap_or_default();
                    let mut words = text.split_whitespace();
                    let (pid, owner_host) = match (words.next(), words.next(), words.next(), words.next()) {
                        (Some("pid"), Some(p), Some("host"), Some(h)) => (p.parse::<u32>().ok(), h.to_string()),
                        _ => (None, String::new()),
                    };
                    let stale = match pid {
                        Some(p) => owner_host == host() && !alive(p),
                        // Unreadable or empty: a run killed between creating and writing the file.
                        None => true,
                    };
                    if !stale {
                        let _ = std::fs::remove_file(&tmp);
                        return Err(Error::Runtime(format!(
                            "{}: another granite run (pid {}, host {owner_host}) is writing into this directory; \
                             wait for it, or choose another --out",
                            dir.display(),
                            pid.map(|p| p.to_string()).unwrap_or_default()
                        )));
                    }
                    eprintln!(
                        "granite: {}: taking over the lock of a run that is gone ({})",
                        dir.display(),
                        text.trim()
                    );
                    let _ = std::fs::remove_file(&path);
                }
                Err(e) => {
                    let _ = std::fs::remove_file(&tmp);
                    return Err(Error::io(&path, e));
                }
            }
        }
        let _ = std::fs::remove_file(&tmp);
        Err(Error::Runtime(format!("{}: could not take the lock {LOCK_FILE}", dir.display())))
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}
