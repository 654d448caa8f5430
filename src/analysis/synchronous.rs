//! Signals derived from a time-synchronous average (TSA) and the gear indicators on them.
//!
//! # Definitions
//! The TSA of one revolution, N points, is split by shaft order k (one-sided DFT bins 0…N/2;
//! z teeth, so the mesh harmonics are the orders h·z) into (Stewart 1977; Zakrajsek, Townsend
//! & Decker, NASA TM-105950, 1993; Lebold et al., 54th MFPT, 2000):
//!
//! - **regular** signal r: the mesh harmonics only (orders h·z, h ≥ 1);
//! - **residual** signal: the TSA minus its mean and the mesh harmonics;
//! - **difference** signal d: the TSA minus its mean, shaft orders 1 and 2, the mesh harmonics
//!   and their first-order sidebands (orders h·z ± 1) — the signal FM4 is the kurtosis of
//!   ([`super::indicators::fm0_fm4`] uses the same orders).
//!
//! Indicators (x̄ the mean, m_n = (1/N) Σ (x − x̄)ⁿ):
//!
//! - **NA4** (Zakrajsek et al. 1993): m₄ / m₂² of the residual. The original divides by the
//!   *running average* of m₂ over the records of the run so far; over one record (M = 1, used
//!   here) that is the residual's kurtosis. [`na4_against`] takes the reference variance of a
//!   baseline record instead (NA4*-like, Decker et al. 1994), so a trend can be followed.
//! - **M6A**, **M8A** (Martin 1989): m₆ / m₂³ and m₈ / m₂⁴ of the difference signal (15 and 105
//!   for a Gaussian signal).
//! - **ER** energy ratio (Swansson 1980): RMS(d) / RMS(r).
//! - Indicators of a signal that is zero (RMS below 1e-9 of the TSA's) are undefined (`None`):
//!   e.g. the residual of a TSA that holds only mesh harmonics.
//!
//! The **once-per-revolution event** is the peak of the Hilbert envelope of the difference
//! signal (circular, as the TSA is periodic; refined between points by a parabola). Its angle
//! is measured from the tachometer pulse that starts each revolution of the average (TSA point
//! j is at 360 j / N degrees); the tooth index is round(z · angle / 360) mod z, i.e. tooth k is
//! the one meshing at 360 k / z degrees after the pulse (tooth 0 at the pulse).

use serde::Serialize;

use super::envelope::{hilbert_envelope, RealFft};
use super::AnalysisError;

/// Below this fraction of the TSA's RMS a derived signal counts as zero.
const ZERO_SIGNAL: f64 = 1e-9;

/// The signals split off one TSA.
#[derive(Debug, Clone, PartialEq)]
pub struct TsaSignals {
    /// Mesh harmonics only.
    pub regular: Vec<f64>,
    /// TSA − mean − mesh harmonics.
    pub residual: Vec<f64>,
    /// TSA − mean − orders 1, 2 − mesh harmonics − their ±1 sidebands.
    pub difference: Vec<f64>,
}

/// What an order k of a gear with `teeth` teeth is.
fn is_mesh(k: usize, teeth: usize) -> bool {
    k > 0 && k.is_multiple_of(teeth)
}

fn is_first_sideband(k: usize, teeth: usize) -> bool {
    let r = k % teeth;
    r == 1 || r + 1 == teeth
}

/// Splits `tsa` (one revolution, ≥ 8 points, finite) of a gear with `teeth` (≥ 3) teeth.
pub fn tsa_signals(tsa: &[f64], teeth: usize) -> Result<TsaSignals, AnalysisError> {
    let n = tsa.len();
    if n < 8 {
        return Err(AnalysisError::TooShort {
            what: "time-synchronous average",
            len: n,
            min: 8,
        });
    }
    super::check_finite("time-synchronous average", tsa)?;
    if teeth < 3 {
        return Err(AnalysisError::InvalidParameter {
            name: "teeth",
            value: teeth as f64,
            reason: "at least 3 teeth",
        });
    }
    let fft = RealFft::new(n);
    let spec = fft.forward(tsa);
    let select = |keep: &dyn Fn(usize) -> bool| {
        let s: Vec<_> = spec
            .iter()
            .enumerate()
            .map(|(k, &c)| {
                if keep(k) {
                    c
                } else {
                    realfft::num_complex::Complex::new(0.0, 0.0)
                }
            })
            .collect();
        fft.inverse(&s)
    };
    Ok(TsaSignals {
        regular: select(&|k| is_mesh(k, teeth)),
        residual: select(&|k| k > 0 && !is_mesh(k, teeth)),
        difference: select(&|k| k > 2 && !is_mesh(k, teeth) && !is_first_sideband(k, teeth)),
    })
}

