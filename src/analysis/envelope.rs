//! Envelope analysis of bearing faults: band-pass around a resonance, Hilbert envelope, its
//! spectrum, and the amplitudes at given lines (BPFO, BPFI, BSF, FTF …).
//!
//! # Background
//! A local bearing defect makes a short impact each time a roller meets it; each impact rings
//! the structure's resonances, so the fault repeats at the defect frequency as a modulation of
//! a high-frequency carrier, not as a line at low frequency, where the gear mesh dominates.
//! The classic remedy (Randall & Antoni, MSSP 25 (2011) 485–520, §3): band-pass the signal
//! around a resonance the impacts excite, take the envelope (modulus of the analytic signal),
//! and read the fault frequencies in the envelope's spectrum.
//!
//! - **Band-pass and envelope**, in the FFT domain over the whole record (circular): X = FFT(x),
//!   the band's bins kept, b = IFFT(X·1_band), its Hilbert transform h = IFFT(−i sgn(f) X·1_band),
//!   envelope e = √(b² + h²) (the analytic signal b + i h; two real inverse transforms).
//! - **Band choice** ([`BandChoice::Auto`]): the band with the highest spectral kurtosis
//!   SK = ⟨|a|⁴⟩ / ⟨|a|²⟩² − 2 of its analytic signal a (Antoni 2006, MSSP 20, 282–307; 0 for
//!   Gaussian noise, −1 for a steady tone, large for impacts), over a dyadic grid of bands:
//!   widths f_s/4, f_s/8, … down to the smallest width ≥ the minimum bandwidth (at least
//!   f_s/128), each level with bands at every half width (50 % overlap). A mesh harmonic in a
//!   band lowers its SK, so the rule also keeps away from the gear lines. The minimum bandwidth
//!   bounds what the envelope can show: a band of width W passes modulation up to W, so it must
//!   exceed the highest line to be read (the caller sets it, e.g. 1.5 × 2·BPFI).
//!   [`BandChoice::Fixed`] takes a user band.
//! - **Envelope spectrum**: the envelope minus its mean, Hann window, one-sided amplitude
//!   spectrum in the signal's units ([`super::spectrum`]).
//! - **Line amplitudes** ([`EnvelopeSpectrum::line`]): the largest bin within
//!   ± max(1 % of the line's frequency, 2 bins) of it (bearing lines move with 1–2 % slip and the
//!   bins of a short record are coarse); no scalloping correction (Hann: up to 1.42 dB low).

use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealToComplex};
use serde::Serialize;

use super::spectrum::{Spectrum, SpectrumAnalyzer, Window};
use super::{check_finite, check_positive, AnalysisError};

/// Search half-width of a line in the envelope spectrum: this fraction of its frequency …
pub const LINE_TOLERANCE_FRACTION: f64 = 0.01;
/// … or this many bins, whichever is wider.
pub const LINE_TOLERANCE_BINS: f64 = 2.0;

/// A forward and an inverse real FFT of one length (planned once).
pub(crate) struct RealFft {
    n: usize,
    fwd: Arc<dyn RealToComplex<f64>>,
    inv: Arc<dyn ComplexToReal<f64>>,
}

