//! Trust at the edges (issue 36), each surface tried as a hostile user would: nothing a file holds crashes
//! `plot` or `inspect`; nothing that is not a regular file is opened (a FIFO would hang the command); a
//! damaged history is never continued silently after a restart; `sweep` checks every value first and never
//! runs two values in one directory; arrays have exactly their length; a command-line value is named as
//! the flag or `--set` that gave it, on one line. The counts of cases per surface are printed
//! (`--nocapture`) and recorded in docs/fuzz.md.

mod common;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

/// Runs granite with `args` under a time limit: `None` when it had to be killed (a hang).
fn granite_limited(args: &[&str], limit: Duration) -> Option<Output> {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_granite"));
    cmd.current_dir(env!("CARGO_MANIFEST_DIR")).args(args);
    common::run_limited(&mut cmd, limit)
}

/// What became of one case.
#[derive(Debug, PartialEq)]
enum Outcome {
    /// Exit 0.
    Ok,
    /// Exit 1 or 2 with exactly one line `error: …`.
    Refused,
    /// A signal, a panic, another exit code, or a refusal that is not one line.
    Crashed(String),
    /// Killed at the time limit.
    Hung,
}

fn outcome(o: Option<Output>) -> Outcome {
    let Some(o) = o else { return Outcome::Hung };
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    if err.contains("panicked") {
        return Outcome::Crashed(err);
    }
    match o.status.code() {
        Some(0) => Outcome::Ok,
        Some(1 | 2) => {
            let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error: ")).collect();
            if errors.len() == 1 && errors[0].len() > 12 {
                Outcome::Refused
            } else {
                Outcome::Crashed(format!("exit {:?}, not one error line: {err}", o.status.code()))
            }
        }
        c => Outcome::Crashed(format!("exit {c:?} (a signal when None): {err}")),
    }
}

/// Cases per surface: tried, accepted, refused; crashes and hangs fail the test.
#[derive(Default)]
struct Tally {
    tried: usize,
    ok: usize,
    refused: usize,
    bad: Vec<String>,
}

impl Tally {
    fn add(&mut self, what: &str, o: Outcome) {
        self.tried += 1;
        match o {
            Outcome::Ok => self.ok += 1,
            Outcome::Refused => self.refused += 1,
            Outcome::Crashed(e) => self.bad.push(format!("{what}: crashed: {e}")),
            Outcome::Hung => self.bad.push(format!("{what}: hung")),
        }
    }
    fn report(&self, surface: &str) {
        eprintln!(
            "{surface}: {} cases, {} accepted, {} refused in one line, {} crashed or hung",
            self.tried,
            self.ok,
            self.refused,
            self.bad.len()
        );
        assert!(self.bad.is_empty(), "{surface}:\n{}", self.bad.join("\n"));
    }
}

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf8 path")
}

/// A finished run of `conduction_step.toml` (history, scenario, summary, checkpoints) in `name`.
fn small_run(name: &str) -> PathBuf {
    small_run_with(name, &[])
}

/// [`small_run`] with more arguments.
fn small_run_with(name: &str, extra: &[&str]) -> PathBuf {
    let out = common::scratch(name);
    let scenario = common::scenario_path("conduction_step.toml");
    let mut args = vec!["run", s(&scenario), "--out", s(&out), "--quiet"];
    args.extend_from_slice(extra);
    let o = granite_limited(&args, Duration::from_secs(60));
    assert_eq!(outcome(o), Outcome::Ok, "the base run");
    out
}

fn mkfifo(path: &Path) {
    let _ = std::fs::remove_file(path);
    let st = Command::new("mkfifo").arg(path).status().expect("mkfifo");
    assert!(st.success(), "mkfifo {}", path.display());
}

