//! The engine configuration as C fills it ([`gyrofuse_config`]) and its checked conversion into
//! the core's camera model, field settings and history configuration. Enumerations are plain
//! `uint32_t` with `GYROFUSE_*` constants, not C enums, so that no value C writes can be an
//! invalid Rust enum; an unknown value is `GYROFUSE_BAD_CONFIG`.

use gyrofuse_core::patches::PatchLayoutError;
use gyrofuse_core::{
    AndroidCameraMetadata, CameraModel, DeviceToCamera, FieldMode, FieldSettings, HistoryConfig,
    Integrator, Intrinsics, LandingRow, LensFacing, PatchAnchor, PatchLayout, RateModel,
    ReadoutDirection, Rect, RowInstant,
};

use crate::result::gyrofuse_result::{self, GYROFUSE_BAD_CONFIG};

/// `lens_facing`: front camera (`ACAMERA_LENS_FACING_FRONT`).
pub const GYROFUSE_LENS_FACING_FRONT: i32 = 0;
/// `lens_facing`: back camera (`ACAMERA_LENS_FACING_BACK`).
pub const GYROFUSE_LENS_FACING_BACK: i32 = 1;
/// `readout_direction`: row 0 is read first.
pub const GYROFUSE_READOUT_TOP_TO_BOTTOM: u32 = 0;
/// `readout_direction`: the last row is read first.
pub const GYROFUSE_READOUT_BOTTOM_TO_TOP: u32 = 1;
/// `row_instant`: a row is taken at the start of its exposure.
pub const GYROFUSE_ROW_INSTANT_EXPOSURE_START: u32 = 0;
/// `row_instant`: a row is taken at the middle of its exposure.
pub const GYROFUSE_ROW_INSTANT_MID_EXPOSURE: u32 = 1;
/// `patch_anchor`: a patch's rotation is taken at the centre of its band of rows.
pub const GYROFUSE_PATCH_ANCHOR_CENTER: u32 = 0;
/// `patch_anchor`: at the first row of its band (the authors' choice).
pub const GYROFUSE_PATCH_ANCHOR_START: u32 = 1;
/// `field_mode`: rotations SLERPed between patch centres, per row.
pub const GYROFUSE_FIELD_MODE_SLERP: u32 = 0;
/// `field_mode`: one homography per band of rows (the authors' field).
pub const GYROFUSE_FIELD_MODE_BANDED: u32 = 1;
/// `field_mode`: an integrated rotation for every row.
pub const GYROFUSE_FIELD_MODE_PER_ROW: u32 = 2;
/// `integrator`: physically ordered product, rate linear between samples (default).
pub const GYROFUSE_INTEGRATOR_EXACT_LINEAR: u32 = 0;
/// `integrator`: physically ordered product, rate held until the next sample.
pub const GYROFUSE_INTEGRATOR_EXACT_HOLD: u32 = 1;
/// `integrator`: the authors' released integrator, for parity with their data.
pub const GYROFUSE_INTEGRATOR_OFFICIAL: u32 = 2;
/// `gyro_sensor_type`: take `ASENSOR_TYPE_GYROSCOPE` (4) events, skip uncalibrated ones.
pub const GYROFUSE_GYRO_CALIBRATED: u32 = 0;
/// `gyro_sensor_type`: take `ASENSOR_TYPE_GYROSCOPE_UNCALIBRATED` (16) events (raw rate).
pub const GYROFUSE_GYRO_UNCALIBRATED: u32 = 1;
/// `landing_row`: row y of one frame is paired with row y of the other (the paper's field).
pub const GYROFUSE_LANDING_ROW_SAME: u32 = 0;
/// `landing_row`: the row where each pixel lands in the other frame is solved per pixel (more
/// accurate with a rolling shutter, at a few times the cost of the field: docs/benchmarks.md).
pub const GYROFUSE_LANDING_ROW_SOLVED: u32 = 1;
/// `history_capacity`: 2048 gyro samples (2 s at 1 kHz), 64 KiB.
pub const GYROFUSE_HISTORY_2048: u32 = 2048;
/// `history_capacity`: 8192 gyro samples (8 s at 1 kHz), 256 KiB: the default.
pub const GYROFUSE_HISTORY_8192: u32 = 8192;
/// `history_capacity`: 16384 gyro samples (16 s at 1 kHz, or 4 s of a 4 kHz gyroscope), 512 KiB.
pub const GYROFUSE_HISTORY_16384: u32 = 16384;
/// The number of patches of `gyrofuse_config_default`: 14, the core's default.
pub const GYROFUSE_DEFAULT_PATCHES: u32 = 14;
/// The most patches a configuration may ask for.
pub const GYROFUSE_MAX_PATCHES: u32 = 64;

