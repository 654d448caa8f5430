//! Other gear pairs than the study's: spur (β = 0), profile-shifted, and the rig presets of
//! params/. Each test names its reference.

mod common;
use common::{run, tmp};

use gearbox_sim::config::{load, Params};
use gearbox_sim::dynamics::model::{GearboxModel, Switches};
use gearbox_sim::gear::mesh::MeshModel;

fn params(sets: &[&str]) -> Params {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    load(None, &sets).expect("parameters validate")
}

/// (mean, min, max) of the healthy TVMS, N/m.
fn tvms_stats(sets: &[&str]) -> (f64, f64, f64) {
    MeshModel::new(&params(sets).mesh_params())
        .tables_for_wear(0.0)
        .k_m_stats()
}

#[test]
fn spur_pair_geometry_is_the_textbook_spur_pair() {
    // Reference: hand calculation of the standard spur pair z = 24/48, m = 2 mm, α = 20°,
    // h_a* = 1 (ISO 21771 relations): r_a = 26 / 50 mm, r_b = r cos 20° = 22.5526 / 45.1052 mm,
    // a = 72 mm, ε_α = (√(26² − 22.5526²) + √(50² − 45.1052²) − 72 sin 20°) / (π 2 cos 20°)
    // = (12.9368 + 21.5747 − 24.6255) / 5.9043 = 1.6744.
    let p = params(&["helix_angle_deg=0"]);
    let g = p.geometry();
    assert_eq!(g.eps_beta, 0.0);
    assert_eq!(g.base_helix_angle, 0.0);
    assert!((g.centre_distance - 0.072).abs() < 1e-15);
    assert!(
        (g.eps_alpha - 1.6744).abs() < 5e-4,
        "eps_alpha {}",
        g.eps_alpha
    );
    // The whole face is in contact along the path of contact, nothing outside it.
    let l = g.eps_alpha * g.base_pitch;
    assert_eq!(g.contact_line_length(0.5 * l), g.face_width);
    assert_eq!(g.contact_line_length(1.01 * l), 0.0);
}

#[test]
fn helical_formulas_converge_to_the_spur_pair() {
    // Reference: the β = 0 results themselves; the helical pair with β → 0 must approach them
    // (continuity of the slice method at β = 0). Contact ratios: ε_α(β) − ε_α(0) = O(β²),
    // ε_β = b sin β / (π m_n) → 0. TVMS: the slices' contact lines shift by b tan β_b over the
    // face, which at 0.001° is 4e-7 m of a 5.9 mm base pitch: mean, min and max of k_m within
    // 2e-5, and the error falls tenfold per decade of β.
    let spur = params(&["helix_angle_deg=0"]);
    let (m0, lo0, hi0) = tvms_stats(&["helix_angle_deg=0"]);
    let mut prev_err = f64::INFINITY;
    for beta in [0.1f64, 0.01, 0.001] {
        let set = format!("helix_angle_deg={beta}");
        let p = params(&[&set]);
        let d_eps = (p.geometry().eps_alpha - spur.geometry().eps_alpha).abs();
        assert!(
            d_eps < 2.0 * beta.to_radians().powi(2),
            "β = {beta}°: Δε_α {d_eps}"
        );
        let eps_beta = 25.0 * beta.to_radians().sin() / (std::f64::consts::PI * 2.0);
        assert!((p.geometry().eps_beta - eps_beta).abs() < 1e-12);
        let (m, lo, hi) = tvms_stats(&[&set]);
        let err = [(m, m0), (lo, lo0), (hi, hi0)]
            .iter()
            .map(|(a, b)| (a / b - 1.0).abs())
            .fold(0.0, f64::max);
        // Measured: 7.4e-4, 7.4e-5, 7.3e-6 (first order in β: the contact lines' stagger).
        assert!(
            err < prev_err / 5.0,
            "β = {beta}°: error {err} after {prev_err}"
        );
        prev_err = err;
    }
    assert!(
        prev_err < 2e-5,
        "β = 0.001°: TVMS stats differ by {prev_err}"
    );
    // The spur TVMS alternates between one and two pairs in contact: max/min well above 1.
    assert!(hi0 / lo0 > 1.5 && hi0 / lo0 < 2.2, "max/min {}", hi0 / lo0);
}

