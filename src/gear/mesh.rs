//! The sliced helical mesh: load sharing, wear evolution, wear transmission error, friction,
//! and the mesh tables the dynamics samples.
//!
//! # Model
//! The face width b is cut into S slices of width Δb; slice j (axial position z_j from the
//! front face, centre of the slice) is a spur gear pair whose contact lags by the helix: at
//! engagement coordinate ψ (mesh periods since the tooth pair entered) its contact point is at
//! path position u_j = ψ p_bt − z_j tan β_b, in contact while 0 ≤ u_j ≤ L (L = ε_α p_bt).
//! Each slice pair's stiffness k_j(u) is the potential-energy series of
//! [`super::stiffness`] with both teeth's worn thickness; a tooth pair's stiffness is
//! K(ψ) = Σ_j k_j(u_j(ψ)), the mesh stiffness k_m(φ) = Σ_i K(φ + i) over the pairs in contact
//! at mesh phase φ ∈ [0, 1), and LSF_i = K(φ + i) / k_m(φ).
//!
//! **Direction.** k_m is the stiffness along the *normal* line of action: it relates the normal
//! mesh force F_n to the deflection x_n along the normal line of action, which is the coordinate
//! the dynamics uses (SPEC §5). Each slice's tooth bodies and fillet foundations are computed
//! as a spur tooth in the transverse plane (k_t, width Δb) and projected: a normal force F_n has
//! the transverse component F_n cos β_b, which deflects the slice by δ_t = F_n cos β_b / k_t
//! along the transverse line of action, i.e. δ_n = δ_t cos β_b along the normal one, so
//! 1/k_n = cos² β_b / k_t. The Hertzian term acts along the normal over the slice's true
//! contact-line length Δb / cos β_b.
//!
//! **Load.** The normal force F_n = T / (r_b1 cos β_b) from the pinion torque T; pair i carries
//! LSF_i F_n, spread uniformly over its contact-line length (its slices in contact × Δb / cos β_b).
//!
//! **Wear.** Per slice and profile point, for both gears, by [`super::wear`]; N_s is split into
//! `wear_steps` equal steps, and the LSF is recomputed from the worn stiffness at each step, so
//! the load follows the wear. The increments are non-negative: wear never decreases.
//!
//! **Wear gaps and the wear transmission error.** The separation a worn pair adds along the
//! line of action is the sum of the two flanks' wear at the contact; along the pair's contact
//! line the point with the least wear touches first, so pair i has the gap
//! e_Lb,i = min over its contact line of (h_w1 + h_w2) (SPEC §2; the minimum is taken over the
//! continuous contact line, each slice's stretch of it included, not only at slice centres).
//!
//! *Deviation from SPEC §2's total.* SPEC §2 adds the pairs' gaps, e_wear = Σ_i e_Lb,i. The
//! pairs in contact are springs in *parallel*: they share one approach δ of the gear bodies
//! along the line of action, and pair i carries k_i max(δ − e_Lb,i, 0) — a worn pair touches
//! only once the approach has closed its gap (the contact condition of the loaded-TE models
//! with profile deviations: Chen & Shao, Mech. Mach. Theory 62 (2013) 63–74; Ding & Kahraman,
//! J. Sound Vib. 307 (2007) 662–679, for worn spur gears). Summing gaps of parallel pairs has no
//! kinematic meaning, and it makes e_wear jump by a whole pair's gap each time a pair enters or
//! leaves (284–851 µm p-p at N_s = 1e8…3e8, 17–50× the static deflection). So:
//! - the *unloaded* wear TE is e_wear(φ) = min_i e_Lb,i: the least-worn pair sets the
//!   separation at first contact (a uniform wear depth only shifts the gear angle);
//! - each pair keeps its relative gap r_i = e_Lb,i − e_wear ≥ 0, and the worn pairs lose load
//!   share according to the instantaneous approach; [`loaded_approach`] solves the static case;
//! - the loaded static TE under the nominal load, e_wear + δ(φ), is reported beside it.
//!
//! **Per-slice contact.** Along a pair's contact line the wear differs (nothing at the pitch
//! line, most near root and tip; 0 … 673 µm within one pair's line at N_s = 2e8): a worn pair
//! does not engage its whole line at its least-worn point. Each slice in contact is a spring
//! k_ij with its own gap s_ij = g_ij − e_Lb,i past the pair's first contact (g_ij the least
//! summed wear over the slice's stretch of the line, [`MeshModel::pair_contact`]), so the
//! drive-flank force at approach a is Σ_i Σ_j k_ij max(a − r_i − s_ij, 0): the engaged length,
//! the stiffness and the loaded TE grow with the load and depend on how deep the wear is. The
//! static solution ([`MeshCurves::loaded_te`], [`MeshCurves::loaded_share`]) takes every slice;
//! the dynamics evaluates the same sum from the tables ([`MeshTables::drive_force`]: per table
//! interval and pair, the slices sorted by gap, weights and gaps linear across the interval;
//! a scan that stops at the first slice not reached). A pair whose slices share one gap (no
//! wear, uniform wear) is one spring k_i max(a − r_i, 0), bit for bit as before.
//!
//! e_wear is fitted with a fifth-order Fourier series as the study does; the tables carry the
//! fit, k_i, r_i and the spread max_j s_ij per pair (linearly interpolated) and the slices'
//! laws. The friction columns weight the pairs by their static loaded share (= LSF_i =
//! k_i / k_m when healthy). The LSF of SPEC §3 (k_i / k_m) is kept for the wear evolution and
//! the reports, so the TVMS figures of Table 2 are unchanged.

use std::f64::consts::PI;

use super::fault::{faulted_slice_stiffness, ToothFault};
use super::friction::FrictionLaw;
use super::friction::FrictionParams;
use super::geometry::GearGeometry;
use super::material::Material;
use super::teeth::{hunting_period, FlankErrors, GearSide, ToothLayer};
use super::wear::{archard_depth_per_cycle, slip_ratios, WearParams};

/// Order of the Fourier fit of the wear transmission error (the study's choice).
pub const WEAR_TE_FOURIER_ORDER: usize = 5;

/// Most tooth pairs in contact at once that the tables carry (the geometry refuses
/// ε_α + ε_β > MAX_PAIRS).
pub const MAX_PAIRS: usize = 4;

/// Numerical discretisation of the mesh model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshDiscretisation {
    /// Slices along the face width.
    pub slices: usize,
    /// Points along the path of contact (wear profiles, tooth compliance tables).
    pub profile_points: usize,
    /// Points per mesh period in the mesh tables.
    pub table_points: usize,
}

/// Operating point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Operating {
    /// Torque on the pinion shaft, N·m (the wheel carries it × z₂/z₁).
    pub load_torque: f64,
    /// Pinion speed, rad/s.
    pub pinion_speed: f64,
    /// Wear level N_s: mesh cycles of each pinion tooth, dimensionless.
    pub wear_cycles: f64,
}