impl RealFft {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            n,
            fwd: super::plans::forward(n),
            inv: super::plans::inverse(n),
        }
    }

    /// X[k], k = 0…N/2 (unnormalised).
    pub(crate) fn forward(&self, x: &[f64]) -> Vec<Complex<f64>> {
        let mut input = x.to_vec();
        let mut out = self.fwd.make_output_vec();
        self.fwd
            .process(&mut input, &mut out)
            .expect("buffers sized by the plan");
        out
    }

    /// x[j] from one-sided bins (normalised by 1/N; the imaginary parts of DC and Nyquist are
    /// dropped, as a real signal has none).
    pub(crate) fn inverse(&self, spec: &[Complex<f64>]) -> Vec<f64> {
        let mut s = spec.to_vec();
        s[0].im = 0.0;
        if self.n.is_multiple_of(2) {
            let last = s.len() - 1;
            s[last].im = 0.0;
        }
        let mut out = self.inv.make_output_vec();
        self.inv
            .process(&mut s, &mut out)
            .expect("buffers sized by the plan");
        let scale = 1.0 / self.n as f64;
        out.iter_mut().for_each(|v| *v *= scale);
        out
    }

    /// [`Self::analytic`] into `b` and `h` (length N each), with `buf` (N/2 + 1 bins) as the
    /// working spectrum and `scratch` ([`Self::scratch`]) the transform's: no allocation, for the band search that tries ~25 bands of one
    /// record. The same transforms and order of operations as [`Self::inverse`], so the same
    /// values bit for bit.
    pub(crate) fn analytic_into(
        &self,
        spec: &[Complex<f64>],
        keep: impl Fn(usize) -> bool,
        (buf, scratch): (&mut [Complex<f64>], &mut [Complex<f64>]),
        (b, h): (&mut [f64], &mut [f64]),
    ) {
        let last = spec.len() - 1;
        let nyq = if self.n.is_multiple_of(2) {
            last
        } else {
            usize::MAX
        };
        let scale = 1.0 / self.n as f64;
        let zero = Complex::new(0.0, 0.0);
        for (k, (d, &c)) in buf.iter_mut().zip(spec).enumerate() {
            *d = if keep(k) { c } else { zero };
        }
        buf[0].im = 0.0;
        if self.n.is_multiple_of(2) {
            buf[last].im = 0.0;
        }
        self.inv
            .process_with_scratch(buf, b, scratch)
            .expect("buffers sized by the plan");
        b.iter_mut().for_each(|v| *v *= scale);
        for (k, (d, &c)) in buf.iter_mut().zip(spec).enumerate() {
            // −i · c in the band, nothing at DC and Nyquist.
            *d = if keep(k) && k != 0 && k != nyq {
                Complex::new(c.im, -c.re)
            } else {
                zero
            };
        }
        self.inv
            .process_with_scratch(buf, h, scratch)
            .expect("buffers sized by the plan");
        h.iter_mut().for_each(|v| *v *= scale);
    }

    /// Scratch of the inverse transform for [`Self::analytic_into`].
    pub(crate) fn scratch(&self) -> Vec<Complex<f64>> {
        self.inv.make_scratch_vec()
    }

    /// The band-passed signal b and its Hilbert transform h for the one-sided bins with
    /// `keep(k)` (DC and Nyquist never enter h).
    pub(crate) fn analytic(
        &self,
        spec: &[Complex<f64>],
        keep: impl Fn(usize) -> bool,
    ) -> (Vec<f64>, Vec<f64>) {
        let nyq = if self.n.is_multiple_of(2) {
            self.n / 2
        } else {
            usize::MAX
        };
        let band: Vec<Complex<f64>> = spec
            .iter()
            .enumerate()
            .map(|(k, &c)| if keep(k) { c } else { Complex::new(0.0, 0.0) })
            .collect();
        let hil: Vec<Complex<f64>> = band
            .iter()
            .enumerate()
            .map(|(k, &c)| {
                if k == 0 || k == nyq {
                    Complex::new(0.0, 0.0)
                } else {
                    // −i · c
                    Complex::new(c.im, -c.re)
                }
            })
            .collect();
        (self.inverse(&band), self.inverse(&hil))
    }
}

/// Envelope √(b² + h²) of a periodic (circular) signal `x`: the modulus of its analytic signal.
pub fn hilbert_envelope(x: &[f64]) -> Vec<f64> {
    let fft = RealFft::new(x.len());
    let (b, h) = fft.analytic(&fft.forward(x), |_| true);
    b.iter().zip(&h).map(|(b, h)| b.hypot(*h)).collect()
}

/// Which band the envelope is taken in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BandChoice {
    /// The band of highest spectral kurtosis, of width ≥ `min_bandwidth` Hz (see the module).
    Auto { min_bandwidth: f64 },
    /// A user band [low, high], Hz.
    Fixed { low: f64, high: f64 },
}

/// The band the envelope was taken in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Band {
    /// Lower edge, Hz.
    pub low_hz: f64,
    /// Upper edge, Hz.
    pub high_hz: f64,
    /// Spectral kurtosis ⟨|a|⁴⟩/⟨|a|²⟩² − 2 of the band's analytic signal (0 Gaussian).
    pub spectral_kurtosis: f64,
}

/// One line read in the envelope spectrum.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LineAmplitude {
    /// "BPFO", "2×BPFO", …
    pub label: String,
    /// The frequency asked for, Hz.
    pub frequency_hz: f64,
    /// Centre of the strongest bin within the search window, Hz.
    pub found_hz: f64,
    /// Its amplitude, signal units (envelope amplitude spectrum, Hann).
    pub amplitude: f64,
    /// Amplitude over the envelope spectrum's floor (median bin up to the plotted range).
    pub ratio_to_floor: f64,
}

/// An envelope spectrum with its band.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvelopeSpectrum {
    pub band: Band,
    /// How the band was chosen ("spectral kurtosis" or "user band").
    pub rule: &'static str,
    /// RMS of the envelope about its mean, signal units.
    pub envelope_rms: f64,
    /// The envelope's amplitude spectrum (Hann), signal units.
    pub spectrum: Spectrum,
}

