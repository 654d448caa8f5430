//! Parameters: raw serde structs in parameter-file units (mm, µm, deg, rpm), then
//! [`RawParams::validate`] into checked SI [`Params`].
//!
//! **Direction of the cut.** config is the edge that builds the core's parameters:
//! config → gear / dynamics / sensor, never the other way. The SI structs belong to the core
//! modules that use them ([`crate::gear::GearPairParams`], [`crate::gear::MeshParams`],
//! [`crate::dynamics::BearingParams`], [`crate::dynamics::GearboxParams`],
//! [`crate::sensor::piezo::PiezoConfig`], …); this module parses, layers and validates the
//! text, builds those structs, and maps the core's typed errors
//! ([`crate::gear::GeometryError`]) to its key names. Nothing under `gear/`, `dynamics/`,
//! `sensor/` or `analysis/` imports it. [`Params::mesh_params`] and
//! [`Params::gearbox_params`] hand the core what it is built from.
//!
//! Layering: the built-in `params/default.yaml` (compiled in), then an optional user file in
//! the same ROS 2 form (it only needs the keys it changes), then `name=value` overrides. Every
//! value keeps the name of the source that set it, so an error names the file, the key, the
//! value and the reason. ROS parameter updates (the node's parameter services) go through
//! [`ParamLayers::set_value`] and the same validation.
//!
//! This module parses text; it never touches the file system (the CLI reads files). Its rooms:
//! this file (the raw structs as written and the SI [`Params`] they become), `layers`
//! ([`ParamLayers`], [`load`]: defaults, files and overrides with their sources) and `validate`
//! ([`RawParams::validate_with_sources`]: one validator per section).

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::ops::{Bound, RangeBounds, RangeInclusive};

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::dynamics::bearing::{BearingDefect, BearingSet, DefectKind};
use crate::dynamics::model::{GearboxParams, MeshDampingModel};
use crate::dynamics::simulator::CageSlip;
use crate::error::ConfigError;
use crate::gear::fault::{FaultError, ToothFault};
use crate::gear::geometry::{GearGeometry, GeometryError, Member};
use crate::gear::mesh::MeshParams;
use crate::gear::teeth::{GearFaults, GearSide};

// The core's parameter structs, re-exported for the edges that name them through `config`.
pub use crate::dynamics::bearing::BearingParams;
pub use crate::dynamics::model::DynamicsParams;
pub use crate::gear::friction::FrictionParams;
pub use crate::gear::geometry::GearPairParams;
pub use crate::gear::material::Material;
pub use crate::gear::mesh::{MeshDiscretisation, Operating};
pub use crate::gear::wear::WearParams;

/// The text of `params/default.yaml`, compiled in: the single home of every default value.
pub const DEFAULT_PARAMS_YAML: &str = include_str!("../../params/default.yaml");
/// The name the defaults are reported under in error messages.
pub const DEFAULT_PARAMS_NAME: &str = "params/default.yaml";
/// The ROS 2 node name whose `ros__parameters` a params file provides.
pub const NODE_NAME: &str = "gearbox_sim";

