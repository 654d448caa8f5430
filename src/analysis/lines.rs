//! Lines and sidebands in a [`Spectrum`]: named lines (f_m and its harmonics, the shaft
//! frequencies) found against the noise floor, and the sideband families around the mesh
//! harmonics (subharmonic f_m/q families and shaft-order families) with the dominant interval
//! a motion reads off the spectrum.

use serde::Serialize;

use super::spectrum::Spectrum;
use super::{check_positive, AnalysisError};

/// A line to look for, e.g. `("f_m", 2327.0)`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LineQuery {
    /// Name printed in reports ("f_m", "2f_m", "f_r1", …).
    pub label: String,
    /// Expected frequency (Hz).
    pub frequency: f64,
}

impl LineQuery {
    /// The usual gear lines: f_m, 2f_m … `harmonics`·f_m, then each shaft frequency
    /// labelled f_r1, f_r2, … (Hz).
    pub fn mesh_lines(
        mesh_frequency: f64,
        harmonics: usize,
        shaft_frequencies: &[f64],
    ) -> Vec<Self> {
        let mut v: Vec<Self> = (1..=harmonics)
            .map(|k| LineQuery {
                label: if k == 1 {
                    "f_m".to_string()
                } else {
                    format!("{k}f_m")
                },
                frequency: k as f64 * mesh_frequency,
            })
            .collect();
        v.extend(
            shaft_frequencies
                .iter()
                .enumerate()
                .map(|(i, &f)| LineQuery {
                    label: format!("f_r{}", i + 1),
                    frequency: f,
                }),
        );
        v
    }
}

/// Acceptance rule for a line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LineSearch {
    /// Half-width of the search window around the expected frequency, in bins (default 2).
    pub tolerance_bins: usize,
    /// A line must exceed `min_snr` × the noise floor (median bin amplitude). Default 10.
    pub min_snr: f64,
    /// …and this absolute amplitude (signal units). Default 0.
    pub min_amplitude: f64,
}

impl Default for LineSearch {
    fn default() -> Self {
        Self {
            tolerance_bins: 2,
            min_snr: 10.0,
            min_amplitude: 0.0,
        }
    }
}

/// The result for one [`LineQuery`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DetectedLine {
    /// Label of the query.
    pub label: String,
    /// Expected frequency (Hz).
    pub expected: f64,
    /// Frequency of the strongest bin in the window, interpolated (Hz).
    pub frequency: f64,
    /// Its amplitude (signal units, scalloping-corrected for Hann).
    pub amplitude: f64,
    /// Whether it is a local peak passing the [`LineSearch`] thresholds.
    pub present: bool,
}

/// Which interval separates the dominant sidebands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum SidebandInterval {
    /// No sideband family found: only f_m and its harmonics.
    None,
    /// Lines at (m/q)·f_m with gcd(m, q) = 1: a subharmonic family of spacing f_m/q
    /// (period-q motion gives q = 2, 3, …).
    Subharmonic { q: u32 },
    /// Lines at k·f_m ± j·f_r: modulation by shaft `index` (0 → f_r1, 1 → f_r2, …).
    Shaft { index: usize },
}

impl SidebandInterval {
    /// "none", "f_m/2", "f_m/3", …, "f_r1", "f_r2", ….
    pub fn label(&self) -> String {
        match self {
            SidebandInterval::None => "none".to_string(),
            SidebandInterval::Subharmonic { q } => format!("f_m/{q}"),
            SidebandInterval::Shaft { index } => format!("f_r{}", index + 1),
        }
    }
}

/// Settings of [`Spectrum::sidebands`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SidebandSearch {
    /// Mesh frequency f_m (Hz).
    pub mesh_frequency: f64,
    /// Harmonics k = 1…`harmonics` of f_m around which sidebands are sought (default 3).
    pub harmonics: usize,
    /// Largest q of the f_m/q families (default 8).
    pub max_subharmonic: u32,
    /// Shaft frequencies f_r1, f_r2, … (Hz).
    pub shaft_frequencies: Vec<f64>,
    /// Sideband orders j = 1…`shaft_orders` for shaft families (default 2).
    pub shaft_orders: usize,
    /// Per-line acceptance (peak, SNR over the median floor, absolute floor).
    pub line: LineSearch,
    /// A sideband must also reach this fraction of the f_m line amplitude (default 0.01).
    pub min_relative: f64,
}

