//! `simulate` and `sweep` end to end, as a user runs them: the files they write, the fields
//! they promise, and the study's fixed-speed healthy case.

use std::path::Path;

mod common;
use common::{run, study_params, tmp};

fn is_png(p: &Path) -> bool {
    std::fs::read(p)
        .map(|b| b.len() > 10_000 && &b[1..4] == b"PNG")
        .unwrap_or(false)
}

#[test]
fn simulate_healthy_at_the_study_speed() {
    // Study Table 3: healthy gear at 5818 r/min is period-1 with only f_m in the spectrum
    // (the study's perfect gears: params/study.yaml).
    let out = tmp("sim");
    let study = study_params();
    let (code, stdout, err) = run(&[
        "simulate",
        "--params-file",
        &study,
        "--duration",
        "0.4",
        "--out",
        out.to_str().unwrap_or_default(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("motion period-1"), "{stdout}");
    let s: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("summary.json")).expect("summary.json"),
    )
    .expect("JSON");
    assert_eq!(s["speed_rpm"].as_f64(), Some(5818.0));
    assert_eq!(s["wear_cycles"].as_f64(), Some(0.0));
    // f_m = z₁ n / 60 = 24 · 5818 / 60.
    assert!((s["mesh_frequency_hz"].as_f64().unwrap_or(0.0) - 2327.2).abs() < 1e-6);
    assert_eq!(s["motion"].as_str(), Some("period-1"));
    assert_eq!(s["period"].as_u64(), Some(1));
    assert!(s["lyapunov_exponent_per_s"]
        .as_f64()
        .is_some_and(f64::is_finite));
    let ptp = s["peak_to_peak_displacement_m"].as_f64().unwrap_or(-1.0);
    assert!(ptp > 0.0 && ptp < 1e-4, "{ptp}");
    assert!(
        s["sideband_interval_hz"].is_null(),
        "healthy: no sidebands, {}",
        s["sideband_interval"]
    );
    assert!(s["realtime_factor"].as_f64().is_some_and(|r| r > 0.0));
    // The bag of every sensor, tachometer and state topic, with continuous sample indices.
    let mut next_index = std::collections::BTreeMap::new();
    let mut topics = std::collections::BTreeSet::new();
    for m in gearbox_sim::bag::reader::BagReader::open(&out.join("bag")).expect("bag opens") {
        let m = m.expect("message reads");
        topics.insert(m.topic.name.clone());
        if m.topic.type_name == "gearbox_msgs/msg/AccelerationBlock" {
            let b: gearbox_sim::msgs::AccelerationBlock = m.decode().expect("decodes");
            let expect = next_index.entry(b.sensor_id.clone()).or_insert(0u64);
            assert_eq!(b.first_sample_index, *expect, "{}", b.sensor_id);
            *expect += b.samples.len() as u64;
            assert!(b.samples.iter().all(|v| v.is_finite()));
            assert_eq!(b.sample_rate, 51_200.0);
        }
    }
    // 5 sensors and their indicators, 2 tachometers, the state, the faults' ground truth and
    // the description.
    assert_eq!(topics.len(), 15, "{topics:?}");
    assert!(topics.contains("/accel/bearing1_radial/indicators"));
    assert!(topics.contains("/state") && topics.contains("/tacho/pinion"));
    assert!(topics.contains("/faults") && topics.contains("/gearbox_description"));
    // 0.4 s at 51.2 kHz in blocks of 512: 40 blocks per sensor.
    assert!(
        next_index.values().all(|&n| n == 40 * 512),
        "{next_index:?}"
    );
    for f in [
        "time_series.png",
        "phase_portrait.png",
        "poincare.png",
        "spectrum.png",
        "time_frequency.png",
    ] {
        assert!(is_png(&out.join(f)), "{f}");
    }
}

