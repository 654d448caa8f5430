//! Tapered roller bearings, roller by roller (SPEC §5).
//!
//! # Physics background
//! Roller i of a bearing sits at angle θ_i = θ_c + 2π i / Z, turning with the cage. Its
//! deformation along the roller–raceway normal is
//!
//! ```text
//! δ_i = δ_r,i cos α_e + s δ_a sin α_e − c,   δ_r,i = x cos θ_i + y sin θ_i,   δ_a = z,
//! ```
//!
//! with (x, y, z) the bearing node's displacement, α_e the contact angle, c the clearance
//! (negative: preload) and s = ±1 the side the bearing locates the shaft on (bearings 1, 3:
//! s = +1; 2, 4: s = −1: a back-to-back pair on each shaft takes thrust both ways). Only
//! δ_i > 0 carries load, by the Hertzian line contact
//!
//! ```text
//! Q_i = K δ_i^(10/9).
//! ```
//!
//! K follows from Palmgren's line-contact load–deflection relation for steel,
//! δ = 3.84·10⁻⁵ Q^0.9 / l_e^0.8 (δ in mm, Q in N, l_e the effective roller length in mm) per
//! raceway contact (Palmgren, *Ball and Roller Bearing Engineering*, 1959; Harris & Kotzalas,
//! *Rolling Bearing Analysis*, 5th ed., vol. 2, ch. 1). Inner and outer contacts in series give
//! δ = 7.68·10⁻⁵ Q^0.9 / l_e^0.8, i.e. K = (l_e^0.8 / 7.68·10⁻⁵)^(10/9) N/mm^(10/9), times
//! 1000^(10/9) for N/m^(10/9).
//!
//! The force on the node is −Σ Q_i ∂δ_i/∂(x, y, z) = −Σ Q_i (cos α_e cos θ_i, cos α_e sin θ_i,
//! s sin α_e). With a preload every roller carries Q_0 = K (−c)^(10/9) at rest; the axial sum
//! of these, Z Q_0 s sin α_e, is an internal force closed through the shaft and housing clamp,
//! so it is subtracted (the node is in equilibrium at zero displacement). The resulting force
//! is conservative with potential U = Σ (9/19) K δ_i₊^(19/9) − F_pre z.
//!
//! The cage turns at ω_c = ½ ω_s (1 − (D / d_m) cos α_e) for a rotating inner ring and a fixed
//! outer ring (Harris & Kotzalas, vol. 1, kinematics), D the roller diameter and d_m the pitch
//! diameter; the roller passage frequency Z ω_c / 2π is the bearing's varying-compliance
//! frequency.
//!
//! The shaft's fault frequencies, as orders of the shaft speed f_s (rotating inner ring, fixed
//! outer ring; γ = (D / d_m) cos α_e; Harris & Kotzalas vol. 1, ch. 8; Randall & Antoni,
//! MSSP 25 (2011) 485–520, eq. 1–4), [`fault_orders`]:
//!
//! ```text
//! FTF = ½ (1 − γ),  BPFO = (Z/2)(1 − γ),  BPFI = (Z/2)(1 + γ),  BSF = (d_m / 2D)(1 − γ²),
//! ```
//!
//! BSF the roller's spin relative to the cage; a roller defect meets the outer and the inner
//! race once each per spin turn, so it strikes at 2·BSF (alternately on either race).
//!
//! # Localized defects (Sawalhi & Randall, MSSP 22 (2008) 1924–1951)
//! A spall of width w (along the raceway) and depth h removes material, so a roller whose
//! contact lies over it is compressed less: δ_i → δ_i − Δ_i. With u the arc-length offset of the
//! contact point from the spall's centre and a = w/2 − |u| > 0 the distance to the nearer
//! edge, the roller rests on that edge (sharp edges, the roller pushed into the spall by the
//! load), and its centre sinks by
//!
//! ```text
//! Δ = min(h, R − √(R² − a²)) = min(h, a² / (R + √(R² − a²))),    Δ = 0 for |u| ≥ w/2,
//! ```
//!
//! zero at the edges, largest, min(h, R − √(R² − w²/4)), at the centre (the limit of how deep a
//! body of radius R drops into a gap of width w; written without the cancellation). R is the
//! contact's relative radius of curvature in the rolling direction (Harris & Kotzalas vol. 1,
//! ch. 2: curvature sum 2/D · 1/(1 ± γ)): R_o = (D/2)(1 + γ) at the outer race, R_i =
//! (D/2)(1 − γ) at the inner, → D/2 (the roller radius r, the flat-race case of
//! r − √(r² − (w/2)²)) for a thin ring. The contact points move along the raceways of radii
//! ρ_o = d_m/2 + (D/2) cos α_e and ρ_i = d_m/2 − (D/2) cos α_e (u = ρ Δθ) and along the roller
//! surface (u = (D/2) Δψ). Kinematics, in the cage frame where roller i sits at 2π i / Z:
//!
//! - outer-race spall at housing angle φ_o (fixed): at φ_o − θ_c;
//! - inner-race spall at inner-ring angle φ_i (at θ_s = 0): at φ_i + θ_s − θ_c;
//! - roller spall on roller j at spin phase ψ₀ (ψ = 0: facing the outer race): roller j,
//!   meeting the outer race at ψ₀ + ψ ≡ 0 and the inner at ψ₀ + ψ ≡ π (mod 2π), with the spin
//!   angle ψ = (ρ_o / (D/2)) θ_c (rolling without slip on the fixed outer race).
//!
//! θ_c is the bearing's cage angle, θ_s its shaft angle, both from the simulation's kinematics
//! (which also gives the cage its random slip, [`crate::dynamics::simulator`]). A spall must be
//! narrower than the roller spacing on its race (2π ρ / Z) and than half the roller
//! circumference, so at most one roller (one contact of a roller) is over it at a time: the
//! kernel then corrects a single lane per defect (nearest roller), no per-roller work.
//!
//! # Implementation (PERF-NOTES)
//! Rollers are evaluated in the cage frame: the caller rotates each node's (x, y) by −θ_c once
//! per evaluation; the roller angles 2π i / Z are then fixed tables of cos and sin. δ for all
//! rollers of all bearings is written into one packed array, four lanes at a time from each
//! bearing's first roller (tables padded with zeros to whole chunks of four, so no scalar
//! remainder loop: with 15 and 17 rollers the vectoriser's loops ran mostly scalar), clamped
//! with `max(δ, 0)`, raised to 10/9 in one branch-free pass (the arithmetic of [`pow_10_9`],
//! its Newton steps in single precision, `pow_lanes_generic`), and reduced per bearing with
//! four independent accumulators, one vector of four (written with AVX2 intrinsics on the
//! fast path). Defects, if any, subtract their Δ from one lane each between the
//! δ pass and the power (a loop over the defect list, empty for healthy bearings: the healthy
//! path is the same arithmetic, bit for bit).

use std::f64::consts::PI;
use std::mem::MaybeUninit;

/// One tapered roller bearing size (SI). Bearings 1, 2 (pinion shaft) share one size, 3, 4
/// (wheel shaft) the other.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BearingParams {
    /// Number of rollers Z.
    pub rollers: usize,
    /// Contact angle α_e (outer raceway), rad.
    pub contact_angle: f64,
    /// Effective roller length l_e, m.
    pub roller_length: f64,
    /// Mean roller diameter D, m (cage speed).
    pub roller_diameter: f64,
    /// Pitch radius d_m / 2, m.
    pub pitch_radius: f64,
    /// Clearance along the roller normal, m; negative = preload.
    pub clearance: f64,
    /// Mass of the bearing node (inner ring + rollers) before the shaft share, kg.
    pub node_mass: f64,
}
use crate::error::DynamicsError;

/// Most rollers of the four bearings together (4 × the 32-roller limit of the parameters).
pub const MAX_ROLLERS: usize = 128;

/// Chunks of four lanes of the four bearings' tables (each bearing ≤ 32 rollers: ≤ 8 chunks).
const MAX_CHUNKS: usize = MAX_ROLLERS / 4;

/// Palmgren's constant for two line contacts in series, mm·N^-0.9·mm^0.8.
const PALMGREN_TWO_CONTACTS: f64 = 2.0 * 3.84e-5;

