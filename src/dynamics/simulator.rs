//! The simulation driver: model + mesh tables + RK4 + state + time + mesh phase + cage angles.
//!
//! The caller drives the loop ([`Simulation::advance`]) and reads what it needs between steps;
//! nothing allocates while stepping. Between steps the caller may swap in mesh tables of
//! another wear level ([`Simulation::set_tables`]) and command a new speed with a ramp rate
//! ([`Simulation::set_speed_target`]).
//!
//! # Speed and phase
//! The commanded pinion speed ω₁ moves toward its target at the ramp rate; within one RK4
//! step the commanded acceleration is constant, a = clamp((ω_target − ω₁)/h, ±rate), so ω₁
//! is linear in time inside the step and lands exactly on the target. The mesh phase is the
//! integral of z₁ω₁/2π and the cage angles the integrals of their cage speeds, both exact for
//! a linear speed ([`StepKinematics`]). The mesh phase is kept wrapped in [0, 1) and the cage
//! rotations advanced by a rotation recurrence (one `sin_cos` of the small step angle per
//! shaft and stage, renormalised every step). The friction columns of the tables are
//! re-evaluated ([`MeshTables::set_speed`]) between steps when the speed has moved by more
//! than 0.5 %.
//!
//! # Bearings with a defect: own cage, random slip
//! A bearing with a localized defect ([`Simulation::set_bearing_defects`]) gets its own cage
//! kinematics: cage angle θ_c, shaft angle θ_s and roller spin angle ψ = (ρ_o / r) θ_c
//! ([`crate::dynamics::bearing`]) at the three stage times, and its own cage rotation for the
//! cage frame. Its cage turns at ω_c (1 + s_n), s_n drawn anew at the start of each cage
//! revolution, independent and uniform on [−√3 σ, √3 σ] (zero mean, standard deviation σ,
//! [`CageSlip`]) from a seeded SplitMix64 stream per bearing, so the defect's impacts come at
//! the kinematic rate on average but not periodically: the random slip of real cages, ~1–2 %
//! (Antoni & Randall, J. Vib. Acoust. 124 (2002) 165–171; MSSP 17 (2003) 1193–1210; Randall &
//! Antoni, MSSP 25 (2011) 485–520). The slip lives here, in the kinematics, not in the roller
//! kernel. A healthy bearing's cage is its shaft's, without slip, exactly as before.

use std::f64::consts::PI;

use super::bearing::BearingDefect;
use super::dof::{Dof, N_DOF, N_STATE};
use super::model::{
    GearboxModel, GearboxParams, MeshExcitation, MeshState, ModelAt, StepKinematics, Switches,
};
use super::rk4::{OdeSystem, Rk4};
use crate::error::DynamicsError;
use crate::gear::mesh::MeshTables;

/// Relative speed change at which the friction columns are re-evaluated.
const FRICTION_SPEED_TOLERANCE: f64 = 0.005;

/// (sin, cos) of the cage rotation over τ = h/2 and h within a step, [stage][shaft].
type CageIncrements = [[(f64, f64); 2]; 2];

/// The random cage slip of the bearings with a defect (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CageSlip {
    /// Standard deviation σ of the relative cage-speed deviation s_n, dimensionless
    /// (0.01 = 1 %); 0 = the kinematic cage speed exactly. At most 0.05.
    pub rms: f64,
    /// Seed of the draws (bearing b uses its own stream of it).
    pub seed: u64,
}

impl Default for CageSlip {
    /// σ = 1 %, seed 1.
    fn default() -> Self {
        Self { rms: 0.01, seed: 1 }
    }
}

/// One step of SplitMix64 (Steele, Lea & Flood, OOPSLA 2014): a uniform u64.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The kinematics of a bearing with a defect (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
struct DefectCage {
    /// (cos, sin) of its cage angle.
    rot: (f64, f64),
    /// [θ_c, θ_s, ψ], rad, each in [0, 2π).
    angles: [f64; 3],
    /// Cage angle turned since the last slip draw, rad.
    turn: f64,
    /// The current slip s_n.
    slip: f64,
    /// Its SplitMix64 state.
    rng: u64,
    /// (ω, a, s_n, h) the increments were computed for, and (sin, cos) of the cage rotation
    /// over τ = h/2 and h.
    inc_key: (f64, f64, f64, f64),
    inc: [(f64, f64); 2],
}

impl DefectCage {
    fn draw(&mut self, rms: f64) {
        let u = (splitmix64(&mut self.rng) >> 11) as f64 * (1.0 / (1u64 << 53) as f64);
        self.slip = rms * 3f64.sqrt() * (2.0 * u - 1.0);
    }
}

/// Wraps an angle into [0, 2π) (one subtraction for the usual less-than-a-turn overshoot).
#[inline]
fn wrap_turn(a: f64) -> f64 {
    let t = 2.0 * PI;
    if (0.0..t).contains(&a) {
        return a;
    }
    if (t..2.0 * t).contains(&a) {
        return a - t;
    }
    let w = a - t * (a / t).floor();
    if w >= t {
        0.0
    } else {
        w
    }
}

