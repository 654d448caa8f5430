//! Motion classification from Poincaré points and, optionally, the top Lyapunov exponent.
//!
//! # Rules, in order
//! Points p₀…p_{M−1} (1-D or 2-D, one per forcing period, after the transient):
//!
//! 1. **period-n** (smallest n ≤ `max_period`): |p_{i+n,d} − p_{i,d}| ≤ tol_d for every i and
//!    coordinate d, with tol_d = max(`rel_tol` · range_d, `abs_tol` · max_i |p_{i,d}|), and the
//!    either every residue class {p_i : i ≡ r mod n} one cluster (range ≤ tol_d) or the n
//!    branches always told apart (for every k < n and every i, p_{i+k} differs from p_i by
//!    more than tol_d in some coordinate) — so an attractor about one tolerance cell wide
//!    cannot pass for period-n by an accidental near-return at lag n.
//!    range_d (max − min of coordinate d) is the attractor size, so the test does not depend on
//!    units or amplitude: rel_tol = 1e-3 leaves room for a slowly decaying transient near a
//!    bifurcation (Floquet multiplier close to 1) while the branches of a period-2 orbit, which
//!    *are* the attractor size apart, are never merged. The absolute floor (1e-6 of the point
//!    magnitude) only matters for a period-1 orbit, whose range is round-off.
//! 2. **unresolved**: no period ≤ `max_period` but an exact repeat with distinct branches with
//!    `max_period` < n ≤ M/3 (a long-period orbit, or a sweep step that did not settle).
//! 3. Closed-curve test (2-D points): the tour of the points in angle order about their
//!    centroid is at most `curve_ratio` (1.5) times their convex-hull perimeter (coordinates
//!    scaled by their ranges). A fractal cloud ordered by angle zigzags radially, so its tour
//!    is many hull perimeters long; a thin chaotic band can pass for a curve, which is why λ
//!    decides when given.
//! 4. With λ (given as λ·T, log growth per forcing period):
//!    - λ·T > `lambda_tol` → **chaotic**;
//!    - |λ·T| ≤ `lambda_tol` → **quasi-periodic** (a self-excited torus has λ₁ = 0; the
//!      finite-time estimate over M periods scatters by O(1/M) per period, hence
//!      lambda_tol = 0.01 for M ≳ 200);
//!    - λ·T < −`lambda_tol` and a closed curve → **quasi-periodic** (a torus driven by a
//!      second, incommensurate forcing frequency: the driving phase is not in the state, so
//!      the measured λ₁ is negative), otherwise **unresolved** (a negative exponent excludes
//!      chaos, so the orbit is periodic with a period the record cannot show, or unsettled).
//! 5. Without λ: a closed curve → **quasi-periodic**, otherwise **chaotic** — if the points
//!    span at least [`MIN_CLOUD_CELLS`] tolerance cells in some coordinate; a smaller
//!    attractor is **unresolved** (a torus of the size of the resolution is no cloud). 1-D
//!    points without λ cannot show a curve and are called chaotic on the same condition.
//!
//! References: Moon, *Chaotic Vibrations* (1987) §2 for the section signatures; Kahraman &
//! Singh (1990) use the same Poincaré-map reading for the backlash gear pair.

use serde::Serialize;

use super::{check_finite, AnalysisError};

/// Without λ, a non-periodic section off a closed curve is called chaotic only if it spans at
/// least this many tolerance cells in some coordinate (otherwise unresolved).
pub const MIN_CLOUD_CELLS: f64 = 4.0;

/// Largest period the classifier can name.
pub const MAX_PERIOD: usize = 16;

const PERIOD_NAMES: [&str; MAX_PERIOD] = [
    "period-1",
    "period-2",
    "period-3",
    "period-4",
    "period-5",
    "period-6",
    "period-7",
    "period-8",
    "period-9",
    "period-10",
    "period-11",
    "period-12",
    "period-13",
    "period-14",
    "period-15",
    "period-16",
];

