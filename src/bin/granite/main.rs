//! The granite command line: one function per subcommand (`run`, `sweep`, `fos`, `plot`, `validate`,
//! `inspect`, `check`, `bench`); their arguments are in `args.rs`.

mod args;

use args::*;
use clap::Parser;
use granite::run::{CheckpointPolicy, Progress, RunOptions, Simulation};
use granite::scenario;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

fn cores() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// `granite plot DIR`: the run's charts, and its reference's figures and checks when it has one.
fn plot(dir: &std::path::Path, xy: Option<(&str, &str)>) -> granite::Result<()> {
    let (written, checks) = granite::validate::plot_run(dir, xy)?;
    if !checks.is_empty() {
        print!("{}", granite::validate::markdown(&checks));
    }
    let plots = dir.join("plots");
    eprintln!("granite plot: wrote {} figure(s) into {}: {}", written.len(), plots.display(), written.join(", "));
    Ok(())
}

fn fail(e: granite::Error) -> ExitCode {
    fail_on(e, None)
}

/// [`fail`], naming the MPI rank (when there is one) that reports the error.
fn fail_on(e: granite::Error, rank: Option<usize>) -> ExitCode {
    // One write per message: under mpirun every rank's stderr goes through one pipe, and a line
    // written piece by piece interleaves with another rank's.
    let line = match rank {
        // Every rank met it at the same step: rank 0 says it for the job, once.
        Some(0) if e.is_collective() => format!("error: {e}\n"),
        Some(_) if e.is_collective() => String::new(),
        Some(r) => format!("error: rank {r}: {e}\n"),
        None => format!("error: {e}\n"),
    };
    if !line.is_empty() {
        granite::domain::say(&line);
    }
    if e.is_input() {
        ExitCode::from(2)
    } else {
        ExitCode::from(1)
    }
}

/// Prints a benchmark's JSON object, or fails with its error.
fn print_json<T: std::fmt::Display>(r: granite::Result<T>) -> ExitCode {
    match r {
        Ok(v) => {
            println!("{v}");
            ExitCode::SUCCESS
        }
        Err(e) => fail(e),
    }
}

/// `SUB:STEP` of `--inject-panic`.
fn parse_injection(v: &str) -> Result<(usize, u64), String> {
    let bad = || format!("'{v}': expected SUB:STEP, two whole numbers");
    let (a, b) = v.split_once(':').ok_or_else(bad)?;
    Ok((a.trim().parse().map_err(|_| bad())?, b.trim().parse().map_err(|_| bad())?))
}

/// The MPI job this process is part of, when started by an MPI launcher and built with the `mpi`
/// feature (else nothing). MPI is finalised when it is dropped, after the run.
struct MpiJob {
    #[cfg(feature = "mpi")]
    ranks: Option<std::sync::Arc<granite::domain::mpi::MpiRanks>>,
    #[cfg(feature = "mpi")]
    _universe: Option<mpi::environment::Universe>,
}

impl MpiJob {
    fn start() -> Self {
        #[cfg(feature = "mpi")]
        {
            let universe = granite::domain::mpi::init();
            let ranks = universe.as_ref().map(|u| std::sync::Arc::new(granite::domain::mpi::MpiRanks::world(u)));
            Self { ranks, _universe: universe }
        }
        #[cfg(not(feature = "mpi"))]
        {
            // Under mpirun, a build without MPI would run the whole model once per rank, into the same
            // directory: refuse instead.
            if granite::domain::launched_by_mpi() {
                eprintln!(
                    "error: started by an MPI launcher, but this granite was built without MPI: build it with \
                     `cargo build --release --features mpi` (docs: README, `mpirun -np P granite run`)"
                );
                std::process::exit(2);
            }
            Self {}
        }
    }

    fn ranks(&self) -> Option<std::sync::Arc<dyn granite::domain::Ranks>> {
        #[cfg(feature = "mpi")]
        {
            self.ranks.clone().map(|r| r as std::sync::Arc<dyn granite::domain::Ranks>)
        }
        #[cfg(not(feature = "mpi"))]
        None
    }
}