/// Parameters exactly as written in a params file: units in the names, no checks yet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawParams {
    pub pinion_teeth: u32,
    pub wheel_teeth: u32,
    pub normal_module_mm: f64,
    pub normal_pressure_angle_deg: f64,
    pub helix_angle_deg: f64,
    pub face_width_mm: f64,
    pub addendum_coefficient: f64,
    pub dedendum_coefficient: f64,
    pub pinion_profile_shift: f64,
    pub wheel_profile_shift: f64,
    pub youngs_modulus_gpa: f64,
    pub poisson_ratio: f64,
    pub density_kg_per_m3: f64,
    pub pinion_bore_radius_mm: f64,
    pub wheel_bore_radius_mm: f64,
    pub load_torque_nm: f64,
    pub wear_coefficient_m2_per_n: f64,
    pub wear_steps: u32,
    pub wear_load_torque_nm: f64,
    pub wear_limit_thickness_fraction: f64,
    pub surface_roughness_um: f64,
    pub lubricant_viscosity_pa_s: f64,
    pub friction_min_sliding_speed_m_per_s: f64,
    pub friction_mu_max: f64,
    pub mesh_slices: u32,
    pub profile_points: u32,
    pub mesh_table_points: u32,
    pub speed_rpm: f64,
    pub wear_cycles: f64,
    pub bearing1_to_pinion_mm: f64,
    pub bearing2_to_pinion_mm: f64,
    pub bearing3_to_wheel_mm: f64,
    pub bearing4_to_wheel_mm: f64,
    pub pinion_bearing_rollers: u32,
    pub wheel_bearing_rollers: u32,
    pub pinion_bearing_contact_angle_deg: f64,
    pub wheel_bearing_contact_angle_deg: f64,
    pub pinion_bearing_roller_length_mm: f64,
    pub wheel_bearing_roller_length_mm: f64,
    pub pinion_bearing_roller_diameter_mm: f64,
    pub wheel_bearing_roller_diameter_mm: f64,
    pub pinion_bearing_pitch_radius_mm: f64,
    pub wheel_bearing_pitch_radius_mm: f64,
    pub pinion_bearing_clearance_um: f64,
    pub wheel_bearing_clearance_um: f64,
    pub pinion_bearing_node_mass_kg: f64,
    pub wheel_bearing_node_mass_kg: f64,
    pub mesh_damping_ratio: f64,
    pub mesh_damping_model: String,
    pub shaft_damping_ratio: f64,
    pub bearing_damping_ratio: f64,
    pub backlash_half_width_um: f64,
    pub static_te_amplitude_um: f64,
    pub speed_regulation_time_constant_s: f64,
    pub steps_per_mesh_period: u32,
    pub max_step_us: f64,
    pub sample_rate_hz: f64,
    pub steps_per_sample: u32,
    pub block_samples: u32,
    pub tacho_pulses_per_rev: u32,
    pub sensors: BTreeMap<String, RawSensor>,
    pub realtime_factor: f64,
    pub lookahead_s: f64,
    pub speed_ramp_rpm_per_s: f64,
    pub wear_rate: f64,
    pub end_of_life: String,
    pub indicator_rate_hz: f64,
    pub indicator_window_samples: u32,
    pub foxglove_port: u32,
    pub foxglove_address: String,
    pub sensor_reliability: String,
    pub record: bool,
    pub record_dir: String,
    pub record_compression: String,
    pub record_split_size_mb: f64,
    pub record_split_duration_s: f64,
    pub gear_accuracy_grade: u32,
    pub manufacturing_seed: u64,
    pub pinion_runout_um: f64,
    pub wheel_runout_um: f64,
    pub pinion_crack_depth_mm: f64,
    pub pinion_crack_length_mm: f64,
    pub pinion_crack_tooth: u32,
    pub pinion_spall_length_mm: f64,
    pub pinion_spall_width_mm: f64,
    pub pinion_spall_depth_um: f64,
    pub pinion_spall_tooth: u32,
    pub pinion_chip_depth_mm: f64,
    pub pinion_chip_tooth: u32,
    pub wheel_crack_depth_mm: f64,
    pub wheel_crack_length_mm: f64,
    pub wheel_crack_tooth: u32,
    pub wheel_spall_length_mm: f64,
    pub wheel_spall_width_mm: f64,
    pub wheel_spall_depth_um: f64,
    pub wheel_spall_tooth: u32,
    pub wheel_chip_depth_mm: f64,
    pub wheel_chip_tooth: u32,
    pub bearing1_outer_race_defect_mm: f64,
    pub bearing1_inner_race_defect_mm: f64,
    pub bearing1_roller_defect_mm: f64,
    pub bearing2_outer_race_defect_mm: f64,
    pub bearing2_inner_race_defect_mm: f64,
    pub bearing2_roller_defect_mm: f64,
    pub bearing3_outer_race_defect_mm: f64,
    pub bearing3_inner_race_defect_mm: f64,
    pub bearing3_roller_defect_mm: f64,
    pub bearing4_outer_race_defect_mm: f64,
    pub bearing4_inner_race_defect_mm: f64,
    pub bearing4_roller_defect_mm: f64,
    pub bearing_defect_depth_mm: f64,
    pub bearing_cage_slip_percent: f64,
}