/// Engine configuration. Start from `gyrofuse_config_default()` and set the stream size, the
/// intrinsics and the readout time. Rectangles are `{left, top, width, height}` in pixels, as
/// the NDK's `int32[4]` camera metadata; flags are 0 (false) or non-zero (true).
#[allow(non_camel_case_types)] // The C name.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct gyrofuse_config {
    /// Stream (output image) width, px, 1..=65535.
    pub stream_width: u32,
    /// Stream height, px, 1..=65535.
    pub stream_height: u32,
    /// Non-zero: use `stream_intrinsics`, already at the stream size; zero: derive them from the
    /// Android metadata below.
    pub intrinsics_at_stream_size: u32,
    /// `{fx, fy, cx, cy, skew}` at the stream size, px, origin at the centre of pixel (0, 0).
    pub stream_intrinsics: [f64; 5],
    /// `ACAMERA_LENS_INTRINSIC_CALIBRATION` `{fx, fy, cx, cy, s}` (pre-correction array px).
    pub intrinsic_calibration: [f64; 5],
    /// `ACAMERA_SENSOR_INFO_PRE_CORRECTION_ACTIVE_ARRAY_SIZE`.
    pub pre_correction_active_array: [f64; 4],
    /// `ACAMERA_SENSOR_INFO_ACTIVE_ARRAY_SIZE`.
    pub active_array: [f64; 4],
    /// Non-zero: `crop_region` holds `ACAMERA_SCALER_CROP_REGION`; zero: the whole array.
    pub has_crop_region: u32,
    /// `ACAMERA_SCALER_CROP_REGION` (active-array px).
    pub crop_region: [f64; 4],
    /// `ACAMERA_SENSOR_ORIENTATION`, degrees: 0, 90, 180 or 270.
    pub sensor_orientation: u32,
    /// `ACAMERA_LENS_FACING`: `GYROFUSE_LENS_FACING_FRONT` (0) or `_BACK` (1).
    pub lens_facing: i32,
    /// Non-zero: use `pose_rotation` instead of orientation and facing.
    pub has_pose_rotation: u32,
    /// `ACAMERA_LENS_POSE_ROTATION` `{x, y, z, w}`, a unit quaternion.
    pub pose_rotation: [f64; 4],
    /// Rolling-shutter readout, first row to one past the last, ns: used for frames pushed
    /// without a skew.
    pub readout_ns: i64,
    /// Gyro clock minus camera clock, ns.
    pub gyro_time_offset_ns: i64,
    /// `GYROFUSE_READOUT_*`.
    pub readout_direction: u32,
    /// `GYROFUSE_ROW_INSTANT_*`.
    pub row_instant: u32,
    /// Row patches per frame, 1..=64 (default 14).
    pub patches: u32,
    /// `GYROFUSE_PATCH_ANCHOR_*`.
    pub patch_anchor: u32,
    /// `GYROFUSE_FIELD_MODE_*`.
    pub field_mode: u32,
    /// `GYROFUSE_INTEGRATOR_*`.
    pub integrator: u32,
    /// Longest spacing between gyro samples that still counts as continuous, ns (default 20 ms).
    pub max_gap_ns: i64,
    /// Largest plausible |rate| per axis, rad/s (default 70); larger samples are rejected.
    pub max_abs_rate: f64,
    /// `GYROFUSE_GYRO_*`: which sensor type `gyrofuse_engine_push_sensor_events` takes.
    pub gyro_sensor_type: u32,
    /// `GYROFUSE_LANDING_ROW_*`: which row of the other frame a pixel's field uses (default
    /// `GYROFUSE_LANDING_ROW_SAME`). Applies to fields; warps and homographies are unchanged.
    pub landing_row: u32,
    /// Gyro samples the history holds: `GYROFUSE_HISTORY_2048`, `_8192` (default) or `_16384`
    /// (32 bytes each); older samples are dropped and counted. A frame pair needs its whole
    /// window in the history.
    pub history_capacity: u32,
}

/// What a valid configuration turns into.
#[derive(Clone, Copy, Debug)]
pub struct Checked {
    /// The camera.
    pub camera: CameraModel,
    /// Integrator, layout, field mode.
    pub settings: FieldSettings,
    /// Gap and rate limits of the history.
    pub history: HistoryConfig,
    /// Readout used for frames without a skew, ns.
    pub readout_ns: i64,
    /// Whether sensor events of the uncalibrated type are taken (instead of calibrated).
    pub uncalibrated: bool,
    /// History capacity, samples (one of the `GYROFUSE_HISTORY_*`).
    pub history_capacity: u32,
}

