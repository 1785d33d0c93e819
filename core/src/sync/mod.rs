//! The gyro's time offset and the rolling-shutter readout, estimated from image motion.

pub mod observation;

pub use observation::PointMatch;
