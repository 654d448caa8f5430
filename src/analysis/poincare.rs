//! Poincaré sections (stroboscopic, once per forcing period) and phase portraits.
//!
//! For a system forced with period T, the section samples the state at t_k = t₀ + φ + kT.
//! A period-n motion gives n distinct points, a quasi-periodic one a closed curve, a chaotic
//! one a fractal set (Moon, *Chaotic Vibrations*, 1987, ch. 2).

use crate::dynamics::rk4::{OdeSystem, Rk4};

use super::{check_finite, check_positive, AnalysisError};

/// Stroboscopic samples of a uniformly sampled record `samples` (spacing `dt`, first sample at
/// t = 0) at t = `phase` + k·`period`, by linear interpolation between neighbours (exact when
/// `period`/`dt` is an integer and `phase` a multiple of `dt`; error O(dt²) otherwise).
pub fn section_uniform<const D: usize>(
    samples: &[[f64; D]],
    dt: f64,
    period: f64,
    phase: f64,
) -> Result<Vec<[f64; D]>, AnalysisError> {
    check_positive("dt", dt)?;
    check_positive("period", period)?;
    if !(phase.is_finite() && phase >= 0.0) {
        return Err(AnalysisError::InvalidParameter {
            name: "phase",
            value: phase,
            reason: "must be finite and ≥ 0",
        });
    }
    let mut out = Vec::new();
    if samples.is_empty() {
        return Ok(out);
    }
    let last = (samples.len() - 1) as f64;
    for k in 0usize.. {
        let s = (phase + k as f64 * period) / dt;
        // Snap to a sample when within rounding of it.
        let r = s.round();
        let s = if (s - r).abs() < 1e-9 { r } else { s };
        if s > last {
            break;
        }
        let i = s.floor() as usize;
        let a = s - i as f64;
        let p = if a == 0.0 || i + 1 >= samples.len() {
            samples[i]
        } else {
            std::array::from_fn(|d| samples[i][d] * (1.0 - a) + samples[i + 1][d] * a)
        };
        out.push(p);
    }
    Ok(out)
}

/// Integrates `sys` from (`t0`, `y`) with RK4 at h = `period` / `steps_per_period`, discards
/// `transient_periods`, then calls `on_section(k, t, &y)` at the end of each of the next
/// `periods` forcing periods. `y` holds the final state; returns the final time.
/// Stops with [`AnalysisError::Diverged`] if the state becomes non-finite.
#[allow(clippy::too_many_arguments)]
pub fn strobe<S: OdeSystem<N> + ?Sized, const N: usize>(
    sys: &S,
    stepper: &mut Rk4<N>,
    t0: f64,
    y: &mut [f64; N],
    period: f64,
    steps_per_period: usize,
    transient_periods: usize,
    periods: usize,
    mut on_section: impl FnMut(usize, f64, &[f64; N]),
) -> Result<f64, AnalysisError> {
    check_positive("period", period)?;
    if steps_per_period == 0 {
        return Err(AnalysisError::InvalidParameter {
            name: "steps_per_period",
            value: 0.0,
            reason: "must be ≥ 1",
        });
    }
    let h = period / steps_per_period as f64;
    let mut t = t0;
    for p in 0..transient_periods + periods {
        // Time from the period count, so the section phase does not drift by round-off.
        let tp = t0 + p as f64 * period;
        for s in 0..steps_per_period {
            t = tp + s as f64 * h;
            stepper.step(sys, t, y, h);
        }
        t = tp + period;
        if check_finite("state", y).is_err() {
            return Err(AnalysisError::Diverged { time: t });
        }
        if p >= transient_periods {
            on_section(p - transient_periods, t, y);
        }
    }
    Ok(t)
}

