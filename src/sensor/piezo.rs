//! A virtual piezoelectric (IEPE) accelerometer and its acquisition chain.
//!
//! # Chain
//! model acceleration at the internal step (m/s²) → mounted resonance (a base-excited
//! single-DOF sensor: ω_n² / (s² + ω_n s / Q + ω_n²), gain 1 in band, Q at f_n) → anti-alias
//! FIR low-pass and decimation by D to the output rate → IEPE high-pass (first order) →
//! white noise of the stated density → full-scale clipping → ADC quantisation.
//! Output in m/s²; the sensitivity (V per m/s²) is carried alongside for the message.
//!
//! # Anti-aliasing
//! The usable band is [0, 0.4 f_s] (f_s the output rate: the 2.56 oversampling of vibration
//! analysers). The FIR is a Kaiser-windowed sinc with its pass band to 0.4 f_s and its stop band
//! from 0.6 f_s at ≥ 90 dB (Kaiser's design formulas), so a tone anywhere above 0.6 f_s —
//! which would fold below 0.4 f_s — is suppressed by at least 90 dB. It runs polyphase: one
//! dot product per output sample.

use std::f64::consts::PI;

use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::filter::Biquad;

/// One accelerometer's configuration (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct PiezoConfig {
    /// Sensitivity, V per m/s² (carried in the messages; 100 mV/g = 0.010197 V/(m/s²)).
    pub sensitivity: f64,
    /// Mounted resonance frequency f_n, Hz.
    pub resonance_frequency: f64,
    /// Quality factor Q of the mounted resonance.
    pub resonance_q: f64,
    /// IEPE high-pass corner, Hz.
    pub high_pass_corner: f64,
    /// Full-scale range ± a_FS, m/s² (clipping).
    pub full_scale: f64,
    /// ADC resolution over ± a_FS, bits.
    pub adc_bits: u32,
    /// Noise density, (m/s²)/√Hz (white, one-sided).
    pub noise_density: f64,
    /// Seed of the noise generator.
    pub seed: u64,
}

/// Why a chain cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensorError {
    #[error("sensor {name} = {value}: {reason}")]
    Invalid {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
}

/// Kaiser-window FIR decimator by an integer factor.
#[derive(Debug, Clone)]
pub struct FirDecimator {
    /// The impulse response h[0..n], stored time-reversed (h[n − 1] first), so that the dot
    /// product with the history (oldest first) runs forward over both.
    taps: Vec<f64>,
    /// Circular history of the last `taps.len()` inputs (doubled to read contiguously).
    history: Vec<f64>,
    pos: usize,
    factor: usize,
    phase: usize,
}

