//! Top (maximal) Lyapunov exponent by Benettin's two-trajectory renormalisation.
//!
//! # Method
//! Benettin, Galgani, Giorgilli & Strelcyn, Meccanica 15 (1980), 9–20; Wolf, Swift, Swinney &
//! Vastano, Physica D 16 (1985), 285–317. A reference trajectory y and a neighbour
//! y + δ, ‖δ‖ = d₀, are integrated side by side with the same fixed-step RK4. Every
//! `steps_per_renorm` steps (e.g. once per forcing period) the separation d = ‖δ‖ is measured,
//! ln(d/d₀) accumulated and δ rescaled back to length d₀ along its current direction. After M
//! renormalisations over time τ each,
//!
//! λ₁ ≈ (1 / (M τ)) Σ ln(d_j / d₀)   (units: 1 / the system's time unit, 1/s for the SI model).
//!
//! Only the nonlinear equations are integrated (no variational equations), so the method is
//! valid for non-smooth systems such as the backlash dead zone, where the Jacobian jumps
//! (Müller, Chaos Solitons Fractals 5 (1995) 1671, compares both for impacting systems; the
//! two-trajectory form needs d₀ small against the attractor yet well above round-off: 1e-8 ·
//! attractor size is the usual choice). The distance is a weighted Euclidean norm
//! ‖δ‖² = Σ wᵢ δᵢ² so a subset of the state (e.g. the mesh DOFs of the 24-DOF model) or a
//! scaling between displacements and velocities can be chosen.
//!
//! # Transient control
//! `transient_steps` steps of the reference alone bring it onto the attractor; then
//! `settle_renorms` renormalisations align δ with the most expanding direction and are not
//! counted. The running estimate after each counted renormalisation is returned, and its
//! spread over the last quarter measures convergence.

use crate::dynamics::rk4::{OdeSystem, Rk4};

use super::{check_finite, check_positive, AnalysisError};

/// Settings of [`top_lyapunov`].
#[derive(Debug, Clone, PartialEq)]
pub struct LyapunovSettings<const N: usize> {
    /// RK4 step h (system time unit, s for the SI model).
    pub step: f64,
    /// Steps between renormalisations (renormalisation interval τ = steps · h).
    pub steps_per_renorm: usize,
    /// Steps of the reference trajectory alone before the pair starts.
    pub transient_steps: usize,
    /// Renormalisations of the pair that are not counted (direction alignment).
    pub settle_renorms: usize,
    /// Counted renormalisations M.
    pub renorms: usize,
    /// Initial / renormalised separation d₀ in the weighted norm (state units). Take about
    /// 1e-8 of the attractor size in that norm: 1e-8 suits the dimensionless references; for
    /// the SI gear model with µm-scale mesh displacements it is ~1e-13 m.
    pub d0: f64,
    /// Weights wᵢ ≥ 0 of the distance (0 leaves a component out; at least one > 0). With
    /// displacements and velocities in one state, weigh velocities by 1/ω² (ω: the forcing
    /// angular frequency) so both count alike.
    pub weights: [f64; N],
}

impl<const N: usize> LyapunovSettings<N> {
    /// Renormalise once per forcing `period` with `steps_per_period` RK4 steps; discard
    /// `transient_periods` (reference alone) and 10 % of `periods` (settling, at least 5);
    /// d₀ = 1e-8, all weights 1 (adjust both for a dimensional model, see the fields).
    pub fn per_period(
        period: f64,
        steps_per_period: usize,
        transient_periods: usize,
        periods: usize,
    ) -> Self {
        Self {
            step: period / steps_per_period.max(1) as f64,
            steps_per_renorm: steps_per_period,
            transient_steps: transient_periods * steps_per_period,
            settle_renorms: (periods / 10).max(5),
            renorms: periods,
            d0: 1e-8,
            weights: [1.0; N],
        }
    }
}

/// Result of [`top_lyapunov`].
#[derive(Debug, Clone, PartialEq)]
pub struct LyapunovEstimate {
    /// λ₁ (1 / time unit).
    pub exponent: f64,
    /// Running estimate after each counted renormalisation.
    pub history: Vec<f64>,
    /// max − min of `history` over its last quarter (1 / time unit).
    pub spread: f64,
    /// Averaging time M τ.
    pub averaging_time: f64,
    /// Time at the end of the run.
    pub final_time: f64,
}

