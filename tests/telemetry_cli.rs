//! `simulate --csv` and `analyze`: the CSV export holds exactly the samples of the bag, and
//! analyze reports indicators that an independent computation from the bag's samples confirms,
//! with f_m from the tachometer at z1·n/60 (default 24 × 5818 / 60 = 2327.2 Hz).
#![cfg(feature = "bag")]

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use common::{run, tmp};
use gearbox_sim::bag::cdr;
use gearbox_sim::bag::{BagOptions, BagReader, BagWriter};
use gearbox_sim::msgs::{AccelerationBlock, TachoPulses, Time};
use serde_json::Value;

const FS: f64 = 51_200.0;
const BLOCK: usize = 512;
const DURATION: f64 = 0.2;
/// z1 · n / 60 at the default 5818 r/min and 24 pinion teeth.
const F_M: f64 = 24.0 * 5818.0 / 60.0;

/// One simulate run shared by the tests: (output dir, bag dir, csv path).
fn simulated() -> &'static (PathBuf, PathBuf, PathBuf) {
    static RUN: OnceLock<(PathBuf, PathBuf, PathBuf)> = OnceLock::new();
    RUN.get_or_init(|| {
        let out = tmp("telemetry-run");
        let csv = out.join("sensors.csv");
        let (code, stdout, stderr) = run(&[
            "simulate",
            "--duration",
            &DURATION.to_string(),
            "--no-lyapunov",
            "--out",
            out.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{stdout}\n{stderr}");
        assert!(stdout.contains("rows)"), "{stdout}");
        (out.clone(), out.join("bag"), csv)
    })
}

/// Every sensor's samples from the bag, in sample order: sensor id → (first stamp ns, samples).
fn bag_samples(bag: &Path) -> BTreeMap<String, (u64, Vec<f32>)> {
    let mut blocks: BTreeMap<String, Vec<AccelerationBlock>> = BTreeMap::new();
    for m in BagReader::open(bag).unwrap() {
        let m = m.unwrap();
        if m.topic.type_name == "gearbox_msgs/msg/AccelerationBlock" {
            let b: AccelerationBlock = m.decode().unwrap();
            blocks.entry(b.sensor_id.clone()).or_default().push(b);
        }
    }
    blocks
        .into_iter()
        .map(|(k, mut v)| {
            v.sort_by_key(|b| b.first_sample_index);
            let mut next = 0;
            for b in &v {
                assert_eq!(b.first_sample_index, next, "{k}: continuous");
                next += b.samples.len() as u64;
            }
            let stamp = v[0].header.stamp.as_nanos();
            (k, (stamp, v.into_iter().flat_map(|b| b.samples).collect()))
        })
        .collect()
}

#[test]
fn csv_holds_the_bag_samples() {
    let (_, bag, csv) = simulated();
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let samples = bag_samples(bag);
    // Header: sample index, time in s, one column per sensor in m/s² (bag order = CSV order
    // up to sorting; names from the sensors' ids).
    assert_eq!(&header[..2], &["sample", "time_s"]);
    assert_eq!(header.len(), 2 + 5, "{header:?}");
    let mut cols: Vec<String> = header[2..]
        .iter()
        .map(|h| {
            h.strip_suffix("_m_per_s2")
                .expect("unit suffix")
                .to_string()
        })
        .collect();
    let order = cols.clone();
    cols.sort();
    assert_eq!(cols, samples.keys().cloned().collect::<Vec<_>>());
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // Rows: duration × f_s, rounded up to whole blocks of 512 (10240 here).
    let expect = DURATION * FS;
    assert!(
        rows.len() as f64 >= expect && (rows.len() as f64) < expect + BLOCK as f64,
        "{} rows",
        rows.len()
    );
    assert_eq!(rows.len() % BLOCK, 0);
    // Sample k is stamped ((k + 1) D − 1) h with D = 5, h = 1 / (5 f_s) (src/telemetry.rs):
    // 15.625 µs for k = 0, then 1/f_s apart; printed to the ns.
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), header.len(), "row {k}");
        assert_eq!(r[0].parse::<usize>().unwrap(), k);
        let t: f64 = r[1].parse().unwrap();
        let want = ((k + 1) * 5 - 1) as f64 / (5.0 * FS);
        assert!((t - want).abs() < 1.5e-9, "row {k}: t = {t}, want {want}");
        for (c, name) in order.iter().enumerate() {
            let v: f32 = r[2 + c].parse().unwrap();
            assert!(v.is_finite(), "row {k} {name}");
            // The same float32 as in the bag, bit for bit.
            let b = samples[name].1[k];
            assert_eq!(v.to_bits(), b.to_bits(), "row {k} {name}: {v} vs bag {b}");
        }
    }
    for (name, (_, s)) in &samples {
        assert_eq!(s.len(), rows.len(), "{name}");
    }
}

