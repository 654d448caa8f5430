//! The reference bags `bags/reference/*` (bags/README.md has the commands that make them): the
//! healthy one and one per fault kind. Each still decodes, its metadata.yaml agrees with its
//! messages, its `/faults` message is what its command set, and — the generator being
//! deterministic (fixed seeds, no clocks) — regenerating it gives the same messages.
//!
//! "The same": topics, log times, headers, names, counts, indices, the tachometer pulses (all
//! from the commanded speed) and every other field exactly; the values computed from the
//! simulated state (the accelerometer samples, the state message's actual speed, dynamic TE
//! and mesh force) exactly on the floating-point path that made the bag (every byte, as
//! before), and within a stated tolerance on the other: the bearing kernel runs with fused
//! multiply–adds where the CPU has AVX2 + FMA (the reference's path) and without them
//! elsewhere, which changes the last bits of the roller forces.
#![cfg(feature = "bag")]

mod common;

use std::path::{Path, PathBuf};

use std::collections::BTreeMap;

use gearbox_sim::bag::{BagMessage, BagReader};
use gearbox_sim::msgs::{
    AccelerationBlock, FaultState, GearboxState, StringMsg, TachoPulses, VibrationIndicators,
};

fn reference() -> PathBuf {
    reference_of("healthy")
}

fn reference_of(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("bags/reference")
        .join(name)
}

/// Depth (mm) of the root_crack bag's crack: 50 % of the pinion's root thickness,
/// crack_depth_for_thickness_fraction(pinion, 0.5, 45°) printed with `{}` (the test below
/// checks the literal against the library).
const CRACK_50_MM: &str = "2.6900946496344806";

/// One expected fault: (kind, component, index, [(size name, value in SI)]).
type ExpectedFault = (
    &'static str,
    &'static str,
    i32,
    &'static [(&'static str, f64)],
);

/// One faulted reference bag: its name, the `--set`s of its command (bags/README.md), and the
/// fault its /faults message must list: (kind, component, index, [(size name, value in SI)]).
struct FaultBag {
    name: &'static str,
    sets: &'static [&'static str],
    grade: u8,
    faults: &'static [ExpectedFault],
}

const FAULT_BAGS: &[FaultBag] = &[
    FaultBag {
        name: "root_crack",
        sets: &[
            "pinion_crack_depth_mm=2.6900946496344806",
            "pinion_crack_tooth=5",
        ],
        grade: 6,
        faults: &[(
            "root_crack",
            "pinion",
            5,
            &[
                ("depth", 2.6900946496344806e-3),
                ("angle", std::f64::consts::FRAC_PI_4),
                ("length", 25e-3),
            ],
        )],
    },
    FaultBag {
        name: "spall",
        sets: &[
            "pinion_spall_length_mm=2",
            "pinion_spall_width_mm=5",
            "pinion_spall_tooth=5",
        ],
        grade: 6,
        faults: &[(
            "spall",
            "pinion",
            5,
            &[("length", 2e-3), ("width", 5e-3), ("depth", 100e-6)],
        )],
    },
    FaultBag {
        name: "chipped_tip",
        sets: &["pinion_chip_depth_mm=0.5", "pinion_chip_tooth=5"],
        grade: 6,
        faults: &[(
            "chipped_tip",
            "pinion",
            5,
            &[("depth", 0.5e-3), ("length", 25e-3)],
        )],
    },
    FaultBag {
        name: "outer_race",
        sets: &["bearing1_outer_race_defect_mm=1"],
        grade: 6,
        faults: &[(
            "outer_race",
            "bearing1",
            1,
            &[("width", 1e-3), ("depth", 0.1e-3)],
        )],
    },
    FaultBag {
        name: "inner_race",
        sets: &["bearing1_inner_race_defect_mm=1"],
        grade: 6,
        faults: &[(
            "inner_race",
            "bearing1",
            1,
            &[("width", 1e-3), ("depth", 0.1e-3)],
        )],
    },
    FaultBag {
        name: "roller",
        sets: &["bearing1_roller_defect_mm=1"],
        grade: 6,
        faults: &[(
            "roller",
            "bearing1",
            1,
            &[("width", 1e-3), ("depth", 0.1e-3)],
        )],
    },
    FaultBag {
        name: "runout",
        sets: &["pinion_runout_um=20"],
        grade: 6,
        faults: &[("runout", "pinion", -1, &[("radial_runout", 20e-6)])],
    },
    FaultBag {
        name: "perfect",
        sets: &["gear_accuracy_grade=0"],
        grade: 0,
        faults: &[],
    },
];

