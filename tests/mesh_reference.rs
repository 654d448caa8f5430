//! The mesh model held against its references: the study's Table 2, ISO 6336-1, closed forms,
//! and its own convergence. Each test names its reference.

use gearbox_sim::config::load;
use gearbox_sim::gear::mesh::{fourier_eval, MeshModel};
use gearbox_sim::gear::summary::WearLevelSummary;

fn model(sets: &[&str]) -> MeshModel {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    MeshModel::new(
        &load(None, &sets)
            .expect("parameters validate")
            .mesh_params(),
    )
}

/// Study Table 2: average TVMS over a mesh cycle, healthy and worn.
const STUDY_HEALTHY: f64 = 5.348e8;
const STUDY_DROPS_PERCENT: [f64; 3] = [-0.34, -0.88, -1.61];

#[test]
fn table2_mean_tvms_and_its_drop_with_wear() {
    let m = model(&[]);
    let healthy = m.tables_for_wear(0.0).k_m_stats().0;
    assert!(
        (healthy / STUDY_HEALTHY - 1.0).abs() < 0.05,
        "healthy mean TVMS {healthy:.4e} vs study {STUDY_HEALTHY:.4e} (±5 %)"
    );
    let mut prev = healthy;
    for (n, study) in [1e8, 2e8, 3e8].into_iter().zip(STUDY_DROPS_PERCENT) {
        let mean = m.tables_for_wear(n).k_m_stats().0;
        let drop = (mean / healthy - 1.0) * 100.0;
        assert!(
            mean < prev,
            "TVMS must fall strictly with wear: {mean} at {n:e} vs {prev}"
        );
        assert!(
            (drop - study).abs() <= 0.5,
            "N_s {n:e}: drop {drop:.3} % vs study {study} % (±0.5 pp)"
        );
        prev = mean;
    }
}

#[test]
fn iso_6336_single_and_mesh_stiffness_band() {
    // ISO 6336-1:2019 method B: q' = 0.04723 + 0.15551/z_n1 + 0.25791/z_n2 (x = 0),
    // c'_th = 1/q', c' = c'_th · C_M · C_R · C_B · cos β with C_M = 0.8, C_R = C_B = 1,
    // c_γα = c' (0.75 ε_α + 0.25), in N/(mm·µm); times b for the mesh. ISO's formula is an
    // empirical fit (stated accuracy of its order ±20 %); the PEM model must land inside ±25 %.
    let m = model(&[]);
    let g = &m.geo;
    let beta = g.helix_angle;
    let zn = |z: u32| z as f64 / (g.base_helix_angle.cos().powi(2) * beta.cos());
    let q = 0.04723 + 0.15551 / zn(g.pinion.z) + 0.25791 / zn(g.wheel.z);
    let c_single = 1.0 / q * 0.8 * beta.cos();
    let c_gamma_alpha = c_single * (0.75 * g.eps_alpha + 0.25);
    let iso_mesh = c_gamma_alpha * g.face_width * 1e3 * 1e6; // N/(mm·µm) · mm → N/m
    let mean = m.tables_for_wear(0.0).k_m_stats().0;
    let ratio = mean / iso_mesh;
    assert!(
        (0.75..1.25).contains(&ratio),
        "PEM {mean:.4e} vs ISO 6336 {iso_mesh:.4e} (ratio {ratio:.3})"
    );
}

#[test]
fn converges_in_slices_profile_points_and_table_points() {
    // Self-convergence: doubling each discretisation changes the mean TVMS by < 0.05 % and
    // the worn (3e8) mean by < 0.1 %.
    let figures = |sets: &[&str]| {
        let m = model(sets);
        (
            m.tables_for_wear(0.0).k_m_stats().0,
            m.tables_for_wear(3e8).k_m_stats().0,
        )
    };
    let base = figures(&[]);
    for sets in [
        &["mesh_slices=80"][..],
        &["profile_points=320"],
        &["mesh_table_points=1024"],
    ] {
        let fine = figures(sets);
        assert!(
            (fine.0 / base.0 - 1.0).abs() < 5e-4,
            "{sets:?}: healthy {} vs {}",
            fine.0,
            base.0
        );
        assert!(
            (fine.1 / base.1 - 1.0).abs() < 1e-3,
            "{sets:?}: worn {} vs {}",
            fine.1,
            base.1
        );
    }
}

#[test]
fn table_sample_matches_direct_evaluation() {
    // Naive reference: the model's direct sum over slices and pairs at phases between table
    // points; linear interpolation of a 512-point table must agree within 0.1 %.
    let m = model(&[]);
    let wear = m.wear_after(2e8);
    let t = m.tables(&wear);
    let ks = m.slice_stiffness(&wear);
    for k in 0..97 {
        let ph = (k as f64 + 0.37) / 97.0;
        let direct = m.mesh_stiffness(&ks, ph);
        let s = t.sample(ph);
        assert!(
            (s.k_m / direct - 1.0).abs() < 1e-3,
            "phase {ph}: {} vs {direct}",
            s.k_m
        );
        assert!(s.k_m.is_finite() && s.e_wear.is_finite() && s.friction_force.is_finite());
        let e = fourier_eval(&t.wear_te_fourier, ph);
        assert!((s.e_wear - e).abs() < 1e-3 * t.wear_te_fourier[0].abs().max(1e-9));
    }
}

