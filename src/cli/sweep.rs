//! `gearbox-sim sweep`: bifurcation over speed for several wear levels, parallel over cores
//! (rayon), with a progress bar.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use gearbox_sim::analysis::bifurcation::motion_ranges;
use gearbox_sim::plot::{draw_panels, Panel, Series};
use gearbox_sim::study::{self, CaseSettings, SweepPointResult};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;

use super::{write_file, CliError, ParamArgs};

#[derive(Debug, Clone, Args)]
pub struct SweepArgs {
    #[command(flatten)]
    pub params: ParamArgs,
    /// Speeds FROM:TO:STEP in r/min (inclusive).
    #[arg(
        long,
        value_name = "FROM:TO:STEP",
        default_value = "5200:6400:10",
        allow_hyphen_values = true
    )]
    pub speed_rpm: String,
    /// Wear levels N_s, comma-separated.
    #[arg(
        long,
        value_name = "N[,N…]",
        default_value = "0,1e8,2e8,3e8",
        value_delimiter = ',',
        allow_negative_numbers = true
    )]
    pub wear_cycles: Vec<f64>,
    /// Compute the top Lyapunov exponent at every point (about doubles the time).
    #[arg(long)]
    pub lyapunov: bool,
    /// Output folder.
    #[arg(long, value_name = "DIR", default_value = "out/sweep")]
    pub out: PathBuf,
}

fn parse_range(text: &str) -> Result<Vec<f64>, CliError> {
    let bad = |why: &str| {
        CliError::Input(format!(
            "--speed-rpm {text}: {why} (expected FROM:TO:STEP in r/min)"
        ))
    };
    let parts: Vec<f64> = text
        .split(':')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad("not three numbers"))?;
    let [from, to, step] = parts[..] else {
        return Err(bad("not three numbers"));
    };
    if !(from.is_finite() && to.is_finite() && step.is_finite())
        || from <= 0.0
        || to < from
        || step <= 0.0
    {
        return Err(bad("need 0 < FROM ≤ TO and STEP > 0"));
    }
    let n = ((to - from) / step + 1e-9).floor() as usize + 1;
    if n > 100_000 {
        return Err(bad("more than 100 000 speeds"));
    }
    Ok((0..n).map(|k| from + k as f64 * step).collect())
}

#[derive(Debug, Serialize)]
struct PointOut {
    speed_rpm: f64,
    motion: &'static str,
    /// The motion class before the reduction to the study's four bands.
    class: String,
    period: Option<usize>,
    lyapunov_exponent_per_s: Option<f64>,
    peak_to_peak_displacement_m: f64,
    /// Share of the recorded steps with the teeth separated (inside the backlash) or in
    /// back-flank contact: 0 = no impacts.
    contact_loss_share: f64,
}

#[derive(Debug, Serialize)]
struct RangeOut {
    motion: &'static str,
    from_rpm: f64,
    to_rpm: f64,
}

#[derive(Debug, Serialize)]
struct LevelOut {
    wear_cycles: f64,
    points: Vec<PointOut>,
    ranges: Vec<RangeOut>,
}

