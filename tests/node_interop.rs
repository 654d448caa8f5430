//! The ROS 2 node against a real DDS peer: Eclipse Cyclone DDS (PyPI `cyclonedds`, pinned in
//! tests/interop/requirements.txt) driven by tests/interop/ros_peer.py, which plays a ROS 2
//! subscriber, `ros2 param` in both request mappings (rmw_fastrtps_cpp's "Enhanced" and
//! rmw_cyclonedds_cpp's 16-byte header) and `ros2 node list`. All traffic stays on loopback
//! (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST for the node, a loopback-only CYCLONEDDS_URI for
//! the peer), each test on its own ROS domain. The tests run one at a time: a real-time node
//! needs its core.
//!
//! Under CI (CI=true) a missing peer fails the test; elsewhere it is skipped loudly.
//!
//! The node runs as the binary its users run when `GEARBOX_SIM_NODE_BIN` names it
//! (tests/run-all.sh builds the release binary for it): the tests that assert zero deadline
//! misses hold the pace of that binary, not of the test profile's. Without the variable the
//! test profile's binary is used.
//!
//! **The pace.** The tests run the node at real time when this machine gives it the headroom
//! for it, and slower (`realtime_factor` < 1) when it does not, their listening windows, sleeps
//! and expected rates scaled to match ([`pace`]): what they check (no gap, no deadline miss, no
//! dropped block, the samples bit for bit, the services, the signals) is the node's own
//! doing at any pace, while how fast the node computes is the machine's, measured in
//! benchmarks (docs/performance.md). On the 2-vCPU Intel Xeon the node computes the defaults at
//! 3.1–3.6× real time and the tests run at 1; on a 2 GHz AMD EPYC Zen 1 at 1.3–1.5×, where
//! real-time tests failed 3 and 6 of 17 in two fresh-clone CIs (the node's thread, sharing the
//! two cores with the Python peers, then computed at 1.00–1.25× real time).

mod common;

/// The gearbox-sim binary the node tests run: `GEARBOX_SIM_NODE_BIN`, else this build's.
fn node_bin() -> PathBuf {
    std::env::var_os("GEARBOX_SIM_NODE_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_gearbox-sim")))
}

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

use serde_json::Value;

/// The compute factor the node tests ask of the node at their pace: simulated seconds computed
/// per second of its simulation thread, over simulated seconds per wall second. At 3 the
/// thread needs a third of a core, as it did at real time on the Xeon, where the whole test
/// command passed with every node test at 0 deadline misses, next to one busy core too
/// (docs/performance.md, "The real-time factors").
const HEADROOM: f64 = 3.0;

/// The slowest pace the tests accept: a machine slower than this (a compute factor below
/// 0.6) fails them rather than have them run for most of an hour.
const MIN_PACE: f64 = 0.2;

/// The node tests' pace, simulated s per wall s: `GEARBOX_SIM_TEST_PACE` when set (in
/// (0, 1]), else 1 when the node's binary computes the defaults at ≥ [`HEADROOM`] × real
/// time here, else that compute factor / HEADROOM, rounded down to a multiple of 0.05.
/// The compute factor is measured once per test binary: the node at the defaults, unpaced,
/// for 4 simulated seconds (its `compute_realtime_factor` in `--report-json`).
fn pace() -> f64 {
    static PACE: OnceLock<f64> = OnceLock::new();
    *PACE.get_or_init(|| {
        if let Some(v) = std::env::var_os("GEARBOX_SIM_TEST_PACE") {
            let v = v.to_string_lossy();
            let p: f64 = v.trim().parse().unwrap_or_else(|_| {
                panic!("GEARBOX_SIM_TEST_PACE={v}: not a number")
            });
            assert!(
                p > 0.0 && p <= 1.0,
                "GEARBOX_SIM_TEST_PACE={v}: must be in (0, 1]"
            );
            eprintln!("node tests: pace {p} (GEARBOX_SIM_TEST_PACE)");
            return p;
        }
        let report = common::tmp(&format!("node-pace-{}.json", rand_suffix()));
        let out = Command::new(node_bin())
            .args([
                "run",
                "--duration",
                "4",
                "--set",
                "realtime_factor=0",
                "--report-json",
                report.to_str().unwrap(),
            ])
            .env("ROS_DOMAIN_ID", "160")
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            .env_remove("RMW_IMPLEMENTATION")
            .output()
            .expect("the node runs");
        assert!(
            out.status.success(),
            "the pace calibration run failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let r = read_report(&report);
        let c = r["compute_realtime_factor"]
            .as_f64()
            .unwrap_or_else(|| panic!("no compute_realtime_factor: {r}"));
        let p = ((c / HEADROOM).min(1.0) * 20.0).floor() / 20.0;
        eprintln!(
            "node tests: pace {p} (the node computes the defaults at {c:.2}x real time here, unpaced; {HEADROOM}x asked at the pace)"
        );
        assert!(
            p >= MIN_PACE,
            "the node computes the defaults at only {c:.2}x real time on this machine: the node tests need {:.2}x for their slowest pace {MIN_PACE}",
            MIN_PACE * HEADROOM
        );
        p
    })
}

/// Wall-clock seconds that hold `sim_s` simulated seconds at the tests' [`pace`].
fn wall_s(sim_s: f64) -> f64 {
    sim_s / pace()
}

/// [`wall_s`] as a duration (sleeps, timeouts).
fn wall(sim_s: f64) -> Duration {
    Duration::from_secs_f64(wall_s(sim_s))
}

/// [`wall_s`] as a command-line argument (a peer's `--duration`).
fn wall_arg(sim_s: f64) -> String {
    format!("{:.3}", wall_s(sim_s))
}

/// A rate of `hz` per simulated second as it arrives, per wall second, at the tests' pace.
fn paced_hz(hz: f64) -> f64 {
    hz * pace()
}

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner())
}

/// The python with cyclonedds and numpy (GEARBOX_SIM_PYTHON or .venv-interop).
fn peer_python() -> Option<PathBuf> {
    common::python_with(
        "cyclonedds, numpy, mcap_ros2",
        "python peer (cyclonedds, numpy, mcap-ros2-support)",
    )
}

fn peer_script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/interop/ros_peer.py")
}

/// A running node; killed on drop if still running.
struct NodeProc {
    child: Child,
    stderr_path: PathBuf,
}

impl NodeProc {
    fn start(domain: u16, args: &[&str], extra_env: &[(&str, &str)]) -> Self {
        Self::spawn(Command::new(node_bin()), domain, args, extra_env)
    }

    /// As `start`, the node and every thread it makes pinned to CPU `cpu` (taskset).
    fn start_pinned(cpu: usize, domain: u16, args: &[&str], extra_env: &[(&str, &str)]) -> Self {
        let mut cmd = Command::new("taskset");
        cmd.args(["-c", &cpu.to_string()]).arg(node_bin());
        Self::spawn(cmd, domain, args, extra_env)
    }

    /// `args` start with the subcommand; a `run` that does not set `realtime_factor` itself
    /// runs at the tests' [`pace`].
    fn spawn(mut cmd: Command, domain: u16, args: &[&str], extra_env: &[(&str, &str)]) -> Self {
        let stderr_path = common::tmp(&format!("node-{domain}-{}.err", rand_suffix()));
        let stderr = std::fs::File::create(&stderr_path).unwrap();
        let paced = args.first() == Some(&"run")
            && !args.iter().any(|a| a.contains("realtime_factor"))
            && pace() < 1.0;
        if paced {
            cmd.args(["run", "--set", &format!("realtime_factor={}", pace())])
                .args(&args[1..]);
        } else {
            cmd.args(args);
        }
        cmd.env("ROS_DOMAIN_ID", domain.to_string())
            .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
            .env_remove("RMW_IMPLEMENTATION")
            .stdout(Stdio::null())
            .stderr(stderr);
        for (k, v) in extra_env {
            cmd.env(k, v);
        }
        let child = cmd.spawn().expect("the node starts");
        let node = Self { child, stderr_path };
        node.wait_for_log("on ROS domain", Duration::from_secs(30));
        node
    }

    fn log(&self) -> String {
        let mut s = String::new();
        if let Ok(mut f) = std::fs::File::open(&self.stderr_path) {
            let _ = f.read_to_string(&mut s);
        }
        s
    }

