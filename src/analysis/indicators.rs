//! Condition indicators of gear vibration, as condition-monitoring practice computes them.
//!
//! - RMS, peak, crest factor (peak / RMS), kurtosis (Pearson: E[(x − µ)⁴] / σ⁴, 3 for a
//!   Gaussian signal).
//! - Sideband energy ratio (Hanson, Ma & others, 2007, GE Bently Nevada): the summed amplitudes of
//!   the first `n` sidebands f_m ± k f_r on both sides, over the amplitude of the f_m line.
//! - Time-synchronous average (TSA, McFadden 1987): the signal resampled to a fixed number of
//!   points per shaft revolution between tachometer pulses (linear interpolation), averaged
//!   over revolutions: what is not synchronous with the shaft averages out as 1/√N.
//! - FM0 (Stewart 1977): peak-to-peak of the TSA over the sum of the amplitudes of the mesh
//!   harmonics in the TSA's spectrum. FM4 (Stewart 1977): kurtosis of the difference signal,
//!   the TSA with the shaft orders 1–2, the mesh harmonics and their first-order sidebands
//!   removed (≈ 3 for a healthy gear, larger when one tooth stands out).

use serde::Serialize;

use super::AnalysisError;

/// Time-domain statistics of a signal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Statistics {
    /// Root mean square (about zero), signal units.
    pub rms: f64,
    /// Largest |x|, signal units.
    pub peak: f64,
    /// Peak / RMS.
    pub crest_factor: f64,
    /// Pearson kurtosis (3 for a Gaussian).
    pub kurtosis: f64,
}

/// RMS, peak, crest factor, kurtosis of `x` (at least 4 samples, all finite).
pub fn statistics(x: &[f64]) -> Result<Statistics, AnalysisError> {
    if x.len() < 4 {
        return Err(AnalysisError::TooShort {
            what: "signal",
            len: x.len(),
            min: 4,
        });
    }
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(AnalysisError::NonFinite {
            what: "signal",
            index: i,
        });
    }
    let n = x.len() as f64;
    let rms = (x.iter().map(|v| v * v).sum::<f64>() / n).sqrt();
    let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    Ok(Statistics {
        rms,
        peak,
        crest_factor: if rms > 0.0 { peak / rms } else { 0.0 },
        kurtosis: kurtosis(x),
    })
}

/// Pearson kurtosis E[(x − µ)⁴] / σ⁴ (0 for a constant signal).
pub fn kurtosis(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let (m2, m4) = x.iter().fold((0.0, 0.0), |(a, b), v| {
        let d = (v - mean) * (v - mean);
        (a + d, b + d * d)
    });
    let (m2, m4) = (m2 / n, m4 / n);
    if m2 > 0.0 {
        m4 / (m2 * m2)
    } else {
        0.0
    }
}

/// Sideband energy ratio: Σ_{k=1..n} (A(f_m − k f_r) + A(f_m + k f_r)) / A(f_m), reading the
/// one-sided amplitude spectrum `amplitudes` (bin spacing `resolution`, Hz) at the bins nearest
/// each line (the largest of the nearest bin and its neighbours, for scalloping).
pub fn sideband_energy_ratio(
    amplitudes: &[f64],
    resolution: f64,
    f_m: f64,
    f_r: f64,
    n: usize,
) -> f64 {
    let at = |f: f64| {
        let k = (f / resolution).round();
        if k < 1.0 || k as usize + 1 >= amplitudes.len() {
            return 0.0;
        }
        let k = k as usize;
        amplitudes[k - 1].max(amplitudes[k]).max(amplitudes[k + 1])
    };
    let carrier = at(f_m);
    if carrier <= 0.0 {
        return 0.0;
    }
    (1..=n)
        .map(|k| at(f_m - k as f64 * f_r) + at(f_m + k as f64 * f_r))
        .sum::<f64>()
        / carrier
}

