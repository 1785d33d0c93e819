//! Camera profiles: a TOML file that says everything the gyro field needs to know about one
//! camera stream, read into a [`gyrofuse_core::CameraModel`] plus the rolling-shutter readout
//! to use when a log carries none. `model/cameras/` holds the shipped profiles.
//!
//! ```toml
//! name = "xiaomi-mi-cc9-pro"
//! [stream]
//! width = 800
//! height = 600
//! [intrinsics]            # K at the stream size (or an [android] table, below)
//! fx = 573.8534
//! fy = 575.0448
//! cx = 406.0101
//! cy = 309.0112
//! skew = -0.6974
//! [orientation]           # or pose_rotation = [x, y, z, w], or matrix = [[..], [..], [..]]
//! sensor_orientation = 90
//! facing = "back"
//! [timing]
//! readout_ns = 33312000
//! gyro_time_offset_ns = 0
//! readout_direction = "top-to-bottom"   # or "bottom-to-top"
//! row_instant = "exposure-start"        # or "mid-exposure"
//! ```
//!
//! Instead of `[intrinsics]`, an `[android]` table takes the metadata as Camera2 reports it:
//! `intrinsic_calibration = [fx, fy, cx, cy, s]` (pre-correction active array pixels),
//! `pre_correction_active_array` and `active_array` as `[left, top, width, height]` in pixel
//! array coordinates, and an optional `crop_region` in active array coordinates.

use std::fmt;
use std::path::Path;

use gyrofuse_core::log::{CameraRecord, TimestampSource};
use gyrofuse_core::{
    AndroidCameraMetadata, CameraError, CameraModel, DeviceToCamera, Intrinsics, LensFacing,
    ReadoutDirection, Rect, RowInstant,
};
use serde::Deserialize;

/// A camera profile: the model and the default readout.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraProfile {
    /// The profile's name.
    pub name: String,
    /// The values the camera model is built from.
    pub spec: CameraSpec,
    /// The camera model.
    pub camera: CameraModel,
    /// Rolling-shutter readout for frames whose log carries no skew, ns.
    pub readout_ns: i64,
}

/// Where the intrinsics come from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IntrinsicsSpec {
    /// `[fx, fy, cx, cy, s]` at the stream size, origin at the centre of the top-left pixel.
    Stream([f64; 5]),
    /// Android's calibration and the arrays it refers to.
    Android {
        /// `android.lens.intrinsicCalibration`.
        calibration: [f64; 5],
        /// `android.sensor.info.preCorrectionActiveArraySize`.
        pre_correction_active_array: Rect,
        /// `android.sensor.info.activeArraySize`.
        active_array: Rect,
        /// `android.scaler.cropRegion`.
        crop_region: Option<Rect>,
    },
}

/// Every value of a camera profile, as given (the model is derived from it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraSpec {
    /// Stream width, px.
    pub width: u32,
    /// Stream height, px.
    pub height: u32,
    /// The intrinsics.
    pub intrinsics: IntrinsicsSpec,
    /// Device→camera rotation.
    pub orientation: DeviceToCamera,
    /// Rolling-shutter readout, ns.
    pub readout_ns: i64,
    /// Gyro clock minus camera clock, ns.
    pub gyro_time_offset_ns: i64,
    /// Readout order.
    pub readout_direction: ReadoutDirection,
    /// Which instant of a row counts.
    pub row_instant: RowInstant,
    /// `android.lens.distortion`, carried along (the gyro field does not undistort).
    pub distortion: Option<[f64; 5]>,
    /// `android.sensor.info.timestampSource`, carried along.
    pub timestamp_source: Option<TimestampSource>,
}