/// `granite plot` on damaged histories, profiles and fracture profiles: drawn (bad rows skipped, with a
/// note) or refused in one line, never a panic (issue 36 item 3: `src/io/plot.rs:210: index out of
/// bounds` on a ragged row), and a million rows drawn in bounded time.
#[test]
fn plot_survives_damaged_outputs() {
    let base = small_run("edges-plot-base");
    let hist = std::fs::read_to_string(base.join("history.csv")).expect("history");
    let lines: Vec<&str> = hist.lines().collect();
    let (head, body) = (lines[0], &lines[1..]);
    let width = head.split(',').count();
    let mut cases: Vec<(String, String, &str)> = Vec::new();
    let cut = |frac: f64| hist[..(hist.len() as f64 * frac) as usize].to_string();
    cases.push(("cut mid-line at 30 %".into(), cut(0.3), "history.csv"));
    cases.push(("cut mid-line at the end".into(), hist[..hist.len() - 3].to_string(), "history.csv"));
    cases.push(("header only".into(), format!("{head}\n"), "history.csv"));
    cases.push(("empty".into(), String::new(), "history.csv"));
    for v in ["NaN", "inf", "-inf", "1e308", "-1e308", "1.7976931348623157e308", "x"] {
        let mut rows: Vec<String> = body.iter().map(|r| r.to_string()).collect();
        for r in rows.iter_mut().step_by(3) {
            let mut f: Vec<&str> = r.split(',').collect();
            let k = f.len() - 1;
            f[k] = v;
            *r = f.join(",");
        }
        cases.push((format!("{v} in a column"), format!("{head}\n{}\n", rows.join("\n")), "history.csv"));
    }
    let equal: Vec<String> = body
        .iter()
        .map(|r| {
            let mut f: Vec<&str> = r.split(',').collect();
            f[1] = "5";
            f.join(",")
        })
        .collect();
    cases.push(("all times equal".into(), format!("{head}\n{}\n", equal.join("\n")), "history.csv"));
    let mut ragged: Vec<String> = body.iter().map(|r| r.to_string()).collect();
    ragged[2] = ragged[2].split(',').take(width - 2).collect::<Vec<_>>().join(",");
    ragged[4].push_str(",1,2,3");
    cases.push(("ragged rows".into(), format!("{head}\n{}\n", ragged.join("\n")), "history.csv"));
    let mut million = String::with_capacity(60_000_000);
    million.push_str(head);
    million.push('\n');
    for i in 0..1_000_000u64 {
        let mut row = format!("{i},{},heat", i as f64 * 0.5);
        for c in 3..width {
            row.push_str(&format!(",{}", 300.0 + ((i * c as u64) % 1000) as f64 * 1e-3));
        }
        million.push_str(&row);
        million.push('\n');
    }
    cases.push(("a million rows".into(), million, "history.csv"));
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for _ in 0..6 {
        let n = 1 + rng.below(400);
        let junk: String = (0..n).map(|_| char::from(b" ,\n0123456789.e-+naix"[rng.below(20)])).collect();
        cases.push(("garbage profile.csv".into(), format!("r,T,sigma_r\n{junk}"), "profile.csv"));
        cases.push(("garbage fracture.csv".into(), format!("s,width,pressure\n{junk}"), "fracture.csv"));
    }
    cases.push(("ragged fracture.csv".into(), "s,width\n0,1\n0.1\n0.2,3,4\n".into(), "fracture.csv"));
    for _ in 0..40 {
        // Seeded byte damage of the history.
        let mut b = hist.clone().into_bytes();
        for _ in 0..1 + rng.below(5) {
            let at = rng.below(b.len());
            match rng.below(3) {
                0 => {
                    b.remove(at);
                }
                1 => b.insert(at, b",\n.-e9x"[rng.below(7)]),
                _ => b.truncate(at.max(1)),
            }
        }
        cases.push(("seeded damage".into(), String::from_utf8_lossy(&b).to_string(), "history.csv"));
    }
    let mut tally = Tally::default();
    let mut million_seconds = 0.0;
    for (i, (what, text, file)) in cases.iter().enumerate() {
        let dir = common::scratch(&format!("edges-plot-{i}"));
        for f in ["history.csv", "scenario.toml", "summary.json"] {
            std::fs::copy(base.join(f), dir.join(f)).expect("copy");
        }
        std::fs::write(dir.join(file), text).expect("write");
        let t0 = Instant::now();
        let o = outcome(granite_limited(&["plot", s(&dir)], Duration::from_secs(120)));
        if what == "a million rows" {
            million_seconds = t0.elapsed().as_secs_f64();
            assert_eq!(o, Outcome::Ok, "a million rows are drawn");
        }
        if (what.contains("in a column") && !what.starts_with("x ")) || what == "all times equal" {
            // Numbers, however extreme: drawn (a ragged or non-numeric row is skipped in the charts and
            // refused, in one line, by the reference's evaluation, which reads only intact histories).
            assert_eq!(o, Outcome::Ok, "{what}: drawn");
        }
        tally.add(what, o);
    }
    eprintln!("plot: a million rows in {million_seconds:.1} s");
    tally.report("plot");
}

