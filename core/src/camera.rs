//! The camera model: intrinsics at the stream's resolution, the device→camera rotation, the
//! gyro-to-camera time offset and the rolling-shutter row timing, built from Android metadata.
//!
//! Conventions:
//! - Stream pixel coordinates have their origin at the centre of the top-left pixel, x right,
//!   y down (the authors' integer grid). Android's `LENS_INTRINSIC_CALIBRATION` uses
//!   pre-correction active array pixels whose centres sit at `i + 0.5`; the mapping below moves
//!   them through the active array and the crop region to the stream.
//! - Camera axes are OpenCV's: x right, y down, z along the optical axis. The device→camera
//!   rotation `M` maps device-axis vectors to camera axes: `ω_cam = M ω_device`.
//! - Row timing: `android.sensor.rollingShutterSkew` is the time from the first row's exposure
//!   start to one past the last row's, so sensor row `r` (of `active_h`) starts at
//!   `timestamp + skew · r / active_h`. A stream row maps to a sensor row through the crop.

use core::fmt;

use nalgebra::{Matrix3, Vector3};

use crate::math;
use crate::rotation::{self, Rotation};

/// Pinhole intrinsics in stream pixels (origin at the centre of the top-left pixel).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    /// Focal length along x, px.
    pub fx: f64,
    /// Focal length along y, px.
    pub fy: f64,
    /// Principal point x, px.
    pub cx: f64,
    /// Principal point y, px.
    pub cy: f64,
    /// Skew (K[0][1]), px.
    pub skew: f64,
}

impl Intrinsics {
    /// `K = [[fx, s, cx], [0, fy, cy], [0, 0, 1]]`.
    pub fn matrix(&self) -> Matrix3<f64> {
        Matrix3::new(self.fx, self.skew, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
    }

    /// These intrinsics for an image `2^level` times smaller, with pixel centres kept aligned:
    /// `f / 2^k`, `c' = (c + 0.5) / 2^k - 0.5`.
    pub fn at_level(&self, level: u32) -> Self {
        let s = level_scale(level);
        Self {
            fx: self.fx / s,
            fy: self.fy / s,
            cx: (self.cx + 0.5) / s - 0.5,
            cy: (self.cy + 0.5) / s - 0.5,
            skew: self.skew / s,
        }
    }
}

/// `2^level` as f64 (levels above 30 are refused before this is used).
pub(crate) fn level_scale(level: u32) -> f64 {
    f64::from(1u32 << level.min(30))
}

/// `android.lens.facing`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LensFacing {
    /// `LENS_FACING_FRONT` (0): looks out of the screen.
    Front,
    /// `LENS_FACING_BACK` (1): looks out of the back.
    Back,
}

/// How the device→camera rotation is given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DeviceToCamera {
    /// From `android.sensor.orientation` (0, 90, 180 or 270, clockwise degrees that turn the
    /// image upright on the screen in natural orientation) and `android.lens.facing`.
    SensorOrientation {
        /// Degrees: 0, 90, 180 or 270.
        degrees: u32,
        /// Which way the lens looks.
        facing: LensFacing,
    },
    /// From `android.lens.poseRotation`: the quaternion `(x, y, z, w)` of the rotation from
    /// device axes to camera axes (`v_cam = R(q) v_device`).
    PoseRotation([f64; 4]),
    /// An explicit proper rotation matrix, row-major, `ω_cam = M ω_device`.
    Matrix([[f64; 3]; 3]),
}

/// Which instant of a row's exposure the gyro orientation is taken at.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RowInstant {
    /// Start of the row's exposure, as the authors' code (exposure ignored).
    #[default]
    ExposureStart,
    /// Middle of the row's exposure (start + exposure / 2), as Camera ITS.
    MidExposure,
}

/// Order in which the sensor reads rows out.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ReadoutDirection {
    /// Row 0 first (Android's definition in sensor coordinates).
    #[default]
    TopToBottom,
    /// The last row first (a sensor mounted upside down relative to the stream).
    BottomToTop,
}

/// An axis-aligned rectangle in pixels: `(left, top, width, height)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// Left edge, px.
    pub left: f64,
    /// Top edge, px.
    pub top: f64,
    /// Width, px.
    pub width: f64,
    /// Height, px.
    pub height: f64,
}

