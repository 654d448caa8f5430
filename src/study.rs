//! The study's experiments on the 24-DOF model (pure: no files, threads or clocks): a
//! fixed-speed run with its Poincaré section, spectrum, top Lyapunov exponent and motion
//! class, as `simulate` reports it, and the lighter per-speed run a bifurcation sweep makes.
//!
//! # What is measured
//! - The response is the dynamic mesh displacement x_n (SPEC §5, m): the relative
//!   displacement of the teeth along the normal line of action, the coordinate the mesh force
//!   acts on. Its peak-to-peak over the recorded periods is what we compare with the study's
//!   Table 3 "peak-to-peak vibration displacement".
//! - Poincaré section: (x_n, ẋ_n) once per mesh period (the step divides the mesh period, so
//!   the section is taken exactly at a step).
//! - Top Lyapunov exponent: Benettin's two-trajectory renormalisation once per mesh period,
//!   with the distance in metres (rotations × the gear's base radius, velocities ÷ 2πf_m) on
//!   the state with the gear pair's rigid-body rotation projected out (the speed-regulated
//!   mode, see [`lyapunov_exponent_with`]); nonlinear equations only, so it is valid across the
//!   backlash.
//! - Spectrum of x_n (Hann, amplitude in m) over a whole number of mesh periods divisible by
//!   1…8 and by the tooth numbers' shaft ratios, so f_m, f_m/q and f_r fall on bins.

use serde::Serialize;

use crate::analysis::classify::{
    classify_with_resolution, Classification, ClassifierSettings, Motion,
};
use crate::analysis::spectrum::{
    SidebandReport, SidebandSearch, Spectrum, SpectrumAnalyzer, Window,
};
use crate::analysis::AnalysisError;
use crate::config::Params;
use crate::dynamics::dof::{Dof, N_STATE};
use crate::dynamics::simulator::Simulation;
use crate::error::DynamicsError;
use crate::gear::mesh::MeshTables;

/// Section resolution relative to the vibration amplitude: Poincaré points closer than 2 % of
/// the trajectory's peak-to-peak range (in x_n and in ẋ_n) are one point. The rollers' cage
/// frequencies are incommensurate with the mesh frequency, so the bearings' varying
/// compliance spreads every mesh-periodic orbit into small closed curves; below this size the
/// spread is read as that modulation, not as a different motion (and `section_spread` in the
/// results shows it).
pub const SECTION_RESOLUTION: f64 = 0.02;

/// What a case failed on.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    /// The step does not divide the mesh period (the section needs it).
    #[error("steps per mesh period {steps} must be a whole number ≥ 8 (step {step} s, mesh period {period} s)")]
    Step { steps: f64, step: f64, period: f64 },
}

/// How long and what to record.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CaseSettings {
    /// Mesh periods discarded before recording.
    pub transient_periods: usize,
    /// Mesh periods recorded (time series, section, spectrum).
    pub record_periods: usize,
    /// Mesh periods of Lyapunov renormalisation (0: not computed).
    pub lyapunov_periods: usize,
    /// Keep every n-th step in the time series.
    pub decimation: usize,
    /// Initial separation of the Lyapunov trajectories, m.
    pub lyapunov_d0: f64,
}

impl CaseSettings {
    /// `simulate`'s defaults for a run of `duration` seconds at mesh frequency `f_m` (Hz):
    /// a fifth of it (at least 200 periods) is transient; the rest is recorded, rounded down to
    /// a multiple of 1680 = lcm(1…8, 48) periods when it is long enough (lines on bins).
    pub fn for_duration(duration: f64, f_m: f64) -> Self {
        let total = (duration * f_m).round().max(400.0) as usize;
        let transient = (total / 5).max(200);
        let mut record = total.saturating_sub(transient).max(64);
        for block in [1680usize, 840, 120, 24] {
            if record >= block {
                record -= record % block;
                break;
            }
        }
        Self {
            transient_periods: transient,
            record_periods: record,
            lyapunov_periods: record.clamp(100, 600),
            decimation: 1,
            lyapunov_d0: 1e-10,
        }
    }

