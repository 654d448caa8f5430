//! One-sided amplitude spectrum of a real signal and its peaks (the line and sideband search
//! over a spectrum is [`super::lines`]; its types are re-exported here).
//!
//! # Signal-processing background
//! For a record x\[n\], n = 0…N−1, sampled at f_s, with window w\[n\], the DFT is
//! X\[k\] = Σ w\[n\] x\[n\] e^{−2πikn/N}, at frequencies f_k = k·f_s/N (resolution Δf = f_s/N).
//! A sine A·cos(2π f_k n/f_s + φ) at a bin centre gives |X\[k\]| = A·Σw/2, so the one-sided
//! amplitude spectrum in the signal's own units is
//!
//! A\[k\] = 2|X\[k\]| / Σw  (0 < k < N/2),   A\[0\] = |X\[0\]| / Σw,   A\[N/2\] = |X\[N/2\]| / Σw (N even),
//!
//! i.e. the window's coherent gain Σw/N is divided out (Harris 1978, Proc. IEEE 66(1), §III).
//! Between bins a Hann-windowed tone reads low by up to 1.42 dB (scalloping loss); [`Spectrum::peaks`]
//! corrects it with the two-bin Hann interpolation δ = (2a − 1)/(a + 1), a = A\[k±1\]/A\[k\]
//! (Grandke 1983, IEEE Trans. Instrum. Meas. 32(2)), and the Hann response
//! W(δ) = sinc(δ)/(1 − δ²).
//!
//! The FFT is planned once ([`SpectrumAnalyzer::new`], realfft) and its buffers reused, so
//! [`SpectrumAnalyzer::amplitude_into`] does not allocate.
//!
//! ```
//! use gearbox_sim::analysis::spectrum::{SpectrumAnalyzer, Window};
//! // 0.05 mm at 2327 Hz sampled at 2^15 Hz for 1 s: bin 2327 (Δf = 1 Hz) reads 0.05.
//! let fs = 32768.0;
//! let x: Vec<f64> = (0..32768)
//!     .map(|i| 0.05 * (2.0 * std::f64::consts::PI * 2327.0 * i as f64 / fs).sin())
//!     .collect();
//! let mut an = SpectrumAnalyzer::new(x.len(), fs, Window::Hann)?;
//! let s = an.amplitude(&x)?;
//! assert_eq!(an.resolution(), 1.0);
//! assert!((s.amplitudes[2327] - 0.05).abs() < 1e-12);
//! let p = s.peaks(1e-3, 1)[0];
//! assert!((p.frequency - 2327.0).abs() < 1e-6);
//! # Ok::<(), gearbox_sim::analysis::AnalysisError>(())
//! ```

use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::RealToComplex;
use serde::Serialize;

use super::{check_finite, check_positive, AnalysisError};

pub use super::lines::{
    DetectedLine, LineQuery, LineSearch, SidebandFamily, SidebandInterval, SidebandReport,
    SidebandSearch,
};

/// Tapering window applied before the FFT (DFT-even / periodic forms).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize)]
pub enum Window {
    /// w = 1. Exact for tones on bin centres, strong leakage otherwise.
    Rectangular,
    /// w\[n\] = 0.5 − 0.5 cos(2πn/N): the default (sidelobes −31 dB, falling 18 dB/octave).
    #[default]
    Hann,
    /// w\[n\] = 0.54 − 0.46 cos(2πn/N) (first sidelobe −43 dB).
    Hamming,
}

impl Window {
    /// The `n` window coefficients.
    pub fn coefficients(self, n: usize) -> Vec<f64> {
        let c = |a0: f64, a1: f64| -> Vec<f64> {
            (0..n)
                .map(|i| a0 - a1 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos())
                .collect()
        };
        match self {
            Window::Rectangular => vec![1.0; n],
            Window::Hann => c(0.5, 0.5),
            Window::Hamming => c(0.54, 0.46),
        }
    }
}

