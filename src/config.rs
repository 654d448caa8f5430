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
//! This module parses text; it never touches the file system (the CLI reads files).

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::ops::{Bound, RangeBounds, RangeInclusive};

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::dynamics::bearing::{BearingDefect, BearingSet, DefectKind};
use crate::dynamics::model::GearboxParams;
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
pub const DEFAULT_PARAMS_YAML: &str = include_str!("../params/default.yaml");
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
    pub speed_ramp_rpm_per_s: f64,
    pub wear_rate: f64,
    pub end_of_life: String,
    pub indicator_rate_hz: f64,
    pub indicator_window_samples: u32,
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

/// (lo, hi]: `lo..=hi` without its lower end.
fn lo_open(r: RangeInclusive<f64>) -> (Bound<f64>, Bound<f64>) {
    (Bound::Excluded(*r.start()), Bound::Included(*r.end()))
}

/// (lo, ∞).
fn above(lo: f64) -> (Bound<f64>, Bound<f64>) {
    (Bound::Excluded(lo), Bound::Unbounded)
}

/// Checks values against their ranges and names the key, the value and the source that set
/// it in the error.
struct Check<'a> {
    sources: &'a BTreeMap<String, String>,
}

impl Check<'_> {
    /// The source that set `key` (of a nested key `a.b.c`, the source of `a`).
    fn source(&self, key: &str) -> String {
        let head = key.split('.').next().unwrap_or(key);
        self.sources
            .get(head)
            .cloned()
            .unwrap_or_else(|| DEFAULT_PARAMS_NAME.to_string())
    }

    fn err(&self, key: &str, value: impl ToString, reason: impl Into<String>) -> ConfigError {
        ConfigError::OutOfRange {
            source_name: self.source(key),
            key: key.to_string(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// A finite value inside `range`: `lo..=hi` is [lo, hi], `lo..hi` is [lo, hi),
    /// [`lo_open`] (lo, hi], [`above`] (lo, ∞). The message writes the interval out.
    fn range(&self, key: &str, v: f64, range: impl RangeBounds<f64>) -> Result<f64, ConfigError> {
        if !v.is_finite() {
            return Err(self.err(key, v, "must be a finite number"));
        }
        if range.contains(&v) {
            return Ok(v);
        }
        let lo = match range.start_bound() {
            Bound::Included(lo) => format!("[{lo}"),
            Bound::Excluded(lo) => format!("({lo}"),
            Bound::Unbounded => "(-inf".to_string(),
        };
        let hi = match range.end_bound() {
            Bound::Included(hi) => format!("{hi}]"),
            Bound::Excluded(hi) => format!("{hi})"),
            Bound::Unbounded => "inf)".to_string(),
        };
        Err(self.err(key, v, format!("must be in {lo}, {hi}")))
    }

    /// An integer inside `range`.
    fn count(&self, key: &str, v: u32, range: RangeInclusive<u32>) -> Result<u32, ConfigError> {
        if range.contains(&v) {
            Ok(v)
        } else {
            let (lo, hi) = range.into_inner();
            Err(self.err(key, v, format!("must be an integer in [{lo}, {hi}]")))
        }
    }

    /// The value of `key` as written, for a message.
    fn value_of(&self, key: &str, raw: &RawParams) -> String {
        serde_json::to_value(raw)
            .ok()
            .and_then(|v| v.get(key).map(value_text))
            .unwrap_or_default()
    }

    /// A gear pair that cannot exist, named by the keys involved.
    fn geometry(&self, e: &GeometryError) -> ConfigError {
        let keys = geometry_keys(e);
        ConfigError::Geometry {
            source_name: self.source(keys[0]),
            keys: keys.join(", "),
            reason: e.to_string(),
        }
    }
}

/// What the wear limit depends on: the mesh parameters with the operating point reduced to
/// the wear load (speed and N_s do not change the wear profile's shape).
fn wear_limit_key(p: &Params) -> MeshParams {
    let mut m = p.mesh_params();
    let torque = m.wear.load_torque.unwrap_or(m.operating.load_torque);
    m.wear.load_torque = Some(torque);
    m.operating = crate::gear::Operating {
        load_torque: torque,
        pinion_speed: 1.0,
        wear_cycles: 0.0,
    };
    m
}

/// What is known of one pair's wear limit: N_s levels checked admissible up to `ok_up_to`,
/// and the limit once a level has failed (`(N_lim, reason)`; `N_lim` = +∞ without one).
struct WearLimitMemo {
    key: MeshParams,
    ok_up_to: f64,
    limit: Option<(f64, String)>,
}

/// The last pair's [`WearLimitMemo`]: validation runs on every parameter request of the node
/// and every `--set`, and the wear evolution costs ~0.1 s (the limit's bisection ~1 s), so
/// the answer for the same gear pair, material, wear law and wear load is remembered.
static WEAR_LIMIT_MEMO: std::sync::Mutex<Option<WearLimitMemo>> = std::sync::Mutex::new(None);

/// `wear_cycles` beyond the pair's wear limit (see [`crate::gear::life`]) is refused under its
/// key, with the limit and the load named: "N_s ≤ 6.62e8 for this pair at 198 N·m".
fn check_wear_limit(c: &Check<'_>, p: &Params) -> Result<(), ConfigError> {
    use crate::gear::mesh::MeshModel;
    let n = p.operating.wear_cycles;
    if n <= 0.0 || p.wear.coefficient == 0.0 {
        return Ok(());
    }
    let key = wear_limit_key(p);
    let refuse = |reason: &str| c.err("wear_cycles", n, reason);
    let mut memo = WEAR_LIMIT_MEMO.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(m) = memo.as_ref().filter(|m| m.key == key) {
        if n <= m.ok_up_to {
            return Ok(());
        }
        if let Some((lim, reason)) = &m.limit {
            return if n <= *lim {
                Ok(())
            } else {
                Err(refuse(reason))
            };
        }
    }
    let outcome = MeshModel::new(&key).admissible_wear(n);
    let m = match memo.as_mut().filter(|m| m.key == key) {
        Some(m) => m,
        None => memo.insert(WearLimitMemo {
            key: key.clone(),
            ok_up_to: 0.0,
            limit: None,
        }),
    };
    match outcome {
        Ok(_) => {
            m.ok_up_to = m.ok_up_to.max(n);
            Ok(())
        }
        Err(e) => {
            let reason = e.to_string();
            // Without a bracketed limit, refuse beyond what is known to be admissible.
            let lim = e.limit.as_ref().map_or(m.ok_up_to, |l| l.cycles);
            m.limit = Some((lim, reason.clone()));
            Err(refuse(&reason))
        }
    }
}

/// One bearing size as written (`pinion_bearing_*` or `wheel_bearing_*`).
struct RawBearing {
    /// `pinion` or `wheel`: the keys' prefix.
    shaft: &'static str,
    rollers: u32,
    contact_angle_deg: f64,
    roller_length_mm: f64,
    roller_diameter_mm: f64,
    pitch_radius_mm: f64,
    clearance_um: f64,
    node_mass_kg: f64,
}

impl RawBearing {
    fn validate(&self, c: &Check<'_>) -> Result<BearingParams, ConfigError> {
        let key = |name: &str| format!("{}_bearing_{name}", self.shaft);
        let b = BearingParams {
            rollers: c.count(&key("rollers"), self.rollers, 6..=32)? as usize,
            contact_angle: c.range(
                &key("contact_angle_deg"),
                self.contact_angle_deg,
                5.0..=35.0,
            )? * DEG,
            roller_length: c.range(&key("roller_length_mm"), self.roller_length_mm, 1.0..=200.0)?
                * MM,
            roller_diameter: c.range(
                &key("roller_diameter_mm"),
                self.roller_diameter_mm,
                1.0..=100.0,
            )? * MM,
            pitch_radius: c.range(&key("pitch_radius_mm"), self.pitch_radius_mm, 5.0..=1000.0)?
                * MM,
            clearance: c.range(&key("clearance_um"), self.clearance_um, -50.0..=200.0)? * UM,
            node_mass: c.range(&key("node_mass_kg"), self.node_mass_kg, 0.01..=100.0)?,
        };
        if b.roller_diameter >= b.pitch_radius {
            return Err(ConfigError::Geometry {
                source_name: c.source(&key("roller_diameter_mm")),
                keys: format!("{}, {}", key("roller_diameter_mm"), key("pitch_radius_mm")),
                reason: format!(
                    "roller diameter {} mm must be below the pitch radius {} mm",
                    self.roller_diameter_mm, self.pitch_radius_mm
                ),
            });
        }
        Ok(b)
    }
}

impl RawParams {
    /// Checks every value and converts to SI. `sources` maps a key to the name of the source
    /// that set it (for messages); keys missing there are reported as the defaults file.
    pub fn validate_with_sources(
        &self,
        sources: &BTreeMap<String, String>,
    ) -> Result<Params, ConfigError> {
        let c = Check { sources };
        let gear = self.validate_gear(&c)?;
        let material = self.validate_material(&c)?;
        let wear = self.validate_wear(&c)?;
        let friction = self.validate_friction(&c)?;
        let mesh = self.validate_mesh(&c)?;
        let operating = self.validate_operating(&c)?;
        let dynamics = self.validate_dynamics(&c)?;
        let telemetry = self.validate_telemetry(&c)?;
        let node = self.validate_node(&c)?;
        let geometry = GearGeometry::new(&gear).map_err(|e| c.geometry(&e))?;
        let faults = self.validate_faults(&c, &geometry, &dynamics)?;
        let params = Params {
            gear,
            material,
            wear,
            friction,
            mesh,
            operating,
            dynamics,
            telemetry,
            node,
            faults,
            geometry,
        };
        check_wear_limit(&c, &params)?;
        Ok(params)
    }

    /// The faults: each tooth index below its gear's tooth count, each fault inside its tooth
    /// (gear::fault's checks, reported under the key of the size that breaks them), each
    /// bearing spall narrower than its bearing allows (dynamics' checks).
    fn validate_faults(
        &self,
        c: &Check<'_>,
        geo: &GearGeometry,
        dynamics: &DynamicsParams,
    ) -> Result<FaultParams, ConfigError> {
        let grade = c.count("gear_accuracy_grade", self.gear_accuracy_grade, 0..=11)? as u8;
        let runout = [
            c.range("pinion_runout_um", self.pinion_runout_um, 0.0..=1000.0)? * UM,
            c.range("wheel_runout_um", self.wheel_runout_um, 0.0..=1000.0)? * UM,
        ];
        let b = geo.face_width;
        let mut teeth = Vec::new();
        for (side, gear) in [
            (GearSide::Pinion, &geo.pinion),
            (GearSide::Wheel, &geo.wheel),
        ] {
            let g = side.name();
            let raw = |name: &str| -> (f64, u32) {
                match (g, name) {
                    ("pinion", "crack") => (self.pinion_crack_depth_mm, self.pinion_crack_tooth),
                    ("pinion", "spall") => (self.pinion_spall_length_mm, self.pinion_spall_tooth),
                    ("pinion", "chip") => (self.pinion_chip_depth_mm, self.pinion_chip_tooth),
                    ("wheel", "crack") => (self.wheel_crack_depth_mm, self.wheel_crack_tooth),
                    ("wheel", "spall") => (self.wheel_spall_length_mm, self.wheel_spall_tooth),
                    _ => (self.wheel_chip_depth_mm, self.wheel_chip_tooth),
                }
            };
            let (crack_len, spall_w, spall_d) = match side {
                GearSide::Pinion => (
                    self.pinion_crack_length_mm,
                    self.pinion_spall_width_mm,
                    self.pinion_spall_depth_um,
                ),
                GearSide::Wheel => (
                    self.wheel_crack_length_mm,
                    self.wheel_spall_width_mm,
                    self.wheel_spall_depth_um,
                ),
            };
            let z = gear.z;
            for kind in ["crack", "spall", "chip"] {
                let (size, tooth) = raw(kind);
                let size_key = match kind {
                    "crack" => format!("{g}_crack_depth_mm"),
                    "spall" => format!("{g}_spall_length_mm"),
                    _ => format!("{g}_chip_depth_mm"),
                };
                let size = c.range(&size_key, size, 0.0..=1000.0)? * MM;
                let tooth = c.count(&format!("{g}_{kind}_tooth"), tooth, 0..=z - 1)? as usize;
                let fault = match kind {
                    "crack" => {
                        let len = c.range(&format!("{g}_crack_length_mm"), crack_len, 0.0..=1e4)?;
                        let len = if len == 0.0 { b } else { len * MM };
                        ToothFault::root_crack(size, b).with_length(len)
                    }
                    "spall" => {
                        let w = c.range(&format!("{g}_spall_width_mm"), spall_w, 0.0..=1e4)? * MM;
                        let d = c.range(&format!("{g}_spall_depth_um"), spall_d, 0.0..=1e4)? * UM;
                        ToothFault::spall_at_pitch_line(gear, b, size, w).with_depth(d)
                    }
                    _ => ToothFault::chipped_tip(size, b),
                };
                if fault.is_absent() {
                    continue;
                }
                fault.validate(gear, b).map_err(|e| {
                    let key = match &e {
                        FaultError::SpallWiderThanFace { .. } => format!("{g}_spall_width_mm"),
                        FaultError::LongerThanFace { .. } if kind == "crack" => {
                            format!("{g}_crack_length_mm")
                        }
                        FaultError::SpallTooDeep { .. } => format!("{g}_spall_depth_um"),
                        _ => size_key.clone(),
                    };
                    c.err(&key, c.value_of(&key, self), e.to_string())
                })?;
                teeth.push((side, tooth, fault));
            }
        }
        let depth = c.range(
            "bearing_defect_depth_mm",
            self.bearing_defect_depth_mm,
            lo_open(0.0..=10.0),
        )? * MM;
        let slip = c.range(
            "bearing_cage_slip_percent",
            self.bearing_cage_slip_percent,
            0.0..=5.0,
        )?;
        let widths = [
            [
                self.bearing1_outer_race_defect_mm,
                self.bearing1_inner_race_defect_mm,
                self.bearing1_roller_defect_mm,
            ],
            [
                self.bearing2_outer_race_defect_mm,
                self.bearing2_inner_race_defect_mm,
                self.bearing2_roller_defect_mm,
            ],
            [
                self.bearing3_outer_race_defect_mm,
                self.bearing3_inner_race_defect_mm,
                self.bearing3_roller_defect_mm,
            ],
            [
                self.bearing4_outer_race_defect_mm,
                self.bearing4_inner_race_defect_mm,
                self.bearing4_roller_defect_mm,
            ],
        ];
        let mut bearings = Vec::new();
        for (n, w) in widths.iter().enumerate() {
            for (kind, name, &width) in [
                (DefectKind::Outer, "outer_race", &w[0]),
                (DefectKind::Inner, "inner_race", &w[1]),
                (DefectKind::Roller { index: 0 }, "roller", &w[2]),
            ] {
                let key = format!("bearing{}_{name}_defect_mm", n + 1);
                let width = c.range(&key, width, 0.0..=100.0)? * MM;
                if width == 0.0 {
                    continue;
                }
                let d = BearingDefect {
                    bearing: n,
                    kind,
                    width,
                    depth,
                    angle: 0.0,
                };
                // The bearing's own limits (a spall narrower than the roller spacing, …).
                BearingSet::new(&dynamics.bearings)
                    .with_defects(&[d])
                    .map_err(|e| c.err(&key, width / MM, e.to_string()))?;
                bearings.push(d);
            }
        }
        let gear = GearFaults {
            accuracy_grade: grade,
            manufacturing_seed: self.manufacturing_seed,
            runout,
            teeth,
        };
        // The grade's tolerances exist for this pair (ISO 1328-1's ranges of d and m_n).
        gear.manufacturing(geo)
            .map_err(|e| c.err("gear_accuracy_grade", grade, e.to_string()))?;
        Ok(FaultParams {
            gear,
            bearings,
            slip: CageSlip {
                rms: slip / 100.0,
                seed: self.manufacturing_seed,
            },
        })
    }

    /// [`Self::validate_with_sources`] with every value attributed to the defaults file.
    pub fn validate(&self) -> Result<Params, ConfigError> {
        self.validate_with_sources(&BTreeMap::new())
    }

    fn validate_gear(&self, c: &Check<'_>) -> Result<GearPairParams, ConfigError> {
        let gear = GearPairParams {
            z1: c.count("pinion_teeth", self.pinion_teeth, 8..=400)?,
            z2: c.count("wheel_teeth", self.wheel_teeth, 8..=1000)?,
            normal_module: c.range("normal_module_mm", self.normal_module_mm, 0.1..=50.0)? * MM,
            normal_pressure_angle: c.range(
                "normal_pressure_angle_deg",
                self.normal_pressure_angle_deg,
                10.0..=35.0,
            )? * DEG,
            helix_angle: c.range("helix_angle_deg", self.helix_angle_deg, 0.0..=45.0)? * DEG,
            face_width: c.range("face_width_mm", self.face_width_mm, 0.5..=1000.0)? * MM,
            addendum_coefficient: c.range(
                "addendum_coefficient",
                self.addendum_coefficient,
                0.5..=1.5,
            )?,
            dedendum_coefficient: c.range(
                "dedendum_coefficient",
                self.dedendum_coefficient,
                0.8..=1.6,
            )?,
            bore_radius_1: c.range(
                "pinion_bore_radius_mm",
                self.pinion_bore_radius_mm,
                above(0.0),
            )? * MM,
            bore_radius_2: c.range(
                "wheel_bore_radius_mm",
                self.wheel_bore_radius_mm,
                above(0.0),
            )? * MM,
            profile_shift_1: c.range(
                "pinion_profile_shift",
                self.pinion_profile_shift,
                -1.0..=1.5,
            )?,
            profile_shift_2: c.range(
                "wheel_profile_shift",
                self.wheel_profile_shift,
                -1.0..=1.5,
            )?,
        };
        if self.dedendum_coefficient <= self.addendum_coefficient {
            return Err(ConfigError::Geometry {
                source_name: c.source("dedendum_coefficient"),
                keys: "addendum_coefficient, dedendum_coefficient".into(),
                reason: format!(
                    "dedendum coefficient {} must exceed the addendum coefficient {} (no bottom clearance)",
                    self.dedendum_coefficient, self.addendum_coefficient
                ),
            });
        }
        Ok(gear)
    }

    fn validate_material(&self, c: &Check<'_>) -> Result<Material, ConfigError> {
        Ok(Material {
            youngs_modulus: c.range("youngs_modulus_gpa", self.youngs_modulus_gpa, 1.0..=1000.0)?
                * 1e9,
            poisson_ratio: c.range("poisson_ratio", self.poisson_ratio, 0.0..0.5)?,
            density: c.range("density_kg_per_m3", self.density_kg_per_m3, 100.0..=30000.0)?,
        })
    }

    fn validate_wear(&self, c: &Check<'_>) -> Result<WearParams, ConfigError> {
        let coefficient = c.range(
            "wear_coefficient_m2_per_n",
            self.wear_coefficient_m2_per_n,
            0.0..=1e-12,
        )?;
        let steps = c.count("wear_steps", self.wear_steps, 1..=1000)?;
        let torque = c.range("wear_load_torque_nm", self.wear_load_torque_nm, 0.0..=1e6)?;
        let min_thickness_fraction = c.range(
            "wear_limit_thickness_fraction",
            self.wear_limit_thickness_fraction,
            0.05..=0.95,
        )?;
        Ok(WearParams {
            coefficient,
            steps,
            // 0: the wear accrued under the operating torque.
            load_torque: (torque > 0.0).then_some(torque),
            min_thickness_fraction,
        })
    }

    fn validate_friction(&self, c: &Check<'_>) -> Result<FrictionParams, ConfigError> {
        Ok(FrictionParams {
            roughness: c.range("surface_roughness_um", self.surface_roughness_um, 0.0..1.13)? * UM,
            viscosity: c.range(
                "lubricant_viscosity_pa_s",
                self.lubricant_viscosity_pa_s,
                above(0.0),
            )?,
            min_sliding_speed: c.range(
                "friction_min_sliding_speed_m_per_s",
                self.friction_min_sliding_speed_m_per_s,
                above(0.0),
            )?,
            mu_max: c.range("friction_mu_max", self.friction_mu_max, 0.0..=1.0)?,
        })
    }

    fn validate_mesh(&self, c: &Check<'_>) -> Result<MeshDiscretisation, ConfigError> {
        Ok(MeshDiscretisation {
            slices: c.count("mesh_slices", self.mesh_slices, 1..=2000)? as usize,
            profile_points: c.count("profile_points", self.profile_points, 8..=20000)? as usize,
            table_points: c.count("mesh_table_points", self.mesh_table_points, 16..=65536)?
                as usize,
        })
    }

    fn validate_operating(&self, c: &Check<'_>) -> Result<Operating, ConfigError> {
        Ok(Operating {
            load_torque: c.range("load_torque_nm", self.load_torque_nm, lo_open(0.0..=1e6))?,
            pinion_speed: rpm_to_rad_per_s(c.range("speed_rpm", self.speed_rpm, 1.0..=1e5)?),
            wear_cycles: c.range("wear_cycles", self.wear_cycles, 0.0..=1e13)?,
        })
    }

    fn validate_dynamics(&self, c: &Check<'_>) -> Result<DynamicsParams, ConfigError> {
        let span = |key: &str, v: f64| c.range(key, v, 5.0..=2000.0).map(|v| v * MM);
        let ratio = |key: &str, v: f64| c.range(key, v, 0.0..=1.0);
        let pinion = RawBearing {
            shaft: "pinion",
            rollers: self.pinion_bearing_rollers,
            contact_angle_deg: self.pinion_bearing_contact_angle_deg,
            roller_length_mm: self.pinion_bearing_roller_length_mm,
            roller_diameter_mm: self.pinion_bearing_roller_diameter_mm,
            pitch_radius_mm: self.pinion_bearing_pitch_radius_mm,
            clearance_um: self.pinion_bearing_clearance_um,
            node_mass_kg: self.pinion_bearing_node_mass_kg,
        };
        let wheel = RawBearing {
            shaft: "wheel",
            rollers: self.wheel_bearing_rollers,
            contact_angle_deg: self.wheel_bearing_contact_angle_deg,
            roller_length_mm: self.wheel_bearing_roller_length_mm,
            roller_diameter_mm: self.wheel_bearing_roller_diameter_mm,
            pitch_radius_mm: self.wheel_bearing_pitch_radius_mm,
            clearance_um: self.wheel_bearing_clearance_um,
            node_mass_kg: self.wheel_bearing_node_mass_kg,
        };
        Ok(DynamicsParams {
            spans: [
                span("bearing1_to_pinion_mm", self.bearing1_to_pinion_mm)?,
                span("bearing2_to_pinion_mm", self.bearing2_to_pinion_mm)?,
                span("bearing3_to_wheel_mm", self.bearing3_to_wheel_mm)?,
                span("bearing4_to_wheel_mm", self.bearing4_to_wheel_mm)?,
            ],
            bearings: [pinion.validate(c)?, wheel.validate(c)?],
            mesh_damping_ratio: ratio("mesh_damping_ratio", self.mesh_damping_ratio)?,
            shaft_damping_ratio: ratio("shaft_damping_ratio", self.shaft_damping_ratio)?,
            bearing_damping_ratio: ratio("bearing_damping_ratio", self.bearing_damping_ratio)?,
            backlash_half_width: c.range(
                "backlash_half_width_um",
                self.backlash_half_width_um,
                0.0..=1000.0,
            )? * UM,
            static_te_amplitude: c.range(
                "static_te_amplitude_um",
                self.static_te_amplitude_um,
                0.0..=100.0,
            )? * UM,
            speed_regulation_time_constant: c.range(
                "speed_regulation_time_constant_s",
                self.speed_regulation_time_constant_s,
                1e-4..=100.0,
            )?,
            steps_per_mesh_period: c.count(
                "steps_per_mesh_period",
                self.steps_per_mesh_period,
                8..=100_000,
            )?,
            max_step: UM * c.range("max_step_us", self.max_step_us, 0.01..=1000.0)?,
        })
    }

    fn validate_telemetry(&self, c: &Check<'_>) -> Result<TelemetryParams, ConfigError> {
        let fs = c.range("sample_rate_hz", self.sample_rate_hz, 1000.0..=1e6)?;
        let steps = c.count("steps_per_sample", self.steps_per_sample, 2..=64)? as usize;
        let block = c.count("block_samples", self.block_samples, 16..=1 << 20)? as usize;
        let ppr = c.count(
            "tacho_pulses_per_rev",
            self.tacho_pulses_per_rev,
            1..=10_000,
        )?;
        let sensors = self
            .sensors
            .iter()
            .map(|(name, raw)| raw.validate(c, name, fs))
            .collect::<Result<_, _>>()?;
        Ok(TelemetryParams {
            sample_rate: fs,
            steps_per_sample: steps,
            block_samples: block,
            tacho_pulses_per_rev: ppr,
            sensors,
        })
    }

    fn validate_node(&self, c: &Check<'_>) -> Result<NodeParams, ConfigError> {
        let sensor_reliable = match self.sensor_reliability.as_str() {
            "reliable" => true,
            "best_effort" => false,
            other => {
                return Err(c.err(
                    "sensor_reliability",
                    format!("\"{other}\""),
                    "must be \"reliable\" or \"best_effort\"",
                ))
            }
        };
        let end_of_life = match self.end_of_life.as_str() {
            "stop" => EndOfLife::Stop,
            "hold" => EndOfLife::Hold,
            other => {
                return Err(c.err(
                    "end_of_life",
                    format!("\"{other}\""),
                    "must be \"stop\" or \"hold\"",
                ))
            }
        };
        let block_rate = self.sample_rate_hz / self.block_samples.max(1) as f64;
        let indicator_rate_hz = c.range(
            "indicator_rate_hz",
            self.indicator_rate_hz,
            0.0..=block_rate,
        )?;
        let indicator_window_samples = c.count(
            "indicator_window_samples",
            self.indicator_window_samples,
            64..=1 << 22,
        )? as usize;
        let record_compression = match self.record_compression.as_str() {
            "zstd" => Compression::Zstd,
            "lz4" => Compression::Lz4,
            "none" => Compression::None,
            other => {
                return Err(c.err(
                    "record_compression",
                    format!("\"{other}\""),
                    "must be \"zstd\", \"lz4\" or \"none\"",
                ))
            }
        };
        if self.record_dir.trim().is_empty() {
            return Err(c.err("record_dir", "\"\"", "must name a directory"));
        }
        let split_mb = c.range("record_split_size_mb", self.record_split_size_mb, 0.0..=1e7)?;
        let split_s = c.range(
            "record_split_duration_s",
            self.record_split_duration_s,
            0.0..=1e7,
        )?;
        Ok(NodeParams {
            realtime_factor: c.range("realtime_factor", self.realtime_factor, 0.0..=1000.0)?,
            speed_ramp: rpm_to_rad_per_s(c.range(
                "speed_ramp_rpm_per_s",
                self.speed_ramp_rpm_per_s,
                lo_open(0.0..=1e7),
            )?),
            wear_rate: c.range("wear_rate", self.wear_rate, 0.0..=1e9)?,
            end_of_life,
            indicator_rate_hz,
            indicator_window_samples,
            sensor_reliable,
            record: self.record,
            record_dir: self.record_dir.clone(),
            record_compression,
            record_split_size: (split_mb > 0.0).then_some((split_mb * 1e6) as u64),
            record_split_duration: (split_s > 0.0).then_some(split_s),
        })
    }
}

impl RawSensor {
    /// Checks one accelerometer `name` for output rate `fs` (Hz) and converts it to SI.
    fn validate(&self, c: &Check<'_>, name: &str, fs: f64) -> Result<SensorSpec, ConfigError> {
        use crate::dynamics::dof::Dof;
        let key = |field: &str| format!("sensors.{name}.{field}");
        let ok_name = !name.is_empty()
            && name
                .chars()
                .all(|ch| ch.is_ascii_lowercase() || ch.is_ascii_digit() || ch == '_')
            && !name.starts_with(|ch: char| ch.is_ascii_digit());
        if !ok_name {
            return Err(c.err(
                &key("name"),
                format!("\"{name}\""),
                "a sensor name must be lower-case letters, digits and _, not starting with a digit (it becomes a ROS topic name)",
            ));
        }
        let axis = match self.direction.as_str() {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            other => {
                return Err(c.err(
                    &key("direction"),
                    format!("\"{other}\""),
                    "must be x, y or z",
                ));
            }
        };
        let dof = match self.location.as_str() {
            "bearing1" => Dof::ALL[Dof::bearing_x(0) + axis],
            "bearing2" => Dof::ALL[Dof::bearing_x(1) + axis],
            "bearing3" => Dof::ALL[Dof::bearing_x(2) + axis],
            "bearing4" => Dof::ALL[Dof::bearing_x(3) + axis],
            "pinion" => Dof::ALL[Dof::gear_x(0) + axis],
            "wheel" => Dof::ALL[Dof::gear_x(1) + axis],
            other => {
                return Err(c.err(
                    &key("location"),
                    format!("\"{other}\""),
                    "must be bearing1, bearing2, bearing3, bearing4, pinion or wheel",
                ));
            }
        };
        let adc_bits = c.count(&key("adc_bits"), self.adc_bits, 8..=32)?;
        let g = STANDARD_GRAVITY;
        let piezo = crate::sensor::piezo::PiezoConfig {
            sensitivity: c.range(
                &key("sensitivity_mv_per_g"),
                self.sensitivity_mv_per_g,
                0.01..=100_000.0,
            )? * 1e-3
                / g,
            resonance_frequency: c.range(
                &key("resonance_frequency_hz"),
                self.resonance_frequency_hz,
                0.5 * fs..=200_000.0,
            )?,
            resonance_q: c.range(&key("resonance_q"), self.resonance_q, 0.5..=1000.0)?,
            high_pass_corner: c.range(
                &key("high_pass_corner_hz"),
                self.high_pass_corner_hz,
                0.01..=0.05 * fs,
            )?,
            full_scale: c.range(&key("full_scale_g"), self.full_scale_g, 0.01..=1e6)? * g,
            adc_bits,
            noise_density: c.range(
                &key("noise_density_ug_per_sqrt_hz"),
                self.noise_density_ug_per_sqrt_hz,
                0.0..=1e7,
            )? * 1e-6
                * g,
            seed: self.seed,
        };
        Ok(SensorSpec {
            name: name.to_string(),
            location: self.location.clone(),
            dof,
            piezo,
        })
    }
}

/// The parameter keys a geometry error involves, the one to blame first (a gear's profile
/// shift first when it is not zero).
fn geometry_keys(e: &GeometryError) -> Vec<&'static str> {
    use GeometryError as E;
    let gear_keys = |gear: &Member, shift: f64, rest: &[&'static str]| {
        let (teeth, shift_key) = match gear {
            Member::Pinion => ("pinion_teeth", "pinion_profile_shift"),
            Member::Wheel => ("wheel_teeth", "wheel_profile_shift"),
        };
        let mut keys = if shift != 0.0 {
            vec![shift_key, teeth]
        } else {
            vec![teeth, shift_key]
        };
        keys.extend_from_slice(rest);
        keys
    };
    match e {
        E::Undercut { gear, shift, .. } => gear_keys(
            gear,
            *shift,
            &["helix_angle_deg", "normal_pressure_angle_deg"],
        ),
        E::PointedTip {
            gear: Member::Pinion,
            ..
        } => vec!["pinion_profile_shift", "addendum_coefficient"],
        E::PointedTip {
            gear: Member::Wheel,
            ..
        } => vec!["wheel_profile_shift", "addendum_coefficient"],
        E::ThinRim {
            gear: Member::Pinion,
            ..
        } => vec!["pinion_bore_radius_mm"],
        E::ThinRim {
            gear: Member::Wheel,
            ..
        } => vec!["wheel_bore_radius_mm"],
        E::Interference {
            gear: Member::Pinion,
            ..
        } => vec![
            "pinion_profile_shift",
            "wheel_profile_shift",
            "wheel_teeth",
            "addendum_coefficient",
        ],
        E::Interference {
            gear: Member::Wheel,
            ..
        } => vec![
            "wheel_profile_shift",
            "pinion_profile_shift",
            "pinion_teeth",
            "addendum_coefficient",
        ],
        E::NoWorkingPressureAngle { .. } => vec!["pinion_profile_shift", "wheel_profile_shift"],
        E::ContactRatioBelowOne { .. } => vec![
            "addendum_coefficient",
            "normal_pressure_angle_deg",
            "pinion_profile_shift",
            "wheel_profile_shift",
        ],
        E::TooManyPairs { .. } => vec!["face_width_mm", "helix_angle_deg"],
    }
}

/// A parameter set being assembled from layers: defaults, files, overrides.
#[derive(Debug, Clone)]
pub struct ParamLayers {
    values: Map<String, Value>,
    sources: BTreeMap<String, String>,
}

/// One-line message of a serde-saphyr error, with the key of the offending line when the
/// error has a line number.
fn yaml_error(source_name: &str, text: &str, err: &serde_saphyr::Error) -> ConfigError {
    let full = err.to_string();
    let first = full.lines().next().unwrap_or("").trim();
    let first = first.strip_prefix("error: ").unwrap_or(first).to_string();
    let key = first
        .strip_prefix("line ")
        .and_then(|rest| rest.split_whitespace().next())
        .and_then(|n| n.parse::<usize>().ok())
        .and_then(|n| text.lines().nth(n.wrapping_sub(1)))
        .and_then(|line| line.split_once(':'))
        .map(|(k, _)| k.trim().trim_start_matches("- ").to_string())
        .filter(|k| !k.is_empty() && !k.starts_with('#'));
    ConfigError::Syntax {
        source_name: source_name.to_string(),
        message: match key {
            Some(k) => format!("{first} (key `{k}`)"),
            None => first,
        },
    }
}

/// The `ros__parameters` map of a parameter-file document. Accepts the node name, `/**`, or
/// a single node key of any name (ROS 2 tools write `/gearbox_sim` too).
fn ros_parameters(source_name: &str, doc: Value) -> Result<Map<String, Value>, ConfigError> {
    let shape = |message: String| ConfigError::Shape {
        source_name: source_name.to_string(),
        message,
    };
    let Value::Object(top) = doc else {
        return Err(shape(format!(
            "expected a map `{NODE_NAME}: {{ros__parameters: {{...}}}}` at the top level"
        )));
    };
    let node = top
        .iter()
        .find(|(k, _)| {
            let k = k.trim_start_matches('/');
            k == NODE_NAME || k == "**"
        })
        .or_else(|| {
            if top.len() == 1 {
                top.iter().next()
            } else {
                None
            }
        })
        .ok_or_else(|| {
            shape(format!(
                "no `{NODE_NAME}:` (or `/**:`) node at the top level"
            ))
        })?;
    let Value::Object(inner) = node.1 else {
        return Err(shape(format!(
            "`{}` must hold a map with `ros__parameters`",
            node.0
        )));
    };
    match inner.get("ros__parameters") {
        Some(Value::Object(p)) => Ok(p.clone()),
        Some(_) => Err(shape(
            "`ros__parameters` must be a map of name: value".into(),
        )),
        None => Err(shape(format!("`{}` has no `ros__parameters` map", node.0))),
    }
}

fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => format!("\"{s}\""),
        other => other.to_string(),
    }
}