/// Why a profile could not be read.
#[derive(Debug)]
pub enum ProfileError {
    /// The file could not be read.
    Io(std::io::Error),
    /// The TOML is malformed or a key is missing or mistyped.
    Toml(toml::de::Error),
    /// The values do not make a camera.
    Camera(CameraError),
    /// Neither or both of `[intrinsics]` and `[android]` are given.
    IntrinsicsSource,
    /// The orientation table is not exactly one of its three forms.
    OrientationSource,
    /// `facing` is not "back" or "front".
    Facing(String),
    /// `readout_direction` or `row_instant` has an unknown value.
    Timing(String),
    /// `readout_ns` is negative or above 1 s.
    Readout(i64),
    /// A required characteristic is missing from a log's camera records.
    Missing(&'static str),
}

impl fmt::Display for ProfileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io(e) => write!(f, "cannot read the profile: {e}"),
            Self::Toml(e) => write!(f, "malformed profile: {e}"),
            Self::Camera(e) => write!(f, "profile does not describe a camera: {e}"),
            Self::IntrinsicsSource => f.write_str("profile needs exactly one of [intrinsics] and [android]"),
            Self::OrientationSource => {
                f.write_str("[orientation] needs exactly one of sensor_orientation + facing, pose_rotation, or matrix")
            }
            Self::Facing(v) => write!(f, "facing must be \"back\" or \"front\", not {v:?}"),
            Self::Timing(v) => write!(f, "unknown timing value {v:?}"),
            Self::Readout(v) => write!(f, "readout_ns must be 0..=1e9, not {v}"),
            Self::Missing(what) => write!(f, "the camera characteristics lack `{what}`"),
        }
    }
}

