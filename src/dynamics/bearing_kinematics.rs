//! Rolling-bearing kinematics: the characteristic defect frequencies of a bearing from its
//! geometry (pure; plain numbers in, Hz out).
//!
//! # Background
//! For Z rolling elements of diameter D on a pitch diameter d_m = 2 r_p, contact angle α, the
//! inner ring turning at f_s (Hz) and the outer ring fixed, with no slip (Harris & Kotzalas,
//! *Rolling Bearing Analysis*, 5th ed., vol. 1, ch. 8; Randall & Antoni, MSSP 25 (2011)
//! 485–520, eqs. (1)–(4)), with γ = (D / d_m) cos α:
//!
//! ```text
//! FTF  = f_s/2 (1 − γ)                 cage (fundamental train) frequency
//! BPFO = Z · FTF = Z f_s/2 (1 − γ)     rollers passing a point of the outer race
//! BPFI = Z f_s/2 (1 + γ)               rollers passing a point of the inner race
//! BSF  = d_m/(2D) f_s (1 − γ²)         roller spin frequency relative to the cage
//! ```
//!
//! BPFO + BPFI = Z f_s exactly. A defect on a roller strikes the inner and the outer race once
//! each per spin revolution, so the roller defect's impact rate is **2·BSF** (Randall & Antoni
//! 2011, §2.1); BSF itself shows when the two impacts differ in strength (they do: the races
//! have opposite curvature), so both BSF and 2·BSF are reported — 2·BSF is the roller-defect
//! line, [`FaultFrequencies::roller_defect`]. For a tapered roller bearing D is the mean roller
//! diameter and α the (outer raceway) contact angle, the usual approximation. Real bearings
//! slip by 1–2 %, so measured lines sit a little below these values.
//!
//! In gearbox-sim bearings 1 and 2 sit on the pinion shaft (f_s = ω₁ / 2π) and 3 and 4 on the
//! wheel shaft (ω₂ = ω₁ z₁ / z₂); [`shaft_of_bearing`] says which.

use serde::Serialize;

/// The geometry that sets a bearing's kinematics (SI).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BearingGeometry {
    /// Number of rolling elements Z.
    pub rollers: usize,
    /// (Mean) roller diameter D, m.
    pub roller_diameter: f64,
    /// Pitch radius d_m / 2, m.
    pub pitch_radius: f64,
    /// Contact angle α, rad.
    pub contact_angle: f64,
}

/// The characteristic frequencies of one bearing at one shaft speed, Hz.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FaultFrequencies {
    /// Shaft (inner ring) frequency f_s, Hz.
    pub shaft_hz: f64,
    /// Fundamental train (cage) frequency, Hz.
    pub ftf_hz: f64,
    /// Ball (roller) pass frequency, outer race, Hz.
    pub bpfo_hz: f64,
    /// Ball (roller) pass frequency, inner race, Hz.
    pub bpfi_hz: f64,
    /// Ball (roller) spin frequency relative to the cage, Hz (a roller defect strikes at 2·BSF).
    pub bsf_hz: f64,
}

impl FaultFrequencies {
    /// The roller-defect impact rate 2·BSF, Hz (one impact on each race per spin revolution).
    pub fn roller_defect(&self) -> f64 {
        2.0 * self.bsf_hz
    }

    /// (name, Hz) of FTF, BPFO, BPFI, BSF, in that order.
    pub fn lines(&self) -> [(&'static str, f64); 4] {
        [
            ("FTF", self.ftf_hz),
            ("BPFO", self.bpfo_hz),
            ("BPFI", self.bpfi_hz),
            ("BSF", self.bsf_hz),
        ]
    }
}

impl BearingGeometry {
    /// The geometry from its four numbers: `rollers` Z, `roller_diameter` D (m), `pitch_radius`
    /// d_m/2 (m), `contact_angle` α (rad).
    pub fn new(
        rollers: usize,
        roller_diameter: f64,
        pitch_radius: f64,
        contact_angle: f64,
    ) -> Self {
        Self {
            rollers,
            roller_diameter,
            pitch_radius,
            contact_angle,
        }
    }

    /// Whether the geometry is physical: Z ≥ 1, 0 < D < d_m, |α| < 90°, all finite.
    pub fn is_valid(&self) -> bool {
        let d_m = 2.0 * self.pitch_radius;
        self.rollers >= 1
            && self.roller_diameter.is_finite()
            && d_m.is_finite()
            && self.roller_diameter > 0.0
            && self.roller_diameter < d_m
            && self.contact_angle.is_finite()
            && self.contact_angle.abs() < 0.5 * std::f64::consts::PI
    }

    /// γ = (D / d_m) cos α, dimensionless.
    pub fn gamma(&self) -> f64 {
        self.roller_diameter / (2.0 * self.pitch_radius) * self.contact_angle.cos()
    }

    /// FTF / f_s = ½ (1 − γ): the cage-to-shaft speed ratio.
    pub fn cage_ratio(&self) -> f64 {
        0.5 * (1.0 - self.gamma())
    }

