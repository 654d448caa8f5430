//! The 24-DOF gear–rotor–bearing model (SPEC §5): immutable constants ([`GearboxModel`]) and
//! the right-hand side of one RK4 step ([`ModelAt`], which implements [`OdeSystem<48>`]).
//!
//! # Physics background
//! **Bodies.** Gears 1 (pinion) and 2 (wheel) with 6 DOFs each, bearing nodes 1..4 with 3
//! ([`super::dof`]). Gear mass and inertia follow from the blank (steel annulus between the bore
//! and the pitch radius, face width b) plus the shaft inside the bore and half of each shaft
//! segment; each bearing node carries its ring/roller mass plus the other half of its segment.
//!
//! **Shafts.** Solid, radius = gear bore radius, Euler–Bernoulli. With the gear at spans a, b
//! from its two bearings, the lateral stiffness of a simply supported shaft at the gear,
//! 3EI(a+b)/(a²b²), is split by the lever rule into a spring 3EI/(a²b) to the bearing at span a
//! and 3EI/(ab²) to the other. Axial springs EA/a, EA/b. Tilt: each segment resists the gear's
//! θx, θy as a beam pinned at the bearing and clamped in the hub, 3EI/a (lateral–tilt coupling
//! of the beam element neglected). Damping c = 2ζ_s √(k m_e) per spring (m_e: reduced mass, or
//! the diametral inertia for tilt).
//!
//! **Mesh.** x_n exactly as SPEC §5 (R_b base radii, α_t transverse pressure angle, β_b base
//! helix angle), e(t) = e_a sin 2πφ the static TE at mesh phase φ, e_wear the unloaded wear TE
//! from the mesh table (the least-worn pair's gap, [`crate::gear::mesh`]).
//! F_m = c_m ẋ_n + F_e(x_n) with the elastic force of the tooth pairs in parallel,
//!
//!   F_e = Σ_i k_i(φ) max(x_n − b_h − r_i(φ), 0)        (drive flanks, x_n > b_h)
//!       = k_m(φ) (x_n + e_wear + b_h)                  (back flanks, x_n + e_wear < −b_h)
//!       = 0                                            (in the backlash),
//!
//! r_i ≥ 0 the relative wear gap of pair i: a worn pair carries load only once the approach
//! has closed its gap, so the worn pairs lose load share as the pairs in contact change. With
//! no wear (all r_i = 0) this is SPEC §5's k_m(φ) f(x_n), f the dead zone of half-width b_h.
//! The back flanks are not worn (wear is on the working flanks), hence their contact at
//! x_n + e_wear = −b_h. ẋ_n includes −ė − ė_wear (ė_wear from the derivative of the table's
//! fifth-order Fourier fit).
//! c_m = 2ζ_m √(k̄_m m_e), m_e = I₁I₂ / ((I₁R_b2² + I₂R_b1²) cos² β_b). The generalised mesh
//! forces are −F_m ∂x_n/∂q (virtual work), so the mesh is conservative when c_m = 0.
//!
//! **Friction** (sign conventions of [`MeshSample`]): the friction force on the pinion is
//! μ̃ F_m along t = (cos α_t, −sin α_t) (the transverse tangent to the flanks) and its moment
//! −a₁ F_m about the pinion's sense of rotation; the wheel gets −μ̃ F_m t and +a₂ F_m about its
//! own sense of rotation; the tilting moment a_z F_m n acts on the pinion's (θx, θy) and its
//! opposite on the wheel's. The friction power −F_m Σ μ |v_s| is then ≤ 0.
//!
//! **Torques and the rigid mode.** θz of each gear is the vibration angle about the nominal
//! rotation Θ₁(t) = ∫ω₁ dt, Θ₂ = (z₁/z₂) Θ₁ (ω₁ the commanded pinion speed). The pinion gets
//! the input torque T₁ = `load_torque_nm`; the wheel the load torque T₂ = T₁ z₂/z₁ plus a
//! speed regulation c_reg θ̇₂z + k_reg θ₂z (a PI speed controller of the load, written on the
//! angle error): the rigid-body rotation of the pair does not enter x_n and would otherwise
//! drift, and with friction and damping losses a purely velocity-proportional regulation
//! leaves a permanent speed lag (measured: −148 rad/s at 5818 rpm with c_reg = I_eq/50 ms), which
//! would make the nominal mesh phase differ from the real tooth position. With
//! k_reg = I_eq/τ_reg², c_reg = 2 I_eq/τ_reg, I_eq = I₂ + I₁ (z₂/z₁)², the rigid mode is
//! critically damped with time constant τ_reg (default 10 ms, far below every elastic mode), the mean
//! speed error vanishes and the losses are carried by a constant angle offset of the wheel, so
//! the table phase is the tooth position up to a constant. In the accelerating nominal frame
//! each gear also gets −I ω̇ (ω̇ the commanded acceleration, constant within an RK4 step).
//!
//! **Bearings** ([`super::bearing`]): each node is held to the housing by its roller contacts,
//! evaluated in the cage frame, plus a support damping 2ζ_b √(k_r m_b) (k_r at 5 µm roller
//! deflection).

use std::f64::consts::PI;