/// m₂ and m_`order` of `x` about its mean.
fn central_moments(x: &[f64], order: i32) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let (m2, mk) = x.iter().fold((0.0, 0.0), |(a, b), v| {
        let d = v - mean;
        (a + d * d, b + d.powi(order))
    });
    (m2 / n, mk / n)
}

/// m_`order` / m₂^(order/2) of `x` about its mean; `None` if m₂ is zero.
pub fn normalized_moment(x: &[f64], order: i32) -> Option<f64> {
    let (m2, mk) = central_moments(x, order);
    (m2 > 0.0).then(|| mk / m2.powf(order as f64 / 2.0))
}

/// NA4 over one record: m₄ / m₂² of the residual (its kurtosis).
pub fn na4(residual: &[f64]) -> Option<f64> {
    normalized_moment(residual, 4)
}

/// NA4 against a reference: m₄ of `residual` over the square of `reference_variance` (m₂ of a
/// baseline record's residual, signal units²).
pub fn na4_against(residual: &[f64], reference_variance: f64) -> Option<f64> {
    let (_, m4) = central_moments(residual, 4);
    (reference_variance > 0.0).then(|| m4 / (reference_variance * reference_variance))
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|v| v * v).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

/// The strongest once-per-revolution event of a TSA.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RevolutionEvent {
    /// Shaft angle after the tachometer pulse, degrees in [0, 360).
    pub angle_deg: f64,
    /// Tooth meshing there: round(z · angle / 360) mod z (tooth k at 360 k / z degrees).
    pub tooth: usize,
    /// Peak of the difference signal's envelope over the difference signal's RMS (≈ 3–4 for
    /// Gaussian noise over a few hundred points; large for one outstanding tooth).
    pub peak_ratio: f64,
}

/// Peak of the Hilbert envelope of `difference` (one revolution) for a gear of `teeth` teeth;
/// `None` for a zero signal.
pub fn revolution_event(difference: &[f64], teeth: usize) -> Option<RevolutionEvent> {
    let n = difference.len();
    let r = rms(difference);
    if n < 3 || r <= 0.0 || teeth == 0 {
        return None;
    }
    let env = hilbert_envelope(difference);
    let (j, &peak) = env.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    let (l, c, rr) = (env[(j + n - 1) % n], peak, env[(j + 1) % n]);
    let den = l - 2.0 * c + rr;
    let d = if den < 0.0 {
        (0.5 * (l - rr) / den).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    let angle = (360.0 * (j as f64 + d) / n as f64).rem_euclid(360.0);
    let tooth = ((teeth as f64 * angle / 360.0).round() as usize) % teeth;
    Some(RevolutionEvent {
        angle_deg: angle,
        tooth,
        peak_ratio: peak / r,
    })
}

/// The indicators of one TSA (see the module).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TsaIndicators {
    /// RMS of the regular signal, signal units.
    pub regular_rms: f64,
    /// RMS of the residual signal, signal units.
    pub residual_rms: f64,
    /// RMS of the difference signal, signal units.
    pub difference_rms: f64,
    /// NA4 over this record (M = 1): kurtosis of the residual (3 Gaussian).
    pub na4: Option<f64>,
    /// M6A: m₆/m₂³ of the difference signal (15 Gaussian).
    pub m6a: Option<f64>,
    /// M8A: m₈/m₂⁴ of the difference signal (105 Gaussian).
    pub m8a: Option<f64>,
    /// Energy ratio RMS(difference) / RMS(regular).
    pub energy_ratio: Option<f64>,
    /// The strongest once-per-revolution event (of the difference signal's envelope).
    pub event: Option<RevolutionEvent>,
}