/// `granite inspect` on a checkpoint with bits flipped at seeded places: the facts and "all checksums
/// verified", or refused in one line — never a segfault (issue 36 item 1: exit 139 on a file that `run
/// --restart` accepts), and no hang.
#[test]
fn inspect_survives_flipped_bits() {
    let base = small_run("edges-inspect-base");
    let ck = granite::io::checkpoint::latest(&base.join("checkpoints")).expect("a checkpoint");
    let bytes = std::fs::read(&ck).expect("checkpoint");
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let mut tally = Tally::default();
    let dir = common::scratch("edges-inspect");
    let clean = outcome(granite_limited(&["inspect", s(&ck)], Duration::from_secs(30)));
    assert_eq!(clean, Outcome::Ok, "the undamaged file");
    let count = std::env::var("EDGES_FLIPS").ok().and_then(|v| v.parse().ok()).unwrap_or(300usize);
    for i in 0..count {
        let mut b = bytes.clone();
        // Half the flips in the first 8 KiB (superblock, object headers, attributes), half anywhere.
        let at = if i % 2 == 0 { rng.below(8192.min(b.len())) } else { rng.below(b.len()) };
        b[at] ^= 1 << rng.below(8);
        let path = dir.join(format!("flip-{i}.h5"));
        std::fs::write(&path, &b).expect("write");
        tally.add(&format!("byte {at}"), outcome(granite_limited(&["inspect", s(&path)], Duration::from_secs(30))));
        let _ = std::fs::remove_file(&path);
    }
    tally.report("inspect");
}

