//! The telemetry: the simulation with its sensors (pure: no I/O, no threads, no clocks): the
//! 24-DOF model ([`Simulation`]) advanced step by step, every accelerometer chain fed at the
//! internal step, the tachometers, and the ground truth — as messages, one block at a time. The
//! same driver serves the offline `simulate` command, the bags and the real-time node.
//!
//! # Rates and times
//! The internal step is set so that it divides the output sample period:
//! h = 1 / (D f_s) with D = max(⌈h_nominal⁻¹ / f_s⌉, `steps_per_sample`, [`MIN_DECIMATION`]),
//! never coarser than the dynamics' nominal step T_m / `steps_per_mesh_period`.
//! Sample k of every sensor is the chain's output after internal sample (k + 1) D − 1 and is
//! stamped with that input's time; the anti-alias FIR delays the physical signal by its group
//! delay ([`PiezoChain::delay`], 0.28 ms at 51.2 kHz) — a real acquisition chain does too.
//! The accelerations are RK4's first stage of each step (the derivative at the step's start),
//! so the sensors cost no extra right-hand-side evaluation.

use crate::config::{rad_per_s_to_rpm, FaultParams, Params, SensorSpec};
use crate::dynamics::bearing::{BearingDefect, DefectKind};
use crate::dynamics::dof::N_DOF;
use crate::dynamics::simulator::Simulation;
use crate::error::DynamicsError;
use crate::gear::life::MeshTableError;
use crate::gear::mesh::MeshModel;
use crate::gear::mesh::{MeshTables, WearState};
use crate::gear::teeth::{faulted_tables, GearSide};
use crate::msgs::{
    AccelerationBlock, Fault, FaultSize, FaultState, GearboxState, Header, TachoPulses, Time,
    VibrationIndicators,
};
use crate::sensor::piezo::{PiezoChain, SensorError};
use crate::sensor::tacho::Tachometer;

/// At least this many internal steps per output sample whatever `steps_per_sample` says: the
/// anti-alias FIR decimates by D ≥ 2. The default D is the parameter `steps_per_sample`, chosen
/// by the in-band error of the sensors' output (tests/telemetry_step.rs).
pub const MIN_DECIMATION: usize = 2;

/// What stopped the telemetry.
#[derive(Debug, thiserror::Error)]
pub enum TelemetryError {
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
    #[error("{sensor}: {source}")]
    Sensor {
        sensor: String,
        #[source]
        source: SensorError,
    },
}

/// One message of a block, with the topic it goes to (relative to the node's namespace).
#[derive(Debug, Clone, PartialEq)]
pub enum TelemetryMessage {
    /// `accel/<sensor>`.
    Acceleration(AccelerationBlock),
    /// `tacho/<shaft>`.
    Tacho(TachoPulses),
    /// `state` (ground truth).
    State(GearboxState),
    /// `faults` (ground truth of the faults: at the first block, after every change and
    /// every [`FAULTS_PERIOD`] s).
    Faults(FaultState),
    /// `accel/<sensor>/indicators`: derived from the samples by
    /// [`crate::diagnosis::LiveIndicators`], never produced by [`Telemetry`] itself.
    Indicators(VibrationIndicators),
}

/// Simulated seconds between two `faults` messages when nothing changes.
pub const FAULTS_PERIOD: f64 = 1.0;

impl TelemetryMessage {
    /// The topic, relative to the namespace.
    pub fn topic(&self) -> String {
        match self {
            TelemetryMessage::Acceleration(m) => format!("accel/{}", m.sensor_id),
            TelemetryMessage::Tacho(m) => format!("tacho/{}", m.shaft),
            TelemetryMessage::State(_) => "state".to_string(),
            TelemetryMessage::Faults(_) => "faults".to_string(),
            TelemetryMessage::Indicators(m) => format!("accel/{}/indicators", m.sensor_id),
        }
    }
}

/// The mesh tables of `params` at wear level N_s = `wear_cycles`, with the per-tooth state of
/// its faults (the uniform tables when there is none), every output checked
/// ([`crate::gear::life`]): a worn-out tooth or a value the dynamics cannot integrate is an
/// error naming it.
pub fn mesh_tables(params: &Params, wear_cycles: f64) -> Result<MeshTables, MeshTableError> {
    mesh_tables_and_wear(params, wear_cycles).map(|(tables, _)| tables)
}

