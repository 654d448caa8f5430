//! Short-time Fourier transform: a time–frequency amplitude map.
//!
//! This is an STFT, not a wavelet map: frames of `frame_len` samples, `hop` samples apart,
//! each windowed and transformed by [`SpectrumAnalyzer`], so every cell is an amplitude in the
//! signal's units (a stationary tone at a bin centre reads its amplitude in every frame).
//! Resolution trade-off: Δf = f_s / frame_len, Δt = hop / f_s (Allen 1977, IEEE Trans. ASSP 25(3)).

use serde::Serialize;

use super::spectrum::{SpectrumAnalyzer, Window};
use super::{check_positive, AnalysisError};

/// Amplitudes on a time × frequency grid, row-major by frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimeFrequencyMap {
    /// Time of each frame's centre (s, from the first sample).
    pub times: Vec<f64>,
    /// Frequency of each bin (Hz).
    pub frequencies: Vec<f64>,
    /// `amplitudes[frame * frequencies.len() + bin]` in signal units.
    pub amplitudes: Vec<f64>,
}

impl TimeFrequencyMap {
    /// Number of frames (rows).
    pub fn n_frames(&self) -> usize {
        self.times.len()
    }

    /// Number of frequency bins (columns).
    pub fn n_bins(&self) -> usize {
        self.frequencies.len()
    }

    /// Amplitude at (`frame`, `bin`), `None` outside the grid.
    pub fn get(&self, frame: usize, bin: usize) -> Option<f64> {
        if frame < self.n_frames() && bin < self.n_bins() {
            self.amplitudes.get(frame * self.n_bins() + bin).copied()
        } else {
            None
        }
    }

    /// The spectrum of one frame.
    pub fn frame(&self, frame: usize) -> Option<&[f64]> {
        let nb = self.n_bins();
        self.amplitudes.get(frame * nb..(frame + 1) * nb)
    }
}

/// STFT of `signal` sampled at `sample_rate` (Hz): frames of `frame_len` samples every `hop`
/// samples (no padding: the last partial frame is dropped).
pub fn stft(
    signal: &[f64],
    sample_rate: f64,
    frame_len: usize,
    hop: usize,
    window: Window,
) -> Result<TimeFrequencyMap, AnalysisError> {
    check_positive("sample_rate", sample_rate)?;
    if hop == 0 {
        return Err(AnalysisError::InvalidParameter {
            name: "hop",
            value: 0.0,
            reason: "must be ≥ 1 sample",
        });
    }
    if signal.len() < frame_len || frame_len < 2 {
        return Err(AnalysisError::TooShort {
            what: "STFT signal (vs frame length)",
            len: signal.len(),
            min: frame_len.max(2),
        });
    }
    let mut an = SpectrumAnalyzer::new(frame_len, sample_rate, window)?;
    let nb = an.num_bins();
    let n_frames = (signal.len() - frame_len) / hop + 1;
    let mut amplitudes = vec![0.0; n_frames * nb];
    let mut times = Vec::with_capacity(n_frames);
    for (f, row) in amplitudes.chunks_exact_mut(nb).enumerate() {
        let start = f * hop;
        an.amplitude_into(&signal[start..start + frame_len], row)?;
        times.push((start as f64 + 0.5 * (frame_len - 1) as f64) / sample_rate);
    }
    let frequencies = (0..nb).map(|k| k as f64 * an.resolution()).collect();
    Ok(TimeFrequencyMap {
        times,
        frequencies,
        amplitudes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn tone_switch_is_located_in_time_and_frequency() {
        // 100 Hz for the first second, 300 Hz for the second (fs = 1024 Hz, both on bin centres
        // of a 256-sample frame: Δf = 4 Hz). Frames wholly inside each half read amplitude 1.
        let fs = 1024.0;
        let x: Vec<f64> = (0..2048)
            .map(|i| {
                let t = i as f64 / fs;
                if i < 1024 {
                    (2.0 * PI * 100.0 * t).sin()
                } else {
                    (2.0 * PI * 300.0 * t).sin()
                }
            })
            .collect();
        let m = stft(&x, fs, 256, 128, Window::Hann).unwrap();
        assert_eq!(m.n_frames(), (2048 - 256) / 128 + 1);
        assert_eq!(m.n_bins(), 129);
        assert_eq!(m.frequencies[25], 100.0);
        for f in 0..m.n_frames() {
            let start = f * 128;
            let row = m.frame(f).unwrap();
            if start + 256 <= 1024 {
                assert!((row[25] - 1.0).abs() < 1e-9 && row[75] < 1e-9, "frame {f}");
            } else if start >= 1024 {
                assert!((row[75] - 1.0).abs() < 1e-9 && row[25] < 1e-9, "frame {f}");
            }
        }
        assert!((m.times[0] - 127.5 / fs).abs() < 1e-12);
        assert_eq!(m.get(0, 25), m.frame(0).map(|r| r[25]));
        assert_eq!(m.get(m.n_frames(), 0), None);
    }

    #[test]
    fn rejects_bad_input() {
        assert!(stft(&[0.0; 10], 1.0, 16, 4, Window::Hann).is_err());
        assert!(stft(&[0.0; 32], 1.0, 16, 0, Window::Hann).is_err());
        assert!(stft(&[0.0; 32], -1.0, 16, 4, Window::Hann).is_err());
    }
}