impl Rect {
    /// A rectangle `(left, top, width, height)`.
    pub const fn new(left: f64, top: f64, width: f64, height: f64) -> Self {
        Self { left, top, width, height }
    }

    fn is_valid(&self) -> bool {
        [self.left, self.top, self.width, self.height].iter().all(|v| v.is_finite())
            && self.width > 0.0
            && self.height > 0.0
    }
}

/// The Android metadata a camera model is built from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AndroidCameraMetadata {
    /// Output stream width, px.
    pub stream_width: u32,
    /// Output stream height, px.
    pub stream_height: u32,
    /// `android.lens.intrinsicCalibration`: `[fx, fy, cx, cy, s]` in pre-correction active
    /// array pixels (pixel centres at `i + 0.5`).
    pub intrinsic_calibration: [f64; 5],
    /// `android.sensor.info.preCorrectionActiveArraySize` in pixel-array coordinates.
    pub pre_correction_active_array: Rect,
    /// `android.sensor.info.activeArraySize` in pixel-array coordinates.
    pub active_array: Rect,
    /// `android.scaler.cropRegion` in active-array coordinates; `None` is the whole array.
    pub crop_region: Option<Rect>,
    /// Device→camera rotation.
    pub device_to_camera: DeviceToCamera,
    /// Gyro clock minus camera clock, ns: a frame time `t` is `t + offset` on the gyro clock.
    pub gyro_time_offset_ns: i64,
    /// Readout order of the rows.
    pub readout_direction: ReadoutDirection,
    /// Which instant of a row's exposure counts.
    pub row_instant: RowInstant,
}

/// Why a camera model was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum CameraError {
    /// Stream width or height is zero or above 65535.
    BadStreamSize,
    /// An intrinsic is not finite, or a focal length is not positive.
    BadIntrinsics,
    /// A rectangle has a non-finite value or no area.
    BadRect,
    /// The crop region does not lie inside the active array.
    CropOutsideArray,
    /// `android.sensor.orientation` is not 0, 90, 180 or 270.
    BadSensorOrientation,
    /// The pose quaternion is not finite or not of unit length (within 1e-3).
    BadPoseQuaternion,
    /// The matrix is not orthonormal within 1e-6.
    NotOrthonormal,
    /// The matrix is orthonormal but a reflection (det = -1).
    ImproperRotation,
}

impl fmt::Display for CameraError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::BadStreamSize => "stream width and height must be 1..=65535",
            Self::BadIntrinsics => "intrinsics must be finite with positive focal lengths",
            Self::BadRect => "a rectangle has a non-finite value or no area",
            Self::CropOutsideArray => "the crop region is not inside the active array",
            Self::BadSensorOrientation => "sensor orientation must be 0, 90, 180 or 270",
            Self::BadPoseQuaternion => "the pose quaternion must be finite and of unit length",
            Self::NotOrthonormal => "the device-to-camera matrix is not orthonormal",
            Self::ImproperRotation => "the device-to-camera matrix is a reflection (det -1)",
        })
    }
}

impl core::error::Error for CameraError {}

/// Affine map from a stream row to the readout fraction `u` in [0, 1) of the sensor:
/// `u = (top + φ · height) / total`, with `φ = row / rows` the row's top edge as a fraction of
/// the stream height.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RowTiming {
    top: f64,
    height: f64,
    total: f64,
}

impl RowTiming {
    /// Readout fraction of the stream fraction `phi` (0 = top edge, 1 = bottom edge of the
    /// stream, in readout order).
    #[inline]
    pub(crate) fn readout_fraction(&self, phi: f64) -> f64 {
        (self.top + phi * self.height) / self.total
    }
}

/// Everything the gyro field needs to know about the camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraModel {
    width: u32,
    height: u32,
    intrinsics: Intrinsics,
    device_to_camera: Matrix3<f64>,
    gyro_time_offset_ns: i64,
    readout_direction: ReadoutDirection,
    row_instant: RowInstant,
    rows: RowTiming,
}