use super::bearing::{cage_speed_ratio, spin_per_cage_angle, BearingParams, BearingSet, Force3};
use super::dof::{Dof, N_DOF, N_STATE};
use super::rk4::OdeSystem;
use crate::gear::geometry::GearGeometry;
use crate::gear::material::Material;
use crate::gear::mesh::{MeshSample, MeshTables, Operating, WEAR_TE_FOURIER_ORDER};

/// Parameters of the 24-DOF gear–rotor–bearing model (SPEC §5), SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicsParams {
    /// Bearing-to-gear spans [b1→pinion, b2→pinion, b3→wheel, b4→wheel], m.
    pub spans: [f64; 4],
    /// Bearing sizes: [pinion shaft (bearings 1, 2), wheel shaft (bearings 3, 4)].
    pub bearings: [BearingParams; 2],
    /// Mesh damping ratio ζ_m, dimensionless.
    pub mesh_damping_ratio: f64,
    /// Where the mesh damper acts: always, or only while a flank is in contact.
    pub mesh_damping_model: MeshDampingModel,
    /// Shaft damping ratio ζ_s, dimensionless.
    pub shaft_damping_ratio: f64,
    /// Bearing (support) damping ratio ζ_b, dimensionless.
    pub bearing_damping_ratio: f64,
    /// Backlash half-width b_h, m (along the normal line of action).
    pub backlash_half_width: f64,
    /// Static transmission error amplitude e_a, m (e(t) = e_a sin 2πφ).
    pub static_te_amplitude: f64,
    /// Time constant of the load's speed regulation τ_reg, s.
    pub speed_regulation_time_constant: f64,
    /// RK4 steps per mesh period at the parameters' speed (at least; see `max_step`).
    pub steps_per_mesh_period: u32,
    /// Largest RK4 step h_max, s: at low speeds the steps per mesh period grow so that
    /// h ≤ h_max (the explicit step's stability and accuracy are set by the stiffest mode,
    /// not by the mesh period).
    pub max_step: f64,
}

/// Where the mesh damper c_m v_n acts.
///
/// The mesh damping stands for the lubricant film and the teeth's material damping, both of
/// which act through the contact; with the teeth apart (inside the backlash) neither carries
/// a force. SPEC §5 (the study) writes F_m = c_m ẋ_n + k_m f(x_n), the damper ungated, as
/// Kahraman & Singh's backlash models do for their analytical convenience (J. Sound Vib. 142
/// (1990) 49–75); in a separation that damper pulls the flanks together with −80 … −380 N at
/// light load. A damper that acts only in contact is the backlash-dependent damping of e.g.
/// Liu & Liu (J. Vibroeng. 21 (2019), "non-linear damping under no lubrication condition"),
/// who show the two differ exactly when the teeth separate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshDampingModel {
    /// F_m = c_m v_n + k_m f(x_n) at every approach (SPEC §5, the study).
    Ungated,
    /// F_m = \[contact\] c_m v_n + k_m f(x_n): the damper acts while a drive or back flank is
    /// engaged (the engaged stiffness k_e > 0) and not inside the backlash; and an engaged
    /// flank's force never changes sign (a unilateral contact pushes, it does not pull: the
    /// linear dashpot's tension as the flanks part, which Hunt & Crossley (J. Appl. Mech. 42
    /// (1975) 440–445) point out, is clipped).
    Contact,
}

/// Everything [`GearboxModel`] is built from (SI), the gear geometry already derived and
/// checked.
#[derive(Debug, Clone, PartialEq)]
pub struct GearboxParams {
    /// The gear pair (radii, angles, bores, face width).
    pub geometry: GearGeometry,
    /// Material of the gears and shafts.
    pub material: Material,
    /// Input torque and nominal speed.
    pub operating: Operating,
    /// Shafts, bearings, damping, backlash, step.
    pub dynamics: DynamicsParams,
}

/// Which effects are on. All on by default; tests switch them off to reach closed forms.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Switches {
    /// Mesh damping c_m.
    pub mesh_damping: bool,
    /// Shaft damping.
    pub shaft_damping: bool,
    /// Bearing support damping.
    pub bearing_damping: bool,
    /// Mesh friction forces and moments.
    pub friction: bool,
    /// Backlash dead zone (off: f(x) = x).
    pub backlash: bool,
    /// k_m(φ) from the table (off: the table mean k̄_m).
    pub stiffness_variation: bool,
    /// Static TE e(t), with the manufacturing TE of per-tooth tables (pitch deviations,
    /// run-out).
    pub static_te: bool,
    /// Wear TE e_wear.
    pub wear_te: bool,
    /// Cage rotation (off: rollers fixed, the bearing force is time-invariant).
    pub cage_rotation: bool,
    /// Load speed regulation.
    pub speed_regulation: bool,
}

impl Default for Switches {
    fn default() -> Self {
        Self {
            mesh_damping: true,
            shaft_damping: true,
            bearing_damping: true,
            friction: true,
            backlash: true,
            stiffness_variation: true,
            static_te: true,
            wear_te: true,
            cage_rotation: true,
            speed_regulation: true,
        }
    }
}

impl Switches {
    /// The time-invariant system the linear modes are taken of: the mean mesh stiffness, no
    /// static or wear TE, no friction, the rollers fixed; damping, backlash and the speed
    /// regulation on.
    pub fn linear() -> Self {
        Self {
            friction: false,
            stiffness_variation: false,
            static_te: false,
            wear_te: false,
            cage_rotation: false,
            ..Self::default()
        }
    }

