//! The ROS 2 edge (feature `ros`): the real-time node over ros2-client/rustdds, its
//! parameters, the standard ROS 2 arguments and environment, recording while running, the
//! live Foxglove view, and bag replay. Nothing in the physics imports from here.

pub mod args;
pub mod dds;
pub mod fleet;
pub mod foxglove;
pub mod node;
pub mod params;
pub mod recorder;
pub mod replay;