/// NA4, M6A, M8A, ER and the event of `tsa` for a gear of `teeth` teeth, with the signals.
pub fn tsa_indicators(
    tsa: &[f64],
    teeth: usize,
) -> Result<(TsaIndicators, TsaSignals), AnalysisError> {
    let s = tsa_signals(tsa, teeth)?;
    let scale = rms(tsa);
    let nonzero = |x: &[f64]| rms(x) > ZERO_SIGNAL * scale && scale > 0.0;
    let (res_ok, diff_ok, reg_ok) = (
        nonzero(&s.residual),
        nonzero(&s.difference),
        nonzero(&s.regular),
    );
    let ind = TsaIndicators {
        regular_rms: rms(&s.regular),
        residual_rms: rms(&s.residual),
        difference_rms: rms(&s.difference),
        na4: if res_ok { na4(&s.residual) } else { None },
        m6a: if diff_ok {
            normalized_moment(&s.difference, 6)
        } else {
            None
        },
        m8a: if diff_ok {
            normalized_moment(&s.difference, 8)
        } else {
            None
        },
        energy_ratio: if reg_ok {
            Some(if diff_ok {
                rms(&s.difference) / rms(&s.regular)
            } else {
                0.0
            })
        } else {
            None
        },
        event: if diff_ok {
            revolution_event(&s.difference, teeth)
        } else {
            None
        },
    };
    Ok((ind, s))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::indicators::{fm0_fm4, kurtosis};
    use std::f64::consts::PI;

    fn gauss_source(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed;
        let mut u = move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 1.0) / 9_007_199_254_740_993.0
        };
        move || (-2.0 * u().ln()).sqrt() * (2.0 * PI * u()).cos()
    }

    fn mesh_tsa(n: usize, teeth: usize) -> Vec<f64> {
        (0..n)
            .map(|j| {
                let th = 2.0 * PI * j as f64 / n as f64;
                (teeth as f64 * th).cos() + 0.3 * (2.0 * teeth as f64 * th + 0.4).sin()
            })
            .collect()
    }

    #[test]
    fn pure_mesh_harmonics_leave_no_residual() {
        // Only mesh harmonics (orders 24 and 48 of 512 points): the regular signal is the TSA,
        // residual and difference are zero (to rounding), so NA4, M6A, M8A and the event are
        // undefined and ER = 0.
        let tsa = mesh_tsa(512, 24);
        let (ind, s) = tsa_indicators(&tsa, 24).unwrap();
        for (a, b) in s.regular.iter().zip(&tsa) {
            assert!((a - b).abs() < 1e-12);
        }
        assert!(
            ind.residual_rms < 1e-12 && ind.difference_rms < 1e-12,
            "{ind:?}"
        );
        assert_eq!((ind.na4, ind.m6a, ind.m8a), (None, None, None));
        assert_eq!(ind.energy_ratio, Some(0.0));
        assert!(ind.event.is_none());
    }

    #[test]
    fn gaussian_limits_of_na4_m6a_m8a() {
        // Mesh harmonics + white Gaussian noise (σ = 0.5) over 2^18 points: the residual and
        // the difference are Gaussian (a linear filter of white Gaussian noise, plus nothing
        // else), so NA4 → 3, M6A → 15, M8A → 105 (E[x^6] = 15σ⁶, E[x^8] = 105σ⁸). Tolerances
        // ≈ 4 standard errors of the sample moments at this N: √(96/N) ≈ 0.02 → ±0.1 on NA4;
        // √((10395 − 225)/N) ≈ 0.2 → ±1.5 on M6A; √((2027025 − 11025)/N) ≈ 2.8 → ±15 on M8A.
        let n = 1 << 18;
        let teeth = 24;
        let sigma = 0.5;
        let mut g = gauss_source(4242);
        let tsa: Vec<f64> = mesh_tsa(n, teeth)
            .into_iter()
            .map(|v| v + sigma * g())
            .collect();
        let (ind, s) = tsa_indicators(&tsa, teeth).unwrap();
        let (na4, m6a, m8a) = (ind.na4.unwrap(), ind.m6a.unwrap(), ind.m8a.unwrap());
        assert!((na4 - 3.0).abs() < 0.1, "NA4 {na4}");
        assert!((m6a - 15.0).abs() < 1.5, "M6A {m6a}");
        assert!((m8a - 105.0).abs() < 15.0, "M8A {m8a}");
        // ER in expectation: each one-sided order 0 < k < N/2 carries 2σ²/N of the white
        // noise's variance. The difference keeps the orders that are not 1, 2, a mesh order or
        // a first sideband; the regular signal is the mesh tones, variance (1 + 0.3²)/2, plus
        // the noise on the mesh orders. ±1 % (the sample variance of 10⁵ orders: ≈ 0.5 %).
        let half = n / 2;
        let removed = (1..half)
            .filter(|&k| k <= 2 || is_mesh(k, teeth) || is_first_sideband(k, teeth))
            .count() as f64;
        let mesh_orders = (1..half).filter(|&k| is_mesh(k, teeth)).count() as f64;
        let var_d = sigma * sigma * (1.0 - 2.0 * (removed + 0.5) / n as f64);
        let var_r = 1.09 / 2.0 + sigma * sigma * 2.0 * mesh_orders / n as f64;
        let want = (var_d / var_r).sqrt();
        let er = ind.energy_ratio.unwrap();
        assert!((er / want - 1.0).abs() < 0.01, "ER {er} vs {want}");
        // FM4 (the naive-DFT implementation) is the kurtosis of this difference signal.
        let small: Vec<f64> = tsa[..1024].to_vec();
        let (_, s_small) = tsa_indicators(&small, teeth).unwrap();
        let (_, fm4) = fm0_fm4(&small, teeth);
        assert!((fm4 - kurtosis(&s_small.difference)).abs() < 1e-9, "{fm4}");
        assert_eq!(s.difference.len(), n);
    }

    #[test]
    fn single_impulse_moments_in_closed_form() {
        // TSA = δ at j0 in N = 1024 points, z = 16 teeth (z divides N). The mesh harmonics are
        // every order ≡ 0 mod z, whose projection of δ_j0 is (1/z) Σ_l δ(j0 + l N/z); so the
        // residual is 1 − 1/z at j0 and −1/z at the z − 1 points j0 + l N/z, zero elsewhere:
        // m₂ = (z − 1)/(z N), m₄ = (z − 1)((z − 1)³ + 1)/(z⁴ N),
        // NA4 = N ((z − 1)³ + 1) / (z² (z − 1)) = 1024 × 3376 / 3840 = 900.2667.
        let (n, z, j0) = (1024usize, 16usize, 300usize);
        let mut tsa = vec![0.0; n];
        tsa[j0] = 1.0;
        let (ind, s) = tsa_indicators(&tsa, z).unwrap();
        let zf = z as f64;
        let nf = n as f64;
        let na4_want = nf * ((zf - 1.0).powi(3) + 1.0) / (zf * zf * (zf - 1.0));
        assert!((na4_want - 900.266_666_666_7).abs() < 1e-6);
        assert!(
            (ind.na4.unwrap() - na4_want).abs() < 1e-9 * na4_want,
            "{ind:?}"
        );
        // The difference signal also loses the ±1 sidebands (orders ≡ ±1 mod z) and order 2:
        // d(m) = δ(m) − (1/z)(1 + 2 cos 2πm/N)·[m ≡ 0 mod N/z] − (2/N) cos 4πm/N, m = j − j0.
        let d_want: Vec<f64> = (0..n)
            .map(|j| {
                let m = (j + n - j0) % n;
                let th = 2.0 * PI * m as f64 / nf;
                let comb = if m % (n / z) == 0 {
                    (1.0 + 2.0 * th.cos()) / zf
                } else {
                    0.0
                };
                f64::from(u8::from(m == 0)) - comb - 2.0 / nf * (2.0 * th).cos()
            })
            .collect();
        for (a, b) in s.difference.iter().zip(&d_want) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
        // M6A, M8A from the closed-form difference signal's moments.
        let mom = |k: i32| {
            let m2 = d_want.iter().map(|v| v * v).sum::<f64>() / nf;
            let mk = d_want.iter().map(|v| v.powi(k)).sum::<f64>() / nf;
            mk / m2.powf(k as f64 / 2.0)
        };
        assert!((ind.m6a.unwrap() / mom(6) - 1.0).abs() < 1e-9, "{ind:?}");
        assert!((ind.m8a.unwrap() / mom(8) - 1.0).abs() < 1e-9, "{ind:?}");
        // ER: the regular signal is the mesh comb without its mean, r = (1/z)[m ≡ 0 mod N/z]
        // − 1/N; ER = RMS(d)/RMS(r) of the two closed forms.
        let r_want: Vec<f64> = (0..n)
            .map(|j| {
                let m = (j + n - j0) % n;
                f64::from(u8::from(m % (n / z) == 0)) / zf - 1.0 / nf
            })
            .collect();
        let er_want = rms(&d_want) / rms(&r_want);
        assert!((ind.energy_ratio.unwrap() / er_want - 1.0).abs() < 1e-9);
        // And the event is at j0: 360 × 300/1024 = 105.47°, tooth round(16 × 105.47/360) = 5.
        let e = ind.event.unwrap();
        assert!((e.angle_deg - 360.0 * j0 as f64 / nf).abs() < 0.5, "{e:?}");
        assert_eq!(e.tooth, 5);
    }

    #[test]
    fn energy_ratio_of_a_tone_beside_the_mesh() {
        // TSA = cos(24θ) + ε cos(5θ): order 5 is neither a mesh order nor a first sideband, so
        // d = ε cos 5θ, r = cos 24θ, ER = ε exactly; M6A, M8A of a sine: 5/2 and 35/8.
        let (n, eps) = (512, 0.07);
        let tsa: Vec<f64> = (0..n)
            .map(|j| {
                let th = 2.0 * PI * j as f64 / n as f64;
                (24.0 * th).cos() + eps * (5.0 * th).cos()
            })
            .collect();
        let (ind, _) = tsa_indicators(&tsa, 24).unwrap();
        assert!((ind.energy_ratio.unwrap() - eps).abs() < 1e-12);
        assert!((ind.m6a.unwrap() - 2.5).abs() < 1e-9);
        assert!((ind.m8a.unwrap() - 35.0 / 8.0).abs() < 1e-9);
        // Kurtosis of the residual (the same tone: 3/2).
        assert!((ind.na4.unwrap() - 1.5).abs() < 1e-9);
        assert!((na4_against(&[1.0, -1.0, 1.0, -1.0], 0.5).unwrap() - 4.0).abs() < 1e-12);
    }

    #[test]
    fn impulse_on_tooth_seven_of_twenty_four() {
        // 512 points per revolution, z = 24: a mesh tone, a 2nd harmonic, noise (σ = 0.05) and
        // a decaying burst (an 80-order resonance, decay over ~6 points) starting at tooth 7,
        // angle 7 × 15° = 105°. The event is at tooth 7 ± 1, within 15° of 105°.
        let (n, z) = (512usize, 24usize);
        let mut g = gauss_source(77);
        let j0 = (n as f64 * 7.0 / 24.0).round() as usize;
        let tsa: Vec<f64> = (0..n)
            .map(|j| {
                let th = 2.0 * PI * j as f64 / n as f64;
                let burst = if j >= j0 && j < j0 + 30 {
                    let u = (j - j0) as f64;
                    0.8 * (-u / 6.0).exp() * (2.0 * PI * 80.0 * u / n as f64).sin()
                } else {
                    0.0
                };
                (24.0 * th).sin() + 0.4 * (48.0 * th).cos() + 0.05 * g() + burst
            })
            .collect();
        let (ind, _) = tsa_indicators(&tsa, z).unwrap();
        let e = ind.event.unwrap();
        let d = (e.tooth as i64 - 7).rem_euclid(z as i64);
        assert!(d <= 1 || d == z as i64 - 1, "{e:?}");
        assert!((e.angle_deg - 105.0).abs() < 15.0, "{e:?}");
        assert!(e.peak_ratio > 4.0, "{e:?}");
    }
}