#[inline(always)]
fn fma<const F: bool>(a: f64, b: f64, c: f64) -> f64 {
    if F {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// x^(10/9) for x ≥ 0, branch-free, no library calls, no division: x² w⁸ with w = x^(−1/9).
///
/// The seed of w is the bit trick in single precision (as for the fast inverse square root):
/// the bits of an f32 are a piecewise-linear log₂, so bits(w₀) ≈ (10/9)·bits(1.0) − bits(x)/9,
/// within ~4 % of x^(−1/9); four Newton steps on w⁻⁹ = x in double precision,
/// w ← w (1 + (1 − x w⁹)/9) (error ε → 5ε², division-free), bring it to rounding level.
/// Maximum relative error against `powf` over 1e-12..1e-2 (roller deflections in m, and far
/// beyond): below 2e-12 (measured 1.3e-12, test `pow_matches_powf`). Zero gives zero. Below the f32 normal
/// range (x < 1.2e-38) the relative accuracy is lost, but the result stays below 1e-30.
#[inline(always)]
pub fn pow_10_9(x: f64) -> f64 {
    pow_10_9_impl::<{ cfg!(target_feature = "fma") }>(x)
}

/// Bias of the f32 bit trick for x^(−1/9): (10/9) · (bits(1.0f32) − σ 2²³), σ = 0.0430 the
/// offset that centres the error of log₂(1 + m) ≈ m + σ.
const SEED_BIAS: f32 = (10.0 / 9.0) * (1_065_353_216.0 - 0.0430 * 8_388_608.0);
/// Newton steps after the seed.
const NEWTON_STEPS: usize = 4;

/// The f32 bit-trick seed of x^(−1/9) for x ≥ 0 (or NaN-free input clamped to ≥ 0).
#[inline(always)]
fn seed(x: f64) -> f64 {
    let xf = x as f32;
    let t = SEED_BIAS - (xf.to_bits() as i32) as f32 * (1.0 / 9.0);
    // SAFETY: x ≥ 0 (or +∞) gives bits(xf) ∈ [0, 0x7F80_0000], so t ∈ [0.94e9, 1.18e9]: finite
    // and inside the i32 range. (The checked `as` conversion would not vectorise.)
    let bits = unsafe { t.to_int_unchecked::<i32>() };
    f64::from(f32::from_bits(bits as u32))
}

#[inline(always)]
fn pow_10_9_impl<const F: bool>(x: f64) -> f64 {
    let mut w = seed(x);
    for _ in 0..NEWTON_STEPS {
        let w2 = w * w;
        let w4 = w2 * w2;
        let w9 = w4 * w4 * w;
        let r = fma::<F>(-x, w9, 1.0);
        w = fma::<F>(w * (1.0 / 9.0), r, w);
    }
    let w2 = w * w;
    let w4 = w2 * w2;
    (x * x) * (w4 * w4)
}

/// Lanes processed together by [`pow_lanes_generic`].
const BLOCK: usize = 32;

/// Third-order steps of the lane kernel in single precision (8 lanes per 256-bit vector),
/// before the second-order correction in double precision.
const STEPS_F32: usize = 2;

/// Floor of x in the single-precision stage: keeps w⁹ finite in f32 (x = 1e-30 gives
/// w⁹ = 1e30). Below it only the relative accuracy is lost; x = 0 still gives exactly 0.
const X_FLOOR_F32: f32 = 1e-30;

#[inline(always)]
fn fma32<const F: bool>(a: f32, b: f32, c: f32) -> f32 {
    if F {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// `v[i] ← max(v[i], 0)^(10/9)` over a block, in one branch-free pass, written stage by stage
/// over blocks of [`BLOCK`] lanes: each stage is a short loop the compiler turns into independent
/// vector operations, so the dependency chain of one lane does not stall the scheduler.
///
/// The same seed as [`pow_10_9`] (f32 bit trick for w = x^(−1/9)), then two steps in single
/// precision (twice the lanes per vector op) of the third-order iteration
/// w ← w (1 + r/9 + 5r²/81), r = 1 − x w⁹ (the series of (1 − r)^(−1/9) to r²; error
/// ≈ 0.043 r³ with r ≈ 9 × the error of w: 4 % → 3e-3 → 1e-6, the last near f32 rounding;
/// one more multiply–add than a Newton step, one step fewer). The result then follows in double
/// precision from that w₀ without a further Newton step: with r = 1 − x w₀⁹ (≈ 1e-5),
/// x^(10/9) = x² w₀⁸ (1 − r)^(−8/9) = x² w₀⁸ (1 + (8/9) r + (68/81) r² + O(r³)), the
/// truncation ≈ 0.8 r³ ≈ 1e-15. Measured against `powf`: test `pow_matches_powf`
/// (≈ 3e-15 relative; the bound asserted is 2e-12). Blocks of 32 lanes (measured faster than
/// 8, 16 or 64): each stage has 4 to 8 independent vectors, enough to hide the latency of one
/// lane's chain.
#[inline(always)]
fn pow_lanes_generic<const F: bool>(v: &mut [f64]) {
    let mut chunks = v.chunks_exact_mut(BLOCK);
    for c in &mut chunks {
        let mut x = [0.0; BLOCK];
        let mut xf = [0.0f32; BLOCK];
        let mut wf = [0.0f32; BLOCK];
        for i in 0..BLOCK {
            x[i] = c[i].max(0.0);
        }
        for i in 0..BLOCK {
            xf[i] = (x[i] as f32).max(X_FLOOR_F32);
        }
        for i in 0..BLOCK {
            let t = SEED_BIAS - (xf[i].to_bits() as i32) as f32 * (1.0 / 9.0);
            // SAFETY: xf ∈ [1e-30, +∞] gives bits ∈ [0x0DA2_4260, 0x7F80_0000], so t is
            // finite and inside the i32 range.
            wf[i] = f32::from_bits(unsafe { t.to_int_unchecked::<i32>() } as u32);
        }
        for _ in 0..STEPS_F32 {
            for i in 0..BLOCK {
                let w2 = wf[i] * wf[i];
                let w4 = w2 * w2;
                let w9 = w4 * w4 * wf[i];
                let r = fma32::<F>(-xf[i], w9, 1.0);
                let p = fma32::<F>(r, 5.0 / 81.0, 1.0 / 9.0);
                wf[i] = fma32::<F>(wf[i] * r, p, wf[i]);
            }
        }
        for i in 0..BLOCK {
            let w = f64::from(wf[i]);
            let w2 = w * w;
            let w4 = w2 * w2;
            let w8 = w4 * w4;
            let r = fma::<F>(-x[i], w8 * w, 1.0);
            let y0 = (x[i] * x[i]) * w8;
            let p = fma::<F>(r, 68.0 / 81.0, 8.0 / 9.0);
            c[i] = fma::<F>(y0 * r, p, y0);
        }
    }
    for x in chunks.into_remainder() {
        *x = pow_10_9_impl::<F>(x.max(0.0));
    }
}

/// The same pass compiled for AVX2 + FMA (4 lanes, fused multiply–add); tests only (the
/// model reaches it through [`BearingSet::forces_avx2_fma`]).
#[cfg(all(target_arch = "x86_64", test))]
#[target_feature(enable = "avx2,fma")]
fn pow_lanes_avx2_fma(v: &mut [f64]) {
    pow_lanes_generic::<true>(v)
}

/// Whether this CPU runs the AVX2 + FMA kernel (chosen at run time, not by a global
/// `target-cpu` flag).
fn has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Palmgren line-contact constant K of one roller (both raceway contacts), N/m^(10/9), for an
/// effective roller length `l_e` in m.
pub fn roller_stiffness(l_e: f64) -> f64 {
    let l_mm = l_e * 1e3;
    let k_mm = (l_mm.powf(0.8) / PALMGREN_TWO_CONTACTS).powf(10.0 / 9.0);
    k_mm * 1e3_f64.powf(10.0 / 9.0)
}

/// Ratio of cage speed to shaft speed, ½ (1 − (D / d_m) cos α_e).
pub fn cage_speed_ratio(b: &BearingParams) -> f64 {
    0.5 * (1.0 - b.roller_diameter / (2.0 * b.pitch_radius) * b.contact_angle.cos())
}

/// A bearing's fault frequencies as orders of its shaft speed (multiply by the shaft
/// frequency in Hz for Hz; see the module docs for the formulas).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultOrders {
    /// Fundamental train (cage) frequency FTF = ½ (1 − γ), per shaft revolution.
    pub ftf: f64,
    /// Ball (roller) pass frequency, outer race, BPFO = (Z/2)(1 − γ) = Z · FTF.
    pub bpfo: f64,
    /// Ball (roller) pass frequency, inner race, BPFI = (Z/2)(1 + γ) = Z (1 − FTF).
    pub bpfi: f64,
    /// Ball (roller) spin frequency relative to the cage, BSF = (d_m / 2D)(1 − γ²); a roller
    /// defect strikes at 2·BSF (once on each race per spin turn).
    pub bsf: f64,
}

/// FTF, BPFO, BPFI and BSF of a bearing, orders of the shaft speed (inner ring rotating,
/// outer ring fixed), γ = (D / d_m) cos α_e.
pub fn fault_orders(b: &BearingParams) -> FaultOrders {
    let gamma = b.roller_diameter / (2.0 * b.pitch_radius) * b.contact_angle.cos();
    let z = b.rollers as f64;
    FaultOrders {
        ftf: 0.5 * (1.0 - gamma),
        bpfo: 0.5 * z * (1.0 - gamma),
        bpfi: 0.5 * z * (1.0 + gamma),
        bsf: b.pitch_radius / b.roller_diameter * (1.0 - gamma * gamma),
    }
}

/// Spin angle of the rollers per cage angle, ρ_o / (D/2) = (d_m / D)(1 + γ) (rolling without
/// slip on the fixed outer race; = BSF / FTF).
pub fn spin_per_cage_angle(b: &BearingParams) -> f64 {
    let gamma = b.roller_diameter / (2.0 * b.pitch_radius) * b.contact_angle.cos();
    2.0 * b.pitch_radius / b.roller_diameter * (1.0 + gamma)
}

/// Where a localized defect (spall) sits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DefectKind {
    /// On the outer race (fixed in the housing).
    Outer,
    /// On the inner race (turning with the shaft).
    Inner,
    /// On one roller (0-based index, `< Z`), spinning with it.
    Roller {
        /// Which roller, 0..Z (roller i sits at 2π i / Z in the cage frame).
        index: usize,
    },
}

/// A localized spall on one bearing (module docs: Sawalhi & Randall 2008).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BearingDefect {
    /// Bearing 0..3 (bearings 1..4).
    pub bearing: usize,
    /// Outer race, inner race or roller.
    pub kind: DefectKind,
    /// Width w along the raceway (the rolling direction), m. 0 = no defect.
    pub width: f64,
    /// Depth h, m (the drop is at most this).
    pub depth: f64,
    /// Angle, rad: outer — position in the housing (x axis = 0, toward y positive; the load
    /// zone's centre is [`crate::dynamics::GearboxModel::load_zone_angle`]); inner — position
    /// on the inner ring at shaft angle 0; roller — the roller's spin phase ψ₀ at spin angle 0
    /// (0: the spall faces the outer race).
    pub angle: f64,
}

/// Most defects of a [`BearingSet`]: one of each kind on each bearing.
pub const MAX_DEFECTS: usize = 12;

/// Drop of a contact into a spall: a = w/2 − |u| (m) the distance to the nearer edge, `r` the
/// relative radius of curvature (m), `depth` the spall depth (m); min(h, R − √(R² − a²)),
/// 0 outside (module docs).
#[inline(always)]
fn spall_drop(a: f64, r: f64, depth: f64) -> f64 {
    if a > 0.0 {
        let a2 = a * a;
        depth.min(a2 / (r + (r * r - a2).max(0.0).sqrt()))
    } else {
        0.0
    }
}

/// A defect with its kernel constants.
#[derive(Debug, Clone, Copy, PartialEq)]
struct DefectTable {
    defect: BearingDefect,
    /// First lane of its bearing, rollers Z (as f64), and Z / 2π.
    offset: usize,
    z: f64,
    z_per_rad: f64,
    /// Outer/inner: arc along the race per roller spacing, m (2π ρ / Z). Roller: D/2, m.
    arc: f64,
    /// Relative radii of curvature: [the race's contact] (outer/inner), or [outer, inner]
    /// (roller), m.
    r_eff: [f64; 2],
}

impl DefectTable {
    /// The lane it touches and the drop there, for the bearing's [θ_c, θ_s, ψ] (rad).
    #[inline(always)]
    fn lane_drop(&self, angles: &[f64; 3]) -> (usize, f64) {
        let d = &self.defect;
        let hw = 0.5 * d.width;
        match d.kind {
            DefectKind::Outer | DefectKind::Inner => {
                // The spall's cage-frame angle, in roller spacings, reduced to [0, Z).
                let phi = if d.kind == DefectKind::Outer {
                    d.angle - angles[0]
                } else {
                    d.angle + angles[1] - angles[0]
                };
                let t = phi * self.z_per_rad;
                let t = t - self.z * (t / self.z).floor();
                let k = t.round();
                let u = (t - k) * self.arc;
                let lane = if k >= self.z { 0 } else { k as usize };
                (
                    self.offset + lane,
                    spall_drop(hw - u.abs(), self.r_eff[0], d.depth),
                )
            }
            DefectKind::Roller { index } => {
                // Turns of the spin phase; offsets from the outer (0) and inner (½) contacts.
                let t = (d.angle + angles[2]) * (0.5 / PI);
                let fo = t - t.round();
                let ti = t - 0.5;
                let fi = ti - ti.round();
                let turn = 2.0 * PI * self.arc;
                let drop = spall_drop(hw - (fo * turn).abs(), self.r_eff[0], d.depth)
                    .max(spall_drop(hw - (fi * turn).abs(), self.r_eff[1], d.depth));
                (self.offset + index, drop)
            }
        }
    }
}

/// Geometry of a bearing the defects need: roller radius D/2, γ, pitch radius, m.
#[derive(Debug, Clone, Copy, PartialEq)]
struct DefectGeometry {
    roller_radius: f64,
    gamma: f64,
    pitch_radius: f64,
    cos_a: f64,
}

/// One bearing's constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bearing {
    /// Line-contact constant K, N/m^(10/9).
    pub k: f64,
    /// cos α_e.
    pub cos_a: f64,
    /// s sin α_e (s = ±1, the side it locates).
    pub sin_a_signed: f64,
    /// Clearance c, m (negative: preload).
    pub clearance: f64,
    /// Rollers Z.
    pub rollers: usize,
    /// First roller in the packed tables.
    pub offset: usize,
    /// Axial preload force subtracted, N (force on the node is +this along z at rest, cancelling
    /// the rollers' axial sum).
    pub preload_axial: f64,
}

