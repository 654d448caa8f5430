//! A condition-monitoring report of one accelerometer signal: the statistics, the spectrum at
//! the mesh frequency and its harmonics, the sideband energy ratio, and with a tachometer the
//! time-synchronous average with FM0 / FM4 ([`super::indicators`] holds the formulas) and
//! NA4, M6A, M8A, ER and the once-per-revolution event ([`super::synchronous`]), and the
//! envelope spectrum with the amplitudes at each bearing's defect lines ([`super::envelope`],
//! [`crate::dynamics::bearing_kinematics`]). This is what `gearbox-sim analyze` computes per
//! sensor; it takes plain slices and knows nothing of bags.
//!
//! The mesh frequency is an input: a diagnosis tool takes it from the tachometer
//! ([`shaft_frequency_from_pulses`] × z₁), never from ground-truth labels.

use serde::Serialize;

use super::envelope::{envelope_spectrum, BandChoice, LineAmplitude};
use super::indicators::{
    fm0_fm4, sideband_energy_ratio, statistics, time_synchronous_average, Statistics,
};
use super::spectrum::{
    DetectedLine, LineQuery, LineSearch, Peak, Spectrum, SpectrumAnalyzer, Window,
};
use super::synchronous::{tsa_indicators, TsaIndicators};
use super::{check_positive, AnalysisError};
use crate::dynamics::bearing_kinematics::{BearingGeometry, FaultFrequencies};

/// Sidebands f_m ± k f_r counted by the sideband energy ratio (k = 1…6, as Hanson et al. 2007).
pub const SER_SIDEBANDS: usize = 6;

/// Shaft frequency, rev/s, from tachometer pulse times (s, ascending) at `pulses_per_rev`
/// pulses per revolution: whole revolutions between the first and the last pulse over the
/// time between them. `None` with fewer than two pulses or a span of zero.
pub fn shaft_frequency_from_pulses(pulse_times: &[f64], pulses_per_rev: u32) -> Option<f64> {
    let (first, last) = (pulse_times.first()?, pulse_times.last()?);
    let span = last - first;
    if pulse_times.len() < 2 || pulses_per_rev == 0 || !span.is_finite() || span <= 0.0 {
        return None;
    }
    Some((pulse_times.len() - 1) as f64 / pulses_per_rev as f64 / span)
}

/// The slowest and the fastest whole revolution, rev/s, from tachometer pulse times (s,
/// ascending) at `pulses_per_rev` pulses per revolution: each revolution's speed from the pulse
/// that starts it to the one that ends it. `None` with less than one whole revolution.
/// A spread of more than a few per mille smears the spectrum's lines (the analysis takes one
/// speed for the record); the time-synchronous average resamples each revolution and does not
/// need a steady speed.
pub fn revolution_speed_range(pulse_times: &[f64], pulses_per_rev: u32) -> Option<(f64, f64)> {
    let step = pulses_per_rev as usize;
    if step == 0 || pulse_times.len() <= step {
        return None;
    }
    let mut range: Option<(f64, f64)> = None;
    for (a, b) in pulse_times.iter().zip(&pulse_times[step..]) {
        let dt = b - a;
        if !(dt.is_finite() && dt > 0.0) {
            continue;
        }
        let f = 1.0 / dt;
        range = Some(range.map_or((f, f), |(lo, hi)| (lo.min(f), hi.max(f))));
    }
    range
}

/// One shaft as the report sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct ShaftInput<'a> {
    /// "pinion" or "wheel".
    pub name: &'a str,
    /// Shaft frequency, Hz (rev/s).
    pub frequency: f64,
    /// Teeth of the gear on this shaft.
    pub teeth: usize,
    /// Once-per-revolution pulse times, s (empty: no time-synchronous average).
    pub revolution_times: &'a [f64],
}

/// Sideband energy ratio about f_m for the sidebands of one shaft.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SidebandRatio {
    pub shaft: String,
    /// f_r of that shaft, Hz.
    pub shaft_frequency_hz: f64,
    /// Σ_{k=1..6} (A(f_m − k f_r) + A(f_m + k f_r)) / A(f_m).
    pub ratio: f64,
}