/// A running simulation of the 24-DOF model.
#[derive(Debug, Clone)]
pub struct Simulation {
    model: GearboxModel,
    tables: MeshTables,
    k_mean: f64,
    rk: Rk4<N_STATE>,
    y: [f64; N_STATE],
    steps: u64,
    h: f64,
    /// Time not counted by `steps * h` (after a step-size change), s.
    t_offset: f64,
    /// Mesh phase φ ∈ [0, 1), mesh periods.
    phase: f64,
    /// Whole mesh periods since t = 0 (entry count of the pair that entered last; see
    /// [`crate::gear::teeth`]).
    mesh_count: u64,
    omega: f64,
    omega_target: f64,
    ramp_rate: f64,
    /// (cos, sin) of each shaft's cage angle.
    cage: [(f64, f64); 2],
    /// The increments of [`Self::cage_increments`] for the (speed, acceleration, step) they
    /// were computed at: at a constant speed every step has the same, so the four `sin_cos`
    /// per step are computed once.
    cage_inc: ((f64, f64, f64), CageIncrements),
    /// The mesh excitation at the current time: the last step's final-stage one (its phase and
    /// rate are the current ones), `None` until a step has run or after the tables changed.
    excitation_now: Option<MeshExcitation>,
    /// Nominal shaft angles [pinion, wheel] ∫ω dt, rad, in [0, 2π).
    shaft_angle: [f64; 2],
    /// Own cage kinematics of the bearings with a defect.
    defect_cages: [Option<DefectCage>; 4],
    /// Their slip.
    slip: CageSlip,
}

fn mean_k(tables: &MeshTables) -> f64 {
    tables.k_m_stats().0
}

impl Simulation {
    /// A simulation at the parameters' speed, with all effects on.
    pub fn new(params: &GearboxParams, tables: MeshTables) -> Self {
        Self::with_switches(params, tables, Switches::default())
    }

    /// A simulation with chosen effects. The step is T_m / `steps_per_mesh_period` at the
    /// parameters' speed and stays fixed. The initial state is at rest in the nominal frame
    /// with the pinion turned so that x_n = b_h + F_n / k̄_m (the static mesh deflection):
    /// the lateral DOFs start at zero and settle within a few ms.
    pub fn with_switches(params: &GearboxParams, tables: MeshTables, switches: Switches) -> Self {
        let model = GearboxModel::new(params, switches);
        let h = model.nominal_step();
        let omega = model.nominal_speed;
        let mut sim = Self {
            k_mean: mean_k(&tables),
            tables,
            rk: Rk4::new(),
            y: [0.0; N_STATE],
            steps: 0,
            h,
            t_offset: 0.0,
            phase: 0.0,
            mesh_count: 0,
            omega,
            omega_target: omega,
            ramp_rate: f64::INFINITY,
            cage: [(1.0, 0.0); 2],
            cage_inc: ((f64::NAN, f64::NAN, f64::NAN), [[(0.0, 1.0); 2]; 2]),
            excitation_now: None,
            shaft_angle: [0.0; 2],
            defect_cages: [None; 4],
            slip: CageSlip::default(),
            model,
        };
        if (sim.tables.speed() - omega).abs() > FRICTION_SPEED_TOLERANCE * omega {
            sim.tables.set_speed(omega);
        }
        sim.reset_to_static_guess();
        sim
    }

    /// Puts the state at rest with the static mesh deflection in θ₁z (see [`Self::new`]).
    pub fn reset_to_static_guess(&mut self) {
        self.y = [0.0; N_STATE];
        let m = &self.model;
        let sw = m.switches;
        let mut target = m.static_mesh_force() / self.k_mean;
        if sw.backlash {
            target += m.backlash;
        }
        let ms = m.mesh_state(&self.tables, self.k_mean, &self.y, self.table_phase(), 0.0);
        // x_n = R_b1 cos β_b θ₁z − e − e_wear.
        target += ms.e + ms.e_wear;
        self.y[Dof::G1RZ.pos()] = target / (m.gears[0].r_base * m.cos_bb);
    }

    /// The model constants.
    pub fn model(&self) -> &GearboxModel {
        &self.model
    }

    /// The mesh tables in use.
    pub fn tables(&self) -> &MeshTables {
        &self.tables
    }

    /// Swaps in mesh tables of another wear level (takes effect at the next step); returns the
    /// old ones. The friction columns are brought to the current speed.
    pub fn set_tables(&mut self, mut tables: MeshTables) -> MeshTables {
        if (tables.speed() - self.omega).abs() > FRICTION_SPEED_TOLERANCE * self.omega {
            tables.set_speed(self.omega);
        }
        self.k_mean = mean_k(&tables);
        self.excitation_now = None;
        std::mem::replace(&mut self.tables, tables)
    }

    /// Commands the pinion speed `target` (rad/s, > 0) reached at `ramp_rate` (rad/s², > 0;
    /// `f64::INFINITY` jumps within one step).
    pub fn set_speed_target(&mut self, target: f64, ramp_rate: f64) -> Result<(), DynamicsError> {
        if !(target.is_finite() && target > 0.0) {
            return Err(DynamicsError::InvalidCommand {
                name: "target",
                value: target,
                reason: "must be a finite positive speed in rad/s",
            });
        }
        if ramp_rate.is_nan() || ramp_rate <= 0.0 {
            return Err(DynamicsError::InvalidCommand {
                name: "ramp_rate",
                value: ramp_rate,
                reason: "must be a positive rate in rad/s^2",
            });
        }
        self.omega_target = target;
        self.ramp_rate = ramp_rate;
        Ok(())
    }

    /// Changes the torque on the pinion shaft T₁ (N·m, finite, > 0) between steps; the
    /// nominal load on the wheel follows as T₁ z₂/z₁ (the speed regulation takes up the rest).
    pub fn set_load_torque(&mut self, torque: f64) -> Result<(), DynamicsError> {
        if !(torque.is_finite() && torque > 0.0) {
            return Err(DynamicsError::InvalidCommand {
                name: "torque",
                value: torque,
                reason: "must be a finite positive torque in N·m",
            });
        }
        self.model.torque_in = torque;
        self.model.torque_load = torque / self.model.ratio;
        Ok(())
    }

