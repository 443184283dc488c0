//! The command line's arguments: the subcommands and their options (clap). What each does is in
//! `main.rs`, one function per subcommand.

use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "granite",
    version,
    about = "Thermo-hydro-mechanical distinct element simulator for fractured crystalline rock"
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Subcommand)]
pub(crate) enum Command {
    /// Run a scenario: writes DIR/history.csv and DIR/summary.json.
    Run(RunArgs),
    /// Run a scenario once per value of one key and summarise the stress–strain curves in DIR/sweep.csv
    /// (value, peak stress, strain at peak, post-peak slope, failure counts; see `granite::run::sweep`).
    Sweep(SweepArgs),
    /// The factor of safety by strength reduction: tan φ, c and f_t of every joint divided by F, the
    /// schedule run for each trial F, bracketed and bisected to the F at which the stages run `until =
    /// "equilibrium"` stop reaching it (see `granite::run::fos`); trials in DIR/F=<F>/, DIR/fos.csv.
    Fos(FosArgs),
    /// Write PNG charts of a run directory into DIR/plots/: every history column against time,
    /// profile.csv and fracture.csv, and the closed form overlaid when the scenario is a reference problem.
    Plot {
        /// A run's output directory.
        dir: PathBuf,
        /// With --y: draw this history column on the x axis (e.g. a strain or a displacement column;
        /// `step` and `time` too) into DIR/plots/xy-<Y>-vs-<X>.png, besides the usual figures.
        #[arg(long, requires = "y")]
        x: Option<String>,
        /// With --x: the history column on the y axis (e.g. a stress or a reaction column).
        #[arg(long, requires = "x")]
        y: Option<String>,
    },
    /// Run every reference problem, print the table (problem, metric, granite, reference, floor, pass),
    /// write it with figures to docs/validation.md; exit 1 if any floor fails.
    Validate(ValidateArgs),
    /// Print the metadata and dataset sizes of a checkpoint (and verify its checksums).
    Inspect {
        /// Checkpoint file.
        file: PathBuf,
    },
    /// Validate a scenario (and build its model) without stepping.
    Check(CheckArgs),
    /// Time the step loop on a generated assembly; prints one JSON object.
    Bench(BenchArgs),
}

/// The options of `granite run`.
#[derive(clap::Args)]
pub(crate) struct RunArgs {
    /// Scenario file (TOML).
    pub(crate) scenario: PathBuf,
    /// Output directory (created if missing).
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Override a scenario value by its dotted TOML path, e.g. joints.0.tension=5e6 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub(crate) set: Vec<String>,
    /// Subdomains, one thread each (default: the number of cores). More than the model can hold
    /// are clamped to its zones + rigid blocks; summary.json reports both numbers.
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// Also write a checkpoint every N steps (`500`) or every T wall seconds (`30s`); checkpoints are
    /// always written at the end of each stage, into DIR/checkpoints/.
    #[arg(long, value_name = "N|Ts")]
    pub(crate) checkpoint_every: Option<String>,
    /// How many checkpoints to keep (the newest).
    #[arg(long, default_value_t = 3)]
    pub(crate) checkpoint_keep: usize,
    /// Write field frames for ParaView every N steps into DIR/fields/ (the same as
    /// `--set output.fields.every=N`; `[output] fields` in the scenario says more).
    #[arg(long, value_name = "N")]
    pub(crate) fields_every: Option<u64>,
    /// Do not write checkpoints.
    #[arg(long)]
    pub(crate) no_checkpoints: bool,
    /// Continue from a checkpoint file, or `latest` for the newest valid one in DIR/checkpoints/.
    /// The thread count may differ from the run that wrote it.
    #[arg(long, value_name = "FILE.h5|latest")]
    pub(crate) restart: Option<PathBuf>,
    /// With --restart: also accept a scenario that appends stages or changes [output] (any other
    /// difference from the checkpoint's scenario is still refused).
    #[arg(long, requires = "restart")]
    pub(crate) restart_force: bool,
    /// Do not show the first line and the progress display (the final summary line stays).
    #[arg(long)]
    pub(crate) quiet: bool,
    /// Print nothing but errors.
    #[arg(long)]
    pub(crate) silent: bool,
    /// For tests of failure handling: panic in subdomain SUB when it reaches step STEP.
    #[arg(long, value_name = "SUB:STEP", hide = true)]
    pub(crate) inject_panic: Option<String>,
    /// For tests of failure handling: with --inject-panic, end the process there (abort) instead.
    #[arg(long, requires = "inject_panic", hide = true)]
    pub(crate) inject_abort: bool,
}

