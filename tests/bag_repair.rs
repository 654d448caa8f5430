//! A recording killed with SIGKILL mid-way stays readable by streaming, and `gearbox-sim bag
//! repair` turns it into a complete bag holding every message that reached the disk.

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

use common::{run, tmp};
use gearbox_sim::bag::BagReader;
use gearbox_sim::msgs::{AccelerationBlock, Header, Time};

/// The `i`-th message of `bag record-test-loop` (same formula as src/cli/bag.rs).
fn expected_block(i: u64) -> AccelerationBlock {
    AccelerationBlock {
        header: Header {
            stamp: Time::from_nanos(i * 1_000_000),
            frame_id: "x".repeat((i % 5) as usize),
        },
        sensor_id: format!("s{i}"),
        sample_rate: 51_200.0,
        first_sample_index: i * 64,
        unit: "m/s^2".into(),
        sensitivity: 0.010_197,
        samples: (0..(i % 4) * 16).map(|k| (i * 64 + k) as f32).collect(),
    }
}

fn read_all(dir: &std::path::Path) -> (Vec<(u64, AccelerationBlock)>, usize) {
    let mut reader = BagReader::open(dir).expect("opens");
    let msgs = reader
        .by_ref()
        .map(|m| {
            let m = m.expect("readable");
            (
                m.log_time_ns,
                m.decode::<AccelerationBlock>().expect("decodes"),
            )
        })
        .collect();
    (msgs, reader.unfinished_files().len())
}

fn check_values(msgs: &[(u64, AccelerationBlock)]) {
    for (i, (t, m)) in msgs.iter().enumerate() {
        let i = i as u64;
        assert_eq!(*t, 1_000_000_000 + i * 1_000_000, "log time of message {i}");
        assert_eq!(m, &expected_block(i), "message {i}");
    }
}

#[test]
fn sigkilled_recording_is_repaired() {
    // Killed right after a flush, and a little later (mid-chunk, maybe mid-write).
    for (round, delay_ms) in [0u64, 7, 23].into_iter().enumerate() {
        killed_recording_round(&format!("killed-bag-{round}"), delay_ms, None);
    }
}

/// The MCAP magic (MCAP specification: 0x89, "MCAP", '0', "\r\n").
const MCAP_MAGIC: [u8; 8] = [0x89, b'M', b'C', b'A', b'P', b'0', b'\r', b'\n'];

#[test]
fn a_split_file_cut_inside_its_magic_is_repaired() {
    // Killed right after the recorder opened its next split file (seen once in a test run
    // next to a busy core): that file holds none or only part of the magic. It holds no
    // message, so the repair keeps every other one and makes it a complete, empty MCAP file.
    for (round, cut) in [0usize, 5].into_iter().enumerate() {
        killed_recording_round(&format!("cut-magic-{round}"), 0, Some(&MCAP_MAGIC[..cut]));
    }
}

/// A recording by `bag record-test-loop` killed `delay_ms` after its 3000th message was
/// flushed, then repaired; `next_file`: the bytes of one more split file, as if it had just
/// been opened when the kill came.
fn killed_recording_round(name: &str, delay_ms: u64, next_file: Option<&[u8]>) {
    let dir = tmp(name);
    let _ = std::fs::remove_dir_all(&dir);
    let mut child = Command::new(env!("CARGO_BIN_EXE_gearbox-sim"))
        .args(["bag", "record-test-loop"])
        .arg(&dir)
        .args(["--chunk-size", "8192", "--max-file-size", "100000"])
        .stdout(Stdio::piped())
        .spawn()
        .expect("the recorder starts");
    let stdout = child.stdout.take().expect("stdout");
    let mut lines = BufReader::new(stdout).lines();
    let mut durable = 0u64;
    for line in lines.by_ref() {
        let line = line.expect("a line");
        if let Some(n) = line.strip_prefix("flushed ") {
            durable = n.parse().expect("a count");
            if durable >= 3000 {
                break;
            }
        }
    }
    std::thread::sleep(std::time::Duration::from_millis(delay_ms));
    child.kill().expect("SIGKILL"); // std's kill() is SIGKILL on Unix
    let status = child.wait().expect("reaped");
    assert!(!status.success(), "{name}: the recorder was killed");
    assert!(durable >= 3000, "{name}");
    assert!(
        !dir.join("metadata.yaml").exists(),
        "{name}: killed before finishing"
    );

    // Streaming read of the unfinished recording: at least what was flushed, in order.
    let (before, unfinished) = read_all(&dir);
    assert!(
        before.len() as u64 >= durable,
        "{name}: {} < {durable}",
        before.len()
    );
    assert_eq!(unfinished, 1, "{name}: only the last file is unfinished");
    check_values(&before);
    if let Some(bytes) = next_file {
        let n = std::fs::read_dir(&dir).unwrap().count();
        std::fs::write(dir.join(format!("{name}_{n}.mcap")), bytes).unwrap();
    }
    let files_before = std::fs::read_dir(&dir).unwrap().count();
    assert!(files_before >= 2, "{name}: the recording was split");

    let (code, out, err) = run(&["bag", "repair", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{name}: {err}");
    assert!(out.contains(&format!("{} messages", before.len())), "{out}");
    assert!(dir.join("metadata.yaml").is_file());

    let (after, unfinished) = read_all(&dir);
    assert_eq!(unfinished, 0, "{name}");
    assert_eq!(after.len(), before.len(), "{name}");
    check_values(&after);
    let meta = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    assert!(
        meta.contains(&format!("  message_count: {}\n", after.len())),
        "{meta}"
    );
    for i in 0..files_before {
        assert!(meta.contains(&format!("    - {name}_{i}.mcap\n")), "{meta}");
    }
    // Every repaired file carries the `rosbag2` record rosbag2 Jazzy decodes.
    if let Some(py) = common::python_peers() {
        common::check_rosbag2_record(&py, &dir);
    }
}

#[test]
fn repair_of_a_missing_directory_is_bad_input() {
    let (code, _, err) = run(&["bag", "repair", "/nonexistent/bag"]);
    assert_eq!(code, 2);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.contains("/nonexistent/bag"), "{err}");
}