impl LyapunovEstimate {
    /// Whether the running estimate has settled to within `tol` over its last quarter.
    pub fn converged(&self, tol: f64) -> bool {
        self.spread <= tol
    }

    /// λ₁ times a period: the mean log growth per forcing period.
    pub fn per_period(&self, period: f64) -> f64 {
        self.exponent * period
    }
}

fn weighted_norm<const N: usize>(a: &[f64; N], b: &[f64; N], w: &[f64; N]) -> f64 {
    (0..N)
        .map(|i| w[i] * (a[i] - b[i]) * (a[i] - b[i]))
        .sum::<f64>()
        .sqrt()
}

/// Top Lyapunov exponent of `sys` started at (`t0`, `y0`). Returns the estimate and the final
/// reference state (to continue a sweep from it).
pub fn top_lyapunov<S: OdeSystem<N> + ?Sized, const N: usize>(
    sys: &S,
    t0: f64,
    y0: [f64; N],
    s: &LyapunovSettings<N>,
) -> Result<(LyapunovEstimate, [f64; N]), AnalysisError> {
    check_positive("step", s.step)?;
    check_positive("d0", s.d0)?;
    check_finite("initial state", &y0)?;
    if s.steps_per_renorm == 0 {
        return Err(AnalysisError::InvalidParameter {
            name: "steps_per_renorm",
            value: 0.0,
            reason: "must be ≥ 1",
        });
    }
    if s.renorms == 0 {
        return Err(AnalysisError::InvalidParameter {
            name: "renorms",
            value: 0.0,
            reason: "must be ≥ 1",
        });
    }
    if let Some(i) = s.weights.iter().position(|w| !(w.is_finite() && *w >= 0.0)) {
        return Err(AnalysisError::InvalidParameter {
            name: "weights",
            value: s.weights[i],
            reason: "each weight must be finite and ≥ 0",
        });
    }
    let wsum: f64 = s.weights.iter().sum();
    if wsum <= 0.0 {
        return Err(AnalysisError::InvalidParameter {
            name: "weights",
            value: wsum,
            reason: "at least one weight must be > 0",
        });
    }
    let h = s.step;
    let mut rk = Rk4::<N>::new();
    let mut y = y0;
    let mut t = t0;
    let mut n_steps: u64 = 0;
    let time = |n: u64| t0 + n as f64 * h;
    for _ in 0..s.transient_steps {
        rk.step(sys, t, &mut y, h);
        n_steps += 1;
        t = time(n_steps);
    }
    if check_finite("state", &y).is_err() {
        return Err(AnalysisError::Diverged { time: t });
    }
    // Initial separation: equal along every weighted component, length d₀.
    let c = s.d0 / wsum.sqrt();
    let mut z: [f64; N] = std::array::from_fn(|i| y[i] + if s.weights[i] > 0.0 { c } else { 0.0 });
    let tau = s.steps_per_renorm as f64 * h;
    let mut sum = 0.0;
    let mut history = Vec::with_capacity(s.renorms);
    for j in 0..s.settle_renorms + s.renorms {
        for _ in 0..s.steps_per_renorm {
            rk.step(sys, t, &mut y, h);
            rk.step(sys, t, &mut z, h);
            n_steps += 1;
            t = time(n_steps);
        }
        if check_finite("state", &y).is_err() || check_finite("state", &z).is_err() {
            return Err(AnalysisError::Diverged { time: t });
        }
        let d = weighted_norm(&y, &z, &s.weights);
        if d == 0.0 {
            return Err(AnalysisError::ZeroSeparation { time: t });
        }
        let r = s.d0 / d;
        for i in 0..N {
            z[i] = y[i] + (z[i] - y[i]) * r;
        }
        if j >= s.settle_renorms {
            sum += (d / s.d0).ln();
            let m = (j - s.settle_renorms + 1) as f64;
            history.push(sum / (m * tau));
        }
    }
    let tail = &history[history.len() - history.len().div_ceil(4)..];
    let spread = tail.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b))
        - tail.iter().fold(f64::INFINITY, |a, &b| a.min(b));
    let exponent = history.last().copied().unwrap_or(0.0);
    Ok((
        LyapunovEstimate {
            exponent,
            history,
            spread,
            averaging_time: s.renorms as f64 * tau,
            final_time: t,
        },
        y,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::reference::{ForcedLinearOscillator, Lorenz};

    #[test]
    fn lorenz_top_exponent() {
        // Reference: λ₁ = 0.9056 for σ = 10, ρ = 28, β = 8/3 (Sprott 2003). h = 0.01,
        // renormalise every 0.5, average over 1000 time units: tolerance ±0.05.
        let s = LyapunovSettings {
            step: 0.01,
            steps_per_renorm: 50,
            transient_steps: 2000,
            settle_renorms: 20,
            renorms: 2000,
            d0: 1e-8,
            weights: [1.0; 3],
        };
        let (e, _) = top_lyapunov(&Lorenz::default(), 0.0, [1.0, 1.0, 1.0], &s).unwrap();
        eprintln!("Lorenz λ1 = {:.4}, spread {:.4}", e.exponent, e.spread);
        assert!((e.exponent - 0.9056).abs() < 0.05, "λ1 = {}", e.exponent);
        assert!(e.converged(0.05), "spread {}", e.spread);
        assert!((e.averaging_time - 1000.0).abs() < 1e-9);
    }

    #[test]
    fn lorenz_with_distance_on_x_only() {
        // λ₁ does not depend on the norm: weighting only x gives the same exponent.
        let s = LyapunovSettings {
            step: 0.01,
            steps_per_renorm: 50,
            transient_steps: 2000,
            settle_renorms: 20,
            renorms: 2000,
            d0: 1e-8,
            weights: [1.0, 0.0, 0.0],
        };
        let (e, _) = top_lyapunov(&Lorenz::default(), 0.0, [1.0, 1.0, 1.0], &s).unwrap();
        eprintln!("Lorenz (x only) λ1 = {:.4}", e.exponent);
        assert!((e.exponent - 0.9056).abs() < 0.05, "λ1 = {}", e.exponent);
    }

    #[test]
    fn backlash_chaos_exponent_does_not_depend_on_renormalisation_interval() {
        // Non-smooth system: renormalising every period or every quarter period must agree.
        let sys = crate::analysis::reference::BacklashSpurPair::kahraman_singh(1.5);
        let t = sys.period();
        let mut lam = Vec::new();
        for per_period in [1usize, 4] {
            let mut s = LyapunovSettings::per_period(t, 400, 200, 400);
            s.steps_per_renorm = 400 / per_period;
            s.settle_renorms *= per_period;
            s.renorms *= per_period;
            lam.push(top_lyapunov(&sys, 0.0, [0.1, 0.0], &s).unwrap().0.exponent);
        }
        eprintln!("backlash Ω = 1.5: λ1 = {lam:?}");
        assert!(
            lam[0] > 0.05 && (lam[0] - lam[1]).abs() < 0.1 * lam[0],
            "{lam:?}"
        );
    }

    #[test]
    fn linear_oscillator_exponent_is_minus_zeta() {
        // x'' + 2ζx' + x = F cos Ωτ: both Floquet exponents are −ζ (underdamped), so λ₁ = −ζ.
        let sys = ForcedLinearOscillator {
            zeta: 0.05,
            force: 1.0,
            omega: 0.7,
        };
        let period = 2.0 * std::f64::consts::PI / sys.omega;
        let s = LyapunovSettings::per_period(period, 200, 50, 200);
        let (e, _) = top_lyapunov(&sys, 0.0, [0.0, 0.0], &s).unwrap();
        assert!((e.exponent + 0.05).abs() < 1e-3, "λ1 = {}", e.exponent);
    }

    #[test]
    fn rejects_bad_settings() {
        let mut s = LyapunovSettings::per_period(1.0, 10, 0, 10);
        s.weights = [0.0; 3];
        assert!(matches!(
            top_lyapunov(&Lorenz::default(), 0.0, [1.0; 3], &s),
            Err(AnalysisError::InvalidParameter {
                name: "weights",
                ..
            })
        ));
        s.weights = [1.0; 3];
        s.step = 0.0;
        assert!(top_lyapunov(&Lorenz::default(), 0.0, [1.0; 3], &s).is_err());
        let s = LyapunovSettings::per_period(1.0, 10, 0, 10);
        assert!(top_lyapunov(&Lorenz::default(), 0.0, [f64::NAN, 1.0, 1.0], &s).is_err());
    }
}