    /// A sweep point: 400 transient periods, 240 recorded, 300 for the Lyapunov exponent.
    pub fn sweep(lyapunov: bool) -> Self {
        Self {
            transient_periods: 400,
            record_periods: 240,
            lyapunov_periods: if lyapunov { 300 } else { 0 },
            decimation: 1,
            lyapunov_d0: 1e-10,
        }
    }
}

/// The recorded trajectory of a case.
#[derive(Debug, Clone)]
pub struct Record {
    /// Sample interval of the time series, s.
    pub dt: f64,
    /// Time of the first sample, s.
    pub t0: f64,
    /// x_n, m.
    pub x_n: Vec<f64>,
    /// ẋ_n, m/s.
    pub v_n: Vec<f64>,
    /// Mesh force F_m, N.
    pub force: Vec<f64>,
    /// Pinion lateral displacement along y, m.
    pub pinion_y: Vec<f64>,
    /// Poincaré points (x_n, ẋ_n), once per mesh period.
    pub section: Vec<[f64; 2]>,
    /// Mesh periods after which the excitation repeats (the tables' hunting period: 1 for
    /// identical teeth, lcm(z₁, z₂) with per-tooth state): the classifier takes every
    /// `section_period`-th point of `section`, a section once per excitation period.
    pub section_period: usize,
    /// Mesh period, s.
    pub mesh_period: f64,
    /// Simulated seconds (transient + record).
    pub simulated: f64,
    /// How the teeth were in contact over the recorded steps.
    pub contact: ContactStats,
}

/// Contact regime over a recording, as shares of the RK4 steps (Kahraman & Singh's
/// no-impact / single-sided / double-sided impact classes): drive flanks in contact, teeth
/// separated inside the backlash, back flanks in contact; and the extreme mesh forces.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct ContactStats {
    pub drive_share: f64,
    pub separated_share: f64,
    pub back_share: f64,
    /// Smallest and largest mesh force F_m, N.
    pub min_force_n: f64,
    pub max_force_n: f64,
}

/// Steps per mesh period of a simulation (must be whole).
pub fn steps_per_period(sim: &Simulation) -> Result<usize, StudyError> {
    let period = mesh_period(sim);
    let steps = period / sim.step_size();
    if (steps - steps.round()).abs() > 1e-6 || steps.round() < 8.0 {
        return Err(StudyError::Step {
            steps,
            step: sim.step_size(),
            period,
        });
    }
    Ok(steps.round() as usize)
}

/// Mesh period at the simulation's commanded speed, s.
pub fn mesh_period(sim: &Simulation) -> f64 {
    2.0 * std::f64::consts::PI / (sim.model().z1 * sim.pinion_speed())
}

/// Runs the transient, then records `settings.record_periods` periods.
pub fn record(sim: &mut Simulation, settings: &CaseSettings) -> Result<Record, StudyError> {
    let spp = steps_per_period(sim)?;
    sim.advance(settings.transient_periods * spp)?;
    let dec = settings.decimation.max(1);
    let n = settings.record_periods * spp / dec;
    let mut r = Record {
        dt: sim.step_size() * dec as f64,
        t0: sim.time(),
        x_n: Vec::with_capacity(n),
        v_n: Vec::with_capacity(n),
        force: Vec::with_capacity(n),
        pinion_y: Vec::with_capacity(n),
        section: Vec::with_capacity(settings.record_periods),
        section_period: sim.tables().hunting_period(),
        mesh_period: mesh_period(sim),
        simulated: 0.0,
        contact: ContactStats::default(),
    };
    let backlash = if sim.model().switches.backlash {
        sim.model().backlash
    } else {
        0.0
    };
    let (mut drive, mut separated, mut back) = (0usize, 0usize, 0usize);
    let (mut f_min, mut f_max) = (f64::INFINITY, f64::NEG_INFINITY);
    let total = settings.record_periods * spp;
    for k in 0..total {
        let (on_section, on_sample) = (k % spp == 0, k % dec == 0);
        {
            let m = sim.mesh_state();
            if m.k_engaged == 0.0 {
                separated += 1;
            } else if m.x_n > backlash {
                drive += 1;
            } else {
                back += 1;
            }
            f_min = f_min.min(m.force);
            f_max = f_max.max(m.force);
            if on_section {
                r.section.push([m.x_n, m.v_n]);
            }
            if on_sample {
                r.x_n.push(m.x_n);
                r.v_n.push(m.v_n);
                r.force.push(m.force);
                r.pinion_y.push(sim.displacement(Dof::G1Y));
            }
        }
        sim.step()?;
    }
    let share = |n: usize| n as f64 / total.max(1) as f64;
    r.contact = ContactStats {
        drive_share: share(drive),
        separated_share: share(separated),
        back_share: share(back),
        min_force_n: f_min,
        max_force_n: f_max,
    };
    r.simulated = sim.time();
    Ok(r)
}