    /// The characteristic frequencies at shaft frequency `shaft_hz` (Hz, inner ring rotating,
    /// outer ring fixed, no slip).
    pub fn frequencies(&self, shaft_hz: f64) -> FaultFrequencies {
        let g = self.gamma();
        let z = self.rollers as f64;
        let ftf = 0.5 * shaft_hz * (1.0 - g);
        FaultFrequencies {
            shaft_hz,
            ftf_hz: ftf,
            bpfo_hz: z * ftf,
            bpfi_hz: 0.5 * z * shaft_hz * (1.0 + g),
            bsf_hz: self.pitch_radius / self.roller_diameter * shaft_hz * (1.0 - g * g),
        }
    }
}

/// The shaft bearing `n` (1…4) sits on: 0 = pinion (bearings 1, 2), 1 = wheel (3, 4).
pub fn shaft_of_bearing(n: usize) -> usize {
    usize::from(n >= 3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_numbers_by_hand() {
        // Z = 10, D = 10 mm, d_m = 50 mm, α = 0, f_s = 10 Hz: γ = 0.2, so by hand
        // FTF = 5 × 0.8 = 4 Hz, BPFO = 40 Hz, BPFI = 10 × 5 × 1.2 = 60 Hz,
        // BSF = 50/20 × 10 × (1 − 0.04) = 24 Hz, roller defect 48 Hz.
        let b = BearingGeometry::new(10, 0.010, 0.025, 0.0);
        assert!(b.is_valid());
        let f = b.frequencies(10.0);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12 * b.abs().max(1.0);
        assert!(close(f.ftf_hz, 4.0), "{f:?}");
        assert!(close(f.bpfo_hz, 40.0), "{f:?}");
        assert!(close(f.bpfi_hz, 60.0), "{f:?}");
        assert!(close(f.bsf_hz, 24.0), "{f:?}");
        assert!(close(f.roller_defect(), 48.0), "{f:?}");
    }

    #[test]
    fn default_bearings_against_the_textbook_formulas() {
        // The default pinion bearing (30206 size: Z = 15, D = 7.5 mm, d_m = 46 mm, α = 14°)
        // at 5818 r/min = 96.9667 Hz, worked by hand: cos 14° = 0.970296, γ = 7.5/46 × 0.970296
        // = 0.158200; FTF = 48.4833 × 0.841800 = 40.8133 Hz; BPFO = 15 × FTF = 612.199 Hz;
        // BPFI = 15 × 48.4833 × 1.158200 = 842.301 Hz; BSF = 46/15 × 96.9667 × (1 − 0.0250274)
        // = 289.922 Hz. Tolerance 1e-5 relative (the hand figures carry 6 digits).
        let f1 = 5818.0 / 60.0;
        let p = BearingGeometry::new(15, 7.5e-3, 23.0e-3, 14f64.to_radians());
        let f = p.frequencies(f1);
        let rel = |a: f64, b: f64| ((a - b) / b).abs();
        assert!(rel(f.ftf_hz, 40.8133) < 1e-5, "{f:?}");
        assert!(rel(f.bpfo_hz, 612.199) < 1e-5, "{f:?}");
        assert!(rel(f.bpfi_hz, 842.301) < 1e-5, "{f:?}");
        assert!(rel(f.bsf_hz, 289.922) < 1e-5, "{f:?}");
        // The wheel bearing (30212: Z = 17, D = 13 mm, d_m = 85 mm, α = 15°) on the wheel
        // shaft, ω₂ = ω₁ × 24/48 = 48.4833 Hz: γ = 13/85 × 0.965926 = 0.147730, FTF = 20.6604 Hz,
        // BPFO = 351.228 Hz, BPFI = 472.989 Hz, BSF = 85/26 × 48.4833 × 0.978176 = 155.044 Hz.
        let w = BearingGeometry::new(17, 13.0e-3, 42.5e-3, 15f64.to_radians());
        let f = w.frequencies(f1 * 24.0 / 48.0);
        assert!(rel(f.ftf_hz, 20.6604) < 1e-5, "{f:?}");
        assert!(rel(f.bpfo_hz, 351.228) < 1e-5, "{f:?}");
        assert!(rel(f.bpfi_hz, 472.989) < 1e-5, "{f:?}");
        assert!(rel(f.bsf_hz, 155.044) < 1e-5, "{f:?}");
        // BPFO + BPFI = Z f_s exactly (to rounding).
        assert!((f.bpfo_hz + f.bpfi_hz - 17.0 * f.shaft_hz).abs() < 1e-10);
        assert_eq!(
            (
                shaft_of_bearing(1),
                shaft_of_bearing(2),
                shaft_of_bearing(3),
                shaft_of_bearing(4)
            ),
            (0, 0, 1, 1)
        );
    }

    #[test]
    fn cage_ratio_is_the_dynamics_cage_speed_ratio() {
        // FTF / f_s must be the cage speed the roller-by-roller bearing model turns its cage at
        // (dynamics::bearing::cage_speed_ratio), for both default bearing sizes; bit for bit
        // up to one rounding of the different operation order.
        // The default bearing sizes (dynamics::fixtures, held equal to params/default.yaml by
        // a config test): the core's tests never import config.
        for b in &crate::dynamics::fixtures::bearings() {
            let g = BearingGeometry::new(
                b.rollers,
                b.roller_diameter,
                b.pitch_radius,
                b.contact_angle,
            );
            let r = crate::dynamics::bearing::cage_speed_ratio(b);
            assert!(
                (g.cage_ratio() - r).abs() < 1e-15,
                "{} vs {r}",
                g.cage_ratio()
            );
            let f = g.frequencies(100.0);
            assert!((f.ftf_hz / 100.0 - r).abs() < 1e-15);
        }
        assert!(!BearingGeometry::new(10, 0.05, 0.025, 0.0).is_valid());
        assert!(!BearingGeometry::new(0, 0.01, 0.025, 0.0).is_valid());
    }
}