#[test]
fn lsf_sums_to_one_and_stays_in_range() {
    let m = model(&[]);
    for n in [0.0, 3e8] {
        let t = m.tables_for_wear(n);
        for k in 0..t.len() {
            let lsf = t.lsf(k as f64 / t.len() as f64);
            let sum: f64 = lsf.iter().sum();
            assert!((sum - 1.0).abs() < 1e-12, "sum {sum}");
            assert!(lsf.iter().all(|v| (0.0..=1.0).contains(v)));
        }
    }
}

#[test]
fn wear_is_zero_at_the_pitch_point_grows_with_cycles_and_never_decreases() {
    // Reference: the Archard law's slip factor |(V1 − V2)/V1| vanishes at the pitch point.
    let m = model(&[]);
    let p = m.u.len();
    let pitch = m.geo.pitch_point_u();
    let k_pitch =
        m.u.iter()
            .enumerate()
            .min_by(|a, b| (a.1 - pitch).abs().total_cmp(&(b.1 - pitch).abs()))
            .map(|(k, _)| k)
            .expect("profile grid is not empty");
    let mut state = m.healthy();
    let mut prev = state.clone();
    let mut max_prev = 0.0;
    for _ in 0..4 {
        m.advance_wear(&mut state, 5e7);
        for (a, b) in state
            .pinion
            .iter()
            .zip(&prev.pinion)
            .chain(state.wheel.iter().zip(&prev.wheel))
        {
            assert!(a >= b, "wear decreased: {a} < {b}");
        }
        let max = state.pinion.iter().copied().fold(0.0, f64::max);
        assert!(max > max_prev);
        max_prev = max;
        for j in 0..m.slice_z.len() {
            // The grid point nearest the pitch point is within half a grid step of it, where
            // the slip ratio is below 2 % of its value at the path ends.
            let at_pitch = state.pinion[j * p + k_pitch];
            assert!(at_pitch < 0.02 * max, "slice {j}: {at_pitch} vs max {max}");
        }
        prev = state.clone();
    }
}

#[test]
fn friction_coefficient_is_within_physical_bounds() {
    let m = model(&[]);
    let t = m.tables_for_wear(1e8);
    for k in 0..t.len() {
        let s = t.sample(k as f64 / t.len() as f64);
        assert!((0.0..=0.15 + 1e-9).contains(&s.mu_mean), "{}", s.mu_mean);
        // |Σ share µ sgn| ≤ Σ share µ.
        assert!(s.friction_force.abs() <= s.mu_mean + 1e-12);
    }
}

/// Closed form: with µ at its clamp µ_max over the whole contact line (the default load makes
/// the law's µ* exceed it everywhere) and the pair's load spread uniformly along its line, the
/// friction per unit mesh force of a healthy helical mesh is
/// Σ_i (k_i / k_m) µ_max (L_rec,i − L_app,i) / (L_rec,i + L_app,i), where L_rec and L_app are
/// the lengths (along the face) of pair i's contact line beyond and before the pitch point.
/// The line u(z) = ψ p_bt − z tan β_b (0 ≤ z ≤ b) is clipped to the path [0, L]; it crosses the
/// pitch point u_p gradually, so the friction of a helical mesh reverses continuously — it must
/// not step each time one of the N slices' centres crosses the pitch line.
#[test]
fn helical_friction_reverses_continuously_along_the_contact_line() {
    for slices in ["mesh_slices=40", "mesh_slices=13"] {
        let m = model(&[slices, "mesh_table_points=2048"]);
        let t = m.tables_for_wear(0.0);
        let g = &m.geo;
        let (tb, l, b, pb) = (
            g.base_helix_angle.tan(),
            g.path_length,
            g.face_width,
            g.base_pitch,
        );
        let up = g.pitch_point_u();
        // Length along z of {z ∈ [0, b] : lo < ψ p_bt − z tan β_b ≤ hi}.
        let length = |psi: f64, lo: f64, hi: f64| -> f64 {
            let u0 = psi * pb; // u at z = 0; u(b) = u0 − b tan β_b
            let z_of = |u: f64| ((u0 - u) / tb).clamp(0.0, b);
            (z_of(lo) - z_of(hi)).max(0.0)
        };
        let mut worst: f64 = 0.0;
        for r in 0..t.len() {
            let phase = r as f64 / t.len() as f64;
            let s = t.sample(phase);
            assert!(
                (s.mu_mean - 0.15).abs() < 1e-12,
                "the premise: µ at its clamp everywhere"
            );
            let mut expected = 0.0;
            for i in 0..t.pairs() {
                let psi = phase + i as f64;
                let (app, rec) = (length(psi, 0.0, up), length(psi, up, l));
                if app + rec > 0.0 && s.k_pair[i] > 0.0 {
                    expected += s.k_pair[i] / s.k_m * 0.15 * (rec - app) / (rec + app);
                }
            }
            worst = worst.max((s.friction_force - expected).abs());
        }
        // 1e-9 of a unit mesh force: float rounding only (the friction column is O(0.1)).
        assert!(
            worst < 1e-9,
            "{slices}: friction off the closed form by {worst:.3e}"
        );
    }
}

#[test]
fn summary_reports_study_contact_ratios() {
    let m = model(&[]);
    let wear = m.wear_after(1e8);
    let t = m.tables(&wear);
    let s = WearLevelSummary::new(&m, &wear, &t);
    assert!((s.eps_alpha / 1.596 - 1.0).abs() < 0.005 && (s.eps_beta / 1.030 - 1.0).abs() < 0.005);
    assert!(
        s.max_wear_depth_pinion_m > s.max_wear_depth_wheel_m,
        "the pinion meshes twice as often"
    );
    assert!(s.wear_te_peak_to_peak_m > 0.0);
}
