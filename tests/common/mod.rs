//! Shared helpers of the command-line tests.

use std::path::PathBuf;
use std::process::Command;

/// Runs the built `gearbox-sim` with `args`: (exit status, stdout, stderr).
#[allow(dead_code)]
pub fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_gearbox-sim"))
        .args(args)
        .output()
        .expect("the binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A path in this test process's scratch folder (created): `<target>/tmp/gearbox-sim-tests-<pid>`.
#[allow(dead_code)]
pub fn tmp(name: &str) -> PathBuf {
    scratch_dir("gearbox-sim-tests").join(name)
}

/// This process's scratch folder `<target>/tmp/<prefix>-<pid>` (cargo's CARGO_TARGET_TMPDIR, so
/// `cargo clean` removes it), created on first use. The test harness has no teardown, so a
/// folder outlives its process; on first use the folders of the same prefix whose process is
/// gone are removed, which keeps one run's worth of scratch (the suite writes about 100 MB per
/// test binary) instead of every run's.
pub fn scratch_dir(prefix: &str) -> PathBuf {
    let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let dir = root.join(format!("{prefix}-{}", std::process::id()));
    if !dir.is_dir() {
        sweep_dead(&root, prefix);
        std::fs::create_dir_all(&dir).expect("scratch dir");
    }
    dir
}

/// Removes `root/<prefix>-<pid>` for every pid with no live process (Linux's /proc; elsewhere
/// nothing is removed).
fn sweep_dead(root: &std::path::Path, prefix: &str) {
    if !std::path::Path::new("/proc/self").exists() {
        return;
    }
    let Ok(entries) = std::fs::read_dir(root) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name
            .to_str()
            .and_then(|n| n.strip_prefix(prefix))
            .and_then(|n| n.strip_prefix('-'))
            .and_then(|n| n.parse::<u32>().ok())
        else {
            continue;
        };
        if !std::path::Path::new(&format!("/proc/{pid}")).exists() {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

/// The python with the interop peers (mcap, mcap-ros2-support, rosbags): GEARBOX_SIM_PYTHON
/// or `.venv-interop/`. None (the caller skips, loudly) outside CI; under CI (CI=true) a
/// missing peer panics.
#[allow(dead_code)]
pub fn python_peers() -> Option<PathBuf> {
    python_with(
        "mcap, mcap_ros2, rosbags",
        "python peers (mcap, mcap-ros2-support, rosbags)",
    )
}

/// The python (GEARBOX_SIM_PYTHON or `.venv-interop/`) that can `import {imports}`; None, with
/// a loud line naming `what`, outside CI; a panic under CI (CI=true).
#[allow(dead_code)]
pub fn python_with(imports: &str, what: &str) -> Option<PathBuf> {
    let py = std::env::var_os("GEARBOX_SIM_PYTHON")
        .map(PathBuf::from)
        .or_else(|| {
            let venv =
                std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv-interop/bin/python");
            venv.is_file().then_some(venv)
        })
        .filter(|py| {
            Command::new(py)
                .args(["-c", &format!("import {imports}")])
                .status()
                .is_ok_and(|s| s.success())
        });
    if py.is_none() {
        let msg = format!(
            "{what} not found: set GEARBOX_SIM_PYTHON or run `python3 -m venv .venv-interop && \
             .venv-interop/bin/pip install -r tests/interop/requirements.txt`"
        );
        if std::env::var("CI").is_ok_and(|v| v == "true")
            || std::env::var_os("GEARBOX_SIM_REQUIRE_PEERS").is_some()
        {
            panic!("{msg}");
        }
        eprintln!("\n!!!!!!!! SKIPPING: {msg} !!!!!!!!\n");
    }
    py
}

/// Reads a bag with BagReader and writes beside it the expected-values JSON that
/// tests/interop/check_bag.py compares the Python readers' decoding with; runs the script.
#[cfg(feature = "bag")]
#[allow(dead_code)]
pub fn check_with_python_readers(py: &std::path::Path, bag: &std::path::Path) {
    use gearbox_sim::bag::BagReader;
    use gearbox_sim::msgs::{
        AccelerationBlock, FaultState, GearboxState, StringMsg, TachoPulses, VibrationIndicators,
    };
    let mut topics = serde_json::Map::new();
    let mut messages = Vec::new();
    for m in BagReader::open(bag).expect("bag opens") {
        let m = m.expect("message reads");
        let value = match m.topic.type_name.as_str() {
            "gearbox_msgs/msg/AccelerationBlock" => {
                serde_json::to_value(m.decode::<AccelerationBlock>().unwrap()).unwrap()
            }
            "gearbox_msgs/msg/TachoPulses" => {
                serde_json::to_value(m.decode::<TachoPulses>().unwrap()).unwrap()
            }
            "gearbox_msgs/msg/GearboxState" => {
                serde_json::to_value(m.decode::<GearboxState>().unwrap()).unwrap()
            }
            "gearbox_msgs/msg/FaultState" => {
                serde_json::to_value(m.decode::<FaultState>().unwrap()).unwrap()
            }
            "std_msgs/msg/String" => {
                serde_json::to_value(m.decode::<StringMsg>().unwrap()).unwrap()
            }
            "gearbox_msgs/msg/VibrationIndicators" => {
                serde_json::to_value(m.decode::<VibrationIndicators>().unwrap()).unwrap()
            }
            other => panic!("unexpected type {other}"),
        };
        let e = topics
            .entry(m.topic.name.clone())
            .or_insert_with(|| serde_json::json!({"type": m.topic.type_name, "count": 0}));
        e["count"] = serde_json::json!(e["count"].as_u64().unwrap() + 1);
        messages.push(serde_json::json!({
            "topic": m.topic.name,
            "log_time": m.log_time_ns,
            "publish_time": m.publish_time_ns,
            "value": value,
        }));
    }
    let expected = serde_json::json!({"topics": topics, "messages": messages});
    let json_path = bag.with_extension("expected.json");
    std::fs::write(&json_path, serde_json::to_vec(&expected).unwrap()).unwrap();
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/interop/check_bag.py");
    let out = Command::new(py)
        .arg(script)
        .arg(bag)
        .arg(&json_path)
        .output()
        .expect("python runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}:\n{stdout}\n{}",
        bag.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(stdout.matches("ok ").count(), 3, "{stdout}");
}

/// Decodes the `rosbag2` metadata record of every file of `bag` as rosbag2 Jazzy's MCAP reader
/// does (tests/interop/check_rosbag2_record.py): what `ros2 bag play` and `ros2 bag info` read.
#[allow(dead_code)]
pub fn check_rosbag2_record(py: &std::path::Path, bag: &std::path::Path) {
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/interop/check_rosbag2_record.py");
    let out = Command::new(py)
        .arg(script)
        .arg(bag)
        .output()
        .expect("python runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}:\n{stdout}\n{}",
        bag.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("ok rosbag2 record"), "{stdout}");
}

/// `params/study.yaml`: the study's model (perfect gears, healthy bearings, its operating
/// point), for the tests that compare with the study (the defaults carry grade-6 errors).
#[allow(dead_code)]
pub fn study_params() -> String {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("params/study.yaml")
        .display()
        .to_string()
}
