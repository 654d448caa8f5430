//! Gear–rotor–bearing dynamics (pure): the model, its bearings and the RK4 stepper.

pub mod rk4;
