//! The fuzz tier: seeded mutants of the shipped scenarios through `granite check`, and damaged
//! checkpoints through `granite run --restart`.
//!
//! Scenario mutants must end in exit 0, or exit 2 with one line `error: FILE:LINE:COL: description` (or
//! `--set KEY: description`); never a signal, never exit 1, never longer than the time limit. Damaged
//! checkpoints must be refused in one line (exit 1) or give exactly the answer of the undamaged one.
//! Counts: `FUZZ_COUNT` (default 2000 scenario mutants) and `FUZZ_DAMAGE` (default 400 damaged
//! checkpoints); `FUZZ_SEED` picks another sequence. A nightly run sets `FUZZ_COUNT=100000` (docs/fuzz.md).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Duration;

mod common;

/// A small deterministic generator (SplitMix64): the same seed, the same mutants.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn env_count(name: &str, default: usize) -> usize {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

const VALUES: &[&str] = &[
    "0",
    "-1",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "4294967297",
    "18446744073709551616",
    "1e-300",
    "9.2e18",
    "0.5",
    "\"x\"",
    "[]",
    "{}",
    "true",
    "1e20",
    "-0.0",
    "[1, 2]",
    "1000000000",
];
const EXTRA_BASE: &str = r#"
[[stages]]
name = "weaken"
steps = 20
apply = [{ group = "top", kind = "pressure", value = 1e6, ramp = 10 }]
joints = [{ name = "weak", friction = 5, cohesion = 0 }]
[[history]]
name = "szz"
quantity = "zone_stress"
box = [0, 0, 0, 2, 1.5, 1.5]
component = "von_mises"
[[history]]
name = "R"
quantity = "reaction"
group = "bottom"
component = "z"
[[history]]
name = "p"
quantity = "point_velocity"
point = [1, 0.75, 1.5]
component = "x"
"#;

const BYTES: &[u8] = b"\xff\xfe\x00\x01\x7f\"'[]{}=,.#\n\t\\ ";

/// One mutation of `text`.
fn mutate(text: &str, rng: &mut Rng) -> Vec<u8> {
    let mut b = text.as_bytes().to_vec();
    let lines: Vec<&str> = text.lines().collect();
    if lines.is_empty() {
        // An earlier mutation left nothing (or only a line break): add a byte.
        b.push(BYTES[rng.below(BYTES.len())]);
        return b;
    }
    match rng.below(8) {
        0 | 1 => {
            // Replace a number by an extreme or wrong value.
            let starts: Vec<usize> = (0..b.len())
                .filter(|&i| b[i].is_ascii_digit() && (i == 0 || !b[i - 1].is_ascii_alphanumeric()))
                .collect();
            if let Some(&s) = starts.get(rng.below(starts.len())) {
                let mut e = s;
                while e < b.len() && (b[e].is_ascii_alphanumeric() || b[e] == b'.' || b[e] == b'-' || b[e] == b'+') {
                    e += 1;
                }
                let v = VALUES[rng.below(VALUES.len())];
                b.splice(s..e, v.bytes());
            }
        }
        2 => {
            let at = rng.below(b.len());
            let n = 1 + rng.below(20);
            b.drain(at..(at + n).min(b.len()));
        }
        3 => {
            let at = rng.below(b.len() + 1);
            b.insert(at, BYTES[rng.below(BYTES.len())]);
        }
        4 => {
            let l = rng.below(lines.len());
            let mut out: Vec<&str> = lines.clone();
            out.insert(l, lines[l]);
            b = (out.join("\n") + "\n").into_bytes();
        }
        5 => {
            b.truncate(rng.below(b.len()));
        }
        6 => {
            let (i, j) = (rng.below(lines.len()), rng.below(lines.len()));
            let mut out = lines.clone();
            out.swap(i, j);
            b = (out.join("\n") + "\n").into_bytes();
        }
        _ => {
            // Flip a letter of a key or a name.
            let letters: Vec<usize> = (0..b.len()).filter(|&i| b[i].is_ascii_lowercase()).collect();
            if let Some(&i) = letters.get(rng.below(letters.len())) {
                b[i] = b'a' + (b[i] - b'a' + 1 + rng.below(25) as u8) % 26;
            }
        }
    }
    b
}

/// Runs with a time limit: `None` when it had to be killed.
fn run_limited(cmd: &mut Command, limit: Duration) -> Option<Output> {
    common::run_limited(cmd, limit)
}