/// Distance weights: translations 1, rotations × base radius, velocities ÷ 2πf_m (all → m).
fn weights(sim: &Simulation) -> [f64; N_STATE] {
    let m = sim.model();
    let w_m = 2.0 * std::f64::consts::PI / mesh_period(sim);
    let mut w = [1.0; N_STATE];
    for d in Dof::ALL {
        let len = match d {
            Dof::G1RX | Dof::G1RY | Dof::G1RZ => m.gears[0].r_base,
            Dof::G2RX | Dof::G2RY | Dof::G2RZ => m.gears[1].r_base,
            _ => 1.0,
        };
        w[d.pos()] = len;
        w[d.vel()] = len / w_m;
    }
    w
}

fn distance(a: &[f64; N_STATE], b: &[f64; N_STATE], w: &[f64; N_STATE]) -> f64 {
    a.iter()
        .zip(b)
        .zip(w)
        .map(|((x, y), w)| ((x - y) * w).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Removes the rigid-body rotation of the gear pair from a state difference `delta` (in
/// place): the mode θ₁z = ρ/R_b1, θ₂z = ρ/R_b2 (both gears turning together, R_b1θ₁z −
/// R_b2θ₂z = 0, invisible to x_n), in angle and in rate, by its projection in the kinetic-energy
/// inner product, ρ = (I₁δθ₁/R_b1 + I₂δθ₂/R_b2) / (I₁/R_b1² + I₂/R_b2²).
fn remove_rigid_mode(sim: &Simulation, delta: &mut [f64; N_STATE]) {
    let m = sim.model();
    let (i1, i2) = (m.gears[0].i_p, m.gears[1].i_p);
    let (r1, r2) = (m.gears[0].r_base, m.gears[1].r_base);
    let norm = i1 / (r1 * r1) + i2 / (r2 * r2);
    for (a, b) in [
        (Dof::G1RZ.pos(), Dof::G2RZ.pos()),
        (Dof::G1RZ.vel(), Dof::G2RZ.vel()),
    ] {
        let rho = (i1 * delta[a] / r1 + i2 * delta[b] / r2) / norm;
        delta[a] -= rho / r1;
        delta[b] -= rho / r2;
    }
}

/// Top Lyapunov exponent (1/s) of the vibration, rigid-body rotation removed
/// ([`lyapunov_exponent_with`] with `without_rigid_mode`).
pub fn lyapunov_exponent(sim: &mut Simulation, periods: usize, d0: f64) -> Result<f64, StudyError> {
    lyapunov_exponent_with(sim, periods, d0, true)
}

/// Top Lyapunov exponent (1/s) from the current state of `sim` (which it advances), by
/// Benettin's renormalisation once per mesh period over `periods` periods after 20 settling
/// periods. The perturbation starts along a fixed direction with equal weighted components.
///
/// With `without_rigid_mode`, the separation is measured and renormalised with the rigid-body
/// rotation of the gear pair projected out (`remove_rigid_mode`), i.e. in the vibratory
/// coordinates (every translation, tilt and the relative rotation that enters x_n). That mode
/// is the load's speed regulation, a critically damped mode with the time constant τ_reg
/// (10 ms): on the full state it is the slowest direction of every periodic motion and pins
/// λ₁ near −1/τ_reg, whatever the mesh does (measured: −76…−80 1/s at every speed and wear
/// level). The study's gear-pair model has no such mode (its DOFs are the relative vibration),
/// so its λ₁ compares with this one.
pub fn lyapunov_exponent_with(
    sim: &mut Simulation,
    periods: usize,
    d0: f64,
    without_rigid_mode: bool,
) -> Result<f64, StudyError> {
    let spp = steps_per_period(sim)?;
    let w = weights(sim);
    let mut other = sim.clone();
    let scale = d0 / (N_STATE as f64).sqrt();
    let mut delta = [0.0; N_STATE];
    for (i, v) in delta.iter_mut().enumerate() {
        let sign = if (i * 7 + 3) % 5 < 3 { 1.0 } else { -1.0 };
        *v = sign * scale / w[i];
    }
    if without_rigid_mode {
        remove_rigid_mode(sim, &mut delta);
    }
    let zero = [0.0; N_STATE];
    let d_start = distance(&delta, &zero, &w);
    let a = *sim.state();
    other.set_state(std::array::from_fn(|i| a[i] + delta[i] * d0 / d_start));
    let settle = 20;
    let mut sum = 0.0;
    for p in 0..settle + periods {
        sim.advance(spp)?;
        other.advance(spp)?;
        let (a, b) = (*sim.state(), *other.state());
        let mut delta: [f64; N_STATE] = std::array::from_fn(|i| b[i] - a[i]);
        if without_rigid_mode {
            remove_rigid_mode(sim, &mut delta);
        }
        let d = distance(&delta, &zero, &w);
        if d == 0.0 || !d.is_finite() {
            return Err(StudyError::Analysis(AnalysisError::ZeroSeparation {
                time: sim.time(),
            }));
        }
        if p >= settle {
            sum += (d / d0).ln();
        }
        other.set_state(std::array::from_fn(|i| a[i] + delta[i] * d0 / d));
    }
    Ok(sum / (periods as f64 * mesh_period(sim)))
}

/// Analysis of a recorded case.
#[derive(Debug, Clone, Serialize)]
pub struct CaseAnalysis {
    /// Motion class with its evidence.
    pub classification: Classification,
    /// Range of the Poincaré points over the range of the trajectory, per coordinate (x_n,
    /// ẋ_n): how far the section is from a set of points.
    pub section_spread: [f64; 2],
    /// Peak-to-peak of x_n over the record, m.
    pub peak_to_peak_displacement_m: f64,
    /// Sidebands around f_m in the x_n spectrum.
    pub sidebands: Option<SidebandReport>,
    /// Spectrum of x_n (amplitude, m).
    #[serde(skip)]
    pub spectrum: Option<Spectrum>,
    /// Strongest spectral line and its frequency (Hz), excluding DC.
    pub dominant_frequency_hz: Option<f64>,
}

/// Classifies, measures and (when `with_spectrum`) analyses the spectrum of a record.
/// `lambda` is the top Lyapunov exponent (1/s), if computed. `shaft_hz` = [f_r1, f_r2].
pub fn analyse(
    record: &Record,
    lambda: Option<f64>,
    f_m: f64,
    shaft_hz: [f64; 2],
    with_spectrum: bool,
) -> Result<CaseAnalysis, StudyError> {
    let lambda_t = lambda.map(|l| l * record.mesh_period);
    let ptp = crate::gear::summary::peak_to_peak(record.x_n.iter().copied());
    let ptp_v = crate::gear::summary::peak_to_peak(record.v_n.iter().copied());
    let resolution = [SECTION_RESOLUTION * ptp, SECTION_RESOLUTION * ptp_v];
    // One point per period of the excitation: per mesh period for identical teeth, per
    // hunting period when the teeth differ (a period-n motion is then n hunting periods).
    let section: Vec<[f64; 2]> = record
        .section
        .iter()
        .step_by(record.section_period.max(1))
        .copied()
        .collect();
    // A short run with per-tooth state has few hunting periods: look for periods up to half
    // of them (a period needs two repeats to be seen).
    let mut settings = ClassifierSettings::default();
    if record.section_period > 1 {
        settings.max_period = settings.max_period.min((section.len() / 2).max(1));
    }
    // Fewer than two excitation periods recorded (a short run with per-tooth state): nothing
    // can repeat, so the motion is unresolved rather than an error.
    let classification = if record.section_period > 1 && section.len() < 2 {
        Classification {
            motion: Motion::Unresolved,
            attractor_size: vec![0.0, 0.0],
            repeat_residuals: Vec::new(),
            curve_ratio: None,
            lambda_per_period: lambda_t,
        }
    } else {
        classify_with_resolution(&section, lambda_t, &settings, resolution)?
    };
    let size = &classification.attractor_size;
    let section_spread = [
        size[0] / ptp.max(f64::MIN_POSITIVE),
        size[1] / ptp_v.max(f64::MIN_POSITIVE),
    ];
    let (mut sidebands, mut spectrum, mut dominant) = (None, None, None);
    if with_spectrum {
        let mean = record.x_n.iter().sum::<f64>() / record.x_n.len() as f64;
        let centred: Vec<f64> = record.x_n.iter().map(|v| v - mean).collect();
        let mut an = SpectrumAnalyzer::new(centred.len(), 1.0 / record.dt, Window::Hann)?;
        let s = an.amplitude(&centred)?;
        sidebands = Some(s.sidebands(&SidebandSearch::new(f_m, &shaft_hz))?);
        dominant = s.peaks(0.0, 1).first().map(|p| p.frequency);
        spectrum = Some(s);
    }
    Ok(CaseAnalysis {
        classification,
        section_spread,
        peak_to_peak_displacement_m: ptp,
        sidebands,
        spectrum,
        dominant_frequency_hz: dominant,
    })
}

/// A sweep point: record and classify at one speed (and λ when asked).
#[derive(Debug, Clone, Serialize)]
pub struct SweepPointResult {
    pub speed_rpm: f64,
    pub motion: Motion,
    pub period: Option<usize>,
    pub lyapunov_exponent_per_s: Option<f64>,
    pub peak_to_peak_displacement_m: f64,
    /// Contact regime over the recorded periods.
    pub contact: ContactStats,
    /// Poincaré x_n values, m (the bifurcation diagram's points).
    pub section_x_n: Vec<f64>,
}

/// One sweep point at `speed_rpm` with mesh tables of the wear level (speed set on a copy).
pub fn sweep_point(
    params: &Params,
    tables: &MeshTables,
    speed_rpm: f64,
    settings: &CaseSettings,
) -> Result<SweepPointResult, StudyError> {
    let mut p = params.clone();
    p.operating.pinion_speed = crate::config::rpm_to_rad_per_s(speed_rpm);
    let mut sim = crate::telemetry::faulted_simulation(&p, tables.clone())?;
    let rec = record(&mut sim, settings)?;
    let lambda = if settings.lyapunov_periods > 0 {
        Some(lyapunov_exponent(
            &mut sim,
            settings.lyapunov_periods,
            settings.lyapunov_d0,
        )?)
    } else {
        None
    };
    let shafts = shaft_frequencies(&p);
    let a = analyse(&rec, lambda, mesh_frequency(&p), shafts, false)?;
    Ok(SweepPointResult {
        speed_rpm,
        motion: a.classification.motion,
        period: a.classification.motion.period(),
        lyapunov_exponent_per_s: lambda,
        peak_to_peak_displacement_m: a.peak_to_peak_displacement_m,
        contact: rec.contact,
        section_x_n: rec.section.iter().map(|p| p[0]).collect(),
    })
}

/// Mesh frequency z₁ n / 60 at the parameters' speed, Hz.
pub fn mesh_frequency(p: &Params) -> f64 {
    p.gear.z1 as f64 * p.operating.pinion_speed / (2.0 * std::f64::consts::PI)
}

/// Shaft frequencies [pinion, wheel], Hz.
pub fn shaft_frequencies(p: &Params) -> [f64; 2] {
    let f1 = p.operating.pinion_speed / (2.0 * std::f64::consts::PI);
    [f1, f1 * p.gear.z1 as f64 / p.gear.z2 as f64]
}