/// Everything [`MeshModel`] is built from (SI), the geometry already derived and checked.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshParams {
    /// The gear pair.
    pub geometry: GearGeometry,
    /// Material of both gears.
    pub material: Material,
    /// Wear law constants.
    pub wear: WearParams,
    /// Friction law constants.
    pub friction: FrictionParams,
    /// Slices, profile points and table points.
    pub discretisation: MeshDiscretisation,
    /// Load, speed and wear level.
    pub operating: Operating,
}

/// Wear depths of both gears, per slice and profile point, for a wear level.
#[derive(Debug, Clone, PartialEq)]
pub struct WearState {
    /// N_s: mesh cycles of each pinion tooth.
    pub cycles: f64,
    /// Pinion wear depth, m, indexed `[slice * P + k]` at path position u_k.
    pub pinion: Vec<f64>,
    /// Wheel wear depth, m, same indexing (the wheel flank point that meets u_k).
    pub wheel: Vec<f64>,
}

/// The mesh model of one gear pair (immutable; wear states and tables are values).
#[derive(Debug, Clone)]
pub struct MeshModel {
    pub geo: GearGeometry,
    params: MeshParams,
    law: FrictionLaw,
    disc: MeshDiscretisation,
    /// Slice width Δb, m.
    pub slice_width: f64,
    /// Axial slice centres z_j from the front face, m.
    pub slice_z: Vec<f64>,
    /// Path positions u_k of the profile grid, m.
    pub u: Vec<f64>,
    /// Number of tooth pairs that can be in contact at once, ⌈ε_α + ε_β⌉.
    pub pairs: usize,
}

/// Stiffness of every slice pair at every profile point for one wear state (N/m).
#[derive(Debug, Clone)]
pub struct SliceStiffness {
    /// `[slice * P + k]`.
    pub k: Vec<f64>,
}

/// One period of the mesh, sampled at `phase = n / N`.
#[derive(Debug, Clone)]
pub struct MeshCurves {
    /// Mesh phase φ of each row, mesh periods in [0, 1).
    pub phase: Vec<f64>,
    /// k_m(φ), N/m.
    pub k_m: Vec<f64>,
    /// K(φ + i) per pair, N/m, `[n * pairs + i]`.
    pub k_pair: Vec<f64>,
    /// Unloaded wear transmission error e_wear(φ) = min_i e_Lb,i (raw, before the Fourier
    /// fit), m (0 healthy).
    pub e_wear: Vec<f64>,
    /// Relative wear gap r_i = e_Lb,i − e_wear ≥ 0 per pair, m, `[n * pairs + i]` (0 out of
    /// contact).
    pub gap: Vec<f64>,
    /// Spread s_i = max_j s_ij of each pair's slice gaps, m, `[n * pairs + i]`: the approach
    /// past the pair's first contact at which its whole contact line is engaged.
    pub spread: Vec<f64>,
    /// Each pair's slices in contact, `[n * pairs + i]`: (slice j, weight k_ij / k_i, gap
    /// s_ij past the pair's first contact, m).
    pub slices: Vec<Vec<(usize, f64, f64)>>,
    /// Loaded static TE under the nominal normal load F_n, e_wear + δ with
    /// Σ_ij k_ij max(δ − r_i − s_ij, 0) = F_n over every slice in contact, m (F_n / k_m when
    /// healthy).
    pub loaded_te: Vec<f64>,
    /// Static loaded share of each pair under F_n, Σ_j k_ij max(δ − r_i − s_ij, 0) / F_n,
    /// `[n * pairs + i]` (= LSF_i = k_i / k_m when healthy; Σ_i = 1).
    pub loaded_share: Vec<f64>,
}

/// Friction of one side (approach or recess) of one tooth pair at one phase.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct FrictionPart {
    /// Share of the total normal load carried by this part (LSF × share of the contact line).
    load: f64,
    /// Mean unclamped µ* at the reference speed.
    mu_ref: f64,
    /// Sign of v_s = V₁ − V₂ (+1 recess, −1 approach).
    sign: f64,
    /// Mean roll distance on the pinion, m (friction arm about the pinion axis).
    rho1: f64,
    /// Mean roll distance on the wheel, m.
    rho2: f64,
    /// Mean axial position from the face centre, m (arm of the tilting moment).
    z: f64,
}

/// Columns of a mesh-table row (see [`MeshSample`] for their meaning and units): k_m, e_wear,
/// five friction columns, then k_i, r_i and s_i of [`MAX_PAIRS`] pairs (the slices' laws are
/// a table of their own, read only where a pair's slices differ).
const COLS: usize = 7 + 3 * MAX_PAIRS;
/// First column of the pair stiffnesses k_i.
const COL_K_PAIR: usize = 7;
/// First column of the relative gaps r_i.
const COL_GAP: usize = 7 + MAX_PAIRS;
/// First column of the spreads s_i.
const COL_SPREAD: usize = 7 + 2 * MAX_PAIRS;

/// What the dynamics reads at one mesh phase.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MeshSample {
    /// Mesh stiffness k_m, N/m (along the line of action).
    pub k_m: f64,
    /// Wear transmission error e_wear (Fourier fit), m.
    pub e_wear: f64,
    /// Friction force per unit mesh force, Σ LSF·share·µ·sgn(v_s), dimensionless. The friction
    /// on the pinion is −this × F_m along the sliding direction t (perpendicular to the line of
    /// action in the transverse plane, in the direction the contact point moves along the pinion
    /// flank from root to tip), and +this × F_m on the wheel.
    pub friction_force: f64,
    /// Friction moment arm sum about the pinion axis, Σ (…)·ρ₁, m: moment on the pinion per
    /// unit mesh force is −this (about +z, the pinion's driving sense).
    pub friction_arm1: f64,
    /// Friction moment arm sum about the wheel axis, Σ (…)·ρ₂, m.
    pub friction_arm2: f64,
    /// Friction tilting arm sum, Σ (…)·z, m (z from the face centre).
    pub friction_tilt_arm: f64,
    /// Load-weighted mean friction coefficient, dimensionless (ground truth).
    pub mu_mean: f64,
    /// Stiffness of each tooth pair k_i, N/m (pair i at engagement φ + i; 0 out of contact;
    /// Σ_i k_i = k_m).
    pub k_pair: [f64; MAX_PAIRS],
    /// Relative wear gap of each pair r_i = e_Lb,i − e_wear ≥ 0, m.
    pub gap: [f64; MAX_PAIRS],
    /// Spread of each pair's slice gaps s_i = max_j s_ij, m: the approach past the pair's
    /// first contact at which its whole contact line is engaged (0: it engages at once).
    pub spread: [f64; MAX_PAIRS],
    /// The table interval the sample lies in and the fraction across it, for the slices'
    /// laws ([`MeshTables::drive_force`]).
    pub interval: u32,
    pub frac: f64,
}

