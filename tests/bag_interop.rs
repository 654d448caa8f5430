//! Interop: bags written by gearbox-sim are read by independent Python peers — `mcap` with
//! `mcap-ros2-support`, and `rosbags` (its rosbag2 directory reader and MCAP storage) — and
//! every message decodes to the values written (tests/interop/check_bag.py).
//!
//! The peers live in `.venv-interop/` (made by tests/run-all.sh, which exports
//! GEARBOX_SIM_PYTHON). Under CI (CI=true) a missing peer fails the test; elsewhere the test
//! skips with a loud message.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use gearbox_sim::bag::{BagOptions, BagWriter, Compression, QosProfile};
use gearbox_sim::msgs::{AccelerationBlock, GearboxState, Header, TachoPulses, Time};
use serde_json::{json, Value};

const LENGTHS: [usize; 5] = [0, 1, 3, 4, 5];
const SIZES: [usize; 3] = [0, 1, 3];

fn text(n: usize, seed: usize) -> String {
    "abcdefghijklmnopqrstuvwxyz"
        .chars()
        .cycle()
        .skip(seed % 26)
        .take(n)
        .collect()
}

fn header(i: usize) -> Header {
    Header {
        stamp: Time::from_nanos(1_700_000_000_000_000_000 + i as u64 * 1_000_003),
        frame_id: text(LENGTHS[i % 5], i),
    }
}

fn python() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("GEARBOX_SIM_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv-interop/bin/python");
    venv.is_file().then_some(venv)
}

fn peers_ok(py: &Path) -> bool {
    Command::new(py)
        .args(["-c", "import mcap, mcap_ros2, rosbags"])
        .status()
        .is_ok_and(|s| s.success())
}

/// The python with the peers, or None (skip) outside CI; panics under CI.
fn python_or_skip() -> Option<PathBuf> {
    let found = python().filter(|p| peers_ok(p));
    if found.is_none() {
        let msg = "python peers (mcap, mcap-ros2-support, rosbags) not found: set \
                   GEARBOX_SIM_PYTHON or run `python3 -m venv .venv-interop && \
                   .venv-interop/bin/pip install -r tests/interop/requirements.txt`";
        if std::env::var("CI").is_ok_and(|v| v == "true")
            || std::env::var_os("GEARBOX_SIM_REQUIRE_PEERS").is_some()
        {
            panic!("{msg}");
        }
        eprintln!("\n!!!!!!!! SKIPPING bag interop test: {msg} !!!!!!!!\n");
    }
    found
}

fn tmp(name: &str) -> PathBuf {
    let p = common::scratch_dir("gearbox-sim-interop").join(name);
    let _ = std::fs::remove_dir_all(&p);
    p
}