/// Time-synchronous average over one shaft and its indicators.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Synchronous {
    pub shaft: String,
    pub teeth: usize,
    /// Whole revolutions averaged.
    pub revolutions: usize,
    /// Points per revolution of the average.
    pub points: usize,
    /// RMS of the average, signal units.
    pub tsa_rms: f64,
    /// FM0 (Stewart 1977): peak-to-peak of the TSA / Σ mesh-harmonic amplitudes.
    pub fm0: f64,
    /// FM4 (Stewart 1977): kurtosis of the difference signal (≈ 3 healthy).
    pub fm4: f64,
    /// NA4, M6A, M8A, ER, RMS of the regular / residual / difference signals and the strongest
    /// once-per-revolution event ([`super::synchronous`]).
    #[serde(flatten)]
    pub indicators: TsaIndicators,
    /// The average itself (for figures; not serialised).
    #[serde(skip)]
    pub tsa: Vec<f64>,
    /// Its residual signal (for figures; not serialised).
    #[serde(skip)]
    pub residual: Vec<f64>,
    /// Its difference signal (for figures; not serialised).
    #[serde(skip)]
    pub difference: Vec<f64>,
}

/// One bearing as the report sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct BearingInput {
    /// "bearing1" … "bearing4".
    pub name: String,
    /// The shaft it sits on ("pinion" or "wheel").
    pub shaft: String,
    /// That shaft's frequency, Hz.
    pub shaft_frequency: f64,
    pub geometry: BearingGeometry,
}

/// What else [`condition_report_with`] computes.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ConditionOptions {
    /// Mesh harmonics to read (f_m, 2 f_m, … below 0.45 f_s).
    pub harmonics: usize,
    /// Bearings whose defect lines are read in the envelope spectrum.
    pub bearings: Vec<BearingInput>,
    /// A user band for the envelope, Hz (None: the band of highest spectral kurtosis).
    pub envelope_band: Option<(f64, f64)>,
    /// Delay of the acquisition chain between the shaft's position and the samples, s (the
    /// anti-alias filter's group delay): the event's angle is taken back by it.
    pub chain_delay: f64,
    /// Where in its engagement a tooth's event is placed, mesh periods after the tooth entered
    /// the mesh (half the total contact ratio: the middle of the engagement). Tooth k enters at
    /// 360 k / z degrees after the tachometer pulse, so an event at angle θ is on tooth
    /// round(z θ / 360 − this) mod z. 0: the tooth entering at θ.
    pub engagement_centre: f64,
}

/// The envelope analysis of one signal.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnvelopeSummary {
    /// Band the envelope was taken in, Hz.
    pub band_low_hz: f64,
    pub band_high_hz: f64,
    /// "spectral kurtosis" (automatic) or "user band".
    pub band_rule: String,
    /// Spectral kurtosis of the band (0 Gaussian, −1 a steady tone).
    pub spectral_kurtosis: f64,
    /// RMS of the envelope about its mean, signal units.
    pub envelope_rms: f64,
    /// Envelope-spectrum resolution, Hz.
    pub resolution_hz: f64,
    /// Median envelope-spectrum amplitude up to `floor_up_to_hz`, signal units.
    pub floor: f64,
    pub floor_up_to_hz: f64,
    /// Search half-width of a line: max(this fraction of its frequency, `line_tolerance_bins`).
    pub line_tolerance_fraction: f64,
    pub line_tolerance_bins: f64,
}

/// One bearing's defect frequencies and their envelope-spectrum amplitudes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BearingLines {
    pub bearing: String,
    pub shaft: String,
    /// FTF, BPFO, BPFI, BSF at this run's shaft frequency, Hz.
    #[serde(flatten)]
    pub frequencies: FaultFrequencies,
    /// FTF, 2xFTF, BPFO, 2xBPFO, BPFI, 2xBPFI, BSF, 2xBSF (2·BSF: the roller-defect line).
    pub envelope_lines: Vec<LineAmplitude>,
}