#[derive(Default, Debug)]
struct Tally {
    tried: usize,
    accepted: usize,
    refused: usize,
    crashed: Vec<String>,
    hung: Vec<String>,
    bad_message: Vec<String>,
}

/// A refusal's one line: `error: LOCATION: description` with a position or a `--set` key.
fn well_formed(err: &str, file: &Path) -> bool {
    let line = err.trim_end();
    if line.lines().count() != 1 {
        return false;
    }
    let Some(rest) = line.strip_prefix("error: ") else { return false };
    let f = file.display().to_string();
    let positioned = rest
        .strip_prefix(&format!("{f}:"))
        .map(|r| {
            let mut it = r.splitn(3, ':');
            let (l, c, msg) = (it.next(), it.next(), it.next());
            l.is_some_and(|l| l.parse::<usize>().is_ok())
                && c.is_some_and(|c| c.parse::<usize>().is_ok())
                && msg.is_some_and(|m| m.trim().len() > 3)
        })
        .unwrap_or(false);
    let whole_file = rest.strip_prefix(&format!("{f}: ")).is_some_and(|m| m.trim().len() > 3);
    positioned || whole_file
}

#[test]
fn scenario_mutants_are_refused_in_one_positioned_line_or_accepted() {
    let count = env_count("FUZZ_COUNT", 2000);
    let seed = env_count("FUZZ_SEED", 1) as u64;
    let mut bases: Vec<String> =
        ["cube_tension.toml", "cube_tension_rigid.toml", "blocks_shear.toml", "cylinder_cycles.toml"]
            .iter()
            .map(|f| std::fs::read_to_string(common::scenario_path(f)).expect("scenario"))
            .collect();
    // The newer keys too: a ramp, a stage that changes a joint, stress, reaction and point columns.
    bases.push(bases[2].clone() + EXTRA_BASE);
    // Fluid: the PKN (flow, hydro stage, injection, zone and joint regions, fluid histories), coarse.
    let pkn = std::fs::read_to_string(common::scenario_path("pkn.toml")).expect("pkn");
    bases.push(pkn.replace("zone_size = 2.0\n", "zone_size = 8.0\n").replace("zone_size = 1.0 }", "zone_size = 2.0 }"));
    // Fluid heat and cycles: the FTES model (initial stress, fluid temperatures, heat parameters, cycles,
    // phase checkpoints), coarse.
    let ftes = std::fs::read_to_string(common::scenario_path("ftes_50c.toml")).expect("ftes");
    bases.push(
        ftes.replace("zone_size = 0.05\n", "zone_size = 0.125\n").replace("zone_size = 0.025 }", "zone_size = 0.125 }"),
    );
    let dir = common::scratch("fuzz-scenarios");
    let workers = 2;
    let tallies: Vec<Tally> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers)
            .map(|w| {
                let (bases, dir) = (&bases, &dir);
                s.spawn(move || {
                    let mut t = Tally::default();
                    let mut rng = Rng(seed.wrapping_mul(1_000_003).wrapping_add(w as u64));
                    let file = dir.join(format!("mutant-{w}.toml"));
                    for k in 0..count / workers + usize::from(w < count % workers) {
                        let base = &bases[rng.below(bases.len())];
                        let mut text = mutate(base, &mut rng);
                        if rng.below(3) == 0 {
                            text = mutate(&String::from_utf8_lossy(&text), &mut rng);
                        }
                        std::fs::write(&file, &text).expect("write");
                        t.tried += 1;
                        let label = || format!("worker {w} mutant {k}: {}", String::from_utf8_lossy(&text));
                        let out = run_limited(
                            Command::new(env!("CARGO_BIN_EXE_granite")).arg("check").arg(&file),
                            Duration::from_secs(20),
                        );
                        let Some(o) = out else {
                            t.hung.push(label());
                            continue;
                        };
                        let err = String::from_utf8_lossy(&o.stderr).to_string();
                        match o.status.code() {
                            Some(0) => t.accepted += 1,
                            Some(2) if well_formed(&err, &file) => t.refused += 1,
                            Some(2) => t.bad_message.push(format!("{err}\n{}", label())),
                            _ => t.crashed.push(format!("{:?}: {err}\n{}", o.status, label())),
                        }
                    }
                    t
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("worker")).collect()
    });
    let mut all = Tally::default();
    for t in tallies {
        all.tried += t.tried;
        all.accepted += t.accepted;
        all.refused += t.refused;
        all.crashed.extend(t.crashed);
        all.hung.extend(t.hung);
        all.bad_message.extend(t.bad_message);
    }
    eprintln!(
        "scenario mutants: {} tried, {} refused, {} accepted, {} crashed, {} hung, {} badly reported",
        all.tried,
        all.refused,
        all.accepted,
        all.crashed.len(),
        all.hung.len(),
        all.bad_message.len()
    );
    let first = |v: &Vec<String>| v.first().cloned().unwrap_or_default();
    assert!(all.crashed.is_empty(), "crashed: {}", first(&all.crashed));
    assert!(all.hung.is_empty(), "hung: {}", first(&all.hung));
    assert!(all.bad_message.is_empty(), "not one positioned line: {}", first(&all.bad_message));
    assert!(all.refused > all.tried / 4 && all.accepted > 0, "{all:?}");
}