    fn wait_for_log(&self, needle: &str, timeout: Duration) {
        let end = Instant::now() + timeout;
        while Instant::now() < end {
            if self.log().contains(needle) {
                return;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        panic!(
            "node log has no `{needle}` after {timeout:?}:\n{}",
            self.log()
        );
    }

    /// SIGSTOP, `sig`, then SIGCONT, from one shell: what coreutils `timeout` sends a process
    /// that was stopped (it follows the signal with SIGCONT in case). Both are pending when the
    /// process resumes, so its handlers see the two at once.
    fn signal_then_cont(&self, sig: &str) {
        signal_then_cont(self.child.id(), sig);
    }

    fn signal(&self, sig: &str) {
        let ok = Command::new("kill")
            .args([&format!("-{sig}"), &self.child.id().to_string()])
            .status()
            .is_ok_and(|s| s.success());
        assert!(ok, "kill -{sig}");
    }

    /// Waits for the exit (at most `timeout`): (exit code, log).
    fn wait(mut self, timeout: Duration) -> (i32, String) {
        let end = Instant::now() + timeout;
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return (status.code().unwrap_or(-1), self.log());
            }
            if Instant::now() > end {
                let _ = self.child.kill();
                panic!("the node did not stop within {timeout:?}:\n{}", self.log());
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
}

impl Drop for NodeProc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Sends SIGSTOP, `sig` and SIGCONT to `pid` from one `sh` (see
/// [`NodeProc::signal_then_cont`]).
fn signal_then_cont(pid: u32, sig: &str) {
    let ok = Command::new("sh")
        .args([
            "-c",
            &format!("kill -STOP {pid} && kill -{sig} {pid} && kill -CONT {pid}"),
        ])
        .status()
        .is_ok_and(|s| s.success());
    assert!(ok, "kill -{sig} then -CONT");
}

fn rand_suffix() -> u128 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos()
}

/// Runs the peer: (exit code, its JSON).
fn peer(py: &Path, domain: u16, args: &[&str]) -> (i32, Value) {
    let out = Command::new(py)
        .arg(peer_script())
        .args(args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env_remove("CYCLONEDDS_URI")
        .output()
        .expect("the peer runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let json: Value = serde_json::from_str(stdout.trim()).unwrap_or_else(|e| {
        panic!(
            "peer {args:?} printed no JSON ({e}):\n{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (out.status.code().unwrap_or(-1), json)
}

/// Starts the peer in the background (for listening while something else happens).
fn peer_spawn(py: &Path, domain: u16, args: &[&str]) -> std::thread::JoinHandle<(i32, Value)> {
    let (py, args): (PathBuf, Vec<String>) = (
        py.to_path_buf(),
        args.iter().map(|s| s.to_string()).collect(),
    );
    std::thread::spawn(move || {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        peer(&py, domain, &a)
    })
}

fn params(py: &Path, domain: u16, mapping: &str, op_args: &[&str]) -> Value {
    let mut args = vec![
        "params",
        "--node",
        "/gearbox_sim",
        "--mapping",
        mapping,
        "--timeout",
        "15",
    ];
    args.extend_from_slice(op_args);
    let (code, v) = peer(py, domain, &args);
    assert_eq!(code, 0, "params {op_args:?} ({mapping}): {v}");
    v
}

const ACCEL: &str = "accel/bearing1_radial,accel/bearing2_radial,accel/bearing3_radial,accel/bearing4_radial,accel/bearing1_axial";

fn read_report(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("report written")).unwrap()
}

/// tests/interop/check_node_samples.py: the blocks a peer received (NPZ) against the node's
/// recording `bag`, its JSON.
fn check_node_samples(py: &Path, npz: &Path, bag: &str) -> Value {
    check_node_samples_in(py, npz, bag, "/")
}

/// [`check_node_samples`] for a node in namespace `ns`.
fn check_node_samples_in(py: &Path, npz: &Path, bag: &str, ns: &str) -> Value {
    let out = Command::new(py)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/interop/check_node_samples.py"))
        .args([npz.to_str().unwrap(), bag, ns])
        .output()
        .unwrap();
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stderr)))
}

/// Every accelerometer topic for 10 s, by a reliable and a best-effort Cyclone reader at
/// once: the block rate (100 Hz = 51 200 / 512), no gap in first_sample_index, every sample
/// decoded finite; and the reliable reader's samples equal the node's own recording of what
/// it published (checked by tests/interop/check_node_samples.py with mcap-ros2-support).
/// A stall of the node (its CPU taken for STALL_MS by a SCHED_FIFO busy loop: no signal, as a
/// busy or overcommitted machine stalls it) makes the publisher send the stalled stretch's
/// blocks back to back; a best-effort reader (the only reader, so rustdds trims the reliable
/// writer's history on insert) still gets every block. At the former keep-last 10, a 200 ms stall
/// lost 9 blocks per topic here; the history now covers one second of blocks. Needs real-time
/// scheduling (root or CAP_SYS_NICE) for `chrt`; without it the test says so and skips.
#[test]
fn a_stalled_node_loses_no_block_to_best_effort_readers() {
    const STALL_MS: u64 = 300;
    let Some(py) = peer_python() else { return };
    let _one = serial();
    let rt_ok = Command::new("chrt")
        .args(["-f", "10", "true"])
        .status()
        .is_ok_and(|s| s.success());
    if !rt_ok {
        eprintln!(
            "\n!!!!!!!! SKIPPING: `chrt -f` refused (no real-time scheduling here) !!!!!!!!\n"
        );
        return;
    }
    let domain = 151;
    let report = common::tmp("node-stall-report.json");
    let node = NodeProc::start_pinned(
        0,
        domain,
        &[
            "run",
            "--duration",
            "14",
            "--report-json",
            report.to_str().unwrap(),
        ],
        &[],
    );
    let be = peer_spawn(
        &py,
        domain,
        &[
            "subscribe",
            "--ns",
            "/",
            "--topics",
            ACCEL,
            "--duration",
            &wall_arg(9.0),
            "--wait-match",
            "10",
            "--reliability",
            "best_effort",
        ],
    );
    // The reader matches within a few seconds; stall the node in the middle of its window.
    std::thread::sleep(wall(5.0));
    let busy = format!(
        "import time\nend = time.monotonic() + {}\nwhile time.monotonic() < end: pass",
        STALL_MS as f64 / 1000.0
    );
    let stalled = Command::new("chrt")
        .args(["-f", "10", "taskset", "-c", "0"])
        .arg(&py)
        .args(["-c", &busy])
        .status()
        .expect("chrt runs");
    assert!(stalled.success(), "the busy loop ran");
    let (code_be, v) = be.join().unwrap();
    let (code, log) = node.wait(wall(40.0));
    assert_eq!(code, 0, "{log}");
    let r = read_report(&report);
    eprintln!("node: {r}");
    // The stall reached the publisher (else this test shows nothing).
    let lateness = r["publish_lateness_max_s"].as_f64().unwrap();
    assert!(
        lateness > 0.8 * STALL_MS as f64 / 1000.0,
        "publish lateness max {lateness} s: the stall did not hold up the publisher"
    );
    assert_eq!(code_be, 0, "{v}");
    for topic in ACCEL.split(',') {
        let t = &v["topics"][topic];
        assert_eq!(t["gaps"], 0, "{topic}: {t}");
        assert_eq!(t["missing_samples"], 0, "{topic}: {t}");
        let count = t["count"].as_u64().unwrap();
        assert!(count >= 850, "{topic}: {count} blocks in 9 s: {t}");
    }
}

#[test]
fn accel_topics_stream_gap_free_to_reliable_and_best_effort_readers() {
    let Some(py) = peer_python() else { return };
    let _one = serial();
    let domain = 111;
    let rec_dir = common::tmp("node-rec-stream");
    let _ = std::fs::remove_dir_all(&rec_dir);
    let report = common::tmp("node-stream-report.json");
    let node = NodeProc::start(
        domain,
        &[
            "run",
            "--duration",
            "16",
            "--report-json",
            report.to_str().unwrap(),
            "--ros-args",
            "-p",
            "record:=true",
            "-p",
            &format!("record_dir:={}", rec_dir.display()),
        ],
        &[],
    );
    let npz = common::tmp("node-stream.npz");
    let reliable = peer_spawn(
        &py,
        domain,
        &[
            "subscribe",
            "--ns",
            "/",
            "--topics",
            ACCEL,
            "--duration",
            &wall_arg(10.0),
            "--reliability",
            "reliable",
            "--samples-out",
            npz.to_str().unwrap(),
        ],
    );
    let (code_be, be) = peer(
        &py,
        domain,
        &[
            "subscribe",
            "--ns",
            "/",
            "--topics",
            ACCEL,
            "--duration",
            &wall_arg(10.0),
            "--reliability",
            "best_effort",
        ],
    );
    let (code_r, rel) = reliable.join().unwrap();
    let (code, log) = node.wait(wall(40.0));
    assert_eq!(code, 0, "{log}");
    eprintln!("node: {}", read_report(&report));
    assert_eq!(code_r, 0, "{rel}");
    assert_eq!(code_be, 0, "{be}");
    for (name, v) in [("reliable", &rel), ("best_effort", &be)] {
        for topic in ACCEL.split(',') {
            let t = &v["topics"][topic];
            let count = t["count"].as_u64().unwrap();
            // 10 s at 100 blocks/s; a few blocks of slack for the reader's start and stop.
            assert!(count >= 980, "{name} {topic}: {count} blocks in 10 s: {t}");
            // Arrival rate over the listening window; a reliable reader that matches while the
            // node runs gets its first blocks together, so allow 3 %.
            let rate = t["rate_hz"].as_f64().unwrap();
            assert!(
                (rate - paced_hz(100.0)).abs() < paced_hz(3.0),
                "{name} {topic}: {rate} Hz at pace {}",
                pace()
            );
            assert_eq!(t["gaps"], 0, "{name} {topic}: {t}");
            assert_eq!(t["missing_samples"], 0, "{name} {topic}: {t}");
            assert_eq!(t["decode_ok"], true, "{name} {topic}");
            assert_eq!(t["nonfinite_blocks"], 0, "{name} {topic}");
            assert_eq!(t["samples_per_block"], serde_json::json!([512]));
            assert_eq!(t["sample_rate"], serde_json::json!([51200.0]));
            assert_eq!(t["units"], serde_json::json!(["m/s^2"]));
            let p99 = t["latency_ms"]["p99"].as_f64().unwrap();
            eprintln!(
                "{name} {topic}: latency p50 {} ms, p99 {p99} ms",
                t["latency_ms"]["p50"]
            );
        }
    }
    let r = read_report(&report);
    // The readers went away at 10 s; the node went on to the end of its 16 s.
    assert_eq!(r["blocks_published"], 1600, "{r}");
    assert_eq!(r["dropped_blocks"], 0, "{r}");
    let bags = r["bags"].as_array().unwrap();
    assert_eq!(bags.len(), 1, "{r}");
    let check = check_node_samples(&py, &npz, bags[0].as_str().unwrap());
    assert_eq!(check["ok"], true, "{check}");
    // Every received block is in the recording, with the same samples bit for bit.
    assert!(
        check["compared_blocks"].as_u64().unwrap() >= 5 * 980,
        "{check}"
    );
    assert_eq!(check["mismatched_blocks"], 0, "{check}");
    assert_eq!(check["missing_in_bag"], 0, "{check}");
    // The node's recording carries the `rosbag2` record rosbag2 Jazzy decodes.
    common::check_rosbag2_record(&py, Path::new(bags[0].as_str().unwrap()));
}

/// SetParameters in the request mapping of each ROS 2 middleware (`--rmw fastdds` speaks
/// rmw_fastrtps_cpp's, `--rmw cyclone` rmw_cyclonedds_cpp's): speed_rpm changes, the state
/// topic and the accelerometer spectrum's mesh line follow (z₁ n / 60 = 1200 Hz at 3000 r/min);
/// bad values are refused with their reason; get, list, describe and types answer; the node
/// is in ros_discovery_info.
#[test]
fn parameters_work_in_both_service_mappings() {
    let Some(py) = peer_python() else { return };
    let _one = serial();
    for (domain, rmw, mapping) in [(112, "fastdds", "enhanced"), (113, "cyclone", "cyclone")] {
        let node = NodeProc::start(
            domain,
            &[
                "run",
                "--rmw",
                rmw,
                "--ros-args",
                "-p",
                "speed_ramp_rpm_per_s:=100000.0",
            ],
            &[],
        );
        let (code, d) = peer(
            &py,
            domain,
            &["discovery", "--duration", "3", "--expect", "/gearbox_sim"],
        );
        assert_eq!(code, 0, "{d}");

        let v = params(
            &py,
            domain,
            mapping,
            &["get", "speed_rpm", "pinion_teeth", "nonexistent"],
        );
        assert_eq!(v["values"][0]["type"], "double", "{v}");
        assert_eq!(v["values"][0]["value"], 5818.0);
        assert_eq!(v["values"][1]["value"], 24);
        assert_eq!(v["values"][2]["type"], "not_set", "{v}");

        let v = params(&py, domain, mapping, &["list"]);
        let names: Vec<&str> = v["names"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(Value::as_str)
            .collect();
        for n in [
            "speed_rpm",
            "wear_cycles",
            "load_torque_nm",
            "wear_rate",
            "speed_ramp_rpm_per_s",
            "sensors.bearing1_radial.noise_density_ug_per_sqrt_hz",
            "use_sim_time",
        ] {
            assert!(names.contains(&n), "{n} not listed ({mapping})");
        }

        let v = params(
            &py,
            domain,
            mapping,
            &["describe", "speed_rpm", "pinion_teeth"],
        );
        let d0 = &v["descriptors"][0];
        assert_eq!(d0["read_only"], false, "{v}");
        assert!(d0["description"].as_str().unwrap().contains("r/min"), "{v}");
        assert_eq!(d0["floating_point_range"][0]["from_value"], 1.0, "{v}");
        assert_eq!(d0["floating_point_range"][0]["to_value"], 100000.0, "{v}");
        assert_eq!(v["descriptors"][1]["read_only"], true, "{v}");

        let v = params(&py, domain, mapping, &["types", "speed_rpm", "record"]);
        assert_eq!(v["types"][0]["type"], "double", "{v}");
        assert_eq!(v["types"][1]["type"], "bool", "{v}");

        // Refused, with the reason, and nothing changes.
        let v = params(
            &py,
            domain,
            mapping,
            &[
                "set",
                "speed_rpm=-5.0:double",
                "speed_rpm=fast:string",
                "speed_rpm=nan:double",
                "pinion_teeth=30",
                "wear_cycles=1e99:double",
            ],
        );
        let r = v["results"].as_array().unwrap();
        assert!(r.iter().all(|x| x["successful"] == false), "{v}");
        assert!(
            r[0]["reason"]
                .as_str()
                .unwrap()
                .contains("must be in [1, 100000]"),
            "{v}"
        );
        assert!(
            r[1]["reason"]
                .as_str()
                .unwrap()
                .contains("is a double, got a string"),
            "{v}"
        );
        assert!(r[2]["reason"].as_str().unwrap().contains("finite"), "{v}");
        assert!(
            r[3]["reason"].as_str().unwrap().contains("read-only"),
            "{v}"
        );
        assert!(
            r[4]["reason"].as_str().unwrap().contains("wear_cycles"),
            "{v}"
        );
        let v = params(&py, domain, mapping, &["get", "speed_rpm"]);
        assert_eq!(v["values"][0]["value"], 5818.0, "{v}");

        // An integer for the double, as `ros2 param set /gearbox_sim speed_rpm 3000` sends it.
        let v = params(&py, domain, mapping, &["set", "speed_rpm=3000"]);
        assert_eq!(v["results"][0]["successful"], true, "{v}");
        let v = params(&py, domain, mapping, &["get", "speed_rpm"]);
        assert_eq!(v["values"][0]["value"], 3000.0, "{v}");
        let (code, s) = peer(
            &py,
            domain,
            &[
                "subscribe",
                "--ns",
                "/",
                "--topics",
                "state,accel/bearing1_radial",
                "--duration",
                &wall_arg(3.0),
                "--spectrum",
                "--band",
                "600:1800",
                "--spectrum-after",
                &wall_arg(1.0),
            ],
        );
        assert_eq!(code, 0, "{s}");
        let last = &s["topics"]["state"]["last"];
        let rpm = last["pinion_speed_rpm"].as_f64().unwrap();
        assert!(
            (rpm - 3000.0).abs() < 30.0,
            "{mapping}: state speed {rpm} r/min"
        );
        let fm = last["mesh_frequency_hz"].as_f64().unwrap();
        assert!((fm - 1200.0).abs() < 1e-6, "{mapping}: state f_m {fm}");
        if mapping == "enhanced" {
            // `gearbox_description` (std_msgs/String, transient local, keep last 1): a late
            // subscriber gets the text of the parameters as they are now, and only that, though
            // it was published at start and again after the speed set: f_m = z1 n / 60 =
            // 24 · 3000 / 60 = 1200 Hz, and the params file. The reader keeps 10 (rclcpp's
            // default depth) and waits 4 s for a second text, so a superseded one would show.
            let (code, e) = peer(
                &py,
                domain,
                &[
                    "echo",
                    "--topic",
                    "gearbox_description",
                    "--durability",
                    "transient_local",
                    "--depth",
                    "10",
                    "--count",
                    "2",
                    "--timeout",
                    "4",
                ],
            );
            // The peer's timeout (exit 3): one text of the two asked for.
            assert_eq!(code, 3, "{e}");
            assert_eq!(
                e["count"], 1,
                "a late joiner got more than the current text: {e}"
            );
            assert_eq!(
                e["matched_writers"].as_array().map(Vec::len),
                Some(1),
                "{e}"
            );
            assert_eq!(e["dds_type"], "std_msgs::msg::dds_::String_", "{e}");
            let text = e["messages"][0]["data"].as_str().unwrap_or_default();
            for line in [
                "pinion_teeth: 24",
                "mesh_frequency_hz: 1200",
                "speed_rpm: 3000",
                "parameters: |",
                "gearbox_sim:",
            ] {
                assert!(
                    text.contains(line),
                    "no `{line}` in the description:\n{text}"
                );
            }
        }
        let line = s["topics"]["accel/bearing1_radial"]["spectrum"]["peak_hz_interp"]
            .as_f64()
            .unwrap();
        // 2 s of samples: 0.5 Hz bins; the mesh line within 2 bins of z1 n / 60.
        assert!(
            (line - 1200.0).abs() <= 1.0,
            "{mapping}: strongest line {line} Hz: {s}"
        );

        node.signal("INT");
        let (code, log) = node.wait(Duration::from_secs(15));
        assert_eq!(code, 0, "{log}");
        assert!(log.contains("stopped (SIGINT)"), "{log}");
    }
}

/// A new wear level while a subscriber listens: the mesh tables are built off the real-time
/// thread and swapped in between steps, so the stream has no gap and no deadline is missed;
/// the state topic reports the new wear.
#[test]
fn wear_change_while_listening_has_no_gap_and_no_deadline_miss() {
    let Some(py) = peer_python() else { return };
    let _one = serial();
    let domain = 114;
    let report = common::tmp("node-wear-report.json");
    let node = NodeProc::start(
        domain,
        &[
            "run",
            "--duration",
            "14",
            "--report-json",
            report.to_str().unwrap(),
        ],
        &[],
    );
    let listener = peer_spawn(
        &py,
        domain,
        &[
            "subscribe",
            "--ns",
            "/",
            "--topics",
            &format!("{ACCEL},state"),
            "--duration",
            &wall_arg(9.0),
            "--max-points",
            "2000",
        ],
    );
    std::thread::sleep(wall(4.0));
    let v = params(&py, domain, "enhanced", &["set", "wear_cycles=1e8:double"]);
    assert_eq!(v["results"][0]["successful"], true, "{v}");
    let (code, s) = listener.join().unwrap();
    assert_eq!(code, 0, "{s}");
    let (code, log) = node.wait(wall(40.0));
    assert_eq!(code, 0, "{log}");
    for topic in ACCEL.split(',') {
        assert_eq!(
            s["topics"][topic]["gaps"], 0,
            "{topic}: {}",
            s["topics"][topic]
        );
        assert!(s["topics"][topic]["count"].as_u64().unwrap() >= 880);
    }
    let series = s["topics"]["state"]["series"].as_array().unwrap();
    let wear: Vec<f64> = series.iter().map(|row| row[2].as_f64().unwrap()).collect();
    assert_eq!(wear.first().copied(), Some(0.0), "{wear:?}");
    assert_eq!(wear.last().copied(), Some(1e8), "{wear:?}");
    let r = read_report(&report);
    // Every block computed before its deadline (the per-tooth table rebuild runs off the
    // simulation thread). How late the publisher sent is reported: it is the scheduler's and
    // the reader's (a slow reliable reader holds the writer up to 2 ms per message).
    eprintln!(
        "wear change: publish lateness p99 {} s, max {} s, least lead {} s",
        r["publish_lateness_p99_s"], r["publish_lateness_max_s"], r["min_block_lead_s"]
    );
    assert_eq!(r["deadline_misses"], 0, "{r}");
    assert_eq!(r["dropped_blocks"], 0, "{r}");
    assert_eq!(r["blocks_published"], 1400, "{r}");
}

fn epoch_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
}

/// The [kind, component, index] rows of a FaultState series row.
fn listed(row: &Value) -> Vec<(String, String, i64)> {
    row[1]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            (
                f[0].as_str().unwrap().to_string(),
                f[1].as_str().unwrap().to_string(),
                f[2].as_i64().unwrap(),
            )
        })
        .collect()
}

