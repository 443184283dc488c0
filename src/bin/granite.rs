//! The granite command line: `run`, `check`, `bench`.

use clap::{Parser, Subcommand};
use granite::io::scenario;
use granite::run::{Progress, Simulation};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "granite",
    version,
    about = "Thermo-hydro-mechanical distinct element simulator for fractured crystalline rock"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario: writes DIR/history.csv and DIR/summary.json.
    Run {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Output directory (created if missing).
        #[arg(long)]
        out: PathBuf,
        /// Override a scenario value by its dotted TOML path, e.g. joints.0.tension=5e6 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Do not show the progress display.
        #[arg(long)]
        quiet: bool,
    },
    /// Validate a scenario (and build its model) without stepping.
    Check {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Overrides, as for `run`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Time the step loop on a generated assembly; prints one JSON object.
    Bench {
        /// Minimum number of zones.
        #[arg(long, default_value_t = 200_000)]
        zones: usize,
        /// Steps to time.
        #[arg(long, default_value_t = 100)]
        steps: u64,
        /// Threads (subdomains). This version runs one subdomain.
        #[arg(long, default_value_t = 1)]
        threads: usize,
    },
}

fn fail(e: granite::Error) -> ExitCode {
    eprintln!("error: {e}");
    if e.is_input() {
        ExitCode::from(2)
    } else {
        ExitCode::from(1)
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            scenario: path,
            out,
            set,
            quiet,
        } => {
            let (sc, src) = match scenario::load(&path, &set) {
                Ok(x) => x,
                Err(e) => return fail(e),
            };
            let mut sim = match Simulation::new(sc, &src) {
                Ok(s) => s,
                Err(e) => return fail(e),
            };
            let c = sim.counts();
            if !quiet {
                eprintln!(
                    "granite: '{}': {} blocks, {} zones, {} gridpoints, {} contacts, {} sub-contacts, dt = {:.3e} s",
                    sim.scenario.name, c.blocks, c.zones, c.gridpoints, c.contacts, c.subcontacts, sim.sub.settings.dt
                );
            }
            match sim.run(
                &out,
                if quiet {
                    Progress::Off
                } else {
                    Progress::Stderr
                },
            ) {
                Ok(s) => {
                    if !quiet {
                        eprintln!("granite: {} steps in {:.2} s; wrote {}/history.csv and summary.json (state_hash {})", s.steps, s.wall_seconds, out.display(), s.state_hash);
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => fail(e),
            }
        }
        Command::Check {
            scenario: path,
            set,
        } => {
            let (sc, src) = match scenario::load(&path, &set) {
                Ok(x) => x,
                Err(e) => return fail(e),
            };
            match Simulation::new(sc, &src) {
                Ok(sim) => {
                    let c = sim.counts();
                    println!(
                        "{}: ok: {} blocks, {} zones, {} gridpoints, {} contacts, {} sub-contacts, dt = {:.3e} s",
                        path.display(),
                        c.blocks,
                        c.zones,
                        c.gridpoints,
                        c.contacts,
                        c.subcontacts,
                        sim.sub.settings.dt
                    );
                    for j in &sim.model.joints {
                        let js = granite::io::summary::JointSummary::of(j);
                        let openings = match (js.u_p, js.u_c) {
                            (Some(p), Some(c)) => format!(", u_p = {p:.4e} m, u_c = {c:.4e} m"),
                            _ => String::new(),
                        };
                        println!(
                            "  joint '{}': {}, kn = {:.4e} Pa/m, ks = {:.4e} Pa/m{openings}",
                            js.name, js.law, js.kn, js.ks
                        );
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => fail(e),
            }
        }
        Command::Bench {
            zones,
            steps,
            threads,
        } => {
            if threads == 0 {
                eprintln!("error: --threads must be >= 1");
                return ExitCode::from(2);
            }
            match granite::bench::run(zones, steps, threads) {
                Ok(r) => {
                    println!("{}", serde_json::to_string(&r).unwrap_or_default());
                    ExitCode::SUCCESS
                }
                Err(e) => fail(e),
            }
        }
    }
}