impl MeshSample {
    /// Elastic drive-flank force of the pairs as single springs at approach `a` (m) past the
    /// unloaded first contact: Σ_i k_i max(a − r_i, 0), N, with the engaged stiffness
    /// Σ_i k_i \[a > r_i\], N/m — the law of pairs whose slices share one gap; the dynamics
    /// uses [`MeshTables::drive_force`], which adds the slices' own gaps.
    #[inline(always)]
    pub fn drive_force(&self, a: f64) -> (f64, f64) {
        let (mut f, mut k) = (0.0, 0.0);
        for i in 0..MAX_PAIRS {
            let d = a - self.gap[i];
            if d > 0.0 {
                f += self.k_pair[i] * d;
                k += self.k_pair[i];
            }
        }
        (f, k)
    }
}

/// One slice of a pair across one table interval: its gap past the pair's first contact
/// s = s_a + f·ds (m) and its weight w = w_a + f·dw (k_ij / k_i) at fraction f, linear between
/// the interval's rows, and the least of its gap at both rows, `lo` (the order of a pair's
/// entries: a scan stops at the first entry with lo ≥ d).
#[derive(Debug, Clone, Copy, PartialEq)]
struct LawEntry {
    lo: f64,
    s_a: f64,
    ds: f64,
    w_a: f64,
    dw: f64,
}

/// One slice's share of a tooth pair's contact at one engagement: its stiffness k_ij (N/m,
/// the part of the slice in contact) and its wear gap g_ij (m), the least summed wear of both
/// flanks over its stretch of the contact line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SliceContact {
    /// Slice index j.
    pub slice: usize,
    /// k_ij, N/m.
    pub k: f64,
    /// g_ij, m (absolute: the pair's gap e_Lb,i is the least of them).
    pub gap: f64,
    /// Length of the slice's contact line in contact, m.
    pub length: f64,
}

/// The force Σ_j k_j max(d − g_j, 0) (N) of slices in parallel at approach `d` (m) measured
/// from the same origin as their gaps, and the number of slices engaged: the law
/// [`MeshTables::drive_force`] evaluates at the table rows.
pub fn slice_force(slices: &[SliceContact], d: f64) -> (f64, usize) {
    slices.iter().fold((0.0, 0), |(f, n), c| {
        if d > c.gap {
            (f + c.k * (d - c.gap), n + 1)
        } else {
            (f, n)
        }
    })
}

/// A pair's spread s_i and its slices (j, k_ij / k_i, s_ij past its first contact); spread 0
/// when its slices share one gap.
fn engagement_law(slices: &[SliceContact]) -> (f64, Vec<(usize, f64, f64)>) {
    let k: f64 = slices.iter().map(|c| c.k).sum();
    let g0 = slices.iter().map(|c| c.gap).fold(f64::INFINITY, f64::min);
    let s = slices.iter().map(|c| c.gap - g0).fold(0.0, f64::max);
    if k.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return (0.0, Vec::new());
    }
    let law = slices
        .iter()
        .map(|c| (c.slice, c.k / k, c.gap - g0))
        .collect();
    (s, law)
}

/// Static approach δ (m) of tooth pairs in parallel, stiffnesses `k` (N/m) and initial gaps
/// `g` (m), under the normal force `force` (N): the root of Σ_i k_i max(δ − g_i, 0) = F
/// (loaded transmission error with profile deviations, e.g. Chen & Shao 2013). The left side
/// is piecewise linear and increasing in δ, so the pairs are taken in order of their gaps until
/// the next gap lies beyond the solution. Pairs with k_i ≤ 0 do not count; `force` ≤ 0 gives
/// the smallest gap (first contact); no pair at all gives +∞.
pub fn loaded_approach(k: &[f64], g: &[f64], force: f64) -> f64 {
    let mut pairs: Vec<(f64, f64)> = k
        .iter()
        .zip(g)
        .filter(|(&ki, _)| ki > 0.0)
        .map(|(&ki, &gi)| (gi, ki))
        .collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let Some(&(g0, _)) = pairs.first() else {
        return f64::INFINITY;
    };
    if force <= 0.0 {
        return g0;
    }
    let (mut k_sum, mut kg_sum) = (0.0, 0.0);
    for (idx, &(gi, ki)) in pairs.iter().enumerate() {
        k_sum += ki;
        kg_sum += ki * gi;
        let delta = (force + kg_sum) / k_sum;
        match pairs.get(idx + 1) {
            Some(&(g_next, _)) if delta > g_next => continue,
            _ => return delta,
        }
    }
    unreachable!("the last pair returns")
}

/// Mesh tables for one wear level: everything the dynamics samples in its hot loop, over one
/// mesh period at N points, linearly interpolated.
#[derive(Debug, Clone)]
pub struct MeshTables {
    /// N + 1 rows (the last repeats the first) of COLS values.
    rows: Vec<f64>,
    /// The slices' laws of the pairs whose slices differ, interval by interval.
    laws: Vec<LawEntry>,
    /// `[interval * MAX_PAIRS + i]`: the range of pair i's entries in `laws` across table
    /// interval [row, row + 1]; empty where the pair's slices share one gap at both rows.
    law_range: Vec<[u32; 2]>,
    n: usize,
    pairs: usize,
    lsf: Vec<f64>,
    parts: Vec<FrictionPart>,
    law: FrictionLaw,
    /// Pinion speed the friction columns currently refer to, rad/s.
    speed: f64,
    reference_speed: f64,
    /// Fourier coefficients of e_wear: [a0, a1, b1, …, a5, b5], m.
    pub wear_te_fourier: [f64; 2 * WEAR_TE_FOURIER_ORDER + 1],
    /// Raw wear TE at the table points (m), before the fit.
    pub wear_te_raw: Vec<f64>,
    /// Loaded static TE under the nominal load at the table points, m ([`MeshCurves::loaded_te`]).
    pub loaded_te: Vec<f64>,
    /// Wear level these tables are for.
    pub wear_cycles: f64,
    /// Per-tooth state over the hunting period (manufacturing errors, faulted teeth); `None`:
    /// every tooth alike, the excitation repeats every mesh period.
    teeth: Option<Box<ToothLayer>>,
}

fn interp(xs_step: f64, ys: &[f64], x: f64) -> f64 {
    // Uniform grid ys[k] at k*xs_step; x inside [0, (len-1) step].
    let t = x / xs_step;
    let k = (t.floor() as usize).min(ys.len() - 2);
    let f = t - k as f64;
    ys[k] + (ys[k + 1] - ys[k]) * f
}

impl MeshModel {
    /// Builds the model (`config::Params::mesh_params` hands out the parameters).
    pub fn new(params: &MeshParams) -> Self {
        let geo = params.geometry.clone();
        let disc = params.discretisation;
        let s = disc.slices;
        let slice_width = geo.face_width / s as f64;
        let slice_z = (0..s).map(|j| (j as f64 + 0.5) * slice_width).collect();
        let p = disc.profile_points;
        let u = (0..p)
            .map(|k| geo.path_length * k as f64 / (p - 1) as f64)
            .collect();
        let pairs = geo.eps_total().ceil() as usize;
        Self {
            law: FrictionLaw::new(&params.friction),
            geo,
            params: params.clone(),
            disc,
            slice_width,
            slice_z,
            u,
            pairs,
        }
    }

