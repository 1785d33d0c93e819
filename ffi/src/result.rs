//! Result codes of the C API and their messages. Numbers are stable and grouped by area:
//! 0 success, 1xx arguments, 2xx gyro samples, 3xx frames and frame pairs, 4xx the network
//! (feature `network`), 5xx gyro–camera sync, 9xx internal.
//! A retired number is never reused. 1000–1099 are reserved for the `GYROFUSE_HAL_*` codes of
//! the HAL glue (`android-shim/hal/`), which shares this numbering. This module maps core errors to
//! codes; it does not
//! decide when an error happens.

use core::ffi::CStr;

use gyrofuse_core::{CoverageError, FieldError, GyroRejectReason, PairError};

/// Outcome of a gyrofuse call. `GYROFUSE_OK` (0) is success; every other value is an error
/// whose message `gyrofuse_result_message` gives.
#[allow(non_camel_case_types)] // The C name: cbindgen copies it into the header.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum gyrofuse_result {
    /// Success.
    GYROFUSE_OK = 0,
    /// A required pointer argument is NULL.
    GYROFUSE_NULL_POINTER = 100,
    /// A length is not a whole number of elements or records, or overflows.
    GYROFUSE_BAD_LENGTH = 101,
    /// The output buffer is too small for the result.
    GYROFUSE_BUFFER_TOO_SMALL = 102,
    /// The configuration is invalid (stream size, intrinsics, orientation, patches, ...).
    GYROFUSE_BAD_CONFIG = 103,
    /// The pyramid level is above 12 or leaves no pixel.
    GYROFUSE_BAD_LEVEL = 104,
    /// The width and height given are not the level's size.
    GYROFUSE_SIZE_MISMATCH = 105,
    /// The row stride is shorter than a row.
    GYROFUSE_STRIDE_TOO_SMALL = 106,
    /// The field direction is not one of `GYROFUSE_DIRECTION_*`.
    GYROFUSE_BAD_DIRECTION = 107,
    /// An image plane's channel count is not 1..=4.
    GYROFUSE_BAD_CHANNELS = 108,
    /// The warp border mode is not one of `GYROFUSE_BORDER_*`.
    GYROFUSE_BAD_BORDER = 109,
    /// A buffer is unusable: misaligned for its element type, or overlapping another buffer of
    /// the same call (JNI: also not direct, read-only, or not in native byte order).
    GYROFUSE_BAD_BUFFER = 110,
    /// The engine pointer is not a live engine: freed already, or not from
    /// `gyrofuse_engine_new` (its magic word is missing; a best-effort check, docs/c-api.md).
    GYROFUSE_BAD_HANDLE = 111,
    /// A gyro sample has a negative timestamp.
    GYROFUSE_GYRO_NEGATIVE_TIMESTAMP = 200,
    /// A gyro sample has a NaN or infinite rate.
    GYROFUSE_GYRO_NON_FINITE_RATE = 201,
    /// A gyro sample's rate is beyond the configured `max_abs_rate`.
    GYROFUSE_GYRO_ABSURD_RATE = 202,
    /// A gyro sample is older than the newest held sample (found when the queue is drained).
    GYROFUSE_GYRO_OUT_OF_ORDER = 203,
    /// A gyro sample repeats a held time with other rates (found when the queue is drained).
    GYROFUSE_GYRO_CONFLICTING_DUPLICATE = 204,
    /// The sensor queue was full: the samples that did not fit were dropped and counted.
    GYROFUSE_GYRO_QUEUE_FULL = 205,
    /// A sensor event record's `version` field is not 104.
    GYROFUSE_GYRO_BAD_EVENT = 206,
    /// Another thread was pushing gyro samples into this engine at the same moment: this push
    /// queued nothing (one producer at a time; the call may be retried).
    GYROFUSE_GYRO_CONCURRENT_PRODUCER = 207,
    /// A gyro sample's time is more than `GYROFUSE_MAX_SAMPLE_LEAD_NS` after the newest sample
    /// or frame pushed (for example t = INT64_MAX); after a clock jump, reset the engine.
    GYROFUSE_GYRO_IMPLAUSIBLE_TIME = 208,
    /// A frame number of the pair is not among the last 64 frames pushed.
    GYROFUSE_UNKNOWN_FRAME = 300,
    /// The gyro samples held do not cover the pair's exposure window (yet, or any more).
    GYROFUSE_NOT_COVERED = 301,
    /// The gyro samples inside the pair's window have a gap above `max_gap_ns`.
    GYROFUSE_GAP = 302,
    /// A frame's timestamp, exposure or skew is impossible, or overflows with the offsets.
    GYROFUSE_BAD_FRAME = 303,
    /// The model file could not be read (missing, unreadable, or a path that is not UTF-8).
    GYROFUSE_MODEL_UNREADABLE = 400,
    /// The bytes are not a GyroFlow+ ONNX model of gyrofuse's contract: not ONNX, or inputs,
    /// outputs, element types, shapes or `gyrofuse.*` metadata other than the runtime takes.
    GYROFUSE_MODEL_INVALID = 401,
    /// The model uses operators tract does not implement.
    GYROFUSE_MODEL_UNSUPPORTED = 402,
    /// tract could not analyse, type or optimise the model.
    GYROFUSE_MODEL_LOAD_FAILED = 403,
    /// tract failed while running the model.
    GYROFUSE_MODEL_RUN_FAILED = 404,
    /// The engine's `field_mode` is not the gyro field mode the model was trained with.
    GYROFUSE_MODEL_FIELD_MODE = 405,
    /// The model's thread pool could not be started.
    GYROFUSE_MODEL_THREADS = 406,
    /// The library was built without the `model` feature: no network calls.
    GYROFUSE_MODEL_NOT_BUILT = 407,
    /// The engine was made without sync (`gyrofuse_engine_new`, not `gyrofuse_engine_new_with_sync`).
    GYROFUSE_SYNC_NOT_ENABLED = 500,
    /// The luma plane is larger than the sync configuration's `max_plane_width` × `max_plane_height`.
    GYROFUSE_SYNC_PLANE_TOO_LARGE = 501,
    /// The tracker cannot use the luma planes (empty, or too small for its pyramid and window).
    GYROFUSE_SYNC_BAD_PLANE = 502,
    /// The plane-to-stream scale is not finite and positive.
    GYROFUSE_SYNC_BAD_SCALE = 503,
    /// Frame b of the sync pair does not start after frame a.
    GYROFUSE_SYNC_FRAMES_OUT_OF_ORDER = 504,
    /// No match of the pair is finite and inside the frame (the tracker found none): the pair is not held.
    GYROFUSE_SYNC_NO_USABLE_MATCHES = 505,
    /// The frames declare no rolling-shutter skew and the sync configuration gives no readout to start from.
    GYROFUSE_SYNC_NO_READOUT = 506,
    /// Sync refused: fewer usable frame pairs (covered by the gyro history) than `min_pairs`.
    GYROFUSE_SYNC_TOO_FEW_PAIRS = 507,
    /// Sync refused: fewer usable point matches than `min_points`.
    GYROFUSE_SYNC_TOO_FEW_POINTS = 508,
    /// Sync refused: the camera's motion does not tell the offset (still, or turning at a steady rate).
    GYROFUSE_SYNC_MOTION_TOO_WEAK = 509,
    /// Sync refused: the best offset is at the edge of the search range (widen `search_range_ns`).
    GYROFUSE_SYNC_AT_SEARCH_EDGE = 510,
    /// Sync refused: the readout went to a bound of its allowed interval.
    GYROFUSE_SYNC_READOUT_AT_BOUND = 511,
    /// Sync refused: the pairs disagree, the offset's deviation is above `max_offset_std_ns`.
    GYROFUSE_SYNC_UNCERTAIN = 512,
    /// Sync refused: a pair's search window holds more gyro samples than the estimator tables (a rate above 5 kHz or a range too wide).
    GYROFUSE_SYNC_GYRO_TOO_DENSE = 513,
    /// The estimate given to `gyrofuse_engine_sync_apply` is impossible (offset beyond `GYROFUSE_MAX_TIME_OFFSET_NS`, readout outside 0..=1 s), or a held frame would be impossible with it.
    GYROFUSE_SYNC_BAD_ESTIMATE = 514,
    /// A bug in gyrofuse was caught (a panic); the engine is still usable.
    GYROFUSE_PANIC = 900,
    /// An error gyrofuse does not know how to classify (a bug).
    GYROFUSE_INTERNAL = 901,
    /// An allocation failed (nothing was changed).
    GYROFUSE_OUT_OF_MEMORY = 902,
}