impl ParamLayers {
    /// The built-in defaults.
    pub fn defaults() -> Self {
        let doc: Value = serde_saphyr::from_str(DEFAULT_PARAMS_YAML)
            .expect("the compiled-in params/default.yaml parses (checked by tests)");
        let values = ros_parameters(DEFAULT_PARAMS_NAME, doc)
            .expect("the compiled-in params/default.yaml has the ROS 2 form (checked by tests)");
        let sources = values
            .keys()
            .map(|k| (k.clone(), DEFAULT_PARAMS_NAME.to_string()))
            .collect();
        Self { values, sources }
    }

    /// Layers a params-file text (ROS 2 form) over the current values.
    pub fn apply_file(&mut self, source_name: &str, text: &str) -> Result<(), ConfigError> {
        let doc: Value =
            serde_saphyr::from_str(text).map_err(|e| yaml_error(source_name, text, &e))?;
        let map = ros_parameters(source_name, doc)?;
        for (k, v) in map {
            self.set_value(source_name, &k, v)?;
        }
        Ok(())
    }

    /// Applies one `name=value` override; the value is read as a YAML scalar.
    pub fn apply_override(&mut self, argument: &str) -> Result<(), ConfigError> {
        let (name, text) = argument
            .split_once('=')
            .ok_or_else(|| ConfigError::BadOverride {
                argument: argument.to_string(),
            })?;
        let name = name.trim();
        let source = format!("--set {name}");
        let value: Value = serde_saphyr::from_str(text.trim()).map_err(|e| {
            let m = e.to_string();
            ConfigError::OutOfRange {
                source_name: source.clone(),
                key: name.to_string(),
                value: text.to_string(),
                reason: m
                    .lines()
                    .next()
                    .unwrap_or("")
                    .trim_start_matches("error: ")
                    .to_string(),
            }
        })?;
        self.set_value(&source, name, value)
    }

