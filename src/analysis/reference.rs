//! Reference models shared by tests and benches (diffsol `test_models/` style).
//!
//! # Backlash spur gear pair (single DOF, dimensionless)
//! Kahraman & Singh, "Non-linear dynamics of a spur gear pair", J. Sound Vib. 142(1), 1990,
//! 49–75, reduce a spur pair with backlash 2b to the dynamic transmission error x (scaled by
//! b, time τ = ω_n t):
//!
//! x'' + 2ζ x' + (1 + ε cos Ωτ) f(x) = F_m + F_a Ω² cos Ωτ,
//!
//! f(x) = x − 1 (x > 1), 0 (|x| ≤ 1), x + 1 (x < −1)  (backlash dead zone, half-width 1),
//!
//! F_m: mean load, F_a Ω² cos Ωτ: the static transmission error e(τ) = ē cos Ωτ acting through
//! the inertia, Ω: mesh frequency over natural frequency. ε adds the stiffness fluctuation of
//! Kahraman & Singh 1991 (J. Sound Vib. 146(1)) / Theodossiades & Natsiavas 2000 (Chaos
//! Solitons Fractals 11); the tests use ε = 0, the 1990 time-invariant case, with their
//! ζ = 0.05 and F_m = 0.1 and F_a = 0.2 (F_a/F_m = 2, large alternating excitation, where
//! they report subharmonic and chaotic responses with impacts in the dead zone).
//! State y = [x, x'].
//!
//! # Forced linear oscillator
//! x'' + 2ζ x' + x = F cos Ωτ: one stable periodic orbit (period-1), both exponents −ζ.
//!
//! # Lorenz system
//! ẋ = σ(y − x), ẏ = x(ρ − z) − y, ż = xy − βz. For σ = 10, ρ = 28, β = 8/3 the largest
//! Lyapunov exponent is λ₁ ≈ 0.9056 (Sprott, *Chaos and Time-Series Analysis*, 2003, table
//! A.1; Wolf et al. 1985 Physica D 16 give 0.90).

use crate::dynamics::rk4::OdeSystem;

/// Backlash dead zone of half-width `b`: x − b, 0, x + b.
#[inline]
pub fn dead_zone(x: f64, b: f64) -> f64 {
    if x > b {
        x - b
    } else if x < -b {
        x + b
    } else {
        0.0
    }
}

/// Kahraman–Singh backlash spur pair (see the module docs). Dimensionless.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BacklashSpurPair {
    /// Damping ratio ζ.
    pub zeta: f64,
    /// Stiffness fluctuation ε (0 for the 1990 model).
    pub epsilon: f64,
    /// Mean load F_m.
    pub f_mean: f64,
    /// Transmission-error amplitude F_a (force F_a Ω²).
    pub f_alt: f64,
    /// Excitation frequency Ω (over the natural frequency).
    pub omega: f64,
}

impl BacklashSpurPair {
    /// ζ = 0.05, ε = 0, F_m = 0.1, F_a = 0.2 at frequency `omega`.
    pub fn kahraman_singh(omega: f64) -> Self {
        Self {
            zeta: 0.05,
            epsilon: 0.0,
            f_mean: 0.1,
            f_alt: 0.2,
            omega,
        }
    }

    /// Forcing period 2π/Ω.
    pub fn period(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.omega
    }
}

impl OdeSystem<2> for BacklashSpurPair {
    fn rhs(&self, t: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
        let c = (self.omega * t).cos();
        dy[0] = y[1];
        dy[1] = self.f_mean + self.f_alt * self.omega * self.omega * c
            - 2.0 * self.zeta * y[1]
            - (1.0 + self.epsilon * c) * dead_zone(y[0], 1.0);
    }
}

/// x'' + 2ζx' + x = F cos Ωτ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForcedLinearOscillator {
    /// Damping ratio ζ.
    pub zeta: f64,
    /// Force amplitude F.
    pub force: f64,
    /// Forcing frequency Ω.
    pub omega: f64,
}

impl ForcedLinearOscillator {
    /// Steady-state amplitude F / √((1 − Ω²)² + (2ζΩ)²).
    pub fn amplitude(&self) -> f64 {
        let w2 = self.omega * self.omega;
        self.force / ((1.0 - w2).powi(2) + (2.0 * self.zeta * self.omega).powi(2)).sqrt()
    }
}

impl OdeSystem<2> for ForcedLinearOscillator {
    fn rhs(&self, t: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
        dy[0] = y[1];
        dy[1] = self.force * (self.omega * t).cos() - 2.0 * self.zeta * y[1] - y[0];
    }
}

/// The Lorenz system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lorenz {
    /// σ.
    pub sigma: f64,
    /// ρ.
    pub rho: f64,
    /// β.
    pub beta: f64,
}

impl Default for Lorenz {
    /// σ = 10, ρ = 28, β = 8/3.
    fn default() -> Self {
        Self {
            sigma: 10.0,
            rho: 28.0,
            beta: 8.0 / 3.0,
        }
    }
}

impl OdeSystem<3> for Lorenz {
    fn rhs(&self, _t: f64, y: &[f64; 3], dy: &mut [f64; 3]) {
        dy[0] = self.sigma * (y[1] - y[0]);
        dy[1] = y[0] * (self.rho - y[2]) - y[1];
        dy[2] = y[0] * y[1] - self.beta * y[2];
    }
}