/// The simulate arguments of a reference bag's command (bags/README.md), writing to `out` and
/// the bag `bag`. Every bag simulates 0.5 s (with the default class-6 gears the Poincaré section
/// samples once per hunting period, 48 mesh periods: 0.5 s gives it 16) and records the first
/// 0.2 s.
fn command(sets: &[&str], out: &Path, bag: &Path) -> Vec<String> {
    let mut args: Vec<String> = [
        "simulate",
        "--duration",
        "0.5",
        "--record-duration",
        "0.2",
        "--no-lyapunov",
    ]
    .into_iter()
    .map(String::from)
    .collect();
    args.extend([
        "--out".into(),
        out.to_str().unwrap().into(),
        "--bag".into(),
        bag.to_str().unwrap().into(),
    ]);
    for s in sets {
        args.extend(["--set".to_string(), s.to_string()]);
    }
    args
}

/// One message split into what must match exactly (topic, log time, and the decoded message
/// with its state-dependent values zeroed) and those values, by name.
#[derive(Debug)]
struct Split {
    exact: String,
    state_values: Vec<(&'static str, f64)>,
}

fn split(m: BagMessage) -> Split {
    let head = format!("{} @ {} ns: ", m.topic.name, m.log_time_ns);
    let mut values = Vec::new();
    let exact = match m.topic.type_name.as_str() {
        "gearbox_msgs/msg/AccelerationBlock" => {
            let mut b: AccelerationBlock = m.decode().unwrap();
            values.extend(b.samples.iter().map(|&v| ("sample", f64::from(v))));
            b.samples.iter_mut().for_each(|v| *v = 0.0);
            format!("{head}{b:?}")
        }
        "gearbox_msgs/msg/GearboxState" => {
            let mut s: GearboxState = m.decode().unwrap();
            for (name, v) in [
                ("pinion_speed_rpm", &mut s.pinion_speed_rpm),
                (
                    "dynamic_transmission_error_m",
                    &mut s.dynamic_transmission_error_m,
                ),
                ("mesh_force_n", &mut s.mesh_force_n),
            ] {
                values.push((name, std::mem::take(v)));
            }
            format!("{head}{s:?}")
        }
        "gearbox_msgs/msg/TachoPulses" => {
            let p: TachoPulses = m.decode().unwrap();
            format!("{head}{p:?}")
        }
        "gearbox_msgs/msg/FaultState" => {
            let f: FaultState = m.decode().unwrap();
            format!("{head}{f:?}")
        }
        "std_msgs/msg/String" => {
            let d: StringMsg = m.decode().unwrap();
            format!("{head}{d:?}")
        }
        // Computed from the samples (the speed from the tachometer's pulses, the band by its
        // spectral kurtosis: exact).
        "gearbox_msgs/msg/VibrationIndicators" => {
            let mut v: VibrationIndicators = m.decode().unwrap();
            for (name, x) in [
                ("indicator rms", &mut v.rms),
                ("indicator peak", &mut v.peak),
                ("indicator crest_factor", &mut v.crest_factor),
                ("indicator kurtosis", &mut v.kurtosis),
                ("indicator mesh_amplitude", &mut v.mesh_amplitude),
                ("indicator mesh2_amplitude", &mut v.mesh2_amplitude),
                ("indicator ser_pinion", &mut v.sideband_energy_ratio_pinion),
                ("indicator ser_wheel", &mut v.sideband_energy_ratio_wheel),
            ] {
                values.push((name, std::mem::take(x)));
            }
            values.extend(
                v.envelope_line_amplitudes
                    .iter()
                    .map(|&a| ("indicator envelope line", a)),
            );
            v.envelope_line_amplitudes.iter_mut().for_each(|a| *a = 0.0);
            format!("{head}{v:?}")
        }
        other => panic!("unexpected type {other}"),
    };
    Split {
        exact,
        state_values: values,
    }
}

/// Every message of a bag, split, in file order; and the raw CDR bytes.
fn messages(bag: &Path) -> (Vec<Split>, Vec<Vec<u8>>) {
    BagReader::open(bag)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            let bytes = m.data.clone();
            (split(m), bytes)
        })
        .unzip()
}

