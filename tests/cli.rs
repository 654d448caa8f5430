//! The command line as a user meets it: outputs, files, and bad input ending with status 2
//! and one message naming the file, the key, the value and why (never a panic).

mod common;
use common::{run, tmp};

#[test]
fn tvms_json_has_the_documented_fields() {
    let (code, out, err) = run(&[
        "tvms",
        "--json",
        "--wear-cycles",
        "0",
        "--wear-cycles",
        "2e8",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("stdout is JSON");
    let levels = v.as_array().expect("an array");
    assert_eq!(levels.len(), 2);
    for key in [
        "wear_cycles",
        "mean_tvms_n_per_m",
        "min_tvms_n_per_m",
        "max_tvms_n_per_m",
        "eps_alpha",
        "eps_beta",
        "max_wear_depth_pinion_m",
        "max_wear_depth_wheel_m",
        "wear_te_peak_to_peak_m",
    ] {
        assert!(levels[1][key].as_f64().is_some_and(f64::is_finite), "{key}");
    }
    assert_eq!(levels[0]["max_wear_depth_pinion_m"].as_f64(), Some(0.0));
    let (healthy, worn) = (
        levels[0]["mean_tvms_n_per_m"].as_f64().unwrap_or(0.0),
        levels[1]["mean_tvms_n_per_m"].as_f64().unwrap_or(0.0),
    );
    assert!(
        worn < healthy && healthy > 5e8 && healthy < 5.7e8,
        "{healthy} {worn}"
    );
}

#[test]
fn tvms_writes_plot_and_csv() {
    let png = tmp("tvms.png");
    let csv = tmp("curves.csv");
    let (code, out, err) = run(&[
        "tvms",
        "--wear-cycles",
        "1e8",
        "--plot",
        png.to_str().unwrap_or_default(),
        "--csv",
        csv.to_str().unwrap_or_default(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("mean TVMS"), "{out}");
    let bytes = std::fs::read(&png).expect("png written");
    assert_eq!(&bytes[1..4], b"PNG");
    assert!(bytes.len() > 20_000, "a real figure, not an empty canvas");
    let text = std::fs::read_to_string(&csv).expect("csv written");
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines[0].starts_with("wear_cycles,mesh_phase,tvms_n_per_m"));
    assert_eq!(lines.len(), 1 + 512, "one row per table point");
    let profile = std::fs::read_to_string(csv.with_file_name("curves_wear_profile.csv"))
        .expect("wear profile csv");
    assert!(profile.lines().count() > 100);
}

#[test]
fn bad_input_exits_2_with_one_clear_message() {
    let bad_yaml = tmp("bad.yaml");
    std::fs::write(
        &bad_yaml,
        "gearbox_sim:\n  ros__parameters:\n    face_width_mm: [25\n",
    )
    .expect("write");
    let unknown = tmp("unknown.yaml");
    std::fs::write(
        &unknown,
        "gearbox_sim:\n  ros__parameters:\n    face_width: 25\n",
    )
    .expect("write");
    let wrong_type = tmp("type.yaml");
    std::fs::write(
        &wrong_type,
        "gearbox_sim:\n  ros__parameters:\n    pinion_teeth: many\n",
    )
    .expect("write");
    let cases: Vec<(Vec<String>, Vec<&str>)> = vec![
        (
            vec!["--params-file".into(), "/nonexistent/p.yaml".into()],
            vec!["/nonexistent/p.yaml", "cannot read"],
        ),
        (
            vec!["--params-file".into(), bad_yaml.display().to_string()],
            vec!["bad.yaml", "YAML syntax error"],
        ),
        (
            vec!["--params-file".into(), unknown.display().to_string()],
            vec![
                "unknown.yaml",
                "unknown parameter `face_width`",
                "face_width_mm",
            ],
        ),
        (
            vec!["--params-file".into(), wrong_type.display().to_string()],
            vec!["type.yaml", "pinion_teeth", "many", "wrong type"],
        ),
        (
            vec!["--set".into(), "helix_angle_deg=.nan".into()],
            vec!["helix_angle_deg", "non-finite"],
        ),
        (
            vec!["--set".into(), "face_width_mm=-1".into()],
            vec!["face_width_mm", "-1", "must be in"],
        ),
        (
            vec!["--set".into(), "pinion_teeth=12".into()],
            vec!["impossible geometry", "undercut"],
        ),
        (
            vec![
                "--set".into(),
                "addendum_coefficient=0.5".into(),
                "--set".into(),
                "normal_pressure_angle_deg=35".into(),
            ],
            vec!["impossible geometry"],
        ),
        (
            vec!["--wear-cycles".into(), "-5".into()],
            vec!["--wear-cycles", "-5"],
        ),
    ];
    for (extra, needles) in cases {
        let mut args = vec!["tvms".to_string()];
        args.extend(extra.iter().cloned());
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, out, err) = run(&argv);
        assert_eq!(code, 2, "{args:?}: stdout {out} stderr {err}");
        assert!(
            !err.contains("panicked") && !err.contains("backtrace"),
            "{err}"
        );
        assert_eq!(err.trim().lines().count(), 1, "one message: {err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
        }
    }
}

#[test]
fn params_command_prints_a_loadable_file() {
    let (code, out, err) = run(&["params", "--set", "speed_rpm=3000"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("speed_rpm: 3000"), "{out}");
    let file = tmp("echo.yaml");
    std::fs::write(&file, &out).expect("write");
    let (code, _, err) = run(&[
        "tvms",
        "--json",
        "--wear-cycles",
        "0",
        "--params-file",
        file.to_str().unwrap_or_default(),
    ]);
    assert_eq!(code, 0, "{err}");
}

/// `--params-file` is repeatable, later files over earlier ones (as `ros2 run --params-file`),
/// and `--set` goes over both: the study's model with the study-dynamics profile.
#[test]
fn params_files_layer_in_order() {
    let root = env!("CARGO_MANIFEST_DIR");
    let (study, profile) = (
        format!("{root}/params/study.yaml"),
        format!("{root}/params/study-dynamics.yaml"),
    );
    let (code, out, err) = run(&["params", "--params-file", &study, "--params-file", &profile]);
    assert_eq!(code, 0, "{err}");
    let has = |out: &str, line: &str| out.lines().any(|l| l.trim() == line);
    for line in [
        "mesh_damping_model: \"ungated\"",
        "load_torque_nm: 4.41",
        "wear_load_torque_nm: 198.0",
    ] {
        assert!(has(&out, line), "`{line}` not in:\n{out}");
    }
    // The other order: study.yaml's load (198 N·m) over the profile's.
    let (code, out, err) = run(&[
        "params",
        "--params-file",
        &profile,
        "--params-file",
        &study,
        "--set",
        "backlash_half_width_um=20",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(has(&out, "load_torque_nm: 198.0"), "{out}");
    assert!(has(&out, "backlash_half_width_um: 20"), "{out}");
}

/// `run --fleet` with a bad entry stops before any node exists: status 2 and the entry's
/// index and key; a missing fleet file and `-r __ns:=` beside `--fleet` likewise.
#[test]
fn a_bad_fleet_entry_is_refused_with_its_index_and_key() {
    let fleet = tmp("bad-fleet.yaml");
    std::fs::write(
        &fleet,
        "instances:\n  - namespace: /gb1\n  - namespace: /gb2\n    set: {sped_rpm: 3000}\n",
    )
    .unwrap();
    let f = fleet.to_str().unwrap();
    let (code, _, err) = run(&["run", "--fleet", f, "--duration", "1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("instances[1].set.sped_rpm"), "{err}");
    assert!(!err.contains("on ROS domain"), "no node started: {err}");
    let (code, _, err) = run(&["run", "--fleet", "/nonexistent/fleet.yaml"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("/nonexistent/fleet.yaml"), "{err}");
    let (code, _, err) = run(&["run", "--fleet", f, "--ros-args", "-r", "__ns:=/x"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("__ns"), "{err}");
}
