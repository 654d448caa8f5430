//! Property tests of every input that comes from outside (proptest, fixed budget: CASES cases
//! per property, deterministic seed from proptest's default config with `failure_persistence`
//! off): the params file and `--set`, the parameter-service requests as the DDS layer decodes
//! them and as the node applies them, the CDR decoders, and the MCAP reader paths of `analyze`,
//! `replay` and `repair`. The property everywhere: no panic, no hang; what is accepted is
//! valid (no NaN or infinity in the validated parameters), what is refused carries a message.

mod common;

use std::path::Path;

use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence};

use gearbox_sim::bag::reader::bag_files;
use gearbox_sim::bag::salvage::salvage_bytes;
use gearbox_sim::bag::{cdr, BagOptions, BagReader, BagWriter, QosProfile};
use gearbox_sim::config::{ParamLayers, Params};
use gearbox_sim::msgs::{
    AccelerationBlock, DiagnosticArray, FaultState, GearboxState, Header, TachoPulses, Time,
};
use gearbox_sim::ros::params::NodeParameters;

/// Cases per property (the budget; the whole file runs in a few seconds).
const CASES: u32 = 256;

fn config() -> Config {
    Config {
        cases: CASES,
        failure_persistence: Some(Box::new(FileFailurePersistence::Off)),
        ..Config::default()
    }
}

/// Keys the generators pick from: real keys (each of the file's sections), nested sensor
/// keys, and names that are not keys.
const KEYS: &[&str] = &[
    "speed_rpm",
    "load_torque_nm",
    "wear_cycles",
    "wear_limit_thickness_fraction",
    "pinion_teeth",
    "wheel_teeth",
    "normal_module_mm",
    "helix_angle_deg",
    "face_width_mm",
    "youngs_modulus_gpa",
    "poisson_ratio",
    "mesh_slices",
    "profile_points",
    "time_step_s",
    "record",
    "wear_rate",
    "gear_accuracy_grade",
    "pinion_runout_um",
    "sensors.housing_x.sensitivity_mv_per_g",
    "sensors.housing_x.adc_bits",
    "sensors",
    "no_such_key",
    "",
    "speed_rpm.x",
];

/// Values as text: numbers of every kind (NaN, inf, huge, negative), booleans, strings, YAML.
fn value_text() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|v| format!("{v:e}")),
        (-1e6f64..1e6).prop_map(|v| v.to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
        (0u32..100).prop_map(|v| v.to_string()),
        Just("nan".to_string()),
        Just(".inf".to_string()),
        Just("-.inf".to_string()),
        Just("true".to_string()),
        Just("[1, 2]".to_string()),
        Just("{a: 1}".to_string()),
        "[ -~]{0,12}",
    ]
}

/// Every f64 in the validated parameters is finite (their Debug text shows NaN and inf).
fn assert_finite(p: &Params) {
    let text = format!("{p:?}");
    assert!(
        !text.contains("NaN") && !text.contains("inf"),
        "accepted non-finite values: {text}"
    );
}

