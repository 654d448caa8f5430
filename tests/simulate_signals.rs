//! SIGINT and SIGTERM during `simulate`'s recording finish the bag: metadata.yaml is written,
//! its message counts match the messages in the file, the MCAP summary is there, the Python
//! readers decode every message, and the command exits with 128 + signal and a message.
#![cfg(all(unix, feature = "bag"))]

mod common;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use gearbox_sim::bag::BagReader;

fn interrupt(signal: &str, code: i32) {
    let out = common::tmp(&format!("signal-{signal}"));
    let _ = std::fs::remove_dir_all(&out);
    let mut child = Command::new(env!("CARGO_BIN_EXE_gearbox-sim"))
        .args([
            "simulate",
            "--duration",
            "0.05",
            "--record-duration",
            "600",
            "--no-lyapunov",
            "--out",
            out.to_str().unwrap(),
            "--csv",
            out.join("sensors.csv").to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("simulate starts");
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut seen = String::new();
    let started = Instant::now();
    // Wait for the recording to start (the line printed before the first block) …
    loop {
        let mut line = String::new();
        let n = stderr.read_line(&mut line).unwrap();
        seen.push_str(&line);
        assert!(n > 0, "simulate ended before recording: {seen}");
        if line.starts_with("recording ") {
            break;
        }
        assert!(started.elapsed() < Duration::from_secs(120), "{seen}");
    }
    // … and for at least one 1 MiB chunk to reach the file, so the bag is under way.
    let mcap = out.join("bag/bag_0.mcap");
    while std::fs::metadata(&mcap).map_or(0, |m| m.len()) < 1 << 20 {
        assert!(
            started.elapsed() < Duration::from_secs(120),
            "no chunk written"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let status = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stderr, &mut rest).unwrap();
    let exit = child.wait().unwrap();
    assert_eq!(exit.code(), Some(code), "{signal}: {seen}{rest}");
    assert!(
        rest.contains(&format!("interrupted by SIG{signal}")) && rest.contains("finished the bag"),
        "{rest}"
    );

    // metadata.yaml: written, and its counts are the file's.
    let bag = out.join("bag");
    let meta: serde_json::Value =
        serde_saphyr::from_str(&std::fs::read_to_string(bag.join("metadata.yaml")).unwrap())
            .unwrap();
    let info = &meta["rosbag2_bagfile_information"];
    let mut counts = std::collections::BTreeMap::<String, u64>::new();
    let mut reader = BagReader::open(&bag).unwrap();
    for m in reader.by_ref() {
        *counts.entry(m.unwrap().topic.name.clone()).or_default() += 1;
    }
    assert!(
        reader.unfinished_files().is_empty(),
        "the file has its footer"
    );
    let total: u64 = counts.values().sum();
    assert_eq!(info["message_count"].as_u64(), Some(total));
    let topics = info["topics_with_message_count"].as_array().unwrap();
    assert_eq!(
        topics.len(),
        15,
        "5 sensors and their indicators, 2 tachometers, state, faults, gearbox_description"
    );
    for t in topics {
        let name = t["topic_metadata"]["name"].as_str().unwrap();
        assert_eq!(t["message_count"].as_u64(), Some(counts[name]), "{name}");
    }
    // The faults' ground truth: at the first block, then once per simulated second.
    let blocks = counts["/state"];
    assert_eq!(counts["/faults"], 1 + (blocks - 1) / 100, "{counts:?}");
    // The gearbox description once, with the first block.
    assert_eq!(counts["/gearbox_description"], 1, "{counts:?}");
    // The indicators at 10 Hz over 8192 samples (the defaults): a window ends every 10th
    // block of 512 samples once 16 blocks are in, so at blocks 20, 30, …
    for (t, &c) in counts.iter().filter(|(t, _)| t.ends_with("/indicators")) {
        assert_eq!(c, blocks / 10 - 1, "{t}: {counts:?}");
    }
    // Whole blocks only: every telemetry topic has the same count, more than one chunk's worth.
    let per_topic: Vec<u64> = counts
        .iter()
        .filter(|(t, _)| *t != "/faults" && *t != "/gearbox_description")
        .filter(|(t, _)| !t.ends_with("/indicators"))
        .map(|(_, &c)| c)
        .collect();
    assert!(
        per_topic.iter().all(|&c| c == per_topic[0]) && per_topic[0] > 50,
        "{counts:?}"
    );
    // The CSV was flushed with the same blocks.
    let rows = std::fs::read_to_string(out.join("sensors.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert_eq!(rows as u64, per_topic[0] * 512);
    // Independent readers (the summary section, the rosbag2 metadata and every message).
    if let Some(py) = common::python_peers() {
        common::check_with_python_readers(&py, &bag);
    }
}

#[test]
fn sigint_finishes_the_bag() {
    interrupt("INT", 130);
}

#[test]
fn sigterm_finishes_the_bag() {
    interrupt("TERM", 143);
}