    /// The parameters the model was built with.
    pub fn params(&self) -> &MeshParams {
        &self.params
    }

    fn du(&self) -> f64 {
        self.geo.path_length / (self.disc.profile_points - 1) as f64
    }

    /// Path shift of slice j, z_j tan β_b (m).
    fn shift(&self, j: usize) -> f64 {
        self.slice_z[j] * self.geo.base_helix_angle.tan()
    }

    /// Normal load from the pinion torque, F_n = T / (r_b1 cos β_b), N.
    pub fn normal_load(&self) -> f64 {
        self.normal_load_for(self.params.operating.load_torque)
    }

    /// Normal load the wear accrued under (`wear_load_torque_nm`, else the operating
    /// torque), N.
    pub fn wear_normal_load(&self) -> f64 {
        let p = &self.params;
        self.normal_load_for(p.wear.load_torque.unwrap_or(p.operating.load_torque))
    }

    fn normal_load_for(&self, torque: f64) -> f64 {
        torque / (self.geo.pinion.r_base * self.geo.base_helix_angle.cos())
    }

    /// A healthy wear state.
    pub fn healthy(&self) -> WearState {
        let n = self.disc.slices * self.disc.profile_points;
        WearState {
            cycles: 0.0,
            pinion: vec![0.0; n],
            wheel: vec![0.0; n],
        }
    }

    /// Slice-pair stiffness at every profile point for a wear state (the healthy case of
    /// [`super::fault::faulted_slice_stiffness`]).
    pub fn slice_stiffness(&self, wear: &WearState) -> SliceStiffness {
        faulted_slice_stiffness(self, wear, None, None)
    }

    /// Slice j's contact at engagement coordinate ψ (mesh periods): its path position
    /// (clamped into [0, L]) and the fraction of the slice's width in contact. A slice spans
    /// Δb tan β_b of path; counting the part of it inside the path of contact (instead of
    /// switching whole slices at their centres) makes K(ψ) continuous as lines enter and leave.
    fn slice_u(&self, j: usize, psi: f64) -> Option<(f64, f64)> {
        let u = psi * self.geo.base_pitch - self.shift(j);
        let half = 0.5 * self.slice_width * self.geo.base_helix_angle.tan();
        let l = self.geo.path_length;
        if half == 0.0 {
            // Spur (β = 0): the slice's contact line is a point of the path, in contact with
            // its whole width for 0 < u ≤ L: the β → 0 limit of the fraction below (a helical
            // pair enters at the front face first, so at ψ = 0 it is not yet in contact, and
            // at ψ p_bt = L every slice still is).
            return (u > 0.0 && u <= l).then_some((u, 1.0));
        }
        let inside = (u + half).min(l) - (u - half).max(0.0);
        if inside <= 0.0 {
            return None;
        }
        Some((u.clamp(0.0, l), (inside / (2.0 * half)).min(1.0)))
    }

    /// Slice j's contact at engagement ψ split at the pitch point, where the sliding reverses:
    /// (path position of the part's middle, m; fraction of the slice's width) of its approach
    /// part (before the pitch point, v₁ < v₂) and of its recess part, `None` where a part is
    /// empty. On a helical pair the slice's contact segment spans Δb tan β_b of path and crosses
    /// the pitch point gradually, so the pair's friction reverses continuously as its contact
    /// line sweeps across the pitch line, as a continuous line does (whole slices switching
    /// side at their centres made it step N_s times per mesh period, by ≈ 2 µ F_n / N_s each).
    /// On a spur pair the slice is a point of the path, on one side: its whole line reverses at
    /// once.
    fn slice_sides(&self, j: usize, psi: f64) -> [Option<(f64, f64)>; 2] {
        let half = 0.5 * self.slice_width * self.geo.base_helix_angle.tan();
        if half == 0.0 {
            let Some((u, frac)) = self.slice_u(j, psi) else {
                return [None, None];
            };
            let (rho1, rho2) = self.geo.roll_distances(u);
            let omega1 = self.params.operating.pinion_speed;
            let recess = omega1 * rho1 >= omega1 * self.geo.speed_ratio() * rho2;
            return if recess {
                [None, Some((u, frac))]
            } else {
                [Some((u, frac)), None]
            };
        }
        let u = psi * self.geo.base_pitch - self.shift(j);
        let up = self.geo.pitch_point_u();
        let (lo, hi) = ((u - half).max(0.0), (u + half).min(self.geo.path_length));
        let part =
            |a: f64, b: f64| (b > a).then(|| (0.5 * (a + b), ((b - a) / (2.0 * half)).min(1.0)));
        [part(lo, hi.min(up)), part(lo.max(up), hi)]
    }

    /// Tooth-pair stiffness K(ψ) (N/m) and its number of slices in contact (fractional).
    pub fn pair_stiffness(&self, ks: &SliceStiffness, psi: f64) -> (f64, f64) {
        let p = self.disc.profile_points;
        let du = self.du();
        let mut sum = 0.0;
        let mut count = 0.0;
        for j in 0..self.disc.slices {
            if let Some((u, frac)) = self.slice_u(j, psi) {
                sum += frac * interp(du, &ks.k[j * p..(j + 1) * p], u);
                count += frac;
            }
        }
        (sum, count)
    }

    /// Mesh stiffness k_m(φ) = Σ_i K(φ + i), N/m.
    pub fn mesh_stiffness(&self, ks: &SliceStiffness, phase: f64) -> f64 {
        let phase = phase.rem_euclid(1.0);
        (0..self.pairs)
            .map(|i| self.pair_stiffness(ks, phase + i as f64).0)
            .sum()
    }

    /// Load per unit contact length on the pair at engagement ψ, N/m (zero out of contact).
    fn pair_line_load(&self, ks: &SliceStiffness, psi: f64) -> f64 {
        let (k, count) = self.pair_stiffness(ks, psi);
        if count <= 0.0 || k <= 0.0 {
            return 0.0;
        }
        let lsf = k / self.mesh_stiffness(ks, psi);
        let length = count * self.slice_width / self.geo.base_helix_angle.cos();
        lsf * self.wear_normal_load() / length
    }

    /// Wear state after N_s = `cycles`, from healthy, in `wear_steps` load-redistribution steps.
    pub fn wear_after(&self, cycles: f64) -> WearState {
        let mut state = self.healthy();
        let steps = if cycles > 0.0 {
            self.params.wear.steps
        } else {
            0
        };
        for _ in 0..steps {
            self.advance_wear(&mut state, cycles / steps as f64);
        }
        state
    }

