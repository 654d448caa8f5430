//! `gearbox-sim simulate`: one fixed-speed run of the 24-DOF model with its nonlinear
//! analysis, written as `summary.json` and figures.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use gearbox_sim::analysis::spectrum::Window;
use gearbox_sim::analysis::stft::stft;
use gearbox_sim::plot::{draw_heatmap, draw_panels, HeatMap, Panel, Series};
use gearbox_sim::study::{self, CaseSettings};
use serde::Serialize;

use super::{record, write_file, CliError, ParamArgs};

#[derive(Debug, Clone, Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub params: ParamArgs,
    /// Pinion speed, r/min (default: the parameter `speed_rpm`).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    pub speed_rpm: Option<f64>,
    /// Wear level N_s, mesh cycles per pinion tooth (default: the parameter `wear_cycles`).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub wear_cycles: Option<f64>,
    /// Simulated time, s (a fifth of it, at least 200 mesh periods, is discarded as transient).
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 1.0,
        allow_negative_numbers = true
    )]
    pub duration: f64,
    /// Output folder for summary.json and the figures.
    #[arg(long, value_name = "DIR", default_value = "out/simulate")]
    pub out: PathBuf,
    /// Skip the top Lyapunov exponent (halves the run time).
    #[arg(long)]
    pub no_lyapunov: bool,
    /// Do not record the bag (a rosbag2 bag of every sensor, tachometer and state topic).
    #[arg(long)]
    pub no_bag: bool,
    /// Where the bag goes (default `DIR/bag`; replaced if it exists).
    #[arg(long, value_name = "BAG_DIR")]
    pub bag: Option<PathBuf>,
    /// Also write the sensor signals to FILE as CSV: `sample,time_s,<sensor>_m_per_s2,…`
    /// (the same float32 values as the bag's AccelerationBlock messages).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Simulated time of the recorded telemetry (bag, CSV), s (default: --duration).
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    pub record_duration: Option<f64>,
}

/// `summary.json`.
#[derive(Debug, Serialize)]
struct Summary {
    speed_rpm: f64,
    wear_cycles: f64,
    mesh_frequency_hz: f64,
    shaft_frequencies_hz: [f64; 2],
    motion: String,
    period: Option<usize>,
    lyapunov_exponent_per_s: Option<f64>,
    /// Peak-to-peak of x_n over the recorded periods, m.
    peak_to_peak_displacement_m: f64,
    peak_to_peak_quantity: &'static str,
    /// Spacing of the dominant sideband family around f_m, Hz (null: only f_m and harmonics).
    sideband_interval_hz: Option<f64>,
    sideband_interval: String,
    dominant_frequency_hz: Option<f64>,
    /// Simulated seconds per wall-clock second of the trajectory (one core, no analysis).
    realtime_factor: f64,
    step_s: f64,
    steps_per_mesh_period: usize,
    transient_s: f64,
    recorded_s: f64,
    mean_mesh_force_n: f64,
    static_mesh_force_n: f64,
    /// Shares of the recorded steps with the drive flanks in contact, the teeth separated
    /// (inside the backlash) and the back flanks in contact; extreme mesh forces.
    contact: gearbox_sim::study::ContactStats,
    classification: gearbox_sim::analysis::classify::Classification,
    sidebands: Option<gearbox_sim::analysis::spectrum::SidebandReport>,
}

