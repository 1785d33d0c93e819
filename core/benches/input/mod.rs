//! The benches' shared input: a 1 kHz gyro stream of smooth sinusoidal rates, a back camera at
//! 90° and two frames 33.3 ms apart with a 33 ms rolling-shutter skew.

use std::f64::consts::TAU;

use gyrofuse_core::{
    CameraModel, DeviceToCamera, Frame, GyroHistory, GyroSample, HistoryConfig, Intrinsics,
    LensFacing, ReadoutDirection, RowInstant,
};

/// History capacity: 2 s at 1 kHz.
pub const CAPACITY: usize = 2048;
/// The gyro stream's length, ms (one sample per ms).
const STREAM_MS: i64 = 1000;
/// Frame a's timestamp, well inside the stream.
const FRAME_A_NS: i64 = 400_000_000;
/// 30 fps.
const FRAME_INTERVAL_NS: i64 = 33_333_333;
const SKEW_NS: i64 = 33_000_000;
const EXPOSURE_NS: i64 = 5_000_000;

/// A 1 kHz stream of smooth rates around all three axes, 0.3 rad/s amplitude each.
pub fn history() -> Box<GyroHistory<CAPACITY>> {
    let mut history =
        Box::new(GyroHistory::new(HistoryConfig::default()).expect("default config is valid"));
    for ms in 0..=STREAM_MS {
        let t = ms as f64 * 1e-3;
        let rate = [
            0.3 * (TAU * 1.3 * t).sin(),
            0.3 * (TAU * 0.7 * t + 1.0).sin(),
            0.3 * (TAU * 0.9 * t).cos(),
        ];
        history.push(GyroSample::new(ms * 1_000_000, rate)).expect("synthetic samples are valid");
    }
    history
}

/// A back camera at 90° of `width` × `height` px, `fx = fy = 0.72·W`, centred principal point.
pub fn camera(width: u32, height: u32) -> CameraModel {
    let f = 0.72 * f64::from(width);
    let k = Intrinsics {
        fx: f,
        fy: f,
        cx: 0.5 * f64::from(width - 1),
        cy: 0.5 * f64::from(height - 1),
        skew: 0.0,
    };
    let orientation = DeviceToCamera::SensorOrientation { degrees: 90, facing: LensFacing::Back };
    CameraModel::from_stream_intrinsics(
        width,
        height,
        k,
        orientation,
        0,
        ReadoutDirection::TopToBottom,
        RowInstant::ExposureStart,
    )
    .expect("benchmark camera is valid")
}

/// Two consecutive frames, 33.3 ms apart.
pub fn frames() -> (Frame, Frame) {
    let frame = |number, timestamp_ns| Frame {
        number,
        timestamp_ns,
        exposure_ns: EXPOSURE_NS,
        rolling_shutter_skew_ns: SKEW_NS,
    };
    (frame(1, FRAME_A_NS), frame(2, FRAME_A_NS + FRAME_INTERVAL_NS))
}