/// Anything that is not a regular file is refused before it is opened (issue 36 item 2): a FIFO as the
/// scenario of `check` and `run`, as `history.csv` under `plot`, in place of an output of `run`, and as a
/// checkpoint of `inspect` — each refused in one line well inside the limit, where it used to hang.
#[test]
fn fifos_and_directories_are_refused_not_opened() {
    let dir = common::scratch("edges-fifo");
    let fifo = dir.join("f.toml");
    mkfifo(&fifo);
    let mut tally = Tally::default();
    let limit = Duration::from_secs(20);
    for args in [vec!["check", s(&fifo)], vec!["run", s(&fifo), "--out", s(&dir.join("o"))]] {
        let o = outcome(granite_limited(&args, limit));
        assert_eq!(o, Outcome::Refused, "{args:?}");
        tally.add(&format!("{args:?}"), o);
    }
    let o = outcome(granite_limited(&["check", s(&dir)], limit));
    assert_eq!(o, Outcome::Refused, "a directory as the scenario");
    tally.add("directory", o);
    let base = small_run("edges-fifo-base");
    let plot_dir = common::scratch("edges-fifo-plot");
    mkfifo(&plot_dir.join("history.csv"));
    let o = outcome(granite_limited(&["plot", s(&plot_dir)], limit));
    assert_eq!(o, Outcome::Refused, "plot of a FIFO history");
    tally.add("plot", o);
    for file in ["history.csv", "scenario.toml", "summary.json"] {
        let out = common::scratch(&format!("edges-fifo-out-{file}"));
        mkfifo(&out.join(file));
        let scenario = common::scenario_path("conduction_step.toml");
        let o = outcome(granite_limited(&["run", s(&scenario), "--out", s(&out), "--quiet"], limit));
        assert_eq!(o, Outcome::Refused, "run with a FIFO as its {file}");
        tally.add(file, o);
    }
    let ck = dir.join("ck.h5");
    mkfifo(&ck);
    let o = outcome(granite_limited(&["inspect", s(&ck)], limit));
    assert_eq!(o, Outcome::Refused, "inspect of a FIFO");
    tally.add("inspect", o);
    let restart = common::scratch("edges-fifo-restart");
    for f in ["history.csv", "scenario.toml"] {
        std::fs::copy(base.join(f), restart.join(f)).expect("copy");
    }
    let o = outcome(granite_limited(
        &[
            "run",
            s(&common::scenario_path("conduction_step.toml")),
            "--out",
            s(&restart),
            "--restart",
            s(&ck),
            "--quiet",
        ],
        limit,
    ));
    assert_eq!(o, Outcome::Refused, "restart from a FIFO");
    tally.add("restart", o);
    tally.report("special files");
}

/// `--restart latest` after `history.csv` was damaged before the checkpoint's step (issue 36 item 5):
/// never "continued" with rows missing. The old file is kept as `history.csv.damaged`, a new history
/// starts at the checkpoint, stderr and `summary.json` say so; an intact history is continued with every
/// row up to the checkpoint.
#[test]
fn a_damaged_history_is_not_continued_after_a_restart() {
    let scenario = common::scenario_path("conduction_step.toml");
    let first = small_run_with("edges-hist-first", &["--checkpoint-every", "250", "--checkpoint-keep", "10"]);
    let full = std::fs::read_to_string(first.join("history.csv")).expect("history");
    let ck = granite::io::checkpoint::list(&first.join("checkpoints")).expect("list");
    let ck = ck.iter().find(|c| c.display().to_string().contains("ckpt-000000000250")).expect("step 250").clone();
    let at = granite::io::checkpoint::read(&ck).expect("reads").state.step;
    let lines: Vec<&str> = full.lines().collect();
    let upto: Vec<&str> = lines
        .iter()
        .copied()
        .take_while(|l| l.split(',').next().and_then(|v| v.parse::<u64>().ok()).is_none_or(|v| v <= at))
        .collect();
    assert!(upto.len() > 3, "the checkpoint has rows before it");
    let without = |k: usize| {
        let mut v = lines.clone();
        v.remove(k);
        v.join("\n") + "\n"
    };
    let cases = [
        ("intact", full.clone(), true),
        ("cut at 30 %", full[..full.len() * 3 / 10].to_string(), false),
        ("the checkpoint's row removed", without(upto.len() - 1), false),
        ("a row in the middle removed", without(2), false),
        ("header only", format!("{}\n", lines[0]), false),
    ];
    for (what, text, continued) in cases {
        let out = common::scratch(&format!("edges-hist-{}", what.replace(' ', "-")));
        std::fs::write(out.join("history.csv"), &text).expect("write");
        std::fs::write(out.join("scenario.toml"), std::fs::read(first.join("scenario.toml")).expect("s")).expect("w");
        let o = granite_limited(
            &["run", s(&scenario), "--out", s(&out), "--restart", s(&ck), "--quiet"],
            Duration::from_secs(60),
        )
        .expect("no hang");
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(0), "{what}: {err}");
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("summary")).expect("json");
        let history = summary["run"]["restart"]["history"].as_str().expect("history record").to_string();
        let now = std::fs::read_to_string(out.join("history.csv")).expect("history");
        if continued {
            assert_eq!(history, "continued", "{what}");
            assert_eq!(now, full, "{what}: every row, the same bytes as the uninterrupted run");
        } else {
            assert!(history.contains("damaged") && err.contains("history.csv.damaged"), "{what}: {history} / {err}");
            let aside = std::fs::read_to_string(out.join("history.csv.damaged")).expect("kept aside");
            assert_eq!(aside, text, "{what}: the damaged file kept whole");
            let first_row = now.lines().nth(1).expect("rows after the checkpoint");
            let step: u64 = first_row.split(',').next().and_then(|v| v.parse().ok()).expect("step");
            assert!(step > at, "{what}: the new history starts after the checkpoint (step {step}, checkpoint {at})");
        }
    }
}