    /// Sets one parameter from an already-typed value (ROS parameter updates use this).
    pub fn set_value(
        &mut self,
        source_name: &str,
        key: &str,
        value: Value,
    ) -> Result<(), ConfigError> {
        if let Some((head, path)) = key.split_once('.') {
            // A nested parameter, e.g. `sensors.bearing1_radial.noise_density_ug_per_sqrt_hz`.
            let unknown = || ConfigError::UnknownKey {
                source_name: source_name.to_string(),
                key: key.to_string(),
                hint: String::new(),
            };
            let mut node = self.values.get_mut(head).ok_or_else(unknown)?;
            let parts: Vec<&str> = path.split('.').collect();
            for (i, part) in parts.iter().enumerate() {
                let Value::Object(map) = node else {
                    return Err(unknown());
                };
                if i + 1 == parts.len() {
                    if !map.contains_key(*part) {
                        return Err(unknown());
                    }
                    map.insert(part.to_string(), value);
                    break;
                }
                node = map.get_mut(*part).ok_or_else(unknown)?;
            }
            self.sources
                .insert(head.to_string(), source_name.to_string());
            return Ok(());
        }
        if !self.values.contains_key(key) {
            let hint = closest_key(key, self.values.keys().map(String::as_str))
                .map(|k| format!(" (did you mean `{k}`?)"))
                .unwrap_or_default();
            return Err(ConfigError::UnknownKey {
                source_name: source_name.to_string(),
                key: key.to_string(),
                hint,
            });
        }
        self.values.insert(key.to_string(), value);
        self.sources
            .insert(key.to_string(), source_name.to_string());
        Ok(())
    }