use gyrofuse_result::*;

impl gyrofuse_result {
    /// Every code, in numeric order.
    pub(crate) const ALL: [Self; 52] = [
        GYROFUSE_OK,
        GYROFUSE_NULL_POINTER,
        GYROFUSE_BAD_LENGTH,
        GYROFUSE_BUFFER_TOO_SMALL,
        GYROFUSE_BAD_CONFIG,
        GYROFUSE_BAD_LEVEL,
        GYROFUSE_SIZE_MISMATCH,
        GYROFUSE_STRIDE_TOO_SMALL,
        GYROFUSE_BAD_DIRECTION,
        GYROFUSE_BAD_CHANNELS,
        GYROFUSE_BAD_BORDER,
        GYROFUSE_BAD_BUFFER,
        GYROFUSE_BAD_HANDLE,
        GYROFUSE_GYRO_NEGATIVE_TIMESTAMP,
        GYROFUSE_GYRO_NON_FINITE_RATE,
        GYROFUSE_GYRO_ABSURD_RATE,
        GYROFUSE_GYRO_OUT_OF_ORDER,
        GYROFUSE_GYRO_CONFLICTING_DUPLICATE,
        GYROFUSE_GYRO_QUEUE_FULL,
        GYROFUSE_GYRO_BAD_EVENT,
        GYROFUSE_GYRO_CONCURRENT_PRODUCER,
        GYROFUSE_GYRO_IMPLAUSIBLE_TIME,
        GYROFUSE_UNKNOWN_FRAME,
        GYROFUSE_NOT_COVERED,
        GYROFUSE_GAP,
        GYROFUSE_BAD_FRAME,
        GYROFUSE_MODEL_UNREADABLE,
        GYROFUSE_MODEL_INVALID,
        GYROFUSE_MODEL_UNSUPPORTED,
        GYROFUSE_MODEL_LOAD_FAILED,
        GYROFUSE_MODEL_RUN_FAILED,
        GYROFUSE_MODEL_FIELD_MODE,
        GYROFUSE_MODEL_THREADS,
        GYROFUSE_MODEL_NOT_BUILT,
        GYROFUSE_SYNC_NOT_ENABLED,
        GYROFUSE_SYNC_PLANE_TOO_LARGE,
        GYROFUSE_SYNC_BAD_PLANE,
        GYROFUSE_SYNC_BAD_SCALE,
        GYROFUSE_SYNC_FRAMES_OUT_OF_ORDER,
        GYROFUSE_SYNC_NO_USABLE_MATCHES,
        GYROFUSE_SYNC_NO_READOUT,
        GYROFUSE_SYNC_TOO_FEW_PAIRS,
        GYROFUSE_SYNC_TOO_FEW_POINTS,
        GYROFUSE_SYNC_MOTION_TOO_WEAK,
        GYROFUSE_SYNC_AT_SEARCH_EDGE,
        GYROFUSE_SYNC_READOUT_AT_BOUND,
        GYROFUSE_SYNC_UNCERTAIN,
        GYROFUSE_SYNC_GYRO_TOO_DENSE,
        GYROFUSE_SYNC_BAD_ESTIMATE,
        GYROFUSE_PANIC,
        GYROFUSE_INTERNAL,
        GYROFUSE_OUT_OF_MEMORY,
    ];