#[test]
fn reference_bag_decodes() {
    let bag = reference();
    let size = std::fs::metadata(bag.join("healthy_0.mcap")).unwrap().len();
    assert!(size <= 1 << 20, "reference bags stay ≤ 1 MB: {size}");
    let (mut accel, mut tacho, mut state, mut faults, mut description) = (0, 0, 0, 0, 0);
    let (mut pulses, mut indicators) = (0, 0);
    for m in BagReader::open(&bag).unwrap() {
        let m = m.unwrap();
        match m.topic.type_name.as_str() {
            "gearbox_msgs/msg/AccelerationBlock" => {
                let b: AccelerationBlock = m.decode().unwrap();
                assert_eq!(b.samples.len(), 512);
                assert_eq!(b.sample_rate, 51_200.0);
                assert_eq!(b.unit, "m/s^2");
                assert!(b.samples.iter().all(|v| v.is_finite()));
                accel += 1;
            }
            "gearbox_msgs/msg/TachoPulses" => {
                let p: TachoPulses = m.decode().unwrap();
                if p.shaft == "pinion" {
                    pulses += p.pulse_times.len();
                }
                tacho += 1;
            }
            "gearbox_msgs/msg/GearboxState" => {
                let s: GearboxState = m.decode().unwrap();
                assert!((s.mesh_frequency_hz - 24.0 * 5818.0 / 60.0).abs() < 1e-9);
                assert_eq!(s.wear_cycles, 0.0);
                state += 1;
            }
            "gearbox_msgs/msg/FaultState" => {
                let f: FaultState = m.decode().unwrap();
                // The healthy reference: the default class-6 gears, no localized fault.
                assert_eq!(f.gear_accuracy_grade, 6);
                assert!(f.faults.is_empty());
                faults += 1;
            }
            "std_msgs/msg/String" => {
                assert_eq!(m.topic.name, "/gearbox_description");
                let d: StringMsg = m.decode().unwrap();
                assert!(d.data.contains("pinion_teeth: 24\n"), "{}", d.data);
                description += 1;
            }
            "gearbox_msgs/msg/VibrationIndicators" => {
                let v: VibrationIndicators = m.decode().unwrap();
                assert_eq!(m.topic.name, format!("/accel/{}/indicators", v.sensor_id));
                assert_eq!(v.window_samples, 8192);
                assert!(v.rms > 0.0 && v.kurtosis.is_finite(), "{v:?}");
                // f_m from the window's own tachometer pulses (times rounded to the
                // tachometer's resolution): the commanded 5818 r/min within 1e-6.
                let fm = 24.0 * 5818.0 / 60.0;
                assert!((v.mesh_frequency_hz / fm - 1.0).abs() < 1e-6, "{v:?}");
                indicators += 1;
            }
            other => panic!("unexpected type {other}"),
        }
    }
    // 0.2 s = 20 blocks of 512 samples: 5 sensors, 2 tachometers, 1 state per block; the
    // faults' ground truth once (at the first block; then every 1 s); the gearbox description
    // once, at the start.
    assert_eq!((accel, tacho, state, faults), (100, 40, 20, 1));
    assert_eq!(description, 1);
    // The indicators at 10 Hz over 8192 samples (params/default.yaml): the first window ends
    // at the first 0.1 s boundary with 8192 samples behind it, 10240 = the 20th block's end.
    assert_eq!(indicators, 5);
    // 96.97 rev/s over 0.2 s: pulses at t = 0, 10.3 ms, … → 20 pulses.
    assert_eq!(pulses, 20);
    let meta = std::fs::read_to_string(bag.join("metadata.yaml")).unwrap();
    assert!(meta.contains("  message_count: 167\n"), "{meta}");
}