/// One accelerometer as written in a params file (`sensors: NAME: {…}`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSensor {
    /// `bearing1` … `bearing4` (housings), `pinion` or `wheel`.
    pub location: String,
    /// `x`, `y` or `z`.
    pub direction: String,
    pub sensitivity_mv_per_g: f64,
    pub resonance_frequency_hz: f64,
    pub resonance_q: f64,
    pub high_pass_corner_hz: f64,
    pub full_scale_g: f64,
    pub adc_bits: u32,
    pub noise_density_ug_per_sqrt_hz: f64,
    pub seed: u64,
}

/// Standard gravity, m/s² (for g-based sensor data).
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// One virtual accelerometer: where it sits and its chain.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorSpec {
    /// Sensor name (topic `accel/<name>`).
    pub name: String,
    /// Location as written (`bearing1`, …, `pinion`, `wheel`): the message's frame_id.
    pub location: String,
    /// The DOF whose acceleration it reads.
    pub dof: crate::dynamics::dof::Dof,
    /// Its chain (SI).
    pub piezo: crate::sensor::piezo::PiezoConfig,
}

/// Telemetry output settings.
#[derive(Debug, Clone, PartialEq)]
pub struct TelemetryParams {
    /// Output sample rate of the accelerometers, Hz.
    pub sample_rate: f64,
    /// Model steps per output sample (at least; fewer model steps than the dynamics' own step
    /// needs are never taken), dimensionless.
    pub steps_per_sample: usize,
    /// Samples per AccelerationBlock message.
    pub block_samples: usize,
    /// Tachometer pulses per shaft revolution.
    pub tacho_pulses_per_rev: u32,
    /// The accelerometers, in name order.
    pub sensors: Vec<SensorSpec>,
}

/// What the node does when accelerated ageing (`wear_rate`) wears a gear to its limit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EndOfLife {
    /// Publish the block at the limit, finalise the recording and exit 0.
    Stop,
    /// Keep publishing with the gear at its limit (the wear level stays there).
    Hold,
}

/// Chunk compression of a bag (`record_compression`; the bag writer's own setting, which
/// `crate::bag` re-exports as `bag::Compression`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Compression {
    /// zstd (rosbag2's and the MCAP CLI's default).
    #[default]
    Zstd,
    /// LZ4 frames: faster, larger.
    Lz4,
    /// Uncompressed chunks.
    None,
}

/// Settings of the real-time node (`gearbox-sim run`): pacing, live operating point, recording.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeParams {
    /// Simulated seconds per wall-clock second; 0 = as fast as possible.
    pub realtime_factor: f64,
    /// How far the simulation may run ahead of the wall clock, simulated s (the publish queue,
    /// rounded up to whole blocks): what absorbs a stretch in which the simulation thread gets
    /// less than real time's share of a core, and how late a live change shows in the stream.
    pub lookahead_s: f64,
    /// Rate at which the pinion speed follows its set point, rad/s².
    pub speed_ramp: f64,
    /// Wear cycles N_s added per simulated mesh cycle, dimensionless (0 = constant wear).
    pub wear_rate: f64,
    /// What happens when the ageing reaches the wear limit.
    pub end_of_life: EndOfLife,
    /// Windows per second of the `accel/<sensor>/indicators` topics, Hz (0 = none).
    pub indicator_rate_hz: f64,
    /// Samples per indicator window.
    pub indicator_window_samples: usize,
    /// Where the live Foxglove view listens (`foxglove_address`:`foxglove_port`); `None` when
    /// `foxglove_port` is 0 (off).
    pub foxglove: Option<std::net::SocketAddr>,
    /// Reliable (true) or best-effort (false) sensor, tacho and state publishers.
    pub sensor_reliable: bool,
    /// Record what is published.
    pub record: bool,
    /// Directory the recordings go into.
    pub record_dir: String,
    /// Chunk compression of the recordings.
    pub record_compression: Compression,
    /// Split the recording into a new file at this size, bytes.
    pub record_split_size: Option<u64>,
    /// Split the recording into a new file after this much bag time, s.
    pub record_split_duration: Option<f64>,
}