/// SK of a band: ⟨|a|⁴⟩ / ⟨|a|²⟩² − 2.
fn spectral_kurtosis(b: &[f64], h: &[f64]) -> f64 {
    let (mut s2, mut s4) = (0.0, 0.0);
    for (b, h) in b.iter().zip(h) {
        let p = b * b + h * h;
        s2 += p;
        s4 += p * p;
    }
    let n = b.len() as f64;
    if s2 <= 0.0 {
        return f64::NEG_INFINITY;
    }
    (s4 / n) / (s2 / n).powi(2) - 2.0
}

/// The candidate bands of [`BandChoice::Auto`] (low, high) in Hz, widest first.
pub fn candidate_bands(sample_rate: f64, min_bandwidth: f64) -> Vec<(f64, f64)> {
    let nyq = 0.5 * sample_rate;
    let mut out = Vec::new();
    let mut width = nyq / 2.0;
    let floor = min_bandwidth.max(sample_rate / 128.0);
    while width >= floor {
        let mut low = 0.0;
        while low + width <= nyq * (1.0 + 1e-12) {
            out.push((low, (low + width).min(nyq)));
            low += 0.5 * width;
        }
        width *= 0.5;
    }
    if out.is_empty() {
        out.push((0.0, nyq));
    }
    out
}