/// [`mesh_tables`] with the wear state they were built from (the flanks' wear depths, m).
pub fn mesh_tables_and_wear(
    params: &Params,
    wear_cycles: f64,
) -> Result<(MeshTables, WearState), MeshTableError> {
    let model = MeshModel::new(&params.mesh_params());
    let wear = model.wear_after(wear_cycles);
    model.wear_check(&wear)?;
    let (tables, _) = faulted_tables(&model, &wear, &params.faults.gear)
        .expect("validated parameters draw their manufacturing errors");
    tables.check()?;
    Ok((tables, wear))
}

/// The bearing defects of `params` placed on the model: an outer-race spall at the centre of
/// its bearing's load zone.
pub fn placed_bearing_defects(params: &Params, sim: &Simulation) -> Vec<BearingDefect> {
    place_bearing_defects(&params.faults, sim)
}

/// The bearing defects of `faults` placed on `sim`'s model ([`placed_bearing_defects`]).
pub fn place_bearing_defects(faults: &FaultParams, sim: &Simulation) -> Vec<BearingDefect> {
    faults
        .bearings
        .iter()
        .map(|d| BearingDefect {
            angle: match d.kind {
                DefectKind::Outer => sim.model().load_zone_angle(d.bearing),
                _ => d.angle,
            },
            ..*d
        })
        .collect()
}

/// The simulation of `params` on `tables` ([`mesh_tables`]), with its bearing defects.
pub fn faulted_simulation(
    params: &Params,
    tables: MeshTables,
) -> Result<Simulation, DynamicsError> {
    let mut sim = Simulation::new(&params.gearbox_params(), tables);
    if !params.faults.bearings.is_empty() {
        let defects = placed_bearing_defects(params, &sim);
        sim.set_bearing_defects(&defects, params.faults.slip)?;
    }
    Ok(sim)
}

/// The ground-truth entry of a gear worn to its wear limit: kind `worn_out` on `component`
/// (`pinion`, `wheel`, or `mesh` when a slice stiffness ends the pair's life), with
/// the wear level reached (`wear_cycles`, mesh cycles of each pinion tooth) and the
/// criterion's worn / unworn section fraction (`thickness_fraction_limit`).
pub fn worn_out_fault(component: &str, cycles: f64, limit_fraction: f64) -> Fault {
    let size = |name: &str, value: f64| FaultSize {
        name: name.into(),
        value,
        unit: "1".into(),
    };
    Fault {
        kind: "worn_out".into(),
        component: component.into(),
        index: -1,
        sizes: vec![
            size("wear_cycles", cycles),
            size("thickness_fraction_limit", limit_fraction),
        ],
    }
}

/// The ground truth of the faults of `params` (stamp left empty): grade, seed, the drawn pitch
/// deviations' extremes, every localized fault with its sizes (SI) and every run-out.
pub fn fault_state(params: &Params) -> FaultState {
    use crate::gear::fault::ToothFault;
    let f = &params.faults;
    let size = |name: &str, value: f64, unit: &str| FaultSize {
        name: name.into(),
        value,
        unit: unit.into(),
    };
    let mut faults = Vec::new();
    for (side, tooth, fault) in &f.gear.teeth {
        let (kind, sizes) = match *fault {
            ToothFault::RootCrack {
                depth,
                angle,
                length,
                ..
            } => (
                "root_crack",
                vec![
                    size("depth", depth, "m"),
                    size("angle", angle, "rad"),
                    size("length", length, "m"),
                ],
            ),
            ToothFault::Spall {
                length,
                width,
                depth,
                centre,
                ..
            } => (
                "spall",
                vec![
                    size("length", length, "m"),
                    size("width", width, "m"),
                    size("depth", depth, "m"),
                    size("roll_distance", centre, "m"),
                ],
            ),
            ToothFault::ChippedTip { depth, length } => (
                "chipped_tip",
                vec![size("depth", depth, "m"), size("length", length, "m")],
            ),
        };
        faults.push(Fault {
            kind: kind.into(),
            component: side.name().into(),
            index: *tooth as i32,
            sizes,
        });
    }
    for (i, side) in [GearSide::Pinion, GearSide::Wheel].iter().enumerate() {
        if f.gear.runout[i] > 0.0 {
            faults.push(Fault {
                kind: "runout".into(),
                component: side.name().into(),
                index: -1,
                sizes: vec![size("radial_runout", f.gear.runout[i], "m")],
            });
        }
    }
    for d in &f.bearings {
        let kind = match d.kind {
            DefectKind::Outer => "outer_race",
            DefectKind::Inner => "inner_race",
            DefectKind::Roller { .. } => "roller",
        };
        faults.push(Fault {
            kind: kind.into(),
            component: format!("bearing{}", d.bearing + 1),
            index: d.bearing as i32 + 1,
            sizes: vec![size("width", d.width, "m"), size("depth", d.depth, "m")],
        });
    }
    let (mut dev1, mut dev2) = ((0.0, 0.0), (0.0, 0.0));
    if let Ok(m) = f.gear.manufacturing(params.geometry()) {
        let stats = |p: &crate::gear::accuracy::PitchDeviations| {
            let single = p.single.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let (lo, hi) = p
                .cumulative
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
                    (l.min(v), h.max(v))
                });
            (single, if hi >= lo { hi - lo } else { 0.0 })
        };
        dev1 = stats(&m.pitch[0]);
        dev2 = stats(&m.pitch[1]);
    }
    FaultState {
        header: Header::default(),
        gear_accuracy_grade: f.gear.accuracy_grade,
        manufacturing_seed: f.gear.manufacturing_seed,
        pinion_single_pitch_deviation_m: dev1.0,
        pinion_cumulative_pitch_deviation_m: dev1.1,
        wheel_single_pitch_deviation_m: dev2.0,
        wheel_cumulative_pitch_deviation_m: dev2.1,
        faults,
    }
}