    /// The code with number `n`, if there is one (C may pass any int).
    pub fn from_number(n: i64) -> Option<Self> {
        Self::ALL.into_iter().find(|c| *c as i64 == n)
    }

    /// The static, NUL-terminated English message of this code.
    pub fn message(self) -> &'static CStr {
        match self {
            GYROFUSE_OK => c"success",
            GYROFUSE_NULL_POINTER => c"a required pointer argument is NULL",
            GYROFUSE_BAD_LENGTH => c"a length is not a whole number of elements or records",
            GYROFUSE_BUFFER_TOO_SMALL => c"the output buffer is too small",
            GYROFUSE_BAD_CONFIG => c"the engine configuration is invalid",
            GYROFUSE_BAD_LEVEL => c"pyramid level must be 0..=12 and leave at least one pixel",
            GYROFUSE_SIZE_MISMATCH => c"width and height are not the size of the pyramid level",
            GYROFUSE_STRIDE_TOO_SMALL => c"row stride is shorter than a row",
            GYROFUSE_BAD_DIRECTION => c"field direction is not a GYROFUSE_DIRECTION_* value",
            GYROFUSE_BAD_CHANNELS => c"image planes need 1..=4 channels",
            GYROFUSE_BAD_BORDER => c"warp border is not a GYROFUSE_BORDER_* value",
            GYROFUSE_BAD_BUFFER => {
                c"a buffer is misaligned, overlaps another, or is not a usable direct buffer"
            }
            GYROFUSE_BAD_HANDLE => {
                c"the engine pointer is not a live engine (freed, or not from gyrofuse_engine_new)"
            }
            GYROFUSE_GYRO_NEGATIVE_TIMESTAMP => c"gyro sample has a negative timestamp",
            GYROFUSE_GYRO_NON_FINITE_RATE => c"gyro sample has a non-finite rate",
            GYROFUSE_GYRO_ABSURD_RATE => c"gyro rate beyond the configured limit",
            GYROFUSE_GYRO_OUT_OF_ORDER => c"gyro sample older than the newest held sample",
            GYROFUSE_GYRO_CONFLICTING_DUPLICATE => {
                c"gyro sample repeats a held time with other rates"
            }
            GYROFUSE_GYRO_QUEUE_FULL => c"sensor queue full: samples dropped and counted",
            GYROFUSE_GYRO_BAD_EVENT => c"sensor event record version is not 104",
            GYROFUSE_GYRO_CONCURRENT_PRODUCER => {
                c"another thread was pushing gyro samples at the same time: nothing queued"
            }
            GYROFUSE_GYRO_IMPLAUSIBLE_TIME => {
                c"gyro sample time too far after the newest sample or frame"
            }
            GYROFUSE_UNKNOWN_FRAME => c"frame number not among the last 64 frames pushed",
            GYROFUSE_NOT_COVERED => c"gyro samples do not cover the frame pair's window",
            GYROFUSE_GAP => c"gyro gap inside the frame pair's window",
            GYROFUSE_BAD_FRAME => c"frame timestamp, exposure or skew is impossible",
            GYROFUSE_MODEL_UNREADABLE => c"the model file could not be read",
            GYROFUSE_MODEL_INVALID => c"not a GyroFlow+ ONNX model of gyrofuse's contract",
            GYROFUSE_MODEL_UNSUPPORTED => c"the model uses operators tract does not implement",
            GYROFUSE_MODEL_LOAD_FAILED => c"tract could not prepare the model",
            GYROFUSE_MODEL_RUN_FAILED => c"running the model failed",
            GYROFUSE_MODEL_FIELD_MODE => {
                c"the engine's field mode is not the model's gyro field mode"
            }
            GYROFUSE_MODEL_THREADS => c"the model's thread pool could not be started",
            GYROFUSE_MODEL_NOT_BUILT => c"the library was built without the model feature",
            GYROFUSE_SYNC_NOT_ENABLED => {
                c"sync is not enabled: make the engine with gyrofuse_engine_new_with_sync"
            }
            GYROFUSE_SYNC_PLANE_TOO_LARGE => {
                c"the luma plane is larger than the sync configuration's maximum plane size"
            }
            GYROFUSE_SYNC_BAD_PLANE => {
                c"the tracker cannot use the luma planes (empty or too small for its pyramid)"
            }
            GYROFUSE_SYNC_BAD_SCALE => {
                c"the plane-to-stream scale must be finite and positive"
            }
            GYROFUSE_SYNC_FRAMES_OUT_OF_ORDER => {
                c"sync pair: frame b does not start after frame a"
            }
            GYROFUSE_SYNC_NO_USABLE_MATCHES => {
                c"no point match of the pair is finite and inside the frame: pair not held"
            }
            GYROFUSE_SYNC_NO_READOUT => {
                c"the frames declare no rolling-shutter skew and no initial readout is configured"
            }
            GYROFUSE_SYNC_TOO_FEW_PAIRS => {
                c"sync refused: too few frame pairs covered by the gyro history"
            }
            GYROFUSE_SYNC_TOO_FEW_POINTS => {
                c"sync refused: too few point matches"
            }
            GYROFUSE_SYNC_MOTION_TOO_WEAK => {
                c"sync refused: motion too weak to tell the offset (still or steadily turning camera)"
            }
            GYROFUSE_SYNC_AT_SEARCH_EDGE => {
                c"sync refused: the best offset is at the edge of the search range"
            }
            GYROFUSE_SYNC_READOUT_AT_BOUND => {
                c"sync refused: the readout went to a bound of its allowed interval"
            }
            GYROFUSE_SYNC_UNCERTAIN => {
                c"sync refused: the pairs disagree (offset deviation above the maximum)"
            }
            GYROFUSE_SYNC_GYRO_TOO_DENSE => {
                c"sync refused: too many gyro samples in a pair's search window"
            }
            GYROFUSE_SYNC_BAD_ESTIMATE => {
                c"the sync estimate is impossible (offset or readout out of range)"
            }
            GYROFUSE_PANIC => c"internal error: a panic was caught",
            GYROFUSE_INTERNAL => c"internal error: unclassified failure",
            GYROFUSE_OUT_OF_MEMORY => c"an allocation failed",
        }
    }

    /// Whether this is `GYROFUSE_OK`.
    pub fn is_ok(self) -> bool {
        self == GYROFUSE_OK
    }
}

