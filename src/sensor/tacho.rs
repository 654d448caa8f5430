//! A tachometer: pulse times of a shaft, `pulses_per_rev` per revolution.
//!
//! The shaft angle is the integral of its speed; a pulse is due each time the angle crosses a
//! multiple of 2π / pulses_per_rev. Within a step the angle is taken as linear in time, so the
//! pulse time is interpolated between the step's ends (exact for a constant speed).

use std::f64::consts::PI;

/// One shaft's tachometer.
#[derive(Debug, Clone, PartialEq)]
pub struct Tachometer {
    pulses_per_rev: u32,
    /// Angle since the last pulse, in pulse intervals (0 ≤ x < 1).
    fraction: f64,
}

impl Tachometer {
    /// A tachometer whose first pulse comes at angle 0 (t = 0).
    pub fn new(pulses_per_rev: u32) -> Self {
        Self {
            pulses_per_rev: pulses_per_rev.max(1),
            fraction: 1.0,
        }
    }

    /// Pulses per revolution.
    pub fn pulses_per_rev(&self) -> u32 {
        self.pulses_per_rev
    }

    /// Advances over a step from `t0` (s) of length `h` (s) in which the shaft turns by `angle`
    /// (rad, ≥ 0); pushes the pulse times that fall in (t0, t0 + h] into `out`
    /// (and the pulse at exactly t = 0 on the first call).
    pub fn advance(&mut self, t0: f64, h: f64, angle: f64, out: &mut Vec<f64>) {
        if self.fraction >= 1.0 {
            // The first pulse: at the start.
            out.push(t0);
            self.fraction = 0.0;
        }
        let per_pulse = 2.0 * PI / self.pulses_per_rev as f64;
        let turned = angle.max(0.0) / per_pulse;
        if turned <= 0.0 {
            return;
        }
        let mut next = 1.0 - self.fraction; // in pulse intervals from t0
        while next <= turned {
            out.push(t0 + h * next / turned);
            next += 1.0;
        }
        self.fraction = (self.fraction + turned).fract();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_speed_gives_evenly_spaced_pulses() {
        // 3000 r/min = 50 rev/s, 2 pulses per rev: a pulse every 10 ms, the first at t = 0.
        let mut t = Tachometer::new(2);
        let w = 3000.0 * 2.0 * PI / 60.0;
        let h = 3.3e-6;
        let mut out = Vec::new();
        for k in 0..60_000 {
            t.advance(k as f64 * h, h, w * h, &mut out);
        }
        assert_eq!(out.len(), 20); // 0.198 s: pulses at 0, 10, …, 190 ms
        for (i, p) in out.iter().enumerate() {
            assert!((p - i as f64 * 0.01).abs() < 1e-9, "{i}: {p}");
        }
    }
}