    /// Everything dissipative or explicitly time-dependent off: the conservative reference.
    pub fn conservative() -> Self {
        Self {
            mesh_damping: false,
            shaft_damping: false,
            bearing_damping: false,
            friction: false,
            backlash: false,
            stiffness_variation: false,
            static_te: false,
            wear_te: false,
            cage_rotation: false,
            speed_regulation: false,
        }
    }
}

/// A spring–damper between a gear and one of its bearing nodes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShaftSegment {
    /// Lateral stiffness (x and y), N/m.
    pub k_lat: f64,
    /// Lateral damping, N·s/m.
    pub c_lat: f64,
    /// Axial stiffness, N/m.
    pub k_ax: f64,
    /// Axial damping, N·s/m.
    pub c_ax: f64,
    /// Tilt stiffness (θx and θy, to ground), N·m/rad.
    pub k_tilt: f64,
    /// Tilt damping, N·m·s/rad.
    pub c_tilt: f64,
}

/// Mass properties of a gear node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GearBody {
    /// Mass, kg.
    pub mass: f64,
    /// Diametral moment of inertia (θx, θy), kg·m².
    pub i_d: f64,
    /// Polar moment of inertia (θz), kg·m².
    pub i_p: f64,
    /// Base radius R_b, m.
    pub r_base: f64,
}

/// The model's constants (immutable; built once from validated parameters).
#[derive(Debug, Clone)]
pub struct GearboxModel {
    /// Pinion, wheel.
    pub gears: [GearBody; 2],
    /// Bearing node masses, kg.
    pub bearing_mass: [f64; 4],
    /// Bearing support damping, N·s/m.
    pub bearing_damping: [f64; 4],
    /// Shaft segments bearing j ↔ gear j / 2.
    pub segments: [ShaftSegment; 4],
    /// Roller contacts.
    pub bearings: BearingSet,
    /// Cage angle per pinion-shaft angle, for each shaft's bearings [pinion shaft, wheel shaft]
    /// (the wheel's includes z₁/z₂).
    pub cage_per_pinion_angle: [f64; 2],
    /// Roller spin angle per cage angle [pinion shaft, wheel shaft]
    /// ([`super::bearing::spin_per_cage_angle`]).
    pub spin_per_cage: [f64; 2],
    /// sin α_t, cos α_t, sin β_b, cos β_b.
    pub sin_at: f64,
    pub cos_at: f64,
    pub sin_bb: f64,
    pub cos_bb: f64,
    /// Teeth z₁, and z₁/z₂.
    pub z1: f64,
    pub ratio: f64,
    /// Input torque T₁ on the pinion, N·m.
    pub torque_in: f64,
    /// Nominal load torque T₂ = T₁ z₂/z₁ on the wheel, N·m.
    pub torque_load: f64,
    /// Speed regulation, velocity term c_reg, N·m·s/rad.
    pub c_reg: f64,
    /// Speed regulation, angle term k_reg, N·m/rad.
    pub k_reg: f64,
    /// Backlash half-width b_h, m.
    pub backlash: f64,
    /// Static TE amplitude e_a, m.
    pub te_amplitude: f64,
    /// Mesh damping ratio ζ_m.
    pub mesh_damping_ratio: f64,
    /// Where the mesh damper acts.
    pub mesh_damping_model: MeshDampingModel,
    /// Equivalent mesh mass m_e, kg.
    pub mesh_mass: f64,
    /// Effects switched on.
    pub switches: Switches,
    /// Parameters' pinion speed, rad/s.
    pub nominal_speed: f64,
    /// RK4 steps per mesh period at the nominal speed: `steps_per_mesh_period` of the
    /// parameters, raised so that the step is at most their `max_step`.
    pub steps_per_mesh_period: u32,
    /// Reciprocals for the right-hand side (no division in the hot loop): bearing node
    /// masses, and per gear [1/m, 1/I_d, 1/I_p].
    inv_bearing_mass: [f64; 4],
    inv_gear: [[f64; 3]; 2],
}

/// The explicitly time-dependent part of the mesh at one time: table sample, static TE and
/// wear TE with their rates. Depends on the mesh phase only, not on the state, so a step
/// computes it once per RK4 stage time ([`StepKinematics::stages`]).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MeshExcitation {
    /// The table sample.
    pub sample: MeshSample,
    /// Static TE e, m, and its rate, m/s.
    pub e: f64,
    pub e_dot: f64,
    /// Wear TE e_wear, m, and its rate, m/s.
    pub e_wear: f64,
    pub e_wear_dot: f64,
}

/// The mesh quantities at one state.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MeshState {
    /// Dynamic mesh displacement x_n, m.
    pub x_n: f64,
    /// Its rate ẋ_n, m/s.
    pub v_n: f64,
    /// Mesh force F_m, N.
    pub force: f64,
    /// Mesh stiffness k_m(φ) (the TVMS; k̄_m without stiffness variation), N/m.
    pub k_m: f64,
    /// Stiffness engaged at this state, N/m: Σ k_i of the pairs whose wear gap is closed
    /// (drive flanks), k_m (back flanks), 0 in the backlash.
    pub k_engaged: f64,
    /// Static TE e, m.
    pub e: f64,
    /// Wear TE e_wear, m.
    pub e_wear: f64,
    /// The table sample.
    pub sample: MeshSample,
}