impl Drop for MpiJob {
    fn drop(&mut self) {
        // The reduction's MPI handles go before MPI_Finalize (the universe, dropped after this).
        #[cfg(feature = "mpi")]
        drop(self.ranks.take());
    }
}

fn threads_arg(t: Option<usize>) -> Result<usize, ExitCode> {
    match t {
        Some(0) => {
            eprintln!("error: --threads: must be at least 1 (it is the number of subdomains)");
            Err(ExitCode::from(2))
        }
        Some(n) => Ok(n),
        None => Ok(cores()),
    }
}

/// A file-size limit (`ulimit -f`) makes the kernel send SIGXFSZ, which kills by default; ignored, the
/// write fails with EFBIG instead and the run reports it in one line like a full disk, removing its
/// temporary file.
fn ignore_file_size_signal() {
    // SAFETY: setting a signal to SIG_IGN at start-up, before any thread exists, has no preconditions.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}

/// A closed pipe (`granite check … | head -1`) ends the process quietly, as for other command-line
/// tools, instead of a panic in `println!`.
fn default_pipe_signal() {
    // SAFETY: restoring the default action of SIGPIPE at start-up, before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// Only `granite run` and the step-loop `granite bench` run on MPI ranks. Any other command started by
/// an MPI launcher would run once per rank, each writing the same files: refused (exit 2), naming the
/// command.
fn refuse_serial_command_under_mpi(command: &Command) -> Option<ExitCode> {
    let name = match command {
        Command::Run(_) => return None,
        Command::Bench(b) => {
            if !b.checkpoint && !b.thermal && !b.memory && b.halo_projection.is_empty() {
                return None;
            }
            "bench --checkpoint/--thermal/--memory/--halo-projection"
        }
        Command::Sweep(_) => "sweep",
        Command::Fos(_) => "fos",
        Command::Plot { .. } => "plot",
        Command::Validate(_) => "validate",
        Command::Inspect { .. } => "inspect",
        Command::Check(_) => "check",
    };
    if !granite::domain::launched_by_mpi() {
        return None;
    }
    eprintln!(
        "error: `granite {name}` runs in one process, and an MPI launcher would start it once per rank: run it \
         without mpirun (under mpirun only `granite run` and the step-loop `granite bench` run on ranks)"
    );
    Some(ExitCode::from(2))
}

/// A command-line error in one line (clap's first line, with its tip folded in) and exit code 2; help
/// and version requests print as clap prints them.
fn command_line_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp | ErrorKind::DisplayVersion | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        let _ = e.print();
        return if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
            ExitCode::from(2)
        } else {
            ExitCode::SUCCESS
        };
    }
    let text = e.render().to_string();
    let lines: Vec<&str> = text.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    let first = lines.first().copied().unwrap_or("error: bad command line");
    let tip = lines.iter().find(|l| l.starts_with("tip:")).map(|t| format!(" ({t})")).unwrap_or_default();
    eprintln!("{first}{tip}; see granite --help");
    ExitCode::from(2)
}

fn main() -> ExitCode {
    return_freed_columns();
    ignore_file_size_signal();
    default_pipe_signal();
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => return command_line_error(e),
    };
    if let Some(code) = refuse_serial_command_under_mpi(&cli.command) {
        return code;
    }
    match cli.command {
        Command::Run(args) => run_command(args),
        Command::Sweep(args) => sweep_command(args),
        Command::Fos(args) => fos_command(args),
        Command::Plot { dir, x, y } => match plot(&dir, x.as_deref().zip(y.as_deref())) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => fail(e),
        },
        Command::Validate(args) => validate_command(args),
        Command::Inspect { file } => match granite::io::checkpoint::inspect(&file) {
            Ok(text) => {
                print!("{text}");
                ExitCode::SUCCESS
            }
            Err(e) => fail(e),
        },
        Command::Check(args) => check_command(args),
        Command::Bench(args) => bench_command(args),
    }
}