    /// The current raw value of a key.
    pub fn get(&self, key: &str) -> Option<&Value> {
        self.values.get(key)
    }

    /// All keys, sorted.
    pub fn keys(&self) -> impl Iterator<Item = &str> {
        self.values.keys().map(String::as_str)
    }

    /// Typed raw parameters (types checked, ranges not yet).
    pub fn raw(&self) -> Result<RawParams, ConfigError> {
        let value = Value::Object(self.values.clone());
        serde_path_to_error::deserialize::<_, RawParams>(value).map_err(|e| {
            let key = e.path().to_string();
            // Nested keys (`sensors.NAME.FIELD`) are looked up along their path.
            let mut node = None;
            for (i, part) in key.split('.').enumerate() {
                node = if i == 0 {
                    self.values.get(part)
                } else {
                    node.and_then(|v: &Value| v.get(part))
                };
            }
            let value = node.map(value_text).unwrap_or_default();
            let head = key.split('.').next().unwrap_or("").to_string();
            ConfigError::WrongType {
                source_name: self
                    .sources
                    .get(&head)
                    .cloned()
                    .unwrap_or_else(|| DEFAULT_PARAMS_NAME.to_string()),
                key,
                value,
                reason: e.into_inner().to_string(),
            }
        })
    }

    /// Types, ranges and geometry checked; SI.
    pub fn validate(&self) -> Result<Params, ConfigError> {
        self.raw()?.validate_with_sources(&self.sources)
    }
}