/// Σ a_i b_i in eight independent partial sums (a fixed order, so the result is the same on
/// every CPU), which the compiler keeps in vector registers: one sequential sum would be one
/// long chain of dependent additions.
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    const LANES: usize = 8;
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; LANES];
    let (ca, cb) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        #[allow(clippy::needless_range_loop)] // three arrays indexed together
        for l in 0..LANES {
            acc[l] += x[l] * y[l];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

fn bessel_i0(x: f64) -> f64 {
    // Power series Σ ((x/2)^k / k!)², to 1e-16 relative.
    let mut sum = 1.0;
    let mut term = 1.0;
    let h = 0.25 * x * x;
    for k in 1..200 {
        term *= h / (k * k) as f64;
        sum += term;
        if term < 1e-17 * sum {
            break;
        }
    }
    sum
}

impl FirDecimator {
    /// A decimator by `factor` from `fs_in` (Hz) with pass band to `pass` (Hz), stop band from
    /// `stop` (Hz) and `atten_db` of stop-band attenuation (Kaiser 1974 design formulas).
    pub fn new(factor: usize, fs_in: f64, pass: f64, stop: f64, atten_db: f64) -> Self {
        let dw = 2.0 * PI * (stop - pass) / fs_in;
        let beta = if atten_db > 50.0 {
            0.1102 * (atten_db - 8.7)
        } else {
            0.5842 * (atten_db - 21.0).max(0.0).powf(0.4) + 0.07886 * (atten_db - 21.0).max(0.0)
        };
        let n = (((atten_db - 8.0) / (2.285 * dw)).ceil() as usize).max(3) | 1;
        let fc = 0.5 * (pass + stop) / fs_in;
        let mid = (n - 1) as f64 / 2.0;
        let i0b = bessel_i0(beta);
        let mut taps: Vec<f64> = (0..n)
            .map(|k| {
                let m = k as f64 - mid;
                let sinc = if m == 0.0 {
                    2.0 * fc
                } else {
                    (2.0 * PI * fc * m).sin() / (PI * m)
                };
                let r = m / mid;
                sinc * bessel_i0(beta * (1.0 - r * r).max(0.0).sqrt()) / i0b
            })
            .collect();
        let sum: f64 = taps.iter().sum();
        taps.iter_mut().for_each(|t| *t /= sum);
        taps.reverse();
        Self {
            history: vec![0.0; 2 * n],
            taps,
            pos: 0,
            factor: factor.max(1),
            phase: 0,
        }
    }

    /// Number of taps.
    pub fn len(&self) -> usize {
        self.taps.len()
    }

    /// Whether it has no taps (never).
    pub fn is_empty(&self) -> bool {
        self.taps.is_empty()
    }

    /// Group delay, input samples.
    pub fn delay(&self) -> f64 {
        (self.taps.len() - 1) as f64 / 2.0
    }

    /// Pushes one input sample; returns an output sample every `factor` inputs.
    #[inline]
    pub fn push(&mut self, x: f64) -> Option<f64> {
        let n = self.taps.len();
        self.history[self.pos] = x;
        self.history[self.pos + n] = x;
        self.pos += 1;
        if self.pos == n {
            self.pos = 0;
        }
        self.phase += 1;
        if self.phase < self.factor {
            return None;
        }
        self.phase = 0;
        // history[pos..pos+n] is oldest → newest; the taps are stored reversed.
        Some(dot(&self.history[self.pos..self.pos + n], &self.taps))
    }
}

/// One accelerometer's running chain.
#[derive(Debug, Clone)]
pub struct PiezoChain {
    config: PiezoConfig,
    resonance: Biquad,
    decimator: FirDecimator,
    high_pass: Biquad,
    rng: ChaCha8Rng,
    noise_sigma: f64,
    lsb: f64,
    output_rate: f64,
    /// Samples clipped at full scale so far.
    pub clipped: u64,
}

fn check(
    name: &'static str,
    value: f64,
    ok: bool,
    reason: &'static str,
) -> Result<(), SensorError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(SensorError::Invalid {
            name,
            value,
            reason,
        })
    }
}

/// The output stage's values: sensitivity, full scale, ADC bits, noise density.
fn check_output_stage(config: &PiezoConfig) -> Result<(), SensorError> {
    check(
        "sensitivity",
        config.sensitivity,
        config.sensitivity > 0.0,
        "must be > 0 V/(m/s²)",
    )?;
    check(
        "full_scale",
        config.full_scale,
        config.full_scale > 0.0,
        "must be > 0 m/s²",
    )?;
    check(
        "adc_bits",
        config.adc_bits as f64,
        (8..=32).contains(&config.adc_bits),
        "must be in [8, 32]",
    )?;
    check(
        "noise_density",
        config.noise_density,
        config.noise_density >= 0.0,
        "must be ≥ 0",
    )
}

impl PiezoChain {
    /// A chain fed at `internal_rate` (Hz, one sample per model step) producing
    /// `internal_rate / decimation` samples per second.
    pub fn new(
        config: PiezoConfig,
        internal_rate: f64,
        decimation: usize,
    ) -> Result<Self, SensorError> {
        let fs_out = internal_rate / decimation.max(1) as f64;
        check(
            "resonance_frequency",
            config.resonance_frequency,
            config.resonance_frequency > 0.0 && config.resonance_frequency < 0.45 * internal_rate,
            "must be > 0 and below 0.45 × the internal rate",
        )?;
        check(
            "resonance_q",
            config.resonance_q,
            config.resonance_q >= 0.5,
            "must be ≥ 0.5",
        )?;
        check(
            "high_pass_corner",
            config.high_pass_corner,
            config.high_pass_corner > 0.0 && config.high_pass_corner < 0.1 * fs_out,
            "must be > 0 and below a tenth of the output rate",
        )?;
        check_output_stage(&config)?;
        check(
            "decimation",
            decimation as f64,
            decimation >= 2,
            "the internal rate must be ≥ 2 × the output rate",
        )?;
        Ok(Self {
            resonance: Biquad::low_pass_matched(
                config.resonance_frequency,
                config.resonance_q,
                internal_rate,
            ),
            decimator: FirDecimator::new(
                decimation,
                internal_rate,
                0.4 * fs_out,
                0.6 * fs_out,
                90.0,
            ),
            high_pass: Biquad::high_pass_first_order(config.high_pass_corner, fs_out),
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            noise_sigma: config.noise_density * (0.5 * fs_out).sqrt(),
            lsb: 2.0 * config.full_scale / 2f64.powi(config.adc_bits as i32),
            output_rate: fs_out,
            clipped: 0,
            config,
        })
    }