/// The report of one signal.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConditionReport {
    /// RMS (about zero), peak, crest factor, Pearson kurtosis.
    #[serde(flatten)]
    pub statistics: Statistics,
    /// Spectrum resolution (Hann over the whole signal), Hz.
    pub resolution_hz: f64,
    /// The mesh frequency the lines were looked for at, Hz.
    pub mesh_frequency_hz: Option<f64>,
    /// f_m, 2f_m, … below 0.45 f_s: the strongest bin within ±2 bins, interpolated.
    pub mesh_lines: Vec<DetectedLine>,
    /// The strongest spectral peaks, strongest first.
    pub dominant_peaks: Vec<Peak>,
    pub sideband_energy_ratio: Vec<SidebandRatio>,
    pub synchronous: Vec<Synchronous>,
    /// The envelope analysis (None for a signal shorter than 64 samples).
    pub envelope: Option<EnvelopeSummary>,
    /// Each bearing's lines in the envelope spectrum.
    pub bearing_lines: Vec<BearingLines>,
    /// The amplitude spectrum (for figures; not serialised).
    #[serde(skip)]
    pub spectrum: Spectrum,
    /// The envelope spectrum (for figures; not serialised).
    #[serde(skip)]
    pub envelope_spectrum: Option<Spectrum>,
}

/// Largest power of two ≤ `n`, at least 64.
fn tsa_points(samples_per_rev: f64) -> usize {
    let mut p = 64usize;
    while (2 * p) as f64 <= samples_per_rev {
        p *= 2;
    }
    p
}

