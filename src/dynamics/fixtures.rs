//! Parameters for the unit tests of the dynamics, built without `config`: the values of
//! `params/default.yaml` (`config`'s test `core_fixtures_are_the_defaults` holds them equal).

use std::f64::consts::PI;

use super::bearing::BearingParams;
use super::model::{DynamicsParams, GearboxParams, MeshDampingModel};

const MM: f64 = 1e-3;
const DEG: f64 = PI / 180.0;

/// The default bearing sizes: [pinion shaft (30206 size), wheel shaft (30212 size)].
pub(crate) fn bearings() -> [BearingParams; 2] {
    [
        BearingParams {
            rollers: 15,
            contact_angle: 14.0 * DEG,
            roller_length: 12.0 * MM,
            roller_diameter: 7.5 * MM,
            pitch_radius: 23.0 * MM,
            clearance: -2.0 * 1e-6,
            node_mass: 0.2,
        },
        BearingParams {
            rollers: 17,
            contact_angle: 15.0 * DEG,
            roller_length: 17.0 * MM,
            roller_diameter: 13.0 * MM,
            pitch_radius: 42.5 * MM,
            clearance: -2.0 * 1e-6,
            node_mass: 0.6,
        },
    ]
}

/// The default model parameters.
pub(crate) fn gearbox_params() -> GearboxParams {
    let mesh = crate::gear::fixtures::mesh_params();
    GearboxParams {
        geometry: mesh.geometry,
        material: mesh.material,
        operating: mesh.operating,
        dynamics: DynamicsParams {
            spans: [40.0 * MM, 40.0 * MM, 45.0 * MM, 45.0 * MM],
            bearings: bearings(),
            mesh_damping_ratio: 0.07,
            mesh_damping_model: MeshDampingModel::Contact,
            shaft_damping_ratio: 0.02,
            bearing_damping_ratio: 0.05,
            backlash_half_width: 30.0 * 1e-6,
            static_te_amplitude: 2.0 * 1e-6,
            speed_regulation_time_constant: 0.01,
            steps_per_mesh_period: 64,
            max_step: 1e-6 * 6.72,
        },
    }
}