    /// Output rate, Hz.
    pub fn output_rate(&self) -> f64 {
        self.output_rate
    }

    /// The configuration.
    pub fn config(&self) -> &PiezoConfig {
        &self.config
    }

    /// Changes the output stage while running: sensitivity (carried in the messages), full
    /// scale, ADC bits and noise density. The filters keep their state, so the resonance,
    /// high-pass corner and seed cannot change here (an error names the field).
    pub fn retune(&mut self, config: PiezoConfig) -> Result<(), SensorError> {
        let fixed = [
            (
                "resonance_frequency",
                config.resonance_frequency,
                self.config.resonance_frequency,
            ),
            ("resonance_q", config.resonance_q, self.config.resonance_q),
            (
                "high_pass_corner",
                config.high_pass_corner,
                self.config.high_pass_corner,
            ),
            ("seed", config.seed as f64, self.config.seed as f64),
        ];
        for (name, new, old) in fixed {
            if new != old {
                return Err(SensorError::Invalid {
                    name,
                    value: new,
                    reason: "cannot change while running (the filters hold state)",
                });
            }
        }
        check_output_stage(&config)?;
        self.noise_sigma = config.noise_density * (0.5 * self.output_rate).sqrt();
        self.lsb = 2.0 * config.full_scale / 2f64.powi(config.adc_bits as i32);
        self.config = config;
        Ok(())
    }

    /// Delay from the model to the output beyond the analogue sensor's own response, s: the
    /// FIR's group delay plus the digital resonance's lag behind the analogue one (a lead of
    /// ≈ 0.78 internal samples, [`Biquad::group_delay_vs_analogue`]).
    pub fn delay(&self) -> f64 {
        let internal_rate = self.output_rate * self.decimator.factor as f64;
        self.decimator.delay() / internal_rate
            + self.resonance.group_delay_vs_analogue(
                self.config.resonance_frequency,
                self.config.resonance_q,
                internal_rate,
            )
    }