    /// Adds `cycles` mesh cycles of wear at the current load distribution.
    pub fn advance_wear(&self, state: &mut WearState, cycles: f64) {
        let ks = self.slice_stiffness(state);
        let (s, p) = (self.disc.slices, self.disc.profile_points);
        let mat = &self.params.material;
        let k_s = self.params.wear.coefficient;
        let ratio = self.geo.speed_ratio();
        let cb = self.geo.base_helix_angle.cos();
        for j in 0..s {
            for kk in 0..p {
                let psi = (self.u[kk] + self.shift(j)) / self.geo.base_pitch;
                let q = self.pair_line_load(&ks, psi);
                let (rho1, rho2) = self.geo.roll_distances(self.u[kk]);
                let slip = slip_ratios(rho1, rho2, ratio);
                let (d1, d2) = archard_depth_per_cycle(mat, k_s, q, rho1 / cb, rho2 / cb, slip);
                state.pinion[j * p + kk] += cycles * d1;
                state.wheel[j * p + kk] += cycles * ratio * d2;
            }
        }
        state.cycles += cycles;
    }

    /// Summed wear depth of both flanks at slice j, path position u (m).
    fn total_wear(&self, wear: &WearState, j: usize, u: f64) -> f64 {
        let p = self.disc.profile_points;
        let du = self.du();
        interp(du, &wear.pinion[j * p..(j + 1) * p], u)
            + interp(du, &wear.wheel[j * p..(j + 1) * p], u)
    }

    /// The wear gap of the tooth pair at engagement ψ (mesh periods): SPEC §2's e_Lb, the
    /// least summed wear (h_w1 + h_w2) over its slices in contact (the highest remaining point
    /// touches first), m; `None` when the pair is out of contact.
    pub fn pair_wear_gap(&self, wear: &WearState, psi: f64) -> Option<f64> {
        (0..self.disc.slices)
            .filter_map(|j| {
                self.slice_window(j, psi)
                    .map(|(a, b)| self.total_wear_min(wear, j, a, b))
            })
            .reduce(f64::min)
    }

    /// The slices of the tooth pair at engagement ψ (mesh periods) in contact, with their
    /// stiffness and wear gap (see [`SliceContact`]); empty out of contact. Σ_j k_ij is
    /// [`Self::pair_stiffness`] and min_j g_ij [`Self::pair_wear_gap`].
    pub fn pair_contact(
        &self,
        ks: &SliceStiffness,
        wear: &WearState,
        psi: f64,
    ) -> Vec<SliceContact> {
        let p = self.disc.profile_points;
        let du = self.du();
        let cb = self.geo.base_helix_angle.cos();
        (0..self.disc.slices)
            .filter_map(|j| {
                let (u, frac) = self.slice_u(j, psi)?;
                let (a, b) = self.slice_window(j, psi)?;
                Some(SliceContact {
                    slice: j,
                    k: frac * interp(du, &ks.k[j * p..(j + 1) * p], u),
                    gap: self.total_wear_min(wear, j, a, b),
                    length: frac * self.slice_width / cb,
                })
            })
            .collect()
    }

    /// The stretch [a, b] of the path of contact (m) that slice j's part of the contact line
    /// covers at engagement ψ, clipped to [0, L]; `None` out of contact.
    fn slice_window(&self, j: usize, psi: f64) -> Option<(f64, f64)> {
        let u = psi * self.geo.base_pitch - self.shift(j);
        let half = 0.5 * self.slice_width * self.geo.base_helix_angle.tan();
        let l = self.geo.path_length;
        if half == 0.0 {
            // Spur: the window shrinks to the contact point (see `slice_u`).
            return (u > 0.0 && u <= l).then_some((u, u));
        }
        let (a, b) = ((u - half).max(0.0), (u + half).min(l));
        (b > a).then_some((a, b))
    }

    /// Least summed wear of both flanks of slice j over path positions [a, b], m: the profiles
    /// are linear between grid points, so the minimum is at an end or at a grid point inside.
    fn total_wear_min(&self, wear: &WearState, j: usize, a: f64, b: f64) -> f64 {
        let p = self.disc.profile_points;
        let du = self.du();
        let (w1, w2) = (
            &wear.pinion[j * p..(j + 1) * p],
            &wear.wheel[j * p..(j + 1) * p],
        );
        let mut m = self.total_wear(wear, j, a).min(self.total_wear(wear, j, b));
        let first = (a / du).floor() as usize + 1;
        for k in first..p {
            if k as f64 * du >= b {
                break;
            }
            m = m.min(w1[k] + w2[k]);
        }
        m
    }

    /// Unloaded wear transmission error e_wear(φ) = min over the pairs in contact of their
    /// gaps e_Lb,i, m (raw; see the module doc for why a minimum and not SPEC §2's sum).
    pub fn wear_te(&self, wear: &WearState, phase: f64) -> f64 {
        let phase = phase.rem_euclid(1.0);
        (0..self.pairs)
            .filter_map(|i| self.pair_wear_gap(wear, phase + i as f64))
            .reduce(f64::min)
            .unwrap_or(0.0)
    }

    /// SPEC §2's literal total Σ_i e_Lb,i over the pairs in contact, m: kept for comparison
    /// (the dynamics does not use it; see the module doc).
    pub fn wear_te_sum_of_pairs(&self, wear: &WearState, phase: f64) -> f64 {
        let phase = phase.rem_euclid(1.0);
        (0..self.pairs)
            .filter_map(|i| self.pair_wear_gap(wear, phase + i as f64))
            .sum()
    }