pub fn run(args: &SimulateArgs) -> Result<(), CliError> {
    let mut layers = args.params.layers()?;
    if let Some(s) = args.speed_rpm {
        layers.set_value("--speed-rpm", "speed_rpm", serde_json::json!(s))?;
    }
    if let Some(n) = args.wear_cycles {
        layers.set_value("--wear-cycles", "wear_cycles", serde_json::json!(n))?;
    }
    let params = layers.validate()?;
    for (flag, d) in [
        ("--duration", Some(args.duration)),
        ("--record-duration", args.record_duration),
    ] {
        if let Some(d) = d.filter(|d| !(d.is_finite() && *d > 0.0 && *d <= 3600.0)) {
            return Err(CliError::Input(format!(
                "{flag} {d}: must be a number of seconds in (0, 3600]"
            )));
        }
    }
    let f_m = study::mesh_frequency(&params);
    let shafts = study::shaft_frequencies(&params);
    let settings = CaseSettings::for_duration(args.duration, f_m);
    let wear = params.operating.wear_cycles;
    eprintln!(
        "simulate: {:.1} r/min (f_m = {f_m:.1} Hz), N_s = {wear:.3e}, {:.3} s ({} transient + {} recorded mesh periods)",
        crate_rpm(&params),
        args.duration,
        settings.transient_periods,
        settings.record_periods
    );
    let tables = gearbox_sim::telemetry::mesh_tables(&params, wear)
        .map_err(|e| CliError::Run(e.to_string()))?;
    let mut sim = gearbox_sim::telemetry::faulted_simulation(&params, tables.clone())
        .map_err(|e| CliError::Run(e.to_string()))?;
    let run_err = |e: study::StudyError| CliError::Run(e.to_string());
    let started = Instant::now();
    let rec = study::record(&mut sim, &settings).map_err(run_err)?;
    let wall = started.elapsed().as_secs_f64();
    let lambda = if args.no_lyapunov {
        None
    } else {
        Some(
            study::lyapunov_exponent(&mut sim, settings.lyapunov_periods, settings.lyapunov_d0)
                .map_err(run_err)?,
        )
    };
    let a = study::analyse(&rec, lambda, f_m, shafts, true).map_err(run_err)?;
    let spp = study::steps_per_period(&sim).map_err(run_err)?;
    let summary = Summary {
        speed_rpm: crate_rpm(&params),
        wear_cycles: wear,
        mesh_frequency_hz: f_m,
        shaft_frequencies_hz: shafts,
        motion: a.classification.motion.as_str().to_string(),
        period: a.classification.motion.period(),
        lyapunov_exponent_per_s: lambda,
        peak_to_peak_displacement_m: a.peak_to_peak_displacement_m,
        peak_to_peak_quantity: "x_n: dynamic mesh displacement along the normal line of action (SPEC §5), over the recorded periods",
        sideband_interval_hz: a.sidebands.as_ref().and_then(|s| s.dominant_spacing),
        sideband_interval: a.sidebands.as_ref().map(|s| s.dominant.label()).unwrap_or_else(|| "none".into()),
        dominant_frequency_hz: a.dominant_frequency_hz,
        realtime_factor: rec.simulated / wall.max(1e-9),
        step_s: sim.step_size(),
        steps_per_mesh_period: spp,
        transient_s: settings.transient_periods as f64 * rec.mesh_period,
        recorded_s: settings.record_periods as f64 * rec.mesh_period,
        mean_mesh_force_n: rec.force.iter().sum::<f64>() / rec.force.len() as f64,
        contact: rec.contact,
        static_mesh_force_n: sim.model().static_mesh_force(),
        classification: a.classification.clone(),
        sidebands: a.sidebands.clone(),
    };
    let json = serde_json::to_string_pretty(&summary).map_err(|e| CliError::Run(e.to_string()))?;
    write_file(&args.out.join("summary.json"), json.as_bytes())?;
    // (write_file created the folder the figures go to.)
    figures(&args.out, &rec, &a, f_m).map_err(|e| CliError::Run(e.to_string()))?;
    println!(
        "motion {} | λ₁ {} | x_n peak-to-peak {:.2} µm | sidebands {} | real-time factor {:.2}",
        summary.motion,
        lambda
            .map(|l| format!("{l:.1} 1/s"))
            .unwrap_or_else(|| "not computed".into()),
        summary.peak_to_peak_displacement_m * 1e6,
        summary.sideband_interval,
        summary.realtime_factor
    );
    println!("wrote {}/summary.json and figures", args.out.display());
    let targets = record::Targets {
        #[cfg(feature = "bag")]
        bag: (!args.no_bag).then(|| args.bag.clone().unwrap_or_else(|| args.out.join("bag"))),
        csv: args.csv.clone(),
        #[cfg(feature = "bag")]
        description: gearbox_sim::description::record(&layers, &params),
    };
    #[cfg(feature = "bag")]
    let any = targets.bag.is_some() || targets.csv.is_some();
    #[cfg(not(feature = "bag"))]
    let any = targets.csv.is_some();
    if any {
        let duration = args.record_duration.unwrap_or(args.duration);
        let o = record::record(&params, tables, duration, &targets)?;
        let mut wrote = Vec::new();
        #[cfg(feature = "bag")]
        if let Some(b) = &o.bag {
            wrote.push(format!(
                "the bag {} ({} messages, {} topics)",
                b.dir.display(),
                b.message_count,
                b.topic_message_counts.len()
            ));
        }
        if let Some(c) = &targets.csv {
            wrote.push(format!("{} ({} rows)", c.display(), o.csv_rows));
        }
        let wrote = wrote.join(" and ");
        if let Some(signal) = o.interrupted {
            return Err(CliError::Interrupted {
                signal,
                message: format!(
                    "interrupted by {} after {:.3} s of {duration} s of telemetry: finished {wrote}",
                    record::signal_name(signal),
                    o.simulated_s
                ),
            });
        }
        println!("wrote {wrote}");
    }
    Ok(())
}

fn crate_rpm(p: &gearbox_sim::config::Params) -> f64 {
    gearbox_sim::config::rad_per_s_to_rpm(p.operating.pinion_speed)
}

