//! The study-dynamics profile (issue 14): `params/study-dynamics.yaml`, layered on
//! `params/study.yaml`, sets only the parameters the study does not state, each inside the range
//! issue 14 names as physically defensible, and gives the Table 3 its calibration found
//! (`benches/calibrate_study.py`; docs/study.md "The study-dynamics profile"). The second test
//! is the calibration's record: when the physics moves, it says the profile must be refitted.

use gearbox_sim::analysis::classify::Motion;
use gearbox_sim::config::ParamLayers;
use gearbox_sim::study::{sweep_point, CaseSettings};

const STUDY: &str = include_str!("../params/study.yaml");
const PROFILE: &str = include_str!("../params/study-dynamics.yaml");

/// (key, low, high): issue 14's ranges (backlash 10–100 µm is the full normal backlash, the
/// parameter its half-width), and the wear load the study's Table 2 was fitted to.
const FITTED: [(&str, f64, f64); 5] = [
    ("load_torque_nm", 0.1, 50.0),
    ("static_te_amplitude_um", 1.0, 10.0),
    ("mesh_damping_ratio", 0.03, 0.17),
    ("backlash_half_width_um", 5.0, 50.0),
    ("wear_load_torque_nm", 198.0, 198.0),
];

fn layers(with_profile: bool) -> ParamLayers {
    let mut l = ParamLayers::defaults();
    l.apply_file("params/study.yaml", STUDY).unwrap();
    if with_profile {
        l.apply_file("params/study-dynamics.yaml", PROFILE).unwrap();
    }
    l
}

#[test]
fn the_profile_sets_only_the_unstated_parameters_inside_their_ranges() {
    let (study, profile) = (layers(false), layers(true));
    let changed: Vec<&str> = profile
        .keys()
        .filter(|k| study.get(k) != profile.get(k))
        .collect();
    let mut expected: Vec<&str> = FITTED.iter().map(|f| f.0).collect();
    expected.sort_unstable();
    assert_eq!(changed, expected, "keys the profile changes");
    for (key, lo, hi) in FITTED {
        let v = profile.get(key).and_then(|v| v.as_f64()).unwrap();
        assert!((lo..=hi).contains(&v), "{key} = {v} outside {lo}–{hi}");
    }
    // Nothing else changes, so the study's model (perfect gears, healthy bearings, SPEC §5's
    // ungated damper) is kept; and the layered set is valid.
    assert_eq!(
        study.get("mesh_damping_model"),
        profile.get("mesh_damping_model")
    );
    profile.validate().unwrap();
}

#[test]
fn the_profile_gives_the_calibrated_table_3() {
    // Reference: the calibration's own run (benches/calibrate_study.py, best J = 1.07; the
    // sweep grid 5218–6318:100 r/min, whose 5818 r/min point is this), also what
    // `simulate --params-file params/study.yaml --params-file params/study-dynamics.yaml
    // --speed-rpm 5818` prints: healthy chaotic (λ₁ > 0, x_n p-p 51.7 µm at the unrounded fit,
    // 54.5 µm with the profile's rounded values, 55.4 µm over `simulate`'s longer record),
    // every worn level period-2 (λ₁ ≈ −535 1/s, p-p 66.0–67.5 µm), the teeth apart in most
    // steps and the back flank never struck. Tolerances: the class exactly, p-p ±10 % (the
    // chaotic p-p moves by ±5 % with the record), λ₁'s sign with a margin of 100 1/s.
    let p = layers(true).validate().unwrap();
    let settings = CaseSettings::sweep(true);
    for (wear, motion, pp_um) in [
        (0.0, Motion::Chaotic, 54.5),
        (1e8, Motion::Periodic(2), 67.5),
        (3e8, Motion::Periodic(2), 66.0),
    ] {
        let tables = gearbox_sim::telemetry::mesh_tables(&p, wear).unwrap();
        let r = sweep_point(&p, &tables, 5818.0, &settings).unwrap();
        let lambda = r.lyapunov_exponent_per_s.unwrap();
        let pp = r.peak_to_peak_displacement_m * 1e6;
        eprintln!(
            "N_s = {wear:e}: {:?}, λ₁ = {lambda:.0} 1/s, x_n p-p {pp:.2} µm, contact {:?}",
            r.motion, r.contact
        );
        assert_eq!(r.motion, motion, "N_s = {wear:e}");
        assert!(
            (pp / pp_um - 1.0).abs() < 0.10,
            "N_s = {wear:e}: p-p {pp} µm vs {pp_um}"
        );
        if motion == Motion::Chaotic {
            assert!(lambda > 100.0, "λ₁ = {lambda}");
        } else {
            assert!(lambda < -100.0, "λ₁ = {lambda}");
        }
        assert!(
            r.contact.separated_share > 0.25,
            "N_s = {wear:e}: teeth apart in {} of the steps",
            r.contact.separated_share
        );
        assert_eq!(
            r.contact.back_share, 0.0,
            "N_s = {wear:e}: back flank struck"
        );
    }
}