/// `granite run`.
fn run_command(args: RunArgs) -> ExitCode {
    let RunArgs {
        scenario: path,
        out,
        set,
        threads,
        checkpoint_every,
        checkpoint_keep,
        fields_every,
        no_checkpoints,
        restart,
        restart_force,
        quiet,
        silent,
        inject_panic,
        inject_abort,
    } = args;
    // Under an MPI launcher (feature `mpi`): P ranks × --threads (default 1 per rank)
    // subdomains; rank 0 writes the files and prints, the others print only their errors.
    let mpi = MpiJob::start();
    let ranks = mpi.ranks();
    let rank = ranks.as_ref().map(|r| r.rank());
    let root = rank.is_none_or(|r| r == 0);
    let (quiet, silent) = (quiet || silent || !root, silent || !root);
    let threads = match (threads, &ranks) {
        (None, Some(_)) => 1,
        _ => match threads_arg(threads) {
            Ok(t) => t,
            Err(c) => return c,
        },
    };
    let inject_panic = match inject_panic.as_deref().map(parse_injection) {
        None => None,
        Some(Ok(x)) => Some(x),
        Some(Err(m)) => {
            eprintln!("error: --inject-panic {m}");
            return ExitCode::from(2);
        }
    };
    let mut checkpoints = if no_checkpoints { CheckpointPolicy::none() } else { CheckpointPolicy::default() };
    if let Some(v) = checkpoint_every {
        match CheckpointPolicy::parse_every(&v) {
            Ok((n, t)) => {
                checkpoints.every_steps = n;
                checkpoints.every_seconds = t;
            }
            Err(m) => {
                eprintln!("error: --checkpoint-every {m}");
                return ExitCode::from(2);
            }
        }
    }
    if checkpoint_keep == 0 {
        eprintln!("error: --checkpoint-keep: must be at least 1");
        return ExitCode::from(2);
    }
    checkpoints.keep = checkpoint_keep;
    let mut set = set;
    if let Some(n) = fields_every {
        set.push(format!("output.fields.every={n}"));
    }
    let (sc, src) = match scenario::load(&path, &set) {
        Ok(x) => x,
        // The flag's own value is named as the flag, not as the override it became.
        Err(granite::error::Error::Input { location, message })
            if location.starts_with("--set output.fields.every") =>
        {
            return fail_on(granite::error::Error::Input { location: "--fields-every".into(), message }, rank)
        }
        Err(e) => return fail_on(e, rank),
    };
    if sc.reference.is_some() && !silent {
        // `[reference]` states the closed form's own parameters (an injection rate, a duration): an
        // override of the stages it describes does not change them (issue 36).
        for kv in &set {
            let key = kv.split_once('=').map(|(k, _)| k.trim()).unwrap_or(kv);
            if key.starts_with("stages.") && ["rate", "value", "duration"].iter().any(|w| key.contains(w)) {
                eprintln!(
                    "granite: note: --set {key} changes a stage the scenario's [reference] describes; `plot` and \
                     `validate` compare with [reference] as written (set reference.* to match)"
                );
            }
        }
    }
    let mut sim = match Simulation::new(sc, &src) {
        Ok(s) => s,
        Err(e) => return fail_on(e, rank),
    };
    (sim.inject_panic, sim.inject_abort) = (inject_panic, inject_abort);
    if !silent && rank.is_none_or(|r| r == 0) {
        for w in sim.warnings() {
            eprintln!("{w}");
        }
    }
    let c = sim.counts();
    if !quiet {
        eprintln!(
            "granite: '{}': {} blocks, {} zones, {} gridpoints, {} contacts, {} sub-contacts",
            sim.scenario.name, c.blocks, c.zones, c.gridpoints, c.contacts, c.subcontacts,
        );
    }
    // The progress line redraws itself with '\r': only for a terminal, not a log file or a pipe.
    let progress = if quiet || !std::io::stderr().is_terminal() { Progress::Off } else { Progress::Stderr };
    let command_line = std::env::args().collect();
    let opts = RunOptions {
        progress,
        threads,
        checkpoints,
        restart,
        restart_force,
        command_line,
        ranks,
        announce: !quiet,
        second_round: false,
        limit_warnings: !silent,
        release_zones: true,
    };
    match sim.run_ranked(&out, &opts) {
        Ok(None) => ExitCode::SUCCESS,
        Ok(Some(s)) => {
            if !silent {
                eprintln!(
                    "granite: {} steps (mechanical dt {:.3e} s) on {} subdomain(s){} in {:.2} s; wrote {}/history.csv and summary.json (state_hash {})",
                    s.steps,
                    s.timestep,
                    s.subdomains.count,
                    if s.run.ranks > 1 {
                        format!(" ({} MPI ranks × {} thread(s))", s.run.ranks, s.run.threads)
                    } else {
                        String::new()
                    },
                    s.wall_seconds,
                    out.display(),
                    s.state_hash
                );
            }
            match &s.stopped_at {
                Some(stage) => {
                    if !silent {
                        eprintln!(
                            "granite: stopped after stage '{stage}', which did not reach its ratio within max_steps \
                             (exit code 3)"
                        );
                    }
                    ExitCode::from(3)
                }
                None => ExitCode::SUCCESS,
            }
        }
        Err(e) => fail_on(e, rank),
    }
}