    /// One mesh period of k_m, K per pair and raw e_wear at `n` phases.
    pub fn curves(&self, wear: &WearState, n: usize) -> MeshCurves {
        let ks = self.slice_stiffness(wear);
        let phase: Vec<f64> = (0..n).map(|k| k as f64 / n as f64).collect();
        let mut k_pair = Vec::with_capacity(n * self.pairs);
        let mut k_m = Vec::with_capacity(n);
        for &ph in &phase {
            let mut sum = 0.0;
            for i in 0..self.pairs {
                let (k, _) = self.pair_stiffness(&ks, ph + i as f64);
                k_pair.push(k);
                sum += k;
            }
            k_m.push(sum);
        }
        let f_n = self.normal_load();
        let mut e_wear = Vec::with_capacity(n);
        let mut gap = Vec::with_capacity(n * self.pairs);
        let mut spread = Vec::with_capacity(n * self.pairs);
        let mut slices = Vec::with_capacity(n * self.pairs);
        let mut loaded_te = Vec::with_capacity(n);
        let mut loaded_share = Vec::with_capacity(n * self.pairs);
        let mut g = vec![0.0; self.pairs];
        for (row, &ph) in phase.iter().enumerate() {
            let contacts: Vec<Vec<SliceContact>> = (0..self.pairs)
                .map(|i| self.pair_contact(&ks, wear, ph + i as f64))
                .collect();
            for (gi, c) in g.iter_mut().zip(&contacts) {
                *gi = c.iter().map(|c| c.gap).fold(f64::INFINITY, f64::min);
            }
            let e = g.iter().copied().fold(f64::INFINITY, f64::min);
            let e = if e.is_finite() { e } else { 0.0 };
            e_wear.push(e);
            // Every slice in contact is a spring with its own gap; a pair whose slices share
            // one gap is one spring (k_i, r_i), as its slices' sum is (and bit for bit as the
            // pair model was, without wear).
            let (mut ks_row, mut gs_row) = (Vec::new(), Vec::new());
            let row_start = row * self.pairs;
            for (i, (&gi, c)) in g.iter().zip(&contacts).enumerate() {
                let r = if gi.is_finite() { gi - e } else { 0.0 };
                gap.push(r);
                let (s, law) = engagement_law(c);
                spread.push(s);
                slices.push(law);
                if s > 0.0 {
                    ks_row.extend(c.iter().map(|c| c.k));
                    gs_row.extend(c.iter().map(|c| c.gap - e));
                } else {
                    ks_row.push(k_pair[row_start + i]);
                    gs_row.push(r);
                }
            }
            let delta = loaded_approach(&ks_row, &gs_row, f_n);
            loaded_te.push(e + delta);
            // A pair's slices whose gaps the approach has not closed carry nothing.
            for (i, c) in contacts.iter().enumerate() {
                let (s, r) = (spread[row_start + i], gap[row_start + i]);
                let carried = if !delta.is_finite() || f_n <= 0.0 {
                    0.0
                } else if s > 0.0 {
                    slice_force(c, e + delta).0 / f_n
                } else {
                    k_pair[row_start + i] * (delta - r).max(0.0) / f_n
                };
                loaded_share.push(carried);
            }
        }
        MeshCurves {
            phase,
            k_m,
            k_pair,
            e_wear,
            gap,
            spread,
            slices,
            loaded_te,
            loaded_share,
        }
    }

    /// Mesh tables for a wear state at the parameters' speed.
    pub fn tables(&self, wear: &WearState) -> MeshTables {
        let n = self.disc.table_points;
        let curves = self.curves(wear, n);
        let fourier = fourier_fit(&curves.e_wear, WEAR_TE_FOURIER_ORDER);
        let omega1 = self.params.operating.pinion_speed;
        let omega2 = omega1 * self.geo.speed_ratio();
        let f_n = self.normal_load();
        let cb = self.geo.base_helix_angle.cos();
        let half_b = 0.5 * self.geo.face_width;
        let mut lsf = Vec::with_capacity(n * self.pairs);
        let mut parts = Vec::with_capacity(n * self.pairs * 2);
        for (row, &ph) in curves.phase.iter().enumerate() {
            let km = curves.k_m[row];
            let k_row = &curves.k_pair[row * self.pairs..(row + 1) * self.pairs];
            let shares = &curves.loaded_share[row * self.pairs..(row + 1) * self.pairs];
            for (i, (&k_i, &share)) in k_row.iter().zip(shares).enumerate() {
                let psi = ph + i as f64;
                lsf.push(if km > 0.0 { k_i / km } else { 0.0 });
                // The static loaded share: the slices whose gaps the approach has not closed
                // carry no load and no friction (= k_i / k_m without wear).
                let mut acc = [FrictionPart::default(); 2];
                let mut counts = [0.0f64; 2];
                let total: f64 = (0..self.disc.slices)
                    .filter_map(|j| self.slice_u(j, psi).map(|(_, f)| f))
                    .sum();
                let q = if total > 0.0 {
                    share * f_n / (total * self.slice_width / cb)
                } else {
                    0.0
                };
                for j in 0..self.disc.slices {
                    for (side, part) in self.slice_sides(j, psi).into_iter().enumerate() {
                        let Some((u, frac)) = part else {
                            continue;
                        };
                        let (rho1, rho2) = self.geo.roll_distances(u);
                        let (v1, v2) = (omega1 * rho1, omega2 * rho2);
                        let a = &mut acc[side];
                        a.mu_ref += frac * self.law.unclamped(q, v1 - v2, 0.5 * (v1 + v2));
                        a.rho1 += frac * rho1;
                        a.rho2 += frac * rho2;
                        a.z += frac * (self.slice_z[j] - half_b);
                        counts[side] += frac;
                    }
                }
                for side in 0..2 {
                    let c = counts[side];
                    let mut part = FrictionPart::default();
                    if c > 0.0 && total > 0.0 {
                        let cf = c;
                        part = FrictionPart {
                            load: share * cf / total,
                            mu_ref: acc[side].mu_ref / cf,
                            sign: if side == 1 { 1.0 } else { -1.0 },
                            rho1: acc[side].rho1 / cf,
                            rho2: acc[side].rho2 / cf,
                            z: acc[side].z / cf,
                        };
                    }
                    parts.push(part);
                }
            }
        }
        let mut t = MeshTables {
            rows: vec![0.0; (n + 1) * COLS],
            laws: Vec::new(),
            law_range: vec![[0, 0]; n * MAX_PAIRS],
            n,
            pairs: self.pairs,
            lsf,
            parts,
            law: self.law,
            speed: f64::NAN,
            reference_speed: omega1,
            wear_te_fourier: fourier,
            wear_te_raw: curves.e_wear.clone(),
            loaded_te: curves.loaded_te.clone(),
            wear_cycles: wear.cycles,
            teeth: None,
        };
        let pairs = self.pairs;
        for row in 0..n {
            let r = &mut t.rows[row * COLS..(row + 1) * COLS];
            r[0] = curves.k_m[row];
            r[1] = fourier_eval(&t.wear_te_fourier, curves.phase[row]);
            r[COL_K_PAIR..COL_K_PAIR + pairs]
                .copy_from_slice(&curves.k_pair[row * pairs..(row + 1) * pairs]);
            r[COL_GAP..COL_GAP + pairs]
                .copy_from_slice(&curves.gap[row * pairs..(row + 1) * pairs]);
            r[COL_SPREAD..COL_SPREAD + pairs]
                .copy_from_slice(&curves.spread[row * pairs..(row + 1) * pairs]);
        }
        // The slices' laws, interval by interval; the closing row's pair i is row 0's pair i + 1.
        let none = Vec::new();
        let at_row = |row: usize, i: usize| -> &Vec<(usize, f64, f64)> {
            if row < n {
                &curves.slices[row * pairs + i]
            } else if i + 1 < pairs {
                &curves.slices[i + 1]
            } else {
                &none
            }
        };
        for k in 0..n {
            for i in 0..pairs {
                let (a, b) = (at_row(k, i), at_row(k + 1, i));
                if a.iter().chain(b).all(|&(_, _, s)| s == 0.0) {
                    continue;
                }
                let mut entries: Vec<LawEntry> = Vec::with_capacity(a.len().max(b.len()));
                let find = |v: &Vec<(usize, f64, f64)>, j: usize| {
                    v.iter().find(|e| e.0 == j).map(|e| (e.1, e.2))
                };
                let mut js: Vec<usize> = a.iter().chain(b).map(|e| e.0).collect();
                js.sort_unstable();
                js.dedup();
                for j in js {
                    // A slice in contact at one row only enters or leaves with its weight.
                    let (wa, sa, wb, sb) = match (find(a, j), find(b, j)) {
                        (Some((wa, sa)), Some((wb, sb))) => (wa, sa, wb, sb),
                        (Some((wa, sa)), None) => (wa, sa, 0.0, sa),
                        (None, Some((wb, sb))) => (0.0, sb, wb, sb),
                        (None, None) => continue,
                    };
                    entries.push(LawEntry {
                        lo: sa.min(sb),
                        s_a: sa,
                        ds: sb - sa,
                        w_a: wa,
                        dw: wb - wa,
                    });
                }
                entries.sort_by(|x, y| x.lo.total_cmp(&y.lo));
                let start = t.laws.len() as u32;
                t.laws.extend(entries);
                t.law_range[k * MAX_PAIRS + i] = [start, t.laws.len() as u32];
            }
        }
        // The closing row (φ = 1) is the first one with the pairs renumbered: pair i at
        // engagement 1 + i is pair i + 1 at φ = 0, and the last pair has left contact.
        let (head, tail) = t.rows.split_at_mut(n * COLS);
        tail[..COL_K_PAIR].copy_from_slice(&head[..COL_K_PAIR]);
        for i in 0..MAX_PAIRS {
            let (k, r, sp) = if i + 1 < pairs {
                let j = i + 1;
                (
                    head[COL_K_PAIR + j],
                    head[COL_GAP + j],
                    head[COL_SPREAD + j],
                )
            } else {
                (0.0, 0.0, 0.0)
            };
            tail[COL_K_PAIR + i] = k;
            tail[COL_GAP + i] = r;
            tail[COL_SPREAD + i] = sp;
        }
        t.set_speed(omega1);
        t
    }