/// The four bearings with their packed roller tables (immutable).
#[derive(Debug, Clone)]
pub struct BearingSet {
    /// Bearings 1..4 (index 0..3).
    pub bearings: [Bearing; 4],
    cos_t: [f64; MAX_ROLLERS],
    sin_t: [f64; MAX_ROLLERS],
    /// Each bearing's roller tables in chunks of four lanes from its first roller, zero past
    /// its last: cos θ_i, sin θ_i and 1 (the valid lanes), at chunks `chunk0[b]..chunk0[b+1]`.
    chunk_cos: [[f64; 4]; MAX_CHUNKS],
    chunk_sin: [[f64; 4]; MAX_CHUNKS],
    chunk_one: [[f64; 4]; MAX_CHUNKS],
    chunk0: [usize; 5],
    /// Lanes of the kernel's buffer in use: the padded rollers, or the last bearing's last
    /// chunk if that runs further.
    lanes_end: usize,
    n_pad: usize,
    avx2_fma: bool,
    geometry: [DefectGeometry; 4],
    defects: [Option<DefectTable>; MAX_DEFECTS],
    n_defects: usize,
}

/// Force of one bearing on its node, N, in whichever frame (x, y) was given.
pub type Force3 = [f64; 3];

impl BearingSet {
    /// Bearings 1, 2 of size `sizes[0]` (pinion shaft), 3, 4 of `sizes[1]` (wheel shaft).
    pub fn new(sizes: &[BearingParams; 2]) -> Self {
        let mut cos_t = [0.0; MAX_ROLLERS];
        let mut sin_t = [0.0; MAX_ROLLERS];
        let mut offset = 0;
        let bearings = std::array::from_fn(|b| {
            let p = &sizes[b / 2];
            let z = p.rollers;
            for i in 0..z {
                let th = 2.0 * PI * i as f64 / z as f64;
                cos_t[offset + i] = th.cos();
                sin_t[offset + i] = th.sin();
            }
            let k = roller_stiffness(p.roller_length);
            let s = if b % 2 == 0 { 1.0 } else { -1.0 };
            let sin_a_signed = s * p.contact_angle.sin();
            let brg = Bearing {
                k,
                cos_a: p.contact_angle.cos(),
                sin_a_signed,
                clearance: p.clearance,
                rollers: z,
                offset,
                preload_axial: k * z as f64 * pow_10_9((-p.clearance).max(0.0)) * sin_a_signed,
            };
            offset += z;
            brg
        });
        let n_pad = offset.div_ceil(BLOCK) * BLOCK;
        let mut chunk_cos = [[0.0; 4]; MAX_CHUNKS];
        let mut chunk_sin = [[0.0; 4]; MAX_CHUNKS];
        let mut chunk_one = [[0.0; 4]; MAX_CHUNKS];
        let mut chunk0 = [0; 5];
        for (b, brg) in bearings.iter().enumerate() {
            let n = brg.rollers.div_ceil(4);
            chunk0[b + 1] = chunk0[b] + n;
            for i in 0..brg.rollers {
                let (c, l) = (chunk0[b] + i / 4, i % 4);
                chunk_cos[c][l] = cos_t[brg.offset + i];
                chunk_sin[c][l] = sin_t[brg.offset + i];
                chunk_one[c][l] = 1.0;
            }
        }
        Self {
            bearings,
            cos_t,
            sin_t,
            chunk_cos,
            chunk_sin,
            chunk_one,
            chunk0,
            lanes_end: (n_pad.min(MAX_ROLLERS))
                .max(bearings[3].offset + 4 * (chunk0[4] - chunk0[3])),
            n_pad: n_pad.min(MAX_ROLLERS),
            avx2_fma: has_avx2_fma(),
            geometry: std::array::from_fn(|b| {
                let p = &sizes[b / 2];
                DefectGeometry {
                    roller_radius: 0.5 * p.roller_diameter,
                    gamma: p.roller_diameter / (2.0 * p.pitch_radius) * p.contact_angle.cos(),
                    pitch_radius: p.pitch_radius,
                    cos_a: p.contact_angle.cos(),
                }
            }),
            defects: [None; MAX_DEFECTS],
            n_defects: 0,
        }
    }