/// The kind of steady motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Motion {
    /// n distinct Poincaré points, 1 ≤ n ≤ [`MAX_PERIOD`].
    Periodic(u8),
    /// Points on a closed curve, λ₁ ≈ 0.
    QuasiPeriodic,
    /// No short period, λ₁ > 0 (or a cloud when λ is not given).
    Chaotic,
    /// Neither a short period nor chaos nor a torus could be shown (see rule 2).
    Unresolved,
}

impl Motion {
    /// "period-1", "period-2", …, "quasi-periodic", "chaotic", "unresolved".
    pub fn as_str(&self) -> &'static str {
        match self {
            Motion::Periodic(n) => PERIOD_NAMES
                .get(usize::from(*n).wrapping_sub(1))
                .copied()
                .unwrap_or("unresolved"),
            Motion::QuasiPeriodic => "quasi-periodic",
            Motion::Chaotic => "chaotic",
            Motion::Unresolved => "unresolved",
        }
    }

    /// The period number n of a period-n motion.
    pub fn period(&self) -> Option<usize> {
        match self {
            Motion::Periodic(n) => Some(usize::from(*n)),
            _ => None,
        }
    }
}

impl std::fmt::Display for Motion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Tolerances of [`classify`] (see the module docs for why these defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ClassifierSettings {
    /// Largest period looked for (1…[`MAX_PERIOD`], default 8).
    pub max_period: usize,
    /// Repeat tolerance relative to the attractor size per coordinate (default 1e-3).
    pub rel_tol: f64,
    /// Absolute floor relative to the point magnitude per coordinate (default 1e-6).
    pub abs_tol: f64,
    /// |λ·T| below this is zero (per forcing period, default 0.01).
    pub lambda_tol: f64,
    /// Closed-curve test: angle-ordered tour / hull perimeter ≤ this (default 1.5).
    pub curve_ratio: f64,
}

impl Default for ClassifierSettings {
    fn default() -> Self {
        Self {
            max_period: 8,
            rel_tol: 1e-3,
            abs_tol: 1e-6,
            lambda_tol: 0.01,
            curve_ratio: 1.5,
        }
    }
}

/// The outcome with the evidence behind it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Classification {
    /// The motion.
    pub motion: Motion,
    /// Range (max − min) of each coordinate of the points.
    pub attractor_size: Vec<f64>,
    /// For n = 1…max_period: max over i, d of |p_{i+n,d} − p_{i,d}| / tol_d (≤ 1 is a repeat).
    pub repeat_residuals: Vec<f64>,
    /// Tour / hull-perimeter ratio of the closed-curve test (2-D only, when it was run).
    pub curve_ratio: Option<f64>,
    /// The λ·T used, if any.
    pub lambda_per_period: Option<f64>,
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Perimeter of the convex hull (Andrew's monotone chain).
fn hull_perimeter(pts: &[[f64; 2]]) -> f64 {
    let mut p = pts.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        for &q in &p {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
        if pass == 0 {
            p.reverse();
        }
    }
    (0..hull.len())
        .map(|i| dist(hull[i], hull[(i + 1) % hull.len()]))
        .sum()
}

/// Tour length in angle order about the centroid over the hull perimeter (coordinates
/// normalised by their ranges).
fn curve_tour_ratio(pts: &[[f64; 2]], size: [f64; 2]) -> f64 {
    let n: Vec<[f64; 2]> = pts
        .iter()
        .map(|p| {
            [
                p[0] / size[0].max(f64::MIN_POSITIVE),
                p[1] / size[1].max(f64::MIN_POSITIVE),
            ]
        })
        .collect();
    let m = n.len() as f64;
    let c = n
        .iter()
        .fold([0.0, 0.0], |a, p| [a[0] + p[0] / m, a[1] + p[1] / m]);
    let mut by_angle: Vec<(f64, [f64; 2])> = n
        .iter()
        .map(|p| ((p[1] - c[1]).atan2(p[0] - c[0]), *p))
        .collect();
    by_angle.sort_by(|a, b| a.0.total_cmp(&b.0));
    let tour: f64 = (0..by_angle.len())
        .map(|i| dist(by_angle[i].1, by_angle[(i + 1) % by_angle.len()].1))
        .sum();
    let hull = hull_perimeter(&n);
    if hull > 0.0 {
        tour / hull
    } else {
        f64::INFINITY
    }
}

/// Classifies Poincaré points of dimension `D` (1 or 2 are the intended uses; any D works for
/// the period test, the curve test needs D = 2). `lambda_per_period` is λ₁·T (see
/// [`super::lyapunov::LyapunovEstimate::per_period`]). Needs at least 2 · max_period points.
pub fn classify<const D: usize>(
    points: &[[f64; D]],
    lambda_per_period: Option<f64>,
    s: &ClassifierSettings,
) -> Result<Classification, AnalysisError> {
    classify_with_resolution(points, lambda_per_period, s, [0.0; D])
}

/// [`classify`] with a resolution floor per coordinate (in the points' units): two section
/// points closer than `resolution[d]` in every coordinate count as the same point, whatever
/// the attractor size. A model whose periodic forcing carries a weak incommensurate
/// modulation (rolling-bearing cage frequencies under a mesh-periodic response) spreads a
/// period-n orbit into n tiny closed curves; the caller states the size below which that
/// spread is not a different motion (e.g. a fraction of the vibration amplitude).
pub fn classify_with_resolution<const D: usize>(
    points: &[[f64; D]],
    lambda_per_period: Option<f64>,
    s: &ClassifierSettings,
    resolution: [f64; D],
) -> Result<Classification, AnalysisError> {
    if s.max_period == 0 || s.max_period > MAX_PERIOD {
        return Err(AnalysisError::InvalidParameter {
            name: "max_period",
            value: s.max_period as f64,
            reason: "must be in 1..=16",
        });
    }
    for (name, v) in [
        ("rel_tol", s.rel_tol),
        ("abs_tol", s.abs_tol),
        ("lambda_tol", s.lambda_tol),
        ("curve_ratio", s.curve_ratio),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(AnalysisError::InvalidParameter {
                name,
                value: v,
                reason: "must be finite and ≥ 0",
            });
        }
    }
    let min = 2 * s.max_period;
    if points.len() < min {
        return Err(AnalysisError::TooShort {
            what: "Poincaré points",
            len: points.len(),
            min,
        });
    }
    for (i, p) in points.iter().enumerate() {
        if check_finite("Poincaré point", p).is_err() {
            return Err(AnalysisError::NonFinite {
                what: "Poincaré point",
                index: i,
            });
        }
    }
    if let Some(l) = lambda_per_period {
        if !l.is_finite() {
            return Err(AnalysisError::InvalidParameter {
                name: "lambda_per_period",
                value: l,
                reason: "must be finite",
            });
        }
    }
    let mut lo = [f64::INFINITY; D];
    let mut hi = [f64::NEG_INFINITY; D];
    let mut mag = [0.0f64; D];
    for p in points {
        for d in 0..D {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
            mag[d] = mag[d].max(p[d].abs());
        }
    }
    let size: [f64; D] = std::array::from_fn(|d| hi[d] - lo[d]);
    let tol: [f64; D] = std::array::from_fn(|d| {
        (s.rel_tol * size[d])
            .max(s.abs_tol * mag[d])
            .max(resolution[d])
            .max(f64::MIN_POSITIVE)
    });
    // Distances, in tolerance cells (largest over the coordinates), of the points n apart.
    let lag_distances = |n: usize| {
        points.iter().zip(&points[n..]).map(|(a, b)| {
            (0..D)
                .map(|d| (b[d] - a[d]).abs() / tol[d])
                .fold(0.0, f64::max)
        })
    };
    let residual = |n: usize| -> f64 { lag_distances(n).fold(0.0, f64::max) };
    let repeat_residuals: Vec<f64> = (1..=s.max_period).map(residual).collect();
    let mut out = Classification {
        motion: Motion::Unresolved,
        attractor_size: size.to_vec(),
        repeat_residuals,
        curve_ratio: None,
        lambda_per_period,
    };
    // A lag-n repeat alone can be an accident: an attractor about one tolerance cell wide
    // (a sub-resolution torus of the cage modulation) drifts slowly along its curve and so
    // repeats "at lag n" while its points a lag 1 apart are no further than that. A period-n
    // also needs either every residue class (points i ≡ r mod n) to be one tight cluster
    // (range ≤ tol: a settled orbit, even one just past a doubling whose new branches are
    // still closer than the tolerance), or its n branches always told apart (every pair of
    // points k < n sections apart differs by more than the tolerance: a distinct orbit whose
    // classes still drift with a slowly decaying transient). The torus has neither.
    let classes_tight = |n: usize| -> bool {
        (0..n).all(|r| {
            (0..D).all(|d| {
                let (lo, hi) = points
                    .iter()
                    .skip(r)
                    .step_by(n)
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                        (lo.min(p[d]), hi.max(p[d]))
                    });
                hi - lo <= tol[d]
            })
        })
    };
    let branches_distinct =
        |n: usize| -> bool { (1..n).all(|k| lag_distances(k).fold(f64::INFINITY, f64::min) > 1.0) };
    let periodic_at = |n: usize| classes_tight(n) || branches_distinct(n);
    if let Some(n) =
        (1..=s.max_period).find(|&n| out.repeat_residuals[n - 1] <= 1.0 && periodic_at(n))
    {
        out.motion = Motion::Periodic(n as u8);
        return Ok(out);
    }
    let long_repeat =
        (s.max_period + 1..=points.len() / 3).any(|n| residual(n) <= 1.0 && periodic_at(n));
    if long_repeat {
        return Ok(out);
    }
    let on_curve = if D == 2 {
        let p2: Vec<[f64; 2]> = points.iter().map(|p| [p[0], p[1]]).collect();
        let r = curve_tour_ratio(&p2, [size[0], size[1]]);
        out.curve_ratio = Some(r);
        r <= s.curve_ratio
    } else {
        false
    };
    out.motion = match lambda_per_period {
        Some(l) if l > s.lambda_tol => Motion::Chaotic,
        Some(l) if l >= -s.lambda_tol => Motion::QuasiPeriodic,
        Some(_) if on_curve => Motion::QuasiPeriodic,
        Some(_) => Motion::Unresolved,
        None if on_curve => Motion::QuasiPeriodic,
        // A cloud needs room to show: an attractor a few tolerance cells wide (a
        // sub-resolution torus) is no evidence of chaos without λ.
        None if (0..D).all(|d| size[d] < MIN_CLOUD_CELLS * tol[d]) => Motion::Unresolved,
        None => Motion::Chaotic,
    };
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn names() {
        assert_eq!(Motion::Periodic(1).as_str(), "period-1");
        assert_eq!(Motion::Periodic(8).to_string(), "period-8");
        assert_eq!(Motion::Periodic(16).as_str(), "period-16");
        assert_eq!(Motion::QuasiPeriodic.as_str(), "quasi-periodic");
        assert_eq!(Motion::Chaotic.as_str(), "chaotic");
        assert_eq!(Motion::Periodic(3).period(), Some(3));
        assert_eq!(Motion::Chaotic.period(), None);
    }

    #[test]
    fn sections_under_two_resolution_cells_are_neither_period_four_nor_chaos() {
        // A closed curve (radius r, rotation number 0.249 per section: near-returns every 4)
        // with a resolution floor of 2r / 1.6, i.e. the whole attractor 1.6 cells wide: its
        // points 4 apart are within the resolution, its points 1 apart (a quarter turn) not
        // always (so not period-1) but sometimes (so the four "branches" are not distinct).
        // With λ < 0 it is the driven torus it is.
        let r = 1e-9;
        let pts: Vec<[f64; 2]> = (0..400)
            .map(|i| {
                let a = 2.0 * PI * 0.249 * i as f64;
                [5e-5 + r * a.cos(), 4e-3 + r * 1e3 * a.sin()]
            })
            .collect();
        let res = [2.0 * r / 1.6, 2.0 * r * 1e3 / 1.6];
        let s = ClassifierSettings::default();
        let c = classify_with_resolution(&pts, Some(-0.2), &s, res).unwrap();
        assert!(
            c.repeat_residuals[0] > 1.0 && c.repeat_residuals[3] <= 1.0,
            "{c:?}"
        );
        assert_eq!(c.motion, Motion::QuasiPeriodic, "{c:?}");
        // Without λ a cloud (the Hénon attractor, a = 1.4, b = 0.3, range ≈ 2.6 × 0.8)
        // 1.6 cells wide is unresolved; the same cloud at 100 cells is chaotic.
        let mut p = [0.1, 0.1];
        let mut henon = Vec::new();
        for i in 0..1400 {
            p = [1.0 - 1.4 * p[0] * p[0] + p[1], 0.3 * p[0]];
            if i >= 1000 {
                henon.push(p);
            }
        }
        for (cells, motion) in [(1.6, Motion::Unresolved), (100.0, Motion::Chaotic)] {
            let res = [2.6 / cells, 0.8 / cells];
            let c = classify_with_resolution(&henon, None, &s, res).unwrap();
            assert_eq!(c.motion, motion, "{cells} cells: {c:?}");
        }
        // The same curve shrunk into four tiny loops around four well-separated points (a
        // period-4 orbit spread by the modulation) stays period-4.
        let pts: Vec<[f64; 2]> = (0..400)
            .map(|i| {
                let k = (i % 4) as f64;
                let a = 2.0 * PI * 0.013 * i as f64;
                [
                    5e-5 + 20.0 * r * k + 0.3 * r * a.cos(),
                    4e-3 + r * 1e3 * (k * k + 0.3 * a.sin()),
                ]
            })
            .collect();
        let c = classify_with_resolution(&pts, Some(-0.2), &s, res).unwrap();
        assert_eq!(c.motion, Motion::Periodic(4), "{c:?}");
        // Just past a 2 → 4 doubling: branch A split by 0.6 tolerance cells (not yet told
        // apart), branch B by 3 cells; each of the four points settled. Still period-4.
        let tol = 0.02;
        let pts: Vec<[f64; 2]> = (0..400)
            .map(|i| {
                let (base, split) = if i % 2 == 0 { (0.0, 0.6) } else { (1.0, 3.0) };
                let sign = if (i / 2) % 2 == 0 { 1.0 } else { -1.0 };
                let x = base + sign * 0.5 * split * tol;
                [x, 2.0 * x]
            })
            .collect();
        let c = classify_with_resolution(&pts, Some(-0.2), &s, [tol, 2.0 * tol]).unwrap();
        assert_eq!(c.motion, Motion::Periodic(4), "{c:?}");
    }

    #[test]
    fn synthetic_periodic_orbits_up_to_eight() {
        // n fixed points visited in turn, with a decaying transient of 1e-5 · size.
        for n in 1..=8usize {
            let pts: Vec<[f64; 2]> = (0..200)
                .map(|i| {
                    let k = (i % n) as f64;
                    let e = 1e-5 * (-(i as f64) / 50.0).exp();
                    [1.0 + k * 0.3 + e, -2.0 + (k * k) * 0.01 - e]
                })
                .collect();
            let c = classify(&pts, None, &ClassifierSettings::default()).unwrap();
            assert_eq!(c.motion, Motion::Periodic(n as u8), "n = {n}");
        }
        // 1-D points as well.
        let pts: Vec<[f64; 1]> = (0..100).map(|i| [(i % 3) as f64]).collect();
        let c = classify(&pts, Some(-0.2), &ClassifierSettings::default()).unwrap();
        assert_eq!(c.motion.as_str(), "period-3");
    }

    #[test]
    fn circle_map_is_quasi_periodic_and_logistic_cloud_is_chaotic() {
        // Rotation by the golden angle on an ellipse: a closed curve, never repeating.
        let g = PI * (3.0 - 5f64.sqrt());
        let pts: Vec<[f64; 2]> = (0..400)
            .map(|i| {
                let a = g * i as f64;
                [2.0 + a.cos(), 0.5 * a.sin()]
            })
            .collect();
        let c = classify(&pts, None, &ClassifierSettings::default()).unwrap();
        assert_eq!(c.motion, Motion::QuasiPeriodic, "{:?}", c.curve_ratio);
        // Hénon map (a = 1.4, b = 0.3): a strange attractor, λ₁ = 0.419 per iterate.
        let mut p = [0.1, 0.1];
        let mut pts = Vec::new();
        for i in 0..1400 {
            p = [1.0 - 1.4 * p[0] * p[0] + p[1], 0.3 * p[0]];
            if i >= 1000 {
                pts.push(p);
            }
        }
        let c = classify(&pts, None, &ClassifierSettings::default()).unwrap();
        assert_eq!(c.motion, Motion::Chaotic, "{:?}", c.curve_ratio);
        let c = classify(&pts, Some(0.419), &ClassifierSettings::default()).unwrap();
        assert_eq!(c.motion, Motion::Chaotic);
    }

    #[test]
    fn long_period_is_unresolved() {
        let pts: Vec<[f64; 1]> = (0..120).map(|i| [(i % 11) as f64]).collect();
        let c = classify(&pts, None, &ClassifierSettings::default()).unwrap();
        assert_eq!(c.motion, Motion::Unresolved);
    }

    #[test]
    fn rejects_bad_input() {
        let s = ClassifierSettings::default();
        assert!(matches!(
            classify(&[[0.0]; 5], None, &s),
            Err(AnalysisError::TooShort { .. })
        ));
        let mut pts = vec![[0.0, 0.0]; 20];
        pts[7][1] = f64::NAN;
        assert_eq!(
            classify(&pts, None, &s),
            Err(AnalysisError::NonFinite {
                what: "Poincaré point",
                index: 7
            })
        );
        let bad = ClassifierSettings {
            max_period: 17,
            ..s
        };
        assert!(classify(&[[0.0]; 40], None, &bad).is_err());
    }

    #[test]
    fn resolution_floor_reads_a_weakly_modulated_orbit_as_its_period() {
        // A period-2 orbit (branches ±1) carrying a 1 % modulation at an incommensurate
        // frequency (golden ratio): without a floor it is not periodic; with a 2 % floor of the
        // amplitude it is period-2; a 0.05 % floor does not (the golden rotation comes within
        // 0.35 % of a repeat after 8 periods, so the floor must be finer than that).
        let g = (5f64.sqrt() - 1.0) / 2.0;
        let pts: Vec<[f64; 2]> = (0..300)
            .map(|i| {
                let branch = if i % 2 == 0 { 1.0 } else { -1.0 };
                let m = 0.01 * (2.0 * PI * g * i as f64).sin();
                [branch + m, 0.5 * branch - m]
            })
            .collect();
        let s = ClassifierSettings::default();
        let plain = classify(&pts, None, &s).unwrap();
        assert!(
            !matches!(plain.motion, Motion::Periodic(_)),
            "{:?}",
            plain.motion
        );
        let floored = classify_with_resolution(&pts, None, &s, [0.04, 0.02]).unwrap();
        assert_eq!(floored.motion, Motion::Periodic(2));
        let fine = classify_with_resolution(&pts, None, &s, [0.001, 0.0005]).unwrap();
        assert!(
            !matches!(fine.motion, Motion::Periodic(_)),
            "{:?}",
            fine.motion
        );
    }
}
