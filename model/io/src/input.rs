//! A recorded log loaded with the camera it was taken with, and the log written back as a
//! gyrofuse recording.

use std::fmt;
use std::path::{Path, PathBuf};

use gyrofuse_core::log::{Format, FrameRecord, GyroKind, Record, recording};

use crate::logs::{self, LoadError, LoadedLog};
use crate::profile::{CameraProfile, CameraSpec, ProfileError};

/// A log loaded with its frames in order.
pub struct Loaded {
    /// Everything read.
    pub log: LoadedLog,
    /// One record per frame number, in order.
    pub frames: Vec<FrameRecord>,
}

/// Why a log and its camera could not be loaded.
#[derive(Debug)]
#[non_exhaustive]
pub enum InputError {
    /// The log could not be read or its frames disagree.
    Log(PathBuf, LoadError),
    /// The camera profile, or the camera characteristics the log carries, are unusable.
    Profile(PathBuf, ProfileError),
    /// No profile was given and the log carries no camera characteristics.
    NoCamera(PathBuf),
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            // LoadError names its file where it has one.
            Self::Log(
                _,
                e @ (LoadError::Io(..)
                | LoadError::UnknownFormat(_)
                | LoadError::MissingPartner(..)),
            ) => {
                write!(f, "{e}")
            }
            Self::Log(p, e) => write!(f, "{}: {e}", p.display()),
            Self::Profile(p, e) => write!(f, "{}: {e}", p.display()),
            Self::NoCamera(p) => {
                write!(
                    f,
                    "{} carries no camera characteristics: pass --camera <profile.toml>",
                    p.display()
                )
            }
        }
    }
}

impl std::error::Error for InputError {}

/// Loads the log (its format detected unless given) and the camera: the profile at `camera`
/// with the log's own characteristics (a .gcsv's axis map and readout, say) overriding it, else
/// the log's characteristics alone.
pub fn load(
    log_path: &Path,
    format: Option<Format>,
    camera: Option<&Path>,
) -> Result<(Loaded, CameraProfile), InputError> {
    let log =
        logs::load(log_path, format).map_err(|e| InputError::Log(log_path.to_path_buf(), e))?;
    let frames = log.frames().map_err(|e| InputError::Log(log_path.to_path_buf(), e))?;
    let profile = match camera {
        Some(path) => {
            let profile = CameraProfile::load(path)
                .map_err(|e| InputError::Profile(path.to_path_buf(), e))?;
            if log.camera.is_empty() {
                profile
            } else {
                let mut records = profile.spec.to_records();
                records.extend_from_slice(&log.camera);
                CameraSpec::from_records(&records)
                    .and_then(|spec| {
                        CameraProfile::from_spec(
                            format!("{} with the log's values", profile.name),
                            spec,
                        )
                    })
                    .map_err(|e| InputError::Profile(path.to_path_buf(), e))?
            }
        }
        None if !log.camera.is_empty() => CameraSpec::from_records(&log.camera)
            .and_then(|spec| CameraProfile::from_spec("from the log".into(), spec))
            .map_err(|e| InputError::Profile(log_path.to_path_buf(), e))?,
        None => return Err(InputError::NoCamera(log_path.to_path_buf())),
    };
    Ok((Loaded { log, frames }, profile))
}

/// The log as a gyrofuse recording (docs/recording-format.md): header, one comment per source
/// file naming its format and `producer`, the camera, then frames and gyro samples.
pub fn recording_text(loaded: &Loaded, profile: &CameraProfile, producer: &str) -> String {
    let mut text = String::new();
    // Writing into a String cannot fail; the fmt::Result is the trait's.
    let _ = recording::write_header(&mut text);
    for (path, format) in &loaded.log.files {
        text.push_str(&format!(
            "# converted from {} ({}) by {producer}\n",
            path.display(),
            format.name()
        ));
    }
    text.push_str(&format!("# camera: {}\n", profile.name));
    let records = profile
        .spec
        .to_records()
        .into_iter()
        .map(Record::Camera)
        .chain(loaded.frames.iter().map(|f| Record::Frame(*f)))
        .chain(loaded.log.gyro.iter().map(|s| Record::Gyro(*s, GyroKind::Calibrated)))
        .chain(
            loaded.log.gyro_uncalibrated.iter().map(|s| Record::Gyro(*s, GyroKind::Uncalibrated)),
        );
    for r in records {
        let _ = recording::write_record(&mut text, &r);
    }
    text
}
