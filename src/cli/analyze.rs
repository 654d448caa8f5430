//! `gearbox-sim analyze BAG`: condition indicators per accelerometer of a rosbag2 bag — one
//! that `simulate` wrote, or one that `ros2 bag record` made from the node. Topics are matched
//! by message type, not by name, so any namespace works (`/accel/x`, `/gearbox/accel/x`).
//!
//! The mesh frequency comes from the tachometer (pinion pulses × z₁, or wheel pulses × z₂), as
//! a diagnosis tool without labels must get it, from the pulses inside the analysed samples'
//! span; only a bag without any tachometer falls back to the ground-truth `/state` topic, and
//! the report says so.
//!
//! Besides the statistics, mesh lines, SER and FM0 / FM4, each sensor gets the TSA indicators
//! NA4, M6A, M8A, ER and the strongest once-per-revolution event (angle, tooth) of both shafts,
//! and the envelope spectrum (band of highest spectral kurtosis, or `--band`) with the
//! amplitudes at every bearing's FTF, BPFO, BPFI, BSF and their 2× lines; the bearings'
//! geometry comes from the parameters (docs/diagnosis-indicators.md).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Read as _;
use std::path::{Path, PathBuf};

use clap::Args;
use gearbox_sim::analysis::condition::{
    condition_report_with, revolution_speed_range, shaft_frequency_from_pulses, ConditionReport,
    ShaftInput,
};
use gearbox_sim::bag::{BagError, BagMessage, BagReader};
use gearbox_sim::diagnosis::condition_options;
use gearbox_sim::msgs::{AccelerationBlock, GearboxState, RosMessage, TachoPulses};
use gearbox_sim::plot::{draw_panels, Panel, Series};

use super::bearings::{infos, BearingInfo};
use serde::Serialize;

use gearbox_sim::config::Params;

use super::{CliError, ParamArgs};

#[derive(Debug, Clone, Args)]
pub struct AnalyzeArgs {
    /// A bag directory (metadata.yaml beside NAME_0.mcap, …) or one .mcap file.
    pub bag: PathBuf,
    /// Print the report as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Draw each sensor's spectrum (dB re 1 m/s², with k·f_m, f_m ± k·f_r and bearing lines
    /// marked), envelope spectrum and pinion time-synchronous average into FILE.png.
    #[arg(long, value_name = "FILE.png")]
    pub plot: Option<PathBuf>,
    /// Plot spectra on linear amplitude axes instead of dB.
    #[arg(long)]
    pub linear: bool,
    /// Envelope band LOW:HIGH in Hz (default: the band of highest spectral kurtosis).
    #[arg(long, value_name = "LOW:HIGH")]
    pub band: Option<String>,
    /// Leave out the first SECONDS of every signal (a start-up transient).
    #[arg(long, value_name = "SECONDS", default_value_t = 0.0)]
    pub skip: f64,
    /// Analyse only this long after `--skip`, s (default: to the end). With `--skip` it picks
    /// one window, e.g. the one a `…/indicators` message names (its first sample and length).
    #[arg(long, value_name = "SECONDS")]
    pub duration: Option<f64>,
    /// Mesh harmonics to report (f_m, 2 f_m, …; those below 0.45 f_s).
    #[arg(long, default_value_t = 5)]
    pub harmonics: usize,
    /// Tooth counts and the gearbox come from the bag's `gearbox_sim` record when it has one,
    /// else from the defaults; a params file and `--set` go over either.
    #[command(flatten)]
    pub params: ParamArgs,
}

/// One sensor's stream assembled from its blocks.
struct Stream {
    topic: String,
    sensor_id: String,
    frame_id: String,
    unit: String,
    sample_rate: f64,
    /// (first_sample_index, stamp of the first sample in ns, samples).
    blocks: Vec<(u64, u64, Vec<f32>)>,
}

#[derive(Default)]
struct Tacho {
    topic: String,
    pulses_per_rev: u32,
    pulses_ns: Vec<u64>,
}

/// One sensor's report.
#[derive(Debug, Serialize)]
pub struct SensorReport {
    pub sensor_id: String,
    pub topic: String,
    pub frame_id: String,
    pub unit: String,
    pub sample_rate_hz: f64,
    /// Samples analysed (the longest gap-free run after `--skip`).
    pub samples: usize,
    pub first_sample_index: u64,
    /// Gaps in the sample indices (dropped messages); the longest gap-free run is analysed.
    pub gaps: usize,
    pub start_time_s: f64,
    pub duration_s: f64,
    #[serde(flatten)]
    pub report: ConditionReport,
}