/// Writes a bag with all three message types over varied string lengths and array sizes, and
/// the expected-values JSON beside it. Returns (bag dir, json path, file count).
fn write_bag(name: &str, options: BagOptions) -> (PathBuf, PathBuf, usize) {
    let dir = tmp(name);
    let mut w = BagWriter::create(&dir, options).unwrap();
    let accel = w
        .add_topic::<AccelerationBlock>("/gearbox/accel", QosProfile::sensor_data())
        .unwrap();
    let tacho = w
        .add_topic::<TachoPulses>("/gearbox/tacho", QosProfile::reliable(10))
        .unwrap();
    let state = w
        .add_topic::<GearboxState>("/gearbox/state", QosProfile::reliable(1))
        .unwrap();
    let mut messages: Vec<Value> = Vec::new();
    let mut counts = [0u64; 3];
    let mut log = 1_700_000_000_000_000_000u64;
    let mut record = |topic: &str, log: u64, value: Value| {
        messages.push(
            json!({"topic": topic, "log_time": log, "publish_time": log - 1000, "value": value}),
        );
    };
    for i in 0..120usize {
        log += 7_000_001;
        let a = AccelerationBlock {
            header: header(i),
            sensor_id: text(LENGTHS[(i / 5) % 5], i + 1),
            sample_rate: 51_200.0 / (1 + i % 3) as f64,
            first_sample_index: (i as u64) << 33 | 5,
            unit: text(LENGTHS[(i / 25) % 5], 7),
            sensitivity: 0.010_197 * i as f64,
            samples: (0..[0, 1, 3, 512][i % 4])
                .map(|k| (k as f32 * 0.37 + i as f32).sin() * 9.81)
                .collect(),
        };
        w.write(accel, log, log - 1000, &a).unwrap();
        record("/gearbox/accel", log, serde_json::to_value(&a).unwrap());
        counts[0] += 1;
        if i % 2 == 0 {
            log += 1;
            let t = TachoPulses {
                header: header(i + 2),
                shaft: text(LENGTHS[(i / 2) % 5], 3),
                pulses_per_rev: 1 + i as u32 % 3,
                pulse_times: (0..SIZES[(i / 2) % 3])
                    .map(|k| Time::from_nanos(i as u64 * 1_000_000_007 + k as u64))
                    .collect(),
            };
            w.write(tacho, log, log - 1000, &t).unwrap();
            record("/gearbox/tacho", log, serde_json::to_value(&t).unwrap());
            counts[1] += 1;
        }
        if i % 3 == 0 {
            log += 1;
            let s = GearboxState {
                header: header(i + 4),
                pinion_speed_rpm: 1500.0 + i as f64,
                wheel_speed_rpm: 1000.25,
                wear_cycles: 1e8 * i as f64,
                mesh_frequency_hz: 450.5,
                mesh_stiffness_n_per_m: 3.1e8 - i as f64,
                dynamic_transmission_error_m: -1.25e-6 * i as f64,
                mesh_force_n: 2_500.0,
                friction_coefficient: 0.05,
                motion: ["period-1", "", "x", "abcd", "chaotic"][(i / 3) % 5].into(),
                period: (i % 4) as u32,
            };
            w.write(state, log, log - 1000, &s).unwrap();
            record("/gearbox/state", log, serde_json::to_value(&s).unwrap());
            counts[2] += 1;
        }
    }
    let summary = w.finish().unwrap();
    assert_eq!(summary.message_count, messages.len() as u64);
    let expected = json!({
        "topics": {
            "/gearbox/accel": {"type": "gearbox_msgs/msg/AccelerationBlock", "count": counts[0]},
            "/gearbox/tacho": {"type": "gearbox_msgs/msg/TachoPulses", "count": counts[1]},
            "/gearbox/state": {"type": "gearbox_msgs/msg/GearboxState", "count": counts[2]},
        },
        "messages": messages,
    });
    let json_path = dir.with_extension("expected.json");
    std::fs::write(&json_path, serde_json::to_vec(&expected).unwrap()).unwrap();
    (dir, json_path, summary.files.len())
}

fn check(py: &Path, dir: &Path, json_path: &Path) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/interop/check_bag.py");
    let out = Command::new(py)
        .arg(script)
        .arg(dir)
        .arg(json_path)
        .output()
        .expect("python runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "{}:\n{stdout}\n{stderr}",
        dir.display()
    );
    assert_eq!(stdout.matches("ok ").count(), 3, "{stdout}");
}

#[test]
fn python_peers_read_every_message() {
    let Some(py) = python_or_skip() else {
        return;
    };
    for (name, compression) in [
        ("zstd", Compression::Zstd),
        ("lz4", Compression::Lz4),
        ("none", Compression::None),
    ] {
        let options = BagOptions {
            compression,
            chunk_size: 16 * 1024,
            ..BagOptions::default()
        };
        let (dir, json_path, files) = write_bag(name, options);
        assert_eq!(files, 1);
        check(&py, &dir, &json_path);
    }
    let options = BagOptions {
        chunk_size: 4 * 1024,
        max_file_size: Some(12_000),
        ..BagOptions::default()
    };
    let (dir, json_path, files) = write_bag("split", options);
    assert!(files >= 3, "{files} files");
    check(&py, &dir, &json_path);
}