pub fn run(args: &SweepArgs) -> Result<(), CliError> {
    let params = args.params.params()?;
    let speeds = parse_range(&args.speed_rpm)?;
    // Every speed goes through the same validation as the params file.
    for s in [speeds[0], speeds[speeds.len() - 1]] {
        let mut layers = args.params.layers()?;
        layers.set_value("--speed-rpm", "speed_rpm", serde_json::json!(s))?;
        layers.validate()?;
    }
    if args.wear_cycles.is_empty() || args.wear_cycles.iter().any(|n| !n.is_finite() || *n < 0.0) {
        return Err(CliError::Input(format!(
            "--wear-cycles {:?}: need one or more finite, non-negative numbers of cycles",
            args.wear_cycles
        )));
    }
    std::fs::create_dir_all(&args.out).map_err(|e| {
        CliError::Run(format!(
            "{}: cannot create the directory: {e}",
            args.out.display()
        ))
    })?;
    let started = Instant::now();
    // Per-tooth state (manufacturing errors, tooth faults) rides in the tables; the Poincaré
    // sections then sample once per hunting period (study::analyse).
    let model = gearbox_sim::gear::mesh::MeshModel::new(&params.mesh_params());
    for &n in &args.wear_cycles {
        model
            .admissible_wear(n)
            .map_err(|e| CliError::Input(format!("--wear-cycles {n:e}: {e}")))?;
    }
    let tables: Vec<_> = args
        .wear_cycles
        .par_iter()
        .map(|&n| {
            gearbox_sim::telemetry::mesh_tables(&params, n)
                .map_err(|e| CliError::Input(format!("--wear-cycles {n:e}: {e}")))
        })
        .collect::<Result<_, _>>()?;
    let settings = CaseSettings::sweep(args.lyapunov);
    let jobs: Vec<(usize, f64)> = (0..args.wear_cycles.len())
        .flat_map(|w| speeds.iter().map(move |&s| (w, s)))
        .collect();
    let bar = ProgressBar::new(jobs.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} points, eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let results: Vec<Result<SweepPointResult, String>> = jobs
        .par_iter()
        .map(|&(w, s)| {
            let r = study::sweep_point(&params, &tables[w], s, &settings)
                .map_err(|e| format!("N_s = {:e}, {s} r/min: {e}", args.wear_cycles[w]));
            bar.inc(1);
            r
        })
        .collect();
    bar.finish_and_clear();
    let mut levels = Vec::new();
    let mut csv = String::from("wear_cycles,speed_rpm,motion,period,lyapunov_exponent_per_s,peak_to_peak_displacement_m,section_index,section_x_n_m\n");
    let mut failures = Vec::new();
    for (w, &n) in args.wear_cycles.iter().enumerate() {
        let mut pts: Vec<SweepPointResult> = Vec::new();
        for (job, r) in jobs.iter().zip(&results) {
            if job.0 != w {
                continue;
            }
            match r {
                Ok(p) => pts.push(p.clone()),
                Err(e) => failures.push(e.clone()),
            }
        }
        for p in &pts {
            for (i, x) in p.section_x_n.iter().enumerate() {
                let _ = writeln!(
                    csv,
                    "{n:e},{},{},{},{},{:e},{i},{x:e}",
                    p.speed_rpm,
                    p.motion.as_str(),
                    p.period.map(|v| v.to_string()).unwrap_or_default(),
                    p.lyapunov_exponent_per_s
                        .map(|v| v.to_string())
                        .unwrap_or_default(),
                    p.peak_to_peak_displacement_m
                );
            }
        }
        let classes: Vec<(f64, _)> = pts.iter().map(|p| (p.speed_rpm, p.motion)).collect();
        let ranges = if classes.is_empty() {
            Vec::new()
        } else {
            motion_ranges(&classes).map_err(|e| CliError::Run(e.to_string()))?
        };
        levels.push(LevelOut {
            wear_cycles: n,
            points: pts
                .iter()
                .map(|p| PointOut {
                    speed_rpm: p.speed_rpm,
                    motion: gearbox_sim::analysis::bifurcation::MotionBand::from(p.motion).as_str(),
                    class: p.motion.as_str().to_string(),
                    period: p.period,
                    lyapunov_exponent_per_s: p.lyapunov_exponent_per_s,
                    peak_to_peak_displacement_m: p.peak_to_peak_displacement_m,
                    contact_loss_share: p.contact.separated_share + p.contact.back_share,
                })
                .collect(),
            ranges: ranges
                .iter()
                .map(|r| RangeOut {
                    motion: r.motion.as_str(),
                    from_rpm: r.from,
                    to_rpm: r.to,
                })
                .collect(),
        });
        plot_level(args, n, &pts)?;
    }
    write_file(&args.out.join("bifurcation.csv"), csv.as_bytes())?;
    let json = serde_json::to_string_pretty(&levels).map_err(|e| CliError::Run(e.to_string()))?;
    write_file(&args.out.join("regimes.json"), json.as_bytes())?;
    if args.lyapunov {
        plot_lyapunov(args, &levels)?;
    }
    for l in &levels {
        let ranges: Vec<String> = l
            .ranges
            .iter()
            .map(|r| format!("{} {:.0}–{:.0}", r.motion, r.from_rpm, r.to_rpm))
            .collect();
        println!("N_s = {:.1e}: {}", l.wear_cycles, ranges.join(" | "));
    }
    println!(
        "{} points in {:.1} s; wrote {}/regimes.json, bifurcation.csv and figures",
        jobs.len(),
        started.elapsed().as_secs_f64(),
        args.out.display()
    );
    if !failures.is_empty() {
        return Err(CliError::Run(format!(
            "{} point(s) failed, first: {}",
            failures.len(),
            failures[0]
        )));
    }
    Ok(())
}

fn plot_level(args: &SweepArgs, n: f64, pts: &[SweepPointResult]) -> Result<(), CliError> {
    let dots: Vec<(f64, f64)> = pts
        .iter()
        .flat_map(|p| p.section_x_n.iter().map(move |x| (p.speed_rpm, x * 1e6)))
        .collect();
    let title = format!("Bifurcation diagram, N_s = {n:.1e} (Poincaré x_n once per mesh period)");
    let panel = Panel::new(title, "pinion speed (r/min)", "x_n (µm)").with(Series::dots("", dots));
    let name = format!("bifurcation_{}.png", level_tag(n));
    draw_panels(&args.out.join(name), &[panel], 1, (1200, 650))
        .map_err(|e| CliError::Run(e.to_string()))
}

fn plot_lyapunov(args: &SweepArgs, levels: &[LevelOut]) -> Result<(), CliError> {
    let mut panel = Panel::new("Top Lyapunov exponent", "pinion speed (r/min)", "λ₁ (1/s)");
    for l in levels {
        panel = panel.with(Series::line(
            format!("N_s = {:.1e}", l.wear_cycles),
            l.points
                .iter()
                .filter_map(|p| p.lyapunov_exponent_per_s.map(|v| (p.speed_rpm, v)))
                .collect(),
        ));
    }
    draw_panels(&args.out.join("lyapunov.png"), &[panel], 1, (1200, 600))
        .map_err(|e| CliError::Run(e.to_string()))
}

fn level_tag(n: f64) -> String {
    if n == 0.0 {
        "healthy".into()
    } else {
        format!("{n:.0e}").replace('+', "")
    }
}