/// `granite sweep` (issue 36 item 6): a bad value anywhere in the list is refused before the first run,
/// and two values that would share a directory are refused instead of overwriting each other.
#[test]
fn sweep_checks_every_value_first_and_refuses_colliding_directories() {
    let scenario = common::scenario_path("conduction_step.toml");
    for (vary, expect) in [
        ("rock.conductivity=2.5,3,bogus", "rock.conductivity"),
        ("name=a b,a_b", "would both run in"),
        ("rock.conductivity=1,-1", "conductivity"),
    ] {
        let out = common::scratch(&format!("edges-sweep-{}", vary.len()));
        let t0 = Instant::now();
        let o = granite_limited(&["sweep", s(&scenario), "--out", s(&out), "--vary", vary], Duration::from_secs(60))
            .expect("no hang");
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(2), "{vary}: {err}");
        assert!(err.contains(expect), "{vary}: {err}");
        assert!(!out.join("sweep.csv").exists(), "{vary}: nothing ran ({:.1} s)", t0.elapsed().as_secs_f64());
        let runs = std::fs::read_dir(&out).map(|d| d.count()).unwrap_or(0);
        assert_eq!(runs, 0, "{vary}: no run directory was made");
    }
}

/// Arrays have exactly their length (issue 36 item 7), and a value from the command line is named as
/// the flag or `--set` that gave it, on one line (items 8 and 10).
#[test]
fn arrays_and_command_line_values_are_named_where_they_came_from() {
    let scenario = common::scenario_path("blocks_shear.toml");
    let sc = s(&scenario);
    let check = |args: &[&str]| {
        let mut a = vec!["check", sc];
        a.extend_from_slice(args);
        let o = granite_limited(&a, Duration::from_secs(60)).expect("no hang");
        (o.status.code(), String::from_utf8_lossy(&o.stderr).to_string())
    };
    for (set, expect) in [
        ("model.gravity=[0,0,-9.81,5]", "--set model.gravity=[0,0,-9.81,5]"),
        ("model.gravity=[0,-9.81]", "--set model.gravity=[0,-9.81]"),
        ("model.initial_stress=[1,2,3,4,5,6,7,8]", "--set model.initial_stress"),
    ] {
        let (code, err) = check(&["--set", set]);
        assert_eq!(code, Some(2), "{set}: {err}");
        assert!(err.starts_with(&format!("error: {expect}")) && err.trim_end().lines().count() == 1, "{set}: {err}");
        assert!(err.contains("exactly"), "{set}: says the length: {err}");
    }
    let (code, err) = check(&["--set", "rock.young=5e-324"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.starts_with("error: --set rock.young: young must be in"), "a subnormal modulus, named: {err}");
    let (code, err) = check(&["--set", "model.zone_size=\n0.1x"]);
    assert_eq!(code, Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "a newline in a value stays on one line: {err}");
    assert!(err.contains("\\n"), "{err}");
    let run = |args: &[&str]| {
        let out = common::scratch("edges-flags");
        let mut a = vec!["run", sc, "--out", s(&out)];
        a.extend_from_slice(args);
        let o = granite_limited(&a, Duration::from_secs(60)).expect("no hang");
        (o.status.code(), String::from_utf8_lossy(&o.stderr).to_string())
    };
    let (code, err) = run(&["--fields-every", "18446744073709551615"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.starts_with("error: --fields-every"), "named as the flag: {err}");
    for bad in [&["--fields-every", "-1"][..], &["--threads", "x"][..], &["--bogus"][..]] {
        let (code, err) = run(bad);
        assert_eq!(code, Some(2), "{bad:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{bad:?}: one line: {err}");
        assert!(err.starts_with("error: "), "{bad:?}: {err}");
    }
    // In a file, the over-long array is found at its line.
    let text = std::fs::read_to_string(&scenario).expect("scenario").replacen(
        "[model]",
        "[model]\ngravity = [0, 0, -9.81, 1]",
        1,
    );
    let file = common::scratch("edges-array").join("long.toml");
    std::fs::write(&file, text).expect("write");
    let o = granite_limited(&["check", s(&file)], Duration::from_secs(60)).expect("no hang");
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{err}");
    let line =
        std::fs::read_to_string(&file).expect("read").lines().position(|l| l.starts_with("gravity")).expect("line") + 1;
    assert!(err.contains(&format!("long.toml:{line}:")), "at the gravity line {line}: {err}");
}

/// An override of a stage that the scenario's `[reference]` describes says that `plot` and `validate`
/// compare with the reference as written (issue 36 item 10: a changed injection rate was compared with the
/// old one in silence).
#[test]
fn an_override_under_a_reference_is_noted() {
    let out = common::scratch("edges-reference-note");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_granite"));
    cmd.current_dir(env!("CARGO_MANIFEST_DIR")).args([
        "run",
        s(&common::scenario_path("conduction_step.toml")),
        "--out",
        s(&out),
        "--quiet",
        "--set",
        "stages.0.duration=2000",
    ]);
    let o = common::run_limited(&mut cmd, Duration::from_secs(60)).expect("no hang");
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains("note: --set stages.0.duration changes a stage the scenario's [reference] describes"),
        "{err}"
    );
}

/// A checkpoint's ratio is the one sampled every 10 steps of the stage, whatever `record_every` (issue 36
/// item 10: it was a record step's ratio, or NaN between them).
#[test]
fn a_checkpoints_ratio_does_not_depend_on_record_every() {
    let scenario = common::scenario_path("blocks_shear.toml");
    let ratios: Vec<(u64, f64)> = ["7", "500"]
        .iter()
        .map(|every| {
            let out = common::scratch(&format!("edges-ratio-{every}"));
            let set = format!("stages.0.record_every={every}");
            let o = granite_limited(
                &[
                    "run",
                    s(&scenario),
                    "--out",
                    s(&out),
                    "--quiet",
                    "--set",
                    &set,
                    "--checkpoint-every",
                    "35",
                    "--checkpoint-keep",
                    "1000",
                ],
                Duration::from_secs(120),
            );
            assert_eq!(outcome(o), Outcome::Ok, "record_every = {every}");
            let list = granite::io::checkpoint::list(&out.join("checkpoints")).expect("checkpoints");
            let first = list.iter().find(|p| p.display().to_string().contains("ckpt-000000000035")).expect("step 35");
            let ck = granite::io::checkpoint::read(first).expect("reads");
            (ck.state.step, ck.ratio)
        })
        .collect();
    eprintln!("checkpoint ratios: {ratios:?}");
    assert!(ratios[0].1.is_finite(), "a sampled ratio, not NaN: {ratios:?}");
    assert_eq!(ratios[0].0, ratios[1].0);
    assert_eq!(ratios[0].1.to_bits(), ratios[1].1.to_bits(), "the same ratio whatever record_every");
}
