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
//! # Implementation (PERF-NOTES)
//! Rollers are evaluated in the cage frame: the caller rotates each node's (x, y) by −θ_c once
//! per evaluation; the roller angles 2π i / Z are then fixed tables of cos and sin. δ for all
//! rollers of all bearings is written into one packed array, clamped with `max(δ, 0)`,
//! raised to 10/9 by [`pow_10_9`] in one branch-free pass, and reduced per bearing with four
//! independent accumulators.

use std::f64::consts::PI;

use crate::config::BearingParams;

/// Most rollers of the four bearings together (4 × the 32-roller limit of the parameters).
pub const MAX_ROLLERS: usize = 128;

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

/// x^(10/9) for x ≥ 0, branch-free, no library calls: x · 2^(log₂(x) / 9).
///
/// log₂ by integer range reduction (exponent and mantissa from the bits, mantissa folded into
/// [√½, √2) by a select) and the atanh series ln m = 2 Σ s^(2k+1)/(2k+1), s = (m−1)/(m+1),
/// to k = 6 (|s| ≤ 0.172); 2^y by rounding with the 1.5·2⁵² trick, a degree-11 Taylor
/// polynomial of e^(f ln 2) on |f| ≤ ½ (Estrin's scheme, short dependency chains), and the
/// exponent written into the bits. Maximum relative error against `powf` over 1e-12..1e-2
/// (roller deflections in m, and far beyond): below 2e-13 (test `pow_matches_powf`). Zero
/// gives zero; subnormal inputs lose relative accuracy (their result is below 1e-300 anyway).
#[inline(always)]
pub fn pow_10_9(x: f64) -> f64 {
    pow_10_9_impl::<{ cfg!(target_feature = "fma") }>(x)
}

#[inline(always)]
fn pow_10_9_impl<const F: bool>(x: f64) -> f64 {
    const MANT: u64 = 0x000F_FFFF_FFFF_FFFF;
    const ONE: u64 = 0x3FF0_0000_0000_0000;
    const TWO52: u64 = 0x4330_0000_0000_0000;
    let bits = x.to_bits();
    // Biased exponent as a float: 2^52 + e_b − (2^52 + 1023).
    let e = f64::from_bits(TWO52 | (bits >> 52)) - (4_503_599_627_370_496.0 + 1023.0);
    let m = f64::from_bits((bits & MANT) | ONE);
    let big = m > std::f64::consts::SQRT_2;
    let m = if big { 0.5 * m } else { m };
    let e = if big { e + 1.0 } else { e };
    let s = (m - 1.0) / (m + 1.0);
    let u = s * s;
    let u2 = u * u;
    let u4 = u2 * u2;
    let a = fma::<F>(u, 1.0 / 3.0, 1.0);
    let b = fma::<F>(u, 1.0 / 7.0, 1.0 / 5.0);
    let c = fma::<F>(u, 1.0 / 11.0, 1.0 / 9.0);
    let c = fma::<F>(u2, 1.0 / 13.0, c);
    let p = fma::<F>(u4, c, fma::<F>(u2, b, a));
    let ln_m = 2.0 * s * p;
    let y = fma::<F>(ln_m, std::f64::consts::LOG2_E / 9.0, e * (1.0 / 9.0));
    const ROUND: f64 = 6_755_399_441_055_744.0; // 1.5 · 2^52
    let r = y + ROUND;
    let n = r - ROUND;
    let g = (y - n) * std::f64::consts::LN_2;
    // e^g, |g| ≤ ln2 / 2, Taylor to degree 11 (remainder < 7e-15), Estrin.
    let g2 = g * g;
    let g4 = g2 * g2;
    let p01 = 1.0 + g;
    let p23 = fma::<F>(g, 1.0 / 6.0, 0.5);
    let p45 = fma::<F>(g, 1.0 / 120.0, 1.0 / 24.0);
    let p67 = fma::<F>(g, 1.0 / 5_040.0, 1.0 / 720.0);
    let p89 = fma::<F>(g, 1.0 / 362_880.0, 1.0 / 40_320.0);
    let p1011 = fma::<F>(g, 1.0 / 39_916_800.0, 1.0 / 3_628_800.0);
    let p03 = fma::<F>(g2, p23, p01);
    let p47 = fma::<F>(g2, p67, p45);
    let p811 = fma::<F>(g2, p1011, p89);
    let q = fma::<F>(g4, fma::<F>(g4, p811, p47), p03);
    let two_n = f64::from_bits(r.to_bits().wrapping_add(1023) << 52);
    x * q * two_n
}

