//! Motion classification, Lyapunov exponent and sidebands on the reference models of
//! `gearbox_sim::analysis::reference`.
//!
//! Backlash spur pair (Kahraman & Singh 1990, J. Sound Vib. 142(1)): ζ = 0.05, F_m = 0.1,
//! F_a = 0.2, ε = 0, x(0) = 0.1, x'(0) = 0, RK4 with 400 steps per forcing period. A sweep over
//! Ω (our own, 0.3…2.0 by 0.05) gives: period-1 up to Ω = 0.75, period-2 at 0.80–0.85,
//! period-4 at 0.90, period-8 at 0.95 (a period-doubling cascade), chaos at 1.05–1.10 and
//! 1.30–1.70 (λ₁·T ≈ 0.2–0.46), period-2 at 1.75–1.85, period-1 from 1.90. Kahraman & Singh
//! report the same kinds of response for this model — period-1, subharmonic (period-2 after
//! a period doubling) and chaotic motions with tooth separation near and above the primary
//! resonance when the alternating excitation is large against the mean load — the values of
//! Ω here are this sweep's, not read off their figures.

use gearbox_sim::analysis::bifurcation::{motion_ranges, MotionBand};
use gearbox_sim::analysis::classify::{classify, ClassifierSettings, Motion};
use gearbox_sim::analysis::lyapunov::{top_lyapunov, LyapunovSettings};
use gearbox_sim::analysis::poincare::{peak_to_peak, strobe};
use gearbox_sim::analysis::reference::{BacklashSpurPair, ForcedLinearOscillator};
use gearbox_sim::analysis::spectrum::{SidebandInterval, SidebandSearch, SpectrumAnalyzer, Window};
use gearbox_sim::dynamics::rk4::{OdeSystem, Rk4};

const SPP: usize = 400;
const TRANSIENT: usize = 400;
const PERIODS: usize = 300;

struct Outcome {
    motion: Motion,
    lambda: f64,
    lambda_t: f64,
    points: Vec<[f64; 2]>,
    p2p: f64,
}

/// λ₁ from (0.1, 0) after the transient, then the section from where it ended.
fn run<S: OdeSystem<2>>(sys: &S, period: f64, with_lambda: bool) -> Outcome {
    let settings = LyapunovSettings::per_period(period, SPP, TRANSIENT, PERIODS);
    let (est, y_end) = top_lyapunov(sys, 0.0, [0.1, 0.0], &settings).unwrap();
    let mut y = y_end;
    let mut points = Vec::new();
    let mut x = Vec::new();
    strobe(
        sys,
        &mut Rk4::new(),
        est.final_time,
        &mut y,
        period,
        SPP,
        0,
        PERIODS,
        |_, _, y| {
            points.push(*y);
            x.push(y[0]);
        },
    )
    .unwrap();
    let lambda_t = est.per_period(period);
    let c = classify(
        &points,
        with_lambda.then_some(lambda_t),
        &ClassifierSettings::default(),
    )
    .unwrap();
    Outcome {
        motion: c.motion,
        lambda: est.exponent,
        lambda_t,
        points,
        p2p: peak_to_peak(&x),
    }
}

fn backlash(omega: f64) -> Outcome {
    let sys = BacklashSpurPair::kahraman_singh(omega);
    run(&sys, sys.period(), true)
}

#[test]
fn linear_forced_oscillator_is_period_one_with_negative_exponent() {
    let sys = ForcedLinearOscillator {
        zeta: 0.05,
        force: 0.5,
        omega: 0.9,
    };
    let o = run(&sys, 2.0 * std::f64::consts::PI / sys.omega, true);
    assert_eq!(o.motion.as_str(), "period-1");
    // Closed form: λ₁ = −ζ.
    assert!((o.lambda + 0.05).abs() < 2e-3, "λ1 = {}", o.lambda);
    assert!(o.points.len() == PERIODS);
}

/// x'' + 2ζx' + x = F₁ cos Ωτ + F₂ cos(√2 Ωτ): the section at period 2π/Ω is an ellipse
/// (the √2 Ω response sampled at incommensurate times), λ₁ = −ζ.
struct TwoToneOscillator;

impl OdeSystem<2> for TwoToneOscillator {
    fn rhs(&self, t: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
        dy[0] = y[1];
        dy[1] = 0.5 * (0.7 * t).cos() + 0.3 * (0.7 * std::f64::consts::SQRT_2 * t).cos()
            - 0.1 * y[1]
            - y[0];
    }
}

#[test]
fn incommensurate_forcing_is_quasi_periodic() {
    let o = run(&TwoToneOscillator, 2.0 * std::f64::consts::PI / 0.7, true);
    assert!((o.lambda + 0.05).abs() < 2e-3, "λ1 = {}", o.lambda);
    assert_eq!(o.motion.as_str(), "quasi-periodic");
    let c = classify(&o.points, None, &ClassifierSettings::default()).unwrap();
    assert_eq!(c.motion, Motion::QuasiPeriodic, "{:?}", c.curve_ratio);
}

#[test]
fn backlash_pair_period_one() {
    let o = backlash(0.6);
    eprintln!(
        "Ω=0.6: {} λ={:.4} λT={:.3} section spread={:.3}",
        o.motion, o.lambda, o.lambda_t, o.p2p
    );
    assert_eq!(o.motion, Motion::Periodic(1));
    assert!(o.lambda < 0.0);
}