/// Time-synchronous average over whole revolutions between consecutive pulses (one pulse per
/// revolution: `pulse_times` in s, ascending), `points` samples per revolution, from a signal
/// sampled at `sample_rate` (Hz) starting at `t0` (s). Returns the average and the number of
/// revolutions in it.
pub fn time_synchronous_average(
    signal: &[f64],
    sample_rate: f64,
    t0: f64,
    pulse_times: &[f64],
    points: usize,
) -> Result<(Vec<f64>, usize), AnalysisError> {
    if points < 8 {
        return Err(AnalysisError::InvalidParameter {
            name: "points",
            value: points as f64,
            reason: "at least 8 points per revolution",
        });
    }
    let t_end = t0 + (signal.len().saturating_sub(1)) as f64 / sample_rate;
    let mut avg = vec![0.0; points];
    let mut revs = 0;
    for w in pulse_times.windows(2) {
        let (a, b) = (w[0], w[1]);
        if a < t0 || b > t_end || b <= a {
            continue;
        }
        for (j, slot) in avg.iter_mut().enumerate() {
            let t = a + (b - a) * j as f64 / points as f64;
            let x = (t - t0) * sample_rate;
            let i = (x.floor() as usize).min(signal.len() - 2);
            let f = x - i as f64;
            *slot += signal[i] + (signal[i + 1] - signal[i]) * f;
        }
        revs += 1;
    }
    if revs == 0 {
        return Err(AnalysisError::TooShort {
            what: "whole revolutions inside the signal",
            len: 0,
            min: 1,
        });
    }
    avg.iter_mut().for_each(|v| *v /= revs as f64);
    Ok((avg, revs))
}

/// Amplitudes of shaft orders 0…points/2 of one revolution (a DFT of the TSA; naive, the TSA
/// is short).
fn orders(tsa: &[f64]) -> Vec<(f64, f64)> {
    let n = tsa.len();
    (0..=n / 2)
        .map(|k| {
            let (mut re, mut im) = (0.0, 0.0);
            for (j, v) in tsa.iter().enumerate() {
                let th = 2.0 * std::f64::consts::PI * (k * j) as f64 / n as f64;
                re += v * th.cos();
                im -= v * th.sin();
            }
            (re, im)
        })
        .collect()
}