/// Validated parameters, all SI: the core's parameter structs by section, plus the edges'
/// settings (`telemetry`, `node`).
///
/// The gear geometry is derived from `gear` once, when the parameters are validated, and
/// carried: [`Self::mesh_params`] and [`Self::gearbox_params`] hand it to the core. The other
/// sections may be changed after validation (the node changes `operating`); `gear` may not —
/// change it through [`ParamLayers`] (or [`load`]) so that it is checked again.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    pub gear: GearPairParams,
    pub material: Material,
    pub wear: WearParams,
    pub friction: FrictionParams,
    pub mesh: MeshDiscretisation,
    pub operating: Operating,
    pub dynamics: DynamicsParams,
    pub telemetry: TelemetryParams,
    pub node: NodeParams,
    /// Faults: manufacturing errors, localized tooth faults, bearing defects (ground truth).
    pub faults: FaultParams,
    /// Derived from `gear` by the validation.
    geometry: GearGeometry,
}

/// The faults of the gearbox (validated, SI).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FaultParams {
    /// What makes the teeth differ: accuracy grade, seed, run-outs, tooth faults.
    pub gear: GearFaults,
    /// Bearing spalls; an outer-race spall sits at the centre of its bearing's load zone
    /// ([`crate::dynamics::GearboxModel::load_zone_angle`], set when the simulation is built),
    /// an inner-race spall at angle 0 of the inner ring, a roller spall on roller 0.
    pub bearings: Vec<BearingDefect>,
    /// The cage slip of the bearings with a defect.
    pub slip: CageSlip,
}

impl FaultParams {
    /// Whether there is no fault at all (perfect gears, healthy bearings).
    pub fn is_none(&self) -> bool {
        self.gear.is_uniform() && self.bearings.is_empty()
    }
}

impl Params {
    /// The checked gear geometry of `gear`.
    pub fn geometry(&self) -> &GearGeometry {
        self.assert_gear_unchanged();
        &self.geometry
    }

    /// What [`crate::gear::mesh::MeshModel::new`] is built from.
    pub fn mesh_params(&self) -> MeshParams {
        MeshParams {
            geometry: self.geometry().clone(),
            material: self.material,
            wear: self.wear,
            friction: self.friction,
            discretisation: self.mesh,
            operating: self.operating,
        }
    }

    /// What [`crate::dynamics::GearboxModel::new`] and [`crate::dynamics::Simulation::new`]
    /// are built from.
    pub fn gearbox_params(&self) -> GearboxParams {
        GearboxParams {
            geometry: self.geometry().clone(),
            material: self.material,
            operating: self.operating,
            dynamics: self.dynamics,
        }
    }

    fn assert_gear_unchanged(&self) {
        assert!(
            self.geometry.params == self.gear,
            "Params::gear was changed after validation; set gear parameters through ParamLayers"
        );
    }
}

/// rpm → rad/s.
pub fn rpm_to_rad_per_s(rpm: f64) -> f64 {
    rpm * 2.0 * PI / 60.0
}

/// rad/s → rpm.
pub fn rad_per_s_to_rpm(w: f64) -> f64 {
    w * 60.0 / (2.0 * PI)
}

/// Degrees → rad.
const DEG: f64 = PI / 180.0;
/// mm → m.
const MM: f64 = 1e-3;
/// µm → m.
const UM: f64 = 1e-6;

mod layers;
mod validate;

