//! Fixed-step classical fourth-order Runge–Kutta.
//!
//! The model is immutable and exposes [`OdeSystem::rhs`]; the stepper owns its scratch
//! (no allocation per step) and stores no trajectory: the caller drives the loop and keeps
//! what it needs (diffsol's problem / method / state split).

/// A first-order system ẏ = f(t, y) of fixed dimension `N`.
pub trait OdeSystem<const N: usize> {
    /// Writes f(t, y) into `dy`.
    fn rhs(&self, t: f64, y: &[f64; N], dy: &mut [f64; N]);
}

/// RK4 stepper with its scratch stages.
#[derive(Debug, Clone)]
pub struct Rk4<const N: usize> {
    k1: [f64; N],
    k2: [f64; N],
    k3: [f64; N],
    k4: [f64; N],
    tmp: [f64; N],
}

impl<const N: usize> Default for Rk4<N> {
    fn default() -> Self {
        Self {
            k1: [0.0; N],
            k2: [0.0; N],
            k3: [0.0; N],
            k4: [0.0; N],
            tmp: [0.0; N],
        }
    }
}

impl<const N: usize> Rk4<N> {
    /// A stepper with zeroed scratch.
    pub fn new() -> Self {
        Self::default()
    }

    /// Advances `y` from `t` to `t + h` in place.
    // Indexed loops over several arrays at once are the form the vectoriser handles best.
    #[allow(clippy::needless_range_loop)]
    #[inline]
    #[allow(clippy::needless_range_loop)] // four arrays indexed together read clearest by index
    pub fn step<S: OdeSystem<N> + ?Sized>(&mut self, sys: &S, t: f64, y: &mut [f64; N], h: f64) {
        let h2 = 0.5 * h;
        sys.rhs(t, y, &mut self.k1);
        for i in 0..N {
            self.tmp[i] = y[i] + h2 * self.k1[i];
        }
        sys.rhs(t + h2, &self.tmp, &mut self.k2);
        for i in 0..N {
            self.tmp[i] = y[i] + h2 * self.k2[i];
        }
        sys.rhs(t + h2, &self.tmp, &mut self.k3);
        for i in 0..N {
            self.tmp[i] = y[i] + h * self.k3[i];
        }
        sys.rhs(t + h, &self.tmp, &mut self.k4);
        let h6 = h / 6.0;
        for i in 0..N {
            y[i] += h6 * (self.k1[i] + 2.0 * (self.k2[i] + self.k3[i]) + self.k4[i]);
        }
    }

    /// The derivative at the start of the last step, f(t, y_n) (e.g. accelerations for sensors).
    pub fn last_derivative(&self) -> &[f64; N] {
        &self.k1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Damped harmonic oscillator ẍ + 2ζω ẋ + ω² x = 0, closed form for ζ < 1.
    struct Damped {
        w: f64,
        zeta: f64,
    }

    impl OdeSystem<2> for Damped {
        fn rhs(&self, _t: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
            dy[0] = y[1];
            dy[1] = -2.0 * self.zeta * self.w * y[1] - self.w * self.w * y[0];
        }
    }

    fn exact(s: &Damped, t: f64) -> f64 {
        let wd = s.w * (1.0 - s.zeta * s.zeta).sqrt();
        (-s.zeta * s.w * t).exp() * ((wd * t).cos() + s.zeta * s.w / wd * (wd * t).sin())
    }

    #[test]
    fn converges_at_order_four() {
        // Reference: closed-form damped oscillator, x(0) = 1, v(0) = 0, integrated to t = 2.
        let s = Damped {
            w: 2.0 * std::f64::consts::PI,
            zeta: 0.05,
        };
        let err = |n: usize| {
            let h = 2.0 / n as f64;
            let mut y = [1.0, 0.0];
            let mut rk = Rk4::new();
            for k in 0..n {
                rk.step(&s, k as f64 * h, &mut y, h);
            }
            (y[0] - exact(&s, 2.0)).abs()
        };
        let (e1, e2) = (err(800), err(1600));
        let order = (e1 / e2).log2();
        assert!(
            (order - 4.0).abs() < 0.1,
            "observed order {order} ({e1:e}, {e2:e})"
        );
    }
}