#[test]
fn sweep_writes_regimes_covering_the_sweep() {
    let out = tmp("sweep");
    let study = study_params();
    let (code, stdout, err) = run(&[
        "sweep",
        "--params-file",
        &study,
        "--speed-rpm",
        "5200:5500:150",
        "--wear-cycles",
        "0,1e8",
        "--lyapunov",
        "--out",
        out.to_str().unwrap_or_default(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("points in"), "{stdout}");
    let v: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("regimes.json")).expect("regimes.json"),
    )
    .expect("JSON");
    let levels = v.as_array().expect("array");
    assert_eq!(levels.len(), 2);
    for l in levels {
        let pts = l["points"].as_array().expect("points");
        assert_eq!(pts.len(), 3);
        for p in pts {
            let m = p["motion"].as_str().unwrap_or("");
            assert!(
                [
                    "period-1",
                    "period-doubling",
                    "quasi-periodic",
                    "chaotic",
                    "unresolved"
                ]
                .contains(&m),
                "{m}"
            );
            assert!(p["lyapunov_exponent_per_s"]
                .as_f64()
                .is_some_and(f64::is_finite));
        }
        let ranges = l["ranges"].as_array().expect("ranges");
        assert_eq!(
            ranges.first().and_then(|r| r["from_rpm"].as_f64()),
            Some(5200.0)
        );
        assert_eq!(
            ranges.last().and_then(|r| r["to_rpm"].as_f64()),
            Some(5500.0)
        );
        for w in ranges.windows(2) {
            assert_eq!(w[0]["to_rpm"], w[1]["from_rpm"], "contiguous ranges");
        }
    }
    let csv = std::fs::read_to_string(out.join("bifurcation.csv")).expect("csv");
    assert!(csv.lines().count() > 2 * 3 * 100);
    for f in [
        "bifurcation_healthy.png",
        "bifurcation_1e8.png",
        "lyapunov.png",
    ] {
        assert!(is_png(&out.join(f)), "{f}");
    }
}

#[test]
fn simulate_and_sweep_refuse_bad_input_with_status_2() {
    for args in [
        vec!["simulate", "--duration", "-1"],
        vec!["simulate", "--speed-rpm", "0"],
        vec!["simulate", "--wear-cycles", "nan"],
        vec!["sweep", "--speed-rpm", "6000:5000:10"],
        vec!["sweep", "--speed-rpm", "a:b"],
        vec!["sweep", "--wear-cycles", "-1"],
    ] {
        let (code, _, err) = run(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn modes_prints_every_mode_with_its_energy_shares() {
    // The command's promises (docs/cli.md); the values themselves are held against
    // the model's free vibration in tests/modes.rs.
    let (code, out, err) = run(&["modes", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let modes = v["modes"].as_array().unwrap();
    assert_eq!(modes.len(), 24);
    let f: Vec<f64> = modes
        .iter()
        .map(|m| m["frequency_hz"].as_f64().unwrap())
        .collect();
    assert!(f.windows(2).all(|w| w[0] <= w[1]), "ascending: {f:?}");
    assert!((v["mesh_frequency_hz"].as_f64().unwrap() - 2327.2).abs() < 0.01);
    // ω_max h of the default step is inside RK4's stability region.
    let wh = v["highest_omega_h"].as_f64().unwrap();
    assert!(wh > 0.0 && wh < 2.0 * 2f64.sqrt(), "{wh}");
    let mesh = modes
        .iter()
        .max_by(|a, b| {
            a["mesh_energy_share"]
                .as_f64()
                .unwrap()
                .total_cmp(&b["mesh_energy_share"].as_f64().unwrap())
        })
        .unwrap();
    // Its resonance speeds are f_n · 60 / (k z₁).
    let fm = mesh["frequency_hz"].as_f64().unwrap();
    let r4 = mesh["resonance_rpm"]["harmonic_4"].as_f64().unwrap();
    assert!((r4 - fm * 60.0 / 96.0).abs() < 1e-6 * r4, "{r4} vs {fm}");
    let png = tmp("modes").join("campbell.png");
    let (code, table, err) = run(&[
        "modes",
        "--wear-cycles",
        "1e8",
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(table.lines().count(), 2 + 24, "{table}");
    assert!(is_png(&png), "{}", png.display());
    for args in [
        vec!["modes", "--mesh-share", "2"],
        vec!["modes", "--wear-cycles", "-5"],
    ] {
        let (code, _, err) = run(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
}