impl CameraModel {
    /// A camera whose intrinsics are already at the stream's size (as the authors' profiles),
    /// whose stream covers the whole readout (row `r` starts at `skew · r / height`).
    pub fn from_stream_intrinsics(
        width: u32,
        height: u32,
        intrinsics: Intrinsics,
        device_to_camera: DeviceToCamera,
        gyro_time_offset_ns: i64,
        readout_direction: ReadoutDirection,
        row_instant: RowInstant,
    ) -> Result<Self, CameraError> {
        check_stream_size(width, height)?;
        check_intrinsics(&intrinsics)?;
        let rows = f64::from(height);
        Ok(Self {
            width,
            height,
            intrinsics,
            device_to_camera: device_to_camera_matrix(&device_to_camera)?,
            gyro_time_offset_ns,
            readout_direction,
            row_instant,
            rows: RowTiming { top: 0.0, height: rows, total: rows },
        })
    }

    /// A camera from Android metadata: the calibration is moved from the pre-correction active
    /// array into the active array, through the crop region (itself cut to the stream's aspect
    /// ratio, centred, as the camera pipeline does) and scaled to the stream size.
    pub fn from_android(meta: &AndroidCameraMetadata) -> Result<Self, CameraError> {
        check_stream_size(meta.stream_width, meta.stream_height)?;
        let [fx, fy, cx, cy, s] = meta.intrinsic_calibration;
        let pre = meta.pre_correction_active_array;
        let active = meta.active_array;
        if !pre.is_valid() || !active.is_valid() {
            return Err(CameraError::BadRect);
        }
        let crop = meta.crop_region.unwrap_or(Rect::new(0.0, 0.0, active.width, active.height));
        if !crop.is_valid() {
            return Err(CameraError::BadRect);
        }
        let eps = 1e-9;
        if crop.left < -eps
            || crop.top < -eps
            || crop.left + crop.width > active.width + eps
            || crop.top + crop.height > active.height + eps
        {
            return Err(CameraError::CropOutsideArray);
        }
        let (w, h) = (f64::from(meta.stream_width), f64::from(meta.stream_height));
        // The stream keeps its aspect ratio: the crop is narrowed or shortened, centred.
        let mut eff = crop;
        if crop.width * h > crop.height * w {
            eff.width = crop.height * w / h;
            eff.left += 0.5 * (crop.width - eff.width);
        } else {
            eff.height = crop.width * h / w;
            eff.top += 0.5 * (crop.height - eff.height);
        }
        let (sx, sy) = (w / eff.width, h / eff.height);
        // Pre-correction → active array: shift by the arrays' offset in the pixel array.
        let cx_active = cx - (active.left - pre.left);
        let cy_active = cy - (active.top - pre.top);
        let intrinsics = Intrinsics {
            fx: fx * sx,
            fy: fy * sy,
            skew: s * sx,
            // Edge-based (centres at i + 0.5) → centre-based stream coordinates.
            cx: (cx_active - eff.left) * sx - 0.5,
            cy: (cy_active - eff.top) * sy - 0.5,
        };
        check_intrinsics(&intrinsics)?;
        Ok(Self {
            width: meta.stream_width,
            height: meta.stream_height,
            intrinsics,
            device_to_camera: device_to_camera_matrix(&meta.device_to_camera)?,
            gyro_time_offset_ns: meta.gyro_time_offset_ns,
            readout_direction: meta.readout_direction,
            row_instant: meta.row_instant,
            rows: RowTiming { top: eff.top, height: eff.height, total: active.height },
        })
    }

    /// Stream width, px.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Stream height, px.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Intrinsics at the stream's size.
    pub fn intrinsics(&self) -> &Intrinsics {
        &self.intrinsics
    }

    /// `M` with `ω_cam = M ω_device`.
    pub fn device_to_camera(&self) -> &Matrix3<f64> {
        &self.device_to_camera
    }

    /// Gyro clock minus camera clock, ns.
    pub fn gyro_time_offset_ns(&self) -> i64 {
        self.gyro_time_offset_ns
    }

    /// Readout order of the rows.
    pub fn readout_direction(&self) -> ReadoutDirection {
        self.readout_direction
    }

    /// Which instant of a row's exposure counts.
    pub fn row_instant(&self) -> RowInstant {
        self.row_instant
    }

    /// The same camera with another gyro-to-camera time offset (ns).
    pub fn with_gyro_time_offset(mut self, offset_ns: i64) -> Self {
        self.gyro_time_offset_ns = offset_ns;
        self
    }

    /// The same camera with another row instant.
    pub fn with_row_instant(mut self, row_instant: RowInstant) -> Self {
        self.row_instant = row_instant;
        self
    }

