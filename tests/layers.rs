//! The layering of `src/` (ARCHITECTURE.md, "Layers"): every `crate::` path a folder names must lead to
//! a folder below it, so no lower layer imports an upper one and no two folders import each other.
//!
//! Run alone with `cargo test --test layers`; it prints the folder graph it found. A new edge that
//! breaks the order fails here with the file and line that made it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Each folder (a top-level module of the library) and the folders it may import, lowest first.
/// `bin` is the command line, above everything.
const LAYERS: &[(&str, &[&str])] = &[
    ("error", &[]),
    ("laws", &["error"]),
    ("scenario", &["laws", "error"]),
    ("model", &["scenario", "laws", "error"]),
    ("domain", &["model", "scenario", "laws", "error"]),
    ("physics", &["domain", "model", "scenario", "laws", "error"]),
    ("io", &["physics", "domain", "model", "scenario", "laws", "error"]),
    ("run", &["io", "physics", "domain", "model", "scenario", "laws", "error"]),
    ("validate", &["run", "io", "physics", "domain", "model", "scenario", "laws", "error"]),
    ("bench", &["run", "io", "physics", "domain", "model", "scenario", "laws", "error"]),
];

/// Names at the crate root that stand for a folder: the column macros are `domain`'s, `Result` and
/// `Error` and `Failure` are `error`'s.
fn folder_of_root_name(name: &str) -> &str {
    match name {
        "column_set" | "column_sets" | "column_set_mut" => "domain",
        "Result" | "Error" | "Failure" => "error",
        other => other,
    }
}

/// The text without `//` comments (doc comments may name any layer) and without string literals.
fn code_only(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let b = text.as_bytes();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i] == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                if b[i] == b'\\' {
                    i += 1;
                }
                if b[i] == b'\n' {
                    out.push('\n');
                }
                i += 1;
            }
            i += 1;
            out.push_str("\"\"");
        } else if b[i] == b'\'' && b.get(i + 2) == Some(&b'\'') {
            // A character literal such as '"'.
            out.push_str("' '");
            i += 3;
        } else {
            out.push(b[i] as char);
            i += 1;
        }
    }
    out
}

/// The first path segments after each `crate::` (the top-level names of a `crate::{a, b::c}` group),
/// with the line they are on.
fn crate_paths(code: &str) -> Vec<(String, usize)> {
    let mut out = Vec::new();
    let mut rest = code;
    let mut offset = 0;
    while let Some(k) = rest.find("crate::") {
        let at = offset + k;
        let line = code[..at].matches('\n').count() + 1;
        let after = &code[at + 7..];
        if let Some(group) = after.strip_prefix('{') {
            let (mut depth, mut cur, mut names) = (0usize, String::new(), Vec::new());
            for ch in group.chars() {
                match ch {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => names.push(std::mem::take(&mut cur)),
                    _ => {}
                }
                if depth == 0 && ch != ',' && ch != '}' {
                    cur.push(ch);
                }
            }
            names.push(cur);
            for n in names {
                let first: String = n.trim().chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
                if !first.is_empty() {
                    out.push((first, line));
                }
            }
        } else {
            let first: String = after.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
            out.push((first, line));
        }
        rest = &code[at + 7..];
        offset = at + 7;
    }
    out
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir).expect("src readable").flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn no_folder_imports_one_above_it() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let layers: BTreeMap<&str, BTreeSet<&str>> =
        LAYERS.iter().map(|(f, below)| (*f, below.iter().copied().collect())).collect();
    let mut graph: BTreeMap<(String, String), usize> = BTreeMap::new();
    let mut bad = Vec::new();
    for file in &files {
        let rel = file.strip_prefix(&src).expect("under src");
        let first = rel.components().next().expect("a component").as_os_str().to_string_lossy().to_string();
        let folder = first.trim_end_matches(".rs").to_string();
        if folder == "lib" {
            continue;
        }
        let text = std::fs::read_to_string(file).expect("readable");
        for (name, line) in crate_paths(&code_only(&text)) {
            let target = folder_of_root_name(&name).to_string();
            if target == folder {
                continue;
            }
            *graph.entry((folder.clone(), target.clone())).or_default() += 1;
            if folder == "bin" {
                continue;
            }
            match layers.get(folder.as_str()) {
                Some(below) if below.contains(target.as_str()) => {}
                Some(_) if !layers.contains_key(target.as_str()) => {
                    bad.push(format!("{}:{line}: crate::{name} is no folder of the layer table", rel.display()))
                }
                Some(_) => bad.push(format!("{}:{line}: {folder} may not import {target}", rel.display())),
                None => bad.push(format!("{}: folder {folder} is not in the layer table", rel.display())),
            }
        }
    }
    for ((a, b), n) in &graph {
        println!("{a:>9} -> {b:<9} {n}");
    }
    assert!(bad.is_empty(), "imports against the layering:\n{}", bad.join("\n"));
    // The check sees the edges it is for: run/ imports physics/, and model/ the scenario.
    assert!(graph.contains_key(&("run".into(), "physics".into())));
    assert!(graph.contains_key(&("model".into(), "scenario".into())));
}

#[test]
fn the_path_reader_sees_groups_and_skips_comments() {
    let code = code_only("use crate::{a::b, c, d::{e, f}};\n// crate::zzz\nlet s = \"crate::yyy\"; crate::g::h();");
    let names: Vec<String> = crate_paths(&code).into_iter().map(|(n, _)| n).collect();
    assert_eq!(names, ["a", "c", "d", "g"]);
}