/// The options of `granite fos`.
#[derive(clap::Args)]
pub(crate) struct FosArgs {
    /// Scenario file (TOML) with at least one stage run `until = "equilibrium"`.
    pub(crate) scenario: PathBuf,
    /// Output directory: one run per trial factor in DIR/F=<factor>/, and DIR/fos.csv.
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Overrides applied to every trial before the reduction (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub(crate) set: Vec<String>,
    /// Subdomains per trial (default: the number of cores).
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// Width of the final bracket of F.
    #[arg(long, default_value_t = 0.01)]
    pub(crate) tolerance: f64,
}

/// The options of `granite sweep`.
#[derive(clap::Args)]
pub(crate) struct SweepArgs {
    /// Scenario file (TOML).
    pub(crate) scenario: PathBuf,
    /// Output directory: one run per value in DIR/<key>=<value>/, and DIR/sweep.csv.
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// The dotted key and its values, e.g. joints.0.lambda_u=1,3,10,30,100,500.
    #[arg(long, value_name = "KEY=V1,V2,...")]
    pub(crate) vary: String,
    /// Overrides applied to every run (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub(crate) set: Vec<String>,
    /// Subdomains per run (default: the number of cores).
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// History column of the stress.
    #[arg(long, default_value = "stress")]
    pub(crate) stress: String,
    /// History column of the strain.
    #[arg(long, default_value = "strain")]
    pub(crate) strain: String,
}

/// The options of `granite validate`.
#[derive(clap::Args)]
pub(crate) struct ValidateArgs {
    /// Coarse variants with the tests' floors (a few minutes); the table goes to OUT/validation.md
    /// unless --doc says otherwise.
    #[arg(long)]
    pub(crate) quick: bool,
    /// Directory of the runs (default out/validate or out/validate-quick).
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Where the Markdown table goes (figures into validation/ beside it); default docs/validation.md
    /// (full) or OUT/validation.md (--quick).
    #[arg(long)]
    pub(crate) doc: Option<PathBuf>,
    /// Directory of the scenario files.
    #[arg(long, default_value = "scenarios")]
    pub(crate) scenarios: PathBuf,
    /// Subdomains per run (default: the number of cores).
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// Measure the runs already in OUT again where one finished there with the same scenario text,
    /// instead of running them again.
    #[arg(long)]
    pub(crate) reuse: bool,
}

/// The options of `granite check`.
#[derive(clap::Args)]
pub(crate) struct CheckArgs {
    /// Scenario file (TOML).
    pub(crate) scenario: PathBuf,
    /// Overrides, as for `run`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub(crate) set: Vec<String>,
}

/// The options of `granite bench`.
#[derive(clap::Args)]
pub(crate) struct BenchArgs {
    /// Minimum number of zones.
    #[arg(long, default_value_t = 200_000)]
    pub(crate) zones: usize,
    /// Steps to time.
    #[arg(long, default_value_t = 100)]
    pub(crate) steps: u64,
    /// Subdomains, one thread each (default: the number of cores).
    #[arg(long)]
    pub(crate) threads: Option<usize>,
    /// Partition only: print the halo fraction at each of these subdomain counts (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub(crate) halo_projection: Vec<usize>,
    /// Time a checkpoint write and read of the assembly instead (and compare with a step).
    #[arg(long)]
    pub(crate) checkpoint: bool,
    /// Time thermal steps instead (one thread).
    #[arg(long)]
    pub(crate) thermal: bool,
    /// Report memory instead: bytes per zone by column over the subdomains, and the peak resident
    /// memory after building and after splitting.
    #[arg(long)]
    pub(crate) memory: bool,
    /// With --memory: build and split this scenario file instead of the benchmark's blocks.
    #[arg(long, requires = "memory")]
    pub(crate) scenario: Option<PathBuf>,
    /// With --scenario: overrides, as for `run`.
    #[arg(long = "set", value_name = "KEY=VALUE", requires = "scenario")]
    pub(crate) set: Vec<String>,
    /// Also time a second exchange round every step (x, v and temp sent again, unchanged): what the
    /// extra round of a reverse exchange would cost (`stage_seconds.second_round`).
    #[arg(long)]
    pub(crate) second_round: bool,
    /// Step one jointless cube of n³ cells instead of the jointed blocks: the zone work alone, as the
    /// serial C kernel `../shared/bench/tet4.c` does it.
    #[arg(long)]
    pub(crate) single_block: bool,
    /// Step the zones with the large-strain loop (`mechanics.large_strain = true`), to compare with
    /// the small-strain step of the same assembly.
    #[arg(long)]
    pub(crate) large_strain: bool,
    /// How the ghost zones' corner forces arrive (`mechanics.ghost_zones`): `auto` (the default of a
    /// run), `compute` (each subdomain computes them again) or `receive` (their owners send them).
    #[arg(long, value_parser = ["auto", "compute", "receive"])]
    pub(crate) ghost_zones: Option<String>,
}
