//! Figures of one wear level, as the `tvms` command reports them (pure).

use serde::Serialize;

use super::mesh::{fourier_eval, MeshModel, MeshTables, WearState};

/// Scalar figures of one wear level. Field names carry their units.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct WearLevelSummary {
    /// N_s, mesh cycles of each pinion tooth.
    pub wear_cycles: f64,
    /// Mean TVMS over one mesh period, N/m (normal line of action).
    pub mean_tvms_n_per_m: f64,
    pub min_tvms_n_per_m: f64,
    pub max_tvms_n_per_m: f64,
    /// Transverse contact ratio ε_α.
    pub eps_alpha: f64,
    /// Overlap ratio ε_β.
    pub eps_beta: f64,
    /// Deepest wear on the pinion flanks, m.
    pub max_wear_depth_pinion_m: f64,
    /// Deepest wear on the wheel flanks, m.
    pub max_wear_depth_wheel_m: f64,
    /// Peak-to-peak of the raw unloaded wear transmission error (min over the pairs' gaps,
    /// see [`super::mesh`]) over a mesh period, m.
    pub wear_te_peak_to_peak_m: f64,
    /// Peak-to-peak of SPEC §2's literal sum of the pairs' gaps, m (for comparison only).
    pub wear_te_sum_of_pairs_peak_to_peak_m: f64,
    /// Peak-to-peak of the loaded static TE under the nominal load (wear gaps + elastic
    /// deflection of the pairs in parallel), m.
    pub loaded_te_peak_to_peak_m: f64,
    /// Peak-to-peak of its fifth-order Fourier fit (what the dynamics uses), m.
    pub wear_te_fit_peak_to_peak_m: f64,
    /// Fourier coefficients [a0, a1, b1, …, a5, b5] of the wear TE, m.
    pub wear_te_fourier_m: Vec<f64>,
    /// Mean load-weighted friction coefficient over the period.
    pub mean_friction_coefficient: f64,
    /// Torque on the pinion, N·m.
    pub load_torque_nm: f64,
}

/// Peak-to-peak of a sequence.
pub fn peak_to_peak(v: impl IntoIterator<Item = f64>) -> f64 {
    let (lo, hi) = v
        .into_iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        });
    if lo.is_finite() {
        hi - lo
    } else {
        0.0
    }
}

impl WearLevelSummary {
    /// Figures of `wear` and its `tables`.
    pub fn new(model: &MeshModel, wear: &WearState, tables: &MeshTables) -> Self {
        let (mean, min, max) = tables.k_m_stats();
        let n = tables.len();
        let fit_pp = peak_to_peak(
            (0..4 * n).map(|k| fourier_eval(&tables.wear_te_fourier, k as f64 / (4 * n) as f64)),
        );
        let mu = (0..n)
            .map(|k| tables.sample(k as f64 / n as f64).mu_mean)
            .sum::<f64>()
            / n as f64;
        Self {
            wear_cycles: wear.cycles,
            mean_tvms_n_per_m: mean,
            min_tvms_n_per_m: min,
            max_tvms_n_per_m: max,
            eps_alpha: model.geo.eps_alpha,
            eps_beta: model.geo.eps_beta,
            max_wear_depth_pinion_m: wear.pinion.iter().copied().fold(0.0, f64::max),
            max_wear_depth_wheel_m: wear.wheel.iter().copied().fold(0.0, f64::max),
            wear_te_peak_to_peak_m: peak_to_peak(tables.wear_te_raw.iter().copied()),
            wear_te_sum_of_pairs_peak_to_peak_m: peak_to_peak(
                (0..n).map(|k| model.wear_te_sum_of_pairs(wear, k as f64 / n as f64)),
            ),
            loaded_te_peak_to_peak_m: peak_to_peak(tables.loaded_te.iter().copied()),
            wear_te_fit_peak_to_peak_m: fit_pp,
            wear_te_fourier_m: tables.wear_te_fourier.to_vec(),
            mean_friction_coefficient: mu,
            load_torque_nm: model.params().operating.load_torque,
        }
    }
}