fn figures(
    dir: &Path,
    rec: &study::Record,
    a: &study::CaseAnalysis,
    f_m: f64,
) -> Result<(), gearbox_sim::plot::PlotError> {
    let spp = (rec.mesh_period / rec.dt).round() as usize;
    let n = rec.x_n.len();
    let tail = (30 * spp).min(n);
    let t = |k: usize| (rec.t0 + k as f64 * rec.dt) * 1e3;
    let ts = Panel::new(
        "Dynamic mesh displacement (last 30 mesh periods)",
        "time (ms)",
        "x_n (µm)",
    )
    .with(Series::line(
        "x_n",
        (n - tail..n).map(|k| (t(k), rec.x_n[k] * 1e6)).collect(),
    ));
    let fm = Panel::new("Mesh force", "time (ms)", "F_m (N)").with(Series::line(
        "F_m",
        (n - tail..n).map(|k| (t(k), rec.force[k])).collect(),
    ));
    let py = Panel::new("Pinion lateral displacement", "time (ms)", "y₁ (µm)").with(Series::line(
        "y₁",
        (n - tail..n)
            .map(|k| (t(k), rec.pinion_y[k] * 1e6))
            .collect(),
    ));
    draw_panels(&dir.join("time_series.png"), &[ts, fm, py], 1, (1100, 330))?;
    let portrait = Panel::new("Phase portrait", "x_n (µm)", "dx_n/dt (mm/s)")
        .with(Series::line(
            "trajectory",
            (0..n)
                .map(|k| (rec.x_n[k] * 1e6, rec.v_n[k] * 1e3))
                .collect(),
        ))
        .with(Series::dots(
            "Poincaré points",
            rec.section
                .iter()
                .map(|p| (p[0] * 1e6, p[1] * 1e3))
                .collect(),
        ));
    let poincare = Panel::new(
        format!(
            "Poincaré section (once per mesh period): {}",
            a.classification.motion
        ),
        "x_n (µm)",
        "dx_n/dt (mm/s)",
    )
    .with(Series::dots(
        "",
        rec.section
            .iter()
            .map(|p| (p[0] * 1e6, p[1] * 1e3))
            .collect(),
    ));
    draw_panels(&dir.join("phase_portrait.png"), &[portrait], 1, (900, 700))?;
    draw_panels(&dir.join("poincare.png"), &[poincare], 1, (900, 700))?;
    if let Some(s) = &a.spectrum {
        let fmax = 4.5 * f_m;
        let pts: Vec<(f64, f64)> = s
            .amplitudes
            .iter()
            .enumerate()
            .map(|(k, v)| (s.frequency(k), v * 1e6))
            .filter(|(f, _)| *f <= fmax)
            .collect();
        let title = format!(
            "Spectrum of x_n (Hann): f_m = {:.0} Hz, sidebands {}",
            f_m,
            a.sidebands
                .as_ref()
                .map(|b| b.dominant.label())
                .unwrap_or_default()
        );
        let sp =
            Panel::new(title, "frequency (Hz)", "amplitude (µm)").with(Series::line("x_n", pts));
        draw_panels(&dir.join("spectrum.png"), &[sp], 1, (1100, 500))?;
    }
    // Time–frequency map: STFT frames of 8 mesh periods, hop 2 periods, up to 4.5 f_m.
    let frame = (8 * spp).min(n / 2).max(16);
    let mean = rec.x_n.iter().sum::<f64>() / n as f64;
    let centred: Vec<f64> = rec.x_n.iter().map(|v| (v - mean) * 1e6).collect();
    if let Ok(map) = stft(
        &centred,
        1.0 / rec.dt,
        frame,
        (2 * spp).max(1),
        Window::Hann,
    ) {
        let fmax_bin = ((4.5 * f_m) / (1.0 / rec.dt / frame as f64)).ceil() as usize;
        let nb = map.n_bins().min(fmax_bin.max(2));
        let times: Vec<f64> = map.times.iter().map(|t| (rec.t0 + t) * 1e3).collect();
        let mut vals = Vec::with_capacity(times.len() * nb);
        for f in 0..map.n_frames() {
            if let Some(fr) = map.frame(f) {
                vals.extend_from_slice(&fr[..nb]);
            }
        }
        let heat = HeatMap {
            title: "Time–frequency map of x_n (STFT, 8 mesh periods per frame)".into(),
            x_label: "time (ms)".into(),
            y_label: "frequency (Hz)".into(),
            x: &times,
            y: &map.frequencies[..nb],
            values: &vals,
            unit: "µm".into(),
        };
        draw_heatmap(&dir.join("time_frequency.png"), &heat, (1100, 600))?;
    }
    Ok(())
}