/// FM0 and FM4 of a TSA of a shaft carrying a gear with `teeth` teeth.
pub fn fm0_fm4(tsa: &[f64], teeth: usize) -> (f64, f64) {
    let n = tsa.len();
    let spec = orders(tsa);
    let amp = |k: usize| {
        let (re, im) = spec[k];
        let scale = if k == 0 || 2 * k == n { 1.0 } else { 2.0 };
        scale * re.hypot(im) / n as f64
    };
    let max_order = n / 2;
    let harmonics: Vec<usize> = (1..)
        .map(|h| h * teeth)
        .take_while(|&k| k <= max_order)
        .collect();
    let pp = tsa.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - tsa.iter().cloned().fold(f64::INFINITY, f64::min);
    let sum_h: f64 = harmonics.iter().map(|&k| amp(k)).sum();
    let fm0 = if sum_h > 0.0 { pp / sum_h } else { 0.0 };
    // Difference signal: remove orders 0, 1, 2, the mesh harmonics and their ±1 sidebands.
    let mut keep = vec![true; max_order + 1];
    for k in [0usize, 1, 2] {
        if k <= max_order {
            keep[k] = false;
        }
    }
    for &h in &harmonics {
        for k in [h - 1, h, h + 1] {
            if k <= max_order {
                keep[k] = false;
            }
        }
    }
    let diff: Vec<f64> = (0..n)
        .map(|j| {
            (1..=max_order)
                .filter(|&k| keep[k])
                .map(|k| {
                    let (re, im) = spec[k];
                    let scale = if 2 * k == n { 1.0 } else { 2.0 };
                    let th = 2.0 * std::f64::consts::PI * (k * j) as f64 / n as f64;
                    scale * (re * th.cos() - im * th.sin()) / n as f64
                })
                .sum()
        })
        .collect();
    (fm0, kurtosis(&diff))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn sine_statistics_match_closed_forms() {
        // A sine over whole periods: RMS A/√2, crest √2, kurtosis 3/2.
        let x: Vec<f64> = (0..10_000)
            .map(|k| 3.0 * (2.0 * PI * k as f64 / 100.0).sin())
            .collect();
        let s = statistics(&x).unwrap();
        assert!((s.rms - 3.0 / 2f64.sqrt()).abs() < 1e-9);
        assert!((s.crest_factor - 2f64.sqrt()).abs() < 1e-6);
        assert!((s.kurtosis - 1.5).abs() < 1e-6);
        assert!(statistics(&[1.0, f64::NAN, 0.0, 0.0]).is_err());
    }

    #[test]
    fn gaussian_kurtosis_is_three() {
        // Box–Muller from a fixed LCG (seeded): 200 000 samples, kurtosis 3 ± 0.05.
        let mut state = 12345u64;
        let mut u = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 1.0) / 9_007_199_254_740_993.0
        };
        let x: Vec<f64> = (0..200_000)
            .map(|_| (-2.0 * u().ln()).sqrt() * (2.0 * PI * u()).cos())
            .collect();
        assert!((kurtosis(&x) - 3.0).abs() < 0.05, "{}", kurtosis(&x));
    }

    #[test]
    fn sideband_energy_ratio_of_an_am_signal() {
        // (1 + m cos 2π f_r t) cos 2π f_m t has sidebands of m/2 at f_m ± f_r: SER = m.
        let (fs, n, fm, fr, m) = (8192.0, 8192usize, 1024.0, 32.0, 0.4);
        let x: Vec<f64> = (0..n)
            .map(|k| {
                let t = k as f64 / fs;
                (1.0 + m * (2.0 * PI * fr * t).cos()) * (2.0 * PI * fm * t).cos()
            })
            .collect();
        let mut an = crate::analysis::spectrum::SpectrumAnalyzer::new(
            n,
            fs,
            crate::analysis::spectrum::Window::Hann,
        )
        .unwrap();
        let s = an.amplitude(&x).unwrap();
        let ser = sideband_energy_ratio(&s.amplitudes, s.resolution, fm, fr, 6);
        assert!((ser - m).abs() < 1e-6, "{ser}");
    }

    #[test]
    fn tsa_recovers_the_synchronous_part_and_fm_indicators_see_a_faulty_tooth() {
        // Shaft at 20 rev/s, 24 teeth, 1 pulse per rev; signal = mesh tone + noise that is not
        // shaft-synchronous; the TSA keeps the tone and divides the noise by ~√revolutions.
        let (fs, revs, teeth) = (51_200.0, 100usize, 24usize);
        let f_r = 20.0;
        let n = (revs as f64 / f_r * fs) as usize;
        let mut state = 99u64;
        let mut noise = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / 9_007_199_254_740_992.0) - 0.5
        };
        let healthy: Vec<f64> = (0..n)
            .map(|k| (2.0 * PI * teeth as f64 * f_r * k as f64 / fs).sin() + noise())
            .collect();
        let pulses: Vec<f64> = (0..=revs).map(|r| r as f64 / f_r).collect();
        let (tsa, used) = time_synchronous_average(&healthy, fs, 0.0, &pulses, 1024).unwrap();
        assert_eq!(used, revs - 1);
        let resid: f64 = tsa
            .iter()
            .enumerate()
            .map(|(j, v)| (v - (2.0 * PI * teeth as f64 * j as f64 / 1024.0).sin()).powi(2))
            .sum::<f64>()
            / 1024.0;
        // Uniform noise of variance 1/12 averaged over 99 revolutions: rms ≈ 0.029.
        assert!(resid.sqrt() < 0.06, "{}", resid.sqrt());
        let (fm0, fm4) = fm0_fm4(&tsa, teeth);
        // FM0 of a pure mesh tone: peak-to-peak 2A over A = 2.
        assert!((fm0 - 2.0).abs() < 0.15, "{fm0}");
        // A tooth with a local defect: a short pulse once per revolution raises FM4.
        let faulty: Vec<f64> = tsa
            .iter()
            .enumerate()
            .map(|(j, v)| v + if (500..510).contains(&j) { 1.5 } else { 0.0 })
            .collect();
        let (_, fm4_faulty) = fm0_fm4(&faulty, teeth);
        assert!(
            fm4 < 4.0 && fm4_faulty > 2.0 * fm4,
            "healthy {fm4} faulty {fm4_faulty}"
        );
    }
}