/// Analyses `signal` (sampled at `sample_rate` Hz, first sample at `t0` s on the tachometer's
/// clock). With `mesh_frequency` (Hz) it reads up to `harmonics` mesh lines and, for each shaft
/// in `shafts`, the sideband energy ratio, and with its pulses the TSA, FM0 and FM4.
pub fn condition_report(
    signal: &[f64],
    sample_rate: f64,
    t0: f64,
    mesh_frequency: Option<f64>,
    harmonics: usize,
    shafts: &[ShaftInput<'_>],
) -> Result<ConditionReport, AnalysisError> {
    let options = ConditionOptions {
        harmonics,
        ..ConditionOptions::default()
    };
    condition_report_with(signal, sample_rate, t0, mesh_frequency, shafts, &options)
}

/// The envelope band rule's minimum width, Hz: 1.5 × the highest line read (2·BPFI of the
/// bearings, the highest of their 1× and 2× lines), at least f_s/64 without bearings.
pub fn envelope_min_bandwidth(bearings: &[BearingInput], sample_rate: f64) -> f64 {
    let top = bearings
        .iter()
        .map(|b| {
            let f = b.geometry.frequencies(b.shaft_frequency);
            2.0 * f.bpfi_hz.max(f.bpfo_hz).max(f.bsf_hz)
        })
        .fold(0.0f64, f64::max);
    if top > 0.0 {
        1.5 * top
    } else {
        sample_rate / 64.0
    }
}

/// [`condition_report`] with the bearings' envelope lines and a choice of envelope band.
pub fn condition_report_with(
    signal: &[f64],
    sample_rate: f64,
    t0: f64,
    mesh_frequency: Option<f64>,
    shafts: &[ShaftInput<'_>],
    options: &ConditionOptions,
) -> Result<ConditionReport, AnalysisError> {
    let harmonics = options.harmonics;
    check_positive("sample_rate", sample_rate)?;
    let statistics = statistics(signal)?;
    let mut an = SpectrumAnalyzer::new(signal.len(), sample_rate, Window::Hann)?;
    let spectrum = an.amplitude(signal)?;
    let dominant_peaks = spectrum.peaks(0.0, 5);
    let mut mesh_lines = Vec::new();
    let mut sideband = Vec::new();
    if let Some(f_m) = mesh_frequency {
        check_positive("mesh_frequency", f_m)?;
        let n = (1..=harmonics)
            .take_while(|&k| k as f64 * f_m < 0.45 * sample_rate)
            .count();
        mesh_lines =
            spectrum.detect_lines(&LineQuery::mesh_lines(f_m, n, &[]), &LineSearch::default());
        for s in shafts {
            sideband.push(SidebandRatio {
                shaft: s.name.to_string(),
                shaft_frequency_hz: s.frequency,
                ratio: sideband_energy_ratio(
                    &spectrum.amplitudes,
                    spectrum.resolution,
                    f_m,
                    s.frequency,
                    SER_SIDEBANDS,
                ),
            });
        }
    }
    let mut synchronous = Vec::new();
    for s in shafts.iter().filter(|s| s.revolution_times.len() >= 2) {
        let points = tsa_points(sample_rate / s.frequency);
        match time_synchronous_average(signal, sample_rate, t0, s.revolution_times, points) {
            Ok((tsa, revolutions)) => {
                let (fm0, fm4) = fm0_fm4(&tsa, s.teeth);
                let tsa_rms = (tsa.iter().map(|v| v * v).sum::<f64>() / tsa.len() as f64).sqrt();
                let (mut indicators, signals) = tsa_indicators(&tsa, s.teeth)?;
                if let Some(e) = indicators.event.as_mut() {
                    let z = s.teeth as f64;
                    e.angle_deg =
                        (e.angle_deg - 360.0 * s.frequency * options.chain_delay).rem_euclid(360.0);
                    e.tooth = ((z * e.angle_deg / 360.0 - options.engagement_centre).round() as i64)
                        .rem_euclid(s.teeth as i64) as usize;
                }
                synchronous.push(Synchronous {
                    shaft: s.name.to_string(),
                    teeth: s.teeth,
                    revolutions,
                    points,
                    tsa_rms,
                    fm0,
                    fm4,
                    indicators,
                    tsa,
                    residual: signals.residual,
                    difference: signals.difference,
                });
            }
            // Fewer than one whole revolution inside the signal: no average for this shaft.
            Err(AnalysisError::TooShort { .. }) => {}
            Err(e) => return Err(e),
        }
    }
    let mut envelope = None;
    let mut envelope_spectrum_out = None;
    let mut bearing_lines = Vec::new();
    if signal.len() >= 64 {
        let choice = match options.envelope_band {
            Some((low, high)) => BandChoice::Fixed { low, high },
            None => BandChoice::Auto {
                min_bandwidth: envelope_min_bandwidth(&options.bearings, sample_rate),
            },
        };
        let env = envelope_spectrum(signal, sample_rate, choice)?;
        let freqs: Vec<FaultFrequencies> = options
            .bearings
            .iter()
            .map(|b| b.geometry.frequencies(b.shaft_frequency))
            .collect();
        let top = freqs
            .iter()
            .flat_map(|f| f.lines().map(|l| 2.0 * l.1))
            .fold(0.0f64, f64::max);
        let floor_up_to = if top > 0.0 {
            (1.25 * top).min(0.5 * sample_rate)
        } else {
            0.5 * sample_rate
        };
        let floor = env.floor(floor_up_to);
        for (b, f) in options.bearings.iter().zip(&freqs) {
            let mut lines = Vec::new();
            for (name, hz) in f.lines() {
                lines.push(env.line(name, hz, floor));
                lines.push(env.line(format!("2x{name}"), 2.0 * hz, floor));
            }
            bearing_lines.push(BearingLines {
                bearing: b.name.clone(),
                shaft: b.shaft.clone(),
                frequencies: *f,
                envelope_lines: lines,
            });
        }
        envelope = Some(EnvelopeSummary {
            band_low_hz: env.band.low_hz,
            band_high_hz: env.band.high_hz,
            band_rule: env.rule.to_string(),
            spectral_kurtosis: env.band.spectral_kurtosis,
            envelope_rms: env.envelope_rms,
            resolution_hz: env.spectrum.resolution,
            floor,
            floor_up_to_hz: floor_up_to,
            line_tolerance_fraction: super::envelope::LINE_TOLERANCE_FRACTION,
            line_tolerance_bins: super::envelope::LINE_TOLERANCE_BINS,
        });
        envelope_spectrum_out = Some(env.spectrum);
    }
    Ok(ConditionReport {
        statistics,
        resolution_hz: spectrum.resolution,
        mesh_frequency_hz: mesh_frequency,
        mesh_lines,
        dominant_peaks,
        sideband_energy_ratio: sideband,
        synchronous,
        envelope,
        bearing_lines,
        spectrum,
        envelope_spectrum: envelope_spectrum_out,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn revolution_speeds_of_a_ramp() {
        // Reference: a shaft accelerating uniformly from 20 to 30 rev/s over 1 s, θ(t) =
        // 20 t + 5 t² revolutions; pulse k (4 per revolution) at θ = k/4, so t_k solves
        // 5 t² + 20 t − k/4 = 0. Each revolution's speed is one over its duration: between the
        // speeds at its start and its end, the first near 20 and the last near 30 rev/s.
        let t: Vec<f64> = (0..=100)
            .map(|k| (-20.0 + (400.0 + 5.0 * k as f64).sqrt()) / 10.0)
            .collect();
        let (lo, hi) = revolution_speed_range(&t, 4).unwrap();
        // First revolution: t from 0 to (−20 + √420)/10, 1 rev over it.
        let first = 1.0 / ((-20.0 + 420f64.sqrt()) / 10.0);
        let last_dt = t[100] - t[96];
        assert!((lo - first).abs() < 1e-9, "{lo} vs {first}");
        assert!((hi - 1.0 / last_dt).abs() < 1e-9, "{hi}");
        assert!(
            lo > 20.0 && lo < 20.3 && hi > 29.7 && hi <= 30.0,
            "{lo} {hi}"
        );
        // A steady shaft: no spread; too few pulses: none.
        let steady: Vec<f64> = (0..41).map(|k| 0.01 + k as f64 / 100.0).collect();
        let (lo, hi) = revolution_speed_range(&steady, 4).unwrap();
        assert!(
            (lo - 25.0).abs() < 1e-9 && (hi - 25.0).abs() < 1e-9,
            "{lo} {hi}"
        );
        assert_eq!(revolution_speed_range(&steady[..4], 4), None);
        assert_eq!(revolution_speed_range(&steady, 0), None);
    }

    #[test]
    fn speed_from_pulses() {
        // 2 pulses per revolution at 25 rev/s: 0.02 s apart.
        let p: Vec<f64> = (0..11).map(|k| 0.013 + k as f64 * 0.02).collect();
        let f = shaft_frequency_from_pulses(&p, 2).unwrap();
        assert!((f - 25.0).abs() < 1e-9, "{f}");
        assert_eq!(shaft_frequency_from_pulses(&p[..1], 1), None);
        assert_eq!(shaft_frequency_from_pulses(&[], 1), None);
    }

    #[test]
    fn report_of_a_modulated_mesh_tone() {
        // Mesh tone at 24 × 20 Hz, amplitude-modulated at the shaft rate (m = 0.3): the f_m line
        // reads 1.0, SER = m (sidebands m/2 each side), the TSA keeps the synchronous tone, and
        // FM0 ≈ p-p / A(f_m) = 2 (1 + m) / 1.
        let (fs, f_r, teeth, m) = (8192.0, 20.0, 24usize, 0.3);
        let f_m = teeth as f64 * f_r;
        let n = 8192 * 2;
        let x: Vec<f64> = (0..n)
            .map(|k| {
                let t = k as f64 / fs;
                (1.0 + m * (2.0 * PI * f_r * t).cos()) * (2.0 * PI * f_m * t).cos()
            })
            .collect();
        let revs: Vec<f64> = (0..=40).map(|r| r as f64 / f_r).collect();
        let shafts = [ShaftInput {
            name: "pinion",
            frequency: f_r,
            teeth,
            revolution_times: &revs,
        }];
        let r = condition_report(&x, fs, 0.0, Some(f_m), 3, &shafts).unwrap();
        assert!((r.mesh_lines[0].frequency - f_m).abs() < r.resolution_hz);
        assert!((r.mesh_lines[0].amplitude - 1.0).abs() < 1e-3);
        assert!(r.mesh_lines[0].present);
        assert!((r.sideband_energy_ratio[0].ratio - m).abs() < 1e-3);
        let s = &r.synchronous[0];
        assert_eq!(s.revolutions, 39);
        assert!((s.fm0 - 2.0 * (1.0 + m)).abs() < 0.05, "{}", s.fm0);
        assert!(r.statistics.rms > 0.0 && r.statistics.crest_factor > 1.0);
    }

    #[test]
    fn report_finds_a_tooth_event_and_an_outer_race_line() {
        // Pinion at 25 rev/s, 24 teeth (f_m = 600 Hz), 2 s at 51.2 kHz. Once per revolution a
        // burst (2 kHz ring, decaying in ~0.4 ms) starts at tooth 7 (angle 7 × 15° = 105° after
        // the pulse); bearing 1 (the default 30206 geometry) has impacts at BPFO = 15 × FTF
        // (157.83 Hz at 25 Hz) with 1 % jitter ringing an 8 kHz resonance; white noise σ = 0.1.
        // The pinion TSA's event is at tooth 7 ± 1; the envelope's BPFO line is found within 1 %
        // and is the strongest of bearing 1's eight lines.
        let (fs, f_r, teeth) = (51_200.0, 25.0, 24usize);
        let n = (2.0 * fs) as usize;
        let geometry = BearingGeometry::new(15, 7.5e-3, 23.0e-3, 14f64.to_radians());
        let bpfo = geometry.frequencies(f_r).bpfo_hz;
        let mut state = 31u64;
        let mut u = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 1.0) / 9_007_199_254_740_993.0
        };
        let mut x: Vec<f64> = (0..n)
            .map(|k| {
                let t = k as f64 / fs;
                let g = (-2.0 * u().ln()).sqrt() * (2.0 * PI * u()).cos();
                (2.0 * PI * teeth as f64 * f_r * t).sin() + 0.1 * g
            })
            .collect();
        let ring = |f: f64, tau: f64, amp: f64| -> Vec<f64> {
            (0..(6.0 * tau * fs) as usize)
                .map(|j| {
                    let t = j as f64 / fs;
                    amp * (-t / tau).exp() * (2.0 * PI * f * t).sin()
                })
                .collect()
        };
        let add = |x: &mut Vec<f64>, t: f64, r: &[f64]| {
            let j0 = (t * fs).round() as usize;
            for (i, v) in r.iter().enumerate() {
                if j0 + i < x.len() {
                    x[j0 + i] += v;
                }
            }
        };
        let gear = ring(2000.0, 4e-4, 1.0);
        for r in 0..50 {
            add(&mut x, (r as f64 + 7.0 / 24.0) / f_r, &gear);
        }
        let brg = ring(8000.0, 2e-4, 2.0);
        let mut t = 0.0;
        while t < n as f64 / fs {
            add(&mut x, t, &brg);
            t += (1.0 + 0.01 * (2.0 * u() - 1.0)) / bpfo;
        }
        // Revolution pulses from the simulator's own tachometer (first pulse at angle 0, t = 0),
        // stepped at the sample rate: the angle convention analyze uses.
        let mut tacho = crate::sensor::tacho::Tachometer::new(1);
        let mut revs = Vec::new();
        let h = 1.0 / fs;
        for k in 0..n {
            tacho.advance(k as f64 * h, h, 2.0 * PI * f_r * h, &mut revs);
        }
        assert!(revs.len() >= 50, "{} pulses", revs.len());
        let shafts = [ShaftInput {
            name: "pinion",
            frequency: f_r,
            teeth,
            revolution_times: &revs,
        }];
        let options = ConditionOptions {
            harmonics: 3,
            bearings: vec![BearingInput {
                name: "bearing1".into(),
                shaft: "pinion".into(),
                shaft_frequency: f_r,
                geometry,
            }],
            envelope_band: None,
            ..ConditionOptions::default()
        };
        let r = condition_report_with(&x, fs, 0.0, Some(teeth as f64 * f_r), &shafts, &options)
            .unwrap();
        let s = &r.synchronous[0];
        let e = s.indicators.event.unwrap();
        let d = (e.tooth as i64 - 7).rem_euclid(teeth as i64);
        assert!(d <= 1 || d == teeth as i64 - 1, "{e:?}");
        assert!(s.indicators.na4.unwrap() > 3.0, "{:?}", s.indicators);
        let env = r.envelope.as_ref().unwrap();
        assert!(
            env.band_low_hz <= 8000.0 && env.band_high_hz >= 8000.0,
            "{env:?}"
        );
        let lines = &r.bearing_lines[0].envelope_lines;
        let l = lines.iter().find(|l| l.label == "BPFO").unwrap();
        assert!((l.found_hz - bpfo).abs() <= 0.01 * bpfo, "{l:?}");
        let strongest = lines
            .iter()
            .max_by(|a, b| a.amplitude.total_cmp(&b.amplitude))
            .unwrap();
        assert_eq!(strongest.label, "BPFO", "{lines:?}");
        let l2 = lines.iter().find(|l| l.label == "2xBPFO").unwrap();
        assert!(l2.ratio_to_floor > 5.0, "{l2:?}");
        println!("{env:?}\n{lines:#?}\n{:?}", s.indicators);
    }
}