fn analyze_json(bag: &Path, extra: &[&str]) -> Value {
    let mut args = vec!["analyze", bag.to_str().unwrap(), "--json"];
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = run(&args);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    serde_json::from_str(&stdout).expect("analyze --json prints JSON")
}

fn finite(v: &Value, what: &str) -> f64 {
    let x = v
        .as_f64()
        .unwrap_or_else(|| panic!("{what}: not a number: {v}"));
    assert!(x.is_finite(), "{what}: {x}");
    x
}

#[test]
fn analyze_reports_what_the_samples_say() {
    let (out, bag, _) = simulated();
    let png = out.join("analyze.png");
    let r = analyze_json(bag, &["--plot", png.to_str().unwrap()]);
    // f_m from the tachometer, not the ground truth.
    let source = r["mesh_frequency_source"].as_str().unwrap();
    assert!(source.starts_with("tachometer /tacho/pinion"), "{source}");
    let fm = finite(&r["mesh_frequency_hz"], "mesh_frequency_hz");
    // The regulated speed follows the command within a fraction of a bin (Δf = 5 Hz at 0.2 s).
    assert!((fm - F_M).abs() < 0.5, "f_m {fm} vs {F_M}");
    let samples = bag_samples(bag);
    let sensors = r["sensors"].as_array().unwrap();
    assert_eq!(sensors.len(), samples.len());
    for s in sensors {
        let id = s["sensor_id"].as_str().unwrap();
        let x: Vec<f64> = samples[id].1.iter().map(|&v| v as f64).collect();
        assert_eq!(s["samples"].as_u64().unwrap() as usize, x.len());
        // Independent statistics of the bag's samples (RMS about zero, peak |x|), 1e-12 relative.
        let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
        let peak = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let got = finite(&s["rms"], "rms");
        assert!((got - rms).abs() <= 1e-12 * rms, "{id}: rms {got} vs {rms}");
        assert!((finite(&s["peak"], "peak") - peak).abs() <= 1e-12 * peak);
        assert!((finite(&s["crest_factor"], "crest") - peak / rms).abs() < 1e-9);
        finite(&s["kurtosis"], "kurtosis");
        // The detected f_m line: within one bin of z1·n/60, and a real peak.
        let res = finite(&s["resolution_hz"], "resolution_hz");
        assert!((res - FS / x.len() as f64).abs() < 1e-9);
        let line = &s["mesh_lines"][0];
        assert_eq!(line["label"], "f_m");
        let f = finite(&line["frequency"], "f_m line");
        assert!(
            (f - F_M).abs() <= res,
            "{id}: f_m line at {f} Hz, bin {res} Hz"
        );
        assert_eq!(line["present"], true, "{id}");
        assert!(finite(&line["amplitude"], "A(f_m)") > 0.0);
        let sers = s["sideband_energy_ratio"].as_array().unwrap();
        assert_eq!(sers.len(), 2);
        for v in sers {
            assert!(finite(&v["ratio"], "SER") >= 0.0);
        }
        let sync = s["synchronous"].as_array().unwrap();
        assert_eq!(sync.len(), 2, "{id}: pinion and wheel TSA");
        // 0.2 s at 96.97 rev/s: 18 whole pinion revolutions between 19 or 20 pulses.
        assert!(sync[0]["revolutions"].as_u64().unwrap() >= 17);
        for v in sync {
            finite(&v["fm0"], "fm0");
            finite(&v["fm4"], "fm4");
            assert!(finite(&v["tsa_rms"], "tsa_rms") > 0.0);
        }
    }
    let png_bytes = std::fs::read(&png).unwrap();
    assert!(png_bytes.len() > 10_000 && png_bytes.starts_with(b"\x89PNG"));
    // The text table names every sensor and the tachometer as the source.
    let (code, text, _) = run(&["analyze", bag.to_str().unwrap()]);
    assert_eq!(code, 0);
    assert!(text.contains("from the tachometer /tacho/pinion"), "{text}");
    for id in samples.keys() {
        assert!(text.contains(id.as_str()), "{text}");
    }
}