// For the edges that read YAML of their own (fleet files, dataset matrices).
#[cfg(any(feature = "ros", feature = "dataset"))]
pub(crate) use layers::yaml_message;
pub use layers::{load, ParamLayers};

fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => format!("\"{s}\""),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate() {
        // The study preset is the defaults' model (perfect gears, healthy bearings).
        let study = load(
            Some(("study.yaml", include_str!("../../params/study.yaml"))),
            &[],
        )
        .unwrap();
        assert!(study.faults.is_none());
        assert_eq!(study.mesh_params(), load(None, &[]).unwrap().mesh_params());
        // The industrial preset: ISO 1328-1 class 6, pitch deviations within its tolerances.
        let ind = load(
            Some((
                "industrial.yaml",
                include_str!("../../params/industrial.yaml"),
            )),
            &[],
        )
        .unwrap();
        assert_eq!(ind.faults.gear.accuracy_grade, 6);
        let m = ind.faults.gear.manufacturing(ind.geometry()).unwrap();
        for p in &m.pitch {
            let single = p.single.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            assert!(single > 0.0 && single <= p.single_tolerance * (1.0 + 1e-12));
        }
    }

    #[test]
    fn fault_keys_are_checked_with_their_names() {
        for (set, key) in [
            ("pinion_crack_tooth=24", "pinion_crack_tooth"),
            ("wheel_spall_tooth=48", "wheel_spall_tooth"),
            ("pinion_spall_length_mm=-1", "pinion_spall_length_mm"),
            ("gear_accuracy_grade=12", "gear_accuracy_grade"),
            ("bearing_cage_slip_percent=9", "bearing_cage_slip_percent"),
        ] {
            let e = load(None, &[set.to_string()]).unwrap_err().to_string();
            assert!(e.contains(key), "{set}: {e}");
        }
        // A spall wider than the 25 mm face is refused under its width key.
        let e = load(
            None,
            &[
                "pinion_spall_length_mm=2".into(),
                "pinion_spall_width_mm=30".into(),
            ],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("pinion_spall_width_mm"), "{e}");
        // A crack past half the root thickness (model limit) is refused under its depth key.
        let e = load(None, &["pinion_crack_depth_mm=5".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("pinion_crack_depth_mm"), "{e}");
        // A valid set of every kind validates and is listed.
        let p = load(
            None,
            &[
                "pinion_crack_depth_mm=1.0".into(),
                "pinion_crack_tooth=7".into(),
                "wheel_chip_depth_mm=0.3".into(),
                "bearing1_outer_race_defect_mm=1.0".into(),
                "bearing3_roller_defect_mm=1.0".into(),
            ],
        )
        .unwrap();
        assert_eq!(p.faults.gear.teeth.len(), 2);
        assert_eq!(p.faults.gear.teeth[0].1, 7);
        assert_eq!(p.faults.bearings.len(), 2);
        assert_eq!(p.faults.bearings[1].bearing, 2);
    }

    #[test]
    fn defaults_validate() {
        let p = load(None, &[]).unwrap();
        assert_eq!(p.gear.z1, 24);
        assert!((p.gear.normal_module - 2e-3).abs() < 1e-15);
        assert!((p.operating.pinion_speed - 5818.0 * 2.0 * PI / 60.0).abs() < 1e-9);
        assert_eq!(p.dynamics.bearings[0].rollers, 15);
        assert_eq!(p.dynamics.bearings[1].rollers, 17);
        assert!((p.dynamics.bearings[0].clearance + 2e-6).abs() < 1e-18);
        assert!((p.dynamics.spans[2] - 0.045).abs() < 1e-15);
    }

    #[test]
    fn core_fixtures_are_the_defaults() {
        // The core's unit tests build their parameters without config (gear::fixtures,
        // dynamics::fixtures); they must be the values of params/default.yaml, bit for bit.
        let p = load(None, &[]).unwrap();
        assert_eq!(p.gear, crate::gear::fixtures::gear_pair());
        assert_eq!(p.mesh_params(), crate::gear::fixtures::mesh_params());
        assert_eq!(
            p.gearbox_params(),
            crate::dynamics::fixtures::gearbox_params()
        );
        assert_eq!(p.geometry(), &crate::gear::fixtures::geometry());
    }

    #[test]
    #[should_panic(expected = "Params::gear was changed after validation")]
    fn changing_the_gear_after_validation_is_refused() {
        let mut p = load(None, &[]).unwrap();
        p.gear.face_width *= 2.0;
        let _ = p.mesh_params();
    }

    #[test]
    fn dynamics_errors_name_the_key() {
        let e = load(None, &["pinion_bearing_rollers=2".into()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("pinion_bearing_rollers") && e.contains("[6, 32]"),
            "{e}"
        );
        let e = load(None, &["mesh_damping_ratio=-0.1".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("mesh_damping_ratio"), "{e}");
        let e = load(None, &["steps_per_mesh_period=4".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("steps_per_mesh_period"), "{e}");
    }

    /// Reference: gear::life's test of the default pair's limit (6.53e8 by bisection of the
    /// wear evolution, 6.84e8 by hand at the pinion's first point of contact).
    #[test]
    fn wear_beyond_the_limit_is_refused_with_the_limit() {
        let e = load(None, &["wear_cycles=1.5e9".into()]).unwrap_err();
        let ConfigError::OutOfRange { key, reason, .. } = &e else {
            panic!("{e}");
        };
        assert_eq!(key, "wear_cycles");
        let text = e.to_string();
        assert!(text.contains("for this pair at 198 N·m"), "{text}");
        assert!(text.contains("pinion worn to"), "{text}");
        let limit: f64 = reason
            .split("N_s ≤ ")
            .nth(1)
            .and_then(|r| r.split_whitespace().next())
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{reason}"));
        assert!((limit / 6.535e8 - 1.0).abs() < 0.01, "{limit}");
        // Below the limit it validates; at the limit's load the memo answers the same.
        assert!(load(None, &["wear_cycles=6e8".into()]).is_ok());
        assert!(load(None, &["wear_cycles=7e8".into()]).is_err());
        // 1e9 leaves 24 % of the pinion's section at its first point of contact: refused at
        // the default fraction 0.5, accepted at 0.2 (limit ≈ 0.8/0.5 × 6.5e8 ≈ 1.05e9), where
        // 1.5e9 (negative TVMS before) is still refused.
        assert!(load(None, &["wear_cycles=1e9".into()]).is_err());
        let at = |n: &str| {
            load(
                None,
                &[
                    "wear_limit_thickness_fraction=0.2".into(),
                    format!("wear_cycles={n}"),
                ],
            )
        };
        assert!(at("1e9").is_ok());
        let e = at("1.5e9").unwrap_err().to_string();
        assert!(e.contains("N_s ≤ 1.0"), "{e}");
        // A lighter wear load moves the limit up in proportion (Archard: depth ∝ load).
        assert!(load(
            None,
            &["wear_load_torque_nm=99".into(), "wear_cycles=1.2e9".into()]
        )
        .is_ok());
    }

    #[test]
    fn override_and_integer_for_double() {
        let p = load(None, &["speed_rpm=1500".into(), "wear_cycles=1e8".into()]).unwrap();
        assert!((p.operating.pinion_speed - 1500.0 * 2.0 * PI / 60.0).abs() < 1e-9);
        assert_eq!(p.operating.wear_cycles, 1e8);
    }

    #[test]
    fn errors_name_source_key_value() {
        let e = load(None, &["face_width_mm=-3".into()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("face_width_mm") && e.contains("-3") && e.contains("--set"),
            "{e}"
        );
        let e = load(None, &["face_widht_mm=3".into()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("unknown parameter `face_widht_mm`") && e.contains("face_width_mm"),
            "{e}"
        );
        let e = load(None, &["pinion_teeth=24.5".into()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("pinion_teeth") && e.contains("24.5") && e.contains("wrong type"),
            "{e}"
        );
        let e = load(None, &["speed_rpm=fast".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("speed_rpm") && e.contains("fast"), "{e}");
        let e = load(None, &["speed_rpm=.nan".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("speed_rpm") && e.contains("non-finite"), "{e}");
        let e = load(None, &["speed_rpm".into()]).unwrap_err().to_string();
        assert!(e.contains("name=value"), "{e}");
    }

    #[test]
    fn file_errors_name_the_file() {
        let text = "gearbox_sim:\n  ros__parameters:\n    helix_angle_deg: .inf\n";
        let e = load(Some(("my.yaml", text)), &[]).unwrap_err().to_string();
        assert!(
            e.starts_with("my.yaml") && e.contains("helix_angle_deg"),
            "{e}"
        );
        let text = "gearbox_sim:\n  ros__parameters:\n    helix_angle_deg: [1, 2\n";
        let e = load(Some(("my.yaml", text)), &[]).unwrap_err().to_string();
        assert!(e.starts_with("my.yaml: YAML syntax error"), "{e}");
        let text = "other_node:\n  x: 1\nthird: 2\n";
        let e = load(Some(("my.yaml", text)), &[]).unwrap_err().to_string();
        assert!(e.contains("no `gearbox_sim:`"), "{e}");
        let text = "/**:\n  ros__parameters:\n    face_width_mm: 30\n";
        let p = load(Some(("my.yaml", text)), &[]).unwrap();
        assert!((p.gear.face_width - 0.030).abs() < 1e-15);
    }

    #[test]
    fn impossible_geometry_is_refused() {
        // 10 teeth at 20° cut with a standard rack undercut (z_min = 17 for a spur gear;
        // ~15.3 for the 15° helix).
        let e = load(None, &["pinion_teeth=10".into()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("impossible geometry") && e.contains("undercut"),
            "{e}"
        );
        let e = load(
            None,
            &[
                "wheel_bearing_roller_diameter_mm=50".into(),
                "wheel_bearing_pitch_radius_mm=40".into(),
            ],
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("impossible geometry") && e.contains("wheel_bearing_roller_diameter_mm"),
            "{e}"
        );
        let e = load(None, &["dedendum_coefficient=1.0".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("impossible geometry"), "{e}");
    }

    #[test]
    fn range_messages_write_the_interval_out() {
        let msg = |set: &str| load(None, &[set.into()]).unwrap_err().to_string();
        for (set, expect) in [
            (
                "speed_rpm=0.5",
                "--set speed_rpm: parameter `speed_rpm` = 0.5: must be in [1, 100000]",
            ),
            (
                "helix_angle_deg=-1",
                "--set helix_angle_deg: parameter `helix_angle_deg` = -1: must be in [0, 45]",
            ),
            (
                "poisson_ratio=0.5",
                "--set poisson_ratio: parameter `poisson_ratio` = 0.5: must be in [0, 0.5)",
            ),
            (
                "pinion_bore_radius_mm=0",
                "--set pinion_bore_radius_mm: parameter `pinion_bore_radius_mm` = 0: must be in (0, inf)",
            ),
            (
                "lookahead_s=0",
                "--set lookahead_s: parameter `lookahead_s` = 0: must be in (0, 10]",
            ),
            (
                "lookahead_s=11",
                "--set lookahead_s: parameter `lookahead_s` = 11: must be in (0, 10]",
            ),
            (
                "wear_steps=0",
                "--set wear_steps: parameter `wear_steps` = 0: must be an integer in [1, 1000]",
            ),
            (
                "sensors.bearing1_radial.resonance_q=0.1",
                "--set sensors.bearing1_radial.resonance_q: parameter `sensors.bearing1_radial.resonance_q` = 0.1: must be in [0.5, 1000]",
            ),
        ] {
            assert_eq!(msg(set), expect);
        }
    }

    #[test]
    fn geometry_errors_name_their_keys() {
        let e = load(None, &["pinion_teeth=10".into()])
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("--set pinion_teeth: impossible geometry (pinion_teeth, pinion_profile_shift, helix_angle_deg, normal_pressure_angle_deg)"),
            "{e}"
        );
        // Rim under the wheel's root: r_f = 47.19 mm, so a 46.5 mm bore leaves < 1 module.
        let e = load(None, &["wheel_bore_radius_mm=46.5".into()])
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "--set wheel_bore_radius_mm: impossible geometry (wheel_bore_radius_mm): bore radius \
             46.50 mm leaves less than one module of rim under the root circle (47.19 mm)"
        );
    }

    #[test]
    fn profile_shift_is_checked_by_its_rules_under_its_key() {
        // 14 teeth at β = 15° are undercut unshifted (x_min = 1 − 14 sin² α_t / (2 cos β) =
        // 0.099); x₁ = 0.2 cures it, x₁ = 0.05 does not, and the message names the shift key
        // and the rule.
        let e = load(None, &["pinion_teeth=14".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("undercut") && e.contains("x = 0 "), "{e}");
        let e = load(
            None,
            &["pinion_teeth=14".into(), "pinion_profile_shift=0.05".into()],
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("--set pinion_profile_shift: impossible geometry (pinion_profile_shift, pinion_teeth")
                && e.contains("x >= h_a* - z sin^2(alpha_t) / (2 cos beta) = 0.099"),
            "{e}"
        );
        let p = load(
            None,
            &[
                "pinion_teeth=14".into(),
                "pinion_profile_shift=0.2".into(),
                "pinion_bore_radius_mm=8".into(),
            ],
        )
        .unwrap();
        assert!(p.geometry().centre_distance > p.geometry().reference_centre_distance);
        // A pointed tip and interference name the shift and their rules.
        let e = load(
            None,
            &[
                "pinion_teeth=12".into(),
                "helix_angle_deg=0".into(),
                "pinion_profile_shift=1.2".into(),
                "pinion_bore_radius_mm=8".into(),
            ],
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("(pinion_profile_shift, addendum_coefficient)")
                && e.contains("s_an >= 0.2 m_n"),
            "{e}"
        );
        let e = load(None, &["wheel_profile_shift=-1".into()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("wheel_profile_shift") && e.contains("interference") && e.contains("rho_F"),
            "{e}"
        );
        let e = load(None, &["wheel_profile_shift=2".into()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("wheel_profile_shift") && e.contains("[-1, 1.5]"),
            "{e}"
        );
    }

    #[test]
    fn default_sensor_set_and_nested_overrides() {
        use crate::dynamics::dof::Dof;
        let p = load(None, &[]).unwrap();
        let t = &p.telemetry;
        assert_eq!(t.sensors.len(), 5);
        let dofs: Vec<Dof> = t.sensors.iter().map(|s| s.dof).collect();
        for d in [Dof::B1Y, Dof::B2Y, Dof::B3Y, Dof::B4Y, Dof::B1Z] {
            assert!(dofs.contains(&d), "{d:?}");
        }
        // 100 mV/g in V per m/s².
        assert!((t.sensors[0].piezo.sensitivity - 0.1 / STANDARD_GRAVITY).abs() < 1e-12);
        let p = load(
            None,
            &["sensors.bearing2_radial.noise_density_ug_per_sqrt_hz=10".into()],
        )
        .unwrap();
        let s = p
            .telemetry
            .sensors
            .iter()
            .find(|s| s.name == "bearing2_radial")
            .unwrap();
        assert!((s.piezo.noise_density - 10e-6 * STANDARD_GRAVITY).abs() < 1e-15);
        let e = load(None, &["sensors.bearing2_radial.location=bearing7".into()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sensors.bearing2_radial.location")
                && e.contains("bearing7")
                && e.starts_with("--set"),
            "{e}"
        );
        let e = load(None, &["sensors.bearing2_radial.resonance_q=-1".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("resonance_q") && e.contains("-1"), "{e}");
        let e = load(None, &["sensors.nope.seed=1".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown parameter `sensors.nope.seed`"), "{e}");
    }
}
