//! Linear modes of the 24-DOF model about its static equilibrium under load.
//!
//! The model is linearised numerically (central differences of the equations of motion, so
//! the bearings' Hertzian stiffness at their loaded deflection and the engaged mesh stiffness
//! are what they are in the model, not a separate estimate): stiffness K = −M ∂a/∂q and
//! damping C = −M ∂a/∂q̇ with the diagonal mass matrix M of the model. The undamped modes
//! solve K φ = ω² M φ (K symmetrised; its relative asymmetry is reported), each with its modal
//! damping ratio φᵀCφ / 2ω (mass-normalised φ, the classical-damping approximation), the
//! share of its strain energy stored in the mesh spring, k_m (∂x_n/∂q · φ)² / ω², and the
//! kinetic-energy share of every DOF.
//!
//! The mesh-energy share is what says which modes the mesh excitation (TVMS, static and wear
//! TE) drives and which the backlash nonlinearity acts on: the resonances of the mesh
//! frequency f_m and its harmonics with these modes place the speeds where a gear pair
//! responds most (Kahraman & Singh 1990; Parker et al. 2000).

use nalgebra::{DMatrix, SymmetricEigen};

use super::dof::{Dof, N_DOF, N_STATE};
use super::simulator::Simulation;

/// One undamped mode.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// Natural frequency, Hz.
    pub frequency_hz: f64,
    /// Modal damping ratio (classical approximation), 1.
    pub damping_ratio: f64,
    /// Share of the mode's strain energy in the mesh spring, 0–1.
    pub mesh_energy: f64,
    /// Kinetic-energy share of each DOF (sums to 1), in [`Dof::ALL`] order.
    pub kinetic_energy: [f64; N_DOF],
    /// Mass-normalised shape φ (m or rad per √kg·m²), in [`Dof::ALL`] order.
    pub shape: [f64; N_DOF],
}

impl Mode {
    /// The DOFs holding the largest kinetic-energy shares, largest first, down to `min_share`
    /// (at most `n`).
    pub fn dominant_dofs(&self, n: usize, min_share: f64) -> Vec<(Dof, f64)> {
        let mut v: Vec<(Dof, f64)> = Dof::ALL
            .iter()
            .map(|&d| (d, self.kinetic_energy[d.pos()]))
            .filter(|&(_, s)| s >= min_share)
            .collect();
        v.sort_by(|a, b| b.1.total_cmp(&a.1));
        v.truncate(n);
        v
    }
}

/// The modes of a linearisation, lowest first.
#[derive(Debug, Clone, PartialEq)]
pub struct Modes {
    pub modes: Vec<Mode>,
    /// ‖K − Kᵀ‖ / ‖K‖ (Frobenius) before symmetrisation: how far the linearised forces are
    /// from conservative (friction, if on, and the rotating-roller snapshot make it non-zero).
    pub stiffness_asymmetry: f64,
    /// Engaged mesh stiffness at the linearisation point, N/m.
    pub mesh_stiffness: f64,
    /// Mesh displacement x_n at the equilibrium, m.
    pub mesh_deflection: f64,
    /// Residual of the equilibrium, largest |acceleration| over the DOFs, m/s² or rad/s².
    pub equilibrium_residual: f64,
}

impl Modes {
    /// The mode storing the largest share of its strain energy in the mesh.
    pub fn mesh_mode(&self) -> Option<&Mode> {
        self.modes
            .iter()
            .max_by(|a, b| a.mesh_energy.total_cmp(&b.mesh_energy))
    }

    /// The highest natural frequency, Hz (sets the explicit step's stability: RK4 needs
    /// |ω h| < 2√2 ≈ 2.83 for an undamped mode).
    pub fn highest_frequency(&self) -> f64 {
        self.modes.last().map_or(0.0, |m| m.frequency_hz)
    }
}

/// Errors of the modal analysis.
#[derive(Debug, thiserror::Error)]
pub enum ModesError {
    #[error("static equilibrium not found: largest acceleration {residual:.3e} after {iterations} Newton iterations")]
    NoEquilibrium { residual: f64, iterations: usize },
    #[error("the linearised stiffness is not positive definite (eigenvalue {value:.3e}): the equilibrium is not a stable loaded contact (load near zero, teeth or rollers at the edge of contact, or the speed regulation off)")]
    NotPositive { value: f64 },
}

/// Finite-difference steps: translations (m) and rotations (rad).
fn perturbation(d: usize) -> f64 {
    match d % 6 {
        3..=5 if d >= 12 => 1e-8,
        _ => 1e-9,
    }
}