/// Pairs (x, v) of a phase portrait from two equally long records.
pub fn phase_portrait(position: &[f64], velocity: &[f64]) -> Result<Vec<[f64; 2]>, AnalysisError> {
    if position.len() != velocity.len() {
        return Err(AnalysisError::LengthMismatch {
            what: "phase portrait position vs velocity",
            expected: position.len(),
            got: velocity.len(),
        });
    }
    Ok(position
        .iter()
        .zip(velocity)
        .map(|(&x, &v)| [x, v])
        .collect())
}

/// Velocity of a uniformly sampled record by central differences (one-sided at the ends);
/// O(dt²) inside.
pub fn central_difference(x: &[f64], dt: f64) -> Result<Vec<f64>, AnalysisError> {
    check_positive("dt", dt)?;
    let n = x.len();
    if n < 2 {
        return Err(AnalysisError::TooShort {
            what: "central difference record",
            len: n,
            min: 2,
        });
    }
    Ok((0..n)
        .map(|i| match i {
            0 => (x[1] - x[0]) / dt,
            i if i == n - 1 => (x[n - 1] - x[n - 2]) / dt,
            i => (x[i + 1] - x[i - 1]) / (2.0 * dt),
        })
        .collect())
}

/// max − min of a record (0 for an empty one).
pub fn peak_to_peak(x: &[f64]) -> f64 {
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    if hi >= lo {
        hi - lo
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::reference::ForcedLinearOscillator;
    use std::f64::consts::PI;

    #[test]
    fn uniform_section_interpolates_and_snaps() {
        // x = t sampled at dt = 0.1: samples at t = 0.05 + 0.25k are exact under linear
        // interpolation.
        let s: Vec<[f64; 1]> = (0..=40).map(|i| [i as f64 * 0.1]).collect();
        let p = section_uniform(&s, 0.1, 0.25, 0.05).unwrap();
        assert_eq!(p.len(), 16);
        for (k, q) in p.iter().enumerate() {
            assert!((q[0] - (0.05 + 0.25 * k as f64)).abs() < 1e-12);
        }
        let p = section_uniform(&s, 0.1, 1.0, 0.0).unwrap();
        assert_eq!(p.len(), 5);
        assert!(section_uniform(&s, 0.0, 1.0, 0.0).is_err());
    }

    #[test]
    fn strobe_of_linear_oscillator_hits_steady_state() {
        // Steady state x = A cos(Ωτ − φ), tan φ = 2ζΩ/(1 − Ω²): at τ = kT, x = A cos φ.
        let sys = ForcedLinearOscillator {
            zeta: 0.1,
            force: 1.0,
            omega: 0.8,
        };
        let period = 2.0 * PI / sys.omega;
        let phi = (2.0 * sys.zeta * sys.omega).atan2(1.0 - sys.omega * sys.omega);
        let mut y = [0.0, 0.0];
        let mut pts = Vec::new();
        let t = strobe(
            &sys,
            &mut Rk4::new(),
            0.0,
            &mut y,
            period,
            200,
            100,
            5,
            |k, t, y| pts.push((k, t, y[0])),
        )
        .unwrap();
        assert!((t - 105.0 * period).abs() < 1e-9);
        assert_eq!(pts.len(), 5);
        for (k, tk, x) in pts {
            assert!((tk - (100 + k + 1) as f64 * period).abs() < 1e-9);
            assert!((x - sys.amplitude() * phi.cos()).abs() < 1e-6, "{x}");
        }
    }

    #[test]
    fn helpers() {
        assert_eq!(peak_to_peak(&[1.0, -2.0, 0.5]), 3.0);
        assert_eq!(peak_to_peak(&[]), 0.0);
        let v = central_difference(&[0.0, 1.0, 4.0, 9.0], 1.0).unwrap();
        assert_eq!(v, vec![1.0, 2.0, 4.0, 5.0]);
        assert_eq!(phase_portrait(&[1.0], &[2.0]).unwrap(), vec![[1.0, 2.0]]);
        assert!(phase_portrait(&[1.0], &[]).is_err());
    }
}