/// A planned FFT of fixed length with its window and buffers (plan once, reuse).
pub struct SpectrumAnalyzer {
    n: usize,
    sample_rate: f64,
    window_kind: Window,
    window: Arc<Vec<f64>>,
    window_sum: f64,
    fft: Arc<dyn RealToComplex<f64>>,
    input: Vec<f64>,
    output: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl std::fmt::Debug for SpectrumAnalyzer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SpectrumAnalyzer")
            .field("n", &self.n)
            .field("sample_rate", &self.sample_rate)
            .field("window", &self.window_kind)
            .finish()
    }
}

impl SpectrumAnalyzer {
    /// Plans a transform of `n` samples (n ≥ 2) at `sample_rate` (Hz, > 0).
    pub fn new(n: usize, sample_rate: f64, window: Window) -> Result<Self, AnalysisError> {
        if n < 2 {
            return Err(AnalysisError::TooShort {
                what: "spectrum length",
                len: n,
                min: 2,
            });
        }
        check_positive("sample_rate", sample_rate)?;
        let fft = super::plans::forward(n);
        let coeffs = super::plans::window(window, n);
        let window_sum = coeffs.iter().sum();
        Ok(Self {
            n,
            sample_rate,
            window_kind: window,
            window: coeffs,
            window_sum,
            input: fft.make_input_vec(),
            output: fft.make_output_vec(),
            scratch: fft.make_scratch_vec(),
            fft,
        })
    }

    /// Record length N (samples).
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false (N ≥ 2); for clippy's `len_without_is_empty`.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Number of one-sided bins, N/2 + 1.
    pub fn num_bins(&self) -> usize {
        self.n / 2 + 1
    }

    /// Frequency resolution Δf = f_s/N (Hz).
    pub fn resolution(&self) -> f64 {
        self.sample_rate / self.n as f64
    }

    /// Sample rate f_s (Hz).
    pub fn sample_rate(&self) -> f64 {
        self.sample_rate
    }

    /// The window in use.
    pub fn window(&self) -> Window {
        self.window_kind
    }

    /// Writes the one-sided amplitude spectrum of `signal` (length N, signal units) into
    /// `out` (length N/2 + 1). No allocation.
    pub fn amplitude_into(&mut self, signal: &[f64], out: &mut [f64]) -> Result<(), AnalysisError> {
        if signal.len() != self.n {
            return Err(AnalysisError::LengthMismatch {
                what: "signal vs planned FFT length",
                expected: self.n,
                got: signal.len(),
            });
        }
        if out.len() != self.num_bins() {
            return Err(AnalysisError::LengthMismatch {
                what: "output vs number of bins",
                expected: self.num_bins(),
                got: out.len(),
            });
        }
        check_finite("signal", signal)?;
        for ((dst, &x), &w) in self.input.iter_mut().zip(signal).zip(self.window.iter()) {
            *dst = x * w;
        }
        self.fft
            .process_with_scratch(&mut self.input, &mut self.output, &mut self.scratch)
            .expect("buffers were made by the plan, so their lengths match");
        let two_over = 2.0 / self.window_sum;
        for (k, (a, c)) in out.iter_mut().zip(&self.output).enumerate() {
            let edge = k == 0 || (self.n.is_multiple_of(2) && k == self.n / 2);
            // |c| as √(re² + im²): `hypot` guards against an overflow no finite signal of
            // sane size reaches, at ~5× the cost per bin.
            *a = (c.re * c.re + c.im * c.im).sqrt() * if edge { 0.5 * two_over } else { two_over };
        }
        Ok(())
    }

    /// The amplitude spectrum of `signal` (length N) as a new [`Spectrum`].
    pub fn amplitude(&mut self, signal: &[f64]) -> Result<Spectrum, AnalysisError> {
        let mut amplitudes = vec![0.0; self.num_bins()];
        self.amplitude_into(signal, &mut amplitudes)?;
        Ok(Spectrum {
            resolution: self.resolution(),
            window: self.window_kind,
            amplitudes,
        })
    }
}

/// A one-sided amplitude spectrum: `amplitudes[k]` (signal units) at `k · resolution` Hz.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Spectrum {
    /// Bin spacing Δf (Hz).
    pub resolution: f64,
    /// The window used (decides the peak interpolation).
    pub window: Window,
    /// Amplitude per bin, in the units of the signal.
    pub amplitudes: Vec<f64>,
}

