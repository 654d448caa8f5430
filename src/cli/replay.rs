//! `gearbox-sim replay BAG`: republishes a bag with its original timing.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use clap::Args;
use gearbox_sim::ros::args::{ros_env, RosArgs};
use gearbox_sim::ros::replay::{replay, ReplayError, ReplayOptions};

use super::CliError;

#[derive(Debug, Clone, Args)]
pub struct ReplayArgs {
    /// A bag directory (metadata.yaml beside NAME_0.mcap) or one .mcap file.
    pub bag: PathBuf,
    /// Playback rate: 2 = twice as fast, 0.5 = half speed.
    #[arg(long, default_value_t = 1.0)]
    pub rate: f64,
    /// Start over at the end, until SIGINT/SIGTERM.
    #[arg(long = "loop")]
    pub repeat: bool,
    /// Only these topics (comma-separated or repeated), e.g. `--topics /accel/bearing1_radial`.
    #[arg(long, value_delimiter = ',', num_args = 1..)]
    pub topics: Vec<String>,
    /// Wait this long before the first message, s (lets subscribers match first).
    #[arg(long, default_value_t = 1.0, value_name = "SECONDS")]
    pub start_delay: f64,
    /// Wait until every replayed topic has a matched reader before the start delay begins
    /// (a reader that matches late misses the first messages of a volatile topic).
    #[arg(long)]
    pub wait_for_readers: bool,
}

pub fn run(args: &ReplayArgs, _ros: &RosArgs) -> Result<(), CliError> {
    if !(args.rate.is_finite() && args.rate > 0.0) {
        return Err(CliError::Input(format!(
            "--rate {}: must be a finite positive number",
            args.rate
        )));
    }
    if !(args.start_delay.is_finite() && args.start_delay >= 0.0) {
        return Err(CliError::Input(format!(
            "--start-delay {}: must be a finite number ≥ 0",
            args.start_delay
        )));
    }
    let env = ros_env(|k| std::env::var(k).ok()).map_err(CliError::Input)?;
    let sig = signals()?;
    let options = ReplayOptions {
        rate: args.rate,
        repeat: args.repeat,
        topics: args.topics.clone(),
        start_delay: args.start_delay,
        wait_for_readers: args.wait_for_readers,
    };
    let report = replay(&args.bag, &options, &env, sig.stop.clone()).map_err(|e| match e {
        ReplayError::Ros(m) => CliError::Run(m),
        other => CliError::Input(other.to_string()),
    })?;
    let total: u64 = report.published.values().sum();
    eprintln!(
        "gearbox-sim: replayed {total} messages on {} topic{} ({} loop{}){}",
        report.published.len(),
        if report.published.len() == 1 { "" } else { "s" },
        report.loops,
        if report.loops == 1 { "" } else { "s" },
        if sig.stop.load(Ordering::Relaxed) {
            ", stopped by signal"
        } else {
            ""
        }
    );
    if sig.stopped_and_continued() {
        return Err(CliError::Run(gearbox_sim::ros::dds::stopped_and_continued(
            &format!("the replay stopped after {total} messages"),
        )));
    }
    Ok(())
}

/// The flags of the replay's signals.
struct Signals {
    /// The replay stops between messages: SIGINT, SIGTERM or SIGCONT came.
    stop: Arc<AtomicBool>,
    /// SIGINT or SIGTERM came.
    interrupted: Arc<AtomicBool>,
    /// SIGCONT came: the process was stopped and has run again.
    resumed: Arc<AtomicBool>,
}

impl Signals {
    /// A stop then continue with no SIGINT/SIGTERM (which `timeout` follows with a SIGCONT in
    /// case the process was stopped, and whose handler may run on another thread a moment
    /// after the SIGCONT's).
    fn stopped_and_continued(&self) -> bool {
        if !self.resumed.load(Ordering::SeqCst) || self.interrupted.load(Ordering::SeqCst) {
            return false;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
        !self.interrupted.load(Ordering::SeqCst)
    }
}

/// SIGINT / SIGTERM set `stop` (the replay stops between messages); a second one while it
/// stops ends the process at once (exit status 128 + signal), as in `record`. A stop breaks the
/// DDS participant (src/ros/dds.rs), so SIGTSTP (Ctrl-Z) is refused with a line on stderr, and
/// a SIGCONT (after a stop that cannot be refused) sets `stop` and `resumed`: the replay ends
/// with an error, unless a SIGINT/SIGTERM came with it (as coreutils `timeout` sends them).
fn signals() -> Result<Signals, CliError> {
    let sig = Signals {
        stop: Arc::new(AtomicBool::new(false)),
        interrupted: Arc::new(AtomicBool::new(false)),
        resumed: Arc::new(AtomicBool::new(false)),
    };
    #[cfg(unix)]
    {
        let reg = || -> std::io::Result<()> {
            const REFUSED: &[u8] =
                b"gearbox-sim: SIGTSTP (Ctrl-Z) refused: a stopped replay loses \
its DDS event loop (rustdds 0.15 ends it on the interrupted poll a stop causes); stop it with \
Ctrl-C\n";
            // SAFETY: the action calls only write(2), which is async-signal-safe, on a static
            // buffer.
            unsafe {
                signal_hook::low_level::register(signal_hook::consts::SIGTSTP, || {
                    libc::write(2, REFUSED.as_ptr().cast(), REFUSED.len());
                })?;
            }
            signal_hook::flag::register(signal_hook::consts::SIGCONT, sig.resumed.clone())?;
            signal_hook::flag::register(signal_hook::consts::SIGCONT, sig.stop.clone())?;
            Ok(())
        };
        reg().map_err(|e| {
            CliError::Run(format!("cannot install the SIGTSTP/SIGCONT handlers: {e}"))
        })?;
    }
    #[cfg(unix)]
    for s in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let reg = || -> std::io::Result<()> {
            // The shutdown goes first: it sees the flag of an earlier SIGINT/SIGTERM only (not
            // the SIGCONT's, which may run at the same time on another thread).
            signal_hook::flag::register_conditional_shutdown(s, 128 + s, sig.interrupted.clone())?;
            signal_hook::flag::register(s, sig.interrupted.clone())?;
            signal_hook::flag::register(s, sig.stop.clone())?;
            Ok(())
        };
        reg()
            .map_err(|e| CliError::Run(format!("cannot install the handler of signal {s}: {e}")))?;
    }
    Ok(sig)
}
