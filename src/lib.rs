//! # gearbox-sim
//!
//! A worn helical gearbox simulator: improved Archard wear on a sliced helical gear pair,
//! worn-tooth time-varying mesh stiffness by the potential energy method, load sharing, wear
//! transmission error and mixed-lubrication friction (module [`gear`]).
//!
//! ## Units
//! SI everywhere inside the library (m, N, Pa, s, rad, kg). Parameter files and the command line
//! use mm, µm, deg and rpm, with the unit in each name; [`config`] converts them once.
//!
//! ## Module map (data flows one way)
//! The core ([`gear`], [`dynamics`], [`sensor`], [`analysis`]) owns its SI parameter structs
//! and never imports [`config`]; config is the edge that builds them (config → gear /
//! dynamics / sensor, never the other way).
//! - [`config`]: raw parameters → validated SI [`config::Params`], which hands the core its
//!   parameters ([`config::Params::mesh_params`], [`config::Params::gearbox_params`]).
//! - [`gear`]: geometry, wear, stiffness, friction, mesh tables (pure).
//! - [`dynamics`]: the 24-DOF gear–rotor–bearing model (SPEC §5) and its driver (pure):
//!   [`dynamics::dof`] (the DOF order: bearings 1–4 × (x, y, z), then pinion and wheel ×
//!   (x, y, z, θx, θy, θz); state = 24 displacements + 24 velocities), [`dynamics::bearing`]
//!   (tapered roller bearings roller by roller), [`dynamics::model`] (the equations of motion),
//!   [`dynamics::rk4`] (fixed-step RK4), [`dynamics::simulator`] ([`dynamics::Simulation`]:
//!   stepping, speed ramps, wear-table swaps, finiteness checks).
//! - [`analysis`]: spectra, STFT, Poincaré sections, motion classification, Lyapunov exponent,
//!   bifurcation ranges (pure; generic over [`dynamics::rk4::OdeSystem`]).
//! - [`sensor`]: the piezoelectric accelerometer chain (resonance, anti-alias FIR and
//!   decimation, IEPE high-pass, noise, clipping, quantisation) (pure).
//! - [`msgs`]: Rust mirrors of the `gearbox_msgs` interface package (`msg/`).
//! - [`telemetry`]: [`telemetry::Telemetry`], a [`dynamics::Simulation`] with its sensors,
//!   tachometers and ground truth, one block of messages at a time (pure). The names say which
//!   is which: a `Simulation` advances the 24-DOF model alone; a `Telemetry` is what a data
//!   acquisition system would record from it.
//! - [`diagnosis`]: the bearings' geometry and condition-report options `analyze` and the node
//!   share, and the sliding-window indicators of the `accel/<sensor>/indicators` topics (pure).
//! - [`study`]: the study's experiments on the model — a fixed-speed case and a sweep point
//!   (pure; the CLI adds files, figures, threads and clocks).
//! - `bag` (feature `bag`): rosbag2 bags (MCAP, CDR) — a thin edge over the messages.
//! - `ros` (feature `ros`): the real-time ROS 2 node over ros2-client/rustdds — its threads,
//!   pacing, parameters (through [`config`]'s validation), recording and replay; an edge that
//!   nothing in the pure modules imports.
//! - `dataset` (feature `dataset`): run matrices, their seeds and shards, and the Parquet /
//!   CSV encoding of a labelled dataset's signals and manifests.
//! - `plot` (feature `cli`): PNG figures for the command line.

pub mod analysis;
#[cfg(feature = "bag")]
pub mod bag;
pub mod config;
#[cfg(feature = "dataset")]
pub mod dataset;
pub mod description;
pub mod diagnosis;
pub mod dynamics;
pub mod error;
pub mod gear;
pub mod msgs;
#[cfg(feature = "cli")]
pub mod plot;
#[cfg(feature = "ros")]
pub mod ros;
pub mod sensor;
pub mod study;
pub mod telemetry;