impl gyrofuse_config {
    /// The defaults: no stream size or intrinsics (they must be set), back camera at 0°, top to
    /// bottom, rows at exposure start, 14 patches at band centres, SLERP field, exact linear
    /// integrator, 20 ms gap, 70 rad/s, calibrated gyroscope: the core's defaults.
    pub const DEFAULT: Self = Self {
        stream_width: 0,
        stream_height: 0,
        intrinsics_at_stream_size: 0,
        stream_intrinsics: [0.0; 5],
        intrinsic_calibration: [0.0; 5],
        pre_correction_active_array: [0.0; 4],
        active_array: [0.0; 4],
        has_crop_region: 0,
        crop_region: [0.0; 4],
        sensor_orientation: 0,
        lens_facing: GYROFUSE_LENS_FACING_BACK,
        has_pose_rotation: 0,
        pose_rotation: [0.0, 0.0, 0.0, 1.0],
        readout_ns: 0,
        gyro_time_offset_ns: 0,
        readout_direction: GYROFUSE_READOUT_TOP_TO_BOTTOM,
        row_instant: GYROFUSE_ROW_INSTANT_EXPOSURE_START,
        patches: GYROFUSE_DEFAULT_PATCHES,
        patch_anchor: GYROFUSE_PATCH_ANCHOR_CENTER,
        field_mode: GYROFUSE_FIELD_MODE_SLERP,
        integrator: GYROFUSE_INTEGRATOR_EXACT_LINEAR,
        max_gap_ns: 20_000_000,
        max_abs_rate: 70.0,
        gyro_sensor_type: GYROFUSE_GYRO_CALIBRATED,
        landing_row: GYROFUSE_LANDING_ROW_SAME,
        history_capacity: GYROFUSE_HISTORY_8192,
    };

    /// Checks every field and builds the core objects.
    pub fn check(&self) -> Result<Checked, gyrofuse_result> {
        let bad = |_| GYROFUSE_BAD_CONFIG;
        let device_to_camera = if self.has_pose_rotation != 0 {
            DeviceToCamera::PoseRotation(self.pose_rotation)
        } else {
            let facing = match self.lens_facing {
                GYROFUSE_LENS_FACING_FRONT => LensFacing::Front,
                GYROFUSE_LENS_FACING_BACK => LensFacing::Back,
                _ => return Err(GYROFUSE_BAD_CONFIG),
            };
            DeviceToCamera::SensorOrientation { degrees: self.sensor_orientation, facing }
        };
        let readout_direction = match self.readout_direction {
            GYROFUSE_READOUT_TOP_TO_BOTTOM => ReadoutDirection::TopToBottom,
            GYROFUSE_READOUT_BOTTOM_TO_TOP => ReadoutDirection::BottomToTop,
            _ => return Err(GYROFUSE_BAD_CONFIG),
        };
        let row_instant = match self.row_instant {
            GYROFUSE_ROW_INSTANT_EXPOSURE_START => RowInstant::ExposureStart,
            GYROFUSE_ROW_INSTANT_MID_EXPOSURE => RowInstant::MidExposure,
            _ => return Err(GYROFUSE_BAD_CONFIG),
        };
        let camera = if self.intrinsics_at_stream_size != 0 {
            let [fx, fy, cx, cy, skew] = self.stream_intrinsics;
            CameraModel::from_stream_intrinsics(
                self.stream_width,
                self.stream_height,
                Intrinsics { fx, fy, cx, cy, skew },
                device_to_camera,
                self.gyro_time_offset_ns,
                readout_direction,
                row_instant,
            )
        } else {
            let rect = |r: [f64; 4]| Rect::new(r[0], r[1], r[2], r[3]);
            CameraModel::from_android(&AndroidCameraMetadata {
                stream_width: self.stream_width,
                stream_height: self.stream_height,
                intrinsic_calibration: self.intrinsic_calibration,
                pre_correction_active_array: rect(self.pre_correction_active_array),
                active_array: rect(self.active_array),
                crop_region: (self.has_crop_region != 0).then(|| rect(self.crop_region)),
                device_to_camera,
                gyro_time_offset_ns: self.gyro_time_offset_ns,
                readout_direction,
                row_instant,
            })
        }
        .map_err(bad)?;
        let anchor = match self.patch_anchor {
            GYROFUSE_PATCH_ANCHOR_CENTER => PatchAnchor::BandCenter,
            GYROFUSE_PATCH_ANCHOR_START => PatchAnchor::BandStart,
            _ => return Err(GYROFUSE_BAD_CONFIG),
        };
        let patches = usize::try_from(self.patches).map_err(|_| GYROFUSE_BAD_CONFIG)?;
        let layout =
            PatchLayout::new(patches, anchor).map_err(|_: PatchLayoutError| GYROFUSE_BAD_CONFIG)?;
        let mode = match self.field_mode {
            GYROFUSE_FIELD_MODE_SLERP => FieldMode::Slerp,
            GYROFUSE_FIELD_MODE_BANDED => FieldMode::Banded,
            GYROFUSE_FIELD_MODE_PER_ROW => FieldMode::PerRow,
            _ => return Err(GYROFUSE_BAD_CONFIG),
        };
        let integrator = match self.integrator {
            GYROFUSE_INTEGRATOR_EXACT_LINEAR => Integrator::Exact(RateModel::Linear),
            GYROFUSE_INTEGRATOR_EXACT_HOLD => Integrator::Exact(RateModel::ZeroOrderHold),
            GYROFUSE_INTEGRATOR_OFFICIAL => Integrator::Official,
            _ => return Err(GYROFUSE_BAD_CONFIG),
        };
        // An offset this large overflows every frame's window: every frame would be refused.
        let max_offset = crate::engine::GYROFUSE_MAX_TIME_OFFSET_NS;
        if !(-max_offset..=max_offset).contains(&self.gyro_time_offset_ns) {
            return Err(GYROFUSE_BAD_CONFIG);
        }
        if !(0..=gyrofuse_core::frame::MAX_SKEW_NS).contains(&self.readout_ns) {
            return Err(GYROFUSE_BAD_CONFIG);
        }
        let landing = match self.landing_row {
            GYROFUSE_LANDING_ROW_SAME => LandingRow::SameRow,
            GYROFUSE_LANDING_ROW_SOLVED => LandingRow::Solved,
            _ => return Err(GYROFUSE_BAD_CONFIG),
        };
        let uncalibrated = match self.gyro_sensor_type {
            GYROFUSE_GYRO_CALIBRATED => false,
            GYROFUSE_GYRO_UNCALIBRATED => true,
            _ => return Err(GYROFUSE_BAD_CONFIG),
        };
        if ![GYROFUSE_HISTORY_2048, GYROFUSE_HISTORY_8192, GYROFUSE_HISTORY_16384]
            .contains(&self.history_capacity)
        {
            return Err(GYROFUSE_BAD_CONFIG);
        }
        let history =
            HistoryConfig { max_gap_ns: self.max_gap_ns, max_abs_rate: self.max_abs_rate };
        // The history checks these again; checking here keeps every config error in one place.
        if history.max_gap_ns <= 0
            || !(history.max_abs_rate.is_finite() && history.max_abs_rate > 0.0)
        {
            return Err(GYROFUSE_BAD_CONFIG);
        }
        Ok(Checked {
            camera,
            settings: FieldSettings { integrator, layout, mode, landing },
            history,
            readout_ns: self.readout_ns,
            uncalibrated,
            history_capacity: self.history_capacity,
        })
    }
}