    /// The commanded pinion speed the ramp is heading for, rad/s.
    pub fn pinion_speed_target(&self) -> f64 {
        self.omega_target
    }

    /// The RK4 step h, s.
    pub fn step_size(&self) -> f64 {
        self.h
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.t_offset + self.steps as f64 * self.h
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Commanded pinion speed ω₁, rad/s.
    pub fn pinion_speed(&self) -> f64 {
        self.omega
    }

    /// Actual pinion speed ω₁ + θ̇₁z, rad/s.
    pub fn pinion_speed_actual(&self) -> f64 {
        self.omega + self.y[Dof::G1RZ.vel()]
    }

    /// Mesh phase φ ∈ [0, 1), mesh periods.
    pub fn mesh_phase(&self) -> f64 {
        self.phase
    }

    /// Whole mesh periods since t = 0.
    pub fn mesh_count(&self) -> u64 {
        self.mesh_count
    }

    /// The phase the tables are sampled at, mesh periods: φ, plus the mesh count within the
    /// hunting period when they carry per-tooth state.
    fn table_phase(&self) -> f64 {
        match self.tables.hunting_period() as u64 {
            1 => self.phase,
            h => (self.mesh_count % h) as f64 + self.phase,
        }
    }

    /// Cage angles [pinion-shaft bearings, wheel-shaft bearings] in [−π, π], rad.
    pub fn cage_angles(&self) -> [f64; 2] {
        [
            self.cage[0].1.atan2(self.cage[0].0),
            self.cage[1].1.atan2(self.cage[1].0),
        ]
    }

    /// The whole state: displacements then velocities ([`Dof::pos`], [`Dof::vel`]).
    pub fn state(&self) -> &[f64; N_STATE] {
        &self.y
    }

    /// Replaces the state (e.g. a perturbed start); not checked.
    pub fn set_state(&mut self, y: [f64; N_STATE]) {
        self.y = y;
    }

    /// Displacement of a DOF, m or rad.
    pub fn displacement(&self, d: Dof) -> f64 {
        self.y[d.pos()]
    }

    /// Velocity of a DOF, m/s or rad/s.
    pub fn velocity(&self, d: Dof) -> f64 {
        self.y[d.vel()]
    }

    /// Puts localized defects on the bearings (replacing any before; an empty list heals
    /// them), between steps: takes effect at the next step, with no jump in the state. A
    /// bearing that gets its first defect starts its own cage at its shaft's cage angle, and
    /// its roller spin angle ψ at 0 (a roller defect's `angle` is its spin phase at that
    /// moment); one that already had a defect keeps its cage and its slip stream; the slip's
    /// σ applies from the next draw, a new seed only to bearings that get their first defect.
    /// Refused (nothing changed): what [`crate::dynamics::bearing::BearingSet::with_defects`]
    /// refuses, and σ outside [0, 0.05].
    pub fn set_bearing_defects(
        &mut self,
        defects: &[BearingDefect],
        slip: CageSlip,
    ) -> Result<(), DynamicsError> {
        if !(slip.rms.is_finite() && (0.0..=0.05).contains(&slip.rms)) {
            return Err(DynamicsError::InvalidDefect {
                name: "slip",
                value: slip.rms,
                reason: "the cage slip's standard deviation must be in [0, 0.05]",
            });
        }
        let set = self.model.bearings.clone().with_defects(defects)?;
        self.slip = slip;
        for b in 0..4 {
            if !set.has_defect(b) {
                self.defect_cages[b] = None;
            } else if self.defect_cages[b].is_none() {
                let rot = self.cage[b / 2];
                let mut dc = DefectCage {
                    rot,
                    angles: [wrap_turn(rot.1.atan2(rot.0)), self.shaft_angle[b / 2], 0.0],
                    turn: 0.0,
                    slip: 0.0,
                    rng: slip
                        .seed
                        .wrapping_add((b as u64 + 1).wrapping_mul(0xD1B5_4A32_D192_ED03)),
                    inc_key: (f64::NAN, f64::NAN, f64::NAN, f64::NAN),
                    inc: [(0.0, 1.0); 2],
                };
                dc.draw(slip.rms);
                self.defect_cages[b] = Some(dc);
            }
        }
        self.model.bearings = set;
        Ok(())
    }

    /// [θ_c, θ_s, ψ] of bearing b (0..3), rad in [0, 2π), if it has a defect (its own cage,
    /// module docs), and its current slip s_n.
    pub fn defect_kinematics(&self, b: usize) -> Option<([f64; 3], f64)> {
        self.defect_cages[b].map(|d| (d.angles, d.slip))
    }

    /// Angle increments of bearing b's [θ_c, θ_s, ψ] over τ (s) from the step's start.
    fn defect_increments(&self, b: usize, slip: f64, accel: f64, tau: f64) -> [f64; 3] {
        let m = &self.model;
        let shaft = if b < 2 { 1.0 } else { m.ratio };
        let turned = tau * (self.omega + 0.5 * accel * tau);
        let dc = m.cage_per_pinion_angle[b / 2] * (1.0 + slip) * turned;
        [dc, shaft * turned, m.spin_per_cage[b / 2] * dc]
    }

    /// (sin, cos) of bearing b's cage rotation over τ = h/2 and h.
    fn defect_rotations(&self, b: usize, slip: f64, accel: f64) -> [(f64, f64); 2] {
        let h = self.h;
        [0.5 * h, h].map(|tau| self.defect_increments(b, slip, accel, tau)[0].sin_cos())
    }

    /// (sin, cos) of the cage rotation over τ = h/2 and h, [stage][shaft], for the current
    /// speed, step and commanded acceleration `accel`.
    fn cage_increments(&self, accel: f64) -> CageIncrements {
        let h = self.h;
        let mut inc = [[(0.0, 1.0); 2]; 2];
        for (s, &kappa) in self.model.cage_per_pinion_angle.iter().enumerate() {
            for (stage, tau) in [(0, 0.5 * h), (1, h)] {
                let d = kappa * tau * (self.omega + 0.5 * accel * tau);
                inc[stage][s] = d.sin_cos();
            }
        }
        inc
    }

    /// [`Self::cage_increments`], from the cache when it holds this step's.
    fn increments(&self, accel: f64) -> CageIncrements {
        if self.cage_inc.0 == (self.omega, accel, self.h) {
            self.cage_inc.1
        } else {
            self.cage_increments(accel)
        }
    }

    /// The step's kinematics; `with_stages`: also the mesh excitation at the three stage
    /// times (needed by the right-hand side, not by [`ModelAt::mesh_state`]).
    fn kinematics(&self, accel: f64, with_stages: bool) -> StepKinematics {
        self.kinematics_and_shaft_cages(accel, with_stages).0
    }

    /// [`Self::kinematics`] and the shafts' cage rotations (cos, sin) at the step's end.
    // Inlined so that the ~1.2 kB of kinematics are built where the step uses them, not copied.
    #[inline(always)]
    fn kinematics_and_shaft_cages(
        &self,
        accel: f64,
        with_stages: bool,
    ) -> (StepKinematics, [(f64, f64); 2]) {
        let h = self.h;
        let phase0 = self.table_phase();
        let mut shaft_cage = [[(1.0, 0.0); 2]; 3];
        let cage = &mut shaft_cage;
        for (s, rot0) in self.cage.iter().enumerate() {
            let (c0, s0) = *rot0;
            cage[0][s] = (c0, s0);
            if self.model.switches.cage_rotation {
                let inc = self.increments(accel);
                for stage in 1..3 {
                    let (sd, cd) = inc[stage - 1][s];
                    cage[stage][s] = (c0 * cd - s0 * sd, s0 * cd + c0 * sd);
                }
            } else {
                cage[1][s] = (c0, s0);
                cage[2][s] = (c0, s0);
            }
        }
        let mut cage = [[(1.0, 0.0); 4]; 3];
        let mut angles = [[[0.0; 3]; 4]; 3];
        for (stage, c) in cage.iter_mut().enumerate() {
            for (b, cb) in c.iter_mut().enumerate() {
                *cb = shaft_cage[stage][b / 2];
            }
        }
        for (b, dc) in self.defect_cages.iter().enumerate() {
            let Some(dc) = dc else { continue };
            let (c0, s0) = dc.rot;
            cage[0][b] = dc.rot;
            for a in &mut angles {
                a[b] = dc.angles;
            }
            if self.model.switches.cage_rotation {
                let inc = if dc.inc_key == (self.omega, accel, dc.slip, h) {
                    dc.inc
                } else {
                    self.defect_rotations(b, dc.slip, accel)
                };
                for stage in 1..3 {
                    let (sd, cd) = inc[stage - 1];
                    cage[stage][b] = (c0 * cd - s0 * sd, s0 * cd + c0 * sd);
                    let tau = 0.5 * h * stage as f64;
                    let d = self.defect_increments(b, dc.slip, accel, tau);
                    for k in 0..3 {
                        angles[stage][b][k] += d[k];
                    }
                }
            } else {
                cage[1][b] = dc.rot;
                cage[2][b] = dc.rot;
            }
        }
        let mut kin = StepKinematics {
            t0: self.time(),
            h,
            phase0,
            omega0: self.omega,
            accel,
            cage,
            angles,
            k_mean: self.k_mean,
            c_mesh: self.model.mesh_damping(self.k_mean),
            stages: [MeshExcitation::default(); 3],
        };
        if with_stages {
            let zf = self.model.z1 / (2.0 * PI);
            for (stage, tau) in [0.0, 0.5 * h, h].into_iter().enumerate() {
                kin.stages[stage] = match (stage, &self.excitation_now) {
                    // The last step's final stage is this one's first: the same instant.
                    (0, Some(now)) => *now,
                    _ => {
                        let phase = phase0 + zf * tau * (self.omega + 0.5 * accel * tau);
                        let rate = zf * (self.omega + accel * tau);
                        self.model.mesh_excitation(&self.tables, phase, rate)
                    }
                };
            }
        }
        (kin, shaft_cage[2])
    }

    /// The ODE system at the current step (constant commanded speed), e.g. to evaluate the
    /// right-hand side directly.
    pub fn model_at(&self) -> ModelAt<'_> {
        self.view(0.0, true)
    }

