//! gyrofuse-synth: a GHOF-like benchmark with exact ground truth (the `gyrofuse synth` command).
//!
//! A phone camera (a real profile, e.g. the Mi CC9's) moves along a smooth random hand-shake
//! trajectory with translation ([`motion`]) through a scene of a far background, textured
//! planes at middle depth and independently moving foreground objects ([`scene`],
//! [`texture`]). Both frames of a pair are rendered with a rolling shutter, every row at its own
//! instant ([`render`]), then given a category of the paper: RE, Dark, Fog, Rain or Snow
//! ([`weather`]). The ground truth comes from the geometry alone ([`truth`]); the gyroscope is
//! sampled from the same trajectory with noise, bias, drift, jitter and a clock offset
//! ([`imu`]) into a gyrofuse recording ([`sample`]); [`dataset`] writes the folder format.
//! [`sequence`] renders `N` consecutive frames of one trajectory instead, with a drawn gyro time
//! offset and readout that the recording does not declare, for estimators of both.
//! Everything is deterministic from the dataset's seed ([`rng`]). Parameter ranges and the
//! folder format are documented in `docs/synth.md`.

#![forbid(unsafe_code)]

pub mod dataset;
mod error;
pub mod imu;
pub mod motion;
pub mod render;
pub mod rng;
pub mod sample;
pub mod scene;
pub mod sequence;
pub mod texture;
pub mod truth;
pub mod view;
pub mod weather;

pub use error::SynthError;