/// A spectral peak (local maximum).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Peak {
    /// Index of the maximal bin.
    pub bin: usize,
    /// Interpolated frequency (Hz): two-bin Hann formula, parabolic for other windows.
    pub frequency: f64,
    /// Amplitude (signal units), scalloping-corrected for Hann; the bin value otherwise.
    pub amplitude: f64,
}

impl Spectrum {
    /// Frequency of bin `k` (Hz).
    pub fn frequency(&self, k: usize) -> f64 {
        k as f64 * self.resolution
    }

    /// All bin frequencies (Hz).
    pub fn frequencies(&self) -> Vec<f64> {
        (0..self.amplitudes.len())
            .map(|k| self.frequency(k))
            .collect()
    }

    /// Median bin amplitude: a robust noise floor.
    pub fn noise_floor(&self) -> f64 {
        let mut v = self.amplitudes.clone();
        if v.is_empty() {
            return 0.0;
        }
        let mid = v.len() / 2;
        let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
        *m
    }

    pub(super) fn is_local_max(&self, k: usize) -> bool {
        let a = &self.amplitudes;
        let left = k == 0 || a[k] > a[k - 1];
        let right = k + 1 >= a.len() || a[k] >= a[k + 1];
        left && right
    }

    /// Interpolated (frequency, amplitude) of the peak at bin `k`.
    pub(super) fn refine(&self, k: usize) -> (f64, f64) {
        let a = &self.amplitudes;
        let ak = a[k];
        if k == 0 || k + 1 >= a.len() || ak <= 0.0 {
            return (self.frequency(k), ak);
        }
        let (l, r) = (a[k - 1], a[k + 1]);
        match self.window {
            Window::Hann => {
                // Two-bin interpolation towards the larger neighbour (Grandke 1983).
                let (ratio, sign) = if r >= l {
                    (r / ak, 1.0)
                } else {
                    (l / ak, -1.0)
                };
                let d = ((2.0 * ratio - 1.0) / (ratio + 1.0)).clamp(0.0, 0.5);
                let w = if d < 1e-12 {
                    1.0
                } else {
                    let pd = std::f64::consts::PI * d;
                    pd.sin() / pd / (1.0 - d * d)
                };
                (self.frequency(k) + sign * d * self.resolution, ak / w)
            }
            _ => {
                let den = l - 2.0 * ak + r;
                let d = if den.abs() > 0.0 {
                    (0.5 * (l - r) / den).clamp(-0.5, 0.5)
                } else {
                    0.0
                };
                (self.frequency(k) + d * self.resolution, ak)
            }
        }
    }

    /// Local maxima with amplitude ≥ `min_amplitude`, strongest first, at most `max_peaks`.
    /// Bin 0 (DC) is skipped.
    pub fn peaks(&self, min_amplitude: f64, max_peaks: usize) -> Vec<Peak> {
        let mut v: Vec<Peak> = (1..self.amplitudes.len())
            .filter(|&k| self.amplitudes[k] >= min_amplitude && self.is_local_max(k))
            .map(|k| {
                let (frequency, amplitude) = self.refine(k);
                Peak {
                    bin: k,
                    frequency,
                    amplitude,
                }
            })
            .collect();
        v.sort_by(|a, b| b.amplitude.total_cmp(&a.amplitude));
        v.truncate(max_peaks);
        v
    }
}