#[test]
fn spur_mesh_has_no_axial_force() {
    // Reference: SPEC §5's line-of-action displacement x_n: its axial (z) and tilting (θy)
    // terms carry sin β_b and vanish for a spur pair; a helical pair's axial to tangential
    // ratio is tan β_b (F_a = F_t tan β).
    let axial = |sets: &[&str]| {
        let p = params(sets);
        let m = GearboxModel::new(&p.gearbox_params(), Switches::default());
        let g = m.mesh_gradient();
        (g[0][2], g[0][4], g[0][5] / p.geometry().pinion.r_base, p)
    };
    let (z, tilt, _, _) = axial(&["helix_angle_deg=0"]);
    assert_eq!((z, tilt), (0.0, 0.0));
    let (z, _, tangential, p) = axial(&[]);
    let tb = p.geometry().base_helix_angle.tan();
    assert!((z / tangential / tb - 1.0).abs() < 1e-12);
}

#[test]
fn tvms_simulate_and_modes_run_on_a_spur_pair() {
    let (code, out, err) = run(&["tvms", "--set", "helix_angle_deg=0", "--wear-cycles", "1e8"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("spur pair: eps_alpha = 1.674"), "{out}");
    let (code, out, err) = run(&["modes", "--set", "helix_angle_deg=0"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("Hz"), "{out}");
    let dir = tmp("spur_simulate");
    let (code, _, err) = run(&[
        "simulate",
        "--set",
        "helix_angle_deg=0",
        "--duration",
        "0.02",
        "--no-lyapunov",
        "--no-bag",
        "--out",
        dir.to_str().unwrap_or_default(),
    ]);
    assert_eq!(code, 0, "{err}");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join("summary.json")).expect("summary.json written"),
    )
    .expect("summary is JSON");
    // f_m = z₁ n / 60 = 24 × 5818 / 60 = 2327.2 Hz.
    let fm = summary["mesh_frequency_hz"].as_f64().unwrap_or(0.0);
    assert!((fm - 2327.2).abs() < 0.1, "{fm}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Loads a preset of params/ (layered over the defaults).
fn preset(name: &str) -> Params {
    let path = format!("{}/params/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("preset readable");
    load(Some((name, &text)), &[]).expect("preset validates")
}

#[test]
fn nasa_spur_preset_is_the_nasa_test_gear_pair() {
    // Reference: the NASA Glenn test gears (sources in the preset): 28 / 28 teeth, m = 3.175 mm,
    // 20°, 6.35 mm face, a = 88.9 mm. Hand calculation: r_a = 47.625 mm, r_b = 41.769 mm,
    // ε_α = (2 √(47.625² − 41.769²) − 88.9 sin 20°) / (π 3.175 cos 20°) = 1.638;
    // f_m = 28 × 10 000 / 60 = 4666.7 Hz.
    let p = preset("nasa_spur.yaml");
    let g = p.geometry();
    assert!((g.centre_distance - 0.0889).abs() < 1e-12);
    assert!((g.eps_alpha - 1.638).abs() < 1e-3, "{}", g.eps_alpha);
    assert_eq!(g.eps_beta, 0.0);
    let fm = 28.0 * p.operating.pinion_speed / (2.0 * std::f64::consts::PI);
    assert!((fm - 4666.67).abs() < 0.01);
    let (mean, lo, hi) = MeshModel::new(&p.mesh_params())
        .tables_for_wear(0.0)
        .k_m_stats();
    // A spur mesh of 6.35 mm face: ISO 6336-1's c_γ ≈ 20 N/(mm µm) gives 1.3e8 N/m
    // (loosely, ±50 %: the PE method is known to sit below it for narrow faces).
    assert!(mean > 0.6e8 && mean < 2.0e8, "mean TVMS {mean:.3e}");
    assert!(hi / lo > 1.4, "max/min {}", hi / lo);
}

#[test]
fn shifted_helical_preset_reproduces_its_worked_example() {
    // Reference: KHK's worked example (in the preset): a = 125.000 mm, ε_α = 1.294,
    // ε_β = 1.061.
    let g = preset("khk_shifted_helical.yaml").geometry().clone();
    assert!((g.centre_distance * 1e3 - 125.0).abs() < 1e-3);
    assert!((g.eps_alpha - 1.294).abs() < 1e-3);
    assert!((g.eps_beta - 1.061).abs() < 1e-3);
}

#[test]
fn tvms_and_modes_run_on_the_spur_preset() {
    let file = format!("{}/params/nasa_spur.yaml", env!("CARGO_MANIFEST_DIR"));
    let (code, out, err) = run(&["tvms", "--params-file", &file, "--wear-cycles", "0"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("spur pair: eps_alpha = 1.63"), "{out}");
    let (code, out, err) = run(&["modes", "--params-file", &file]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("Hz"), "{out}");
}

/// Reference: the NASA spur pair's closed forms (params/nasa_spur.yaml: z 28/28 at
/// 10 000 r/min): f_m = 28 × 10 000 / 60 = 4666.67 Hz, both shafts at 166.67 Hz. `simulate`
/// records a bag of the spur pair and `analyze` finds f_m from its own record; the node runs it
/// at real time (0.5 s, paced as fast as it goes, loopback) with every block published.
#[test]
fn simulate_analyze_and_the_node_run_on_the_spur_preset() {
    let file = format!("{}/params/nasa_spur.yaml", env!("CARGO_MANIFEST_DIR"));
    let dir = tmp("spur_preset");
    let bag = dir.join("bag");
    let (code, _, err) = run(&[
        "simulate",
        "--params-file",
        &file,
        "--duration",
        "0.1",
        "--no-lyapunov",
        "--out",
        dir.to_str().unwrap_or_default(),
        "--bag",
        bag.to_str().unwrap_or_default(),
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = run(&["analyze", bag.to_str().unwrap_or_default(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(v["pinion_teeth"].as_u64(), Some(28), "{out}");
    let fm = v["mesh_frequency_hz"].as_f64().unwrap_or(0.0);
    assert!((fm - 28.0 * 10_000.0 / 60.0).abs() < 0.01 * fm, "f_m {fm}");
    let report = dir.join("node.json");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_gearbox-sim"))
        .args(["run", "--params-file", &file, "--duration", "0.5"])
        .args(["--set", "realtime_factor=0", "--report-json"])
        .arg(&report)
        .env("ROS_DOMAIN_ID", "151")
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .output()
        .expect("the node runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).expect("report")).expect("JSON");
    assert_eq!(r["blocks_published"], 50, "{r}");
    assert_eq!(r["dropped_blocks"], 0, "{r}");
    assert_eq!(r["model_error"], serde_json::Value::Null, "{r}");
    // The simulation thread's computing time: inside the run's wall time, and the compute
    // factor is the 50 blocks' 0.5 s of simulated time per second of it.
    let compute = r["compute_s"].as_f64().unwrap_or(-1.0);
    let wall = r["wall_s"].as_f64().unwrap_or(0.0);
    assert!(compute > 0.0 && compute < wall, "{r}");
    let factor = r["compute_realtime_factor"].as_f64().unwrap_or(0.0);
    assert!((factor * compute - 0.5).abs() < 1e-6, "{r}");
}

#[test]
fn analyze_reads_the_tooth_counts_from_the_bags_record() {
    // A bag simulated with 30 pinion teeth at 3000 r/min: its gearbox_sim record carries the
    // parameters, so `analyze` without --set finds f_m = 30 × 3000 / 60 = 1500 Hz (the
    // defaults' 24 teeth would give 1200 Hz) and says where the tooth counts came from.
    let dir = tmp("record_bag");
    let bag = dir.join("bag");
    let (code, _, err) = run(&[
        "simulate",
        "--set",
        "pinion_teeth=30",
        "--speed-rpm",
        "3000",
        "--duration",
        "0.05",
        "--no-lyapunov",
        "--out",
        dir.to_str().unwrap_or_default(),
        "--bag",
        bag.to_str().unwrap_or_default(),
    ]);
    assert_eq!(code, 0, "{err}");
    let record = gearbox_sim::bag::gearbox_description(&bag)
        .expect("bag readable")
        .expect("a gearbox_sim record");
    let d = &record[gearbox_sim::description::KEY_DESCRIPTION];
    assert!(
        d.contains("pinion_teeth: 30\n") && d.contains("mesh_frequency_hz: 1500\n"),
        "{d}"
    );
    let (code, out, err) = run(&["analyze", bag.to_str().unwrap_or_default(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("JSON");
    assert_eq!(v["pinion_teeth"].as_u64(), Some(30), "{out}");
    let notes = v["notes"].to_string();
    assert!(
        notes.contains("from the bag's gearbox_sim record"),
        "{notes}"
    );
    let fm = v["mesh_frequency_hz"].as_f64().unwrap_or(0.0);
    assert!((fm - 1500.0).abs() < 1.0, "f_m {fm}: {out}");
    let _ = std::fs::remove_dir_all(&dir);
}
