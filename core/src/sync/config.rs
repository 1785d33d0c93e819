//! What the estimator searches and when it refuses: [`SyncConfig`], and the errors
//! [`SyncError`] it names the cause with.

use core::fmt;

use crate::frame::FrameError;
use crate::gyro::CoverageError;

/// Finest grid the coarse search may use: points on the offset grid.
pub const MAX_GRID_POINTS: usize = 1001;
/// Most solver iterations a configuration may ask for.
pub const MAX_ITERATIONS: usize = 100;

/// The search and its refusal rules. Times in ns, image errors in px of the stream.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SyncConfig {
    /// The offset is searched in ± this around the camera's declared offset, ns.
    pub search_range_ns: i64,
    /// Spacing of the coarse grid over that range, ns.
    pub search_step_ns: i64,
    /// Scale of the Cauchy loss on each point's transfer error, px: errors well above it
    /// (movers, parallax, mistracks) weigh as their logarithm, not their square.
    pub robust_scale_px: f64,
    /// Estimate the readout (otherwise the frames' declared skew is kept).
    pub estimate_readout: bool,
    /// Estimate a constant gyro bias too (three more unknowns; needs pairs with varied motion).
    pub estimate_bias: bool,
    /// The camera also travels (a walk, a drive): estimate one direction of travel in the
    /// world for the whole window (two more unknowns) and measure each match across its
    /// epipolar line instead of by its rotation-only transfer, so that parallax costs nothing.
    pub estimate_translation: bool,
    /// The readout stays within `[min, max]` times the declared one.
    pub readout_bounds: (f64, f64),
    /// The readout to start from, ns (default: the mean skew the frames declare).
    pub readout_start_ns: Option<i64>,
    /// Fewest usable frame pairs.
    pub min_pairs: usize,
    /// Fewest usable point matches over all pairs.
    pub min_points: usize,
    /// Refuse when 1 ms of offset moves the predicted points by less than this RMS, px: the
    /// offset is observable only through changes of the rotation rate (angular acceleration),
    /// and a still or steadily turning camera has none.
    pub min_sensitivity_px_per_ms: f64,
    /// Refuse when the offset's standard deviation (jackknife over pairs) is above this, ns.
    pub max_offset_std_ns: f64,
    /// Solver iterations at most.
    pub iterations: usize,
}

impl Default for SyncConfig {
    /// ±50 ms on a 1 ms grid (Android's camera test flags offsets above 1 ms; phones seen in
    /// the wild are within tens of ms), a 1 px Cauchy scale (a tracker's inliers are well
    /// under it), readout estimated within 0.5–1.5× the declared one, no bias, at least 3 pairs
    /// and 30 points, refusal below 0.02 px/ms of sensitivity (on `gyrofuse synth` sequences
    /// a camera at rest gives at most 0.005, a hand-held one at least 0.04) or above 0.5 ms of
    /// deviation (on the validation sequences, every estimate with less was within 0.15 ms; one
    /// with 0.79 ms was 1.3 ms off).
    fn default() -> Self {
        Self {
            search_range_ns: 50_000_000,
            search_step_ns: 1_000_000,
            robust_scale_px: 1.0,
            estimate_readout: true,
            estimate_bias: false,
            estimate_translation: false,
            readout_bounds: (0.5, 1.5),
            readout_start_ns: None,
            min_pairs: 3,
            min_points: 30,
            min_sensitivity_px_per_ms: 0.02,
            max_offset_std_ns: 500_000.0,
            iterations: 30,
        }
    }
}

impl SyncConfig {
    /// Checks every field; the error names the first one out of range.
    pub fn validate(&self) -> Result<(), SyncError> {
        let bad = |field| Err(SyncError::BadConfig(field));
        if self.search_range_ns < 0 || self.search_range_ns > 1_000_000_000 {
            return bad("search_range_ns must be in 0..=1 s");
        }
        if self.search_step_ns <= 0 {
            return bad("search_step_ns must be positive");
        }
        if 2 * (self.search_range_ns / self.search_step_ns) + 1 > MAX_GRID_POINTS as i64 {
            return bad("search_range_ns / search_step_ns gives more than 1001 grid points");
        }
        if !(self.robust_scale_px.is_finite() && self.robust_scale_px > 0.0) {
            return bad("robust_scale_px must be positive");
        }
        let (lo, hi) = self.readout_bounds;
        if !((0.0..=1.0).contains(&lo) && (1.0..=10.0).contains(&hi)) {
            return bad("readout_bounds must hold 1 within [0, 10]");
        }
        if matches!(self.readout_start_ns, Some(r) if !(0..=1_000_000_000).contains(&r)) {
            return bad("readout_start_ns must be in 0..=1 s");
        }
        if self.min_pairs < 2 {
            return bad("min_pairs must be at least 2 (the deviation is a jackknife over pairs)");
        }
        if !(self.min_sensitivity_px_per_ms.is_finite() && self.min_sensitivity_px_per_ms >= 0.0) {
            return bad("min_sensitivity_px_per_ms must be finite and not negative");
        }
        if self.max_offset_std_ns.is_nan() || self.max_offset_std_ns <= 0.0 {
            return bad("max_offset_std_ns must be positive");
        }
        if self.iterations == 0 || self.iterations > MAX_ITERATIONS {
            return bad("iterations must be in 1..=100");
        }
        Ok(())
    }
}

