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

use gyrofuse_core::{
    AndroidCameraMetadata, CameraError, CameraModel, DeviceToCamera, Intrinsics, LensFacing, ReadoutDirection, Rect,
    RowInstant,
};
use serde::Deserialize;

/// A camera profile: the model and the default readout.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraProfile {
    /// The profile's name.
    pub name: String,
    /// The camera model.
    pub camera: CameraModel,
    /// Rolling-shutter readout for frames whose log carries no skew, ns.
    pub readout_ns: i64,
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
        let (w, h) = (file.stream.width, file.stream.height);
        let camera = match (&file.intrinsics, &file.android) {
            (Some(k), None) => CameraModel::from_stream_intrinsics(
                w,
                h,
                Intrinsics { fx: k.fx, fy: k.fy, cx: k.cx, cy: k.cy, skew: k.skew },
                device_to_camera,
                t.gyro_time_offset_ns,
                readout_direction,
                row_instant,
            ),
            (None, Some(a)) => {
                let rect = |r: [f64; 4]| Rect::new(r[0], r[1], r[2], r[3]);
                CameraModel::from_android(&AndroidCameraMetadata {
                    stream_width: w,
                    stream_height: h,
                    intrinsic_calibration: a.intrinsic_calibration,
                    pre_correction_active_array: rect(a.pre_correction_active_array),
                    active_array: rect(a.active_array),
                    crop_region: a.crop_region.map(rect),
                    device_to_camera,
                    gyro_time_offset_ns: t.gyro_time_offset_ns,
                    readout_direction,
                    row_instant,
                })
            }
            _ => return Err(ProfileError::IntrinsicsSource),
        }
        .map_err(ProfileError::Camera)?;
        Ok(Self { name: file.name, camera, readout_ns: t.readout_ns })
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

    const SHIPPED: &str = include_str!("../cameras/xiaomi-mi-cc9-pro.toml");

    #[test]
    fn the_shipped_profile_has_the_authors_constants() {
        let p = CameraProfile::parse(SHIPPED).unwrap();
        let k = p.camera.intrinsics();
        assert_eq!((k.fx, k.fy, k.cx, k.cy, k.skew), (573.8534, 575.0448, 406.0101, 309.0112, -0.6974));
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
        assert!(matches!(CameraProfile::parse(&bad_deg), Err(ProfileError::Camera(CameraError::BadSensorOrientation))));
        let two = SHIPPED.replace("facing = \"back\"", "facing = \"back\"\npose_rotation = [0.0, 0.0, 0.0, 1.0]");
        assert!(matches!(CameraProfile::parse(&two), Err(ProfileError::OrientationSource)));
        let bad_fx = SHIPPED.replace("fx = 573.8534", "fx = -1.0");
        assert!(matches!(CameraProfile::parse(&bad_fx), Err(ProfileError::Camera(CameraError::BadIntrinsics))));
        let bad_readout = SHIPPED.replace("readout_ns = 33312000", "readout_ns = -5");
        assert!(matches!(CameraProfile::parse(&bad_readout), Err(ProfileError::Readout(-5))));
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