/// Kinematics of one RK4 step: the commanded pinion speed is linear in time within the step,
/// ω₁(t₀ + τ) = ω₀ + a τ, so the mesh phase φ(τ) = φ₀ + z₁ (ω₀τ + aτ²/2) / 2π and the cage
/// angles are exact integrals. The cage rotations are precomputed at the three RK4 stage
/// times τ = 0, h/2, h; [`ModelAt::rhs`] uses the nearest one (exact at the stage times).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepKinematics {
    /// Start of the step, s.
    pub t0: f64,
    /// Step h, s.
    pub h: f64,
    /// Table phase at t₀, mesh periods: the mesh phase φ ∈ [0, 1), plus the mesh count within
    /// the hunting period when the tables carry per-tooth state
    /// ([`crate::gear::mesh::MeshTables::hunting_period`]).
    pub phase0: f64,
    /// Commanded pinion speed at t₀, rad/s.
    pub omega0: f64,
    /// Commanded pinion acceleration within the step, rad/s².
    pub accel: f64,
    /// (cos θ_c, sin θ_c) of the cages of bearings 1..4 at τ = 0, h/2, h (a healthy
    /// bearing's is its shaft's; a defective one's has its own slip).
    pub cage: [[(f64, f64); 4]; 3],
    /// [θ_c, θ_s, ψ] (cage, shaft and roller spin angles, rad) of bearings 1..4 at τ = 0, h/2,
    /// h; only those of the bearings with a defect are used (zeros for the others).
    pub angles: [[[f64; 3]; 4]; 3],
    /// Mean mesh stiffness of the tables k̄_m, N/m.
    pub k_mean: f64,
    /// Mesh damping c_m for `k_mean`, N·s/m ([`GearboxModel::mesh_damping`]).
    pub c_mesh: f64,
    /// Mesh excitation at τ = 0, h/2, h ([`GearboxModel::mesh_excitation`]); like the cage
    /// rotations, [`ModelAt::rhs`] uses the nearest one (exact at the stage times).
    pub stages: [MeshExcitation; 3],
}

/// The model at one step: constants + mesh tables + step kinematics. Implements the ODE.
#[derive(Debug, Clone, Copy)]
pub struct ModelAt<'a> {
    pub model: &'a GearboxModel,
    pub tables: &'a MeshTables,
    pub kin: StepKinematics,
}

/// Steps per mesh period: at least `min_steps`, and enough that T_m / steps ≤ `max_step`
/// (a whole number, so Poincaré sections fall on steps).
pub fn steps_per_mesh_period(min_steps: u32, max_step: f64, mesh_period: f64) -> u32 {
    let needed = (mesh_period / max_step * (1.0 - 1e-12)).ceil();
    min_steps.max(needed.min(f64::from(u32::MAX)) as u32)
}

/// Polar and diametral inertia of a solid/annular cylinder of mass m, radii r_i..r_o, length l.
fn cylinder(m: f64, r_i: f64, r_o: f64, l: f64) -> (f64, f64) {
    let s = r_o * r_o + r_i * r_i;
    (0.5 * m * s, m * (3.0 * s + l * l) / 12.0)
}