    pub(crate) fn row_timing(&self) -> &RowTiming {
        &self.rows
    }
}

fn check_stream_size(width: u32, height: u32) -> Result<(), CameraError> {
    if width == 0 || height == 0 || width > 65535 || height > 65535 {
        return Err(CameraError::BadStreamSize);
    }
    Ok(())
}

fn check_intrinsics(k: &Intrinsics) -> Result<(), CameraError> {
    let finite = [k.fx, k.fy, k.cx, k.cy, k.skew].iter().all(|v| v.is_finite());
    if !finite || k.fx <= 0.0 || k.fy <= 0.0 {
        return Err(CameraError::BadIntrinsics);
    }
    Ok(())
}

/// The matrix `M` (`ω_cam = M ω_device`) for any way of giving the device→camera rotation.
pub fn device_to_camera_matrix(d: &DeviceToCamera) -> Result<Matrix3<f64>, CameraError> {
    match *d {
        DeviceToCamera::SensorOrientation { degrees, facing } => {
            let (c, s) = match degrees {
                0 => (1.0, 0.0),
                90 => (0.0, 1.0),
                180 => (-1.0, 0.0),
                270 => (0.0, -1.0),
                _ => return Err(CameraError::BadSensorOrientation),
            };
            // Rows are the camera axes in device coordinates. The raw image turned clockwise by
            // `degrees` is upright: for the back camera its x axis is then device +x, for the
            // front camera (looking at the user) device -x; image down is device -y for both.
            Ok(match facing {
                LensFacing::Back => Matrix3::new(c, -s, 0.0, -s, -c, 0.0, 0.0, 0.0, -1.0),
                LensFacing::Front => Matrix3::new(-c, -s, 0.0, s, -c, 0.0, 0.0, 0.0, 1.0),
            })
        }
        DeviceToCamera::PoseRotation([x, y, z, w]) => {
            let n = math::sqrt(x * x + y * y + z * z + w * w);
            if !n.is_finite() || math::abs(n - 1.0) > 1e-3 {
                return Err(CameraError::BadPoseQuaternion);
            }
            let q = Rotation::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
            Ok(rotation::to_matrix(&q))
        }
        DeviceToCamera::Matrix(rows) => {
            let m = Matrix3::from_fn(|r, c| {
                rows.get(r).and_then(|row| row.get(c)).copied().unwrap_or(f64::NAN)
            });
            if !m.iter().all(|v| v.is_finite()) {
                return Err(CameraError::NotOrthonormal);
            }
            let err = (m.transpose() * m - Matrix3::identity()).abs().max();
            if err.is_nan() || err > 1e-6 {
                return Err(CameraError::NotOrthonormal);
            }
            if m.determinant() < 0.0 {
                return Err(CameraError::ImproperRotation);
            }
            Ok(m)
        }
    }
}