/// ∂a/∂y for the 24 positions (`offset` 0) or the 24 velocities (`offset` N_DOF), central
/// differences, as a 24 × 24 matrix.
fn jacobian(sim: &Simulation, y: &[f64; N_STATE], offset: usize) -> DMatrix<f64> {
    let mut j = DMatrix::zeros(N_DOF, N_DOF);
    for c in 0..N_DOF {
        let d = perturbation(c) * if offset == 0 { 1.0 } else { 1e3 };
        let (mut yp, mut ym) = (*y, *y);
        yp[offset + c] += d;
        ym[offset + c] -= d;
        let (ap, am) = (sim.accelerations_at(&yp), sim.accelerations_at(&ym));
        for r in 0..N_DOF {
            j[(r, c)] = (ap[r] - am[r]) / (2.0 * d);
        }
    }
    j
}

/// Moves the simulation's state to the static equilibrium at its current time (velocities
/// zero) by Newton iterations on the numerically linearised forces; returns the residual.
pub fn settle_static(sim: &mut Simulation) -> Result<f64, ModesError> {
    const ITERATIONS: usize = 40;
    let mut y = *sim.state();
    y[N_DOF..].fill(0.0);
    // NaN-propagating: a non-finite acceleration is never "converged".
    let residual = |a: &[f64; N_DOF]| {
        a.iter().fold(0.0_f64, |m, v| {
            if v.is_finite() {
                m.max(v.abs())
            } else {
                f64::NAN
            }
        })
    };
    for _ in 0..ITERATIONS {
        let a = sim.accelerations_at(&y);
        let r = residual(&a);
        if r.is_nan() {
            break;
        }
        if r < 1e-6 {
            sim.set_state(y);
            return Ok(r);
        }
        let j = jacobian(sim, &y, 0);
        let rhs = -nalgebra::DVector::from_column_slice(&a);
        let Some(dq) = j.lu().solve(&rhs) else {
            break;
        };
        for (k, v) in dq.iter().enumerate() {
            y[k] += v;
        }
    }
    let r = residual(&sim.accelerations_at(&y));
    Err(ModesError::NoEquilibrium {
        residual: r,
        iterations: ITERATIONS,
    })
}

/// The modes of the simulation's model, linearised at its current state (call
/// [`settle_static`] first for the loaded equilibrium).
pub fn modes(sim: &Simulation) -> Result<Modes, ModesError> {
    let y = *sim.state();
    let mass = sim.model().mass_diagonal();
    let jq = jacobian(sim, &y, 0);
    let jv = jacobian(sim, &y, N_DOF);
    let k = DMatrix::from_fn(N_DOF, N_DOF, |r, c| -mass[r] * jq[(r, c)]);
    let c = DMatrix::from_fn(N_DOF, N_DOF, |r, cc| -mass[r] * jv[(r, cc)]);
    let stiffness_asymmetry = (&k - k.transpose()).norm() / k.norm();
    let ks = (&k + k.transpose()) * 0.5;
    let isq: Vec<f64> = mass.iter().map(|m| 1.0 / m.sqrt()).collect();
    let a = DMatrix::from_fn(N_DOF, N_DOF, |r, cc| isq[r] * ks[(r, cc)] * isq[cc]);
    let eig = SymmetricEigen::new(a);
    let ms = sim.mesh_state();
    let grad = sim.model().mesh_gradient();
    let mut g = [0.0; N_DOF];
    for (gi, gr) in grad.iter().enumerate() {
        g[Dof::gear_x(gi)..Dof::gear_x(gi) + 6].copy_from_slice(gr);
    }
    let mut modes = Vec::with_capacity(N_DOF);
    for (i, &lambda) in eig.eigenvalues.iter().enumerate() {
        if lambda.is_nan() || lambda <= 0.0 {
            return Err(ModesError::NotPositive { value: lambda });
        }
        let omega = lambda.sqrt();
        let mut shape = [0.0; N_DOF];
        for (r, s) in shape.iter_mut().enumerate() {
            *s = eig.eigenvectors[(r, i)] * isq[r];
        }
        let mut kinetic_energy = [0.0; N_DOF];
        for r in 0..N_DOF {
            kinetic_energy[r] = mass[r] * shape[r] * shape[r];
        }
        let phi = nalgebra::DVector::from_column_slice(&shape);
        let damping_ratio = phi.dot(&(&c * &phi)) / (2.0 * omega);
        let gphi: f64 = g.iter().zip(&shape).map(|(a, b)| a * b).sum();
        modes.push(Mode {
            frequency_hz: omega / (2.0 * std::f64::consts::PI),
            damping_ratio,
            mesh_energy: ms.k_engaged * gphi * gphi / lambda,
            kinetic_energy,
            shape,
        });
    }
    modes.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    let equilibrium_residual = sim
        .accelerations_at(&y)
        .iter()
        .fold(0.0_f64, |m, v| m.max(v.abs()));
    Ok(Modes {
        modes,
        stiffness_asymmetry,
        mesh_stiffness: ms.k_engaged,
        mesh_deflection: ms.x_n,
        equilibrium_residual,
    })
}