impl SidebandSearch {
    /// Defaults around `mesh_frequency` with the given shaft frequencies.
    pub fn new(mesh_frequency: f64, shaft_frequencies: &[f64]) -> Self {
        Self {
            mesh_frequency,
            harmonics: 3,
            max_subharmonic: 8,
            shaft_frequencies: shaft_frequencies.to_vec(),
            shaft_orders: 2,
            line: LineSearch::default(),
            min_relative: 0.01,
        }
    }
}

/// The lines found for one sideband family.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SidebandFamily {
    /// Which family.
    pub interval: SidebandInterval,
    /// Its spacing (Hz): f_m/q or f_r.
    pub spacing: f64,
    /// Positions looked at (below Nyquist; positions shared with a coarser family or a
    /// harmonic are left to that one).
    pub searched: usize,
    /// Positions where a line passed the thresholds.
    pub found: usize,
    /// Largest amplitude among the found lines (0 if none), signal units.
    pub max_amplitude: f64,
    /// Frequencies (Hz) of the found lines.
    pub frequencies: Vec<f64>,
}

/// Result of [`Spectrum::sidebands`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SidebandReport {
    /// Amplitude of the f_m line (signal units).
    pub mesh_amplitude: f64,
    /// Noise floor used: median bin amplitude.
    pub noise_floor: f64,
    /// Every family examined, subharmonic ones first (q = 2…max), then shafts.
    pub families: Vec<SidebandFamily>,
    /// The dominant interval: the finest (largest q) subharmonic family with at least one line;
    /// if none, the shaft family with the strongest line; else [`SidebandInterval::None`].
    /// (A period-q response puts lines every f_m/q, so the finest family present is the
    /// spacing one reads off the spectrum; in a broadband chaotic spectrum it is not meaningful.)
    pub dominant: SidebandInterval,
    /// Spacing of the dominant family (Hz), `None` for [`SidebandInterval::None`].
    pub dominant_spacing: Option<f64>,
}

fn gcd(mut a: u64, mut b: u64) -> u64 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

impl Spectrum {
    /// The strongest bin within ±`tol` bins of `f` (Hz), whether it is a local maximum.
    fn strongest_near(&self, f: f64, tol: usize) -> Option<(usize, bool)> {
        if !(f.is_finite() && f >= 0.0) {
            return None;
        }
        let centre = (f / self.resolution).round();
        if centre >= self.amplitudes.len() as f64 {
            return None;
        }
        let c = centre as usize;
        let lo = c.saturating_sub(tol);
        let hi = (c + tol).min(self.amplitudes.len() - 1);
        let k = (lo..=hi).max_by(|&i, &j| self.amplitudes[i].total_cmp(&self.amplitudes[j]))?;
        Some((k, self.is_local_max(k)))
    }

    /// Looks for each query line (see [`LineSearch`] for the rule).
    pub fn detect_lines(&self, queries: &[LineQuery], search: &LineSearch) -> Vec<DetectedLine> {
        let floor = self.noise_floor();
        queries
            .iter()
            .map(
                |q| match self.strongest_near(q.frequency, search.tolerance_bins) {
                    Some((k, peak)) => {
                        let (frequency, amplitude) = self.refine(k);
                        DetectedLine {
                            label: q.label.clone(),
                            expected: q.frequency,
                            frequency,
                            amplitude,
                            present: peak
                                && amplitude >= search.min_snr * floor
                                && amplitude >= search.min_amplitude,
                        }
                    }
                    None => DetectedLine {
                        label: q.label.clone(),
                        expected: q.frequency,
                        frequency: f64::NAN,
                        amplitude: 0.0,
                        present: false,
                    },
                },
            )
            .collect()
    }