/// Lanes processed together by [`pow_lanes_generic`].
const BLOCK: usize = 8;

/// `v[i] ← max(v[i], 0)^(10/9)` over a block, in one branch-free pass. The same arithmetic as
/// [`pow_10_9`], but written stage by stage over blocks of 8 lanes: each stage is a short loop
/// the compiler turns into two independent vector operations, so the long dependency chain of
/// one lane does not stall the scheduler (lane-at-a-time code ran latency-bound, ~4× slower).
#[inline(always)]
fn pow_lanes_generic<const F: bool>(v: &mut [f64]) {
    const MANT: u64 = 0x000F_FFFF_FFFF_FFFF;
    const ONE: u64 = 0x3FF0_0000_0000_0000;
    const TWO52: u64 = 0x4330_0000_0000_0000;
    const ROUND: f64 = 6_755_399_441_055_744.0;
    let mut chunks = v.chunks_exact_mut(BLOCK);
    for c in &mut chunks {
        let mut x = [0.0; BLOCK];
        let mut e = [0.0; BLOCK];
        let mut m = [0.0; BLOCK];
        for i in 0..BLOCK {
            x[i] = c[i].max(0.0);
            let bits = x[i].to_bits();
            e[i] = f64::from_bits(TWO52 | (bits >> 52)) - (4_503_599_627_370_496.0 + 1023.0);
            m[i] = f64::from_bits((bits & MANT) | ONE);
        }
        for i in 0..BLOCK {
            let big = m[i] > std::f64::consts::SQRT_2;
            m[i] = if big { 0.5 * m[i] } else { m[i] };
            e[i] = if big { e[i] + 1.0 } else { e[i] };
        }
        let mut s = [0.0; BLOCK];
        for i in 0..BLOCK {
            s[i] = (m[i] - 1.0) / (m[i] + 1.0);
        }
        let mut y = [0.0; BLOCK];
        for i in 0..BLOCK {
            let u = s[i] * s[i];
            let u2 = u * u;
            let u4 = u2 * u2;
            let a = fma::<F>(u, 1.0 / 3.0, 1.0);
            let b = fma::<F>(u, 1.0 / 7.0, 1.0 / 5.0);
            let cc = fma::<F>(u, 1.0 / 11.0, 1.0 / 9.0);
            let cc = fma::<F>(u2, 1.0 / 13.0, cc);
            let p = fma::<F>(u4, cc, fma::<F>(u2, b, a));
            let ln_m = 2.0 * s[i] * p;
            y[i] = fma::<F>(ln_m, std::f64::consts::LOG2_E / 9.0, e[i] * (1.0 / 9.0));
        }
        for i in 0..BLOCK {
            let r = y[i] + ROUND;
            let n = r - ROUND;
            let g = (y[i] - n) * std::f64::consts::LN_2;
            let g2 = g * g;
            let g4 = g2 * g2;
            let p01 = 1.0 + g;
            let p23 = fma::<F>(g, 1.0 / 6.0, 0.5);
            let p45 = fma::<F>(g, 1.0 / 120.0, 1.0 / 24.0);
            let p67 = fma::<F>(g, 1.0 / 5_040.0, 1.0 / 720.0);
            let p89 = fma::<F>(g, 1.0 / 362_880.0, 1.0 / 40_320.0);
            let p1011 = fma::<F>(g, 1.0 / 39_916_800.0, 1.0 / 3_628_800.0);
            let p03 = fma::<F>(g2, p23, p01);
            let p47 = fma::<F>(g2, p67, p45);
            let p811 = fma::<F>(g2, p1011, p89);
            let q = fma::<F>(g4, fma::<F>(g4, p811, p47), p03);
            let two_n = f64::from_bits(r.to_bits().wrapping_add(1023) << 52);
            c[i] = x[i] * q * two_n;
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
    n_pad: usize,
    avx2_fma: bool,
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
        let n_pad = offset.div_ceil(8) * 8;
        Self {
            bearings,
            cos_t,
            sin_t,
            n_pad: n_pad.min(MAX_ROLLERS),
            avx2_fma: has_avx2_fma(),
        }
    }

    /// Total rollers.
    pub fn rollers(&self) -> usize {
        self.bearings.iter().map(|b| b.rollers).sum()
    }

    /// Forces of the four bearings on their nodes. `cage[b]` is node b's displacement
    /// (x', y', z) in its cage frame (x, y rotated by −θ_c), m; the result is in the same frame,
    /// N. No allocation, no trigonometry.
    #[inline]
    pub fn forces(&self, cage: &[[f64; 3]; 4], out: &mut [Force3; 4]) {
        #[cfg(target_arch = "x86_64")]
        if self.avx2_fma {
            // SAFETY: the CPU supports AVX2 and FMA (checked at construction).
            unsafe { self.forces_avx2_fma(cage, out) };
            return;
        }
        self.forces_impl::<false>(cage, out);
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
    pub(crate) fn forces_avx2_fma(&self, cage: &[[f64; 3]; 4], out: &mut [Force3; 4]) {
        self.forces_impl::<true>(cage, out);
    }

    #[inline(always)]
    fn forces_impl<const F: bool>(&self, cage: &[[f64; 3]; 4], out: &mut [Force3; 4]) {
        let mut d = [0.0; MAX_ROLLERS];
        for (b, brg) in self.bearings.iter().enumerate() {
            let [x, y, z] = cage[b];
            let (xc, yc) = (brg.cos_a * x, brg.cos_a * y);
            let za = brg.sin_a_signed * z - brg.clearance;
            let r = brg.offset..brg.offset + brg.rollers;
            for (di, (&c, &s)) in d[r.clone()]
                .iter_mut()
                .zip(self.cos_t[r.clone()].iter().zip(&self.sin_t[r]))
            {
                *di = xc * c + (yc * s + za);
            }
        }
        // Padding lanes stay 0 (never read by the reductions).
        pow_lanes_generic::<F>(&mut d[..self.n_pad]);
        let p = &d;
        for (b, brg) in self.bearings.iter().enumerate() {
            let r = brg.offset..brg.offset + brg.rollers;
            let (pp, cc, ss) = (&p[r.clone()], &self.cos_t[r.clone()], &self.sin_t[r]);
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

    /// Naive reference for one bearing: global-frame displacement (x, y, z), cage angle θ_c,
    /// roller angles by `sin_cos`, `powf`. For tests.
    pub fn force_reference(&self, b: usize, x: f64, y: f64, z: f64, cage_angle: f64) -> Force3 {
        let brg = &self.bearings[b];
        let mut f = [0.0, 0.0, brg.preload_axial];
        for i in 0..brg.rollers {
            let th = cage_angle + 2.0 * PI * i as f64 / brg.rollers as f64;
            let (s, c) = th.sin_cos();
            let delta = (x * c + y * s) * brg.cos_a + z * brg.sin_a_signed - brg.clearance;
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
    use crate::config::load;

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
        assert!(worst < 2e-13, "max relative error {worst:e}");
        // The lane kernel actually used (AVX2 + FMA where available) against powf too.
        let mut v: Vec<f64> = (0..4096).map(|i| 1e-9 * (1.0 + i as f64)).collect();
        let r: Vec<f64> = v.iter().map(|x| x.powf(10.0 / 9.0)).collect();
        let set = BearingSet::new(&load(None, &[]).unwrap().dynamics.bearings);
        #[cfg(target_arch = "x86_64")]
        if set.avx2_fma {
            unsafe { pow_lanes_avx2_fma(&mut v) };
        } else {
            pow_lanes_generic::<false>(&mut v);
        }
        #[cfg(not(target_arch = "x86_64"))]
        pow_lanes_generic::<false>(&mut v);
        for (a, b) in v.iter().zip(&r) {
            assert!(((a - b) / b).abs() < 2e-13, "{a} vs {b}");
        }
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
        let p = load(None, &[]).unwrap();
        let set = BearingSet::new(&p.dynamics.bearings);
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
            set.forces(&cage, &mut out);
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
        let p = load(None, &[]).unwrap();
        let set = BearingSet::new(&p.dynamics.bearings);
        let mut out = [[1.0; 3]; 4];
        set.forces(&[[0.0; 3]; 4], &mut out);
        for f in out {
            for v in f {
                assert!(v.abs() < 1e-9, "{f:?}");
            }
        }
        let r = cage_speed_ratio(&p.dynamics.bearings[0]);
        assert!(r > 0.4 && r < 0.5, "{r}");
        assert_eq!(set.rollers(), 64);
    }
}