impl Default for gyrofuse_config {
    fn default() -> Self {
        Self::DEFAULT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_core_defaults() {
        let mut c = gyrofuse_config::DEFAULT;
        assert_eq!(c.check().unwrap_err(), GYROFUSE_BAD_CONFIG, "no stream size yet");
        c.stream_width = 800;
        c.stream_height = 600;
        c.intrinsics_at_stream_size = 1;
        c.stream_intrinsics = [500.0, 500.0, 400.0, 300.0, 0.0];
        let k = c.check().unwrap();
        assert_eq!(k.settings, FieldSettings::default());
        assert_eq!(k.history, HistoryConfig::default());
        c.landing_row = GYROFUSE_LANDING_ROW_SOLVED;
        assert_eq!(c.check().unwrap().settings.landing, LandingRow::Solved);
        c.landing_row = 2;
        assert_eq!(c.check().unwrap_err(), GYROFUSE_BAD_CONFIG);
        c.landing_row = 0;
        c.history_capacity = 4096;
        assert_eq!(c.check().unwrap_err(), GYROFUSE_BAD_CONFIG, "not a supported capacity");
        c.history_capacity = GYROFUSE_HISTORY_16384;
        assert_eq!(c.check().unwrap().history_capacity, 16384);
        c.field_mode = 7;
        assert_eq!(c.check().unwrap_err(), GYROFUSE_BAD_CONFIG);
    }

    /// Issue 24: an offset of INT64_MAX was taken, and then every frame was refused.
    #[test]
    fn an_offset_that_overflows_every_frame_is_refused() {
        let mut c = gyrofuse_config {
            stream_width: 800,
            stream_height: 600,
            intrinsics_at_stream_size: 1,
            stream_intrinsics: [500.0, 500.0, 400.0, 300.0, 0.0],
            ..gyrofuse_config::DEFAULT
        };
        for bad in [i64::MAX, i64::MIN, (1 << 62) + 1, -(1 << 62) - 1] {
            c.gyro_time_offset_ns = bad;
            assert_eq!(c.check().unwrap_err(), GYROFUSE_BAD_CONFIG, "{bad}");
        }
        for good in [1 << 62, -(1 << 62), 0, -5_000_000] {
            c.gyro_time_offset_ns = good;
            assert!(c.check().is_ok(), "{good}");
        }
    }
}