/// Naive O(N²) one-sided amplitude spectrum with the same scaling as
/// [`SpectrumAnalyzer::amplitude_into`]: the reference the FFT is checked against.
pub fn naive_amplitude(signal: &[f64], window: Window) -> Vec<f64> {
    let n = signal.len();
    let w = window.coefficients(n);
    let sum: f64 = w.iter().sum();
    (0..=n / 2)
        .map(|k| {
            let (mut re, mut im) = (0.0, 0.0);
            for (i, (&x, &wi)) in signal.iter().zip(&w).enumerate() {
                let ph = -2.0 * std::f64::consts::PI * ((k * i) % n) as f64 / n as f64;
                re += wi * x * ph.cos();
                im += wi * x * ph.sin();
            }
            let edge = k == 0 || (n.is_multiple_of(2) && k == n / 2);
            (re * re + im * im).sqrt() * if edge { 1.0 } else { 2.0 } / sum
        })
        .collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// A sum of cosines (frequency Hz, amplitude) sampled at `fs`, with fixed phases.
    pub(crate) fn tones(n: usize, fs: f64, lines: &[(f64, f64)]) -> Vec<f64> {
        (0..n)
            .map(|i| {
                let t = i as f64 / fs;
                lines
                    .iter()
                    .map(|&(f, a)| a * (2.0 * PI * f * t + 0.3 * f / 100.0).cos())
                    .sum()
            })
            .collect()
    }

    /// Small deterministic noise (xorshift64*, fixed seed), uniform in [−a, a].
    pub(crate) fn noise(n: usize, a: f64) -> Vec<f64> {
        let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
        (0..n)
            .map(|_| {
                s ^= s >> 12;
                s ^= s << 25;
                s ^= s >> 27;
                let u = (s.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
                a * (2.0 * u - 1.0)
            })
            .collect()
    }

    #[test]
    fn fft_matches_naive_dft() {
        // Reference: the O(N²) DFT; odd and even lengths, all windows.
        for &n in &[64usize, 75, 256] {
            let x: Vec<f64> = tones(n, 1000.0, &[(50.0, 1.0), (123.4, 0.5)])
                .iter()
                .zip(noise(n, 0.1))
                .map(|(a, b)| a + b + 0.2)
                .collect();
            for w in [Window::Rectangular, Window::Hann, Window::Hamming] {
                let mut an = SpectrumAnalyzer::new(n, 1000.0, w).unwrap();
                let fast = an.amplitude(&x).unwrap();
                let slow = naive_amplitude(&x, w);
                assert_eq!(fast.amplitudes.len(), slow.len());
                for (a, b) in fast.amplitudes.iter().zip(&slow) {
                    assert!((a - b).abs() < 1e-12, "n={n} {w:?}: {a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn bin_centred_sine_reads_its_amplitude() {
        // A·cos at a bin centre reads A for every window (coherent gain divided out); DC reads
        // its value.
        let (n, fs) = (1024, 2048.0);
        let mut an = SpectrumAnalyzer::new(n, fs, Window::Hann).unwrap();
        assert_eq!(an.resolution(), 2.0);
        let x: Vec<f64> = tones(n, fs, &[(200.0, 3.0)])
            .iter()
            .map(|v| v + 0.5)
            .collect();
        for w in [Window::Rectangular, Window::Hann, Window::Hamming] {
            an = SpectrumAnalyzer::new(n, fs, w).unwrap();
            let s = an.amplitude(&x).unwrap();
            assert!((s.amplitudes[100] - 3.0).abs() < 1e-9, "{w:?}");
            assert!((s.amplitudes[0] - 0.5).abs() < 1e-9, "{w:?}");
        }
    }

    #[test]
    fn off_bin_peak_is_interpolated() {
        // Worst case half a bin off: raw Hann bin reads 0.849 A; the interpolated peak reads A.
        let (n, fs) = (4096, 4096.0);
        let mut an = SpectrumAnalyzer::new(n, fs, Window::Hann).unwrap();
        for &f in &[300.5, 301.25, 777.8] {
            let s = an.amplitude(&tones(n, fs, &[(f, 2.0)])).unwrap();
            let p = s.peaks(0.1, 1)[0];
            assert!((p.frequency - f).abs() < 0.01, "{f}: {}", p.frequency);
            assert!(
                (p.amplitude - 2.0).abs() < 0.01 * 2.0,
                "{f}: {}",
                p.amplitude
            );
        }
    }

    #[test]
    fn rejects_bad_input() {
        assert!(SpectrumAnalyzer::new(1, 1.0, Window::Hann).is_err());
        assert!(SpectrumAnalyzer::new(8, 0.0, Window::Hann).is_err());
        let mut an = SpectrumAnalyzer::new(8, 1.0, Window::Hann).unwrap();
        assert!(matches!(
            an.amplitude(&[0.0; 7]),
            Err(AnalysisError::LengthMismatch { .. })
        ));
        let mut x = [0.0; 8];
        x[3] = f64::NAN;
        assert_eq!(
            an.amplitude(&x),
            Err(AnalysisError::NonFinite {
                what: "signal",
                index: 3
            })
        );
    }
}