    fn gaussian(&mut self) -> f64 {
        // Box–Muller on two uniform (0, 1] draws from the seeded ChaCha8 stream.
        let u = |r: &mut ChaCha8Rng| {
            ((r.next_u64() >> 11) as f64 + 1.0) * (1.0 / 9_007_199_254_740_992.0)
        };
        let (u1, u2) = (u(&mut self.rng), u(&mut self.rng));
        (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
    }

    /// Pushes one model acceleration (m/s², at the internal rate); returns an output sample
    /// (m/s², quantised) at the output rate.
    #[inline]
    pub fn push(&mut self, acceleration: f64) -> Option<f32> {
        let a = self.resonance.process(acceleration);
        let d = self.decimator.push(a)?;
        let mut v = self.high_pass.process(d);
        if self.noise_sigma > 0.0 {
            v += self.noise_sigma * self.gaussian();
        }
        let fs = self.config.full_scale;
        if !(-fs..=fs).contains(&v) {
            self.clipped += 1;
        }
        let v = if v.is_finite() { v.clamp(-fs, fs) } else { 0.0 };
        Some(((v / self.lsb).round() * self.lsb) as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quiet() -> PiezoConfig {
        PiezoConfig {
            sensitivity: 0.010197,
            resonance_frequency: 30_000.0,
            resonance_q: 25.0,
            high_pass_corner: 0.5,
            full_scale: 490.3,
            adc_bits: 24,
            noise_density: 0.0,
            seed: 7,
        }
    }

    fn rms_out(chain: &mut PiezoChain, f: f64, fs_int: f64, amp: f64, n_in: usize) -> f64 {
        let mut out = Vec::new();
        for k in 0..n_in {
            if let Some(v) = chain.push(amp * (2.0 * PI * f * k as f64 / fs_int).sin()) {
                out.push(v as f64);
            }
        }
        let tail = &out[out.len() / 2..];
        (tail.iter().map(|v| v * v).sum::<f64>() / tail.len() as f64).sqrt()
    }

    #[test]
    fn in_band_tone_passes_with_the_resonance_gain() {
        // Reference: the analogue resonance gain 1/√((1 − r²)² + (r/Q)²) at r = f/f_n.
        let fs_int = 307_200.0;
        let mut c = PiezoChain::new(quiet(), fs_int, 6).unwrap();
        let f = 5_000.0;
        let rms = rms_out(&mut c, f, fs_int, 10.0, 300_000);
        let r: f64 = f / 30_000.0;
        let expect = 10.0 / 2f64.sqrt() / ((1.0 - r * r).powi(2) + (r / 25.0).powi(2)).sqrt();
        assert!((rms / expect - 1.0).abs() < 0.01, "{rms} vs {expect}");
    }

    #[test]
    fn dot_matches_the_sequential_sum_at_every_length() {
        // Reference: the plain sequential Σ a_i b_i; the eight partial sums only reorder it,
        // so they agree to rounding (≤ 1e-14 of Σ |a_i b_i|) at lengths with and without a tail.
        for n in [0usize, 1, 7, 8, 9, 143, 171, 1000] {
            let a: Vec<f64> = (0..n).map(|i| (0.37 * i as f64).sin()).collect();
            let b: Vec<f64> = (0..n).map(|i| 1.0 / (1.0 + i as f64)).collect();
            let seq: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            let scale: f64 = a.iter().zip(&b).map(|(x, y)| (x * y).abs()).sum();
            assert!(
                (dot(&a, &b) - seq).abs() <= 1e-14 * scale.max(1e-300),
                "n = {n}"
            );
        }
    }

    #[test]
    fn tone_above_nyquist_does_not_alias_into_the_band() {
        // A 0.7 f_s tone (35.84 kHz at f_s = 51.2 kHz) would fold to 15.36 kHz; it must come
        // out ≥ 80 dB down (the FIR is designed for 90 dB; the resonance lifts it ~ +2 dB).
        let fs_int = 307_200.0;
        let mut c = PiezoChain::new(quiet(), fs_int, 6).unwrap();
        let rms = rms_out(&mut c, 0.7 * 51_200.0, fs_int, 100.0, 300_000);
        let db = 20.0 * (rms / (100.0 / 2f64.sqrt())).log10();
        assert!(db < -80.0, "alias at {db:.1} dB");
    }

    #[test]
    fn noise_density_and_quantisation_are_as_configured() {
        let fs_int = 307_200.0;
        let mut cfg = quiet();
        cfg.noise_density = 1e-3;
        cfg.adc_bits = 16;
        let mut c = PiezoChain::new(cfg.clone(), fs_int, 6).unwrap();
        let out: Vec<f64> = (0..600_000)
            .filter_map(|_| c.push(0.0))
            .map(f64::from)
            .collect();
        let rms = (out.iter().map(|v| v * v).sum::<f64>() / out.len() as f64).sqrt();
        let expect = 1e-3 * (0.5 * 51_200.0f64).sqrt();
        assert!((rms / expect - 1.0).abs() < 0.03, "{rms} vs {expect}");
        let lsb = 2.0 * cfg.full_scale / 65_536.0;
        assert!(out
            .iter()
            .all(|v| ((v / lsb) - (v / lsb).round()).abs() < 1e-3));
        // Same seed, same samples.
        let mut again = PiezoChain::new(cfg, fs_int, 6).unwrap();
        let out2: Vec<f64> = (0..6_000)
            .filter_map(|_| again.push(0.0))
            .map(f64::from)
            .collect();
        assert_eq!(&out[..out2.len()], &out2[..]);
    }

    #[test]
    fn clipping_and_bad_config() {
        let fs_int = 307_200.0;
        let mut cfg = quiet();
        cfg.full_scale = 1.0;
        let mut c = PiezoChain::new(cfg, fs_int, 6).unwrap();
        let max = (0..60_000)
            .filter_map(|k| c.push(50.0 * (2.0 * PI * 1000.0 * k as f64 / fs_int).sin()))
            .fold(0.0f32, |m, v| m.max(v.abs()));
        assert!(max <= 1.0 && c.clipped > 0);
        let mut bad = quiet();
        bad.resonance_q = f64::NAN;
        assert!(PiezoChain::new(bad, fs_int, 6).is_err());
        assert!(PiezoChain::new(quiet(), fs_int, 1).is_err());
    }
}