    /// The same bearings with these localized defects (replacing any before). A defect of
    /// zero width or depth is absent (skipped). Refused, naming the field: a bearing index
    /// past 3, a roller index past Z − 1, a second defect of the same kind (and roller) on one
    /// bearing, a non-finite angle, a negative or non-finite size, a width not below the
    /// roller spacing on its race (2π ρ / Z) or, for a roller, half the roller circumference
    /// (π D / 2).
    pub fn with_defects(mut self, defects: &[BearingDefect]) -> Result<Self, DynamicsError> {
        let bad = |name: &'static str, value: f64, reason: &'static str| {
            Err(DynamicsError::InvalidDefect {
                name,
                value,
                reason,
            })
        };
        let mut tables = [None; MAX_DEFECTS];
        let mut n = 0;
        for d in defects {
            if d.bearing >= 4 {
                return bad("bearing", d.bearing as f64, "must be 0..=3 (bearings 1..4)");
            }
            if !(d.width.is_finite() && d.width >= 0.0) {
                return bad("width", d.width, "must be finite and >= 0 m");
            }
            if !(d.depth.is_finite() && d.depth >= 0.0) {
                return bad("depth", d.depth, "must be finite and >= 0 m");
            }
            if !d.angle.is_finite() {
                return bad("angle", d.angle, "must be finite (rad)");
            }
            if d.width == 0.0 || d.depth == 0.0 {
                continue;
            }
            let brg = &self.bearings[d.bearing];
            let g = &self.geometry[d.bearing];
            let z = brg.rollers as f64;
            let (arc, r_eff, limit, why) = match d.kind {
                DefectKind::Outer => {
                    let rho = g.pitch_radius + g.roller_radius * g.cos_a;
                    let arc = 2.0 * PI * rho / z;
                    let r = g.roller_radius * (1.0 + g.gamma);
                    (
                        arc,
                        [r, r],
                        arc,
                        "must be below the roller spacing on the outer race",
                    )
                }
                DefectKind::Inner => {
                    let rho = g.pitch_radius - g.roller_radius * g.cos_a;
                    let arc = 2.0 * PI * rho / z;
                    let r = g.roller_radius * (1.0 - g.gamma);
                    (
                        arc,
                        [r, r],
                        arc,
                        "must be below the roller spacing on the inner race",
                    )
                }
                DefectKind::Roller { index } => {
                    if index >= brg.rollers {
                        return bad("roller", index as f64, "must be below the roller count Z");
                    }
                    let r = g.roller_radius;
                    (
                        r,
                        [r * (1.0 + g.gamma), r * (1.0 - g.gamma)],
                        PI * r,
                        "must be below half the roller circumference",
                    )
                }
            };
            if d.width >= limit {
                return bad("width", d.width, why);
            }
            let dup = tables[..n]
                .iter()
                .flatten()
                .any(|t: &DefectTable| t.defect.bearing == d.bearing && t.defect.kind == d.kind);
            if dup {
                return bad(
                    "kind",
                    d.bearing as f64,
                    "one defect of each kind (and roller) per bearing",
                );
            }
            if n == MAX_DEFECTS {
                return bad("defects", n as f64, "at most 12");
            }
            tables[n] = Some(DefectTable {
                defect: *d,
                offset: brg.offset,
                z,
                z_per_rad: z / (2.0 * PI),
                arc,
                r_eff,
            });
            n += 1;
        }
        self.defects = tables;
        self.n_defects = n;
        Ok(self)
    }

    /// The defects in use (zero-size ones dropped).
    pub fn defects(&self) -> impl Iterator<Item = &BearingDefect> {
        self.defects[..self.n_defects]
            .iter()
            .flatten()
            .map(|t| &t.defect)
    }

    /// Whether bearing b (0..3) has a defect (its cage then needs its own kinematics).
    pub fn has_defect(&self, b: usize) -> bool {
        self.defects().any(|d| d.bearing == b)
    }

    /// Total rollers.
    pub fn rollers(&self) -> usize {
        self.bearings.iter().map(|b| b.rollers).sum()
    }