impl GearboxModel {
    /// Builds the constants (`config::Params::gearbox_params` hands out the parameters).
    pub fn new(params: &GearboxParams, switches: Switches) -> Self {
        let geo = &params.geometry;
        let d = &params.dynamics;
        let rho = params.material.density;
        let e_mod = params.material.youngs_modulus;
        let b = geo.face_width;
        let radii = [
            (geo.pinion.r_pitch, geo.params.bore_radius_1),
            (geo.wheel.r_pitch, geo.params.bore_radius_2),
        ];
        let base = [geo.pinion.r_base, geo.wheel.r_base];
        let mut gears = [GearBody {
            mass: 0.0,
            i_d: 0.0,
            i_p: 0.0,
            r_base: 0.0,
        }; 2];
        let mut bearing_mass = [0.0; 4];
        let mut segments = [ShaftSegment {
            k_lat: 0.0,
            c_lat: 0.0,
            k_ax: 0.0,
            c_ax: 0.0,
            k_tilt: 0.0,
            c_tilt: 0.0,
        }; 4];
        let zs = d.shaft_damping_ratio * f64::from(u8::from(switches.shaft_damping));
        for g in 0..2 {
            let (r_p, r_s) = radii[g];
            let area = PI * r_s * r_s;
            let m_blank = rho * PI * (r_p * r_p - r_s * r_s) * b;
            let m_hub = rho * area * b;
            let (spa, spb) = (d.spans[2 * g], d.spans[2 * g + 1]);
            let m_seg = [rho * area * spa, rho * area * spb];
            let (ip_blank, id_blank) = cylinder(m_blank, r_s, r_p, b);
            let (ip_hub, id_hub) = cylinder(m_hub, 0.0, r_s, b);
            let half_seg = 0.5 * (m_seg[0] + m_seg[1]);
            let mass = m_blank + m_hub + half_seg;
            gears[g] = GearBody {
                mass,
                i_d: id_blank + id_hub,
                i_p: ip_blank + ip_hub + 0.5 * half_seg * r_s * r_s,
                r_base: base[g],
            };
            let ei = e_mod * PI * r_s.powi(4) / 4.0;
            for (j, &m_s) in m_seg.iter().enumerate() {
                bearing_mass[2 * g + j] = d.bearings[g].node_mass + 0.5 * m_s;
            }
            for (j, (&a, &o)) in [spa, spb].iter().zip(&[spb, spa]).enumerate() {
                let bj = 2 * g + j;
                let mb = bearing_mass[bj];
                let m_red = mass * mb / (mass + mb);
                let k_lat = 3.0 * ei / (a * a * o);
                let k_ax = e_mod * area / a;
                let k_tilt = 3.0 * ei / a;
                segments[bj] = ShaftSegment {
                    k_lat,
                    c_lat: 2.0 * zs * (k_lat * m_red).sqrt(),
                    k_ax,
                    c_ax: 2.0 * zs * (k_ax * m_red).sqrt(),
                    k_tilt,
                    c_tilt: 2.0 * zs * (k_tilt * gears[g].i_d).sqrt(),
                };
            }
        }
        let bearings = BearingSet::new(&d.bearings);
        let zb = d.bearing_damping_ratio * f64::from(u8::from(switches.bearing_damping));
        let bearing_damping = std::array::from_fn(|bj| {
            2.0 * zb * (bearings.radial_stiffness_at(bj, 5e-6) * bearing_mass[bj]).sqrt()
        });
        let ratio = geo.speed_ratio();
        let (i1, i2) = (gears[0].i_p, gears[1].i_p);
        let cbb = geo.base_helix_angle.cos();
        let mesh_mass = i1 * i2 / ((i1 * base[1] * base[1] + i2 * base[0] * base[0]) * cbb * cbb);
        let torque_in = params.operating.load_torque;
        let i_eq = i2 + i1 / (ratio * ratio);
        Self {
            gears,
            bearing_mass,
            bearing_damping,
            segments,
            bearings,
            cage_per_pinion_angle: [
                cage_speed_ratio(&d.bearings[0]),
                cage_speed_ratio(&d.bearings[1]) * ratio,
            ],
            spin_per_cage: [
                spin_per_cage_angle(&d.bearings[0]),
                spin_per_cage_angle(&d.bearings[1]),
            ],
            sin_at: geo.working_pressure_angle.sin(),
            cos_at: geo.working_pressure_angle.cos(),
            sin_bb: geo.base_helix_angle.sin(),
            cos_bb: cbb,
            z1: f64::from(geo.params.z1),
            ratio,
            torque_in,
            torque_load: torque_in / ratio,
            c_reg: if switches.speed_regulation {
                2.0 * i_eq / d.speed_regulation_time_constant
            } else {
                0.0
            },
            k_reg: if switches.speed_regulation {
                i_eq / d.speed_regulation_time_constant.powi(2)
            } else {
                0.0
            },
            backlash: d.backlash_half_width,
            te_amplitude: d.static_te_amplitude,
            mesh_damping_ratio: d.mesh_damping_ratio,
            mesh_damping_model: d.mesh_damping_model,
            mesh_mass,
            switches,
            nominal_speed: params.operating.pinion_speed,
            steps_per_mesh_period: steps_per_mesh_period(
                d.steps_per_mesh_period,
                d.max_step,
                2.0 * PI / (f64::from(geo.params.z1) * params.operating.pinion_speed),
            ),
            inv_bearing_mass: bearing_mass.map(|m| 1.0 / m),
            inv_gear: gears.map(|g| [1.0 / g.mass, 1.0 / g.i_d, 1.0 / g.i_p]),
        }
    }

    /// Mesh damping c_m = 2ζ_m √(k̄_m m_e) for mean stiffness `k_mean`, N·s/m.
    pub fn mesh_damping(&self, k_mean: f64) -> f64 {
        if self.switches.mesh_damping {
            2.0 * self.mesh_damping_ratio * (k_mean * self.mesh_mass).sqrt()
        } else {
            0.0
        }
    }

    /// The diagonal of the mass matrix in [`Dof::ALL`] order: kg for translations, kg·m²
    /// for rotations (I_d for θx, θy, I_p for θz).
    pub fn mass_diagonal(&self) -> [f64; N_DOF] {
        let mut mass = [0.0; N_DOF];
        for (b, &mb) in self.bearing_mass.iter().enumerate() {
            mass[Dof::bearing_x(b)..Dof::bearing_x(b) + 3].fill(mb);
        }
        for (g, body) in self.gears.iter().enumerate() {
            let o = Dof::gear_x(g);
            mass[o..o + 3].fill(body.mass);
            mass[o + 3..o + 5].fill(body.i_d);
            mass[o + 5] = body.i_p;
        }
        mass
    }

    /// The RK4 step at the nominal speed, T_m / steps per mesh period, s.
    pub fn nominal_step(&self) -> f64 {
        2.0 * PI / (self.z1 * self.nominal_speed) / f64::from(self.steps_per_mesh_period)
    }