    /// Tooth-pair stiffness K(ψ) at ψ = s / n for s = 0 … n · pairs, N/m: one tooth pair's
    /// whole engagement, on the grid [`super::teeth::ToothLayer`] samples.
    pub fn pair_curve(&self, ks: &SliceStiffness, n: usize) -> Vec<f64> {
        (0..=n * self.pairs)
            .map(|s| self.pair_stiffness(ks, s as f64 / n as f64).0)
            .collect()
    }

    /// The per-tooth layer for a wear state: the flank deviations and run-out of `errors`
    /// and the faulted teeth of `faults` (gear, tooth, fault: each pair a faulted tooth takes
    /// part in gets its own stiffness curve, at the tables' points per mesh period); `None`
    /// when there is nothing per tooth (the uniform tables then stand alone, bit for bit as
    /// without this call). Deviations given for fewer teeth than the gear has count as zero
    /// for the rest; a tooth listed twice keeps its first fault.
    pub fn tooth_layer(
        &self,
        wear: &WearState,
        errors: &FlankErrors,
        faults: &[(GearSide, usize, ToothFault)],
    ) -> Option<ToothLayer> {
        if errors.is_zero() && faults.is_empty() {
            return None;
        }
        let (z1, z2) = (self.geo.pinion.z as usize, self.geo.wheel.z as usize);
        let h = hunting_period(z1, z2);
        let n = self.disc.table_points;
        let dev = |v: &[f64], t: usize| v.get(t).copied().unwrap_or(0.0);
        let find =
            |side: GearSide, tooth: usize| faults.iter().position(|f| f.0 == side && f.1 == tooth);
        let mut keys: Vec<(Option<usize>, Option<usize>)> = Vec::new();
        let mut curves = Vec::new();
        let mut curve_of = vec![0u32; h];
        let mut pitch_gap = vec![0.0; h];
        for c in 0..h {
            let (p, w) = (c % z1, c % z2);
            pitch_gap[c] = dev(&errors.pinion, p) + dev(&errors.wheel, w);
            let key = (find(GearSide::Pinion, p), find(GearSide::Wheel, w));
            if key == (None, None) {
                continue;
            }
            let idx = match keys.iter().position(|k| *k == key) {
                Some(i) => i,
                None => {
                    let fault = |i: Option<usize>| i.map(|i| &faults[i].2);
                    let ks = faulted_slice_stiffness(self, wear, fault(key.0), fault(key.1));
                    curves.push(self.pair_curve(&ks, n));
                    keys.push(key);
                    keys.len() - 1
                }
            };
            curve_of[c] = idx as u32 + 1;
        }
        let mut faulted: Vec<(GearSide, usize)> = faults.iter().map(|f| (f.0, f.1)).collect();
        faulted.sort();
        faulted.dedup();
        Some(ToothLayer {
            hunting: h,
            pairs: self.pairs,
            n,
            pitch_gap,
            curve_of,
            curves,
            runout: [
                (errors.pinion_runout.0, errors.pinion_runout.1, z1 as f64),
                (errors.wheel_runout.0, errors.wheel_runout.1, z2 as f64),
            ],
            faulted,
        })
    }

    /// Wear evolution and tables in one call.
    pub fn tables_for_wear(&self, cycles: f64) -> MeshTables {
        self.tables(&self.wear_after(cycles))
    }
}

impl MeshTables {
    /// Points per mesh period.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether the tables are empty (never, for built tables).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Adds the per-tooth state (see [`MeshModel::tooth_layer`]); `None` removes it.
    pub fn with_teeth(mut self, teeth: Option<ToothLayer>) -> Self {
        self.teeth = teeth.map(Box::new);
        self
    }

    /// The per-tooth state, if any.
    pub fn teeth(&self) -> Option<&ToothLayer> {
        self.teeth.as_deref()
    }

    /// Mesh periods after which the excitation repeats: the hunting period with per-tooth
    /// state, else 1.
    pub fn hunting_period(&self) -> usize {
        self.teeth.as_ref().map_or(1, |t| t.hunting_period())
    }

    /// Tooth pairs tracked (LSF columns).
    pub fn pairs(&self) -> usize {
        self.pairs
    }

    /// Pinion speed (rad/s) the friction columns refer to.
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// Recomputes the friction columns for pinion speed `omega1` (rad/s): µ* shifts by
    /// −3·scale·log₁₀(ω/ω_ref) (v_s v_e² ∝ ω³), then the clamp. O(N · pairs); call it when the
    /// speed has changed enough to matter (the simulation does it at 0.5 %).
    pub fn set_speed(&mut self, omega1: f64) {
        self.speed = omega1;
        let shift = self.law.speed_shift(omega1 / self.reference_speed);
        let per_row = self.pairs * 2;
        for row in 0..self.n {
            let (mut ff, mut a1, mut a2, mut tilt, mut mu_mean) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for part in &self.parts[row * per_row..(row + 1) * per_row] {
                if part.load == 0.0 {
                    continue;
                }
                let mu = self.law.clamp(part.mu_ref + shift);
                let f = part.load * mu * part.sign;
                ff += f;
                a1 += f * part.rho1;
                a2 += f * part.rho2;
                tilt += f * part.z;
                mu_mean += part.load * mu;
            }
            let r = &mut self.rows[row * COLS + 2..row * COLS + COL_K_PAIR];
            r.copy_from_slice(&[ff, a1, a2, tilt, mu_mean]);
        }
        // The closing row repeats the first one's friction columns (its pair columns are
        // renumbered, see [`MeshModel::tables`]).
        let (head, tail) = self.rows.split_at_mut(self.n * COLS);
        tail[2..COL_K_PAIR].copy_from_slice(&head[2..COL_K_PAIR]);
    }