/// `granite fos`.
fn fos_command(args: FosArgs) -> ExitCode {
    let FosArgs { scenario, out, set, threads, tolerance } = args;
    let threads = match threads_arg(threads) {
        Ok(t) => t,
        Err(c) => return c,
    };
    let opts =
        granite::run::fos::FosOptions { scenario, out: out.clone(), sets: set, threads, tolerance, progress: true };
    match granite::run::fos::fos(&opts) {
        Ok(r) => {
            println!(
                "F = {:.4} (equilibrium at {:.4}, none at {:.4}; {} trials; {})",
                r.factor(),
                r.stable,
                r.unstable,
                r.trials.len(),
                out.join("fos.csv").display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => fail(e),
    }
}

/// `granite sweep`.
fn sweep_command(args: SweepArgs) -> ExitCode {
    let SweepArgs { scenario, out, vary, set, threads, stress, strain } = args;
    let threads = match threads_arg(threads) {
        Ok(t) => t,
        Err(c) => return c,
    };
    let (key, values) = match granite::run::sweep::parse_vary(&vary) {
        Ok(kv) => kv,
        Err(m) => {
            eprintln!("error: --vary {m}");
            return ExitCode::from(2);
        }
    };
    let opts = granite::run::sweep::SweepOptions {
        scenario,
        out: out.clone(),
        key,
        values,
        sets: set,
        threads,
        stress,
        strain,
        progress: true,
    };
    match granite::run::sweep::sweep(&opts) {
        Ok(rows) => {
            eprintln!("granite sweep: {} runs; wrote {}", rows.len(), out.join("sweep.csv").display());
            let stopped = rows.iter().filter(|r| !r.stopped_at.is_empty()).count();
            if stopped > 0 {
                eprintln!(
                    "granite sweep: {stopped} run(s) stopped at a stage's step limit (sweep.csv stopped_at; exit code 3)"
                );
                return ExitCode::from(3);
            }
            ExitCode::SUCCESS
        }
        Err(e) => fail(e),
    }
}

/// `granite validate`.
fn validate_command(args: ValidateArgs) -> ExitCode {
    let ValidateArgs { quick, out, doc, scenarios, threads, reuse } = args;
    let threads = match threads_arg(threads) {
        Ok(t) => t,
        Err(c) => return c,
    };
    let out = out.unwrap_or_else(|| PathBuf::from(if quick { "out/validate-quick" } else { "out/validate" }));
    // A full run into the default docs/validation.md also fills README.md's table.
    let readme = (!quick && doc.is_none()).then(|| PathBuf::from("README.md"));
    let doc =
        doc.unwrap_or_else(|| if quick { out.join("validation.md") } else { PathBuf::from("docs/validation.md") });
    let opts = granite::validate::Options {
        scenarios,
        out,
        doc: doc.clone(),
        quick,
        threads,
        reuse,
        readme,
        progress: std::io::stderr().is_terminal(),
    };
    match granite::validate::run(&opts) {
        Ok(checks) => {
            print!("{}", granite::validate::markdown(&checks));
            let failed = checks.iter().filter(|c| !c.pass).count();
            eprintln!("granite validate: {failed} check(s) below their floor; table and figures in {}", doc.display());
            if failed > 0 {
                ExitCode::from(1)
            } else {
                ExitCode::SUCCESS
            }
        }
        Err(e) => fail(e),
    }
}

/// `granite check`.
fn check_command(args: CheckArgs) -> ExitCode {
    let CheckArgs { scenario: path, set } = args;
    let (sc, src) = match scenario::load(&path, &set) {
        Ok(x) => x,
        Err(e) => return fail(e),
    };
    let mut sim = match Simulation::new(sc, &src) {
        Ok(s) => s,
        Err(e) => return fail(e),
    };
    for w in sim.warnings() {
        eprintln!("{w}");
    }
    match sim.report() {
        Ok(lines) => {
            println!("{}: {}", path.display(), lines.join("\n"));
            ExitCode::SUCCESS
        }
        Err(e) => fail(e),
    }
}

/// Fixes glibc's mmap threshold at 1 MiB. By default glibc raises the threshold to the size of each
/// large block freed (up to 32 MiB), after which blocks of that size come from the heap, where a freed
/// one stays resident until everything above it is freed too. A model's columns are such blocks: the
/// initial state freed into the subdomains, the partition's graph, the mesher's temporaries. With the
/// threshold fixed every block of 1 MiB or more is its own mapping, returned to the system when freed:
/// the 1 M-zone reservoir's peak resident memory falls from 412 to about 370 B per zone (issue 32). The
/// step allocates no block that large, so it makes no system calls it did not.
fn return_freed_columns() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only sets an allocator parameter; called before any thread starts.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 20);
    }
}