    /// Forces of the four bearings on their nodes. `cage[b]` is node b's displacement
    /// (x', y', z) in its cage frame (x, y rotated by −θ_c), m; the result is in the same frame,
    /// N. `angles[b]` = [θ_c, θ_s, ψ] of bearing b, rad (cage angle, shaft angle, roller spin
    /// angle; module docs): read only for the bearings with a defect (pass zeros otherwise).
    /// No allocation, no trigonometry.
    #[inline]
    pub fn forces(&self, cage: &[[f64; 3]; 4], angles: &[[f64; 3]; 4], out: &mut [Force3; 4]) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2_fma {
            // SAFETY: the CPU supports AVX2 and FMA (checked at construction).
            unsafe { self.forces_avx2_fma(cage, angles, out) };
            return;
        }
        self.forces_impl::<false>(cage, angles, out);
    }

    /// Whether the AVX2 + FMA kernels are in use on this CPU.
    pub fn uses_avx2_fma(&self) -> bool {
        self.avx2_fma
    }

    /// [`Self::forces`] compiled for AVX2 + FMA; callers that are themselves compiled with
    /// these features (the model's right-hand side) call it directly so that it inlines.
    ///
    /// # Safety
    /// Only call it where the CPU has AVX2 and FMA ([`Self::uses_avx2_fma`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    pub(crate) fn forces_avx2_fma(
        &self,
        cage: &[[f64; 3]; 4],
        angles: &[[f64; 3]; 4],
        out: &mut [Force3; 4],
    ) {
        self.forces_impl::<true>(cage, angles, out);
    }

    #[inline(always)]
    fn forces_impl<const F: bool>(
        &self,
        cage: &[[f64; 3]; 4],
        angles: &[[f64; 3]; 4],
        out: &mut [Force3; 4],
    ) {
        // Lanes 0..total hold the rollers, total..n_pad are zero padding for the power's
        // blocks, and up to three more lanes take the last chunk's overrun (below): lanes
        // 0..lanes_end in all, each written before it is read, so the buffer starts
        // uninitialised (zeroing its 1 KB cost ≈ 3 % of the step).
        let mut buf = [MaybeUninit::<f64>::uninit(); MAX_ROLLERS + 4];
        // δ, four lanes at a time from each bearing's first roller. A bearing's last chunk
        // runs past its rollers (those lanes get the finite za) into the next bearing's first
        // lanes, which that bearing then writes: so the bearings go in order.
        for (b, brg) in self.bearings.iter().enumerate() {
            let [x, y, z] = cage[b];
            let (xc, yc) = (brg.cos_a * x, brg.cos_a * y);
            let za = brg.sin_a_signed * z - brg.clearance;
            for (k, c) in (self.chunk0[b]..self.chunk0[b + 1]).enumerate() {
                let (cc, ss) = (&self.chunk_cos[c], &self.chunk_sin[c]);
                let lane = brg.offset + 4 * k;
                let v: &mut [MaybeUninit<f64>; 4] = (&mut buf[lane..lane + 4]).try_into().unwrap();
                for l in 0..4 {
                    v[l] = MaybeUninit::new(xc * cc[l] + (yc * ss[l] + za));
                }
            }
        }
        let total = self.bearings[3].offset + self.bearings[3].rollers;
        buf[total..self.n_pad].fill(MaybeUninit::new(0.0));
        // SAFETY: lanes 0..total were written by the δ pass, total..n_pad by the fill, and
        // n_pad..lanes_end (if any) by the last bearing's last chunk; lanes_end ≤ the length.
        let scratch: &mut [f64] = unsafe {
            std::slice::from_raw_parts_mut(buf.as_mut_ptr().cast::<f64>(), self.lanes_end)
        };
        let d = &mut scratch[..self.n_pad];
        // Defects: one lane each (an empty loop for healthy bearings).
        for t in self.defects[..self.n_defects].iter().flatten() {
            let (lane, drop) = t.lane_drop(&angles[t.defect.bearing]);
            d[lane] -= drop;
        }
        pow_lanes_generic::<F>(d);
        let mut sums = [[0.0; 3]; 4];
        #[cfg(target_arch = "x86_64")]
        if F {
            // SAFETY: F (FMA in use) is only set inside `forces_avx2_fma`, on a CPU with AVX2
            // and FMA.
            unsafe { self.sums_avx2_fma(scratch, &mut sums) };
        } else {
            self.sums_generic::<F>(scratch, &mut sums);
        }
        #[cfg(not(target_arch = "x86_64"))]
        self.sums_generic::<F>(scratch, &mut sums);
        for ((o, brg), [sx, sy, sz]) in out.iter_mut().zip(&self.bearings).zip(sums) {
            *o = [
                -brg.k * brg.cos_a * sx,
                -brg.k * brg.cos_a * sy,
                -brg.k * brg.sin_a_signed * sz + brg.preload_axial,
            ];
        }
    }

    /// Per bearing, Σ Q_i/K cos θ_i, Σ Q_i/K sin θ_i and Σ Q_i/K over its rollers' lanes of
    /// `p`: four accumulators (lane l sums rollers l, l + 4, …), added as (0 + 1) + (2 + 3);
    /// the zero table entries past a bearing's last roller drop the next bearing's lanes (any
    /// finite value: 0 · p = 0).
    #[inline(always)]
    fn sums_generic<const F: bool>(&self, p: &[f64], sums: &mut [[f64; 3]; 4]) {
        for (b, brg) in self.bearings.iter().enumerate() {
            let mut ax = [0.0; 4];
            let mut ay = [0.0; 4];
            let mut az = [0.0; 4];
            for (k, c) in (self.chunk0[b]..self.chunk0[b + 1]).enumerate() {
                let (cc, ss, oo) = (&self.chunk_cos[c], &self.chunk_sin[c], &self.chunk_one[c]);
                let lane = brg.offset + 4 * k;
                let q: &[f64; 4] = (&p[lane..lane + 4]).try_into().unwrap();
                for l in 0..4 {
                    ax[l] = fma::<F>(q[l], cc[l], ax[l]);
                    ay[l] = fma::<F>(q[l], ss[l], ay[l]);
                    az[l] = fma::<F>(q[l], oo[l], az[l]);
                }
            }
            let h = |a: [f64; 4]| (a[0] + a[1]) + (a[2] + a[3]);
            sums[b] = [h(ax), h(ay), h(az)];
        }
    }

    /// [`Self::sums_generic`] with FMA in AVX2 registers, the same arithmetic in the same
    /// order (bit for bit; test `the_avx2_sums_are_the_generic_sums`). Written with intrinsics
    /// because the vectoriser paired the cos and sin sums of one lane instead of four lanes of
    /// one sum (two-wide, with shuffles).
    ///
    /// # Safety
    /// Only on a CPU with AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn sums_avx2_fma(&self, p: &[f64], sums: &mut [[f64; 3]; 4]) {
        use std::arch::x86_64::*;
        for (b, brg) in self.bearings.iter().enumerate() {
            let mut ax = _mm256_setzero_pd();
            let mut ay = _mm256_setzero_pd();
            let mut az = _mm256_setzero_pd();
            let (c0, c1) = (self.chunk0[b], self.chunk0[b + 1]);
            assert!(c1 <= MAX_CHUNKS && brg.offset + 4 * (c1 - c0) <= p.len());
            for (k, c) in (c0..c1).enumerate() {
                // SAFETY: c < MAX_CHUNKS and lane + 4 ≤ p.len() (asserted above);
                // unaligned loads of four f64.
                unsafe {
                    let q = _mm256_loadu_pd(p.as_ptr().add(brg.offset + 4 * k));
                    ax = _mm256_fmadd_pd(q, _mm256_loadu_pd(self.chunk_cos[c].as_ptr()), ax);
                    ay = _mm256_fmadd_pd(q, _mm256_loadu_pd(self.chunk_sin[c].as_ptr()), ay);
                    az = _mm256_fmadd_pd(q, _mm256_loadu_pd(self.chunk_one[c].as_ptr()), az);
                }
            }
            // (a0 + a1) + (a2 + a3) of the three in registers: hadd gives [x0+x1, y0+y1,
            // x2+x3, y2+y3] (and z's with zeros), the halves then add in the same order.
            let xy = _mm256_hadd_pd(ax, ay);
            let zz = _mm256_hadd_pd(az, _mm256_setzero_pd());
            let xy = _mm_add_pd(_mm256_castpd256_pd128(xy), _mm256_extractf128_pd::<1>(xy));
            let zz = _mm_add_pd(_mm256_castpd256_pd128(zz), _mm256_extractf128_pd::<1>(zz));
            let mut v = [0.0; 2];
            // SAFETY: v holds two f64.
            unsafe { _mm_storeu_pd(v.as_mut_ptr(), xy) };
            sums[b] = [v[0], v[1], _mm_cvtsd_f64(zz)];
        }
    }

    /// Naive reference for one bearing: global-frame displacement (x, y, z), cage angle θ_c,
    /// roller angles by `sin_cos`, `powf`; a healthy bearing (defects ignored). For tests.
    pub fn force_reference(&self, b: usize, x: f64, y: f64, z: f64, cage_angle: f64) -> Force3 {
        self.force_reference_at(b, [x, y, z], [cage_angle, 0.0, 0.0], false)
    }

    /// Naive reference for one bearing with its defects (`with_defects`): global-frame
    /// displacement, angles [θ_c, θ_s, ψ] (rad), each roller's position and each contact's
    /// offset from a spall by `sin_cos`/`atan2` in the housing frame, the drop by the textbook
    /// R − √(R² − a²), `powf`. For tests.
    pub fn force_reference_at(
        &self,
        b: usize,
        disp: [f64; 3],
        angles: [f64; 3],
        with_defects: bool,
    ) -> Force3 {
        let [x, y, z] = disp;
        let [cage_angle, shaft_angle, spin] = angles;
        let brg = &self.bearings[b];
        let g = &self.geometry[b];
        let wrap = |a: f64| a.sin().atan2(a.cos());
        let drop = |u: f64, w: f64, r: f64, h: f64| {
            let a = 0.5 * w - u.abs();
            if a > 0.0 {
                h.min(r - (r * r - a * a).sqrt())
            } else {
                0.0
            }
        };
        let mut f = [0.0, 0.0, brg.preload_axial];
        for i in 0..brg.rollers {
            let th = cage_angle + 2.0 * PI * i as f64 / brg.rollers as f64;
            let (s, c) = th.sin_cos();
            let mut delta = (x * c + y * s) * brg.cos_a + z * brg.sin_a_signed - brg.clearance;
            for d in self.defects().filter(|d| with_defects && d.bearing == b) {
                let r = g.roller_radius;
                delta -= match d.kind {
                    DefectKind::Outer => {
                        let rho = g.pitch_radius + r * g.cos_a;
                        drop(
                            rho * wrap(th - d.angle),
                            d.width,
                            r * (1.0 + g.gamma),
                            d.depth,
                        )
                    }
                    DefectKind::Inner => {
                        let rho = g.pitch_radius - r * g.cos_a;
                        let at = d.angle + shaft_angle;
                        drop(rho * wrap(th - at), d.width, r * (1.0 - g.gamma), d.depth)
                    }
                    DefectKind::Roller { index } if index == i => {
                        let psi = d.angle + spin;
                        let outer = drop(r * wrap(psi), d.width, r * (1.0 + g.gamma), d.depth);
                        let inner = drop(r * wrap(psi - PI), d.width, r * (1.0 - g.gamma), d.depth);
                        outer.max(inner)
                    }
                    DefectKind::Roller { .. } => 0.0,
                };
            }
            if delta > 0.0 {
                let q = brg.k * delta.powf(10.0 / 9.0);
                f[0] -= q * brg.cos_a * c;
                f[1] -= q * brg.cos_a * s;
                f[2] -= q * brg.sin_a_signed;
            }
        }
        f
    }

    /// Potential energy of bearing b at cage-frame displacement (x', y', z), J (tests).
    pub fn potential(&self, b: usize, cage: [f64; 3]) -> f64 {
        let brg = &self.bearings[b];
        let [x, y, z] = cage;
        let mut u = -brg.preload_axial * z;
        for i in brg.offset..brg.offset + brg.rollers {
            let d = (x * self.cos_t[i] + y * self.sin_t[i]) * brg.cos_a + z * brg.sin_a_signed
                - brg.clearance;
            if d > 0.0 {
                u += 9.0 / 19.0 * brg.k * d.powf(19.0 / 9.0);
            }
        }
        u
    }

    /// Linearised radial stiffness of bearing b with every roller at deflection `delta_ref`
    /// (m): (Z/2) (10/9) K δ_ref^(1/9) cos² α_e, N/m (sets the support damping).
    pub fn radial_stiffness_at(&self, b: usize, delta_ref: f64) -> f64 {
        let brg = &self.bearings[b];
        0.5 * brg.rollers as f64
            * (10.0 / 9.0)
            * brg.k
            * delta_ref.powf(1.0 / 9.0)
            * brg.cos_a
            * brg.cos_a
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::fixtures;

    #[test]
    fn pow_matches_powf() {
        // Reference: f64::powf. Log-spaced over 1e-12..1e-2 plus exact edges.
        let mut worst: f64 = 0.0;
        let n = 200_000;
        for i in 0..=n {
            let x = 10f64.powf(-12.0 + 10.0 * i as f64 / n as f64);
            let r = x.powf(10.0 / 9.0);
            worst = worst.max(((pow_10_9(x) - r) / r).abs());
        }
        for x in [1.0, 2.0, 0.5, std::f64::consts::SQRT_2, 1e-6, 3.7e-5] {
            let r: f64 = x.powf(10.0 / 9.0);
            worst = worst.max(((pow_10_9(x) - r) / r).abs());
        }
        assert!(worst < 2e-12, "max relative error {worst:e}");
        // The lane kernel actually used (AVX2 + FMA where available) against powf too.
        let mut v: Vec<f64> = (0..4096).map(|i| 1e-9 * (1.0 + i as f64)).collect();
        let r: Vec<f64> = v.iter().map(|x| x.powf(10.0 / 9.0)).collect();
        let set = BearingSet::new(&fixtures::bearings());
        #[cfg(target_arch = "x86_64")]
        if set.avx2_fma {
            unsafe { pow_lanes_avx2_fma(&mut v) };
        } else {
            pow_lanes_generic::<false>(&mut v);
        }
        #[cfg(not(target_arch = "x86_64"))]
        pow_lanes_generic::<false>(&mut v);
        for (a, b) in v.iter().zip(&r) {
            assert!(((a - b) / b).abs() < 2e-12, "{a} vs {b}");
        }
        // The lane kernel over the same log-spaced range as the scalar one, and zero.
        let mut v: Vec<f64> = (0..=n)
            .map(|i| 10f64.powf(-12.0 + 10.0 * i as f64 / n as f64))
            .chain([0.0, -1e-6])
            .collect();
        let r: Vec<f64> = v.iter().map(|x| x.max(0.0).powf(10.0 / 9.0)).collect();
        // The portable copy (no FMA) too, whatever this CPU runs.
        let mut v_portable = v.clone();
        pow_lanes_generic::<false>(&mut v_portable);
        for (a, b) in v_portable.iter().zip(&r) {
            assert!(
                (*b == 0.0 && *a == 0.0) || ((a - b) / b).abs() < 2e-12,
                "{a} vs {b}"
            );
        }
        #[cfg(target_arch = "x86_64")]
        if set.avx2_fma {
            unsafe { pow_lanes_avx2_fma(&mut v) };
        } else {
            pow_lanes_generic::<false>(&mut v);
        }
        #[cfg(not(target_arch = "x86_64"))]
        pow_lanes_generic::<false>(&mut v);
        let mut worst_lanes: f64 = 0.0;
        for (a, b) in v.iter().zip(&r) {
            if *b == 0.0 {
                assert_eq!(*a, 0.0);
            } else {
                worst_lanes = worst_lanes.max(((a - b) / b).abs());
            }
        }
        assert!(worst_lanes < 2e-12, "lane kernel: {worst_lanes:e}");
        println!("lane kernel: max relative error vs powf {worst_lanes:e}");
        println!("pow_10_9: max relative error vs powf {worst:e}");
        assert_eq!(pow_10_9(0.0), 0.0);
    }

    #[test]
    fn stiffness_constant_is_palmgren() {
        // Palmgren (two contacts): δ = 7.68e-5 Q^0.9 / l^0.8 (mm, N). At l = 12 mm, Q = 1000 N.
        let q: f64 = 1000.0;
        let delta_mm = 7.68e-5 * q.powf(0.9) / 12f64.powf(0.8);
        let k = roller_stiffness(12e-3);
        let q_back = k * (delta_mm * 1e-3).powf(10.0 / 9.0);
        assert!((q_back - q).abs() < 1e-9 * q, "{q_back}");
    }

    #[test]
    fn forces_match_brute_force_trig_loop() {
        // Reference: the naive per-roller sin_cos + powf loop in the global frame.
        let set = BearingSet::new(&fixtures::bearings());
        let mut worst: f64 = 0.0;
        for case in 0..50 {
            let c = case as f64;
            let th = 0.37 * c;
            let (s, co) = th.sin_cos();
            let mut cage = [[0.0; 3]; 4];
            let mut glob = [[0.0; 3]; 4];
            for (b, g) in glob.iter_mut().enumerate() {
                let bf = b as f64;
                *g = [
                    8e-6 * (0.7 * c + bf).sin(),
                    6e-6 * (1.3 * c - bf).cos(),
                    5e-6 * (0.4 * c + 2.0 * bf).sin(),
                ];
                cage[b] = [co * g[0] + s * g[1], -s * g[0] + co * g[1], g[2]];
            }
            let mut out = [[0.0; 3]; 4];
            set.forces(&cage, &[[0.0; 3]; 4], &mut out);
            for b in 0..4 {
                let f = out[b];
                let fg = [co * f[0] - s * f[1], s * f[0] + co * f[1], f[2]];
                let r = set.force_reference(b, glob[b][0], glob[b][1], glob[b][2], th);
                let scale = r.iter().map(|v| v.abs()).fold(1.0, f64::max);
                for k in 0..3 {
                    worst = worst.max((fg[k] - r[k]).abs() / scale);
                }
            }
        }
        assert!(
            worst < 1e-12,
            "max error relative to the largest component {worst:e}"
        );
    }

    #[test]
    fn zero_displacement_is_equilibrium_and_cage_ratio() {
        let bearings = fixtures::bearings();
        let set = BearingSet::new(&bearings);
        let mut out = [[1.0; 3]; 4];
        set.forces(&[[0.0; 3]; 4], &[[0.0; 3]; 4], &mut out);
        for f in out {
            for v in f {
                assert!(v.abs() < 1e-9, "{f:?}");
            }
        }
        let r = cage_speed_ratio(&bearings[0]);
        assert!(r > 0.4 && r < 0.5, "{r}");
        assert_eq!(set.rollers(), 64);
    }

    /// The kernel as it was before defects (commit 77a29e3), verbatim but for the name: the
    /// reference of the bit-for-bit test.
    fn forces_baseline<const F: bool>(
        set: &BearingSet,
        cage: &[[f64; 3]; 4],
        out: &mut [Force3; 4],
    ) {
        let mut d = [0.0; MAX_ROLLERS];
        for (b, brg) in set.bearings.iter().enumerate() {
            let [x, y, z] = cage[b];
            let (xc, yc) = (brg.cos_a * x, brg.cos_a * y);
            let za = brg.sin_a_signed * z - brg.clearance;
            let r = brg.offset..brg.offset + brg.rollers;
            for (di, (&c, &s)) in d[r.clone()]
                .iter_mut()
                .zip(set.cos_t[r.clone()].iter().zip(&set.sin_t[r]))
            {
                *di = xc * c + (yc * s + za);
            }
        }
        pow_lanes_generic::<F>(&mut d[..set.n_pad]);
        let p = &d;
        for (b, brg) in set.bearings.iter().enumerate() {
            let r = brg.offset..brg.offset + brg.rollers;
            let (pp, cc, ss) = (&p[r.clone()], &set.cos_t[r.clone()], &set.sin_t[r]);
            let mut ax = [0.0; 4];
            let mut ay = [0.0; 4];
            let mut az = [0.0; 4];
            let n4 = pp.len() / 4 * 4;
            for j in (0..n4).step_by(4) {
                for l in 0..4 {
                    ax[l] += pp[j + l] * cc[j + l];
                    ay[l] += pp[j + l] * ss[j + l];
                    az[l] += pp[j + l];
                }
            }
            for j in n4..pp.len() {
                ax[0] += pp[j] * cc[j];
                ay[0] += pp[j] * ss[j];
                az[0] += pp[j];
            }
            let sx = (ax[0] + ax[1]) + (ax[2] + ax[3]);
            let sy = (ay[0] + ay[1]) + (ay[2] + ay[3]);
            let sz = (az[0] + az[1]) + (az[2] + az[3]);
            out[b] = [
                -brg.k * brg.cos_a * sx,
                -brg.k * brg.cos_a * sy,
                -brg.k * brg.sin_a_signed * sz + brg.preload_axial,
            ];
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn forces_baseline_avx2_fma(set: &BearingSet, cage: &[[f64; 3]; 4], out: &mut [Force3; 4]) {
        forces_baseline::<true>(set, cage, out)
    }

    /// The baseline as dispatched on this CPU.
    fn baseline(set: &BearingSet, cage: &[[f64; 3]; 4]) -> [Force3; 4] {
        let mut out = [[0.0; 3]; 4];
        #[cfg(target_arch = "x86_64")]
        if set.avx2_fma {
            unsafe { forces_baseline_avx2_fma(set, cage, &mut out) };
            return out;
        }
        forces_baseline::<false>(set, cage, &mut out);
        out
    }

    /// A reproducible stream of uniforms in [0, 1) (SplitMix64).
    struct Uniform(u64);
    impl Uniform {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn disp(&mut self) -> [[f64; 3]; 4] {
            std::array::from_fn(|_| std::array::from_fn(|_| 2e-5 * (self.next() - 0.5)))
        }
    }

    fn defect(
        bearing: usize,
        kind: DefectKind,
        width: f64,
        depth: f64,
        angle: f64,
    ) -> BearingDefect {
        BearingDefect {
            bearing,
            kind,
            width,
            depth,
            angle,
        }
    }

    fn bits(f: &[Force3; 4]) -> [[u64; 3]; 4] {
        f.map(|v| v.map(f64::to_bits))
    }

    #[test]
    fn healthy_and_unhit_bearings_are_bit_for_bit_the_healthy_kernel() {
        // Reference: the healthy set's own kernel, compared with to_bits (a defect that is
        // absent or under no roller changes no bit), and the kernel before defects
        // (forces_baseline, which sums each bearing's rollers in another order) within
        // rounding: 1e-14 of the largest component.
        let p = crate::dynamics::fixtures::gearbox_params();
        let healthy = BearingSet::new(&p.dynamics.bearings);
        // Zero-size defects are absent; so is everything on a set built without any.
        let zero = healthy
            .clone()
            .with_defects(&[
                defect(0, DefectKind::Outer, 0.0, 1e-4, 0.0),
                defect(2, DefectKind::Inner, 1e-3, 0.0, 0.0),
            ])
            .unwrap();
        assert_eq!(zero.defects().count(), 0);
        // A 1 mm outer spall on bearing 2 (index 1) placed halfway between rollers 4 and 5
        // (cage angle 0): 5.6 mm from either, so no roller is over it.
        let z = healthy.bearings[1].rollers as f64;
        let between = healthy
            .clone()
            .with_defects(&[defect(1, DefectKind::Outer, 1e-3, 1e-4, 2.0 * PI * 4.5 / z)])
            .unwrap();
        let mut rng = Uniform(7);
        let mut out = [[0.0; 3]; 4];
        let mut worst: f64 = 0.0;
        for _ in 0..2000 {
            let cage = rng.disp();
            let old = baseline(&healthy, &cage);
            let angles = std::array::from_fn(|_| std::array::from_fn(|_| 10.0 * rng.next()));
            healthy.forces(&cage, &angles, &mut out);
            let base = bits(&out);
            for (f, g) in out.iter().zip(&old) {
                let scale = g.iter().map(|v| v.abs()).fold(1.0, f64::max);
                for k in 0..3 {
                    worst = worst.max((f[k] - g[k]).abs() / scale);
                }
            }
            zero.forces(&cage, &angles, &mut out);
            assert_eq!(bits(&out), base);
            between.forces(&cage, &[[0.0; 3]; 4], &mut out);
            assert_eq!(bits(&out), base);
            // With the spall under a roller only its bearing changes.
            let hit = [
                [0.0; 3],
                [-2.0 * PI * 0.5 / z, 0.0, 0.0],
                [0.0; 3],
                [0.0; 3],
            ];
            between.forces(&cage, &hit, &mut out);
            let now = bits(&out);
            for b in [0, 2, 3] {
                assert_eq!(now[b], base[b]);
            }
        }
        assert!(
            worst < 1e-14,
            "against the kernel before defects: {worst:e}"
        );
    }

    #[test]
    fn the_avx2_sums_are_the_generic_sums() {
        // Reference: sums_generic with fused multiply–adds (mul_add is correctly rounded with
        // or without the instruction), compared with to_bits over random lanes, for the
        // default sizes (15 and 17 rollers) and others whose last chunk is full or one lane.
        let mut rng = Uniform(11);
        let base = fixtures::bearings();
        for (z0, z1) in [(15, 17), (16, 20), (13, 21), (32, 32)] {
            let mut sizes = base;
            sizes[0].rollers = z0;
            sizes[1].rollers = z1;
            let set = BearingSet::new(&sizes);
            #[cfg(target_arch = "x86_64")]
            if set.avx2_fma {
                for _ in 0..200 {
                    let p: [f64; MAX_ROLLERS + 4] = std::array::from_fn(|_| rng.next() - 0.2);
                    let (mut a, mut b) = ([[0.0; 3]; 4], [[0.0; 3]; 4]);
                    set.sums_generic::<true>(&p, &mut a);
                    unsafe { set.sums_avx2_fma(&p, &mut b) };
                    assert_eq!(
                        a.map(|v| v.map(f64::to_bits)),
                        b.map(|v| v.map(f64::to_bits))
                    );
                }
            }
            // And both are the plain sums over each bearing's rollers.
            let p: [f64; MAX_ROLLERS + 4] = std::array::from_fn(|_| rng.next());
            let mut a = [[0.0; 3]; 4];
            set.sums_generic::<true>(&p, &mut a);
            for (b, brg) in set.bearings.iter().enumerate() {
                let r = brg.offset..brg.offset + brg.rollers;
                let sx: f64 = r.clone().map(|i| p[i] * set.cos_t[i]).sum();
                let sz: f64 = r.clone().map(|i| p[i]).sum();
                assert!((a[b][0] - sx).abs() < 1e-13 && (a[b][2] - sz).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn roller_over_a_spall_loses_the_drop_limit() {
        // Reference: closed form Δ = R − √(R² − (w/2)²) (R the contact's relative radius,
        // (D/2)(1 ± γ)), or the depth h where it is shallower, and the brute-force loop.
        let p = crate::dynamics::fixtures::gearbox_params();
        let bp = &p.dynamics.bearings[0];
        let set = BearingSet::new(&p.dynamics.bearings);
        let brg = set.bearings[0];
        let z = brg.rollers as f64;
        let r = 0.5 * bp.roller_diameter;
        let gamma = bp.roller_diameter / (2.0 * bp.pitch_radius) * bp.contact_angle.cos();
        let w = 1e-3;
        let (th_c, th_s) = (0.3, 1.1);
        let i = 3;
        let th_i = th_c + 2.0 * PI * i as f64 / z;
        // Node pushed 30 µm toward roller 3: δ_3 = 30 µm cos α_e + 2 µm.
        let radial = 30e-6;
        let disp = [radial * th_i.cos(), radial * th_i.sin(), 0.0];
        let delta = radial * brg.cos_a - brg.clearance;
        let k_dir = |q: f64| {
            [
                -q * brg.cos_a * th_i.cos(),
                -q * brg.cos_a * th_i.sin(),
                -q * brg.sin_a_signed,
            ]
        };
        let healthy = set.force_reference(0, disp[0], disp[1], disp[2], th_c);
        let cases = [
            // (kind, angle putting the spall under roller 3's contact, R, depth)
            (DefectKind::Outer, th_i, r * (1.0 + gamma), 1e-3),
            (DefectKind::Inner, th_i - th_s, r * (1.0 - gamma), 1e-3),
            (
                DefectKind::Roller { index: i },
                0.0,
                r * (1.0 + gamma),
                1e-3,
            ),
            (DefectKind::Roller { index: i }, PI, r * (1.0 - gamma), 1e-3),
            // Shallower than the drop limit: loses the depth.
            (DefectKind::Outer, th_i, r * (1.0 + gamma), 5e-6),
        ];
        for (kind, angle, r_eff, depth) in cases {
            let d = set
                .clone()
                .with_defects(&[defect(0, kind, w, depth, angle)])
                .unwrap();
            let limit = r_eff - (r_eff * r_eff - 0.25 * w * w).sqrt();
            let lost = limit.min(depth);
            // 1 mm: 29-41 µm, deeper than 5 µm, shallower than 1 mm.
            assert!(limit > 20e-6 && limit < 50e-6, "{limit}");
            // Expected: the healthy force minus roller 3's lost load along its normal.
            let dq = brg.k * (delta.powf(10.0 / 9.0) - (delta - lost).max(0.0).powf(10.0 / 9.0));
            let lost_f = k_dir(-dq);
            let want: [f64; 3] = std::array::from_fn(|k| healthy[k] + lost_f[k]);
            let spin = 0.0;
            let reference = d.force_reference_at(0, disp, [th_c, th_s, spin], true);
            // The kernel, in the cage frame.
            let (s, c) = th_c.sin_cos();
            let mut cage = [[0.0; 3]; 4];
            cage[0] = [
                c * disp[0] + s * disp[1],
                -s * disp[0] + c * disp[1],
                disp[2],
            ];
            let mut angles = [[0.0; 3]; 4];
            angles[0] = [th_c, th_s, spin];
            let mut out = [[0.0; 3]; 4];
            d.forces(&cage, &angles, &mut out);
            let f = out[0];
            let kernel = [c * f[0] - s * f[1], s * f[0] + c * f[1], f[2]];
            let scale = healthy.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for k in 0..3 {
                assert!(
                    (reference[k] - want[k]).abs() < 1e-12 * scale,
                    "{kind:?} ref {reference:?} vs {want:?}"
                );
                assert!(
                    (kernel[k] - want[k]).abs() < 1e-11 * scale,
                    "{kind:?} kernel {kernel:?} vs {want:?}"
                );
            }
            println!("{kind:?} at {angle:.3}: drop {lost:e} m (limit {limit:e}), lost {dq:.1} N of {:.1} N", brg.k * delta.powf(10.0 / 9.0));
        }
    }

    #[test]
    fn defect_kernel_matches_brute_force() {
        // Reference: force_reference_at (housing frame, sin_cos/atan2 per roller, powf).
        let p = crate::dynamics::fixtures::gearbox_params();
        let set = BearingSet::new(&p.dynamics.bearings)
            .with_defects(&[
                defect(0, DefectKind::Outer, 1.5e-3, 2e-5, 4.0),
                defect(0, DefectKind::Roller { index: 2 }, 1e-3, 1e-4, 0.5),
                defect(1, DefectKind::Inner, 2e-3, 1e-4, -1.0),
                defect(2, DefectKind::Roller { index: 16 }, 2e-3, 1e-4, 2.0),
                defect(3, DefectKind::Outer, 3e-3, 1e-5, 0.2),
                defect(3, DefectKind::Inner, 1e-3, 1e-4, 0.7),
            ])
            .unwrap();
        let mut rng = Uniform(11);
        let mut worst: f64 = 0.0;
        let mut hits = 0;
        let mut out = [[0.0; 3]; 4];
        for case in 0..20_000 {
            let glob = rng.disp();
            let mut cage = [[0.0; 3]; 4];
            let mut angles = [[0.0; 3]; 4];
            let mut rots = [(0.0, 0.0); 4];
            for b in 0..4 {
                // Wrapped and unwrapped angles; every 4th case with a roller's contact
                // steered onto a spall.
                let scale = if case % 2 == 0 { 2.0 * PI } else { 20.0 };
                angles[b] = std::array::from_fn(|_| scale * rng.next());
                let (s, c) = angles[b][0].sin_cos();
                rots[b] = (s, c);
                let g = glob[b];
                cage[b] = [c * g[0] + s * g[1], -s * g[0] + c * g[1], g[2]];
            }
            if case % 4 == 1 {
                let z = set.bearings[0].rollers as f64;
                angles[0][0] = 4.0 - 2.0 * PI * (case % 15) as f64 / z + 1e-3 * (rng.next() - 0.5);
                let (s, c) = angles[0][0].sin_cos();
                rots[0] = (s, c);
                let g = glob[0];
                cage[0] = [c * g[0] + s * g[1], -s * g[0] + c * g[1], g[2]];
                angles[0][2] = -0.5 + 0.4 * (rng.next() - 0.5) + PI * (case % 2) as f64;
            }
            set.forces(&cage, &angles, &mut out);
            let healthy = baseline(&set, &cage);
            for b in 0..4 {
                let (s, c) = rots[b];
                let f = out[b];
                let fg = [c * f[0] - s * f[1], s * f[0] + c * f[1], f[2]];
                let r = set.force_reference_at(b, glob[b], angles[b], true);
                let sc = r.iter().map(|v| v.abs()).fold(1.0, f64::max);
                for k in 0..3 {
                    worst = worst.max((fg[k] - r[k]).abs() / sc);
                }
                if out[b] != healthy[b] {
                    hits += 1;
                }
            }
        }
        println!("worst {worst:e}, {hits} bearing evaluations changed by a defect");
        assert!(
            worst < 1e-12,
            "max error relative to the largest component {worst:e}"
        );
        assert!(hits > 2000, "{hits}");
    }

    #[test]
    fn bad_defects_are_refused_by_name() {
        let p = crate::dynamics::fixtures::gearbox_params();
        let set = BearingSet::new(&p.dynamics.bearings);
        let name = |d: BearingDefect| match set.clone().with_defects(&[d]) {
            Err(DynamicsError::InvalidDefect { name, .. }) => name,
            other => panic!("{d:?} accepted: {other:?}"),
        };
        assert_eq!(
            name(defect(4, DefectKind::Outer, 1e-3, 1e-4, 0.0)),
            "bearing"
        );
        assert_eq!(
            name(defect(0, DefectKind::Outer, -1e-3, 1e-4, 0.0)),
            "width"
        );
        assert_eq!(
            name(defect(0, DefectKind::Inner, 1e-3, f64::NAN, 0.0)),
            "depth"
        );
        assert_eq!(
            name(defect(0, DefectKind::Inner, 1e-3, 1e-4, f64::INFINITY)),
            "angle"
        );
        assert_eq!(
            name(defect(0, DefectKind::Roller { index: 15 }, 1e-3, 1e-4, 0.0)),
            "roller"
        );
        // Roller spacing on bearing 1's outer race: 2π · 26.64 mm / 15 = 11.2 mm; inner
        // 2π · 19.36 / 15 = 8.1 mm; half the roller circumference π · 3.75 = 11.8 mm.
        assert_eq!(
            name(defect(0, DefectKind::Outer, 11.2e-3, 1e-4, 0.0)),
            "width"
        );
        assert!(set
            .clone()
            .with_defects(&[defect(0, DefectKind::Outer, 11.1e-3, 1e-4, 0.0)])
            .is_ok());
        assert_eq!(
            name(defect(0, DefectKind::Inner, 8.2e-3, 1e-4, 0.0)),
            "width"
        );
        assert_eq!(
            name(defect(
                0,
                DefectKind::Roller { index: 0 },
                11.8e-3,
                1e-4,
                0.0
            )),
            "width"
        );
        let twice = [
            defect(1, DefectKind::Inner, 1e-3, 1e-4, 0.0),
            defect(1, DefectKind::Inner, 2e-3, 1e-4, 1.0),
        ];
        assert!(matches!(
            set.clone().with_defects(&twice),
            Err(DynamicsError::InvalidDefect { name: "kind", .. })
        ));
    }

    #[test]
    fn fault_orders_are_the_textbook_formulas() {
        // Reference: Randall & Antoni (2011) eq. 1-4 written out for the default 30206-size
        // set (Z = 15, D = 7.5 mm, d_m = 46 mm, α = 14°) and the 30212 size (17, 13, 85, 15°).
        let p = crate::dynamics::fixtures::gearbox_params();
        for (b, (z, d, dm, a)) in [(15.0, 7.5, 46.0, 14.0f64), (17.0, 13.0, 85.0, 15.0)]
            .into_iter()
            .enumerate()
        {
            let o = fault_orders(&p.dynamics.bearings[b]);
            let c = (d / dm) * a.to_radians().cos();
            let want = [
                0.5 * (1.0 - c),
                z / 2.0 * (1.0 - c),
                z / 2.0 * (1.0 + c),
                dm / (2.0 * d) * (1.0 - c * c),
            ];
            let got = [o.ftf, o.bpfo, o.bpfi, o.bsf];
            for k in 0..4 {
                assert!(
                    (got[k] - want[k]).abs() < 1e-12 * want[k],
                    "{b} {k}: {got:?} vs {want:?}"
                );
            }
            assert!((o.ftf - cage_speed_ratio(&p.dynamics.bearings[b])).abs() < 1e-15);
            assert!((o.bpfo + o.bpfi - z).abs() < 1e-12);
            let sp = spin_per_cage_angle(&p.dynamics.bearings[b]);
            assert!((sp - o.bsf / o.ftf).abs() < 1e-12 * sp);
            println!(
                "bearing size {b}: FTF {:.4} BPFO {:.4} BPFI {:.4} BSF {:.4} orders",
                o.ftf, o.bpfo, o.bpfi, o.bsf
            );
        }
    }
}
