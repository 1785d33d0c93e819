//! Why a benchmark sample, a prediction or a report could not be scored or read.

use std::fmt;
use std::path::PathBuf;

use gyrofuse_io::FileError;
use gyrofuse_io::image::ImageError;
use gyrofuse_io::input::InputError;
use gyrofuse_io::profile::ProfileError;
use gyrofuse_io::replay::ReplayError;
use gyrofuse_io::sync::SyncRunError;

/// Why a benchmark sample, a prediction or a report could not be scored or read.
#[derive(Debug)]
#[non_exhaustive]
pub enum EvalError {
    /// A file could not be read or written.
    File(FileError),
    /// An image could not be read or written.
    Image(ImageError),
    /// A file of the benchmark, of a prediction or a report is malformed.
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        what: String,
    },
    /// A method name or a `NAME=DIR` prediction spec is not usable.
    Method(String),
    /// A sample's recording could not be loaded with its camera.
    Recording(InputError),
    /// A recording holds no frames.
    NoFrames(PathBuf),
    /// A pair's gyro field could not be computed.
    Replay(ReplayError),
    /// The replay's history configuration was refused.
    History(gyrofuse_core::HistoryConfigError),
    /// The core refused a field or warp request.
    Field(gyrofuse_core::FieldError),
    /// Frames, flows or masks of a pair disagree in size, or are empty.
    Size(String),
    /// The camera with another gyro time offset and readout (`-synced`, `-true`) was refused.
    Timing(ProfileError),
    /// A sequence's sync could not be run (a frame missing or unreadable; the estimator's own
    /// refusals are no error: the declared recording is used).
    Sync(SyncRunError),
}

impl fmt::Display for EvalError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::File(e) => write!(f, "{e}"),
            Self::Image(e) => write!(f, "{e}"),
            Self::Malformed { path, what } => write!(f, "{}: {what}", path.display()),
            Self::Method(e) => f.write_str(e),
            Self::Recording(e) => write!(f, "{e}"),
            Self::NoFrames(p) => write!(f, "{}: no frames", p.display()),
            Self::Replay(e) => write!(f, "{e}"),
            Self::History(e) => write!(f, "{e}"),
            Self::Field(e) => write!(f, "{e}"),
            Self::Size(e) => f.write_str(e),
            Self::Timing(e) => write!(f, "the camera with another offset and readout: {e}"),
            Self::Sync(e) => write!(f, "sync: {e}"),
        }
    }
}

impl std::error::Error for EvalError {}

impl From<FileError> for EvalError {
    fn from(e: FileError) -> Self {
        Self::File(e)
    }
}

impl From<ImageError> for EvalError {
    fn from(e: ImageError) -> Self {
        Self::Image(e)
    }
}

impl From<ReplayError> for EvalError {
    fn from(e: ReplayError) -> Self {
        Self::Replay(e)
    }
}