/// `granite bench`.
fn bench_command(args: BenchArgs) -> ExitCode {
    let BenchArgs {
        zones,
        steps,
        threads,
        halo_projection,
        checkpoint,
        thermal,
        memory,
        scenario,
        set,
        second_round,
        single_block,
        large_strain,
        ghost_zones,
    } = args;
    if memory {
        let threads = match threads_arg(threads) {
            Ok(t) => t,
            Err(c) => return c,
        };
        let file = match &scenario {
            Some(path) => match scenario::load(path, &set) {
                Ok(loaded) => Some(loaded),
                Err(e) => return fail(e),
            },
            None => None,
        };
        return print_json(granite::bench::memory_bench(zones, threads, file));
    }
    if thermal {
        return print_json(granite::bench::thermal_bench(zones, steps));
    }
    if checkpoint {
        return print_json(granite::bench::checkpoint_bench(zones));
    }
    if !halo_projection.is_empty() {
        if halo_projection.contains(&0) {
            eprintln!("error: --halo-projection: subdomain counts must be at least 1");
            return ExitCode::from(2);
        }
        return match granite::bench::halo_projection(zones, &halo_projection) {
            Ok(rows) => {
                for r in rows {
                    println!("{r}");
                }
                ExitCode::SUCCESS
            }
            Err(e) => fail(e),
        };
    }
    // Under an MPI launcher: the same run on every rank, `--threads` (default 1) per rank.
    let mpi = MpiJob::start();
    let ranks = mpi.ranks();
    let threads = match (threads, &ranks) {
        (None, Some(_)) => 1,
        _ => match threads_arg(threads) {
            Ok(t) => t,
            Err(c) => return c,
        },
    };
    let assembly = if single_block { granite::bench::Assembly::SingleBlock } else { granite::bench::Assembly::Blocks };
    let mut sets = Vec::new();
    if large_strain {
        sets.push("mechanics.large_strain=true".to_string());
    }
    if let Some(g) = ghost_zones {
        sets.push(format!("mechanics.ghost_zones={g}"));
    }
    match granite::bench::run_ranked(zones, steps, threads, ranks, second_round, assembly, &sets) {
        Ok(Some(r)) => {
            println!("{}", serde_json::to_string(&r).unwrap_or_default());
            ExitCode::SUCCESS
        }
        Ok(None) => ExitCode::SUCCESS,
        Err(e) => fail(e),
    }
}