/// The report of a bag (`analyze --json`).
#[derive(Debug, Serialize)]
pub struct Report {
    pub bag: String,
    pub files: Vec<String>,
    pub messages: u64,
    pub pinion_teeth: usize,
    pub wheel_teeth: usize,
    pub mesh_frequency_hz: Option<f64>,
    /// "tacho …", "state …" (ground truth, no tachometer) or null.
    pub mesh_frequency_source: Option<String>,
    /// [pinion, wheel], Hz.
    pub shaft_frequencies_hz: Option<[f64; 2]>,
    /// Each bearing's defect frequencies at the shaft speeds above (geometry from the
    /// parameters); empty without shaft speeds.
    pub bearings: Vec<BearingInfo>,
    pub notes: Vec<String>,
    pub sensors: Vec<SensorReport>,
}

const MCAP_MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Spread of the whole revolutions' speeds, (fastest − slowest) / mean, above which `analyze`
/// notes that the speed was not steady: 0.1 % moves the 8th mesh harmonic at 5818 r/min by
/// 19 Hz, several bins of a 1 s record. (A steady bag's pulses, stamped to the ns, spread by
/// ~1e-7.)
const SPEED_SPREAD_NOTE: f64 = 1e-3;

fn input(path: &Path, what: impl std::fmt::Display) -> CliError {
    CliError::Input(format!("{}: {what}", path.display()))
}

fn bag_error(e: BagError) -> CliError {
    // Whatever a bag holds is the user's input: a bag that cannot be read is bad input.
    CliError::Input(e.to_string())
}

fn decode<T: RosMessage + serde::de::DeserializeOwned>(
    bag: &Path,
    m: &BagMessage,
) -> Result<T, CliError> {
    m.decode::<T>().map_err(|e| {
        input(
            bag,
            format_args!("topic {}: cannot decode a message: {e}", m.topic.name),
        )
    })
}

/// What [`report`] analyses besides the bag.
pub struct ReportOptions {
    /// Leading time left out of every signal, s.
    pub skip: f64,
    /// Length analysed after the skip, s (`None`: to the end).
    pub duration: Option<f64>,
    /// Envelope band (low, high), Hz; `None`: the band of highest spectral kurtosis.
    pub band: Option<(f64, f64)>,
    /// Mesh harmonics reported.
    pub harmonics: usize,
}