/// The known key nearest to an unknown one (edit distance ≤ 3), for "did you mean".
fn closest_key<'a>(key: &str, known: impl Iterator<Item = &'a str>) -> Option<&'a str> {
    fn dist(a: &str, b: &str) -> usize {
        let b: Vec<char> = b.chars().collect();
        let mut prev: Vec<usize> = (0..=b.len()).collect();
        for (i, ca) in a.chars().enumerate() {
            let mut cur = vec![i + 1];
            for (j, cb) in b.iter().enumerate() {
                let sub = prev[j] + usize::from(ca != *cb);
                cur.push(sub.min(prev[j + 1] + 1).min(cur[j] + 1));
            }
            prev = cur;
        }
        prev[b.len()]
    }
    known
        .map(|k| (dist(key, k), k))
        .filter(|(d, _)| *d <= 3)
        .min_by_key(|(d, _)| *d)
        .map(|(_, k)| k)
}

/// Loads the defaults, an optional params file `(name, text)`, and overrides; validates.
pub fn load(file: Option<(&str, &str)>, overrides: &[String]) -> Result<Params, ConfigError> {
    let mut layers = ParamLayers::defaults();
    if let Some((name, text)) = file {
        layers.apply_file(name, text)?;
    }
    for o in overrides {
        layers.apply_override(o)?;
    }
    layers.validate()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate() {
        // The study preset is the defaults' model (perfect gears, healthy bearings).
        let study = load(
            Some(("study.yaml", include_str!("../params/study.yaml"))),
            &[],
        )
        .unwrap();
        assert!(study.faults.is_none());
        assert_eq!(study.mesh_params(), load(None, &[]).unwrap().mesh_params());
        // The industrial preset: ISO 1328-1 class 6, pitch deviations within its tolerances.
        let ind = load(
            Some(("industrial.yaml", include_str!("../params/industrial.yaml"))),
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