/// Faults set live while a reliable reader listens: a root crack on pinion tooth 7 (new mesh
/// tables, built off the real-time thread) and a 1 mm outer-race spall on bearing 1 (new
/// bearing defects): no gap, no block dropped, and `faults` lists each, stamped with the end
/// of a block of the stream (the GearboxState of the same block carries the same stamp) no
/// earlier than the set; a late transient-local subscriber gets the current state; a tooth
/// past z1 is refused with the key. That the FaultState goes out with the very first block
/// computed with the new faults is checked block by block in src/ros/node.rs's
/// `a_live_fault_is_listed_with_the_first_block_it_changes`.
#[test]
fn fault_change_while_listening_has_no_gap_and_faults_lists_it_within_a_block() {
    let Some(py) = peer_python() else { return };
    let _one = serial();
    let domain = 131;
    let report = common::tmp("node-faults-report.json");
    // The listener first, so that its start (Python, DDS) is not the node's first blocks'
    // competition for the cores; it listens for 11 s from the match.
    let listener = peer_spawn(
        &py,
        domain,
        &[
            "subscribe",
            "--ns",
            "/",
            "--topics",
            &format!("{ACCEL},state,faults"),
            "--duration",
            &wall_arg(11.0),
            "--max-points",
            "2000",
            "--wait-match",
            "30",
        ],
    );
    // The late subscriber's Python starts now (its imports would load the machine while the
    // node runs); it creates its reader only when `go` appears, after the set.
    let go = common::tmp("fault-late-subscriber-go");
    let _ = std::fs::remove_file(&go);
    let late = peer_spawn(
        &py,
        domain,
        &[
            "echo",
            "--topic",
            "faults",
            "--durability",
            "transient_local",
            "--depth",
            "1",
            "--count",
            "1",
            "--timeout",
            "10",
            "--after-file",
            go.to_str().unwrap(),
        ],
    );
    std::thread::sleep(Duration::from_secs(2));
    // The stamps are the node's time origin (after this) plus simulated time.
    let spawned = epoch_s();
    let node = NodeProc::start(
        domain,
        &[
            "run",
            "--duration",
            "14",
            "--report-json",
            report.to_str().unwrap(),
        ],
        &[],
    );
    std::thread::sleep(wall(4.0));
    // One request (one peer process while the node runs): the crack on tooth 7 (new mesh
    // tables, built off the real-time thread), the spall (new bearing defects), and a tooth past
    // z1 = 24, refused with the key's name, nothing of it changing (the crack stays on tooth 7).
    let sent = epoch_s();
    let v = params(
        &py,
        domain,
        "enhanced",
        &[
            "set",
            "pinion_crack_tooth=7:integer",
            "pinion_crack_depth_mm=1.0:double",
            "bearing1_outer_race_defect_mm=1.0:double",
            "pinion_crack_tooth=99:integer",
        ],
    );
    let set = epoch_s();
    for i in 0..3 {
        assert_eq!(v["results"][i]["successful"], true, "{v}");
    }
    assert_eq!(v["results"][3]["successful"], false, "{v}");
    let reason = v["results"][3]["reason"].as_str().unwrap();
    assert!(reason.contains("pinion_crack_tooth"), "{reason}");
    std::thread::sleep(wall(1.5));
    // A late subscriber, after the set, with the writer's QoS (keep last 1): transient local
    // hands it the current state. (rustdds keeps the samples a reliable reader has not acked
    // yet in its history too and hands them to a late joiner, oldest first: a deeper reader
    // would see an older state first.)
    std::fs::write(&go, b"go").unwrap();
    let (code, late) = late.join().unwrap();
    assert_eq!(code, 0, "{late}");
    let (code, s) = listener.join().unwrap();
    assert_eq!(code, 0, "{s}");
    let (code, log) = node.wait(wall(40.0));
    assert_eq!(code, 0, "{log}");
    for topic in ACCEL.split(',') {
        assert_eq!(
            s["topics"][topic]["gaps"], 0,
            "{topic}: {}",
            s["topics"][topic]
        );
        assert!(s["topics"][topic]["count"].as_u64().unwrap() >= 880);
    }
    let crack = ("root_crack".to_string(), "pinion".to_string(), 7);
    let spall = ("outer_race".to_string(), "bearing1".to_string(), 1);
    let faults = s["topics"]["faults"]["series"].as_array().unwrap();
    assert!(
        listed(&faults[0]).is_empty(),
        "healthy at first: {faults:?}"
    );
    let first_with = |f: &(String, String, i64)| {
        faults
            .iter()
            .find(|row| listed(row).contains(f))
            .unwrap_or_else(|| panic!("no FaultState lists {f:?}: {faults:?}"))
    };
    let state_stamps: Vec<f64> = s["topics"]["state"]["series"]
        .as_array()
        .unwrap()
        .iter()
        .map(|row| row[0].as_f64().unwrap())
        .collect();
    // The set is answered somewhere between `sent` (before the peer process starts) and
    // `set` (its reply); the block that lists the fault ends after the request was sent. A
    // stamp is origin + P (wall − origin) at pace P ≤ 1, the origin after `spawned`: the stamp
    // the stream had when the request was sent is at least P sent + (1 − P) spawned (`sent`
    // itself at real time), and at most P set + (1 − P) set = `set`.
    let p = pace();
    let sent_stamp = p * sent + (1.0 - p) * spawned;
    for f in [&crack, &spall] {
        let stamp = first_with(f)[0].as_f64().unwrap();
        assert!(
            state_stamps.contains(&stamp),
            "{f:?} at {stamp}: not the end of a block of the stream"
        );
        assert!(
            stamp >= sent_stamp,
            "{f:?} at {stamp}, sent at {sent} (the stream's stamp then ≥ {sent_stamp}, pace {p})"
        );
        eprintln!(
            "{f:?}: first listed in the block ending at most {:.3} s of stream after the request was sent (pace {p}; {:+.3} s after the set's reply at real time)",
            stamp - sent_stamp,
            stamp - set
        );
    }
    let last = listed(faults.last().unwrap());
    assert!(last.contains(&crack) && last.contains(&spall), "{last:?}");
    let m = &late["messages"][0];
    let late_faults: Vec<(String, String, i64)> = m["faults"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            (
                f["kind"].as_str().unwrap().to_string(),
                f["component"].as_str().unwrap().to_string(),
                f["index"].as_i64().unwrap(),
            )
        })
        .collect();
    assert!(
        late_faults.contains(&crack) && late_faults.contains(&spall),
        "{late}"
    );
    assert_eq!(late["durability"], "transient_local", "{late}");
    let r = read_report(&report);
    // Every block computed before its deadline and published, none dropped; how late the
    // publisher sent is reported (the scheduler's and the reader's).
    eprintln!(
        "fault change: publish lateness p99 {} s, max {} s, least lead {} s",
        r["publish_lateness_p99_s"], r["publish_lateness_max_s"], r["min_block_lead_s"]
    );
    assert_eq!(r["deadline_misses"], 0, "{r}");
    assert_eq!(r["dropped_blocks"], 0, "{r}");
    assert_eq!(r["blocks_published"], 1400, "{r}");
}