pub fn run(args: &AnalyzeArgs) -> Result<(), CliError> {
    let (params, params_note) = bag_params(&args.bag, &args.params)?;
    if !(args.skip.is_finite() && args.skip >= 0.0) {
        return Err(CliError::Input(format!(
            "--skip {}: must be a number of seconds ≥ 0",
            args.skip
        )));
    }
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            return Err(CliError::Input(format!(
                "--duration {d}: must be a number of seconds > 0"
            )));
        }
    }
    let band = match &args.band {
        None => None,
        Some(b) => {
            let parsed = b.split_once(':').and_then(|(l, h)| {
                Some((l.trim().parse::<f64>().ok()?, h.trim().parse::<f64>().ok()?))
            });
            match parsed {
                Some((l, h)) if l.is_finite() && h.is_finite() && l >= 0.0 && h > l => Some((l, h)),
                _ => {
                    return Err(CliError::Input(format!(
                        "--band {b}: must be LOW:HIGH in Hz with 0 ≤ LOW < HIGH"
                    )))
                }
            }
        }
    };
    let options = ReportOptions {
        skip: args.skip,
        duration: args.duration,
        band,
        harmonics: args.harmonics,
    };
    let mut report = report(&args.bag, &params, &options)?;
    report.notes.push(params_note);
    if args.json {
        let json =
            serde_json::to_string_pretty(&report).map_err(|e| CliError::Run(e.to_string()))?;
        println!("{json}");
    } else {
        print!("{}", table(&report));
    }
    if let Some(p) = &args.plot {
        plot(p, &report, !args.linear).map_err(|e| CliError::Run(e.to_string()))?;
        if !args.json {
            println!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// The parameters `analyze` reads the bag at `path` with: the bag's own (its `gearbox_sim`
/// record) under the params file and `--set` of `args`, and a note saying where the tooth
/// counts came from.
fn bag_params(path: &Path, args: &ParamArgs) -> Result<(Params, String), CliError> {
    if !path.exists() {
        return Err(input(path, "no such file or directory"));
    }
    let record = gearbox_sim::bag::gearbox_description(path).map_err(bag_error)?;
    let from_bag = record
        .as_ref()
        .and_then(|r| r.get(gearbox_sim::description::KEY_PARAMETERS));
    let record_name = format!("{} (gearbox_sim record)", path.display());
    let params = args
        .layers_over(from_bag.map(|t| (record_name.as_str(), t.as_str())))?
        .validate()?;
    let (z1, z2) = (params.gear.z1, params.gear.z2);
    let note = if from_bag.is_some() {
        format!(
            "tooth counts z1 = {z1}, z2 = {z2} and the gearbox parameters from the bag's gearbox_sim record{}",
            if args.set.is_empty() && args.params_file.is_empty() {
                ""
            } else {
                " (under --params-file / --set)"
            }
        )
    } else {
        format!("no gearbox_sim record in the bag: tooth counts z1 = {z1}, z2 = {z2} from the parameters")
    };
    Ok((params, note))
}

/// The condition report of the bag at `path` (what `analyze --json` prints), tooth counts and
/// bearing geometry from `params`.
pub fn report(path: &Path, params: &Params, options: &ReportOptions) -> Result<Report, CliError> {
    let (z1, z2) = (params.gear.z1 as usize, params.gear.z2 as usize);
    let band = options.band;
    if !path.exists() {
        return Err(input(path, "no such file or directory"));
    }
    let reader = BagReader::open(path).map_err(bag_error)?;
    let files: Vec<PathBuf> = reader.files().to_vec();
    for f in &files {
        let mut head = [0u8; 8];
        let ok = std::fs::File::open(f)
            .and_then(|mut file| file.read_exact(&mut head))
            .is_ok();
        if !ok || &head != MCAP_MAGIC {
            return Err(input(f, "not an MCAP file (no MCAP magic at its start)"));
        }
    }
    let mut streams: BTreeMap<String, Stream> = BTreeMap::new();
    let mut tachos: BTreeMap<String, Tacho> = BTreeMap::new();
    let mut state_fm: Vec<f64> = Vec::new();
    let mut topics_seen: BTreeMap<String, String> = BTreeMap::new();
    let mut messages = 0u64;
    for m in reader {
        let m = m.map_err(bag_error)?;
        messages += 1;
        topics_seen
            .entry(m.topic.name.clone())
            .or_insert_with(|| m.topic.type_name.clone());
        match m.topic.type_name.as_str() {
            AccelerationBlock::TYPE_NAME => {
                let b: AccelerationBlock = decode(path, &m)?;
                let s = streams
                    .entry(m.topic.name.clone())
                    .or_insert_with(|| Stream {
                        topic: m.topic.name.clone(),
                        sensor_id: b.sensor_id.clone(),
                        frame_id: b.header.frame_id.clone(),
                        unit: b.unit.clone(),
                        sample_rate: b.sample_rate,
                        blocks: Vec::new(),
                    });
                if b.sample_rate != s.sample_rate {
                    return Err(input(
                        path,
                        format_args!(
                            "topic {}: sample rate changes from {} Hz to {} Hz",
                            s.topic, s.sample_rate, b.sample_rate
                        ),
                    ));
                }
                s.blocks
                    .push((b.first_sample_index, b.header.stamp.as_nanos(), b.samples));
            }
            TachoPulses::TYPE_NAME => {
                let p: TachoPulses = decode(path, &m)?;
                let t = tachos.entry(p.shaft.clone()).or_default();
                t.topic = m.topic.name.clone();
                t.pulses_per_rev = p.pulses_per_rev;
                t.pulses_ns
                    .extend(p.pulse_times.iter().map(|t| t.as_nanos()));
            }
            GearboxState::TYPE_NAME => {
                let s: GearboxState = decode(path, &m)?;
                if s.mesh_frequency_hz.is_finite() && s.mesh_frequency_hz > 0.0 {
                    state_fm.push(s.mesh_frequency_hz);
                }
            }
            _ => {}
        }
    }
    if streams.is_empty() {
        let list = if topics_seen.is_empty() {
            "no messages".to_string()
        } else {
            topics_seen
                .iter()
                .map(|(t, ty)| format!("{t} ({ty})"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        return Err(input(
            path,
            format_args!(
                "no {} topic to analyse (found: {list})",
                AccelerationBlock::TYPE_NAME
            ),
        ));
    }

    // The analysis window of every stream, first: its longest gap-free run, after --skip and
    // --duration. The shaft speeds are then measured over the span the windows cover.
    struct Window {
        stream: Stream,
        signal: Vec<f64>,
        /// Bag time of the window's first sample, s.
        t0: f64,
        /// Bag time of its first sample and just after its last, ns.
        span_ns: (f64, f64),
        first_sample_index: u64,
        gaps: usize,
    }
    let mut notes = Vec::new();
    let mut windows = Vec::new();
    for mut s in streams.into_values() {
        s.blocks.sort_by_key(|b| b.0);
        s.blocks.dedup_by_key(|b| b.0);
        // Longest gap-free run of blocks.
        let mut runs: Vec<(usize, usize)> = Vec::new(); // (start block, end block exclusive)
        let mut start = 0;
        for i in 1..=s.blocks.len() {
            let gap = i == s.blocks.len()
                || s.blocks[i].0 != s.blocks[i - 1].0 + s.blocks[i - 1].2.len() as u64;
            if gap {
                runs.push((start, i));
                start = i;
            }
        }
        let gaps = runs.len().saturating_sub(1);
        let len =
            |r: &(usize, usize)| -> usize { s.blocks[r.0..r.1].iter().map(|b| b.2.len()).sum() };
        let best = *runs
            .iter()
            .max_by_key(|r| len(r))
            .ok_or_else(|| input(path, format_args!("topic {}: no samples", s.topic)))?;
        if gaps > 0 {
            notes.push(format!(
                "{}: {gaps} gap(s) in the sample indices; the longest gap-free run is analysed",
                s.topic
            ));
        }
        let (first_index, first_ns) = (s.blocks[best.0].0, s.blocks[best.0].1);
        let skip = (options.skip * s.sample_rate).round() as usize;
        let signal: Vec<f64> = s.blocks[best.0..best.1]
            .iter()
            .flat_map(|b| b.2.iter().map(|&v| v as f64))
            .skip(skip)
            .take(
                options
                    .duration
                    .map_or(usize::MAX, |d| (d * s.sample_rate).round() as usize),
            )
            .collect();
        if signal.len() < 64 {
            return Err(input(
                path,
                format_args!(
                    "topic {}: {} samples to analyse{}, need at least 64",
                    s.topic,
                    signal.len(),
                    if skip > 0 { " after --skip" } else { "" }
                ),
            ));
        }
        let t0_ns = first_ns as f64 + skip as f64 * 1e9 / s.sample_rate;
        let span_ns = (t0_ns, t0_ns + signal.len() as f64 * 1e9 / s.sample_rate);
        s.blocks = Vec::new();
        windows.push(Window {
            stream: s,
            signal,
            t0: t0_ns * 1e-9,
            span_ns,
            first_sample_index: first_index + skip as u64,
            gaps,
        });
    }

    // Shaft speeds and the mesh frequency: tachometer first, ground truth only without one.
    // The speeds are those of the analysed samples: measured from the pulses stamped inside
    // the span the windows cover, as the node's live indicators measure each window's own
    // (src/diagnosis.rs); from all the bag's pulses only when that span holds less than one
    // whole revolution of them (said in a note).
    let span_ns = windows
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), w| {
            (a.min(w.span_ns.0), b.max(w.span_ns.1))
        });
    for t in tachos.values_mut() {
        t.pulses_ns.sort_unstable();
        t.pulses_ns.dedup();
    }
    // The pulses each shaft's speed is measured from, s.
    let mut measured: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
    for (shaft, t) in &tachos {
        let ppr = t.pulses_per_rev as usize;
        let seconds = |ns: &u64| *ns as f64 * 1e-9;
        let inside: Vec<f64> = t
            .pulses_ns
            .iter()
            .filter(|&&ns| (ns as f64) >= span_ns.0 && (ns as f64) < span_ns.1)
            .map(seconds)
            .collect();
        let pulses = if inside.len() > ppr {
            inside
        } else {
            if (shaft == "pinion" || shaft == "wheel") && t.pulses_ns.len() > ppr {
                notes.push(format!(
                    "less than one revolution of {shaft} pulses inside the analysed samples: \
                     the {shaft} speed is taken from all the bag's pulses"
                ));
            }
            t.pulses_ns.iter().map(seconds).collect()
        };
        measured.insert(shaft.as_str(), pulses);
    }
    let speed_of =
        |shaft: &str, t: &Tacho| shaft_frequency_from_pulses(&measured[shaft], t.pulses_per_rev);
    let ratio = z1 as f64 / z2 as f64;
    let pinion = tachos
        .get("pinion")
        .and_then(|t| speed_of("pinion", t).map(|f| (t, f)));
    let wheel = tachos
        .get("wheel")
        .and_then(|t| speed_of("wheel", t).map(|f| (t, f)));
    for shaft in tachos.keys().filter(|k| *k != "pinion" && *k != "wheel") {
        notes.push(format!("tachometer of an unknown shaft `{shaft}` ignored"));
    }
    let (shafts, source): (Option<[f64; 2]>, Option<String>) = match (pinion, wheel) {
        (Some((t, f1)), _) => (
            Some([f1, f1 * ratio]),
            Some(format!("tachometer {} × z1 = {z1}", t.topic)),
        ),
        (None, Some((t, f2))) => (
            Some([f2 / ratio, f2]),
            Some(format!("tachometer {} × z2 = {z2}", t.topic)),
        ),
        (None, None) if !state_fm.is_empty() => {
            let fm = state_fm.iter().sum::<f64>() / state_fm.len() as f64;
            notes.push(
                "no tachometer pulses in the bag: f_m taken from the ground-truth state topic \
                 (labels a diagnosis would not have); no time-synchronous average"
                    .into(),
            );
            (
                Some([fm / z1 as f64, fm / z1 as f64 * ratio]),
                Some("state (ground truth: no tachometer in the bag)".into()),
            )
        }
        (None, None) => {
            notes.push(
                "no tachometer and no state topic: mesh lines, sideband ratios and the \
                 time-synchronous average are not computed"
                    .into(),
            );
            (None, None)
        }
    };
    // One speed is taken for the analysed samples: say so when it was not steady.
    if let Some((shaft, t, mean)) = pinion
        .map(|(t, f)| ("pinion", t, f))
        .or(wheel.map(|(t, f)| ("wheel", t, f)))
    {
        if let Some((lo, hi)) = revolution_speed_range(&measured[shaft], t.pulses_per_rev) {
            let spread = (hi - lo) / mean;
            if spread > SPEED_SPREAD_NOTE {
                notes.push(format!(
                    "the {shaft} speed varied over the analysed samples, {:.1} to {:.1} r/min by whole \
                     revolutions ({:.2} % of its mean, {:.1} r/min): the spectra, mesh lines and \
                     sideband ratios take the mean and their lines are smeared; the \
                     time-synchronous average resamples each revolution",
                    60.0 * lo,
                    60.0 * hi,
                    100.0 * spread,
                    60.0 * mean
                ));
            }
        }
    }
    let f_m = shafts.map(|s| s[0] * z1 as f64);
    let fs_bag = windows.first().map(|w| w.stream.sample_rate).unwrap_or(0.0);
    // The options the node's live indicators use too (gearbox_sim::diagnosis): the bearings'
    // lines at these shaft speeds, the chain delay, the tooth convention.
    let condition = condition_options(params, shafts, fs_bag, options.harmonics, band);
    // The time-synchronous average takes the revolutions from every pulse (it uses those its
    // signal spans).
    let revs_of = |t: &Tacho| -> Vec<f64> {
        let step = t.pulses_per_rev.max(1) as usize;
        t.pulses_ns
            .iter()
            .step_by(step)
            .map(|&ns| ns as f64 * 1e-9)
            .collect()
    };
    let pinion_revs = tachos.get("pinion").map(revs_of).unwrap_or_default();
    let wheel_revs = tachos.get("wheel").map(revs_of).unwrap_or_default();

    let mut sensors = Vec::new();
    for w in &windows {
        let (s, signal, t0) = (&w.stream, &w.signal, w.t0);
        let shaft_inputs: Vec<ShaftInput<'_>> = match shafts {
            Some([f1, f2]) => vec![
                ShaftInput {
                    name: "pinion",
                    frequency: f1,
                    teeth: z1,
                    revolution_times: &pinion_revs,
                },
                ShaftInput {
                    name: "wheel",
                    frequency: f2,
                    teeth: z2,
                    revolution_times: &wheel_revs,
                },
            ],
            None => Vec::new(),
        };
        if let Some((_, high)) = band {
            if high > 0.5 * s.sample_rate {
                return Err(CliError::Input(format!(
                    "--band: {high} Hz is above the Nyquist frequency {} Hz of {}",
                    0.5 * s.sample_rate,
                    s.topic
                )));
            }
        }
        let report =
            condition_report_with(signal, s.sample_rate, t0, f_m, &shaft_inputs, &condition)
                .map_err(|e| input(path, format_args!("topic {}: {e}", s.topic)))?;
        sensors.push(SensorReport {
            sensor_id: s.sensor_id.clone(),
            topic: s.topic.clone(),
            frame_id: s.frame_id.clone(),
            unit: s.unit.clone(),
            sample_rate_hz: s.sample_rate,
            samples: signal.len(),
            first_sample_index: w.first_sample_index,
            gaps: w.gaps,
            start_time_s: t0,
            duration_s: signal.len() as f64 / s.sample_rate,
            report,
        });
    }
    let report = Report {
        bag: path.display().to_string(),
        files: files.iter().map(|f| f.display().to_string()).collect(),
        messages,
        pinion_teeth: z1,
        wheel_teeth: z2,
        mesh_frequency_hz: f_m,
        mesh_frequency_source: source,
        shaft_frequencies_hz: shafts,
        bearings: shafts.map(|f| infos(params, f)).unwrap_or_default(),
        notes,
        sensors,
    };
    Ok(report)
}

fn fmt_opt(v: Option<f64>, prec: usize) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{v:.prec$}"),
        _ => "-".into(),
    }
}