/// Envelope spectrum of `signal` (sampled at `sample_rate` Hz) in the band `choice` gives.
pub fn envelope_spectrum(
    signal: &[f64],
    sample_rate: f64,
    choice: BandChoice,
) -> Result<EnvelopeSpectrum, AnalysisError> {
    check_positive("sample_rate", sample_rate)?;
    check_finite("signal", signal)?;
    if signal.len() < 64 {
        return Err(AnalysisError::TooShort {
            what: "envelope signal",
            len: signal.len(),
            min: 64,
        });
    }
    let n = signal.len();
    let mean = signal.iter().sum::<f64>() / n as f64;
    let x: Vec<f64> = signal.iter().map(|v| v - mean).collect();
    let fft = RealFft::new(n);
    let spec = fft.forward(&x);
    let df = sample_rate / n as f64;
    let in_band = |lo: f64, hi: f64| move |k: usize| (k as f64 * df) >= lo && (k as f64 * df) <= hi;
    let (band, rule, (b, h)) = match choice {
        BandChoice::Fixed { low, high } => {
            if !(low.is_finite() && high.is_finite() && low >= 0.0 && high > low) {
                return Err(AnalysisError::InvalidParameter {
                    name: "band",
                    value: low,
                    reason: "need 0 ≤ low < high (Hz)",
                });
            }
            if high - low < 2.0 * df || low >= 0.5 * sample_rate {
                return Err(AnalysisError::InvalidParameter {
                    name: "band",
                    value: high - low,
                    reason: "the band must lie below f_s/2 and span at least two bins",
                });
            }
            let bh = fft.analytic(&spec, in_band(low, high));
            let sk = spectral_kurtosis(&bh.0, &bh.1);
            (
                Band {
                    low_hz: low,
                    high_hz: high.min(0.5 * sample_rate),
                    spectral_kurtosis: sk,
                },
                "user band",
                bh,
            )
        }
        BandChoice::Auto { min_bandwidth } => {
            let mut best: Option<Band> = None;
            let (mut buf, mut scratch) = (spec.clone(), fft.scratch());
            let (mut b, mut h) = (vec![0.0; n], vec![0.0; n]);
            for (lo, hi) in candidate_bands(sample_rate, min_bandwidth) {
                let work = (buf.as_mut_slice(), scratch.as_mut_slice());
                fft.analytic_into(&spec, in_band(lo, hi), work, (&mut b, &mut h));
                let sk = spectral_kurtosis(&b, &h);
                if best.is_none_or(|b| sk > b.spectral_kurtosis) {
                    best = Some(Band {
                        low_hz: lo,
                        high_hz: hi,
                        spectral_kurtosis: sk,
                    });
                }
            }
            let band = best.expect("at least one candidate band");
            let bh = fft.analytic(&spec, in_band(band.low_hz, band.high_hz));
            (band, "spectral kurtosis", bh)
        }
    };
    // √(b² + h²) (not `hypot`: no overflow to guard against here, at ~5× the cost).
    let env: Vec<f64> = b
        .iter()
        .zip(&h)
        .map(|(b, h)| (b * b + h * h).sqrt())
        .collect();
    let em = env.iter().sum::<f64>() / n as f64;
    let env: Vec<f64> = env.iter().map(|v| v - em).collect();
    let envelope_rms = (env.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    let spectrum = SpectrumAnalyzer::new(n, sample_rate, Window::Hann)?.amplitude(&env)?;
    Ok(EnvelopeSpectrum {
        band,
        rule,
        envelope_rms,
        spectrum,
    })
}

impl EnvelopeSpectrum {
    /// Median envelope-spectrum amplitude over (0, `up_to` Hz]: the floor lines are compared
    /// with.
    pub fn floor(&self, up_to: f64) -> f64 {
        let a = &self.spectrum.amplitudes;
        let last = ((up_to / self.spectrum.resolution).floor() as usize).clamp(1, a.len() - 1);
        let mut v: Vec<f64> = a[1..=last].to_vec();
        let mid = v.len() / 2;
        let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
        *m
    }

    /// The amplitude at `frequency` Hz: the strongest bin within ± max(1 %, 2 bins), compared
    /// with `floor` (see [`Self::floor`]). A line above the spectrum's range reads 0.
    pub fn line(&self, label: impl Into<String>, frequency: f64, floor: f64) -> LineAmplitude {
        let a = &self.spectrum.amplitudes;
        let df = self.spectrum.resolution;
        let half = (LINE_TOLERANCE_FRACTION * frequency).max(LINE_TOLERANCE_BINS * df);
        let lo = (((frequency - half) / df).ceil().max(1.0)) as usize;
        let hi = (((frequency + half) / df).floor() as usize).min(a.len() - 1);
        let (k, amp) = (lo..=hi)
            .map(|k| (k, a[k]))
            .max_by(|x, y| x.1.total_cmp(&y.1))
            .unwrap_or((0, 0.0));
        LineAmplitude {
            label: label.into(),
            frequency_hz: frequency,
            found_hz: if k == 0 { f64::NAN } else { k as f64 * df },
            amplitude: amp,
            ratio_to_floor: if floor > 0.0 { amp / floor } else { 0.0 },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// A seeded LCG: uniform in (0, 1).
    struct Lcg(u64);
    impl Lcg {
        fn uniform(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((self.0 >> 11) as f64 + 1.0) / 9_007_199_254_740_993.0
        }
        fn gauss(&mut self) -> f64 {
            (-2.0 * self.uniform().ln()).sqrt() * (2.0 * PI * self.uniform()).cos()
        }
    }

    #[test]
    fn hilbert_envelope_of_an_am_tone_is_its_modulation() {
        // (1 + 0.5 cos 2π 3j/N) cos 2π 40j/N: envelope 1 + 0.5 cos(…) exactly (Bedrosian: the
        // modulation's spectrum lies below the carrier's), to rounding.
        let n = 1024;
        let x: Vec<f64> = (0..n)
            .map(|j| {
                let t = j as f64 / n as f64;
                (1.0 + 0.5 * (2.0 * PI * 3.0 * t).cos()) * (2.0 * PI * 40.0 * t).cos()
            })
            .collect();
        let e = hilbert_envelope(&x);
        for (j, v) in e.iter().enumerate() {
            let want = 1.0 + 0.5 * (2.0 * PI * 3.0 * j as f64 / n as f64).cos();
            assert!((v - want).abs() < 1e-12, "{j}: {v} vs {want}");
        }
    }

    #[test]
    fn spectral_kurtosis_of_a_tone_and_of_noise() {
        // A steady tone: |a| constant, SK = 1 − 2 = −1. Gaussian noise: SK = 2 − 2 = 0 (± 0.05
        // over 2^16 samples: the standard error of ⟨|a|⁴⟩/⟨|a|²⟩² is ≈ √(20/N) ≈ 0.017 for
        // independent samples, larger for a band-limited one).
        let n = 1 << 16;
        let fs = 51_200.0;
        let tone: Vec<f64> = (0..n)
            .map(|j| (2.0 * PI * 1000.0 * j as f64 / fs).sin())
            .collect();
        let s = envelope_spectrum(
            &tone,
            fs,
            BandChoice::Fixed {
                low: 500.0,
                high: 1500.0,
            },
        )
        .unwrap();
        assert!(
            (s.band.spectral_kurtosis + 1.0).abs() < 1e-6,
            "{:?}",
            s.band
        );
        let mut r = Lcg(7);
        let noise: Vec<f64> = (0..n).map(|_| r.gauss()).collect();
        let s = envelope_spectrum(
            &noise,
            fs,
            BandChoice::Fixed {
                low: 5000.0,
                high: 15000.0,
            },
        )
        .unwrap();
        assert!(s.band.spectral_kurtosis.abs() < 0.05, "{:?}", s.band);
    }

    /// Impacts at `rate` Hz (1 % random jitter on each interval) ringing an 8 kHz resonance
    /// (ζ = 2 %), a 2327 Hz mesh tone of amplitude 1 and white Gaussian noise of σ = 0.2.
    fn bearing_signal(rate: f64, impacts: bool, fs: f64, n: usize) -> Vec<f64> {
        let mut r = Lcg(2024);
        let mut x: Vec<f64> = (0..n)
            .map(|j| (2.0 * PI * 2327.0 * j as f64 / fs).sin() + 0.2 * r.gauss())
            .collect();
        if impacts {
            let (f_n, zeta) = (8000.0, 0.02);
            let w_n = 2.0 * PI * f_n;
            let ring: Vec<f64> = (0..400)
                .map(|j| {
                    let t = j as f64 / fs;
                    (-zeta * w_n * t).exp() * (w_n * t).sin()
                })
                .collect();
            let mut t = 0.0;
            while t < n as f64 / fs {
                let j0 = (t * fs).round() as usize;
                for (i, v) in ring.iter().enumerate() {
                    if j0 + i < n {
                        x[j0 + i] += 2.0 * v;
                    }
                }
                t += (1.0 + 0.01 * (2.0 * r.uniform() - 1.0)) / rate;
            }
        }
        x
    }

    #[test]
    fn envelope_finds_a_bearing_line_under_a_mesh_tone() {
        // 1 s at 51.2 kHz (bins of 1 Hz), impacts at 97.3 Hz: the band of highest SK contains
        // the 8 kHz resonance, the envelope spectrum's strongest line is within 1 % of 97.3 Hz
        // and 2 × 97.3 Hz is found (a clear peak, ≥ 5× the floor); without the impacts the
        // amplitude at 97.3 Hz is at least 30× lower (measured: 0.272 vs 0.0020, 137×).
        let (fs, n, rate) = (51_200.0, 51_200usize, 97.3);
        let x = bearing_signal(rate, true, fs, n);
        let s = envelope_spectrum(
            &x,
            fs,
            BandChoice::Auto {
                min_bandwidth: 1.5 * 2.0 * rate,
            },
        )
        .unwrap();
        assert!(
            s.band.low_hz <= 8000.0 && s.band.high_hz >= 8000.0,
            "{:?}",
            s.band
        );
        assert!(s.band.spectral_kurtosis > 1.0, "{:?}", s.band);
        let top = s.spectrum.peaks(0.0, 1)[0];
        assert!(
            (top.frequency - rate).abs() < 0.01 * rate,
            "strongest envelope line at {} Hz",
            top.frequency
        );
        let floor = s.floor(5.0 * rate);
        let l1 = s.line("f", rate, floor);
        let l2 = s.line("2f", 2.0 * rate, floor);
        assert!((l1.found_hz - rate).abs() <= 0.01 * rate, "{l1:?}");
        assert!(
            (l2.found_hz - 2.0 * rate).abs() <= 0.01 * 2.0 * rate,
            "{l2:?}"
        );
        assert!(l2.ratio_to_floor > 5.0, "{l2:?}");
        let y = bearing_signal(rate, false, fs, n);
        let s0 = envelope_spectrum(
            &y,
            fs,
            BandChoice::Auto {
                min_bandwidth: 1.5 * 2.0 * rate,
            },
        )
        .unwrap();
        let l0 = s0.line("f", rate, s0.floor(5.0 * rate));
        println!(
            "with impacts {:?} {l1:?} {l2:?}; without {:?} {l0:?}",
            s.band, s0.band
        );
        assert!(l1.amplitude > 30.0 * l0.amplitude, "{l1:?} vs {l0:?}");
    }

    #[test]
    fn candidate_bands_tile_the_spectrum() {
        // f_s = 51.2 kHz, minimum 2.5 kHz: widths 12.8, 6.4, 3.2 kHz with 50 % overlap:
        // 3 + 7 + 15 bands, every band inside [0, f_s/2].
        let b = candidate_bands(51_200.0, 2500.0);
        assert_eq!(b.len(), 3 + 7 + 15);
        assert!(b.iter().all(|&(l, h)| l >= 0.0 && h <= 25_600.0 && h > l));
        assert!(envelope_spectrum(
            &[0.0; 128],
            1000.0,
            BandChoice::Fixed {
                low: 300.0,
                high: 200.0
            }
        )
        .is_err());
    }
}
