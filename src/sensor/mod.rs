//! Virtual sensors (pure): the piezoelectric accelerometer chain and its filters.
//! (The tachometer, the sensor set from the params and the ground truth arrive with the
//! sensor and bag work, issue 4.)

pub mod filter;
pub mod piezo;
pub mod tacho;
