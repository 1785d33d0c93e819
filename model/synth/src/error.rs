//! Why a sample could not be rendered or written.

use std::fmt;
use std::path::PathBuf;

use gyrofuse_io::FileError;
use gyrofuse_io::image::ImageError;

/// Why a sample could not be rendered or written.
#[derive(Debug)]
#[non_exhaustive]
pub enum SynthError {
    /// The camera profile cannot be rendered: what it lacks.
    Camera(&'static str),
    /// A photograph for the textures could not be read.
    Photo(ImageError),
    /// A photograph is smaller than 2×2 pixels.
    PhotoTooSmall(PathBuf),
    /// The photograph folder holds no PNG or JPEG.
    NoPhotos(PathBuf),
    /// No scene of the sample showed enough matchable static points.
    NoMatchableScene {
        /// The sample.
        index: usize,
        /// Scenes drawn.
        attempts: u64,
        /// Points a scene needs.
        min_points: usize,
    },
    /// A file of the dataset folder could not be written.
    File(FileError),
    /// A picture of the dataset folder could not be written.
    Image(ImageError),
}

impl fmt::Display for SynthError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Camera(why) => f.write_str(why),
            Self::Photo(e) => write!(f, "photo: {e}"),
            Self::PhotoTooSmall(p) => {
                write!(f, "{}: the photo is smaller than 2×2 pixels", p.display())
            }
            Self::NoPhotos(p) => write!(f, "{}: no .png or .jpg files", p.display()),
            Self::NoMatchableScene { index, attempts, min_points } => {
                write!(
                    f,
                    "sample {index}: no scene with {min_points} matchable static points in {attempts} attempts"
                )
            }
            Self::File(e) => write!(f, "{e}"),
            Self::Image(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SynthError {}

impl From<FileError> for SynthError {
    fn from(e: FileError) -> Self {
        Self::File(e)
    }
}
