//! Run to failure in the node: accelerated ageing (`wear_rate`) from just below the default
//! pair's wear limit to the limit, with `end_of_life: stop`. The reference is the pair's limit
//! from `MeshModel::wear_limit` (src/gear/life.rs, held there against the hand and linear
//! estimates): the node must end at exactly that level, name it, finalise the bag and exit 0.
//! Paced as fast as the model runs (realtime_factor 0), so the test profile's binary is fine.
#![cfg(feature = "ros")]

mod common;

use gearbox_sim::bag::BagReader;
use gearbox_sim::config::load;
use gearbox_sim::gear::mesh::MeshModel;
use gearbox_sim::msgs::{FaultState, GearboxState};
use std::process::Command;

/// The default pair's wear limit at its wear load, N_s.
fn default_limit() -> f64 {
    let p = load(None, &[]).unwrap();
    MeshModel::new(&p.mesh_params())
        .wear_limit()
        .expect("the default pair wears out")
        .cycles
}

#[test]
fn ageing_to_the_wear_limit_stops_the_node_with_the_bag_finalised() {
    let limit = default_limit();
    let rec = common::tmp("eol-rec");
    let _ = std::fs::remove_dir_all(&rec);
    let report = common::tmp("eol-report.json");
    let start = format!("wear_cycles:={:e}", 0.985 * limit);
    let rec_dir = format!("record_dir:={}", rec.display());
    let out = Command::new(env!("CARGO_BIN_EXE_gearbox-sim"))
        .args([
            "run",
            "--duration",
            "300",
            "--report-json",
            report.to_str().unwrap(),
            "--ros-args",
            "-p",
            "realtime_factor:=0.0",
            "-p",
            &start,
            // 2e4 N_s per mesh cycle: +4.7e7 N_s per simulated second at 5818 r/min.
            "-p",
            "wear_rate:=2e4",
            "-p",
            "record:=true",
            "-p",
            &rec_dir,
        ])
        .env("ROS_DOMAIN_ID", "140")
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .output()
        .expect("the node runs");
    let log = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{log}");
    assert!(
        log.contains("stopped (end of life: pinion worn to its limit at N_s = "),
        "{log}"
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(r["stop"], "end_of_life", "{r}");
    let message = r["end_of_life"].as_str().unwrap();
    assert!(
        message.contains(&format!("N_s = {limit:.4e}")),
        "{message} vs {limit:e}"
    );
    // It stopped at the limit, not at the 300 s: 1.5 % of the limit is ≈ 0.3 s of ageing, plus
    // up to two 1 % steps (unpaced, the simulation waits for a build in flight once the next is
    // due; before, next to a busy core the builder at nice 19 never got to the limit).
    eprintln!("end of life after {} s simulated", r["simulated_s"]);
    // The bag: finalised (metadata.yaml counts what the file holds), the wear in `state`
    // rising to the limit and held there, the last FaultState listing `worn_out` at it.
    let bags: Vec<_> = std::fs::read_dir(&rec)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(bags.len(), 1, "{bags:?}");
    let meta = std::fs::read_to_string(bags[0].join("metadata.yaml")).unwrap();
    let (mut n, mut wear, mut faults) = (0u64, Vec::new(), Vec::new());
    for m in BagReader::open(&bags[0]).unwrap() {
        let m = m.unwrap();
        n += 1;
        match m.topic.name.as_str() {
            "/state" => wear.push(m.decode::<GearboxState>().unwrap().wear_cycles),
            "/faults" => faults.push(m.decode::<FaultState>().unwrap()),
            _ => {}
        }
    }
    assert!(meta.contains(&format!("message_count: {n}")), "{meta}");
    assert!(wear.windows(2).all(|w| w[1] >= w[0]), "wear never falls");
    assert_eq!(wear.first().copied(), Some(0.985 * limit));
    // The last block is the first one computed with the tables at the limit.
    assert_eq!(
        wear.last().copied(),
        Some(limit),
        "{:?}",
        &wear[wear.len() - 3..]
    );
    assert_eq!(wear.iter().filter(|&&w| w == limit).count(), 1);
    let first = &faults[0];
    assert!(
        first.faults.iter().all(|f| f.kind != "worn_out"),
        "{first:?}"
    );
    let last = faults.last().unwrap();
    let worn = last
        .faults
        .iter()
        .find(|f| f.kind == "worn_out")
        .unwrap_or_else(|| panic!("{last:?}"));
    assert_eq!(worn.component, "pinion");
    assert_eq!(worn.index, -1);
    assert_eq!(worn.sizes[0].name, "wear_cycles");
    assert_eq!(worn.sizes[0].value, limit);
    assert_eq!(worn.sizes[1].name, "thickness_fraction_limit");
    assert_eq!(worn.sizes[1].value, 0.5);
}

#[test]
fn a_bad_end_of_life_is_refused_with_its_name() {
    let (code, _, err) = common::run(&["params", "--set", "end_of_life=explode"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("end_of_life"), "{err}");
    assert!(err.contains("\"stop\" or \"hold\""), "{err}");
}
