//! The 24 degrees of freedom of the gear–rotor–bearing model and the layout of the state.
//!
//! | index | DOF | meaning |
//! |---|---|---|
//! | 0–2   | `B1X, B1Y, B1Z` | bearing 1 node (pinion shaft), m |
//! | 3–5   | `B2X, B2Y, B2Z` | bearing 2 node (pinion shaft), m |
//! | 6–8   | `B3X, B3Y, B3Z` | bearing 3 node (wheel shaft), m |
//! | 9–11  | `B4X, B4Y, B4Z` | bearing 4 node (wheel shaft), m |
//! | 12–17 | `G1X … G1RZ` | pinion: x, y, z (m), θx, θy, θz (rad) |
//! | 18–23 | `G2X … G2RZ` | wheel: x, y, z (m), θx, θy, θz (rad) |
//!
//! Frame: z along both (parallel) shaft axes, x and y in the transverse plane, one global
//! frame for all translations; the transverse line of action is n = (sin α_t, cos α_t), so the
//! centre line is along x. θz of each gear is its torsional vibration angle in its own sense of
//! rotation, measured from the nominal rotation (the integral of the nominal speed, see
//! [`super::model`]); θx, θy are small tilts.
//!
//! The state is `[f64; 48]`: the 24 displacements, then the 24 velocities in the same order
//! ([`Dof::pos`], [`Dof::vel`]).

/// Number of degrees of freedom.
pub const N_DOF: usize = 24;
/// Length of the first-order state vector (displacements then velocities).
pub const N_STATE: usize = 2 * N_DOF;

/// A degree of freedom of the model, by name.
#[allow(missing_docs)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(usize)]
pub enum Dof {
    B1X,
    B1Y,
    B1Z,
    B2X,
    B2Y,
    B2Z,
    B3X,
    B3Y,
    B3Z,
    B4X,
    B4Y,
    B4Z,
    G1X,
    G1Y,
    G1Z,
    G1RX,
    G1RY,
    G1RZ,
    G2X,
    G2Y,
    G2Z,
    G2RX,
    G2RY,
    G2RZ,
}

impl Dof {
    /// All DOFs in state order.
    pub const ALL: [Dof; N_DOF] = [
        Dof::B1X,
        Dof::B1Y,
        Dof::B1Z,
        Dof::B2X,
        Dof::B2Y,
        Dof::B2Z,
        Dof::B3X,
        Dof::B3Y,
        Dof::B3Z,
        Dof::B4X,
        Dof::B4Y,
        Dof::B4Z,
        Dof::G1X,
        Dof::G1Y,
        Dof::G1Z,
        Dof::G1RX,
        Dof::G1RY,
        Dof::G1RZ,
        Dof::G2X,
        Dof::G2Y,
        Dof::G2Z,
        Dof::G2RX,
        Dof::G2RY,
        Dof::G2RZ,
    ];

    /// Index of the displacement in the state (0..24).
    #[inline]
    pub const fn pos(self) -> usize {
        self as usize
    }

    /// Index of the velocity in the state (24..48).
    #[inline]
    pub const fn vel(self) -> usize {
        N_DOF + self as usize
    }

    /// The x DOF of bearing `b` (0..4); y and z follow it.
    #[inline]
    pub const fn bearing_x(b: usize) -> usize {
        3 * b
    }

    /// The x DOF of gear `g` (0 pinion, 1 wheel); y, z, θx, θy, θz follow it.
    #[inline]
    pub const fn gear_x(g: usize) -> usize {
        12 + 6 * g
    }

    /// Short name, e.g. `"G1RZ"`, and its unit.
    pub const fn name(self) -> &'static str {
        NAMES[self as usize]
    }

    /// SI unit of the displacement (`"m"` or `"rad"`).
    pub const fn unit(self) -> &'static str {
        match self {
            Dof::G1RX | Dof::G1RY | Dof::G1RZ | Dof::G2RX | Dof::G2RY | Dof::G2RZ => "rad",
            _ => "m",
        }
    }
}

const NAMES: [&str; N_DOF] = [
    "B1X", "B1Y", "B1Z", "B2X", "B2Y", "B2Z", "B3X", "B3Y", "B3Z", "B4X", "B4Y", "B4Z", "G1X",
    "G1Y", "G1Z", "G1RX", "G1RY", "G1RZ", "G2X", "G2Y", "G2Z", "G2RX", "G2RY", "G2RZ",
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_matches_indices() {
        for (i, d) in Dof::ALL.iter().enumerate() {
            assert_eq!(d.pos(), i);
            assert_eq!(d.vel(), N_DOF + i);
        }
        assert_eq!(Dof::bearing_x(3), Dof::B4X.pos());
        assert_eq!(Dof::gear_x(1), Dof::G2X.pos());
        assert_eq!(Dof::G1RZ.name(), "G1RZ");
        assert_eq!(Dof::G2RY.unit(), "rad");
    }
}
