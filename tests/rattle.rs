//! The backlash nonlinearity of the full 24-DOF model. Reference: Kahraman & Singh (1990,
//! J. Sound Vib. 142(1)) — a gear pair whose alternating mesh force exceeds its mean load
//! separates its teeth and shows subharmonic and chaotic motion (gear rattle, the light-load
//! case); one whose mean load dominates stays in contact and responds periodically. The
//! 24-DOF model must show both, from the same parameters but the torque.

mod common;

use gearbox_sim::analysis::classify::Motion;
use gearbox_sim::config::load;
use gearbox_sim::gear::mesh::MeshModel;
use gearbox_sim::study::{sweep_point, CaseSettings};

fn point(torque: &str, speed_rpm: f64) -> gearbox_sim::study::SweepPointResult {
    let p = load(None, &[format!("load_torque_nm={torque}")]).unwrap();
    let tables = MeshModel::new(&p.mesh_params()).tables_for_wear(0.0);
    sweep_point(&p, &tables, speed_rpm, &CaseSettings::sweep(true)).unwrap()
}

#[test]
fn light_load_rattles_chaotically_rated_load_stays_in_contact() {
    // At 0.5 N·m the mean mesh force (22 N) is below the inertial force of the 2 µm static TE
    // at f_m (m_e ω_m² e_a ≈ 87 N at 6220 r/min): the teeth separate most of the time and the
    // motion is chaotic (measured: contact lost in 88 % of the steps, λ₁ = 508 1/s). At the
    // default 198 N·m the same pair never separates and is period-1 with λ₁ < 0.
    let rattle = point("0.5", 6220.0);
    eprintln!(
        "0.5 N·m, 6220 r/min: {:?}, λ₁ = {:?}, contact {:?}",
        rattle.motion, rattle.lyapunov_exponent_per_s, rattle.contact
    );
    assert_eq!(rattle.motion, Motion::Chaotic);
    assert!(rattle.lyapunov_exponent_per_s.unwrap() > 50.0);
    let lost = rattle.contact.separated_share + rattle.contact.back_share;
    assert!(lost > 0.5, "contact lost in {lost} of the steps");

    let rated = point("198", 6220.0);
    eprintln!(
        "198 N·m, 6220 r/min: {:?}, λ₁ = {:?}, contact {:?}",
        rated.motion, rated.lyapunov_exponent_per_s, rated.contact
    );
    assert_eq!(rated.motion, Motion::Periodic(1));
    assert!(rated.lyapunov_exponent_per_s.unwrap() < -100.0);
    assert_eq!(rated.contact.drive_share, 1.0);
    // The force never falls below half the static 8779 N (measured 8489 N).
    assert!(rated.contact.min_force_n > 0.5 * 8779.0);
}

/// Issue 14: where the mesh damper acts (`mesh_damping_model`). By definition the damper gated
/// on contact differs from SPEC §5's ungated one only while no flank is engaged. At the rated
/// load the teeth never separate, so both give the same trajectory, bit for bit; at 0.5 N·m
/// (rattle: contact lost in most steps) the gated mesh force is exactly zero at every step with
/// no flank engaged, the ungated one is c_m v_n there, and the trajectories part.
#[test]
fn the_contact_gated_mesh_damper_differs_only_inside_the_backlash() {
    use gearbox_sim::dynamics::Simulation;
    let run = |torque: &str, model: &str, steps: usize| {
        let p = load(
            None,
            &[
                format!("load_torque_nm={torque}"),
                format!("mesh_damping_model={model}"),
                "gear_accuracy_grade=0".into(),
            ],
        )
        .unwrap();
        let tables = MeshModel::new(&p.mesh_params()).tables_for_wear(0.0);
        let mut sim = Simulation::new(&p.gearbox_params(), tables);
        let c = sim.model().mesh_damping(sim.mean_mesh_stiffness());
        let (mut apart, mut checked) = (0usize, 0usize);
        for _ in 0..steps {
            sim.step().unwrap();
            let m = sim.mesh_state();
            if m.k_engaged == 0.0 {
                apart += 1;
                let want = if model == "contact" { 0.0 } else { c * m.v_n };
                assert_eq!(m.force.to_bits(), want.to_bits(), "{model}: F_m apart");
                checked += usize::from(want != 0.0 || model == "contact");
            }
        }
        (sim.state().to_vec(), apart, checked)
    };
    // 0.05 s at the default step (T_m/64 at 5818 r/min).
    let n = 7500;
    let (a, apart_a, _) = run("198", "contact", n);
    let (b, apart_b, _) = run("198", "ungated", n);
    assert_eq!((apart_a, apart_b), (0, 0), "the rated load never separates");
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(x.to_bits(), y.to_bits(), "state {i} at 198 N·m");
    }
    let (a, apart_a, checked_a) = run("0.5", "contact", n);
    let (b, apart_b, checked_b) = run("0.5", "ungated", n);
    eprintln!("0.5 N·m: apart in {apart_a} (gated) / {apart_b} (ungated) of {n} steps");
    assert!(apart_a > n / 4 && apart_b > n / 4, "{apart_a}, {apart_b}");
    assert_eq!(checked_a, apart_a);
    assert!(
        checked_b > apart_b / 2,
        "the ungated damper acts apart: {checked_b}"
    );
    assert_ne!(a, b, "the trajectories part where the teeth separate");
}

