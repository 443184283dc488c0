//! Records the source commit the binary is built from (`summary.json` `run.source_commit`): the commit
//! checked out in a git working tree at build time, with `-modified` when tracked files differed from it
//! then; nothing outside a git checkout or without git.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let o = Command::new("git").args(args).output().ok()?;
    o.status.success().then(|| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if !std::path::Path::new(".git").exists() {
        return;
    }
    // A new commit moves HEAD or the branch it names, and `git add` rewrites the index.
    println!("cargo:rerun-if-changed=.git/HEAD");
    println!("cargo:rerun-if-changed=.git/index");
    if let Some(r) =
        std::fs::read_to_string(".git/HEAD").ok().and_then(|h| h.strip_prefix("ref: ").map(|r| r.trim().to_string()))
    {
        println!("cargo:rerun-if-changed=.git/{r}");
    }
    if let Some(commit) = git(&["rev-parse", "HEAD"]) {
        let modified = git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
        println!("cargo:rustc-env=GRANITE_SOURCE_COMMIT={commit}{}", if modified { "-modified" } else { "" });
    }
}
