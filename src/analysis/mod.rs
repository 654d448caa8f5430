//! Signal and nonlinear-dynamics analysis (pure: no files, threads or clocks).
//!
//! - [`spectrum`]: windowed one-sided amplitude spectrum in physical units and its peaks.
//! - [`lines`]: line and sideband detection in a spectrum (mesh frequency, harmonics, shaft
//!   frequencies, f_m/q families).
//! - [`condition`]: a condition-monitoring report of one accelerometer signal.
//! - [`synchronous`]: regular, residual and difference signals of a time-synchronous average;
//!   NA4, M6A, M8A, energy ratio, the once-per-revolution event (which tooth).
//! - [`envelope`]: envelope analysis (band of highest spectral kurtosis or a user band,
//!   Hilbert envelope, envelope spectrum, amplitudes at bearing lines).
//! - [`stft`]: short-time Fourier transform (time–frequency amplitude map).
//! - [`poincare`]: stroboscopic Poincaré sections (from a uniform record or while integrating),
//!   phase portraits, peak-to-peak.
//! - [`classify`]: period-n / quasi-periodic / chaotic classification of Poincaré points.
//! - [`lyapunov`]: top Lyapunov exponent by Benettin's two-trajectory renormalisation.
//! - [`bifurcation`]: sweep results and their reduction into contiguous motion ranges.
//! - [`reference`](mod@reference): reference models shared by tests and benches (backlash spur pair,
//!   forced linear oscillator, Lorenz system).
//!
//! Everything here is generic over [`crate::dynamics::rk4::OdeSystem`] and takes plain slices,
//! so the 24-DOF model (an `OdeSystem<48>`) and the single-DOF references use the same code.

pub mod bifurcation;
pub mod classify;
pub mod condition;
pub mod envelope;
pub mod indicators;
pub mod lines;
pub mod lyapunov;
pub mod poincare;
pub mod reference;
pub mod spectrum;
pub mod stft;
pub mod synchronous;

use thiserror::Error;

/// FFT plans and window coefficients by length, planned once per thread: a live indicator
/// window or a sweep point analyses the same lengths again and again, and planning (or the
/// window's N cosines) costs as much as a transform. The plans and coefficients are the ones a
/// fresh planner makes, so the results are bit for bit those of planning anew.
pub(crate) mod plans {
    use std::cell::RefCell;
    use std::collections::HashMap;
    use std::sync::Arc;

    use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};

    use super::spectrum::Window;

    /// Window coefficients by (length, kind).
    type WindowCache = HashMap<(usize, Window), Arc<Vec<f64>>>;

    thread_local! {
        static PLANNER: RefCell<RealFftPlanner<f64>> = RefCell::new(RealFftPlanner::new());
        static WINDOWS: RefCell<WindowCache> = RefCell::new(HashMap::new());
    }

    /// The forward real FFT of length `n`.
    pub(crate) fn forward(n: usize) -> Arc<dyn RealToComplex<f64>> {
        PLANNER.with(|p| p.borrow_mut().plan_fft_forward(n))
    }

    /// The inverse real FFT of length `n`.
    pub(crate) fn inverse(n: usize) -> Arc<dyn ComplexToReal<f64>> {
        PLANNER.with(|p| p.borrow_mut().plan_fft_inverse(n))
    }

    /// The `n` coefficients of `window` (kept for at most 16 lengths per thread).
    pub(crate) fn window(window: Window, n: usize) -> Arc<Vec<f64>> {
        WINDOWS.with(|w| {
            let mut w = w.borrow_mut();
            if w.len() >= 16 && !w.contains_key(&(n, window)) {
                w.clear();
            }
            w.entry((n, window))
                .or_insert_with(|| Arc::new(window.coefficients(n)))
                .clone()
        })
    }
}

/// What is wrong with an analysis request. Each variant names the offending input.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum AnalysisError {
    /// A signal, point set or sweep shorter than the method needs.
    #[error("{what}: length {len} is too short (need at least {min})")]
    TooShort {
        what: &'static str,
        len: usize,
        min: usize,
    },
    /// Two inputs that must have the same length do not.
    #[error("{what}: lengths differ ({expected} vs {got})")]
    LengthMismatch {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// A NaN or infinite value in an input.
    #[error("{what}: non-finite value at index {index}")]
    NonFinite { what: &'static str, index: usize },
    /// A parameter outside its valid range.
    #[error("parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// The integrated state became non-finite (the model blew up or the step is too large).
    #[error("state became non-finite at t = {time}")]
    Diverged { time: f64 },
    /// Two trajectories of the Lyapunov estimator coincided exactly (zero separation), so the
    /// direction of the perturbation is lost (e.g. all distance weights are zero).
    #[error("trajectories coincide at t = {time}: zero separation, cannot renormalise")]
    ZeroSeparation { time: f64 },
}

/// Returns the first non-finite index of `x`, as an error naming `what`.
pub(crate) fn check_finite(what: &'static str, x: &[f64]) -> Result<(), AnalysisError> {
    match x.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(AnalysisError::NonFinite { what, index }),
        None => Ok(()),
    }
}

/// Checks `value > 0` and finite.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<(), AnalysisError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(AnalysisError::InvalidParameter {
            name,
            value,
            reason: "must be finite and > 0",
        })
    }
}