/// `replay` of the reference bag reaches a Cyclone subscriber with the bag's message count
/// per topic and its timing (blocks 10 ms apart: 100 Hz). The replay waits for a reader on
/// every topic (`--wait-for-readers`): a Cyclone reader matched after a topic's first message
/// would miss it (the first block, the one-shot gearbox description), as it would under
/// `ros2 bag play` without a delay long enough.
#[test]
fn replay_reaches_a_cyclone_subscriber_with_count_and_timing() {
    let Some(py) = peer_python() else { return };
    let _one = serial();
    let domain = 115;
    let bag = Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/reference/healthy");
    let mut counts = std::collections::BTreeMap::<String, u64>::new();
    for m in gearbox_sim::bag::BagReader::open(&bag).unwrap() {
        *counts.entry(m.unwrap().topic.name.clone()).or_default() += 1;
    }
    let topics: Vec<String> = counts
        .keys()
        .map(|t| t.trim_start_matches('/').to_string())
        .collect();
    let listener = peer_spawn(
        &py,
        domain,
        &[
            "subscribe",
            "--ns",
            "/",
            "--topics",
            &topics.join(","),
            "--duration",
            "6",
            "--wait-match",
            "20",
        ],
    );
    let replay = Command::new(node_bin())
        .args([
            "replay",
            bag.to_str().unwrap(),
            "--wait-for-readers",
            "--start-delay",
            "1",
        ])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&replay.stderr);
    assert!(replay.status.success(), "{log}");
    let total: u64 = counts.values().sum();
    assert!(
        log.contains(&format!(
            "replayed {total} messages on {} topics",
            counts.len()
        )),
        "{log}"
    );
    let (code, s) = listener.join().unwrap();
    assert_eq!(code, 0, "{s}");
    for (topic, n) in &counts {
        let t = &s["topics"][topic.trim_start_matches('/')];
        assert_eq!(t["count"].as_u64(), Some(*n), "{topic}: {t}");
    }
    // 20 blocks 10 ms apart: the arrival rate is the bag's.
    let rate = s["topics"]["accel/bearing1_radial"]["rate_hz"]
        .as_f64()
        .unwrap();
    assert!((rate - 100.0).abs() < 10.0, "replayed at {rate} Hz");

    // --rate 2, one topic: twice as fast, the other topics not sent.
    let listener = peer_spawn(
        &py,
        domain,
        &[
            "subscribe",
            "--ns",
            "/",
            "--topics",
            "accel/bearing1_radial",
            "--duration",
            "5",
            "--wait-match",
            "20",
        ],
    );
    let replay = Command::new(node_bin())
        .args([
            "replay",
            bag.to_str().unwrap(),
            "--wait-for-readers",
            "--start-delay",
            "1",
            "--rate",
            "2",
            "--topics",
            "/accel/bearing1_radial",
        ])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&replay.stderr);
    assert!(log.contains("replayed 20 messages on 1 topic "), "{log}");
    let (code, s) = listener.join().unwrap();
    assert_eq!(code, 0, "{s}");
    let t = &s["topics"]["accel/bearing1_radial"];
    assert_eq!(t["count"], 20, "{t}");
    let rate = t["rate_hz"].as_f64().unwrap();
    assert!(
        (rate - 200.0).abs() < 20.0,
        "replayed at {rate} Hz with --rate 2"
    );
}

/// SIGINT and SIGTERM end the node cleanly with its recording finalised (metadata.yaml with
/// the message counts the file holds); a recording directory that cannot be written stops the
/// recording, not the node; at realtime_factor 0 the node runs as fast as it can and publishes
/// /clock.
/// Ctrl-Z (SIGTSTP) is refused with a warning and the node streams on without a gap. A stop and
/// continue (SIGSTOP then SIGCONT: a debugger, a suspend) ends rustdds 0.15's event loop (its
/// poll returns EINTR), so the node stops with exit code 1, an error naming what happened, and
/// its recording finalised, instead of running on without DDS (before: exit 0 at the end of the
/// run, nothing published after the stop).
#[test]
fn ctrl_z_is_refused_and_a_stop_then_continue_stops_the_node_loudly() {
    let Some(py) = peer_python() else { return };
    let _one = serial();
    let domain = 152;
    let rec = common::tmp("node-rec-stop-cont");
    let _ = std::fs::remove_dir_all(&rec);
    let record_dir = format!("record_dir:={}", rec.display());
    let node = NodeProc::start(
        domain,
        &["run", "--ros-args", "-p", "record:=true", "-p", &record_dir],
        &[],
    );
    let topic = "accel/bearing1_radial";
    let listener = peer_spawn(
        &py,
        domain,
        &[
            "subscribe",
            "--ns",
            "/",
            "--topics",
            topic,
            "--duration",
            &wall_arg(6.0),
        ],
    );
    std::thread::sleep(wall(3.0));
    node.signal("TSTP");
    let (code_l, v) = listener.join().unwrap();
    assert_eq!(code_l, 0, "{v}");
    let t = &v["topics"][topic];
    assert_eq!(t["gaps"], 0, "{t}");
    // 6 simulated s at 100 blocks/s, the SIGTSTP inside the window: the stream went on after it.
    let count = t["count"].as_u64().unwrap();
    assert!(count >= 580, "{count} blocks in 6 s: {t}");
    assert!(
        node.log().contains("SIGTSTP (Ctrl-Z) refused"),
        "{}",
        node.log()
    );
    node.signal("STOP");
    std::thread::sleep(Duration::from_millis(300));
    node.signal("CONT");
    let (code, log) = node.wait(Duration::from_secs(15));
    assert_eq!(code, 1, "{log}");
    assert!(
        log.contains("the process was stopped and continued"),
        "{log}"
    );
    finalised_bag(&rec, "SIGSTOP + SIGCONT");
}

/// `replay --loop` refuses Ctrl-Z (SIGTSTP: the process is not stopped, the replay goes on) and
/// ends with exit 1 and an error naming it after a stop then continue (SIGSTOP, SIGCONT),
/// which leaves rustdds without its event loop (before: Ctrl-Z stopped it, and after `fg` it
/// replayed into a dead participant until SIGINT, exit 0).
#[test]
fn replay_refuses_ctrl_z_and_stops_loudly_after_a_stop_then_continue() {
    let _one = serial();
    let bag = Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/reference/healthy");
    let err = common::tmp("replay-stop-cont.err");
    /// Kills the replay if the test ends early (a stopped one would outlive it).
    struct Killed(Child);
    impl Drop for Killed {
        fn drop(&mut self) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
    let mut child = Command::new(node_bin())
        .args([
            "replay",
            bag.to_str().unwrap(),
            "--loop",
            "--start-delay",
            "0",
        ])
        .env("ROS_DOMAIN_ID", "153")
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&err).unwrap())
        .spawn()
        .map(Killed)
        .unwrap();
    let pid = child.0.id().to_string();
    let kill = |sig: &str| {
        assert!(Command::new("kill")
            .args([&format!("-{sig}"), &pid])
            .status()
            .unwrap()
            .success())
    };
    // The process state from /proc (the field after the parenthesised name): T when stopped.
    let state = || {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap();
        stat.rsplit(')')
            .next()
            .unwrap()
            .trim()
            .chars()
            .next()
            .unwrap()
    };
    std::thread::sleep(Duration::from_secs(2));
    kill("TSTP");
    std::thread::sleep(Duration::from_millis(500));
    assert_ne!(state(), 'T', "Ctrl-Z stopped the replay");
    assert!(
        child.0.try_wait().unwrap().is_none(),
        "the replay ended on Ctrl-Z"
    );
    kill("STOP");
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(state(), 'T');
    kill("CONT");
    let end = Instant::now() + Duration::from_secs(10);
    let status = loop {
        if let Some(s) = child.0.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > end {
            panic!("the replay ran on after SIGCONT");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let log = std::fs::read_to_string(&err).unwrap();
    assert_eq!(status.code(), Some(1), "{log}");
    assert!(log.contains("SIGTSTP (Ctrl-Z) refused"), "{log}");
    assert!(
        log.contains("the process was stopped and continued"),
        "{log}"
    );

    // SIGTERM then SIGCONT, as coreutils `timeout` sends them (to a stopped replay here): a
    // stop as asked, exit 0.
    let err2 = common::tmp("replay-term-cont.err");
    let child = Command::new(node_bin())
        .args([
            "replay",
            bag.to_str().unwrap(),
            "--loop",
            "--start-delay",
            "0",
        ])
        .env("ROS_DOMAIN_ID", "153")
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&err2).unwrap())
        .spawn()
        .map(Killed)
        .unwrap();
    std::thread::sleep(Duration::from_secs(2));
    signal_then_cont(child.0.id(), "TERM");
    let mut child = child;
    let end = Instant::now() + Duration::from_secs(10);
    let status = loop {
        if let Some(s) = child.0.try_wait().unwrap() {
            break s;
        }
        assert!(Instant::now() < end, "the replay ran on after SIGTERM");
        std::thread::sleep(Duration::from_millis(50));
    };
    let log = std::fs::read_to_string(&err2).unwrap();
    assert_eq!(status.code(), Some(0), "{log}");
    assert!(log.contains(", stopped by signal"), "{log}");
    assert!(!log.contains("stopped and continued"), "{log}");
}

