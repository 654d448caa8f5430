//! Bifurcation sweep results and their reduction into contiguous motion ranges.
//!
//! A sweep runs the model at each parameter value (speed, Ω, …), keeps the Poincaré points,
//! classifies them and optionally estimates λ₁. This module only holds the results and
//! summarises them; running the points (in parallel or not) belongs to the caller.

use serde::Serialize;

use super::classify::Motion;
use super::AnalysisError;

/// One parameter value of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepPoint {
    /// The swept parameter (its unit is the caller's, e.g. r/min or dimensionless Ω).
    pub parameter: f64,
    /// The plotted Poincaré coordinate (e.g. the mesh displacement) of each section point.
    pub section: Vec<f64>,
    /// The classification.
    pub motion: Motion,
    /// Top Lyapunov exponent λ₁ (1/s, or 1 / the model's time unit), if estimated.
    pub lyapunov: Option<f64>,
    /// Peak-to-peak of the response over the recorded window (the response's unit).
    pub peak_to_peak: f64,
}

/// The reduced label of a sweep range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum MotionBand {
    /// period-1.
    Period1,
    /// period-n with n ≥ 2 (after period doubling or a subharmonic window).
    PeriodDoubling,
    /// quasi-periodic.
    QuasiPeriodic,
    /// chaotic.
    Chaotic,
    /// Not resolved by the classifier (long period or unsettled); kept apart, never merged.
    Unresolved,
}

impl MotionBand {
    /// "period-1", "period-doubling", "quasi-periodic", "chaotic", "unresolved".
    pub fn as_str(&self) -> &'static str {
        match self {
            MotionBand::Period1 => "period-1",
            MotionBand::PeriodDoubling => "period-doubling",
            MotionBand::QuasiPeriodic => "quasi-periodic",
            MotionBand::Chaotic => "chaotic",
            MotionBand::Unresolved => "unresolved",
        }
    }
}

impl From<Motion> for MotionBand {
    fn from(m: Motion) -> Self {
        match m {
            Motion::Periodic(1) => MotionBand::Period1,
            Motion::Periodic(_) => MotionBand::PeriodDoubling,
            Motion::QuasiPeriodic => MotionBand::QuasiPeriodic,
            Motion::Chaotic => MotionBand::Chaotic,
            Motion::Unresolved => MotionBand::Unresolved,
        }
    }
}

impl std::fmt::Display for MotionBand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A contiguous range of one reduced motion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MotionRange {
    /// The reduced motion.
    pub motion: MotionBand,
    /// Lower bound of the range.
    pub from: f64,
    /// Upper bound of the range.
    pub to: f64,
    /// Number of sweep points in it.
    pub points: usize,
}

/// Turns (parameter, motion) pairs into contiguous ranges of [`MotionBand`] that cover the
/// sweep without gaps: sorted by parameter, consecutive points of the same band are merged,
/// and the boundary between two ranges is put halfway between their neighbouring points (the
/// first range starts at the smallest parameter, the last ends at the largest).
/// Errors on an empty list or a non-finite parameter.
pub fn motion_ranges(points: &[(f64, Motion)]) -> Result<Vec<MotionRange>, AnalysisError> {
    if points.is_empty() {
        return Err(AnalysisError::TooShort {
            what: "sweep points",
            len: 0,
            min: 1,
        });
    }
    if let Some(index) = points.iter().position(|(p, _)| !p.is_finite()) {
        return Err(AnalysisError::NonFinite {
            what: "sweep parameter",
            index,
        });
    }
    let mut sorted: Vec<(f64, MotionBand)> = points
        .iter()
        .map(|&(p, m)| (p, MotionBand::from(m)))
        .collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out: Vec<MotionRange> = Vec::new();
    let mut last_param = sorted[0].0;
    for &(p, band) in &sorted {
        match out.last_mut() {
            Some(r) if r.motion == band => {
                r.to = p;
                r.points += 1;
            }
            Some(r) => {
                let mid = 0.5 * (last_param + p);
                r.to = mid;
                out.push(MotionRange {
                    motion: band,
                    from: mid,
                    to: p,
                    points: 1,
                });
            }
            None => out.push(MotionRange {
                motion: band,
                from: p,
                to: p,
                points: 1,
            }),
        }
        last_param = p;
    }
    Ok(out)
}

/// Ranges of a list of [`SweepPoint`]s.
pub fn sweep_ranges(points: &[SweepPoint]) -> Result<Vec<MotionRange>, AnalysisError> {
    let pairs: Vec<(f64, Motion)> = points.iter().map(|p| (p.parameter, p.motion)).collect();
    motion_ranges(&pairs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_cover_the_sweep_and_reduce_labels() {
        // chaos → period doubling (4, 2) → period-1, given out of order.
        let pts = [
            (5400.0, Motion::Periodic(4)),
            (5200.0, Motion::Chaotic),
            (5300.0, Motion::Chaotic),
            (5500.0, Motion::Periodic(2)),
            (5600.0, Motion::Periodic(1)),
            (5700.0, Motion::Periodic(1)),
        ];
        let r = motion_ranges(&pts).unwrap();
        let labels: Vec<&str> = r.iter().map(|x| x.motion.as_str()).collect();
        assert_eq!(labels, ["chaotic", "period-doubling", "period-1"]);
        assert_eq!((r[0].from, r[0].to, r[0].points), (5200.0, 5350.0, 2));
        assert_eq!((r[1].from, r[1].to, r[1].points), (5350.0, 5550.0, 2));
        assert_eq!((r[2].from, r[2].to, r[2].points), (5550.0, 5700.0, 2));
        for w in r.windows(2) {
            assert_eq!(w[0].to, w[1].from);
        }
    }

    #[test]
    fn single_point_and_errors() {
        let r = motion_ranges(&[(1.0, Motion::QuasiPeriodic)]).unwrap();
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].motion.as_str(), "quasi-periodic");
        assert!(motion_ranges(&[]).is_err());
        assert!(motion_ranges(&[(f64::NAN, Motion::Chaotic)]).is_err());
        let sp = SweepPoint {
            parameter: 2.0,
            section: vec![0.1],
            motion: Motion::Periodic(1),
            lyapunov: Some(-0.1),
            peak_to_peak: 0.3,
        };
        assert_eq!(sweep_ranges(&[sp]).unwrap()[0].motion, MotionBand::Period1);
    }
}
