//! `gearbox-sim` command line: glue over the library. Exit status 2 for bad input (parameters,
//! files, arguments), 1 for a failure while running.

mod cli;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Worn helical gearbox simulator: mesh stiffness with wear, gear–rotor–bearing dynamics,
/// virtual accelerometer telemetry.
#[derive(Debug, Parser)]
#[command(name = "gearbox-sim", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Time-varying mesh stiffness, load sharing, wear and wear transmission error per wear level.
    Tvms(cli::tvms::TvmsArgs),
    /// One fixed-speed run of the 24-DOF model: summary.json and figures (time series, phase
    /// portrait, Poincaré section, spectrum, time–frequency map).
    Simulate(cli::simulate::SimulateArgs),
    /// Bifurcation sweep over speed for several wear levels (parallel): bifurcation.csv,
    /// regimes.json, diagrams, Lyapunov exponents.
    Sweep(cli::sweep::SweepArgs),
    /// Print the effective parameters (defaults, file and overrides applied) as a ROS 2 params file.
    Params(cli::ParamArgs),
    /// Condition indicators per accelerometer of a rosbag2 bag (this tool's or one recorded
    /// from the node): RMS, peak, crest factor, kurtosis, mesh lines, sideband energy ratio,
    /// time-synchronous average with FM0 / FM4.
    #[cfg(feature = "bag")]
    Analyze(cli::analyze::AnalyzeArgs),
    /// rosbag2 bag tools (MCAP storage).
    #[cfg(feature = "bag")]
    Bag {
        #[command(subcommand)]
        command: cli::bag::BagCommand,
    },
}

fn main() -> ExitCode {
    // Like other Unix tools, end quietly when the reader of our output goes away
    // (`gearbox-sim tvms --json | head`), instead of failing to print.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE at start-up, before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Tvms(args) => cli::tvms::run(&args),
        Command::Simulate(args) => cli::simulate::run(&args),
        Command::Sweep(args) => cli::sweep::run(&args),
        Command::Params(args) => cli::print_params(&args),
        #[cfg(feature = "bag")]
        Command::Analyze(args) => cli::analyze::run(&args),
        #[cfg(feature = "bag")]
        Command::Bag { command } => cli::bag::run(&command),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gearbox-sim: {}", e.message());
            ExitCode::from(e.exit_code())
        }
    }
}