#[test]
fn signals_finalise_the_recording_and_a_bad_record_dir_never_stops_the_node() {
    let Some(py) = peer_python() else { return };
    let _one = serial();
    // The later cases are what coreutils `timeout` sends a stopped process: the signal, then
    // SIGCONT. The signal is the reason, exit 0, not "stopped and continued". (Which of the two
    // the node sees first is a race: before the fix, 1 such run in 6 failed (measured), so the
    // three cases catch that regression about 4 times in 10; the replay's case below, whose
    // handlers set flags, caught it every time.)
    let cases = [
        ("INT", false),
        ("TERM", false),
        ("INT", true),
        ("TERM", true),
        ("INT", true),
    ];
    for (i, (sig, cont)) in cases.into_iter().enumerate() {
        let domain = [116, 117, 132, 133, 134][i];
        let rec = common::tmp(&format!("node-rec-{i}-{sig}"));
        let _ = std::fs::remove_dir_all(&rec);
        let node = NodeProc::start(
            domain,
            &[
                "run",
                "--ros-args",
                "-p",
                "record:=true",
                "-p",
                &format!("record_dir:={}", rec.display()),
            ],
            &[],
        );
        std::thread::sleep(wall(3.0));
        if cont {
            node.signal_then_cont(sig);
        } else {
            node.signal(sig);
        }
        let (code, log) = node.wait(Duration::from_secs(15));
        assert_eq!(code, 0, "SIG{sig}, SIGCONT {cont}: {log}");
        assert!(log.contains(&format!("stopped (SIG{sig})")), "{log}");
        finalised_bag(&rec, &format!("SIG{sig}"));
    }
    // A record_dir that cannot be created: the recording fails and says so; the node runs on.
    let report = common::tmp("node-badrec-report.json");
    let node = NodeProc::start(
        118,
        &[
            "run",
            "--duration",
            "2",
            "--report-json",
            report.to_str().unwrap(),
            "--ros-args",
            "-p",
            "record:=true",
            "-p",
            "record_dir:=/proc/gearbox-sim-cannot-write-here",
        ],
        &[],
    );
    let (code, log) = node.wait(wall(30.0));
    assert_eq!(code, 0, "{log}");
    let r = read_report(&report);
    assert_eq!(r["blocks_published"], 200, "{r}");
    assert!(
        r["recording_error"]
            .as_str()
            .unwrap()
            .contains("/proc/gearbox-sim-cannot-write-here"),
        "{r}"
    );
    // A full disk, as a file-size limit (ulimit -f: writes past it fail with EFBIG): the
    // recording stops with the error, what was written stays readable, the node runs on.
    let rec = common::tmp("node-rec-full");
    let _ = std::fs::remove_dir_all(&rec);
    std::fs::create_dir_all(&rec).unwrap();
    let report = common::tmp("node-full-report.json");
    let script = format!(
        "ulimit -f 512 && exec '{}' run --duration 4 --report-json '{}' --ros-args -p record:=true -p record_dir:={}",
        node_bin().display(),
        report.display(),
        rec.display()
    );
    let out = Command::new("sh")
        .args(["-c", &script])
        .env("ROS_DOMAIN_ID", "121")
        .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{log}");
    let r = read_report(&report);
    assert_eq!(r["blocks_published"], 400, "{r}");
    assert!(
        r["recording_error"]
            .as_str()
            .unwrap()
            .contains("recording stopped"),
        "{r}"
    );
    let bag = std::fs::read_dir(&rec)
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let mut n = 0;
    for m in gearbox_sim::bag::BagReader::open(&bag).unwrap() {
        if m.is_err() {
            break;
        }
        n += 1;
    }
    // 512 KiB of zstd chunks hold a few hundred messages; at least one chunk must be readable.
    assert!(n >= 8, "{n} messages readable after the disk filled");
    // Paced at 0.8× the wall clock (slow motion): 4 s simulated in 5 s, no deadline missed.
    // (Faster-than-real-time pacing needs the release build's headroom: the test profile's
    // binary computes only ~1.2 s of telemetry per wall second.)
    let report = common::tmp("node-rtf-report.json");
    let node = NodeProc::start(
        122,
        &[
            "run",
            "--duration",
            "4",
            "--report-json",
            report.to_str().unwrap(),
            "--ros-args",
            "-p",
            "realtime_factor:=0.8",
        ],
        &[],
    );
    let (code, log) = node.wait(Duration::from_secs(30));
    assert_eq!(code, 0, "{log}");
    let r = read_report(&report);
    assert_eq!(r["blocks_published"], 400, "{r}");
    assert_eq!(r["deadline_misses"], 0, "{r}");
    let wall = r["wall_s"].as_f64().unwrap();
    // 5 s of pacing plus the 0.1 s start lead and shutdown.
    assert!((5.0..5.6).contains(&wall), "4 s at 0.8x took {wall} s");
    // As fast as possible, with /clock.
    let node = NodeProc::start(
        119,
        &[
            "run",
            "--duration",
            "30",
            "--ros-args",
            "-p",
            "realtime_factor:=0.0",
        ],
        &[],
    );
    let (code, c) = peer(
        &py,
        119,
        &[
            "echo",
            "--topic",
            "/clock",
            "--count",
            "20",
            "--reliability",
            "best_effort",
            "--timeout",
            "20",
        ],
    );
    assert_eq!(code, 0, "{c}");
    let stamps: Vec<f64> = c["messages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            m["clock"]["sec"].as_f64().unwrap() + 1e-9 * m["clock"]["nanosec"].as_f64().unwrap()
        })
        .collect();
    assert!(stamps.windows(2).all(|w| w[1] > w[0]), "{stamps:?}");
    // What a `use_sim_time` subscriber matches: the node's /clock writer announces
    // rosgraph_msgs/msg/Clock in its DDS naming (discovery data seen by the Cyclone reader).
    let writers = c["matched_writers"].as_array().unwrap();
    assert!(!writers.is_empty(), "{c}");
    for w in writers {
        assert_eq!(w["topic_name"], "rt/clock", "{c}");
        assert_eq!(w["type_name"], "rosgraph_msgs::msg::dds_::Clock_", "{c}");
    }
    node.signal("INT");
    let (code, log) = node.wait(Duration::from_secs(15));
    assert_eq!(code, 0, "{log}");
}