    /// Centre of bearing b's load zone (0..3), rad in the housing frame (x axis = 0, toward
    /// y): the direction of the static radial load the shaft puts on it, the lateral part of
    /// the normal mesh force on its gear, F_n ∂x_n/∂(x, y) with the sign of the force on the
    /// gear, −F_n (sin α_t cos β_b, cos α_t cos β_b) on the pinion and the opposite on the wheel
    /// (the lever rule splits its size between the two bearings, not its direction; the
    /// model has no gravity). The default position of an outer-race defect.
    pub fn load_zone_angle(&self, b: usize) -> f64 {
        let g = &self.mesh_gradient()[b / 2];
        (-g[1]).atan2(-g[0])
    }

    /// Normal mesh force balancing the input torque, F_n = T₁ / (R_b1 cos β_b), N.
    pub fn static_mesh_force(&self) -> f64 {
        self.torque_in / (self.gears[0].r_base * self.cos_bb)
    }

    /// ∂x_n/∂q for the gear DOFs: (pinion [x, y, z, θx, θy, θz], wheel [...]).
    pub fn mesh_gradient(&self) -> [[f64; 6]; 2] {
        let (sa, ca, sb, cb) = (self.sin_at, self.cos_at, self.sin_bb, self.cos_bb);
        let (r1, r2) = (self.gears[0].r_base, self.gears[1].r_base);
        [
            [sa * cb, ca * cb, sb, 0.0, r1 * sb, r1 * cb],
            [-sa * cb, -ca * cb, -sb, 0.0, -r2 * sb, -r2 * cb],
        ]
    }

    /// Mesh quantities at state `y`, mesh phase `phase` (mesh periods) and mesh-phase rate
    /// `phase_rate` (mesh periods per s), with tables and their mean stiffness.
    #[inline]
    pub fn mesh_state(
        &self,
        tables: &MeshTables,
        k_mean: f64,
        y: &[f64; N_STATE],
        phase: f64,
        phase_rate: f64,
    ) -> MeshState {
        let ex = self.mesh_excitation(tables, phase, phase_rate);
        self.mesh_state_at(tables, &ex, k_mean, self.mesh_damping(k_mean), y)
    }

    /// The time-dependent part of the mesh at mesh phase `phase` (mesh periods) and
    /// mesh-phase rate `phase_rate` (mesh periods per s).
    #[inline]
    pub fn mesh_excitation(
        &self,
        tables: &MeshTables,
        phase: f64,
        phase_rate: f64,
    ) -> MeshExcitation {
        let sw = &self.switches;
        let mut sample = tables.sample(phase);
        let (s1, c1) = (2.0 * PI * phase).sin_cos();
        let w = 2.0 * PI * phase_rate;
        let (mut e, mut e_dot) = (0.0, 0.0);
        if sw.static_te {
            e = self.te_amplitude * s1;
            e_dot = self.te_amplitude * w * c1;
        }
        if let Some(teeth) = tables.teeth() {
            // Per-tooth state: faulted pairs' stiffness, flank deviations and run-out as
            // transmission error beside the static one (`phase` is the table phase in [0, H)).
            let (e_mfg, slope) = teeth.apply(phase, &mut sample);
            if sw.static_te {
                e += e_mfg;
                e_dot += slope * phase_rate;
            }
        }
        let (mut ew, mut ew_dot) = (0.0, 0.0);
        if sw.wear_te {
            ew = sample.e_wear;
            // d/dt of the Fourier fit: Σ k w (−a_k sin kθ + b_k cos kθ), sin/cos kθ by recurrence.
            let c = &tables.wear_te_fourier;
            let (mut sk, mut ck) = (s1, c1);
            for k in 1..=WEAR_TE_FOURIER_ORDER {
                ew_dot += k as f64 * w * (-c[2 * k - 1] * sk + c[2 * k] * ck);
                let (sn, cn) = (sk * c1 + ck * s1, ck * c1 - sk * s1);
                sk = sn;
                ck = cn;
            }
        }
        MeshExcitation {
            sample,
            e,
            e_dot,
            e_wear: ew,
            e_wear_dot: ew_dot,
        }
    }

    /// Mesh quantities at state `y` for a given excitation, mean stiffness `k_mean` and mesh
    /// damping `c_mesh` (= [`Self::mesh_damping`] of `k_mean`).
    #[inline(always)]
    pub fn mesh_state_at(
        &self,
        tables: &MeshTables,
        ex: &MeshExcitation,
        k_mean: f64,
        c_mesh: f64,
        y: &[f64; N_STATE],
    ) -> MeshState {
        let sw = &self.switches;
        let grad = self.mesh_gradient();
        let mut x = 0.0;
        let mut v = 0.0;
        for (g, gr) in grad.iter().enumerate() {
            let o = Dof::gear_x(g);
            for (k, &c) in gr.iter().enumerate() {
                x += c * y[o + k];
                v += c * y[N_DOF + o + k];
            }
        }
        let x_n = x - ex.e - ex.e_wear;
        let v_n = v - ex.e_dot - ex.e_wear_dot;
        let s = &ex.sample;
        // Without stiffness variation the pairs keep their shares of the mean stiffness.
        let scale = if sw.stiffness_variation {
            1.0
        } else {
            k_mean / s.k_m
        };
        let k_m = scale * s.k_m;
        let b = if sw.backlash { self.backlash } else { 0.0 };
        let (f_e, k_e) = if x_n > b {
            if sw.wear_te {
                let (f, k) = tables.drive_force(s, x_n - b);
                (scale * f, scale * k)
            } else {
                (k_m * (x_n - b), k_m)
            }
        } else {
            // Back flanks (unworn): contact at x_n + e_wear = −b_h; without backlash the
            // linear spring k_m x_n of SPEC §5's f(x) = x.
            let back = if sw.backlash {
                x_n + ex.e_wear + b
            } else {
                x_n
            };
            if back < 0.0 {
                (k_m * back, k_m)
            } else {
                (0.0, 0.0)
            }
        };
        let force = match self.mesh_damping_model {
            MeshDampingModel::Ungated => c_mesh * v_n + f_e,
            // An engaged flank pushes, never pulls: the drive flank's force ≥ 0, the back
            // flank's ≤ 0 (the spring–dashpot's tension as the flanks part is clipped).
            MeshDampingModel::Contact if k_e > 0.0 && f_e >= 0.0 => (c_mesh * v_n + f_e).max(0.0),
            MeshDampingModel::Contact if k_e > 0.0 => (c_mesh * v_n + f_e).min(0.0),
            MeshDampingModel::Contact => 0.0,
        };
        MeshState {
            x_n,
            v_n,
            force,
            k_m,
            k_engaged: k_e,
            e: ex.e,
            e_wear: ex.e_wear,
            sample: ex.sample,
        }
    }