    /// Sideband families around f_m and its harmonics (see [`SidebandReport`]).
    ///
    /// Subharmonic family q looks at (m/q)·f_m for 1 ≤ m < (harmonics + 1)·q with
    /// gcd(m, q) = 1, so each position belongs to exactly one family (f_m/2 lines are not
    /// counted again by f_m/4). Shaft family i looks at k·f_m ± j·f_ri (k = 1…harmonics,
    /// j = 1…shaft_orders), skipping positions within the tolerance of a harmonic or of a
    /// subharmonic position.
    pub fn sidebands(&self, s: &SidebandSearch) -> Result<SidebandReport, AnalysisError> {
        check_positive("mesh_frequency", s.mesh_frequency)?;
        for &f in &s.shaft_frequencies {
            check_positive("shaft_frequency", f)?;
        }
        let fm = s.mesh_frequency;
        let floor = self.noise_floor();
        let nyquist = self.frequency(self.amplitudes.len().saturating_sub(1));
        let mesh_amplitude = match self.strongest_near(fm, s.line.tolerance_bins) {
            Some((k, _)) => self.refine(k).1,
            None => 0.0,
        };
        let threshold = (s.line.min_snr * floor)
            .max(s.line.min_amplitude)
            .max(s.min_relative * mesh_amplitude);
        let tol_hz = (s.line.tolerance_bins as f64 + 0.5) * self.resolution;
        let mut families = Vec::new();
        let examine = |interval, spacing, positions: Vec<f64>| {
            let mut fam = SidebandFamily {
                interval,
                spacing,
                searched: 0,
                found: 0,
                max_amplitude: 0.0,
                frequencies: Vec::new(),
            };
            for f in positions {
                if f <= 0.0 || f >= nyquist {
                    continue;
                }
                fam.searched += 1;
                if let Some((k, true)) = self.strongest_near(f, s.line.tolerance_bins) {
                    let (freq, amp) = self.refine(k);
                    if amp >= threshold {
                        fam.found += 1;
                        fam.max_amplitude = fam.max_amplitude.max(amp);
                        fam.frequencies.push(freq);
                    }
                }
            }
            fam
        };
        let h = s.harmonics.max(1) as u64;
        let mut sub_positions = Vec::new();
        for q in 2..=u64::from(s.max_subharmonic.max(1)) {
            let pos: Vec<f64> = (1..(h + 1) * q)
                .filter(|&m| gcd(m, q) == 1)
                .map(|m| m as f64 * fm / q as f64)
                .collect();
            sub_positions.extend_from_slice(&pos);
            families.push(examine(
                SidebandInterval::Subharmonic { q: q as u32 },
                fm / q as f64,
                pos,
            ));
        }
        // Coarsest spacing first: a position k·f_m ± j·f_r shared by two shafts (f_m ± f_r1 =
        // f_m ± 2 f_r2 for a 1:2 ratio) belongs to the larger f_r, at the lower order.
        let mut order: Vec<usize> = (0..s.shaft_frequencies.len()).collect();
        order.sort_by(|&a, &b| s.shaft_frequencies[b].total_cmp(&s.shaft_frequencies[a]));
        let mut shaft_families = Vec::new();
        for index in order {
            let fr = s.shaft_frequencies[index];
            let mut pos = Vec::new();
            for k in 1..=h {
                for j in 1..=s.shaft_orders {
                    for sign in [-1.0, 1.0] {
                        let f = k as f64 * fm + sign * j as f64 * fr;
                        let near_harmonic = ((f / fm).round() * fm - f).abs() < tol_hz;
                        let near_sub = sub_positions.iter().any(|&p| (p - f).abs() < tol_hz);
                        if !near_harmonic && !near_sub {
                            pos.push(f);
                        }
                    }
                }
            }
            sub_positions.extend_from_slice(&pos);
            shaft_families.push(examine(SidebandInterval::Shaft { index }, fr, pos));
        }
        shaft_families.sort_by_key(|f| match f.interval {
            SidebandInterval::Shaft { index } => index,
            _ => 0,
        });
        families.extend(shaft_families);
        let dominant = families
            .iter()
            .filter(|f| f.found > 0 && matches!(f.interval, SidebandInterval::Subharmonic { .. }))
            .max_by_key(|f| match f.interval {
                SidebandInterval::Subharmonic { q } => q,
                _ => 0,
            })
            .or_else(|| {
                families
                    .iter()
                    .filter(|f| f.found > 0)
                    .max_by(|a, b| a.max_amplitude.total_cmp(&b.max_amplitude))
            });
        let (dominant, dominant_spacing) = match dominant {
            Some(f) => (f.interval, Some(f.spacing)),
            None => (SidebandInterval::None, None),
        };
        Ok(SidebandReport {
            mesh_amplitude,
            noise_floor: floor,
            families,
            dominant,
            dominant_spacing,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::spectrum::tests::{noise, tones};
    use crate::analysis::spectrum::{SpectrumAnalyzer, Window};

    #[test]
    fn detects_mesh_lines_and_shaft_lines() {
        // Gear-like signal: f_m = 500 Hz (25 teeth, f_r1 = 20 Hz; wheel f_r2 = 10 Hz), 2f_m,
        // 3f_m absent, shaft line f_r1 present, f_r2 absent.
        let (n, fs) = (8192, 8192.0);
        let x: Vec<f64> = tones(n, fs, &[(500.0, 1.0), (1000.0, 0.3), (20.0, 0.05)])
            .iter()
            .zip(noise(n, 0.01))
            .map(|(a, b)| a + b)
            .collect();
        let s = SpectrumAnalyzer::new(n, fs, Window::Hann)
            .unwrap()
            .amplitude(&x)
            .unwrap();
        let q = LineQuery::mesh_lines(500.0, 3, &[20.0, 10.0]);
        let d = s.detect_lines(&q, &LineSearch::default());
        let present: Vec<(&str, bool)> = d.iter().map(|l| (l.label.as_str(), l.present)).collect();
        assert_eq!(
            present,
            [
                ("f_m", true),
                ("2f_m", true),
                ("3f_m", false),
                ("f_r1", true),
                ("f_r2", false)
            ]
        );
        assert!((d[0].amplitude - 1.0).abs() < 1e-3);
        assert!((d[1].amplitude - 0.3).abs() < 1e-3);
        assert!((d[3].amplitude - 0.05).abs() < 1e-3);
    }

    fn dominant_of(lines: &[(f64, f64)], fm: f64, shafts: &[f64]) -> SidebandReport {
        let (n, fs) = (16384, 16384.0);
        let x: Vec<f64> = tones(n, fs, lines)
            .iter()
            .zip(noise(n, 0.002))
            .map(|(a, b)| a + b)
            .collect();
        let s = SpectrumAnalyzer::new(n, fs, Window::Hann)
            .unwrap()
            .amplitude(&x)
            .unwrap();
        s.sidebands(&SidebandSearch::new(fm, shafts)).unwrap()
    }

    #[test]
    fn sideband_interval_of_synthetic_spectra() {
        let fm = 960.0; // 24 teeth at 40 Hz; wheel 20 Hz
        let sh = [40.0, 20.0];
        let base = [(fm, 1.0), (2.0 * fm, 0.4)];
        // Only f_m and 2f_m: none.
        let r = dominant_of(&base, fm, &sh);
        assert_eq!(r.dominant, SidebandInterval::None);
        assert!((r.mesh_amplitude - 1.0).abs() < 1e-3);
        // Period-2 content: lines at f_m/2, 3f_m/2.
        let mut l = base.to_vec();
        l.extend([(fm / 2.0, 0.1), (1.5 * fm, 0.08)]);
        let r = dominant_of(&l, fm, &sh);
        assert_eq!(r.dominant, SidebandInterval::Subharmonic { q: 2 });
        assert_eq!(r.dominant_spacing, Some(fm / 2.0));
        // Period-3: f_m/3, 2f_m/3, 4f_m/3.
        let mut l = base.to_vec();
        l.extend([
            (fm / 3.0, 0.05),
            (2.0 * fm / 3.0, 0.06),
            (4.0 * fm / 3.0, 0.04),
        ]);
        assert_eq!(
            dominant_of(&l, fm, &sh).dominant,
            SidebandInterval::Subharmonic { q: 3 }
        );
        // Period-4 (after a doubling of period-2): f_m/4 family is the finest.
        let mut l = base.to_vec();
        l.extend([
            (fm / 2.0, 0.1),
            (fm / 4.0, 0.03),
            (0.75 * fm, 0.03),
            (1.25 * fm, 0.02),
        ]);
        let r = dominant_of(&l, fm, &sh);
        assert_eq!(r.dominant, SidebandInterval::Subharmonic { q: 4 });
        assert_eq!(r.dominant.label(), "f_m/4");
        // Shaft modulation (rig at 3000 r/min): f_m ± f_r1, 2f_m ± f_r1.
        let mut l = base.to_vec();
        l.extend([
            (fm - 40.0, 0.05),
            (fm + 40.0, 0.05),
            (2.0 * fm + 40.0, 0.02),
        ]);
        let r = dominant_of(&l, fm, &sh);
        assert_eq!(r.dominant, SidebandInterval::Shaft { index: 0 });
        assert_eq!(r.dominant.label(), "f_r1");
    }
}