/// Largest difference allowed between the two float paths, relative to the quantity's peak
/// over the bag. Measured (a run with the AVX2 + FMA kernel switched off against the
/// FMA-made reference, 2026-12-16): the samples differ by 1.24e-7 of their 490 m/s² peak
/// (6.1e-5 m/s²: one step of the 24-bit ADC at ±50 g, 5.8e-5 m/s², flipping), the state
/// values by ≤ 4.4e-13 of theirs (mesh force); the bounds are 8× and 20× that.
const SAMPLE_TOLERANCE: f64 = 1e-6;
const STATE_TOLERANCE: f64 = 1e-11;

/// Whether this CPU runs the bearing kernel the reference bag was made with (AVX2 + FMA, the
/// run-time choice of `dynamics::bearing`): then the bag must come out bit for bit.
fn reference_float_path() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Regenerates the bag `name` with `sets` and compares it with the stored one (exactly on the
/// reference's float path, within the tolerances elsewhere).
fn check_regenerated(name: &str, sets: &[&str]) {
    let out = common::tmp(&format!("reference-regenerated-{name}"));
    let bag = out.join(name);
    // The command of bags/README.md, with the output elsewhere.
    let args = command(sets, &out, &bag);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let (code, stdout, stderr) = common::run(&args);
    assert_eq!(code, 0, "{name}: {stdout}\n{stderr}");
    let ((a, a_bytes), (b, b_bytes)) = (messages(&reference_of(name)), messages(&bag));
    assert_eq!(a.len(), b.len(), "{name}");
    if reference_float_path() {
        for (i, (x, y)) in a_bytes.iter().zip(&b_bytes).enumerate() {
            assert!(x == y, "{name}: message {i} ({}) differs", a[i].exact);
        }
        return;
    }
    // Another path (FMA or not): the state values within their tolerance of their peak over
    // the bag (each quantity its own peak: samples of all sensors, speed, dynamic TE, force).
    let mut peak: BTreeMap<&str, f64> = BTreeMap::new();
    for x in &a {
        for &(name, u) in &x.state_values {
            let p = peak.entry(name).or_insert(0.0);
            *p = p.max(u.abs());
        }
    }
    let mut worst: BTreeMap<&str, f64> = BTreeMap::new();
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(
            x.exact, y.exact,
            "{name}: message {i}: a value that does not depend on the float path differs"
        );
        assert_eq!(x.state_values.len(), y.state_values.len(), "message {i}");
        for (&(name, u), &(_, v)) in x.state_values.iter().zip(&y.state_values) {
            let w = worst.entry(name).or_insert(0.0);
            *w = w.max((u - v).abs() / peak[name]);
        }
    }
    println!(
        "{name}: float path differs from the reference's; largest difference / peak: {worst:?}"
    );
    for (quantity, w) in worst {
        // The indicators are statistics of the samples: they move with them.
        let tolerance = if quantity == "sample" || quantity.starts_with("indicator") {
            SAMPLE_TOLERANCE
        } else {
            STATE_TOLERANCE
        };
        assert!(
            w <= tolerance,
            "{name}: {quantity}: differs by {w:e} of its peak"
        );
    }
}

#[test]
fn regenerating_the_reference_bag_gives_the_same_messages() {
    check_regenerated("healthy", &[]);
}

/// Every other reference bag, regenerated by its command (8 runs of 0.5 s at 5818 r/min).
#[test]
fn regenerating_the_fault_bags_gives_the_same_messages() {
    for b in FAULT_BAGS {
        check_regenerated(b.name, b.sets);
    }
}