/// Bad start-up input: exit 2 with a message naming what is wrong.
#[test]
fn bad_node_input_is_refused_with_its_name() {
    let (code, _, err) = common::run(&[
        "run",
        "--duration",
        "1",
        "--ros-args",
        "-p",
        "speed_rpm:=-3",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("speed_rpm"), "{err}");
    let (code, _, err) = common::run(&["run", "--ros-args", "-r", "__ns:=relative"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("__ns") || err.contains("namespace"), "{err}");
    let (code, _, err) = common::run(&["run", "--duration=-1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--duration"), "{err}");
    let out = Command::new(env!("CARGO_BIN_EXE_gearbox-sim"))
        .args(["run", "--duration", "1"])
        .env("ROS_DOMAIN_ID", "999")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("ROS_DOMAIN_ID"));
    let (code, _, err) = common::run(&["replay", "/nonexistent/bag"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("/nonexistent/bag"), "{err}");
}

/// `end_of_life: hold`: ageing from just below the default pair's wear limit reaches it, the
/// node says so with an ERROR on /rosout and /diagnostics (read by a Cyclone peer), holds the
/// wear at the limit and publishes on; `wear_cycles` set back to 0 (a new gear) ends it.
/// Reference: the pair's limit from `MeshModel::wear_limit` (src/gear/life.rs).
#[test]
fn end_of_life_hold_reports_the_limit_and_a_new_gear_ends_it() {
    let Some(py) = peer_python() else { return };
    let _one = serial();
    let p = gearbox_sim::config::load(None, &[]).unwrap();
    let limit = gearbox_sim::gear::mesh::MeshModel::new(&p.mesh_params())
        .wear_limit()
        .unwrap()
        .cycles;
    let domain = 123;
    let report = common::tmp("node-eol-hold-report.json");
    let start = format!("wear_cycles:={:e}", 0.985 * limit);
    // 25 s of wall clock for the eight peer runs below on a loaded machine (next to a busy
    // core they took more than 12 s, and the last found the node gone).
    let duration = (25.0 * pace()).ceil();
    let node = NodeProc::start(
        domain,
        &[
            "run",
            "--duration",
            &format!("{duration}"),
            "--report-json",
            report.to_str().unwrap(),
            "--ros-args",
            "-p",
            &start,
            "-p",
            "wear_rate:=2e4",
            "-p",
            "end_of_life:=hold",
        ],
        &[],
    );
    node.wait_for_log("worn to its limit", wall(10.0));
    std::thread::sleep(wall(0.5));
    // /rosout is transient local: a late reader gets what the node logged (its start line
    // and the end of life).
    let (_, log) = peer(
        &py,
        domain,
        &[
            "echo",
            "--topic",
            "/rosout",
            "--count",
            "2",
            "--timeout",
            "5",
        ],
    );
    let needle = format!("pinion worn to its limit at N_s = {limit:.4e}");
    let eol: Vec<&Value> = log["messages"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| m["msg"].as_str().unwrap_or_default().contains(&needle))
        .collect();
    assert_eq!(eol.len(), 1, "`{needle}` once on /rosout: {log}");
    assert_eq!(eol[0]["level"], 40, "ERROR: {}", eol[0]);
    let (code, d) = peer(
        &py,
        domain,
        &[
            "echo",
            "--topic",
            "/diagnostics",
            "--count",
            "1",
            "--timeout",
            "10",
        ],
    );
    assert_eq!(code, 0, "{d}");
    let status = &d["messages"][0]["status"][0];
    assert_eq!(status["level"], 2, "ERROR: {status}");
    assert!(
        status["message"]
            .as_str()
            .unwrap()
            .contains("worn to its limit"),
        "{status}"
    );
    let (code, s) = peer(
        &py,
        domain,
        &[
            "echo",
            "--topic",
            "state",
            "--count",
            "3",
            "--timeout",
            "10",
        ],
    );
    assert_eq!(code, 0, "{s}");
    for m in s["messages"].as_array().unwrap() {
        assert_eq!(
            m["wear_cycles"].as_f64(),
            Some(limit),
            "held at the limit: {m}"
        );
    }
    // A new gear: wear_cycles back to 0.
    let v = params(&py, domain, "enhanced", &["set", "wear_cycles=0.0"]);
    assert_eq!(v["results"][0]["successful"], true, "{v}");
    std::thread::sleep(wall(3.0));
    let (code, d) = peer(
        &py,
        domain,
        &[
            "echo",
            "--topic",
            "/diagnostics",
            "--count",
            "1",
            "--timeout",
            "10",
        ],
    );
    assert_eq!(code, 0, "{d}");
    let status = &d["messages"][0]["status"][0];
    assert_eq!(status["level"], 0, "OK after the new gear: {status}");
    let (code, f) = peer(
        &py,
        domain,
        &[
            "echo",
            "--topic",
            "faults",
            "--durability",
            "transient_local",
            "--depth",
            "1",
            "--timeout",
            "10",
        ],
    );
    assert_eq!(code, 0, "{f}");
    let kinds: Vec<&str> = f["messages"][0]["faults"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["kind"].as_str().unwrap())
        .collect();
    assert!(!kinds.contains(&"worn_out"), "{kinds:?}");
    let (code, log) = node.wait(wall(30.0));
    assert_eq!(code, 0, "{log}");
    let r = read_report(&report);
    assert_eq!(r["stop"], "duration", "{r}");
    assert_eq!(r["blocks_published"], (duration * 100.0) as u64, "{r}");
    assert_eq!(r["deadline_misses"], 0, "{r}");
}

/// Malformed parameter requests from the network (tests/interop/ros_peer.py `junk`: random
/// bytes, a sequence count with nothing after it up to 2^32 − 1, a string or a double where a
/// sequence belongs, under the six services' topic and type names) in both service mappings:
/// the node counts them as refused, answers a valid request afterwards, and a reader of a
/// sensor topic sees no gap meanwhile.
#[test]
fn malformed_parameter_requests_are_refused_without_a_gap() {
    let Some(py) = peer_python() else { return };
    let _one = serial();
    for (i, (mapping, rmw)) in [
        ("enhanced", "rmw_fastrtps_cpp"),
        ("cyclone", "rmw_cyclonedds_cpp"),
    ]
    .into_iter()
    .enumerate()
    {
        let domain = 125 + i as u16;
        let report = common::tmp(&format!("node-junk-{mapping}.json"));
        let node = NodeProc::start(
            domain,
            &[
                "run",
                "--duration",
                "14",
                "--report-json",
                report.to_str().unwrap(),
            ],
            &[("RMW_IMPLEMENTATION", rmw)],
        );
        let listener = peer_spawn(
            &py,
            domain,
            &[
                "subscribe",
                "--ns",
                "/",
                "--topics",
                "accel/bearing1_radial",
                "--duration",
                &wall_arg(8.0),
            ],
        );
        std::thread::sleep(wall(1.0));
        let (code, j) = peer(
            &py,
            domain,
            &[
                "junk",
                "--node",
                "/gearbox_sim",
                "--mapping",
                mapping,
                "--count",
                "15",
            ],
        );
        assert_eq!(code, 0, "{j}");
        let sent = j["total"].as_u64().unwrap();
        assert_eq!(sent, 360, "{j}");
        // Answered, and unchanged by the junk.
        let v = params(&py, domain, mapping, &["get", "speed_rpm"]);
        assert_eq!(v["values"][0]["value"], 5818.0, "{v}");
        let (code, l) = listener.join().unwrap();
        assert_eq!(code, 0, "{l}");
        let t = &l["topics"]["accel/bearing1_radial"];
        assert_eq!(t["gaps"], 0, "{t}");
        assert_eq!(t["missing_samples"], 0, "{t}");
        assert!(t["count"].as_u64().unwrap() >= 780, "{t}");
        let (code, log) = node.wait(wall(30.0));
        assert_eq!(code, 0, "{log}");
        let r = read_report(&report);
        assert_eq!(r["blocks_published"], 1400, "{r}");
        assert_eq!(r["dropped_blocks"], 0, "{r}");
        assert_eq!(r["deadline_misses"], 0, "{r}");
        // Most junk cannot be decoded; a little decodes by chance into a harmless request (a
        // random sequence count of 0 is an empty `get`), which is answered.
        let refused = r["refused_requests"].as_u64().unwrap();
        eprintln!("{mapping}: {refused} of {sent} malformed requests refused");
        assert!(
            refused >= sent / 2 && refused <= sent,
            "{refused} of {sent}: {r}"
        );
    }
}

/// `accel/<sensor>/indicators` (on by default: 10 windows per second of 8192 samples): a
/// Cyclone reader gets every sensor's topic at 10 ± 1 Hz, and the node's recording holds them;
/// one recorded window analysed by `gearbox-sim analyze --skip --duration --band` (the
/// command a user would run on the same samples) gives the same values: the statistics to
/// 1e-9, and so do the lines: both take the speed from the window's own pulses, so the same
/// code runs on the same samples at the same speed (measured 2026-12-23: every value within
/// 2e-16; 1e-4 before, when analyze took the speed from every pulse of the bag).
#[test]
fn indicator_topics_stream_at_their_rate_and_equal_analyze_on_the_same_window() {
    let Some(py) = peer_python() else { return };
    let _one = serial();
    let domain = 128;
    let rec_dir = common::tmp("node-rec-indicators");
    let _ = std::fs::remove_dir_all(&rec_dir);
    let report = common::tmp("node-indicators-report.json");
    let node = NodeProc::start(
        domain,
        &[
            "run",
            "--duration",
            "8",
            "--report-json",
            report.to_str().unwrap(),
            "--ros-args",
            "-p",
            "record:=true",
            "-p",
            &format!("record_dir:={}", rec_dir.display()),
        ],
        &[],
    );
    let topics: Vec<String> = ACCEL
        .split(',')
        .map(|t| format!("{t}/indicators"))
        .collect();
    let (code, s) = peer(
        &py,
        domain,
        &[
            "subscribe",
            "--ns",
            "/",
            "--topics",
            &topics.join(","),
            "--duration",
            &wall_arg(4.0),
        ],
    );
    assert_eq!(code, 0, "{s}");
    let (code, log) = node.wait(wall(40.0));
    assert_eq!(code, 0, "{log}");
    let r = read_report(&report);
    eprintln!(
        "indicators: {} published, {} blocks left out, {} s computing over {} s",
        r["indicators_published"],
        r["indicator_dropped_blocks"],
        r["indicator_busy_s"],
        r["simulated_s"]
    );
    for t in &topics {
        let rate = s["topics"][t]["rate_hz"].as_f64().unwrap_or(0.0);
        assert!(
            (rate - paced_hz(10.0)).abs() <= paced_hz(1.0),
            "{t}: {rate} Hz at pace {}: {}",
            pace(),
            s["topics"][t]
        );
    }
    assert_eq!(r["indicator_dropped_blocks"], 0, "{r}");
    assert_eq!(r["deadline_misses"], 0, "{r}");
    let bag = PathBuf::from(r["bags"][0].as_str().unwrap());
    // The recorded indicators of bearing1_radial and where its samples start in the bag.
    let mut windows = Vec::new();
    let mut first_index = None;
    for m in gearbox_sim::bag::BagReader::open(&bag).unwrap() {
        let m = m.unwrap();
        if m.topic.name == "/accel/bearing1_radial/indicators" {
            windows.push(
                m.decode::<gearbox_sim::msgs::VibrationIndicators>()
                    .unwrap(),
            );
        } else if m.topic.name == "/accel/bearing1_radial" && first_index.is_none() {
            let b = m.decode::<gearbox_sim::msgs::AccelerationBlock>().unwrap();
            first_index = Some(b.first_sample_index);
        }
    }
    // 8 s of stream, the first window complete at 0.2 s: 8 s × 10 Hz − 1 windows.
    assert!(windows.len() >= 75, "{} windows recorded", windows.len());
    let w = &windows[windows.len() / 2];
    let fs = 51_200.0;
    let skip = (w.first_sample_index - first_index.unwrap()) as f64 / fs;
    let out = Command::new(env!("CARGO_BIN_EXE_gearbox-sim"))
        .args([
            "analyze",
            bag.to_str().unwrap(),
            "--json",
            "--skip",
            &format!("{skip}"),
            "--duration",
            &format!("{}", w.window_samples as f64 / fs),
            "--band",
            &format!("{}:{}", w.envelope_band_low_hz, w.envelope_band_high_hz),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let a: Value = serde_json::from_slice(&out.stdout).unwrap();
    let sensor = a["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["sensor_id"] == "bearing1_radial")
        .unwrap();
    assert_eq!(sensor["samples"], w.window_samples, "{}", sensor["samples"]);
    assert_eq!(sensor["first_sample_index"], w.first_sample_index);
    let close = |got: f64, want: &Value, tol: f64, what: &str| {
        let want = want.as_f64().unwrap();
        assert!(
            (got - want).abs() <= tol * want.abs(),
            "{what}: indicator {got}, analyze {want} (relative tolerance {tol})"
        );
    };
    close(w.rms, &sensor["rms"], 1e-9, "rms");
    close(w.peak, &sensor["peak"], 1e-9, "peak");
    close(
        w.crest_factor,
        &sensor["crest_factor"],
        1e-9,
        "crest factor",
    );
    close(w.kurtosis, &sensor["kurtosis"], 1e-9, "kurtosis");
    close(
        w.mesh_amplitude,
        &sensor["mesh_lines"][0]["amplitude"],
        1e-9,
        "A(f_m)",
    );
    close(
        w.mesh2_amplitude,
        &sensor["mesh_lines"][1]["amplitude"],
        1e-9,
        "A(2 f_m)",
    );
    close(
        w.sideband_energy_ratio_pinion,
        &sensor["sideband_energy_ratio"][0]["ratio"],
        1e-9,
        "SER pinion",
    );
    let bpfo = w
        .envelope_line_names
        .iter()
        .position(|n| n == "bearing1/BPFO")
        .unwrap();
    close(
        w.envelope_line_amplitudes[bpfo],
        &sensor["bearing_lines"][0]["envelope_lines"][2]["amplitude"],
        1e-9,
        "bearing1 BPFO envelope",
    );
}

/// The python with the Foxglove WebSocket client's packages (websockets, numpy,
/// mcap-ros2-support).
fn foxglove_python() -> Option<PathBuf> {
    common::python_with(
        "websockets, numpy, mcap_ros2",
        "Foxglove client (websockets, numpy, mcap-ros2-support)",
    )
}

/// Runs tests/interop/foxglove_client.py: (exit code, its JSON).
fn foxglove_client(py: &Path, args: &[String]) -> (i32, Value) {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/interop/foxglove_client.py");
    let out = Command::new(py).arg(script).args(args).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let json: Value = serde_json::from_str(stdout.trim()).unwrap_or_else(|e| {
        panic!(
            "foxglove client {args:?} printed no JSON ({e}):\n{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (out.status.code().unwrap_or(-1), json)
}

/// A loopback port nothing listens on now.
fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap().port()
}

/// `--foxglove 127.0.0.1:PORT`: a client speaking the Foxglove WebSocket protocol (Python `websockets`,
/// tests/interop/foxglove_client.py) finds every topic the node publishes advertised with its
/// ros2msg schema and CDR encoding, as foxglove_bridge does; it decodes them with the
/// advertised schemas alone, at their rates; its acceleration blocks are the node's recording
/// bit for bit (check_node_samples.py). Meanwhile one client vanishes mid-stream (TCP abort
/// after 2 s) and another subscribes to everything and never reads: the node misses no
/// deadline, drops no block and the view drops no batch; a parameter set during it reaches the
/// view as a `/parameter_events` message and a `/rosout` line. Every topic and field the shipped
/// layout (foxglove/gearbox-sim.json) plots is advertised and in its message definition.
#[test]
fn foxglove_view_advertises_every_topic_and_a_vanished_client_costs_the_node_nothing() {
    let Some(py) = foxglove_python() else { return };
    let _one = serial();
    let domain = 141;
    let port = free_port();
    let rec_dir = common::tmp("node-rec-foxglove");
    let _ = std::fs::remove_dir_all(&rec_dir);
    let report = common::tmp("node-foxglove-report.json");
    let address = format!("127.0.0.1:{port}");
    let node = NodeProc::start(
        domain,
        &[
            "run",
            "--duration",
            "14",
            "--foxglove",
            &address,
            "--report-json",
            report.to_str().unwrap(),
            "--ros-args",
            "-p",
            "record:=true",
            "-p",
            &format!("record_dir:={}", rec_dir.display()),
        ],
        &[],
    );
    assert!(
        node.log()
            .contains(&format!("foxglove view on ws://{address}")),
        "{}",
        node.log()
    );
    let url = format!("ws://{address}");
    let spawn = |args: Vec<String>| {
        let py = py.clone();
        std::thread::spawn(move || foxglove_client(&py, &args))
    };
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    let vanishing = spawn(s(&[
        &url,
        "--duration",
        &wall_arg(10.0),
        "--abort-after",
        &wall_arg(2.0),
    ]));
    let stalled = spawn(s(&[&url, "--duration", &wall_arg(8.0), "--stall"]));
    // A live set while the client listens: its parameter event and log line reach the view.
    let setter = {
        let py = py.clone();
        std::thread::spawn(move || {
            std::thread::sleep(wall(3.0));
            params(
                &py,
                domain,
                "enhanced",
                &["set", "speed_ramp_rpm_per_s=600.0"],
            )
        })
    };
    let npz = common::tmp("node-foxglove.npz");
    let (code, v) = foxglove_client(
        &py,
        &s(&[
            &url,
            "--duration",
            &wall_arg(8.0),
            "--samples-out",
            npz.to_str().unwrap(),
        ]),
    );
    let set = setter.join().unwrap();
    let (code_vanishing, gone) = vanishing.join().unwrap();
    let (code_stalled, _) = stalled.join().unwrap();
    let (node_code, log) = node.wait(wall(40.0));
    assert_eq!(node_code, 0, "{log}");
    assert_eq!(
        (code, code_vanishing, code_stalled),
        (0, 0, 0),
        "{v}\n{gone}"
    );
    // The protocol's current name (the Foxglove SDK's and foxglove_bridge 3.x's); the client
    // offers `foxglove.websocket.v1` too, as Foxglove and Lichtblick do.
    assert_eq!(v["subprotocol"], "foxglove.sdk.v1", "{v}");

    // Every topic, advertised as foxglove_bridge does: CDR with its ros2msg schema.
    let sensors = [
        "bearing1_radial",
        "bearing2_radial",
        "bearing3_radial",
        "bearing4_radial",
        "bearing1_axial",
    ];
    let mut expected: Vec<(String, &str)> = Vec::new();
    for s in sensors {
        expected.push((format!("/accel/{s}"), "gearbox_msgs/msg/AccelerationBlock"));
        expected.push((
            format!("/accel/{s}/indicators"),
            "gearbox_msgs/msg/VibrationIndicators",
        ));
    }
    for (t, ty) in [
        ("/tacho/pinion", "gearbox_msgs/msg/TachoPulses"),
        ("/tacho/wheel", "gearbox_msgs/msg/TachoPulses"),
        ("/state", "gearbox_msgs/msg/GearboxState"),
        ("/faults", "gearbox_msgs/msg/FaultState"),
        ("/gearbox_description", "std_msgs/msg/String"),
        ("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray"),
        ("/rosout", "rcl_interfaces/msg/Log"),
        ("/parameter_events", "rcl_interfaces/msg/ParameterEvent"),
    ] {
        expected.push((t.to_string(), ty));
    }
    if pace() < 1.0 {
        // Off real time the node publishes simulated time, and the view carries it.
        expected.push(("/clock".to_string(), "rosgraph_msgs/msg/Clock"));
    }
    expected.sort();
    let channels = v["channels"].as_array().unwrap();
    let mut advertised: Vec<(String, &str)> = channels
        .iter()
        .map(|c| {
            (
                c["topic"].as_str().unwrap().to_string(),
                c["schemaName"].as_str().unwrap(),
            )
        })
        .collect();
    advertised.sort();
    assert_eq!(advertised, expected, "{v}");
    for c in channels {
        assert_eq!(c["encoding"], "cdr", "{c}");
        assert_eq!(c["schemaEncoding"], "ros2msg", "{c}");
    }

    // Decoded with the advertised schemas, at their rates, without a gap.
    let topics = &v["topics"];
    for s in sensors {
        let t = &topics[format!("/accel/{s}")];
        assert!(t["count"].as_u64().unwrap() >= 700, "{s}: {t}");
        let rate = t["rate_hz"].as_f64().unwrap();
        assert!(
            (rate - paced_hz(100.0)).abs() < paced_hz(3.0),
            "{s}: {rate} Hz at pace {}: {t}",
            pace()
        );
        assert_eq!(t["gaps"], 0, "{s}: {t}");
        assert_eq!(t["decode_errors"], 0, "{s}: {t}");
        assert_eq!(t["nonfinite_blocks"], 0, "{s}: {t}");
        assert_eq!(t["last"]["samples"], 512, "{t}");
        let t = &topics[format!("/accel/{s}/indicators")];
        let rate = t["rate_hz"].as_f64().unwrap();
        assert!(
            (rate - paced_hz(10.0)).abs() < paced_hz(1.5),
            "{s} indicators: {rate} Hz at pace {}: {t}",
            pace()
        );
        assert_eq!(t["decode_errors"], 0, "{t}");
        assert!(t["last"]["rms"].as_f64().unwrap() > 0.0, "{t}");
    }
    let state = &topics["/state"];
    assert!(
        (state["rate_hz"].as_f64().unwrap() - paced_hz(100.0)).abs() < paced_hz(3.0),
        "{state}"
    );
    // The latched topics reach a client that joined late: at least once a second.
    for t in ["/faults", "/gearbox_description", "/diagnostics"] {
        assert!(
            topics[t]["count"].as_u64().unwrap() >= 6,
            "{t}: {}",
            topics[t]
        );
        assert_eq!(topics[t]["decode_errors"], 0, "{t}");
    }
    // ros2-client's own messages, encoded as their IDL and decoded by the advertised schema.
    let events = &topics["/parameter_events"];
    assert_eq!(events["decode_errors"], 0, "{events}");
    assert!(
        events["last"]["changed"]
            .to_string()
            .contains("speed_ramp_rpm_per_s"),
        "{events}\nset: {set}"
    );
    let rosout = &topics["/rosout"];
    assert_eq!(rosout["decode_errors"], 0, "{rosout}");
    assert!(
        rosout["last"]["msg"]
            .as_str()
            .is_some_and(|m| m.contains("speed_ramp_rpm_per_s")),
        "{rosout}"
    );
    let text = topics["/gearbox_description"]["last"]["data"]
        .as_str()
        .unwrap();
    assert!(
        text.contains("gearbox_sim_version") && text.contains("pinion_teeth: 24"),
        "{text}"
    );
    assert!(
        gone["topics"]["/accel/bearing1_radial"]["count"]
            .as_u64()
            .unwrap()
            > 50,
        "{gone}"
    );

    // The node did not notice the vanished and the stalled clients.
    let r = read_report(&report);
    eprintln!("node: {r}");
    assert_eq!(r["blocks_published"], 1400, "{r}");
    assert_eq!(r["deadline_misses"], 0, "{r}");
    assert_eq!(r["dropped_blocks"], 0, "{r}");
    assert_eq!(r["foxglove"]["dropped_batches"], 0, "{r}");
    assert_eq!(r["foxglove"]["address"], address.as_str(), "{r}");

    // The blocks a Foxglove client decodes are the node's recording, bit for bit.
    let bags = r["bags"].as_array().unwrap();
    let check = check_node_samples(&py, &npz, bags[0].as_str().unwrap());
    assert_eq!(check["ok"], true, "{check}");
    assert!(
        check["compared_blocks"].as_u64().unwrap() >= 5 * 700,
        "{check}"
    );
    assert_eq!(check["mismatched_blocks"], 0, "{check}");
    assert_eq!(check["missing_in_bag"], 0, "{check}");

    // The layout plots only what is advertised, by fields its message has.
    let layout: Value = serde_json::from_str(
        &std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("foxglove/gearbox-sim.json"),
        )
        .unwrap(),
    )
    .unwrap();
    let mut paths = Vec::new();
    for panel in layout["configById"].as_object().unwrap().values() {
        for p in panel["paths"].as_array().into_iter().flatten() {
            paths.push(p["value"].as_str().unwrap().to_string());
        }
        for key in ["topicPath", "topicToRender"] {
            if let Some(p) = panel[key].as_str() {
                paths.push(p.to_string());
            }
        }
    }
    assert!(paths.len() >= 15, "{paths:?}");
    for p in &paths {
        let (topic, field) = match p.split_once('.') {
            Some((t, f)) => (t, Some(f)),
            None => (p.as_str(), None),
        };
        let ty = expected
            .iter()
            .find(|(t, _)| t == topic)
            .unwrap_or_else(|| panic!("layout path {p}: topic {topic} is not advertised"))
            .1;
        if let Some(field) = field {
            let field = field.split(['.', '[']).next().unwrap();
            let def = gearbox_sim::bag::schema::definition(ty).unwrap();
            assert!(
                def.lines()
                    .any(|l| l.split_whitespace().nth(1) == Some(field)),
                "layout path {p}: {ty} has no field {field}"
            );
        }
    }
}

/// `--foxglove` on a port another process listens on stops the start with the address named
/// (exit 1, nothing recorded, no DDS participant made); an unparsable one exits 2 naming the
/// flag; `foxglove_port` out of range is refused with its key.
#[test]
fn foxglove_port_in_use_or_unparsable_stops_the_start() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let address = taken.local_addr().unwrap().to_string();
    let rec_dir = common::tmp("node-rec-foxglove-taken");
    let _ = std::fs::remove_dir_all(&rec_dir);
    let started = Instant::now();
    let (code, _, err) = common::run(&[
        "run",
        "--duration",
        "2",
        "--foxglove",
        &address,
        "--ros-args",
        "-p",
        "record:=true",
        "-p",
        &format!("record_dir:={}", rec_dir.display()),
    ]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(&address) && err.contains("foxglove_port"),
        "{err}"
    );
    assert!(
        !err.contains("on ROS domain"),
        "the node started half-way: {err}"
    );
    assert!(!rec_dir.exists(), "a recording was started");
    assert!(started.elapsed() < Duration::from_secs(10));
    for bad in ["nonsense", "127.0.0.1:", "localhost:8765", "70000"] {
        let (code, _, err) = common::run(&["run", "--duration", "1", "--foxglove", bad]);
        assert_eq!(code, 2, "{bad}: {err}");
        assert!(err.contains("--foxglove"), "{bad}: {err}");
    }
    let (code, _, err) = common::run(&["run", "--duration", "1", "--set", "foxglove_port=70000"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("foxglove_port"), "{err}");
    let (code, _, err) = common::run(&["run", "--duration", "1", "--set", "foxglove_address=here"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("foxglove_address"), "{err}");
}

/// A fleet in one process (`run --fleet`): two gearboxes, each a node in its own namespace
/// with its own parameters (the second at 3000 r/min and worn to 1e8 cycles), services and
/// recording, both on one DDS participant. A Cyclone peer sees both nodes announced by the
/// same participant, reads each one's parameters through its own services, gets each one's
/// accelerations without a gap and its ground truth at its own speed and wear, and the
/// samples it got from /gb2 are /gb2's recording bit for bit. Both run at real time with 0
/// deadline misses (the release binary: two gearboxes take ≈ 0.8 of this machine's 2 cores).
#[test]
fn a_fleet_runs_two_gearboxes_in_their_namespaces_on_one_participant() {
    let Some(py) = peer_python() else { return };
    let _one = serial();
    let domain = 142;
    let (dir, fleet, report, record_dir) = fleet_case(
        "fleet",
        "instances:\n  - namespace: /gb1\n  - namespace: /plant/gb2\n    set: {speed_rpm: 3000, wear_cycles: 1.0e8}\n",
    );
    let node = NodeProc::start(
        domain,
        &[
            "run",
            "--fleet",
            fleet.to_str().unwrap(),
            "--duration",
            "20",
            "--set",
            "record=true",
            "--set",
            &record_dir,
            "--report-json",
            report.to_str().unwrap(),
        ],
        &[],
    );
    let listen = |ns: &str, npz: Option<&Path>| {
        let mut args = vec![
            "subscribe".to_string(),
            "--ns".into(),
            ns.into(),
            "--topics".into(),
            "accel/bearing1_radial,state".into(),
            "--duration".into(),
            wall_arg(6.0),
        ];
        if let Some(p) = npz {
            args.extend(["--samples-out".into(), p.display().to_string()]);
        }
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        peer_spawn(&py, domain, &a)
    };
    let (code, d) = peer(
        &py,
        domain,
        &[
            "discovery",
            "--duration",
            "4",
            "--expect",
            "/gb1/gearbox_sim,/plant/gb2/gearbox_sim",
        ],
    );
    assert_eq!(code, 0, "{d}");
    assert_eq!(d["ok"], true, "{d}");
    let ours: Vec<&Value> = d["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|n| n["name"] == "gearbox_sim")
        .collect();
    assert_eq!(ours.len(), 2, "{d}");
    assert_eq!(
        ours[0]["participant_gid"], ours[1]["participant_gid"],
        "one participant for the fleet: {d}"
    );
    for (fqn, rpm, wear) in [
        ("/gb1/gearbox_sim", 5818.0, 0.0),
        ("/plant/gb2/gearbox_sim", 3000.0, 1e8),
    ] {
        let (code, v) = peer(
            &py,
            domain,
            &[
                "params",
                "--node",
                fqn,
                "--timeout",
                "15",
                "get",
                "speed_rpm",
                "wear_cycles",
            ],
        );
        assert_eq!(code, 0, "{fqn}: {v}");
        assert_eq!(v["values"][0]["value"], rpm, "{fqn}: {v}");
        assert_eq!(v["values"][1]["value"], wear, "{fqn}: {v}");
    }
    // Listening after the other peers are done: two real-time gearboxes and two decoding
    // peers fill this machine's 2 cores already.
    let npz = dir.join("gb2.npz");
    let (l1, l2) = (listen("/gb1", None), listen("/plant/gb2", Some(&npz)));
    for (ns, listener, rpm, wear) in [("/gb1", l1, 5818.0, 0.0), ("/plant/gb2", l2, 3000.0, 1e8)] {
        let (code, s) = listener.join().unwrap();
        assert_eq!(code, 0, "{ns}: {s}");
        let t = &s["topics"]["accel/bearing1_radial"];
        assert_eq!(t["gaps"], 0, "{ns}: {t}");
        assert!(t["count"].as_u64().unwrap() >= 500, "{ns}: {t}");
        let series = s["topics"]["state"]["series"].as_array().unwrap();
        assert!(!series.is_empty(), "{ns}: {s}");
        // [stamp, pinion_speed_rpm, wear_cycles, mesh_frequency_hz]; z1 = 24. The speed is
        // the pinion's instantaneous one at each block's end, its torsional vibration included:
        // at 3000 r/min a 10 ms block is 12 whole mesh periods, so every sample meets the worn
        // mesh's oscillation at one phase (+2.4 % at 1e8); within 5 %. f_m is the nominal one.
        for row in series {
            assert!(
                (row[1].as_f64().unwrap() / rpm - 1.0).abs() < 0.05,
                "{ns}: {row}"
            );
            assert_eq!(row[2].as_f64().unwrap(), wear, "{ns}: {row}");
            let f_m = row[3].as_f64().unwrap();
            assert!((f_m - rpm * 24.0 / 60.0).abs() < 1.0, "{ns}: f_m {f_m}");
        }
    }
    let (code, log) = node.wait(wall(40.0));
    assert_eq!(code, 0, "{log}");
    let r = read_report(&report);
    let instances = r["instances"].as_array().unwrap();
    assert_eq!(instances.len(), 2, "{r}");
    for (inst, ns) in instances.iter().zip(["/gb1", "/plant/gb2"]) {
        assert_eq!(inst["namespace"], ns, "{r}");
        assert_eq!(inst["blocks_published"], 2000, "{inst}");
        assert_eq!(inst["deadline_misses"], 0, "{inst}");
        assert_eq!(inst["dropped_blocks"], 0, "{inst}");
        let bags = inst["bags"].as_array().unwrap();
        assert_eq!(bags.len(), 1, "{inst}");
        let want = dir.join("bags").join(ns.trim_start_matches('/'));
        assert!(
            Path::new(bags[0].as_str().unwrap()).starts_with(&want),
            "{ns} records under record_dir/<namespace>: {inst}"
        );
    }
    assert_eq!(r["deadline_misses"], 0, "{r}");
    let bag = instances[1]["bags"][0].as_str().unwrap();
    let check = check_node_samples_in(&py, &npz, bag, "/plant/gb2");
    assert_eq!(check["ok"], true, "{check}");
    assert!(check["compared_blocks"].as_u64().unwrap() >= 500, "{check}");
    assert_eq!(check["mismatched_blocks"], 0, "{check}");
    assert_eq!(check["missing_in_bag"], 0, "{check}");
}

/// SIGTERM to a fleet: every instance stops on it and finalises its own recording under
/// record_dir/<namespace> (metadata.yaml with the count of what the bag holds), exit 0.
#[test]
fn sigterm_finalises_every_recording_of_a_fleet() {
    let Some(_py) = peer_python() else { return };
    let _one = serial();
    let (dir, fleet, report, record_dir) = fleet_case(
        "fleet-sig",
        "instances:\n  - namespace: /gb1\n  - namespace: /gb2\n    set: {speed_rpm: 4000}\n",
    );
    let node = NodeProc::start(
        143,
        &[
            "run",
            "--fleet",
            fleet.to_str().unwrap(),
            "--set",
            "record=true",
            "--set",
            &record_dir,
            "--report-json",
            report.to_str().unwrap(),
        ],
        &[],
    );
    node.wait_for_log(
        "gearbox-sim /gb2: node /gb2/gearbox_sim",
        Duration::from_secs(30),
    );
    std::thread::sleep(wall(3.0));
    node.signal("TERM");
    let (code, log) = node.wait(Duration::from_secs(20));
    assert_eq!(code, 0, "{log}");
    let r = read_report(&report);
    for (inst, ns) in r["instances"]
        .as_array()
        .unwrap()
        .iter()
        .zip(["gb1", "gb2"])
    {
        assert_eq!(inst["stop"], "SIGTERM", "{inst}");
        let bag = finalised_bag(&dir.join("bags").join(ns), ns);
        assert_eq!(inst["bags"][0].as_str(), bag.to_str(), "{inst}");
    }
}

/// `lookahead_s` bounds how far the simulation runs ahead of the wall clock. A block is
/// computed once the publish queue (Q blocks) has room, so it is ready at most Q + 2 blocks'
/// wall time before its deadline (Q in the queue, one in the publisher's hand, one being
/// published): with `lookahead_s` 0.02 (Q = 2) the least lead is at most 4 blocks. At the
/// defaults (Q = 32) the least lead is the start's 100 ms (the first block), the queue never
/// empty.
#[test]
fn lookahead_s_bounds_how_far_the_simulation_runs_ahead() {
    let Some(_py) = peer_python() else { return };
    let _one = serial();
    let block_wall_s = 0.01 / pace();
    let mut least = Vec::new();
    for (domain, set) in [(135, None), (136, Some("lookahead_s=0.02"))] {
        let report = common::tmp(&format!("node-lookahead-{domain}.json"));
        let mut args = vec![
            "run",
            "--duration",
            "1.5",
            "--report-json",
            report.to_str().unwrap(),
        ];
        if let Some(s) = set {
            args.extend(["--set", s]);
        }
        let node = NodeProc::start(domain, &args, &[]);
        let (code, log) = node.wait(wall(30.0));
        assert_eq!(code, 0, "{log}");
        let blocks = if set.is_some() { 2 } else { 32 };
        assert!(log.contains(&format!("lookahead {blocks} blocks")), "{log}");
        let r = read_report(&report);
        assert_eq!(r["blocks_published"], 150, "{r}");
        least.push(r["min_block_lead_s"].as_f64().unwrap());
    }
    assert!(
        least[0] > 0.08,
        "defaults: least lead {} s, the start's 0.1 s expected",
        least[0]
    );
    assert!(
        least[1] <= 4.0 * block_wall_s + 1e-3,
        "lookahead_s 0.02: least lead {} s, more than 4 blocks ({} s)",
        least[1],
        4.0 * block_wall_s
    );
}

/// A fleet case in a fresh folder: (the folder, its fleet.yaml holding `yaml`, the
/// report-json path, the `record_dir=<folder>/bags` override).
fn fleet_case(name: &str, yaml: &str) -> (PathBuf, PathBuf, PathBuf, String) {
    let dir = common::tmp(&format!("{name}-{}", rand_suffix()));
    std::fs::create_dir_all(&dir).unwrap();
    let fleet = dir.join("fleet.yaml");
    std::fs::write(&fleet, yaml).unwrap();
    let record_dir = format!("record_dir={}", dir.join("bags").display());
    (dir.clone(), fleet, dir.join("report.json"), record_dir)
}

/// The one bag a ~3 s recording under `dir` left, finalised: its metadata.yaml counts every
/// message the bag holds, at least 8 topics × 200 (`what` names the case in failures).
fn finalised_bag(dir: &Path, what: &str) -> PathBuf {
    let bags: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(bags.len(), 1, "{what}: {bags:?}");
    let meta =
        std::fs::read_to_string(bags[0].join("metadata.yaml")).expect("metadata.yaml written");
    let mut n = 0u64;
    for m in gearbox_sim::bag::BagReader::open(&bags[0]).unwrap() {
        m.unwrap();
        n += 1;
    }
    assert!(n >= 8 * 200, "{what}: {n} messages in ~3 s");
    assert!(
        meta.contains(&format!("message_count: {n}")),
        "{what}: {meta}"
    );
    bags[0].clone()
}
