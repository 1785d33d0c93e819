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
    /// Checks the values are physically possible and that the end of the frame's exposure
    /// window (timestamp + skew + exposure) is a representable time.
    pub fn validate(&self) -> Result<(), FrameError> {
        self.validate_with_offset(0)
    }

    /// As [`Frame::validate`], with the window moved onto the gyro clock by `offset_ns` (gyro
    /// clock minus camera clock): a frame whose window leaves the i64 range there is refused
    /// with [`FrameError::TimeOverflow`].
    pub fn validate_with_offset(&self, offset_ns: i64) -> Result<(), FrameError> {
        if self.timestamp_ns < 0 {
            return Err(FrameError::NegativeTimestamp);
        }
        if !(0..=MAX_EXPOSURE_NS).contains(&self.exposure_ns) {
            return Err(FrameError::BadExposure);
        }
        if !(0..=MAX_SKEW_NS).contains(&self.rolling_shutter_skew_ns) {
            return Err(FrameError::BadSkew);
        }
        let start = self.timestamp_ns.checked_add(offset_ns).ok_or(FrameError::TimeOverflow)?;
        start
            .checked_add(self.exposure_ns)
            .and_then(|t| t.checked_add(self.rolling_shutter_skew_ns))
            .ok_or(FrameError::TimeOverflow)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_that_leave_the_time_range_are_refused() {
        let f =
            Frame { number: 1, timestamp_ns: i64::MAX, exposure_ns: 0, rolling_shutter_skew_ns: 0 };
        assert_eq!(f.validate(), Ok(()), "the window is one instant");
        assert_eq!(Frame { exposure_ns: 1, ..f }.validate(), Err(FrameError::TimeOverflow));
        assert_eq!(
            Frame { rolling_shutter_skew_ns: 1, ..f }.validate(),
            Err(FrameError::TimeOverflow)
        );
        let g = Frame {
            timestamp_ns: i64::MAX - 100,
            exposure_ns: 50,
            rolling_shutter_skew_ns: 50,
            ..f
        };
        assert_eq!(g.validate(), Ok(()));
        assert_eq!(g.validate_with_offset(1), Err(FrameError::TimeOverflow));
        assert_eq!(g.validate_with_offset(-1_000), Ok(()));
        assert_eq!(
            Frame { timestamp_ns: 5, ..f }.validate_with_offset(i64::MIN),
            Ok(()),
            "far negative is still a time"
        );
    }
}