/// Reference: the commands' own settings (bags/README.md) and src/msgs.rs's FaultState. Each
/// faulted bag decodes like the healthy one (counts, sample rate, finite samples, ≤ 300 kB),
/// and its /faults message lists exactly the fault its command set, sizes in SI (within 1e-12
/// relative: mm × 1e-3).
#[test]
fn fault_bags_decode_and_carry_their_ground_truth() {
    let p = gearbox_sim::config::load(None, &[]).unwrap();
    let m = gearbox_sim::gear::mesh::MeshModel::new(&p.mesh_params());
    let q = gearbox_sim::gear::fault::crack_depth_for_thickness_fraction(
        &m.geo.pinion,
        0.5,
        gearbox_sim::gear::fault::DEFAULT_CRACK_ANGLE,
    );
    assert_eq!(CRACK_50_MM, format!("{}", q * 1e3));
    assert!(FAULT_BAGS[0].sets[0].ends_with(CRACK_50_MM));
    for b in FAULT_BAGS {
        let bag = reference_of(b.name);
        let size = std::fs::metadata(bag.join(format!("{}_0.mcap", b.name)))
            .unwrap()
            .len();
        assert!(
            size <= 300_000,
            "{}: reference bags stay ≤ 300 kB: {size}",
            b.name
        );
        let (mut accel, mut tacho, mut state, mut faults, mut description) = (0, 0, 0, 0, 0);
        for msg in BagReader::open(&bag).unwrap() {
            let msg = msg.unwrap();
            match msg.topic.type_name.as_str() {
                "gearbox_msgs/msg/AccelerationBlock" => {
                    let a: AccelerationBlock = msg.decode().unwrap();
                    assert_eq!((a.samples.len(), a.sample_rate), (512, 51_200.0));
                    assert!(a.samples.iter().all(|v| v.is_finite()), "{}", b.name);
                    accel += 1;
                }
                "gearbox_msgs/msg/TachoPulses" => tacho += 1,
                "gearbox_msgs/msg/GearboxState" => {
                    let s: GearboxState = msg.decode().unwrap();
                    assert!((s.mesh_frequency_hz - 24.0 * 5818.0 / 60.0).abs() < 1e-9);
                    state += 1;
                }
                "gearbox_msgs/msg/FaultState" => {
                    let f: FaultState = msg.decode().unwrap();
                    assert_eq!(f.gear_accuracy_grade, b.grade, "{}", b.name);
                    assert_eq!(f.manufacturing_seed, 1);
                    assert_eq!(f.faults.len(), b.faults.len(), "{}: {:?}", b.name, f.faults);
                    for (kind, component, index, sizes) in b.faults {
                        let got = f
                            .faults
                            .iter()
                            .find(|x| x.kind == *kind)
                            .unwrap_or_else(|| panic!("{}: no {kind} in {:?}", b.name, f.faults));
                        assert_eq!((got.component.as_str(), got.index), (*component, *index));
                        for (name, value) in *sizes {
                            let s = got
                                .sizes
                                .iter()
                                .find(|s| s.name == *name)
                                .unwrap_or_else(|| panic!("{}: no size {name}", b.name));
                            assert_eq!(s.unit, if *name == "angle" { "rad" } else { "m" });
                            assert!(
                                (s.value - value).abs() <= 1e-12 * value.abs(),
                                "{}: {name} = {} ≠ {value}",
                                b.name,
                                s.value
                            );
                        }
                    }
                    faults += 1;
                }
                "std_msgs/msg/String" => description += 1,
                "gearbox_msgs/msg/VibrationIndicators" => {}
                other => panic!("unexpected type {other}"),
            }
        }
        assert_eq!(description, 1, "{}", b.name);
        assert_eq!(
            (accel, tacho, state, faults),
            (100, 40, 20, 1),
            "{}",
            b.name
        );
        let meta = std::fs::read_to_string(bag.join("metadata.yaml")).unwrap();
        assert!(
            meta.contains("  message_count: 167\n"),
            "{}: {meta}",
            b.name
        );
    }
}

/// The reference bag carries the `rosbag2` metadata record that rosbag2 Jazzy's MCAP reader
/// decodes (`ros2 bag play` / `ros2 bag info` read it even beside metadata.yaml).
#[test]
fn reference_bag_has_the_rosbag2_record() {
    if let Some(py) = common::python_peers() {
        common::check_rosbag2_record(&py, &reference());
    }
}