impl From<GyroRejectReason> for gyrofuse_result {
    fn from(r: GyroRejectReason) -> Self {
        match r {
            GyroRejectReason::NegativeTimestamp => GYROFUSE_GYRO_NEGATIVE_TIMESTAMP,
            GyroRejectReason::NonFiniteRate => GYROFUSE_GYRO_NON_FINITE_RATE,
            GyroRejectReason::AbsurdRate => GYROFUSE_GYRO_ABSURD_RATE,
            GyroRejectReason::OutOfOrder { .. } => GYROFUSE_GYRO_OUT_OF_ORDER,
            GyroRejectReason::ConflictingDuplicate => GYROFUSE_GYRO_CONFLICTING_DUPLICATE,
            _ => GYROFUSE_INTERNAL,
        }
    }
}

impl From<PairError> for gyrofuse_result {
    fn from(e: PairError) -> Self {
        match e {
            PairError::FrameA(_) | PairError::FrameB(_) => GYROFUSE_BAD_FRAME,
            PairError::Coverage(CoverageError::Gap { .. }) => GYROFUSE_GAP,
            PairError::Coverage(_) => GYROFUSE_NOT_COVERED,
            _ => GYROFUSE_INTERNAL,
        }
    }
}

impl From<FieldError> for gyrofuse_result {
    fn from(e: FieldError) -> Self {
        match e {
            FieldError::Pair(p) => p.into(),
            FieldError::BadLevel => GYROFUSE_BAD_LEVEL,
            FieldError::SizeMismatch { .. } => GYROFUSE_SIZE_MISMATCH,
            FieldError::StrideTooSmall => GYROFUSE_STRIDE_TOO_SMALL,
            FieldError::BufferTooSmall { .. } => GYROFUSE_BUFFER_TOO_SMALL,
            FieldError::BadChannels => GYROFUSE_BAD_CHANNELS,
            _ => GYROFUSE_INTERNAL,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_stable_and_round_trip() {
        assert_eq!(GYROFUSE_OK as i32, 0);
        assert_eq!(GYROFUSE_NULL_POINTER as i32, 100);
        assert_eq!(GYROFUSE_GYRO_QUEUE_FULL as i32, 205);
        assert_eq!(GYROFUSE_UNKNOWN_FRAME as i32, 300);
        assert_eq!(GYROFUSE_MODEL_UNREADABLE as i32, 400);
        assert_eq!(GYROFUSE_MODEL_NOT_BUILT as i32, 407);
        assert_eq!(GYROFUSE_PANIC as i32, 900);
        assert_eq!(GYROFUSE_BAD_HANDLE as i32, 111);
        assert_eq!(GYROFUSE_GYRO_CONCURRENT_PRODUCER as i32, 207);
        assert_eq!(GYROFUSE_GYRO_IMPLAUSIBLE_TIME as i32, 208);
        assert_eq!(GYROFUSE_OUT_OF_MEMORY as i32, 902);
        assert_eq!(GYROFUSE_SYNC_NOT_ENABLED as i32, 500);
        assert_eq!(GYROFUSE_SYNC_BAD_ESTIMATE as i32, 514);
        for c in gyrofuse_result::ALL {
            assert_eq!(gyrofuse_result::from_number(c as i64), Some(c));
            assert!(!c.message().to_bytes().is_empty());
        }
        assert_eq!(gyrofuse_result::from_number(42), None);
    }
}