proptest! {
    #![proptest_config(config())]

    /// `--set KEY=VALUE` (one to three of them): accepted and valid, or refused with a message.
    #[test]
    fn set_overrides_are_valid_or_refused(
        sets in prop::collection::vec((prop::sample::select(KEYS), value_text()), 1..4),
        raw in "[ -~]{0,20}",
    ) {
        let mut layers = ParamLayers::defaults();
        let mut refused = false;
        for (k, v) in &sets {
            if let Err(e) = layers.apply_override(&format!("{k}={v}")) {
                prop_assert!(!e.to_string().is_empty());
                refused = true;
            }
        }
        if let Err(e) = layers.apply_override(&raw) {
            prop_assert!(!e.to_string().is_empty());
            refused = true;
        }
        let _ = refused;
        match layers.validate() {
            Ok(p) => assert_finite(&p),
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }

    /// A params file: random YAML built from keys and values, and random text.
    #[test]
    fn params_files_are_valid_or_refused(
        entries in prop::collection::vec((prop::sample::select(KEYS), value_text()), 0..5),
        shape in 0u8..4,
        junk in "[ -~\n\t]{0,60}",
    ) {
        let body: String = entries
            .iter()
            .map(|(k, v)| format!("    {k}: {v}\n"))
            .collect();
        let text = match shape {
            0 => format!("gearbox_sim:\n  ros__parameters:\n{body}"),
            1 => format!("/**:\n  ros__parameters:\n{body}"),
            2 => body.clone(),
            _ => junk.clone(),
        };
        let mut layers = ParamLayers::defaults();
        match layers.apply_file("fuzz.yaml", &text) {
            Err(e) => prop_assert!(e.to_string().contains("fuzz.yaml"), "{e}"),
            Ok(()) => match layers.validate() {
                Ok(p) => assert_finite(&p),
                Err(e) => prop_assert!(!e.to_string().is_empty()),
            },
        }
    }

    /// The parameter services' requests from random bytes, decoded as the DDS layer does
    /// (CDR, little-endian), then applied to the node's parameters like its service loop.
    #[test]
    fn parameter_requests_from_random_bytes(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        use byteorder::LittleEndian;
        use ros2_client::rcl_interfaces as rcl;
        let _ = cdr_encoding::from_bytes::<rcl::GetParametersRequest, LittleEndian>(&bytes);
        let _ = cdr_encoding::from_bytes::<rcl::DescribeParametersRequest, LittleEndian>(&bytes);
        let _ = cdr_encoding::from_bytes::<rcl::ListParametersRequest, LittleEndian>(&bytes);
        if let Ok((req, _)) = cdr_encoding::from_bytes::<rcl::SetParametersRequest, LittleEndian>(&bytes) {
            let mut node = node_parameters();
            for p in req.parameter {
                if let Err(e) = node.set(&p.name, p.value.into()) {
                    prop_assert!(!e.is_empty());
                }
            }
            assert_finite(node.params());
        }
    }

    /// Typed set requests with random names and values of every ROS type.
    #[test]
    fn parameter_sets_of_any_type(
        name in prop::sample::select(KEYS),
        value in parameter_value(),
    ) {
        let mut node = node_parameters();
        let before = format!("{:?}", node.params());
        match node.set(name, value) {
            Ok(_) => assert_finite(node.params()),
            Err(e) => {
                prop_assert!(!e.is_empty());
                prop_assert_eq!(before, format!("{:?}", node.params()), "a refused set changes nothing");
            }
        }
        let _ = node.get(name);
        let _ = node.describe(name);
    }

    /// The CDR decoders on random bytes and on mutated valid encodings.
    #[test]
    fn cdr_decoders_never_panic(
        bytes in prop::collection::vec(any::<u8>(), 0..300),
        flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
        cut in any::<prop::sample::Index>(),
    ) {
        decode_all(&bytes);
        let mut valid = cdr::encode(&sample_block()).expect("encodes");
        for (i, b) in &flips {
            let at = i.index(valid.len());
            valid[at] ^= b | 1;
        }
        decode_all(&valid);
        let at = cut.index(valid.len());
        decode_all(&valid[..at]);
    }

    /// The MCAP reader paths (BagReader: analyze, replay; salvage: repair) on mutated,
    /// truncated and random files.
    #[test]
    fn mcap_readers_on_damaged_files(
        flips in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..8),
        cut in any::<prop::sample::Index>(),
        random in prop::collection::vec(any::<u8>(), 0..64),
        mode in 0u8..3,
    ) {
        let original = reference_bag();
        let mut bytes = original.to_vec();
        match mode {
            0 => for (i, b) in &flips {
                let at = i.index(bytes.len());
                bytes[at] ^= b | 1;
            },
            1 => bytes.truncate(cut.index(bytes.len())),
            _ => {
                bytes.truncate(8);
                bytes.extend_from_slice(&random);
            }
        }
        let path = scratch_file();
        std::fs::write(&path, &bytes).expect("writes");
        if let Ok(s) = salvage_bytes(&path, &bytes) {
            prop_assert!(s.messages.len() <= REFERENCE_MESSAGES as usize);
        }
        if let Ok(r) = BagReader::open(&path) {
            let mut n = 0;
            for m in r {
                match m {
                    Ok(m) => { let _ = m.decode::<AccelerationBlock>(); }
                    Err(e) => { prop_assert!(!e.to_string().is_empty()); break; }
                }
                n += 1;
                prop_assert!(n <= REFERENCE_MESSAGES, "more messages than written");
            }
        }
        let _ = gearbox_sim::bag::reader::topics(&path);
        let _ = std::fs::remove_file(&path);
    }
}

