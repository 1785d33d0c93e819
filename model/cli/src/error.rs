//! The tool's one error type: every library error it can meet, each mapped here, and only
//! here, to the message and the exit status `main` gives.

use std::fmt;
use std::path::PathBuf;
use std::process::ExitCode;

use gyrofuse_eval::EvalError;
use gyrofuse_io::FileError;
use gyrofuse_io::image::ImageError;
use gyrofuse_io::input::InputError;
use gyrofuse_io::replay::ReplayError;
use gyrofuse_runtime::RuntimeError;
use gyrofuse_synth::SynthError;

/// Why a command failed.
#[derive(Debug)]
pub enum CliError {
    /// An argument is out of range or arguments do not go together.
    Usage(String),
    /// A file could not be read or written.
    File(FileError),
    /// An image could not be read or written.
    Image(ImageError),
    /// A file the command reads is malformed.
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        what: String,
    },
    /// The log or its camera could not be loaded.
    Input(InputError),
    /// A frame pair could not be replayed or its gyro field computed.
    Replay(ReplayError),
    /// The core refused a request.
    Field(gyrofuse_core::FieldError),
    /// The core refused the gyro history's configuration.
    History(gyrofuse_core::HistoryConfigError),
    /// The evaluation failed.
    Eval(EvalError),
    /// The synthetic benchmark failed.
    Synth(SynthError),
    /// Some of the items a command works on failed, each reported before this.
    Incomplete(String),
    /// A worker thread failed without an error of its own.
    Worker(&'static str),
    /// The network could not be loaded or run.
    Model {
        /// The model file.
        path: PathBuf,
        /// The runtime's reason.
        error: RuntimeError,
    },
}

impl CliError {
    /// The process's exit status: 2 for a usage error (as clap's own), 1 for any other failure.
    pub fn exit_code(&self) -> ExitCode {
        match self {
            Self::Usage(_) => ExitCode::from(2),
            _ => ExitCode::FAILURE,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Usage(e) => f.write_str(e),
            Self::File(e) => write!(f, "{e}"),
            Self::Image(e) => write!(f, "{e}"),
            Self::Malformed { path, what } => write!(f, "{}: {what}", path.display()),
            Self::Input(e) => write!(f, "{e}"),
            Self::Replay(e) => write!(f, "{e}"),
            Self::Field(e) => write!(f, "{e}"),
            Self::History(e) => write!(f, "{e}"),
            Self::Eval(e) => write!(f, "{e}"),
            Self::Synth(e) => write!(f, "{e}"),
            Self::Worker(e) => f.write_str(e),
            Self::Incomplete(e) => f.write_str(e),
            // The runtime's file error already names the file.
            Self::Model { error: e @ RuntimeError::Io(..), .. } => write!(f, "{e}"),
            Self::Model { path, error } => write!(f, "{}: {error}", path.display()),
        }
    }
}

impl std::error::Error for CliError {}

macro_rules! from {
    ($($source:ty => $variant:ident),* $(,)?) => {
        $(impl From<$source> for CliError {
            fn from(e: $source) -> Self {
                Self::$variant(e)
            }
        })*
    };
}

from!(
    FileError => File,
    ImageError => Image,
    InputError => Input,
    ReplayError => Replay,
    gyrofuse_core::FieldError => Field,
    gyrofuse_core::HistoryConfigError => History,
    EvalError => Eval,
    SynthError => Synth,
);