    /// Total mechanical energy for the [`Switches::conservative`] model (cage fixed at angle
    /// 0, constant commanded speed), J: kinetic + shafts + mesh ½ k̄_m x_n² + bearings − T₁θ₁z
    /// + T₂θ₂z. Conserved by the exact flow; a test reference, not a hot-loop function.
    pub fn conservative_energy(&self, k_mean: f64, y: &[f64; N_STATE]) -> f64 {
        let mut e = 0.0;
        let v = |d: usize| y[N_DOF + d];
        for bj in 0..4 {
            let o = Dof::bearing_x(bj);
            for k in 0..3 {
                e += 0.5 * self.bearing_mass[bj] * v(o + k).powi(2);
            }
            e += self.bearings.potential(bj, [y[o], y[o + 1], y[o + 2]]);
        }
        for (g, body) in self.gears.iter().enumerate() {
            let o = Dof::gear_x(g);
            let inertia = [
                body.mass, body.mass, body.mass, body.i_d, body.i_d, body.i_p,
            ];
            for (k, &i) in inertia.iter().enumerate() {
                e += 0.5 * i * v(o + k).powi(2);
            }
            for j in 0..2 {
                let bj = 2 * g + j;
                let s = &self.segments[bj];
                let ob = Dof::bearing_x(bj);
                e += 0.5 * s.k_lat * ((y[o] - y[ob]).powi(2) + (y[o + 1] - y[ob + 1]).powi(2));
                e += 0.5 * s.k_ax * (y[o + 2] - y[ob + 2]).powi(2);
                e += 0.5 * s.k_tilt * (y[o + 3].powi(2) + y[o + 4].powi(2));
            }
        }
        let grad = self.mesh_gradient();
        let mut x = 0.0;
        for (g, gr) in grad.iter().enumerate() {
            for (k, &c) in gr.iter().enumerate() {
                x += c * y[Dof::gear_x(g) + k];
            }
        }
        e += 0.5 * k_mean * x * x;
        e - self.torque_in * y[Dof::G1RZ.pos()] + self.torque_load * y[Dof::G2RZ.pos()]
    }
}

impl ModelAt<'_> {
    /// Mesh phase (mesh periods) and its rate (1/s) at time t inside the step.
    #[inline]
    pub fn phase_at(&self, t: f64) -> (f64, f64) {
        let k = &self.kin;
        let tau = t - k.t0;
        let zf = self.model.z1 / (2.0 * PI);
        let phase = k.phase0 + zf * tau * (k.omega0 + 0.5 * k.accel * tau);
        (phase, zf * (k.omega0 + k.accel * tau))
    }

    /// Mesh quantities at time t and state y.
    pub fn mesh_state(&self, t: f64, y: &[f64; N_STATE]) -> MeshState {
        let (phase, rate) = self.phase_at(t);
        self.model
            .mesh_state(self.tables, self.kin.k_mean, y, phase, rate)
    }
}

impl OdeSystem<N_STATE> for ModelAt<'_> {
    /// The equations of motion. On x86-64 CPUs with AVX2 + FMA (detected at run time) the
    /// whole evaluation runs in a copy compiled for those features; elsewhere in the portable
    /// one. The two differ only in the fused multiply–adds of the roller x^(10/9).
    #[inline]
    fn rhs(&self, t: f64, y: &[f64; N_STATE], dy: &mut [f64; N_STATE]) {
        #[cfg(target_arch = "x86_64")]
        if self.model.bearings.uses_avx2_fma() {
            // SAFETY: the CPU supports AVX2 and FMA (checked when the bearings were built).
            unsafe { self.rhs_avx2_fma(t, y, dy) };
            return;
        }
        self.rhs_impl(t, y, dy, |cage, angles, out| {
            self.model.bearings.forces(cage, angles, out)
        });
    }
}