fn table(r: &Report) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "bag {} ({} messages)", r.bag, r.messages);
    match (
        r.mesh_frequency_hz,
        &r.mesh_frequency_source,
        r.shaft_frequencies_hz,
    ) {
        (Some(fm), Some(src), Some([f1, f2])) => {
            let _ = writeln!(
                s,
                "f_m = {fm:.2} Hz from the {src}; shafts {f1:.3} Hz ({:.1} r/min) and {f2:.3} Hz",
                f1 * 60.0
            );
        }
        _ => {
            let _ = writeln!(s, "f_m unknown");
        }
    }
    for n in &r.notes {
        let _ = writeln!(s, "note: {n}");
    }
    let unit = r.sensors.first().map(|x| x.unit.as_str()).unwrap_or("");
    let _ = writeln!(
        s,
        "{:<18} {:>8} {:>7} {:>10} {:>10} {:>6} {:>8} {:>10} {:>10} {:>10} {:>7} {:>7} {:>6} {:>6} {:>6} {:>6}",
        "sensor",
        "samples",
        "dur s",
        format!("RMS {unit}"),
        "peak",
        "crest",
        "kurtosis",
        "f_m Hz",
        "A(f_m)",
        "A(2f_m)",
        "SER p",
        "SER w",
        "FM0 p",
        "FM4 p",
        "FM0 w",
        "FM4 w"
    );
    for x in &r.sensors {
        let c = &x.report;
        let line = |k: usize| c.mesh_lines.get(k);
        let ser = |sh: &str| {
            c.sideband_energy_ratio
                .iter()
                .find(|v| v.shaft == sh)
                .map(|v| v.ratio)
        };
        let sync = |sh: &str| c.synchronous.iter().find(|v| v.shaft == sh);
        let _ = writeln!(
            s,
            "{:<18} {:>8} {:>7.3} {:>10.4} {:>10.4} {:>6.2} {:>8.3} {:>10} {:>10} {:>10} {:>7} {:>7} {:>6} {:>6} {:>6} {:>6}",
            x.sensor_id,
            x.samples,
            x.duration_s,
            c.statistics.rms,
            c.statistics.peak,
            c.statistics.crest_factor,
            c.statistics.kurtosis,
            fmt_opt(line(0).map(|l| l.frequency), 2),
            fmt_opt(line(0).map(|l| l.amplitude), 4),
            fmt_opt(line(1).map(|l| l.amplitude), 4),
            fmt_opt(ser("pinion"), 3),
            fmt_opt(ser("wheel"), 3),
            fmt_opt(sync("pinion").map(|v| v.fm0), 2),
            fmt_opt(sync("pinion").map(|v| v.fm4), 2),
            fmt_opt(sync("wheel").map(|v| v.fm0), 2),
            fmt_opt(sync("wheel").map(|v| v.fm4), 2),
        );
    }
    let revs: Vec<String> = r
        .sensors
        .first()
        .map(|x| {
            x.report
                .synchronous
                .iter()
                .map(|v| {
                    format!(
                        "{} {} revolutions × {} points",
                        v.shaft, v.revolutions, v.points
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    if !revs.is_empty() {
        let _ = writeln!(s, "time-synchronous averages: {}", revs.join(", "));
    }
    let _ = writeln!(
        s,
        "SER: sideband energy ratio, f_m ± 1…6 f_r of the pinion (p) / wheel (w) shaft; FM0 / FM4 of the TSA"
    );
    if !r.bearings.is_empty() {
        let _ = writeln!(
            s,
            "\nbearing defect frequencies at this run's speed (geometry from the parameters):"
        );
        s.push_str(&super::bearings::table(&r.bearings));
    }
    let any_sync = r.sensors.iter().any(|x| !x.report.synchronous.is_empty());
    if any_sync {
        let _ = writeln!(
            s,
            "\n{:<18} {:<7} {:>8} {:>8} {:>8} {:>8} {:>7} {:>9} {:>6} {:>9}",
            "TSA indicators",
            "shaft",
            "FM4",
            "NA4",
            "M6A",
            "M8A",
            "ER",
            "event deg",
            "tooth",
            "peak/RMS"
        );
        for x in &r.sensors {
            for v in &x.report.synchronous {
                let i = &v.indicators;
                let _ = writeln!(
                    s,
                    "{:<18} {:<7} {:>8.3} {:>8} {:>8} {:>8} {:>7} {:>9} {:>6} {:>9}",
                    x.sensor_id,
                    v.shaft,
                    v.fm4,
                    fmt_opt(i.na4, 3),
                    fmt_opt(i.m6a, 2),
                    fmt_opt(i.m8a, 1),
                    fmt_opt(i.energy_ratio, 3),
                    fmt_opt(i.event.map(|e| e.angle_deg), 1),
                    i.event
                        .map(|e| e.tooth.to_string())
                        .unwrap_or_else(|| "-".into()),
                    fmt_opt(i.event.map(|e| e.peak_ratio), 2),
                );
            }
        }
        let _ = writeln!(
            s,
            "NA4: kurtosis of the residual (TSA − mesh harmonics), one record; M6A, M8A: 6th, 8th \
             normalised moments of the difference signal (Gaussian 3 / 15 / 105); ER: RMS(difference) \
             / RMS(mesh harmonics); event: peak of the difference signal's envelope, degrees after \
             the tachometer pulse, tooth k at 360 k / z"
        );
    }
    let any_env = r.sensors.iter().any(|x| x.report.envelope.is_some());
    if any_env {
        let _ = writeln!(
            s,
            "\n{:<18} {:>15} {:>7} {:<9} {:>14} {:>14} {:>14} {:>14} {:>14}",
            "envelope", "band Hz", "SK", "bearings", "FTF", "BPFO", "BPFI", "BSF", "2xBSF"
        );
        for x in &r.sensors {
            let Some(e) = &x.report.envelope else {
                continue;
            };
            let band = format!("{:.0}-{:.0}", e.band_low_hz, e.band_high_hz);
            if x.report.bearing_lines.is_empty() {
                let _ = writeln!(
                    s,
                    "{:<18} {:>15} {:>7.2}",
                    x.sensor_id, band, e.spectral_kurtosis
                );
            }
            // Bearings 1, 2 (and 3, 4) share size and shaft, so their lines coincide: one row
            // per shaft.
            for (shaft, names) in [("pinion", "1, 2"), ("wheel", "3, 4")] {
                let Some(b) = x.report.bearing_lines.iter().find(|b| b.shaft == shaft) else {
                    continue;
                };
                let cell = |label: &str| {
                    b.envelope_lines
                        .iter()
                        .find(|l| l.label == label)
                        .map(|l| format!("{:.4}({:.1}x)", l.amplitude, l.ratio_to_floor))
                        .unwrap_or_else(|| "-".into())
                };
                let _ = writeln!(
                    s,
                    "{:<18} {:>15} {:>7.2} {:<9} {:>14} {:>14} {:>14} {:>14} {:>14}",
                    x.sensor_id,
                    band,
                    e.spectral_kurtosis,
                    names,
                    cell("FTF"),
                    cell("BPFO"),
                    cell("BPFI"),
                    cell("BSF"),
                    cell("2xBSF"),
                );
            }
        }
        let _ = writeln!(
            s,
            "envelope: band of highest spectral kurtosis (or --band), Hilbert envelope, Hann \
             amplitude spectrum; each line: the strongest bin within ±max(1 %, 2 bins), in {unit} \
             (× the envelope spectrum's median floor)"
        );
    }
    s
}

/// Spectrum points (f, A) up to `fmax` on a dB scale re 1 unit (floored 140 dB below the
/// largest) or linear.
fn spectrum_points(
    sp: &gearbox_sim::analysis::spectrum::Spectrum,
    fmin: f64,
    fmax: f64,
    db: bool,
) -> Vec<(f64, f64)> {
    let pts: Vec<(f64, f64)> = sp
        .amplitudes
        .iter()
        .enumerate()
        .map(|(k, &a)| (sp.frequency(k), a))
        .filter(|(f, _)| *f >= fmin && *f <= fmax)
        .collect();
    if !db {
        return pts;
    }
    let top = pts.iter().map(|p| p.1).fold(0.0f64, f64::max);
    let floor = if top > 0.0 { top * 1e-7 } else { 1e-12 };
    pts.into_iter()
        .map(|(f, a)| (f, 20.0 * a.max(floor).log10()))
        .collect()
}

fn plot(path: &Path, r: &Report, db: bool) -> Result<(), gearbox_sim::plot::PlotError> {
    let mut panels = Vec::new();
    let scale = |unit: &str| {
        if db {
            format!("amplitude (dB re 1 {unit})")
        } else {
            format!("amplitude ({unit})")
        }
    };
    for x in &r.sensors {
        let c = &x.report;
        let nyq = 0.5 * x.sample_rate_hz;
        let fmax = r
            .mesh_frequency_hz
            .map(|f| (5.5 * f).min(nyq))
            .unwrap_or(nyq);
        let mut sp = Panel::new(
            format!(
                "{}: spectrum (Hann, Δf = {:.2} Hz)",
                x.sensor_id, c.resolution_hz
            ),
            "frequency (Hz)",
            scale(&x.unit),
        )
        .with(Series::line(
            "",
            spectrum_points(&c.spectrum, 0.0, fmax, db),
        ));
        if let Some(fm) = r.mesh_frequency_hz {
            for k in (1..=5).filter(|&k| k as f64 * fm <= fmax) {
                sp = sp.with_marker(k as f64 * fm, format!("{k}f_m"), 0);
            }
        }
        panels.push(sp);
        // Sidebands about f_m.
        match (r.mesh_frequency_hz, r.shaft_frequencies_hz) {
            (Some(fm), Some([f1, f2])) => {
                let (lo, hi) = (fm - 6.5 * f1, (fm + 6.5 * f1).min(nyq));
                let mut zp = Panel::new(
                    format!(
                        "{}: about f_m, sidebands f_m ± k·f_r1 (pinion) and ± k·f_r2 (wheel)",
                        x.sensor_id
                    ),
                    "frequency (Hz)",
                    scale(&x.unit),
                )
                .with(Series::line("", spectrum_points(&c.spectrum, lo, hi, db)))
                .with_marker(fm, "f_m", 0);
                for k in 1..=3 {
                    let kf = k as f64;
                    zp = zp
                        .with_marker(fm - kf * f1, format!("-{k}f_r1"), 1)
                        .with_marker(fm + kf * f1, format!("+{k}f_r1"), 1);
                }
                for k in 1..=2 {
                    let kf = k as f64;
                    zp = zp
                        .with_marker(fm - kf * f2, format!("-{k}f_r2"), 2)
                        .with_marker(fm + kf * f2, format!("+{k}f_r2"), 2);
                }
                panels.push(zp);
            }
            _ => panels.push(Panel::new(
                format!("{}: f_m unknown, no sidebands", x.sensor_id),
                "frequency (Hz)",
                scale(&x.unit),
            )),
        }
        // Envelope spectrum with the bearing lines: the sensor's own shaft's bearings (1× and
        // 2×), the other shaft's 1× lines.
        let own = x
            .frame_id
            .strip_prefix("bearing")
            .and_then(|n| n.parse::<usize>().ok())
            .map(|n| if n >= 3 { "wheel" } else { "pinion" })
            .unwrap_or("pinion");
        match (&c.envelope, &c.envelope_spectrum) {
            (Some(e), Some(es)) => {
                let top = c
                    .bearing_lines
                    .iter()
                    .map(|b| 2.0 * b.frequencies.bpfi_hz.max(b.frequencies.bpfo_hz))
                    .fold(0.0f64, f64::max);
                let emax = if top > 0.0 {
                    (1.15 * top).min(nyq)
                } else {
                    2000.0f64.min(nyq)
                };
                let mut ep = Panel::new(
                    format!(
                        "{}: envelope spectrum, band {:.0}–{:.0} Hz ({}, SK {:.2})",
                        x.sensor_id,
                        e.band_low_hz,
                        e.band_high_hz,
                        e.band_rule,
                        e.spectral_kurtosis
                    ),
                    "frequency (Hz)",
                    scale(&x.unit),
                )
                .with(Series::line("", spectrum_points(es, 0.0, emax, db)));
                for shaft in ["pinion", "wheel"] {
                    let Some(b) = c.bearing_lines.iter().find(|b| b.shaft == shaft) else {
                        continue;
                    };
                    let tag = if shaft == "pinion" { "p" } else { "w" };
                    let group = if shaft == "pinion" { 1 } else { 2 };
                    for (name, f) in b.frequencies.lines() {
                        ep = ep.with_marker(f, format!("{tag} {name}"), group);
                        if shaft == own {
                            ep = ep.with_marker(2.0 * f, format!("{tag} 2{name}"), group);
                        }
                    }
                }
                panels.push(ep);
            }
            _ => panels.push(Panel::new(
                format!("{}: no envelope (signal too short)", x.sensor_id),
                "frequency (Hz)",
                scale(&x.unit),
            )),
        }
        let tsa = c.synchronous.iter().find(|v| v.shaft == "pinion");
        let mut tp = Panel::new(
            match tsa {
                Some(v) => format!(
                    "{}: pinion TSA ({} revs), FM4 {:.2}, NA4 {}, ER {}",
                    x.sensor_id,
                    v.revolutions,
                    v.fm4,
                    fmt_opt(v.indicators.na4, 2),
                    fmt_opt(v.indicators.energy_ratio, 3)
                ),
                None => format!("{}: no pinion tachometer, no TSA", x.sensor_id),
            },
            "pinion angle after the tachometer pulse (deg)",
            format!("acceleration ({})", x.unit),
        );
        if let Some(v) = tsa {
            let n = v.tsa.len() as f64;
            let pts = |y: &[f64]| -> Vec<(f64, f64)> {
                y.iter()
                    .enumerate()
                    .map(|(j, &a)| (360.0 * j as f64 / n, a))
                    .collect()
            };
            tp = tp
                .with(Series::line("TSA", pts(&v.tsa)))
                .with(Series::line("difference", pts(&v.difference)));
            if let Some(e) = v.indicators.event {
                tp = tp.with_marker(e.angle_deg, format!("tooth {}", e.tooth), 0);
            }
        }
        panels.push(tp);
    }
    draw_panels(path, &panels, 2, (800, 300))
}
