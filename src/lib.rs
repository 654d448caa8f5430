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
//! - [`config`]: raw parameters → validated SI [`config::Params`].
//! - [`gear`]: geometry, wear, stiffness, friction, mesh tables (pure).
//! - `plot` (feature `cli`): PNG figures for the command line.
//! - [`dynamics`]: the 24-DOF model and its fixed-step RK4 integrator (pure).
//! - [`analysis`]: spectra, STFT, Poincaré sections, motion classification, Lyapunov exponent,
//!   bifurcation ranges (pure; generic over [`dynamics::rk4::OdeSystem`]).

pub mod analysis;
pub mod config;
pub mod dynamics;
pub mod error;
pub mod gear;
#[cfg(feature = "cli")]
pub mod plot;