/// The ungated setting is the model as it was before the switch existed, exactly: the study
/// preset (which sets `mesh_damping_model: ungated`) at 0.5 N·m and 6220 r/min gives the
/// summary the binary of commit efb039b gave with the same parameters (recorded 2026-12-16:
/// `simulate --params-file params/study.yaml --set load_torque_nm=0.5 --set speed_rpm=6220
/// --duration 0.1 --no-bag --no-lyapunov`: peak to peak 7.239529355352825e-6 m, mean force
/// 21.8688088643518 N, least force −78.14728306872661 N, separated 0.8802083333333334), and
/// so did every binary up to 867b884. The values below were re-recorded 2026-12-17 at 76a6dda,
/// when the bearing kernel began to sum each bearing's last chunk of rollers in its own
/// accumulators (issue 12): a rounding-level change of the roller forces, which this chaotic
/// rattle amplifies over 0.1 s into a 2 % different peak to peak (the binary of 867b884 still
/// gives the values above). The test holds the trajectory exactly from that commit on. With the damper gated on contact the mesh force of
/// a separation is zero instead of the ungated damper's pull (−77 N there), so with no back
/// flank contact it never goes below zero (an engaged flank pushes, never pulls).
#[test]
fn the_ungated_damper_reproduces_the_earlier_trajectories_exactly() {
    let summary = |extra: &[&str]| -> serde_json::Value {
        let out = common::tmp(&format!("damper-{}", extra.len()));
        let study = concat!(env!("CARGO_MANIFEST_DIR"), "/params/study.yaml");
        let mut args = vec![
            "simulate",
            "--params-file",
            study,
            "--set",
            "load_torque_nm=0.5",
            "--set",
            "speed_rpm=6220",
            "--duration",
            "0.1",
            "--no-bag",
            "--no-lyapunov",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let (code, _, err) = common::run(&args);
        assert_eq!(code, 0, "{err}");
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
    };
    let s = summary(&[]);
    assert_eq!(
        s["peak_to_peak_displacement_m"].as_f64(),
        Some(7.385995144150164e-06)
    );
    assert_eq!(s["mean_mesh_force_n"].as_f64(), Some(21.793487602490845));
    assert_eq!(
        s["contact"]["min_force_n"].as_f64(),
        Some(-77.20979072693356)
    );
    assert_eq!(
        s["contact"]["separated_share"].as_f64(),
        Some(0.8833333333333333)
    );
    let g = summary(&["--set", "mesh_damping_model=contact"]);
    eprintln!("gated: {}", g["contact"]);
    assert_eq!(g["contact"]["back_share"].as_f64(), Some(0.0), "{g}");
    assert!(g["contact"]["min_force_n"].as_f64().unwrap() >= 0.0, "{g}");
}