impl ModelAt<'_> {
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn rhs_avx2_fma(&self, t: f64, y: &[f64; N_STATE], dy: &mut [f64; N_STATE]) {
        // The closure inherits this function's target features.
        self.rhs_impl(t, y, dy, |cage, angles, out| {
            self.model.bearings.forces_avx2_fma(cage, angles, out)
        });
    }

    #[inline(always)]
    fn rhs_impl(
        &self,
        t: f64,
        y: &[f64; N_STATE],
        dy: &mut [f64; N_STATE],
        bearing_forces: impl Fn(&[[f64; 3]; 4], &[[f64; 3]; 4], &mut [Force3; 4]),
    ) {
        let m = self.model;
        let kin = &self.kin;
        let sw = &m.switches;
        let mut q = [0.0; N_DOF];
        // The RK4 stage nearest t (exact at the stage times τ = 0, h/2, h).
        let tau = t - kin.t0;
        let stage = if tau < 0.25 * kin.h {
            0
        } else if tau < 0.75 * kin.h {
            1
        } else {
            2
        };
        // --- mesh ---
        let ms = m.mesh_state_at(self.tables, &kin.stages[stage], kin.k_mean, kin.c_mesh, y);
        let f = ms.force;
        let grad = m.mesh_gradient();
        for (g, gr) in grad.iter().enumerate() {
            let o = Dof::gear_x(g);
            for (k, &c) in gr.iter().enumerate() {
                q[o + k] -= f * c;
            }
        }
        if sw.friction {
            let s = &ms.sample;
            let ff = s.friction_force * f;
            let tilt = s.friction_tilt_arm * f;
            q[Dof::G1X.pos()] += ff * m.cos_at;
            q[Dof::G1Y.pos()] -= ff * m.sin_at;
            q[Dof::G2X.pos()] -= ff * m.cos_at;
            q[Dof::G2Y.pos()] += ff * m.sin_at;
            q[Dof::G1RZ.pos()] -= s.friction_arm1 * f;
            q[Dof::G2RZ.pos()] += s.friction_arm2 * f;
            q[Dof::G1RX.pos()] += tilt * m.sin_at;
            q[Dof::G1RY.pos()] += tilt * m.cos_at;
            q[Dof::G2RX.pos()] -= tilt * m.sin_at;
            q[Dof::G2RY.pos()] -= tilt * m.cos_at;
        }
        // --- torques ---
        q[Dof::G1RZ.pos()] += m.torque_in;
        q[Dof::G2RZ.pos()] -=
            m.torque_load + m.c_reg * y[Dof::G2RZ.vel()] + m.k_reg * y[Dof::G2RZ.pos()];
        // --- shafts ---
        for (bj, s) in m.segments.iter().enumerate() {
            let og = Dof::gear_x(bj / 2);
            let ob = Dof::bearing_x(bj);
            for k in 0..2 {
                let fl = s.k_lat * (y[og + k] - y[ob + k])
                    + s.c_lat * (y[N_DOF + og + k] - y[N_DOF + ob + k]);
                q[og + k] -= fl;
                q[ob + k] += fl;
            }
            let fa =
                s.k_ax * (y[og + 2] - y[ob + 2]) + s.c_ax * (y[N_DOF + og + 2] - y[N_DOF + ob + 2]);
            q[og + 2] -= fa;
            q[ob + 2] += fa;
            for k in 3..5 {
                q[og + k] -= s.k_tilt * y[og + k] + s.c_tilt * y[N_DOF + og + k];
            }
        }
        // --- bearings (cage frame) ---
        let rot = &kin.cage[stage];
        let mut cage = [[0.0; 3]; 4];
        for (bj, c) in cage.iter_mut().enumerate() {
            let (co, si) = rot[bj];
            let o = Dof::bearing_x(bj);
            *c = [
                co * y[o] + si * y[o + 1],
                -si * y[o] + co * y[o + 1],
                y[o + 2],
            ];
        }
        let mut fb: [Force3; 4] = [[0.0; 3]; 4];
        bearing_forces(&cage, &kin.angles[stage], &mut fb);
        for (bj, f) in fb.iter().enumerate() {
            let (co, si) = rot[bj];
            let o = Dof::bearing_x(bj);
            let cb = m.bearing_damping[bj];
            q[o] += co * f[0] - si * f[1] - cb * y[N_DOF + o];
            q[o + 1] += si * f[0] + co * f[1] - cb * y[N_DOF + o + 1];
            q[o + 2] += f[2] - cb * y[N_DOF + o + 2];
        }
        // --- Newton ---
        dy[..N_DOF].copy_from_slice(&y[N_DOF..]);
        for (bj, &inv) in m.inv_bearing_mass.iter().enumerate() {
            let o = Dof::bearing_x(bj);
            for k in 0..3 {
                dy[N_DOF + o + k] = q[o + k] * inv;
            }
        }
        for (g, &[inv_m, inv_d, inv_p]) in m.inv_gear.iter().enumerate() {
            let o = Dof::gear_x(g);
            for k in 0..3 {
                dy[N_DOF + o + k] = q[o + k] * inv_m;
            }
            for k in 3..5 {
                dy[N_DOF + o + k] = q[o + k] * inv_d;
            }
            let accel = if g == 0 {
                kin.accel
            } else {
                kin.accel * m.ratio
            };
            dy[N_DOF + o + 5] = q[o + 5] * inv_p - accel;
        }
    }
}
