//! Recording the telemetry of a run (the model with its sensors, faster than real time) into a
//! rosbag2 bag and/or a CSV file of the sensor signals, with a progress bar. SIGINT and SIGTERM
//! stop the recording between two blocks: the bag is finished (summary, metadata.yaml), the CSV
//! flushed, and the caller reports the interruption.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

use gearbox_sim::config::Params;
use gearbox_sim::gear::mesh::MeshTables;
use gearbox_sim::telemetry::{Telemetry, TelemetryMessage};

use super::CliError;

/// Where the telemetry goes.
#[derive(Debug, Clone, Default)]
pub struct Targets {
    /// A bag directory (replaced if it exists).
    #[cfg(feature = "bag")]
    pub bag: Option<PathBuf>,
    /// A CSV file of the sensor signals (replaced if it exists).
    pub csv: Option<PathBuf>,
    /// The bag's `gearbox_sim` description record ([`gearbox_sim::description::record`]).
    #[cfg(feature = "bag")]
    pub description: std::collections::BTreeMap<String, String>,
}

/// What a recording did.
#[derive(Debug)]
pub struct Outcome {
    /// Simulated time recorded, s.
    pub simulated_s: f64,
    /// The finished bag.
    #[cfg(feature = "bag")]
    pub bag: Option<gearbox_sim::bag::BagSummary>,
    /// Data rows in the CSV file.
    pub csv_rows: u64,
    /// The signal that stopped the recording early (SIGINT = 2, SIGTERM = 15).
    pub interrupted: Option<i32>,
}

/// SIGINT / SIGTERM as a flag checked between blocks. A second signal while the bag is being
/// finished ends the process at once (exit status 128 + signal), as a user pressing Ctrl-C
/// twice expects.
struct StopFlag {
    stop: Arc<AtomicBool>,
    signal: Arc<AtomicUsize>,
}

impl StopFlag {
    fn install() -> Result<Self, CliError> {
        let stop = Arc::new(AtomicBool::new(false));
        let signal = Arc::new(AtomicUsize::new(0));
        #[cfg(unix)]
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            let reg = || -> std::io::Result<()> {
                // The shutdown goes first: it sees the flag of an earlier signal only.
                signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, stop.clone())?;
                signal_hook::flag::register_usize(sig, signal.clone(), sig as usize)?;
                signal_hook::flag::register(sig, stop.clone())?;
                Ok(())
            };
            reg().map_err(|e| {
                CliError::Run(format!("cannot install the handler of signal {sig}: {e}"))
            })?;
        }
        Ok(Self { stop, signal })
    }

    fn raised(&self) -> Option<i32> {
        self.stop
            .load(Ordering::SeqCst)
            .then(|| self.signal.load(Ordering::SeqCst) as i32)
    }
}

/// The name of a signal number, for messages.
pub fn signal_name(sig: i32) -> &'static str {
    match sig {
        2 => "SIGINT",
        15 => "SIGTERM",
        _ => "a signal",
    }
}

/// The CSV export of the sensor signals: `sample,time_s,<sensor>_m_per_s2,…`, one row per
/// output sample. Values are the samples of the AccelerationBlock messages (float32, written in
/// the shortest form that reads back to the same float32).
struct CsvSink {
    path: PathBuf,
    out: BufWriter<File>,
    sensors: Vec<String>,
    rows: u64,
    line: String,
}

impl CsvSink {
    fn create(path: &Path) -> Result<Self, CliError> {
        super::create_parent_dir(path)?;
        let file = File::create(path)
            .map_err(|e| CliError::Run(format!("{}: cannot create: {e}", path.display())))?;
        Ok(Self {
            path: path.to_path_buf(),
            out: BufWriter::with_capacity(1 << 20, file),
            sensors: Vec::new(),
            rows: 0,
            line: String::new(),
        })
    }

    fn err(&self, e: std::io::Error) -> CliError {
        CliError::Run(format!("{}: cannot write: {e}", self.path.display()))
    }

    /// Appends the rows of one block (its AccelerationBlock messages, one per sensor).
    fn block(&mut self, messages: &[TelemetryMessage]) -> Result<(), CliError> {
        use std::fmt::Write as _;
        let blocks: Vec<&gearbox_sim::msgs::AccelerationBlock> = messages
            .iter()
            .filter_map(|m| match m {
                TelemetryMessage::Acceleration(a) => Some(a),
                _ => None,
            })
            .collect();
        let Some(first) = blocks.first() else {
            return Ok(());
        };
        if self.sensors.is_empty() {
            self.sensors = blocks.iter().map(|b| b.sensor_id.clone()).collect();
            let mut h = String::from("sample,time_s");
            for s in &self.sensors {
                let _ = write!(h, ",{s}_m_per_s2");
            }
            h.push('\n');
            self.out.write_all(h.as_bytes()).map_err(|e| self.err(e))?;
        }
        let t0 = first.header.stamp.as_nanos() as f64 * 1e-9;
        let n = blocks.iter().map(|b| b.samples.len()).min().unwrap_or(0);
        for j in 0..n {
            self.line.clear();
            let _ = write!(
                self.line,
                "{},{:.9}",
                first.first_sample_index + j as u64,
                t0 + j as f64 / first.sample_rate
            );
            for b in &blocks {
                let _ = write!(self.line, ",{}", b.samples[j]);
            }
            self.line.push('\n');
            self.out.write_all(self.line.as_bytes()).map_err(|e| {
                CliError::Run(format!("{}: cannot write: {e}", self.path.display()))
            })?;
            self.rows += 1;
        }
        Ok(())
    }