#[test]
fn backlash_pair_period_doubling_cascade() {
    for (omega, n) in [(0.75, 1), (0.85, 2), (0.9, 4)] {
        let o = backlash(omega);
        eprintln!(
            "Ω={omega}: {} λ={:.4} λT={:.3} section spread={:.3}",
            o.motion, o.lambda, o.lambda_t, o.p2p
        );
        assert_eq!(o.motion, Motion::Periodic(n), "Ω = {omega}");
        assert!(o.lambda < 0.0, "Ω = {omega}: λ = {}", o.lambda);
    }
}

/// Periodic windows inside the chaotic band: period-3 at F_a = 0.3, Ω = 1.26 (our sweep: window
/// 1.25–1.27 between chaos at 1.22 and 1.28) and period-7 at F_a = 0.2, Ω = 1.13 (window
/// 1.12–1.15).
#[test]
fn backlash_pair_periodic_windows() {
    for (f_alt, omega, n) in [(0.3, 1.26, 3), (0.2, 1.13, 7)] {
        let sys = BacklashSpurPair {
            f_alt,
            ..BacklashSpurPair::kahraman_singh(omega)
        };
        let o = run(&sys, sys.period(), true);
        eprintln!(
            "F_a={f_alt} Ω={omega}: {} λ={:.4} λT={:.3} section spread={:.3}",
            o.motion, o.lambda, o.lambda_t, o.p2p
        );
        assert_eq!(o.motion, Motion::Periodic(n), "Ω = {omega}");
        assert!(o.lambda < 0.0);
    }
}

#[test]
fn backlash_pair_chaos() {
    for omega in [1.1, 1.5] {
        let o = backlash(omega);
        eprintln!(
            "Ω={omega}: {} λ={:.4} λT={:.3} section spread={:.3}",
            o.motion, o.lambda, o.lambda_t, o.p2p
        );
        assert_eq!(o.motion, Motion::Chaotic, "Ω = {omega}");
        assert!(o.lambda_t > 0.1, "Ω = {omega}: λT = {}", o.lambda_t);
        // The section alone (no λ) also reads chaotic: a cloud, not a closed curve.
        let c = classify(&o.points, None, &ClassifierSettings::default()).unwrap();
        assert_eq!(
            c.motion,
            Motion::Chaotic,
            "Ω = {omega}: {:?}",
            c.curve_ratio
        );
    }
}

#[test]
fn sweep_reduces_to_ranges() {
    let omegas = [0.7, 0.75, 0.8, 0.85, 0.9, 1.3, 1.4, 1.5];
    let pts: Vec<(f64, Motion)> = omegas.iter().map(|&w| (w, backlash(w).motion)).collect();
    let r = motion_ranges(&pts).unwrap();
    let bands: Vec<MotionBand> = r.iter().map(|x| x.motion).collect();
    assert_eq!(
        bands,
        [
            MotionBand::Period1,
            MotionBand::PeriodDoubling,
            MotionBand::Chaotic
        ],
        "{pts:?}"
    );
    assert_eq!((r[0].from, r[2].to), (0.7, 1.5));
    assert!((r[0].to - 0.775).abs() < 1e-12 && (r[1].to - 1.1).abs() < 1e-12);
}

/// Spectrum of x(τ) over 128 forcing periods at 256 samples per period: the forcing line sits
/// on bin 128, f_m/2 on bin 64.
fn dominant_sideband(sys: BacklashSpurPair) -> SidebandInterval {
    let period = sys.period();
    let spp = 256;
    let h = period / spp as f64;
    let mut y = [0.1, 0.0];
    let mut rk = Rk4::new();
    let mut t = 0.0;
    let mut n = 0u64;
    for _ in 0..TRANSIENT * spp {
        rk.step(&sys, t, &mut y, h);
        n += 1;
        t = n as f64 * h;
    }
    let len = 128 * spp;
    let mut x = Vec::with_capacity(len);
    for _ in 0..len {
        x.push(y[0]);
        rk.step(&sys, t, &mut y, h);
        n += 1;
        t = n as f64 * h;
    }
    let fs = 1.0 / h;
    let s = SpectrumAnalyzer::new(len, fs, Window::Hann)
        .unwrap()
        .amplitude(&x)
        .unwrap();
    let fm = 1.0 / period;
    assert!((s.frequency(128) - fm).abs() < 1e-9 * fm);
    s.sidebands(&SidebandSearch::new(fm, &[])).unwrap().dominant
}

#[test]
fn sideband_interval_follows_the_period() {
    let ks = BacklashSpurPair::kahraman_singh;
    assert_eq!(dominant_sideband(ks(0.6)), SidebandInterval::None);
    assert_eq!(
        dominant_sideband(ks(0.85)),
        SidebandInterval::Subharmonic { q: 2 }
    );
    assert_eq!(
        dominant_sideband(ks(0.9)),
        SidebandInterval::Subharmonic { q: 4 }
    );
    let p3 = BacklashSpurPair {
        f_alt: 0.3,
        ..ks(1.26)
    };
    assert_eq!(
        dominant_sideband(p3),
        SidebandInterval::Subharmonic { q: 3 }
    );
}
