//! Frames as the camera reports them: `android.sensor.timestamp` (start of exposure of the
//! first row, ns), exposure time and rolling-shutter skew (ns), and the frame number.

use core::fmt;

/// Largest accepted exposure time: 30 s.
pub const MAX_EXPOSURE_NS: i64 = 30_000_000_000;
/// Largest accepted rolling-shutter skew: 1 s.
pub const MAX_SKEW_NS: i64 = 1_000_000_000;

/// One frame's capture result.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Frame {
    /// Frame number as the source numbers it (the HAL dump counts from 1).
    pub number: u64,
    /// `android.sensor.timestamp`: start of exposure of the first row, ns, camera clock.
    pub timestamp_ns: i64,
    /// `android.sensor.exposureTime`, ns.
    pub exposure_ns: i64,
    /// `android.sensor.rollingShutterSkew`: first-row to one-past-last-row exposure start, ns
    /// (0 for a global shutter).
    pub rolling_shutter_skew_ns: i64,
}

/// Why a frame was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum FrameError {
    /// `timestamp_ns` < 0.
    NegativeTimestamp,
    /// Exposure < 0 or above [`MAX_EXPOSURE_NS`].
    BadExposure,
    /// Skew < 0 or above [`MAX_SKEW_NS`].
    BadSkew,
    /// Timestamp plus offsets leaves the i64 range.
    TimeOverflow,
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NegativeTimestamp => "frame timestamp is negative",
            Self::BadExposure => "exposure time is negative or above 30 s",
            Self::BadSkew => "rolling-shutter skew is negative or above 1 s",
            Self::TimeOverflow => "frame time plus offsets overflows i64 nanoseconds",
        })
    }
}

impl core::error::Error for FrameError {}

impl Frame {
    /// Checks the values are physically possible.
    pub fn validate(&self) -> Result<(), FrameError> {
        if self.timestamp_ns < 0 {
            return Err(FrameError::NegativeTimestamp);
        }
        if !(0..=MAX_EXPOSURE_NS).contains(&self.exposure_ns) {
            return Err(FrameError::BadExposure);
        }
        if !(0..=MAX_SKEW_NS).contains(&self.rolling_shutter_skew_ns) {
            return Err(FrameError::BadSkew);
        }
        Ok(())
    }
}