    fn finish(mut self) -> Result<u64, CliError> {
        self.out.flush().map_err(|e| self.err(e))?;
        Ok(self.rows)
    }
}

/// Runs the telemetry for `duration` seconds (whole blocks, rounded up) into `targets`.
pub fn record(
    params: &Params,
    tables: MeshTables,
    duration: f64,
    targets: &Targets,
) -> Result<Outcome, CliError> {
    let run = |e: String| CliError::Run(e);
    let mut tele = Telemetry::new(params, tables).map_err(|e| run(e.to_string()))?;
    #[cfg(feature = "bag")]
    let mut bag = match &targets.bag {
        Some(dir) => {
            let mut b = create_bag(dir)?;
            b.set_description(targets.description.clone())
                .map_err(|e| run(e.to_string()))?;
            Some(b)
        }
        None => None,
    };
    let mut csv = match &targets.csv {
        Some(p) => Some(CsvSink::create(p)?),
        None => None,
    };
    let blocks = (duration / tele.block_duration()).ceil().max(1.0) as u64;
    let mut what: Vec<String> = Vec::new();
    #[cfg(feature = "bag")]
    if let Some(b) = &targets.bag {
        what.push(format!("the bag {}", b.display()));
    }
    if let Some(c) = &targets.csv {
        what.push(format!("the CSV {}", c.display()));
    }
    let stop = StopFlag::install()?;
    eprintln!(
        "recording {blocks} blocks ({:.3} s of telemetry) into {}",
        blocks as f64 * tele.block_duration(),
        what.join(" and ")
    );
    let bar = indicatif::ProgressBar::new(blocks);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "recording {elapsed_precise} [{bar:40}] {pos}/{len} blocks, eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    // The bag carries the indicator topics as the node's recordings do.
    #[cfg(feature = "bag")]
    let mut indicators = match &targets.bag {
        Some(_) => gearbox_sim::diagnosis::LiveIndicators::for_recording(params)
            .map_err(|e| run(e.to_string()))?,
        None => None,
    };
    let mut out = Vec::new();
    let mut done = 0u64;
    let mut interrupted = None;
    let mut failure = None;
    for _ in 0..blocks {
        if let Some(sig) = stop.raised() {
            interrupted = Some(sig);
            break;
        }
        out.clear();
        if let Err(e) = tele.next_block(&mut out) {
            failure = Some(run(e.to_string()));
            break;
        }
        let t_ns = (tele.simulation().time() * 1e9).round() as u64;
        #[cfg(feature = "bag")]
        if let Some(i) = indicators.as_mut() {
            i.append_to(&mut out);
        }
        #[cfg(feature = "bag")]
        if let Some(b) = bag.as_mut() {
            if let Err(e) = b.write_block(t_ns, &out) {
                failure = Some(run(e.to_string()));
                break;
            }
        }
        #[cfg(not(feature = "bag"))]
        let _ = t_ns;
        if let Some(c) = csv.as_mut() {
            if let Err(e) = c.block(&out) {
                failure = Some(e);
                break;
            }
        }
        done += 1;
        bar.inc(1);
    }
    bar.finish_and_clear();
    // Finish what was written even after a failure or a signal: a complete bag of the blocks
    // recorded so far.
    #[cfg(feature = "bag")]
    let bag = bag
        .map(|b| b.finish())
        .transpose()
        .map_err(|e| run(e.to_string()))?;
    let csv_rows = csv.map(|c| c.finish()).transpose()?.unwrap_or(0);
    if let Some(e) = failure {
        return Err(e);
    }
    Ok(Outcome {
        simulated_s: done as f64 * tele.block_duration(),
        #[cfg(feature = "bag")]
        bag,
        csv_rows,
        interrupted: interrupted.or_else(|| stop.raised()),
    })
}

/// A new bag at `dir` (replacing an earlier one), topics in the default namespace `/`, offered
/// reliable, keep last 10.
#[cfg(feature = "bag")]
fn create_bag(dir: &Path) -> Result<gearbox_sim::bag::TelemetryRecorder, CliError> {
    use gearbox_sim::bag::{BagOptions, QosProfile, TelemetryRecorder};
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(|e| {
            CliError::Run(format!(
                "{}: cannot replace the old bag: {e}",
                dir.display()
            ))
        })?;
    }
    TelemetryRecorder::create(dir, BagOptions::default(), "/", QosProfile::reliable(10))
        .map_err(|e| CliError::Run(e.to_string()))
}
