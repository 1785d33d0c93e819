//! The gyro's time offset and the rolling-shutter readout, estimated from image motion.
//!
//! The gyro field is only as good as its time base: the camera and the gyro stamp their
//! samples on clocks that differ by a latency nobody declares, and many devices report no or
//! an approximate `android.sensor.rollingShutterSkew`. [`SyncEstimator`] takes point matches
//! between frame pairs ([`PointMatch`], e.g. from [`crate::track`] or an ISP's motion vectors)
//! and the gyro history, and finds the offset and readout (and, optionally, a constant gyro
//! bias) under which the gyro's rotations best explain the matches.
//!
//! **Objective.** For a match seen at row `y_a` of frame a and `y_b` of frame b, each row is
//! read at its own instant `t = timestamp + offset + readout · u(y)` (`u` the readout
//! fraction); the rotation-only model predicts `x̂_b = π(K G(t_a, t_b) K⁻¹ x_a)`. The cost is
//! the Cauchy loss `c² ln(1 + |x̂_b − x_b|² / c²)` summed over matches: the transfer error is
//! what the gyro field itself gets wrong, in pixels, and the Cauchy loss lets movers,
//! parallax and mistracks weigh as their logarithm. The offset is moved at the centre row (see
//! `solve`), where it and the readout are nearly uncorrelated. A camera that also travels
//! ([`SyncConfig::estimate_translation`]) is measured across each match's epipolar line
//! instead, with one direction of travel in the world for the whole window.
//!
//! **Search.** The cost over the offset has one basin per swing of the hand but is not convex
//! over ±50 ms, so a grid (1 ms by default) finds the basin, a golden section refines it at the
//! declared readout, and Levenberg–Marquardt (IRLS weights) solves all unknowns together.
//!
//! **Trust.** The offset is observable only through changes of the rotation rate between the
//! instants compared: a still camera, or one turning at a constant rate, gives the same
//! prediction for every offset. The estimator refuses when 1 ms of offset moves the
//! predictions by less than a configured RMS ([`SyncError::MotionTooWeak`]), and reports the
//! deviation as a jackknife over pairs, refusing above a maximum ([`SyncError::Uncertain`]):
//! errors within a pair (the gyro noise integrated over it) are shared by all its matches, so a
//! deviation from the per-match residuals would be far too small.
//!
//! Nothing allocates and no input panics; the cost of an estimate is bounded by the
//! capacities and the configuration (see [`estimator`]).

pub mod config;
pub mod estimator;
pub mod observation;
mod orientations;
mod solve;

pub use config::{SyncConfig, SyncError};
pub use estimator::{AddedPair, SyncEstimate, SyncEstimator};
pub use observation::PointMatch;
pub use orientations::MAX_WINDOW_SAMPLES;

/// Frame pairs the standard estimator holds: about two seconds at 30 fps.
pub const STANDARD_PAIRS: usize = 64;
/// Matches the standard estimator keeps per pair.
pub const STANDARD_POINTS: usize = 256;
/// The estimator the host tool and the C ABI share (about 330 KiB: box it), so that both give
/// the same estimate from the same matches.
pub type StandardSyncEstimator = SyncEstimator<STANDARD_PAIRS, STANDARD_POINTS>;