impl std::error::Error for ProfileError {}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ProfileFile {
    name: String,
    stream: Stream,
    intrinsics: Option<StreamIntrinsics>,
    android: Option<Android>,
    orientation: Orientation,
    timing: Timing,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Stream {
    width: u32,
    height: u32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StreamIntrinsics {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    #[serde(default)]
    skew: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Android {
    intrinsic_calibration: [f64; 5],
    pre_correction_active_array: [f64; 4],
    active_array: [f64; 4],
    crop_region: Option<[f64; 4]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Orientation {
    sensor_orientation: Option<u32>,
    facing: Option<String>,
    pose_rotation: Option<[f64; 4]>,
    matrix: Option<[[f64; 3]; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Timing {
    readout_ns: i64,
    #[serde(default)]
    gyro_time_offset_ns: i64,
    #[serde(default = "top_to_bottom")]
    readout_direction: String,
    #[serde(default = "exposure_start")]
    row_instant: String,
}

fn top_to_bottom() -> String {
    "top-to-bottom".into()
}

fn exposure_start() -> String {
    "exposure-start".into()
}

impl CameraProfile {
    /// Reads a profile file.
    pub fn load(path: &Path) -> Result<Self, ProfileError> {
        let text = std::fs::read_to_string(path).map_err(ProfileError::Io)?;
        Self::parse(&text)
    }

    /// Parses a profile from TOML text.
    pub fn parse(text: &str) -> Result<Self, ProfileError> {
        let file: ProfileFile = toml::from_str(text).map_err(ProfileError::Toml)?;
        let device_to_camera = orientation(&file.orientation)?;
        let t = &file.timing;
        if !(0..=1_000_000_000).contains(&t.readout_ns) {
            return Err(ProfileError::Readout(t.readout_ns));
        }
        let readout_direction = match t.readout_direction.as_str() {
            "top-to-bottom" => ReadoutDirection::TopToBottom,
            "bottom-to-top" => ReadoutDirection::BottomToTop,
            other => return Err(ProfileError::Timing(other.into())),
        };
        let row_instant = match t.row_instant.as_str() {
            "exposure-start" => RowInstant::ExposureStart,
            "mid-exposure" => RowInstant::MidExposure,
            other => return Err(ProfileError::Timing(other.into())),
        };
        let intrinsics = match (&file.intrinsics, &file.android) {
            (Some(k), None) => IntrinsicsSpec::Stream([k.fx, k.fy, k.cx, k.cy, k.skew]),
            (None, Some(a)) => {
                let rect = |r: [f64; 4]| Rect::new(r[0], r[1], r[2], r[3]);
                IntrinsicsSpec::Android {
                    calibration: a.intrinsic_calibration,
                    pre_correction_active_array: rect(a.pre_correction_active_array),
                    active_array: rect(a.active_array),
                    crop_region: a.crop_region.map(rect),
                }
            }
            _ => return Err(ProfileError::IntrinsicsSource),
        };
        let spec = CameraSpec {
            width: file.stream.width,
            height: file.stream.height,
            intrinsics,
            orientation: device_to_camera,
            readout_ns: t.readout_ns,
            gyro_time_offset_ns: t.gyro_time_offset_ns,
            readout_direction,
            row_instant,
            distortion: None,
            timestamp_source: None,
        };
        Self::from_spec(file.name, spec)
    }

    /// A profile from its values.
    pub fn from_spec(name: String, spec: CameraSpec) -> Result<Self, ProfileError> {
        Ok(Self { name, camera: spec.camera()?, readout_ns: spec.readout_ns, spec })
    }
}

impl CameraSpec {
    /// The camera model these values describe.
    pub fn camera(&self) -> Result<CameraModel, ProfileError> {
        match self.intrinsics {
            IntrinsicsSpec::Stream([fx, fy, cx, cy, skew]) => CameraModel::from_stream_intrinsics(
                self.width,
                self.height,
                Intrinsics { fx, fy, cx, cy, skew },
                self.orientation,
                self.gyro_time_offset_ns,
                self.readout_direction,
                self.row_instant,
            ),
            IntrinsicsSpec::Android {
                calibration,
                pre_correction_active_array,
                active_array,
                crop_region,
            } => CameraModel::from_android(&AndroidCameraMetadata {
                stream_width: self.width,
                stream_height: self.height,
                intrinsic_calibration: calibration,
                pre_correction_active_array,
                active_array,
                crop_region,
                device_to_camera: self.orientation,
                gyro_time_offset_ns: self.gyro_time_offset_ns,
                readout_direction: self.readout_direction,
                row_instant: self.row_instant,
            }),
        }
        .map_err(ProfileError::Camera)
    }

    /// The values as camera records of a gyrofuse recording.
    pub fn to_records(&self) -> Vec<CameraRecord> {
        let mut out = vec![CameraRecord::StreamSize { width: self.width, height: self.height }];
        match self.intrinsics {
            IntrinsicsSpec::Stream(k) => out.push(CameraRecord::StreamIntrinsics(k)),
            IntrinsicsSpec::Android {
                calibration,
                pre_correction_active_array,
                active_array,
                crop_region,
            } => {
                out.push(CameraRecord::IntrinsicCalibration(calibration));
                out.push(CameraRecord::PreCorrectionActiveArray(pre_correction_active_array));
                out.push(CameraRecord::ActiveArray(active_array));
                out.extend(crop_region.map(CameraRecord::CropRegion));
            }
        }
        match self.orientation {
            DeviceToCamera::SensorOrientation { degrees, facing } => {
                out.push(CameraRecord::SensorOrientation(degrees));
                out.push(CameraRecord::LensFacing(facing));
            }
            DeviceToCamera::PoseRotation(q) => out.push(CameraRecord::PoseRotation(q)),
            DeviceToCamera::Matrix(m) => out.push(CameraRecord::AxisMap(m)),
        }
        out.push(CameraRecord::ReadoutTimeNs(self.readout_ns));
        out.push(CameraRecord::GyroTimeOffsetNs(self.gyro_time_offset_ns));
        out.push(CameraRecord::ReadoutDirection(self.readout_direction));
        out.push(CameraRecord::RowInstant(self.row_instant));
        out.extend(self.distortion.map(CameraRecord::Distortion));
        out.extend(self.timestamp_source.map(CameraRecord::TimestampSource));
        out
    }

    /// The values from camera records (a later record of a kind overrides an earlier one, and
    /// the orientation form given last wins).
    /// Stream size, intrinsics, orientation and readout time are required; the offset defaults
    /// to 0, the readout to top-to-bottom, the row instant to exposure start.
    pub fn from_records(records: &[CameraRecord]) -> Result<Self, ProfileError> {
        let (mut size, mut stream_k, mut calibration, mut pre, mut active, mut crop) =
            (None, None, None, None, None, None);
        let (mut degrees, mut facing, mut pose, mut axis_map, mut readout) =
            (None, None, None, None, None);
        // The orientation form given last wins, so a log's own axis map overrides a profile's.
        let mut last_form = None;
        let mut spec_rest =
            (0i64, ReadoutDirection::TopToBottom, RowInstant::ExposureStart, None, None);
        for r in records {
            match *r {
                CameraRecord::StreamSize { width, height } => size = Some((width, height)),
                CameraRecord::StreamIntrinsics(k) => stream_k = Some(k),
                CameraRecord::IntrinsicCalibration(k) => calibration = Some(k),
                CameraRecord::PreCorrectionActiveArray(a) => pre = Some(a),
                CameraRecord::ActiveArray(a) => active = Some(a),
                CameraRecord::CropRegion(a) => crop = Some(a),
                CameraRecord::SensorOrientation(d) => (degrees, last_form) = (Some(d), Some(0)),
                CameraRecord::LensFacing(f) => (facing, last_form) = (Some(f), Some(0)),
                CameraRecord::PoseRotation(q) => (pose, last_form) = (Some(q), Some(1)),
                CameraRecord::AxisMap(m) => (axis_map, last_form) = (Some(m), Some(2)),
                CameraRecord::ReadoutTimeNs(v) => readout = Some(v),
                CameraRecord::GyroTimeOffsetNs(v) => spec_rest.0 = v,
                CameraRecord::ReadoutDirection(d) => spec_rest.1 = d,
                CameraRecord::RowInstant(i) => spec_rest.2 = i,
                CameraRecord::Distortion(k) => spec_rest.3 = Some(k),
                CameraRecord::TimestampSource(t) => spec_rest.4 = Some(t),
                _ => {}
            }
        }
        let missing = |what: &'static str| ProfileError::Missing(what);
        let (width, height) = size.ok_or(missing("stream_size"))?;
        let intrinsics = match (stream_k, calibration) {
            (Some(k), None) => IntrinsicsSpec::Stream(k),
            (None, Some(calibration)) => IntrinsicsSpec::Android {
                calibration,
                pre_correction_active_array: pre.ok_or(missing("pre_correction_active_array"))?,
                active_array: active.ok_or(missing("active_array"))?,
                crop_region: crop,
            },
            _ => return Err(ProfileError::IntrinsicsSource),
        };
        let orientation = match (last_form, degrees, facing, pose, axis_map) {
            (Some(0), Some(degrees), Some(facing), _, _) => {
                DeviceToCamera::SensorOrientation { degrees, facing }
            }
            (Some(1), _, _, Some(q), _) => DeviceToCamera::PoseRotation(q),
            (Some(2), _, _, _, Some(m)) => DeviceToCamera::Matrix(m),
            _ => return Err(ProfileError::OrientationSource),
        };
        let readout_ns = readout.ok_or(missing("readout_time_ns"))?;
        if !(0..=1_000_000_000).contains(&readout_ns) {
            return Err(ProfileError::Readout(readout_ns));
        }
        let (gyro_time_offset_ns, readout_direction, row_instant, distortion, timestamp_source) =
            spec_rest;
        Ok(Self {
            width,
            height,
            intrinsics,
            orientation,
            readout_ns,
            gyro_time_offset_ns,
            readout_direction,
            row_instant,
            distortion,
            timestamp_source,
        })
    }
}

fn orientation(o: &Orientation) -> Result<DeviceToCamera, ProfileError> {
    match (o.sensor_orientation, &o.facing, o.pose_rotation, o.matrix) {
        (Some(degrees), Some(facing), None, None) => {
            let facing = match facing.as_str() {
                "back" => LensFacing::Back,
                "front" => LensFacing::Front,
                other => return Err(ProfileError::Facing(other.into())),
            };
            Ok(DeviceToCamera::SensorOrientation { degrees, facing })
        }
        (None, None, Some(q), None) => Ok(DeviceToCamera::PoseRotation(q)),
        (None, None, None, Some(m)) => Ok(DeviceToCamera::Matrix(m)),
        _ => Err(ProfileError::OrientationSource),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SHIPPED: &str = include_str!("../../cameras/xiaomi-mi-cc9-pro.toml");

    #[test]
    fn the_shipped_profile_has_the_authors_constants() {
        let p = CameraProfile::parse(SHIPPED).unwrap();
        let k = p.camera.intrinsics();
        assert_eq!(
            (k.fx, k.fy, k.cx, k.cy, k.skew),
            (573.8534, 575.0448, 406.0101, 309.0112, -0.6974)
        );
        assert_eq!(p.readout_ns, 33_312_000);
        assert_eq!((p.camera.width(), p.camera.height()), (800, 600));
    }

    #[test]
    fn bad_profiles_name_their_cause() {
        let no_k = SHIPPED.replace("[intrinsics]", "[ignored]");
        assert!(matches!(CameraProfile::parse(&no_k), Err(ProfileError::Toml(_))));
        let bad_facing = SHIPPED.replace("\"back\"", "\"sideways\"");
        assert!(matches!(CameraProfile::parse(&bad_facing), Err(ProfileError::Facing(_))));
        let bad_deg = SHIPPED.replace("sensor_orientation = 90", "sensor_orientation = 45");
        assert!(matches!(
            CameraProfile::parse(&bad_deg),
            Err(ProfileError::Camera(CameraError::BadSensorOrientation))
        ));
        let two = SHIPPED.replace(
            "facing = \"back\"",
            "facing = \"back\"\npose_rotation = [0.0, 0.0, 0.0, 1.0]",
        );
        assert!(matches!(CameraProfile::parse(&two), Err(ProfileError::OrientationSource)));
        let bad_fx = SHIPPED.replace("fx = 573.8534", "fx = -1.0");
        assert!(matches!(
            CameraProfile::parse(&bad_fx),
            Err(ProfileError::Camera(CameraError::BadIntrinsics))
        ));
        let bad_readout = SHIPPED.replace("readout_ns = 33312000", "readout_ns = -5");
        assert!(matches!(CameraProfile::parse(&bad_readout), Err(ProfileError::Readout(-5))));
    }

    #[test]
    fn camera_records_round_trip_and_the_last_orientation_wins() {
        let p = CameraProfile::parse(SHIPPED).unwrap();
        let records = p.spec.to_records();
        assert_eq!(CameraSpec::from_records(&records).unwrap(), p.spec);
        let mut more = records.clone();
        let m = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]];
        more.push(CameraRecord::AxisMap(m));
        more.push(CameraRecord::ReadoutTimeNs(15_000_000));
        let spec = CameraSpec::from_records(&more).unwrap();
        assert_eq!(spec.orientation, DeviceToCamera::Matrix(m));
        assert_eq!(spec.readout_ns, 15_000_000);
        let missing = &records[1..];
        assert!(matches!(
            CameraSpec::from_records(missing),
            Err(ProfileError::Missing("stream_size"))
        ));
    }

    #[test]
    fn an_android_table_builds_the_same_camera_as_stream_intrinsics_when_nothing_is_cropped() {
        // Calibration at 800×600 edge-based coordinates is the centre-based K shifted by 0.5.
        let android = SHIPPED.replace(
            "[intrinsics]\nfx = 573.8534\nfy = 575.0448\ncx = 406.0101\ncy = 309.0112\nskew = -0.6974",
            "[android]\nintrinsic_calibration = [573.8534, 575.0448, 406.5101, 309.5112, -0.6974]\n\
             pre_correction_active_array = [0.0, 0.0, 800.0, 600.0]\nactive_array = [0.0, 0.0, 800.0, 600.0]",
        );
        let a = CameraProfile::parse(&android).unwrap();
        let s = CameraProfile::parse(SHIPPED).unwrap();
        let (ka, ks) = (a.camera.intrinsics(), s.camera.intrinsics());
        assert!((ka.cx - ks.cx).abs() < 1e-12 && (ka.cy - ks.cy).abs() < 1e-12);
        assert_eq!(ka.fx, ks.fx);
    }
}