fn parameter_value() -> impl Strategy<Value = ros2_client::ParameterValue> {
    use ros2_client::ParameterValue as V;
    prop_oneof![
        Just(V::NotSet),
        any::<bool>().prop_map(V::Boolean),
        any::<i64>().prop_map(V::Integer),
        any::<f64>().prop_map(V::Double),
        (-1e4f64..1e4).prop_map(V::Double),
        "[ -~]{0,12}".prop_map(V::String),
        prop::collection::vec(any::<u8>(), 0..4).prop_map(V::ByteArray),
        prop::collection::vec(any::<f64>(), 0..4).prop_map(V::DoubleArray),
        prop::collection::vec("[a-z]{0,4}", 0..3).prop_map(V::StringArray),
    ]
}

fn node_parameters() -> NodeParameters {
    let layers = ParamLayers::defaults();
    let params = layers.validate().expect("defaults validate");
    NodeParameters::new(layers, params)
}

fn sample_block() -> AccelerationBlock {
    AccelerationBlock {
        header: Header {
            stamp: Time::from_nanos(1_234_567_890),
            frame_id: "pinion".into(),
        },
        sensor_id: "housing_x".into(),
        sample_rate: 51_200.0,
        first_sample_index: 42,
        unit: "m/s^2".into(),
        sensitivity: 0.01,
        samples: (0..16).map(|k| k as f32).collect(),
    }
}

fn decode_all(bytes: &[u8]) {
    let _ = cdr::decode::<AccelerationBlock>(bytes);
    let _ = cdr::decode::<TachoPulses>(bytes);
    let _ = cdr::decode::<GearboxState>(bytes);
    let _ = cdr::decode::<FaultState>(bytes);
    let _ = cdr::decode::<DiagnosticArray>(bytes);
}

const REFERENCE_MESSAGES: u64 = 60;

/// A small finished bag (60 blocks in several zstd chunks), made once.
fn reference_bag() -> &'static [u8] {
    static BAG: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    BAG.get_or_init(|| {
        let dir = common::scratch_dir("gearbox-props").join("reference");
        let _ = std::fs::remove_dir_all(&dir);
        let options = BagOptions {
            chunk_size: 2_000,
            ..BagOptions::default()
        };
        let mut w = BagWriter::create(&dir, options).expect("creates");
        let id = w
            .add_topic::<AccelerationBlock>("/gearbox/accel", QosProfile::sensor_data())
            .expect("topic");
        for i in 0..REFERENCE_MESSAGES {
            let t = 1_000_000_000 + i * 1_000_000;
            w.write(id, t, t, &sample_block()).expect("writes");
        }
        w.finish().expect("finishes");
        let file = bag_files(&dir).expect("files")[0].clone();
        let bytes = std::fs::read(&file).expect("reads");
        let _ = std::fs::remove_dir_all(&dir);
        bytes
    })
}

/// This thread's scratch MCAP file.
fn scratch_file() -> std::path::PathBuf {
    let dir = common::scratch_dir("gearbox-props-scratch");
    let name = format!("{:?}.mcap", std::thread::current().id())
        .replace(|c: char| !c.is_ascii_alphanumeric() && c != '.', "_");
    dir.join(Path::new(&name))
}