/// The stamp of simulated time `t` (s, ≥ 0) on a time base starting at `origin_ns`.
fn stamp_at(origin_ns: u64, t: f64) -> Time {
    Time::from_nanos(origin_ns + (t.max(0.0) * 1e9).round() as u64)
}

struct Channel {
    spec: SensorSpec,
    chain: PiezoChain,
    pending: Vec<f32>,
    next_index: u64,
    first_time: f64,
}

/// The simulation with its sensors.
pub struct Telemetry {
    sim: Simulation,
    channels: Vec<Channel>,
    decimation: usize,
    block_samples: usize,
    sample_rate: f64,
    tachos: [Tachometer; 2],
    pulses: [Vec<f64>; 2],
    wear_cycles: f64,
    ratio: f64,
    time_origin_ns: u64,
    /// The faults' ground truth (its stamp set when sent).
    faults: FaultState,
    /// Simulated time the faults were last sent, s (`None`: due at the next block).
    faults_sent: Option<f64>,
}

impl Telemetry {
    /// Builds the simulation and the sensor set of `params` with the mesh tables of its wear
    /// level, and sets the internal step to divide the output sample period.
    pub fn new(params: &Params, tables: MeshTables) -> Result<Self, TelemetryError> {
        let wear_cycles = tables.wear_cycles;
        let mut sim = faulted_simulation(params, tables)?;
        let t = &params.telemetry;
        let nominal = sim.step_size();
        let decimation = ((1.0 / nominal) / t.sample_rate)
            .ceil()
            .max(t.steps_per_sample.max(MIN_DECIMATION) as f64) as usize;
        sim.set_step_size(1.0 / (decimation as f64 * t.sample_rate))?;
        let internal_rate = decimation as f64 * t.sample_rate;
        let channels = t
            .sensors
            .iter()
            .map(|spec| {
                PiezoChain::new(spec.piezo.clone(), internal_rate, decimation)
                    .map(|chain| Channel {
                        spec: spec.clone(),
                        chain,
                        pending: Vec::with_capacity(t.block_samples),
                        next_index: 0,
                        first_time: 0.0,
                    })
                    .map_err(|source| TelemetryError::Sensor {
                        sensor: spec.name.clone(),
                        source,
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            sim,
            channels,
            decimation,
            block_samples: t.block_samples,
            sample_rate: t.sample_rate,
            tachos: [
                Tachometer::new(t.tacho_pulses_per_rev),
                Tachometer::new(t.tacho_pulses_per_rev),
            ],
            pulses: [Vec::new(), Vec::new()],
            wear_cycles,
            ratio: params.gear.z1 as f64 / params.gear.z2 as f64,
            time_origin_ns: 0,
            faults: fault_state(params),
            faults_sent: None,
        })
    }

    /// The simulation (read).
    pub fn simulation(&self) -> &Simulation {
        &self.sim
    }

    /// The simulation (speed commands, wear-table swaps between blocks).
    pub fn simulation_mut(&mut self) -> &mut Simulation {
        &mut self.sim
    }

    /// Internal steps per output sample.
    pub fn decimation(&self) -> usize {
        self.decimation
    }

    /// Output sample rate, Hz.
    pub fn sample_rate(&self) -> f64 {
        self.sample_rate
    }

    /// Simulated duration of one block, s.
    pub fn block_duration(&self) -> f64 {
        self.block_samples as f64 / self.sample_rate
    }

    /// Sets the stamp of simulated time 0, ns (default 0: stamps are simulated time). The node
    /// sets the wall-clock (ROS) time of its start, so stamps are ROS time.
    pub fn set_time_origin(&mut self, ns: u64) {
        self.time_origin_ns = ns;
    }

    /// The stamp of simulated time `t` (s).
    pub fn stamp(&self, t: f64) -> Time {
        stamp_at(self.time_origin_ns, t)
    }

    /// The wear level N_s of the mesh tables in use.
    pub fn wear_cycles(&self) -> f64 {
        self.wear_cycles
    }

    /// The sensor names, in output order.
    pub fn sensor_names(&self) -> impl Iterator<Item = &str> {
        self.channels.iter().map(|c| c.spec.name.as_str())
    }

    /// Changes a sensor's output stage while running (see [`PiezoChain::retune`]).
    pub fn retune_sensor(
        &mut self,
        name: &str,
        config: crate::sensor::piezo::PiezoConfig,
    ) -> Result<(), TelemetryError> {
        let ch = self
            .channels
            .iter_mut()
            .find(|c| c.spec.name == name)
            .ok_or_else(|| TelemetryError::Sensor {
                sensor: name.to_string(),
                source: SensorError::Invalid {
                    name: "name",
                    value: f64::NAN,
                    reason: "no such sensor",
                },
            })?;
        ch.chain
            .retune(config.clone())
            .map_err(|source| TelemetryError::Sensor {
                sensor: name.to_string(),
                source,
            })?;
        ch.spec.piezo = config;
        Ok(())
    }

    /// Samples clipped at full scale so far, summed over the sensors.
    pub fn clipped_samples(&self) -> u64 {
        self.channels.iter().map(|c| c.chain.clipped).sum()
    }

    /// Sets the faults' ground truth (sent with the next block, then every [`FAULTS_PERIOD`]).
    /// Set it when the tables or bearings with those faults take effect.
    pub fn set_faults(&mut self, faults: FaultState) {
        self.faults = faults;
        self.faults_sent = None;
    }

    /// The faults' ground truth.
    pub fn faults(&self) -> &FaultState {
        &self.faults
    }

    /// Records that the mesh tables now in use are for `wear_cycles` (after a swap).
    pub fn set_wear_cycles(&mut self, wear_cycles: f64) {
        self.wear_cycles = wear_cycles;
    }

    /// Advances one block: `block_samples` output samples of every sensor. Appends to `out`
    /// one AccelerationBlock per sensor, one TachoPulses per shaft, one GearboxState (at
    /// the block's end) and, when due, the FaultState. On a model error nothing of the block is emitted.
    pub fn next_block(&mut self, out: &mut Vec<TelemetryMessage>) -> Result<(), TelemetryError> {
        let steps = self.block_samples * self.decimation;
        for p in &mut self.pulses {
            p.clear();
        }
        for _ in 0..steps {
            let t0 = self.sim.time();
            let h = self.sim.step_size();
            let omega = self.sim.pinion_speed();
            self.sim.step()?;
            let d = self.sim.last_step_derivative();
            for ch in &mut self.channels {
                let a = d[N_DOF + ch.spec.dof.pos()];
                if let Some(v) = ch.chain.push(a) {
                    if ch.pending.is_empty() {
                        ch.first_time = t0;
                    }
                    ch.pending.push(v);
                }
            }
            let omega_end = self.sim.pinion_speed();
            let angle = 0.5 * (omega + omega_end) * h;
            self.tachos[0].advance(t0, h, angle, &mut self.pulses[0]);
            self.tachos[1].advance(t0, h, angle * self.ratio, &mut self.pulses[1]);
        }
        for ch in &mut self.channels {
            let samples =
                std::mem::replace(&mut ch.pending, Vec::with_capacity(self.block_samples));
            let n = samples.len() as u64;
            out.push(TelemetryMessage::Acceleration(AccelerationBlock {
                header: Header {
                    stamp: stamp_at(self.time_origin_ns, ch.first_time),
                    frame_id: ch.spec.location.clone(),
                },
                sensor_id: ch.spec.name.clone(),
                sample_rate: self.sample_rate,
                first_sample_index: ch.next_index,
                unit: "m/s^2".into(),
                sensitivity: ch.spec.piezo.sensitivity,
                samples,
            }));
            ch.next_index += n;
        }
        let now = self.stamp(self.sim.time());
        for (i, shaft) in ["pinion", "wheel"].iter().enumerate() {
            out.push(TelemetryMessage::Tacho(TachoPulses {
                header: Header {
                    stamp: now.clone(),
                    frame_id: format!("{shaft}_shaft"),
                },
                shaft: shaft.to_string(),
                pulses_per_rev: self.tachos[i].pulses_per_rev(),
                pulse_times: self.pulses[i].iter().map(|&t| self.stamp(t)).collect(),
            }));
        }
        let m = self.sim.mesh_state();
        let w1 = self.sim.pinion_speed_actual();
        out.push(TelemetryMessage::State(GearboxState {
            header: Header {
                stamp: now,
                frame_id: "gearbox".into(),
            },
            pinion_speed_rpm: rad_per_s_to_rpm(w1),
            wheel_speed_rpm: rad_per_s_to_rpm(self.sim.pinion_speed() * self.ratio),
            wear_cycles: self.wear_cycles,
            mesh_frequency_hz: self.sim.model().z1 * self.sim.pinion_speed()
                / (2.0 * std::f64::consts::PI),
            mesh_stiffness_n_per_m: m.k_m,
            dynamic_transmission_error_m: m.x_n,
            mesh_force_n: m.force,
            friction_coefficient: m.sample.mu_mean,
            motion: "unknown".into(),
            period: 0,
        }));
        let t_end = self.sim.time();
        if self
            .faults_sent
            .is_none_or(|t| t_end - t >= FAULTS_PERIOD - 0.5 * self.block_duration())
        {
            let mut f = self.faults.clone();
            f.header = Header {
                stamp: self.stamp(t_end),
                frame_id: "gearbox".into(),
            };
            out.push(TelemetryMessage::Faults(f));
            self.faults_sent = Some(t_end);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::load;
    use crate::gear::mesh::MeshModel;

    #[test]
    fn blocks_are_continuous_and_sized() {
        let p = load(None, &["block_samples=256".into()]).unwrap();
        let tables = MeshModel::new(&p.mesh_params()).tables_for_wear(0.0);
        let mut t = Telemetry::new(&p, tables).unwrap();
        // h divides the sample period: D = the default steps_per_sample (5), finer than the
        // dynamics' nominal T_m / 64 (D = 3 at 5818 r/min).
        assert_eq!(t.decimation(), 5);
        assert!((t.simulation().step_size() * 5.0 * 51_200.0 - 1.0).abs() < 1e-12);
        let mut out = Vec::new();
        for _ in 0..4 {
            t.next_block(&mut out).unwrap();
        }
        let accel: Vec<&AccelerationBlock> = out
            .iter()
            .filter_map(|m| match m {
                TelemetryMessage::Acceleration(a) if a.sensor_id == "bearing1_radial" => Some(a),
                _ => None,
            })
            .collect();
        assert_eq!(accel.len(), 4);
        for (k, b) in accel.iter().enumerate() {
            assert_eq!(b.samples.len(), 256);
            assert_eq!(b.first_sample_index, 256 * k as u64);
            assert!(b.samples.iter().all(|v| v.is_finite()));
            // Stamps: sample k at ((k + 1) D − 1) h.
            let expect = ((256 * k + 1) * 5 - 1) as f64 / (5.0 * 51_200.0);
            assert!(
                (b.header.stamp.as_nanos() as f64 * 1e-9 - expect).abs() < 2e-9,
                "{k}"
            );
        }
        let topics: std::collections::BTreeSet<String> = out.iter().map(|m| m.topic()).collect();
        for t in [
            "accel/bearing1_axial",
            "accel/bearing4_radial",
            "tacho/pinion",
            "tacho/wheel",
            "state",
            "faults",
        ] {
            assert!(topics.contains(t), "{t}");
        }
        // 20 ms at 96.97 rev/s: the pinion tachometer gave 2 pulses (t = 0 and 10.3 ms).
        let pinion_pulses: usize = out
            .iter()
            .filter_map(|m| match m {
                TelemetryMessage::Tacho(p) if p.shaft == "pinion" => Some(p.pulse_times.len()),
                _ => None,
            })
            .sum();
        assert_eq!(pinion_pulses, 2);
    }
}