/// Copies `src` into a new bag at `dst`, renaming topics with `rename` (None: leave out).
fn copy_bag(src: &Path, dst: &Path, rename: impl Fn(&str, &str) -> Option<String>) {
    let _ = std::fs::remove_dir_all(dst);
    let mut w = BagWriter::create(dst, BagOptions::default()).unwrap();
    let mut ids = BTreeMap::new();
    for m in BagReader::open(src).unwrap() {
        let m = m.unwrap();
        let Some(name) = rename(&m.topic.name, &m.topic.type_name) else {
            continue;
        };
        let id = *ids.entry(name.clone()).or_insert_with(|| {
            let t = &m.topic;
            w.add_topic_raw(&name, &t.type_name, &t.schema_text, &t.qos_yaml)
                .unwrap()
        });
        w.write_cdr(id, m.log_time_ns, m.publish_time_ns, &m.data)
            .unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn analyze_matches_on_types_and_falls_back_to_state_without_a_tachometer() {
    let (_, bag, _) = simulated();
    let base = analyze_json(bag, &[]);
    // As `ros2 bag record` from a node in namespace /gearbox would name the topics.
    let ns = tmp("analyze-namespaced");
    copy_bag(bag, &ns, |t, _| Some(format!("/gearbox{t}")));
    let r = analyze_json(&ns, &[]);
    assert!(
        r["mesh_frequency_source"]
            .as_str()
            .unwrap()
            .starts_with("tachometer /gearbox/tacho/pinion"),
        "{}",
        r["mesh_frequency_source"]
    );
    for (a, b) in base["sensors"]
        .as_array()
        .unwrap()
        .iter()
        .zip(r["sensors"].as_array().unwrap())
    {
        assert_eq!(
            b["topic"].as_str().unwrap(),
            format!("/gearbox{}", a["topic"].as_str().unwrap())
        );
        assert_eq!(a["rms"], b["rms"]);
        assert_eq!(a["synchronous"], b["synchronous"]);
    }
    // Without the tachometer: f_m from /state, said so, no TSA.
    let no_tacho = tmp("analyze-no-tacho");
    copy_bag(bag, &no_tacho, |t, ty| {
        (ty != "gearbox_msgs/msg/TachoPulses").then(|| t.to_string())
    });
    let r = analyze_json(&no_tacho, &[]);
    assert!(r["mesh_frequency_source"]
        .as_str()
        .unwrap()
        .starts_with("state"));
    assert!(r["notes"][0].as_str().unwrap().contains("ground-truth"));
    // The state carries the commanded z1·n/60.
    assert!((finite(&r["mesh_frequency_hz"], "f_m") - F_M).abs() < 1e-6);
    for s in r["sensors"].as_array().unwrap() {
        assert_eq!(s["synchronous"].as_array().unwrap().len(), 0);
        assert!(s["mesh_lines"][0]["present"].as_bool().unwrap());
    }
}

fn assert_bad_input(args: &[&str], names: &Path, says: &str) {
    let (code, stdout, stderr) = run(args);
    assert_eq!(code, 2, "{args:?}: {stdout}\n{stderr}");
    assert_eq!(stderr.lines().count(), 1, "one line: {stderr}");
    assert!(
        stderr.contains(&names.display().to_string()) && stderr.contains(says),
        "{args:?}: {stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn analyze_refuses_bad_input_with_one_line() {
    let missing = tmp("no-such-bag");
    let _ = std::fs::remove_dir_all(&missing);
    assert_bad_input(
        &["analyze", missing.to_str().unwrap()],
        &missing,
        "no such file or directory",
    );
    let empty = tmp("not-a-bag");
    std::fs::create_dir_all(&empty).unwrap();
    std::fs::write(empty.join("notes.txt"), "hello").unwrap();
    assert_bad_input(
        &["analyze", empty.to_str().unwrap()],
        &empty,
        "not a rosbag2 bag",
    );
    let junk = tmp("junk.mcap");
    std::fs::write(&junk, "this is not an MCAP file at all, just text\n").unwrap();
    assert_bad_input(
        &["analyze", junk.to_str().unwrap()],
        &junk,
        "not an MCAP file",
    );
    let (_, bag, _) = simulated();
    let state_only = tmp("analyze-state-only");
    copy_bag(bag, &state_only, |t, ty| {
        (ty == "gearbox_msgs/msg/GearboxState").then(|| t.to_string())
    });
    assert_bad_input(
        &["analyze", state_only.to_str().unwrap()],
        &state_only,
        "no gearbox_msgs/msg/AccelerationBlock topic",
    );
    assert_bad_input(
        &["analyze", bag.to_str().unwrap(), "--skip", "5"],
        bag,
        "after --skip",
    );
}

/// The simulated bag with its tachometer pulses moved to t' = t₀ + u − k u² (u = t − t₀ from the
/// first pulse, k = [`RAMP_K`]): a shaft whose speed rises by 1/(1 − 2ku), ≈ 2 % over its 0.2 s,
/// under the same samples. Returns the bag and t₀, s on the bag's clock.
fn ramped_bag() -> &'static (PathBuf, f64) {
    static BAG: OnceLock<(PathBuf, f64)> = OnceLock::new();
    BAG.get_or_init(|| {
        let (_, bag, _) = simulated();
        let ramp = tmp("analyze-speed-ramp");
        let _ = std::fs::remove_dir_all(&ramp);
        let t0 = BagReader::open(bag)
            .unwrap()
            .filter_map(|m| m.ok())
            .filter(|m| m.topic.type_name == "gearbox_msgs/msg/TachoPulses")
            .filter_map(|m| cdr::decode::<TachoPulses>(&m.data).ok())
            .flat_map(|p| p.pulse_times.into_iter().map(|t| t.as_nanos()))
            .min()
            .expect("the bag has pulses") as f64
            * 1e-9;
        let mut w = BagWriter::create(&ramp, BagOptions::default()).unwrap();
        let mut ids = BTreeMap::new();
        for m in BagReader::open(bag).unwrap() {
            let m = m.unwrap();
            let t = &m.topic;
            let id = *ids.entry(t.name.clone()).or_insert_with(|| {
                w.add_topic_raw(&t.name, &t.type_name, &t.schema_text, &t.qos_yaml)
                    .unwrap()
            });
            let data = if t.type_name == "gearbox_msgs/msg/TachoPulses" {
                let mut p: TachoPulses = cdr::decode(&m.data).unwrap();
                for pt in &mut p.pulse_times {
                    let u = pt.as_nanos() as f64 * 1e-9 - t0;
                    *pt = Time::from_nanos(((t0 + u - RAMP_K * u * u) * 1e9).round() as u64);
                }
                cdr::encode(&p).unwrap()
            } else {
                m.data.clone()
            };
            w.write_cdr(id, m.log_time_ns, m.publish_time_ns, &data)
                .unwrap();
        }
        w.finish().unwrap();
        (ramp, t0)
    })
}

/// The ramp of [`ramped_bag`], 1/s.
const RAMP_K: f64 = 0.05;

#[test]
fn analyze_says_when_the_speed_changed_over_the_bag() {
    // The simulated bag runs at a steady 5818 r/min: no note. The same bag with its tachometer
    // pulses moved to t' = t₀ + u − k u² (u = t − t₀, k = 0.05 /s: the shaft speed rising by
    // 1/(1 − 2ku), ≈ 2 % over the 0.2 s) must say the speed changed, in r/min.
    let (_, bag, _) = simulated();
    let base = analyze_json(bag, &[]);
    let notes = |r: &Value| -> Vec<String> {
        r["notes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_str().unwrap().to_string())
            .collect()
    };
    assert!(
        !notes(&base).iter().any(|n| n.contains("speed varied")),
        "{:?}",
        notes(&base)
    );
    let (ramp, _) = ramped_bag();
    let r = analyze_json(ramp, &[]);
    let said: Vec<String> = notes(&r)
        .into_iter()
        .filter(|n| n.contains("pinion speed varied"))
        .collect();
    assert_eq!(said.len(), 1, "{:?}", notes(&r));
    // The first and the last whole revolution: about 5818 r/min and 1/(1 − 2k · 0.195) ≈ 1.019
    // times that (the last revolution centred ≈ 5 ms before the end).
    let rpm: Vec<f64> = said[0]
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .filter_map(|w| w.parse::<f64>().ok())
        .filter(|v| *v > 1000.0)
        .collect();
    assert!(rpm.len() >= 2, "{}", said[0]);
    assert!((rpm[0] - 5818.0).abs() < 15.0, "{}", said[0]);
    assert!((rpm[1] / rpm[0] - 1.0 - 0.019).abs() < 0.003, "{}", said[0]);
}

/// `analyze --skip --duration` measures the shaft speed from the pulses inside the window it
/// analyses (as the node's live indicators do), not from the whole bag's. On the ramped bag
/// the first and the last 0.08 s must give f_m = z₁ × (pulses in the window − 1) / (their time
/// span), computed here from the bag's pulses (1e-9), and in the closed-form ratio of the two:
/// a window whose pulses were at u_f and u_l after t₀ before the warp measures
/// f / (1 − k (u_f + u_l)) of the steady f (to 1e-5: the steady bag's revolutions differ by
/// ≈ 1e-7).
#[test]
fn analyze_measures_the_speed_inside_the_analysed_window() {
    let (ramp, t0) = ramped_bag();
    let fs = 51_200.0;
    let first_ns = BagReader::open(ramp)
        .unwrap()
        .filter_map(|m| m.ok())
        .filter(|m| m.topic.type_name == "gearbox_msgs/msg/AccelerationBlock")
        .filter_map(|m| cdr::decode::<AccelerationBlock>(&m.data).ok())
        .map(|b| b.header.stamp.as_nanos())
        .min()
        .unwrap() as f64;
    let mut pulses: Vec<u64> = BagReader::open(ramp)
        .unwrap()
        .filter_map(|m| m.ok())
        .filter(|m| m.topic.name == "/tacho/pinion")
        .filter_map(|m| cdr::decode::<TachoPulses>(&m.data).ok())
        .flat_map(|p| p.pulse_times.into_iter().map(|t| t.as_nanos()))
        .collect();
    pulses.sort_unstable();
    pulses.dedup();
    let whole = analyze_json(ramp, &[]);
    let z1 = whole["pinion_teeth"].as_f64().unwrap();
    let fm_whole = finite(&whole["mesh_frequency_hz"], "f_m of the whole bag");
    let mut measured = Vec::new();
    for (skip, samples) in [(0_usize, 4096_usize), (6144, 4096)] {
        let r = analyze_json(
            ramp,
            &[
                "--skip",
                &format!("{}", skip as f64 / fs),
                "--duration",
                &format!("{}", samples as f64 / fs),
            ],
        );
        let fm = finite(&r["mesh_frequency_hz"], "f_m of the window");
        let (a, b) = (
            first_ns + skip as f64 * 1e9 / fs,
            first_ns + (skip + samples) as f64 * 1e9 / fs,
        );
        let inside: Vec<f64> = pulses
            .iter()
            .map(|&p| p as f64)
            .filter(|&p| p >= a && p < b)
            .map(|p| p * 1e-9)
            .collect();
        assert!(inside.len() >= 5, "{} pulses in the window", inside.len());
        let (pf, pl) = (inside[0], inside[inside.len() - 1]);
        let want = z1 * (inside.len() - 1) as f64 / (pl - pf);
        assert!(
            (fm - want).abs() <= 1e-9 * want,
            "window at {skip}: f_m {fm} Hz, the window's pulses {want} Hz"
        );
        // The unwarped times of its first and last pulse: u' = u − k u².
        let unwarp = |p: f64| (1.0 - (1.0 - 4.0 * RAMP_K * (p - t0)).sqrt()) / (2.0 * RAMP_K);
        measured.push((fm, unwarp(pf) + unwarp(pl)));
    }
    // Closed form: f_w = f / (1 − k (u_f + u_l)), so the later window over the earlier is
    // (1 − k s₁) / (1 − k s₂) ≈ 1.012 (s = u_f + u_l), where the whole bag's one speed gave 1.
    let ((f1, s1), (f2, s2)) = (measured[0], measured[1]);
    let ratio = (1.0 - RAMP_K * s1) / (1.0 - RAMP_K * s2);
    assert!(
        (f2 / f1 - ratio).abs() < 1e-5,
        "later / earlier window {} against the closed form {ratio}",
        f2 / f1
    );
    assert!(
        ratio > 1.008,
        "{ratio}: the windows do not tell the ramp apart"
    );
    assert!(
        f1 < fm_whole && fm_whole < f2,
        "whole bag {fm_whole} Hz, windows {f1} and {f2} Hz"
    );
    // A window shorter than a revolution (5 ms; one is 10.3 ms) holds at most one pulse: the
    // speed falls back to every pulse of the bag (also those outside the samples' span, which
    // the full-length analysis above leaves out), and a note says so.
    let short = analyze_json(ramp, &["--skip", "0.1", "--duration", "0.005"]);
    let fm_short = finite(&short["mesh_frequency_hz"], "f_m of the short window");
    let all =
        z1 * (pulses.len() - 1) as f64 / ((pulses[pulses.len() - 1] - pulses[0]) as f64 * 1e-9);
    assert!(
        (fm_short - all).abs() <= 1e-9 * all,
        "short window: f_m {fm_short} Hz, every pulse of the bag {all} Hz"
    );
    let said = short["notes"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|n| {
            n.as_str()
                .unwrap()
                .contains("less than one revolution of pinion pulses")
        })
        .count();
    assert_eq!(said, 1, "{}", short["notes"]);
}