/// Maps a device-axis rate vector (rad/s) into camera axes.
#[inline]
pub(crate) fn to_camera(m: &Matrix3<f64>, rate: &[f64; 3]) -> Vector3<f64> {
    m * Vector3::new(rate[0], rate[1], rate[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    const BACK_90: [[f64; 3]; 3] = [[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]];

    #[test]
    fn back_camera_at_90_degrees_is_the_reference_matrix() {
        let m = device_to_camera_matrix(&DeviceToCamera::SensorOrientation {
            degrees: 90,
            facing: LensFacing::Back,
        })
        .unwrap();
        assert_eq!(m, Matrix3::from_fn(|r, c| BACK_90[r][c]));
    }

    #[test]
    fn pose_quaternion_of_a_back_camera_at_90_degrees_gives_the_same_matrix() {
        let h = core::f64::consts::FRAC_1_SQRT_2;
        let m = device_to_camera_matrix(&DeviceToCamera::PoseRotation([h, -h, 0.0, 0.0])).unwrap();
        let reference = Matrix3::from_fn(|r, c| BACK_90[r][c]);
        assert!((m - reference).abs().max() < 1e-15);
    }

    #[test]
    fn every_orientation_and_facing_is_a_proper_rotation() {
        for degrees in [0, 90, 180, 270] {
            for facing in [LensFacing::Back, LensFacing::Front] {
                let m =
                    device_to_camera_matrix(&DeviceToCamera::SensorOrientation { degrees, facing })
                        .unwrap();
                assert!((m.determinant() - 1.0).abs() < 1e-15, "{degrees} {facing:?}");
                let z = if facing == LensFacing::Back { -1.0 } else { 1.0 };
                assert_eq!(m[(2, 2)], z, "the optical axis is device ∓z");
            }
        }
    }

    #[test]
    fn bad_rotations_are_refused() {
        let so = |degrees| DeviceToCamera::SensorOrientation { degrees, facing: LensFacing::Back };
        assert_eq!(device_to_camera_matrix(&so(45)), Err(CameraError::BadSensorOrientation));
        let reflection =
            DeviceToCamera::Matrix([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]);
        assert_eq!(device_to_camera_matrix(&reflection), Err(CameraError::ImproperRotation));
        let skewed = DeviceToCamera::Matrix([[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        assert_eq!(device_to_camera_matrix(&skewed), Err(CameraError::NotOrthonormal));
        let nan = DeviceToCamera::Matrix([[f64::NAN; 3]; 3]);
        assert_eq!(device_to_camera_matrix(&nan), Err(CameraError::NotOrthonormal));
        let long = DeviceToCamera::PoseRotation([1.0, 1.0, 0.0, 0.0]);
        assert_eq!(device_to_camera_matrix(&long), Err(CameraError::BadPoseQuaternion));
    }

    fn meta(crop: Option<Rect>, w: u32, h: u32) -> AndroidCameraMetadata {
        AndroidCameraMetadata {
            stream_width: w,
            stream_height: h,
            intrinsic_calibration: [3000.0, 3000.0, 2000.0, 1500.0, 0.0],
            pre_correction_active_array: Rect::new(0.0, 0.0, 4000.0, 3000.0),
            active_array: Rect::new(0.0, 0.0, 4000.0, 3000.0),
            crop_region: crop,
            device_to_camera: DeviceToCamera::SensorOrientation {
                degrees: 90,
                facing: LensFacing::Back,
            },
            gyro_time_offset_ns: 0,
            readout_direction: ReadoutDirection::TopToBottom,
            row_instant: RowInstant::ExposureStart,
        }
    }

    #[test]
    fn intrinsics_scale_to_the_stream_with_pixel_centres_aligned() {
        let cam = CameraModel::from_android(&meta(None, 800, 600)).unwrap();
        let k = cam.intrinsics();
        assert_eq!(k.fx, 600.0);
        // Principal point at the array's centre (2000, 1500 edge-based) is the stream's centre,
        // which is (399.5, 299.5) in centre-based coordinates.
        assert_eq!((k.cx, k.cy), (399.5, 299.5));
        assert_eq!(cam.row_timing().readout_fraction(0.5), 0.5);
    }

    #[test]
    fn a_16_9_stream_crops_rows_and_times_them_inside_the_readout() {
        let cam = CameraModel::from_android(&meta(None, 1920, 1080)).unwrap();
        // 4000 wide → 2250 rows used, starting at row 375 of 3000.
        assert!((cam.intrinsics().fx - 3000.0 * 1920.0 / 4000.0).abs() < 1e-9);
        assert!((cam.row_timing().readout_fraction(0.0) - 375.0 / 3000.0).abs() < 1e-15);
        assert!((cam.row_timing().readout_fraction(1.0) - 2625.0 / 3000.0).abs() < 1e-15);
        assert!((cam.intrinsics().cy - 539.5).abs() < 1e-9);
    }

    #[test]
    fn bad_metadata_is_refused() {
        assert_eq!(CameraModel::from_android(&meta(None, 0, 600)), Err(CameraError::BadStreamSize));
        let outside = Some(Rect::new(100.0, 0.0, 4000.0, 3000.0));
        assert_eq!(
            CameraModel::from_android(&meta(outside, 800, 600)),
            Err(CameraError::CropOutsideArray)
        );
        let empty = Some(Rect::new(0.0, 0.0, 0.0, 3000.0));
        assert_eq!(CameraModel::from_android(&meta(empty, 800, 600)), Err(CameraError::BadRect));
        let mut m = meta(None, 800, 600);
        m.intrinsic_calibration[0] = f64::NAN;
        assert_eq!(CameraModel::from_android(&m), Err(CameraError::BadIntrinsics));
    }
}