/// Why a pair was not taken or no estimate was given.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum SyncError {
    /// A configuration field is out of range (named).
    BadConfig(&'static str),
    /// Frame a of the pair is not a possible frame.
    FrameA(FrameError),
    /// Frame b of the pair is not a possible frame.
    FrameB(FrameError),
    /// Frame b does not start after frame a.
    FramesOutOfOrder,
    /// The gyro history does not cover the pair over the whole search range.
    Coverage(CoverageError),
    /// The pair's search window holds more gyro samples than the estimator can table.
    GyroTooDense,
    /// None of the pair's matches is finite and inside the frame.
    NoUsableMatches,
    /// The frames declare no readout and the configuration gives none to start from.
    NoReadout,
    /// Fewer usable pairs than the configuration needs.
    TooFewPairs {
        /// Usable pairs held.
        have: usize,
        /// Pairs needed.
        need: usize,
    },
    /// Fewer usable point matches than the configuration needs.
    TooFewPoints {
        /// Matches held in usable pairs.
        have: usize,
        /// Matches needed.
        need: usize,
    },
    /// The camera's motion does not tell the offset: 1 ms of offset moves the predicted
    /// points by this RMS, px, below the configured minimum. A still camera cannot tell it.
    MotionTooWeak {
        /// RMS movement of the predictions per ms of offset, px.
        sensitivity_px_per_ms: f64,
    },
    /// The best offset lies at the edge of the search range: the true one may be outside.
    AtSearchEdge {
        /// The edge reached, ns (gyro clock minus camera clock).
        offset_ns: i64,
    },
    /// The readout went to a bound of its allowed interval.
    ReadoutAtBound {
        /// The bound reached, ns.
        readout_ns: i64,
    },
    /// The pairs disagree: the offset's jackknife deviation is above the configured maximum.
    Uncertain {
        /// The offset's standard deviation, ns.
        offset_std_ns: f64,
    },
}

impl fmt::Display for SyncError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::BadConfig(field) => write!(f, "bad sync configuration: {field}"),
            Self::FrameA(e) => write!(f, "frame a: {e}"),
            Self::FrameB(e) => write!(f, "frame b: {e}"),
            Self::FramesOutOfOrder => f.write_str("frame b does not start after frame a"),
            Self::Coverage(e) => write!(f, "gyro over the pair's search window: {e}"),
            Self::GyroTooDense => f.write_str(
                "the pair's search window holds more than 1024 gyro samples (rate above 5 kHz or range too wide)",
            ),
            Self::NoUsableMatches => {
                f.write_str("no point match of the pair is finite and inside the frame")
            }
            Self::NoReadout => f.write_str(
                "the frames declare no rolling-shutter skew and no initial readout is configured",
            ),
            Self::TooFewPairs { have, need } => {
                write!(f, "{have} usable frame pairs, {need} needed")
            }
            Self::TooFewPoints { have, need } => {
                write!(f, "{have} usable point matches, {need} needed")
            }
            Self::MotionTooWeak { sensitivity_px_per_ms } => write!(
                f,
                "motion too weak to tell the offset: 1 ms moves the predictions by {sensitivity_px_per_ms:.4} px RMS"
            ),
            Self::AtSearchEdge { offset_ns } => write!(
                f,
                "the best offset ({offset_ns} ns) is at the edge of the search range; widen it"
            ),
            Self::ReadoutAtBound { readout_ns } => {
                write!(f, "the readout went to the bound of its interval ({readout_ns} ns)")
            }
            Self::Uncertain { offset_std_ns } => write!(
                f,
                "the pairs disagree: offset deviation {:.3} ms is above the maximum",
                offset_std_ns * 1e-6
            ),
        }
    }
}

impl core::error::Error for SyncError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_is_valid_and_each_bad_field_is_named() {
        assert_eq!(SyncConfig::default().validate(), Ok(()));
        let d = SyncConfig::default();
        for (bad, word) in [
            (SyncConfig { search_step_ns: 0, ..d }, "search_step_ns"),
            (SyncConfig { search_step_ns: 1_000, ..d }, "grid points"),
            (SyncConfig { robust_scale_px: f64::NAN, ..d }, "robust_scale_px"),
            (SyncConfig { readout_bounds: (1.1, 2.0), ..d }, "readout_bounds"),
            (SyncConfig { min_pairs: 1, ..d }, "min_pairs"),
            (SyncConfig { max_offset_std_ns: f64::NAN, ..d }, "max_offset_std_ns"),
            (SyncConfig { iterations: 0, ..d }, "iterations"),
        ] {
            match bad.validate() {
                Err(SyncError::BadConfig(field)) => assert!(field.contains(word), "{field}"),
                other => panic!("{word}: {other:?}"),
            }
        }
    }
}
