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
    /// The command; without one, `run` on its defaults (the ROS 2 node).
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The real-time ROS 2 node `gearbox_sim`: accelerometer, tachometer and ground-truth
    /// topics at sample rate, live speed/wear parameters, recording. Takes the standard ROS 2
    /// arguments after `--ros-args` (-p name:=value, --params-file FILE, -r __ns:=/ns,
    /// -r __node:=name).
    #[cfg(feature = "ros")]
    Run(cli::run::RunArgs),
    /// Republish a bag with its original timing, as `ros2 bag play` does.
    #[cfg(feature = "ros")]
    Replay(cli::replay::ReplayArgs),
    /// Time-varying mesh stiffness, load sharing, wear and wear transmission error per wear level.
    Tvms(cli::tvms::TvmsArgs),
    /// One fixed-speed run of the 24-DOF model: summary.json and figures (time series, phase
    /// portrait, Poincaré section, spectrum, time–frequency map).
    Simulate(cli::simulate::SimulateArgs),
    /// Bifurcation sweep over speed for several wear levels (parallel): bifurcation.csv,
    /// regimes.json, diagrams, Lyapunov exponents.
    Sweep(cli::sweep::SweepArgs),
    /// Linear modes of the 24-DOF model about its loaded equilibrium: natural frequencies,
    /// damping, mesh strain-energy share, and the speeds where f_m or its harmonics meet them.
    Modes(cli::modes::ModesArgs),
    /// Print the effective parameters (defaults, file and overrides applied) as a ROS 2 params file.
    Params(cli::ParamArgs),
    /// Each bearing's defect frequencies (FTF, BPFO, BPFI, BSF, 2·BSF) from its geometry in the
    /// parameters, at the parameters' speed or --speed-rpm.
    Bearings(cli::bearings::BearingsArgs),
    /// Condition indicators per accelerometer of a rosbag2 bag (this tool's or one recorded
    /// from the node): RMS, peak, crest factor, kurtosis, mesh lines, sideband energy ratio,
    /// time-synchronous average with FM0 / FM4 / NA4 / M6A / M8A / ER and the strongest tooth,
    /// envelope spectrum with each bearing's BPFO / BPFI / BSF / FTF amplitudes.
    #[cfg(feature = "bag")]
    Analyze(cli::analyze::AnalyzeArgs),
    /// A labelled dataset: the runs of a matrix file (bags, Parquet signals, a manifest with
    /// labels and condition indicators), one shard per job (`--shard I/N`, Slurm arrays,
    /// Kubernetes Indexed Jobs); `dataset merge DIR` joins the shards' manifests.
    #[cfg(feature = "dataset")]
    Dataset(cli::dataset::DatasetArgs),
    /// rosbag2 bag tools (MCAP storage).
    #[cfg(feature = "bag")]
    Bag {
        #[command(subcommand)]
        command: cli::bag::BagCommand,
    },
}

#[cfg(feature = "ros")]
type RosArgs = gearbox_sim::ros::args::RosArgs;

#[cfg(feature = "ros")]
fn split_args() -> (Vec<String>, RosArgs) {
    let (app, ros) = gearbox_sim::ros::args::split_ros_args(std::env::args().collect());
    match gearbox_sim::ros::args::parse_ros_args(&ros) {
        Ok(r) => (app, r),
        Err(e) => {
            eprintln!("gearbox-sim: {e}");
            std::process::exit(2);
        }
    }
}

#[cfg(not(feature = "ros"))]
fn split_args() -> (Vec<String>, ()) {
    (std::env::args().collect(), ())
}

#[cfg(feature = "ros")]
fn run_node(args: &cli::run::RunArgs, ros: &RosArgs) -> Result<(), cli::CliError> {
    // rustdds logs a warning per large datagram: keep its log at error unless RUST_LOG says
    // (ros2_client::node only reports, at exit, that the spinner it stops has already gone;
    // tracing::span is ros2-client's instrumented rosout calls echoed as log records).
    let _ = env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(
        "warn,rustdds=error,rustdds::network=off,ros2_client=error,ros2_client::node=off,tracing::span=off",
    ))
    .try_init();
    // A file-size limit (RLIMIT_FSIZE) must fail the recording's writes (EFBIG, handled like a
    // full disk), not kill the node.
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to ignore, before the node's threads start.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
    cli::run::run(args, ros)
}

fn main() -> ExitCode {
    // Like other Unix tools, end quietly when the reader of our output goes away
    // (`gearbox-sim tvms --json | head`), instead of failing to print.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE at start-up, before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // The standard ROS 2 arguments (`--ros-args … [--]`) are rcl's, not clap's.
    let (app_args, ros_args) = split_args();
    let cli = Cli::parse_from(app_args);
    let result = match cli.command {
        #[cfg(feature = "ros")]
        None => run_node(&cli::run::RunArgs::default(), &ros_args),
        #[cfg(not(feature = "ros"))]
        None => Err(cli::CliError::Input(
            "no command given (this build has no ROS 2 node); see --help".into(),
        )),
        #[cfg(feature = "ros")]
        Some(Command::Run(args)) => run_node(&args, &ros_args),
        #[cfg(feature = "ros")]
        Some(Command::Replay(args)) => cli::replay::run(&args, &ros_args),
        Some(Command::Tvms(args)) => cli::tvms::run(&args),
        Some(Command::Simulate(args)) => cli::simulate::run(&args),
        Some(Command::Sweep(args)) => cli::sweep::run(&args),
        Some(Command::Modes(args)) => cli::modes::run(&args),
        Some(Command::Params(args)) => cli::print_params(&args),
        Some(Command::Bearings(args)) => cli::bearings::run(&args),
        #[cfg(feature = "bag")]
        Some(Command::Analyze(args)) => cli::analyze::run(&args),
        #[cfg(feature = "bag")]
        Some(Command::Bag { command }) => cli::bag::run(&command),
        #[cfg(feature = "dataset")]
        Some(Command::Dataset(args)) => cli::dataset::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gearbox-sim: {}", e.message());
            ExitCode::from(e.exit_code())
        }
    }
}
