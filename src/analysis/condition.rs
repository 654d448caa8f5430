//! A condition-monitoring report of one accelerometer signal: the statistics, the spectrum at
//! the mesh frequency and its harmonics, the sideband energy ratio, and with a tachometer the
//! time-synchronous average with FM0 / FM4 ([`super::indicators`] holds the formulas). This is
//! what `gearbox-sim analyze` computes per sensor; it takes plain slices and knows nothing of
//! bags.
//!
//! The mesh frequency is an input: a diagnosis tool takes it from the tachometer
//! ([`shaft_frequency_from_pulses`] × z₁), never from ground-truth labels.

use serde::Serialize;

use super::indicators::{
    fm0_fm4, sideband_energy_ratio, statistics, time_synchronous_average, Statistics,
};
use super::spectrum::{
    DetectedLine, LineQuery, LineSearch, Peak, Spectrum, SpectrumAnalyzer, Window,
};
use super::{check_positive, AnalysisError};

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
    /// The average itself (for figures; not serialised).
    #[serde(skip)]
    pub tsa: Vec<f64>,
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
    /// The amplitude spectrum (for figures; not serialised).
    #[serde(skip)]
    pub spectrum: Spectrum,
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
                synchronous.push(Synchronous {
                    shaft: s.name.to_string(),
                    teeth: s.teeth,
                    revolutions,
                    points,
                    tsa_rms,
                    fm0,
                    fm4,
                    tsa,
                });
            }
            // Fewer than one whole revolution inside the signal: no average for this shaft.
            Err(AnalysisError::TooShort { .. }) => {}
            Err(e) => return Err(e),
        }
    }
    Ok(ConditionReport {
        statistics,
        resolution_hz: spectrum.resolution,
        mesh_frequency_hz: mesh_frequency,
        mesh_lines,
        dominant_peaks,
        sideband_energy_ratio: sideband,
        synchronous,
        spectrum,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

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
}