fn state_hash(out: &Path) -> Option<String> {
    let s = std::fs::read_to_string(out.join("summary.json")).ok()?;
    let k = s.find("\"state_hash\": \"")? + 15;
    Some(s[k..k + 16].to_string())
}

#[test]
fn damaged_checkpoints_are_refused_or_give_the_same_answer() {
    let count = env_count("FUZZ_DAMAGE", 400);
    let seed = env_count("FUZZ_SEED", 1) as u64;
    let scen = common::scenario_path("blocks_shear.toml");
    let s = scen.to_str().expect("utf8").to_string();
    let first = common::scratch("fuzz-ck");
    let o = Command::new(env!("CARGO_BIN_EXE_granite"))
        .args(["run", &s, "--out"])
        .arg(&first)
        .args(["--quiet", "--checkpoint-every", "300", "--checkpoint-keep", "10"])
        .output()
        .expect("run");
    assert!(o.status.success());
    let reference = state_hash(&first).expect("hash");
    let good: PathBuf = first.join("checkpoints").join("ckpt-000000000900.h5");
    let bytes = std::fs::read(&good).expect("checkpoint");
    let dir = common::scratch("fuzz-damage");
    let mut rng = Rng(seed ^ 0x5eed);
    let (mut refused, mut same, mut different, mut crashed) = (0, 0, Vec::new(), Vec::new());
    for k in 0..count {
        let mut b = bytes.clone();
        let what = match k % 10 {
            9 => {
                let n = rng.below(b.len());
                b.truncate(n);
                format!("truncated to {n} bytes")
            }
            8 => {
                // A run of bytes overwritten.
                let at = rng.below(b.len() - 64);
                for x in &mut b[at..at + 1 + rng.below(63)] {
                    *x = rng.next() as u8;
                }
                format!("bytes overwritten at {at}")
            }
            _ => {
                let at = rng.below(b.len());
                let bit = rng.below(8);
                b[at] ^= 1 << bit;
                format!("bit {bit} of byte {at} flipped")
            }
        };
        let file = dir.join(format!("damaged-{k}.h5"));
        std::fs::write(&file, &b).expect("write");
        let out = dir.join(format!("out-{k}"));
        let o = run_limited(
            Command::new(env!("CARGO_BIN_EXE_granite"))
                .args(["run", &s, "--out"])
                .arg(&out)
                .args(["--quiet", "--no-checkpoints", "--restart"])
                .arg(&file),
            Duration::from_secs(60),
        );
        let Some(o) = o else {
            crashed.push(format!("{what}: hung"));
            continue;
        };
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        match o.status.code() {
            Some(1) if err.trim().lines().count() == 1 => refused += 1,
            Some(0) if state_hash(&out).as_deref() == Some(reference.as_str()) => same += 1,
            Some(0) => different.push(what),
            _ => crashed.push(format!("{what}: {:?} {err}", o.status)),
        }
        let _ = std::fs::remove_dir_all(&out);
        let _ = std::fs::remove_file(&file);
    }
    eprintln!(
        "damaged checkpoints: {count} tried, {refused} refused, {same} accepted with the same answer, {} accepted \
         with another, {} crashed or hung",
        different.len(),
        crashed.len()
    );
    assert!(different.is_empty(), "accepted and gave another answer: {different:?}");
    assert!(crashed.is_empty(), "{crashed:?}");
    assert!(refused > count / 2, "{refused} of {count} refused");
}