    fn view(&self, accel: f64, with_stages: bool) -> ModelAt<'_> {
        ModelAt {
            model: &self.model,
            tables: &self.tables,
            kin: self.kinematics(accel, with_stages),
        }
    }

    /// One RK4 step. On a non-finite result the state is left at the last finite one and the
    /// error names the time and the first offending DOF.
    pub fn step(&mut self) -> Result<(), DynamicsError> {
        let h = self.h;
        let accel = if self.omega == self.omega_target {
            0.0
        } else {
            ((self.omega_target - self.omega) / h).clamp(-self.ramp_rate, self.ramp_rate)
        };
        if self.cage_inc.0 != (self.omega, accel, h) {
            self.cage_inc = ((self.omega, accel, h), self.cage_increments(accel));
        }
        for b in 0..4 {
            if let Some(dc) = self.defect_cages[b] {
                if dc.inc_key != (self.omega, accel, dc.slip, h) {
                    let inc = self.defect_rotations(b, dc.slip, accel);
                    if let Some(dc) = &mut self.defect_cages[b] {
                        dc.inc_key = (self.omega, accel, dc.slip, h);
                        dc.inc = inc;
                    }
                }
            }
        }
        let (kin, shaft_end) = self.kinematics_and_shaft_cages(accel, true);
        let sys = ModelAt {
            model: &self.model,
            tables: &self.tables,
            kin,
        };
        let kin = &sys.kin;
        let mut y = self.y;
        self.rk.step(&sys, kin.t0, &mut y, h);
        if let Some(i) = y.iter().position(|v| !v.is_finite()) {
            return Err(DynamicsError::NonFinite {
                time: self.time() + h,
                dof: Dof::ALL[i % N_DOF].name(),
                quantity: if i < N_DOF {
                    "displacement"
                } else {
                    "velocity"
                },
                value: y[i],
            });
        }
        self.y = y;
        self.steps += 1;
        self.excitation_now = Some(kin.stages[2]);
        let zf = self.model.z1 / (2.0 * PI);
        self.phase += zf * h * (self.omega + 0.5 * accel * h);
        let whole = self.phase.floor();
        self.phase -= whole;
        self.mesh_count += whole as u64;
        let turned = h * (self.omega + 0.5 * accel * h);
        self.shaft_angle = [
            wrap_turn(self.shaft_angle[0] + turned),
            wrap_turn(self.shaft_angle[1] + self.model.ratio * turned),
        ];
        for b in 0..4 {
            let Some(dc) = self.defect_cages[b] else {
                continue;
            };
            let mut dc = dc;
            let (c, sn) = kin.cage[2][b];
            let g = 1.5 - 0.5 * (c * c + sn * sn);
            dc.rot = (c * g, sn * g);
            if self.model.switches.cage_rotation {
                let end = kin.angles[2][b];
                dc.turn += end[0] - dc.angles[0];
                dc.angles = end.map(wrap_turn);
                if dc.turn >= 2.0 * PI {
                    dc.turn -= 2.0 * PI;
                    dc.draw(self.slip.rms);
                }
            }
            self.defect_cages[b] = Some(dc);
        }
        self.omega = if accel == 0.0 {
            self.omega
        } else if (self.omega_target - self.omega).abs() <= self.ramp_rate * h {
            self.omega_target
        } else {
            self.omega + accel * h
        };
        for (s, rot) in self.cage.iter_mut().enumerate() {
            let (c, sn) = shaft_end[s];
            // Renormalise the recurrence (first-order Newton step toward |r| = 1).
            let g = 1.5 - 0.5 * (c * c + sn * sn);
            *rot = (c * g, sn * g);
        }
        if (self.tables.speed() - self.omega).abs() > FRICTION_SPEED_TOLERANCE * self.omega {
            self.tables.set_speed(self.omega);
            self.excitation_now = None;
        }
        Ok(())
    }

    /// Replaces the step h (s) between steps, e.g. so that it divides an output sample period
    /// (the telemetry does this). Must be positive and at most the nominal step (the accuracy
    /// the convergence test shows); the time keeps counting from the current step.
    pub fn set_step_size(&mut self, h: f64) -> Result<(), DynamicsError> {
        let nominal = self.model.nominal_step();
        if !(h.is_finite() && h > 0.0 && h <= nominal * (1.0 + 1e-9)) {
            return Err(DynamicsError::InvalidCommand {
                name: "step",
                value: h,
                reason:
                    "must be positive and not above the nominal step T_m / steps_per_mesh_period",
            });
        }
        self.t_offset += self.steps as f64 * self.h - self.steps as f64 * h;
        self.h = h;
        Ok(())
    }

    /// f(t, y) at the start of the last step (RK4's first stage): the accelerations of every
    /// DOF are its entries [N_DOF..], one step behind the current state, at no extra cost.
    pub fn last_step_derivative(&self) -> &[f64; N_STATE] {
        self.rk.last_derivative()
    }

    /// `n` steps; stops at the first error.
    pub fn advance(&mut self, n: usize) -> Result<(), DynamicsError> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// Accelerations of all DOFs at the current state, m/s² or rad/s² (one RHS evaluation; in
    /// the inertial sense: the nominal-frame acceleration plus the commanded ω̇ for θz).
    pub fn accelerations(&self) -> [f64; N_DOF] {
        self.accelerations_at(&self.y)
    }

    /// Accelerations of all DOFs at state `y` and the current time and step kinematics
    /// (one RHS evaluation), e.g. to linearise the model about a state.
    pub fn accelerations_at(&self, y: &[f64; N_STATE]) -> [f64; N_DOF] {
        let sys = self.view(0.0, true);
        let mut dy = [0.0; N_STATE];
        sys.rhs(self.time(), y, &mut dy);
        let mut a = [0.0; N_DOF];
        a.copy_from_slice(&dy[N_DOF..]);
        a
    }

    /// Acceleration of one DOF (one RHS evaluation; prefer [`Self::accelerations`] for many).
    pub fn acceleration(&self, d: Dof) -> f64 {
        self.accelerations()[d.pos()]
    }

    /// Mesh quantities at the current state: x_n, ẋ_n, F_m, k_m, e, e_wear. Uses the
    /// excitation the last step computed for its end (the current time) when it is valid.
    pub fn mesh_state(&self) -> MeshState {
        match &self.excitation_now {
            Some(ex) => self.model.mesh_state_at(
                &self.tables,
                ex,
                self.k_mean,
                self.model.mesh_damping(self.k_mean),
                &self.y,
            ),
            None => self.view(0.0, false).mesh_state(self.time(), &self.y),
        }
    }

    /// Dynamic mesh displacement x_n, m.
    pub fn mesh_displacement(&self) -> f64 {
        self.mesh_state().x_n
    }

    /// Dynamic mesh force F_m, N.
    pub fn mesh_force(&self) -> f64 {
        self.mesh_state().force
    }

    /// Mean stiffness of the tables in use, N/m.
    pub fn mean_mesh_stiffness(&self) -> f64 {
        self.k_mean
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::bearing::{fault_orders, DefectKind};
    use crate::dynamics::model::GearboxParams;
    use crate::gear::mesh::MeshModel;

    #[test]
    fn cages_follow_a_step_size_changed_between_steps() {
        // Reference: at a constant speed ω a cage turns κ ω t (κ: cage turns per pinion turn).
        // The per-step rotation is cached; a step size set after steps must not reuse the
        // old step's rotation (the healthy cages and a defective bearing's, without slip).
        let (mut sim, _) = sim();
        let d = BearingDefect {
            bearing: 0,
            kind: DefectKind::Outer,
            width: 1e-3,
            depth: 1e-4,
            angle: 0.0,
        };
        sim.set_bearing_defects(&[d], no_slip()).unwrap();
        let h = sim.step_size();
        sim.advance(100).unwrap();
        sim.set_step_size(0.5 * h).unwrap();
        sim.advance(200).unwrap();
        let turned = sim.pinion_speed() * sim.time();
        for (s, &kappa) in sim.model.cage_per_pinion_angle.iter().enumerate() {
            let (c, sn) = sim.cage[s];
            let (want_s, want_c) = (kappa * turned).sin_cos();
            assert!(
                (c - want_c).abs() < 1e-9 && (sn - want_s).abs() < 1e-9,
                "shaft {s}: ({c}, {sn}) vs ({want_c}, {want_s})"
            );
        }
        let dc = sim.defect_cages[0].expect("bearing 1 has its defect");
        let (want_s, want_c) = (sim.model.cage_per_pinion_angle[0] * turned).sin_cos();
        assert!(
            (dc.rot.0 - want_c).abs() < 1e-9 && (dc.rot.1 - want_s).abs() < 1e-9,
            "defect cage ({}, {}) vs ({want_c}, {want_s})",
            dc.rot.0,
            dc.rot.1
        );
    }

    #[test]
    fn a_steps_first_stage_excitation_is_the_last_steps_final_one() {
        // Reference: the excitation computed afresh at the current phase and speed. A step
        // takes its first stage's from the last step's final stage (the same instant); it
        // must agree to rounding after steps at a constant speed, during a speed ramp, after
        // the step size changes and after a table swap (which drops the kept one).
        let (mut sim, _) = sim();
        let zf = sim.model.z1 / (2.0 * PI);
        let check = |sim: &Simulation, when: &str| {
            let kept = sim
                .excitation_now
                .expect("a step keeps its final excitation");
            let fresh =
                sim.model
                    .mesh_excitation(&sim.tables, sim.table_phase(), zf * sim.pinion_speed());
            let close = |a: f64, b: f64, scale: f64| (a - b).abs() <= 1e-9 * scale;
            let k = fresh.sample.k_m.abs();
            assert!(close(kept.sample.k_m, fresh.sample.k_m, k), "{when}: k_m");
            let te = fresh.e.abs().max(fresh.e_wear.abs()).max(1e-9);
            assert!(
                close(kept.e, fresh.e, te),
                "{when}: e {} vs {}",
                kept.e,
                fresh.e
            );
            assert!(close(kept.e_wear, fresh.e_wear, te), "{when}: e_wear");
            let rate = fresh.e_dot.abs().max(1e-9);
            assert!(close(kept.e_dot, fresh.e_dot, rate), "{when}: e_dot");
            assert!(
                close(kept.sample.friction_force, fresh.sample.friction_force, 1.0),
                "{when}: friction"
            );
        };
        sim.advance(500).unwrap();
        check(&sim, "constant speed");
        let w = sim.pinion_speed();
        sim.set_speed_target(0.9 * w, 2000.0).unwrap();
        sim.advance(300).unwrap();
        assert!(sim.pinion_speed() < w, "the ramp is under way");
        check(&sim, "speed ramp");
        let h = sim.step_size();
        sim.set_step_size(0.5 * h).unwrap();
        sim.advance(77).unwrap();
        check(&sim, "halved step");
        let worn = MeshModel::new(&crate::gear::fixtures::mesh_params()).tables_for_wear(2e8);
        sim.set_tables(worn);
        assert!(
            sim.excitation_now.is_none(),
            "a table swap drops the kept excitation"
        );
        sim.step().unwrap();
        check(&sim, "after a table swap");
    }

    fn sim() -> (Simulation, GearboxParams) {
        let p = crate::dynamics::fixtures::gearbox_params();
        let tables = MeshModel::new(&crate::gear::fixtures::mesh_params()).tables_for_wear(0.0);
        (Simulation::new(&p, tables), p)
    }

    /// One impact: centroid time (s), peak force loss (N), bearing angles at the peak.
    struct Event {
        t: f64,
        peak: f64,
        angles: [f64; 3],
    }

    /// Steps `sim` and evaluates bearing b's kernel at a fixed housing-frame displacement
    /// `disp` along its kinematics, with and without its defects: each contiguous run of a
    /// force loss is one impact (one already under way at the start is dropped).
    fn impacts(sim: &mut Simulation, b: usize, disp: [f64; 3], steps: usize) -> Vec<Event> {
        let defective = sim.model().bearings.clone();
        let healthy = defective.clone().with_defects(&[]).unwrap();
        let mut events = Vec::new();
        let (mut sw, mut swt, mut peak, mut at) = (0.0, 0.0, 0.0, [0.0; 3]);
        let (mut fd, mut fh) = ([[0.0; 3]; 4], [[0.0; 3]; 4]);
        let mut partial = true;
        for _ in 0..steps {
            sim.step().unwrap();
            let (angles, _) = sim.defect_kinematics(b).unwrap();
            let (s, c) = angles[0].sin_cos();
            let mut cage = [[0.0; 3]; 4];
            cage[b] = [
                c * disp[0] + s * disp[1],
                -s * disp[0] + c * disp[1],
                disp[2],
            ];
            let mut all = [[0.0; 3]; 4];
            all[b] = angles;
            defective.forces(&cage, &all, &mut fd);
            healthy.forces(&cage, &all, &mut fh);
            let loss = (0..3)
                .map(|k| (fh[b][k] - fd[b][k]).powi(2))
                .sum::<f64>()
                .sqrt();
            if loss > 0.0 {
                sw += loss;
                swt += loss * sim.time();
                if loss > peak {
                    peak = loss;
                    at = angles;
                }
            } else {
                if sw > 0.0 && !partial {
                    events.push(Event {
                        t: swt / sw,
                        peak,
                        angles: at,
                    });
                }
                partial = false;
                (sw, swt, peak) = (0.0, 0.0, 0.0);
            }
        }
        events
    }

    fn intervals(ev: &[Event]) -> Vec<f64> {
        ev.windows(2).map(|w| w[1].t - w[0].t).collect()
    }

    /// Every roller loaded: the node 1.5 µm toward the load zone (1.5 µm cos α < the 2 µm
    /// preload deflection).
    fn static_load(sim: &Simulation, b: usize) -> [f64; 3] {
        let phi = sim.model().load_zone_angle(b);
        [1.5e-6 * phi.cos(), 1.5e-6 * phi.sin(), 0.0]
    }

    fn no_slip() -> CageSlip {
        CageSlip { rms: 0.0, seed: 1 }
    }

    #[test]
    fn outer_defect_strikes_at_bpfo_and_slip_jitters_it() {
        // Reference: BPFO = (Z/2)(1 − γ) f_s (fault_orders, checked against the textbook).
        let (mut s, p) = sim();
        let f_s = p.operating.pinion_speed / (2.0 * PI);
        let bpfo = fault_orders(&p.dynamics.bearings[0]).bpfo * f_s;
        let at = s.model().load_zone_angle(0);
        let d = BearingDefect {
            bearing: 0,
            kind: DefectKind::Outer,
            width: 1e-3,
            depth: 1e-4,
            angle: at,
        };
        s.set_bearing_defects(&[d], no_slip()).unwrap();
        let load = static_load(&s, 0);
        let ev = impacts(&mut s, 0, load, 12_000);
        let iv = intervals(&ev);
        assert!(iv.len() >= 20, "{} impacts", ev.len());
        let worst = iv
            .iter()
            .map(|&t| (t * bpfo - 1.0).abs())
            .fold(0.0, f64::max);
        println!(
            "outer, no slip: {} intervals, worst |T BPFO − 1| = {worst:e} (BPFO {bpfo:.2} Hz)",
            iv.len()
        );
        assert!(worst < 1e-3, "{worst:e}");
        // With σ = 1 %: the mean rate stays BPFO, the intervals spread.
        let (mut s, _) = sim();
        s.set_bearing_defects(
            &[d],
            CageSlip {
                rms: 0.01,
                seed: 42,
            },
        )
        .unwrap();
        let ev = impacts(&mut s, 0, load, 120_000);
        let iv = intervals(&ev);
        let rate = (ev.len() - 1) as f64 / (ev[ev.len() - 1].t - ev[0].t);
        let rel: Vec<f64> = iv.iter().map(|&t| t * bpfo - 1.0).collect();
        let sd = (rel.iter().map(|r| r * r).sum::<f64>() / rel.len() as f64).sqrt();
        let max = rel.iter().fold(0.0f64, |m, r| m.max(r.abs()));
        println!("outer, 1 % slip: {} impacts in {:.3} s, mean rate {rate:.2} Hz ({:+.3} %), interval rms deviation {:.3} %, max {:.3} %",
            ev.len(), ev[ev.len() - 1].t - ev[0].t, 100.0 * (rate / bpfo - 1.0), 100.0 * sd, 100.0 * max);
        assert!((rate / bpfo - 1.0).abs() < 0.01, "{rate} vs {bpfo}");
        // A uniform s on ±√3 % gives intervals within ±1.73 % (+ the 1e-3 of the sampling)
        // and, per revolution, an rms near 1 %.
        assert!(sd > 0.004 && sd < 0.015, "{sd}");
        assert!(max < 0.019, "{max}");
        // The defect in the cage frame of the impacts: always at the load-zone centre.
        for e in &ev {
            let z = p.dynamics.bearings[0].rollers as f64;
            let k = ((at - e.angles[0]) * z / (2.0 * PI)).rem_euclid(1.0);
            assert!(k.min(1.0 - k) < 0.02, "{k}");
        }
    }

    #[test]
    fn inner_defect_strikes_at_bpfi_modulated_by_the_shaft() {
        // Reference: BPFI = (Z/2)(1 + γ) f_s; the loss follows the roller load at the
        // defect's housing angle φ_i + θ_s, largest at the load-zone centre.
        let (mut s, p) = sim();
        let f_s = p.operating.pinion_speed / (2.0 * PI);
        let bpfi = fault_orders(&p.dynamics.bearings[0]).bpfi * f_s;
        let d = BearingDefect {
            bearing: 0,
            kind: DefectKind::Inner,
            width: 1e-3,
            depth: 1e-4,
            angle: 0.4,
        };
        s.set_bearing_defects(&[d], no_slip()).unwrap();
        // A pure axial load (1 µm, every roller equally loaded): each impact symmetric in
        // time, so its centroid is the passage itself.
        let mut axial = s.clone();
        let ev = impacts(&mut axial, 0, [0.0, 0.0, 1e-6], 10_000);
        let iv = intervals(&ev);
        let worst = iv
            .iter()
            .map(|&t| (t * bpfi - 1.0).abs())
            .fold(0.0, f64::max);
        println!(
            "inner, axial load: {} intervals, worst |T BPFI − 1| = {worst:e} (BPFI {bpfi:.2} Hz)",
            iv.len()
        );
        assert!(iv.len() >= 20 && worst < 1e-3, "{worst:e}");
        // Radial load: the roller load changes during an impact, which moves its centroid;
        // the mean rate is still BPFI.
        let load = static_load(&s, 0);
        let phi_l = s.model().load_zone_angle(0);
        let ev = impacts(&mut s, 0, load, 20_000);
        let rate = (ev.len() - 1) as f64 / (ev[ev.len() - 1].t - ev[0].t);
        println!(
            "inner, radial load: {} impacts, mean rate {:+.2e} from BPFI",
            ev.len(),
            rate / bpfi - 1.0
        );
        assert!(ev.len() >= 40 && (rate / bpfi - 1.0).abs() < 1e-3, "{rate}");
        // Modulation: peak loss vs cos of the defect's angle from the load-zone centre.
        let x: Vec<f64> = ev
            .iter()
            .map(|e| (d.angle + e.angles[1] - phi_l).cos())
            .collect();
        let y: Vec<f64> = ev.iter().map(|e| e.peak).collect();
        let n = x.len() as f64;
        let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
        let cov: f64 = x.iter().zip(&y).map(|(a, b)| (a - mx) * (b - my)).sum();
        let vx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
        let vy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
        let corr = cov / (vx * vy).sqrt();
        let (lo, hi) = y
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(l, h), &v| (l.min(v), h.max(v)));
        println!("inner: peak loss {lo:.1}..{hi:.1} N, correlation with cos(φ_i + θ_s − φ_load) {corr:.4}");
        assert!(corr > 0.95, "{corr}");
        assert!(hi > 4.0 * lo, "{lo} {hi}");
    }

    #[test]
    fn roller_defect_strikes_at_twice_bsf() {
        // Reference: BSF = (d_m / 2D)(1 − γ²) f_s; one impact on each race per spin turn.
        let (mut s, p) = sim();
        let f_s = p.operating.pinion_speed / (2.0 * PI);
        let bsf = fault_orders(&p.dynamics.bearings[1]).bsf * p.geometry.pinion.z as f64
            / p.geometry.wheel.z as f64
            * f_s;
        let d = BearingDefect {
            bearing: 2,
            kind: DefectKind::Roller { index: 5 },
            width: 1e-3,
            depth: 1e-4,
            angle: 1.0,
        };
        s.set_bearing_defects(&[d], no_slip()).unwrap();
        let load = static_load(&s, 2);
        let ev = impacts(&mut s, 2, load, 20_000);
        let iv = intervals(&ev);
        let worst = iv
            .iter()
            .map(|&t| (t * 2.0 * bsf - 1.0).abs())
            .fold(0.0, f64::max);
        println!(
            "roller: {} intervals, worst |T 2 BSF − 1| = {worst:e} (BSF {bsf:.2} Hz, wheel shaft)",
            iv.len()
        );
        assert!(iv.len() >= 20 && worst < 1e-3, "{worst:e}");
    }

    #[test]
    fn healthy_run_is_untouched_by_the_defect_machinery() {
        // A defect put on and taken off again before any step leaves the run bit for bit.
        let (mut a, _) = sim();
        let (mut b, _) = sim();
        let d = BearingDefect {
            bearing: 1,
            kind: DefectKind::Outer,
            width: 1e-3,
            depth: 1e-4,
            angle: 0.0,
        };
        b.set_bearing_defects(&[d], CageSlip::default()).unwrap();
        b.set_bearing_defects(&[], CageSlip::default()).unwrap();
        a.advance(3000).unwrap();
        b.advance(3000).unwrap();
        assert_eq!(a.state().map(f64::to_bits), b.state().map(f64::to_bits));
        assert!(matches!(
            b.set_bearing_defects(&[d], CageSlip { rms: 0.2, seed: 0 }),
            Err(DynamicsError::InvalidDefect { name: "slip", .. })
        ));
        // A defect changes the run.
        b.set_bearing_defects(&[d], CageSlip::default()).unwrap();
        b.advance(3000).unwrap();
        a.advance(3000).unwrap();
        assert_ne!(a.state(), b.state());
    }
}