    /// Everything the dynamics needs at mesh phase `phase` (mesh periods; any real value,
    /// wrapped into [0, 1)). Linear interpolation; no allocation.
    #[inline]
    pub fn sample(&self, phase: f64) -> MeshSample {
        let x = (phase - phase.floor()) * self.n as f64;
        let k = (x as usize).min(self.n - 1);
        let f = x - k as f64;
        let a = &self.rows[k * COLS..k * COLS + COLS];
        let b = &self.rows[(k + 1) * COLS..(k + 1) * COLS + COLS];
        let l = |c: usize| a[c] + (b[c] - a[c]) * f;
        MeshSample {
            k_m: l(0),
            e_wear: l(1),
            friction_force: l(2),
            friction_arm1: l(3),
            friction_arm2: l(4),
            friction_tilt_arm: l(5),
            mu_mean: l(6),
            k_pair: std::array::from_fn(|i| l(COL_K_PAIR + i)),
            gap: std::array::from_fn(|i| l(COL_GAP + i)),
            spread: std::array::from_fn(|i| l(COL_SPREAD + i)),
            interval: k as u32,
            frac: f,
        }
    }

    /// The values of table row `row` (0 ..= N; row N is the closing row at φ = 1), exactly.
    pub(crate) fn sample_row(&self, row: usize) -> MeshSample {
        let a = &self.rows[row * COLS..row * COLS + COLS];
        MeshSample {
            k_m: a[0],
            e_wear: a[1],
            friction_force: a[2],
            friction_arm1: a[3],
            friction_arm2: a[4],
            friction_tilt_arm: a[5],
            mu_mean: a[6],
            k_pair: std::array::from_fn(|i| a[COL_K_PAIR + i]),
            gap: std::array::from_fn(|i| a[COL_GAP + i]),
            spread: std::array::from_fn(|i| a[COL_SPREAD + i]),
            interval: row.min(self.n - 1) as u32,
            frac: if row == self.n { 1.0 } else { 0.0 },
        }
    }

    /// Elastic drive-flank force at approach `a` (m) past the unloaded first contact
    /// (a = x_n − b_h in the dynamics) for sample `s` of these tables (the per-tooth layer
    /// applied or not): every slice of every pair in contact is a spring with its own wear gap,
    /// Σ_i k_i Σ_j w_ij max(a − r_i − s_ij, 0), N, with the engaged stiffness
    /// Σ_i k_i Σ_j w_ij \[a > r_i + s_ij\], N/m (w_ij = k_ij / k_i, Σ_j w_ij = 1; w and s
    /// linear across the table interval). A pair whose slices share one gap at both ends of
    /// the interval is one spring, k_i max(a − r_i, 0): without wear this is
    /// [`MeshSample::drive_force`] bit for bit.
    #[inline(always)]
    pub fn drive_force(&self, s: &MeshSample, a: f64) -> (f64, f64) {
        let (mut f, mut k) = (0.0, 0.0);
        let base = s.interval as usize * MAX_PAIRS;
        for i in 0..MAX_PAIRS {
            let d = a - s.gap[i];
            if d <= 0.0 {
                continue;
            }
            let [lo, hi] = self.law_range[base + i];
            if lo == hi {
                f += s.k_pair[i] * d;
                k += s.k_pair[i];
                continue;
            }
            let (mut phi, mut w) = (0.0, 0.0);
            for e in &self.laws[lo as usize..hi as usize] {
                if e.lo >= d {
                    break;
                }
                let sj = e.s_a + s.frac * e.ds;
                if d > sj {
                    let wj = e.w_a + s.frac * e.dw;
                    phi += wj * (d - sj);
                    w += wj;
                }
            }
            f += s.k_pair[i] * phi;
            k += s.k_pair[i] * w;
        }
        (f, k)
    }

    /// Heap the slices' laws hold, bytes.
    pub fn law_bytes(&self) -> usize {
        self.laws.len() * std::mem::size_of::<LawEntry>()
            + self.law_range.len() * std::mem::size_of::<[u32; 2]>()
    }

    /// Load-sharing factors of the pairs at the table point nearest `phase` (ground truth and
    /// plots; not for the hot loop).
    pub fn lsf(&self, phase: f64) -> &[f64] {
        let k = ((phase.rem_euclid(1.0) * self.n as f64).round() as usize) % self.n;
        &self.lsf[k * self.pairs..(k + 1) * self.pairs]
    }

    /// k_m at every table point, N/m.
    pub fn k_m(&self) -> impl Iterator<Item = f64> + '_ {
        (0..self.n).map(|k| self.rows[k * COLS])
    }

    /// Mean, min, max of k_m over the period, N/m.
    pub fn k_m_stats(&self) -> (f64, f64, f64) {
        let (mut s, mut lo, mut hi) = (0.0, f64::INFINITY, f64::NEG_INFINITY);
        for k in self.k_m() {
            s += k;
            lo = lo.min(k);
            hi = hi.max(k);
        }
        (s / self.n as f64, lo, hi)
    }
}

/// Least-squares Fourier fit of order `order` to uniformly sampled periodic data (on a
/// uniform grid this is the truncated DFT): [a0, a1, b1, …], y ≈ a0 + Σ a_k cos 2πkφ + b_k sin 2πkφ.
pub fn fourier_fit(y: &[f64], order: usize) -> [f64; 2 * WEAR_TE_FOURIER_ORDER + 1] {
    let mut c = [0.0; 2 * WEAR_TE_FOURIER_ORDER + 1];
    let n = y.len() as f64;
    c[0] = y.iter().sum::<f64>() / n;
    for k in 1..=order.min(WEAR_TE_FOURIER_ORDER) {
        let (mut a, mut b) = (0.0, 0.0);
        for (m, &v) in y.iter().enumerate() {
            let th = 2.0 * PI * k as f64 * m as f64 / n;
            a += v * th.cos();
            b += v * th.sin();
        }
        c[2 * k - 1] = 2.0 * a / n;
        c[2 * k] = 2.0 * b / n;
    }
    c
}

/// Evaluates a Fourier fit at phase φ (mesh periods).
pub fn fourier_eval(c: &[f64], phase: f64) -> f64 {
    let mut v = c[0];
    for k in 1..=(c.len() - 1) / 2 {
        let th = 2.0 * PI * k as f64 * phase;
        v += c[2 * k - 1] * th.cos() + c[2 * k] * th.sin();
    }
    v
}
