//! The runtime's one error type: what went wrong loading or running a model, naming the cause.

use std::fmt;
use std::path::PathBuf;

/// Why a model could not be loaded or run.
#[derive(Debug)]
#[non_exhaustive]
pub enum RuntimeError {
    /// The model file could not be read.
    Io(PathBuf, std::io::Error),
    /// The bytes are not an ONNX model (no protobuf `ModelProto` with a graph).
    NotOnnx(String),
    /// The graph has no input of this name (`frame_a`, `frame_b`, `gyro_field`).
    MissingInput(String),
    /// The graph has no output of this name (`flow`, `fusion_map`, `homography_field`).
    MissingOutput(String),
    /// An input or output is not f32.
    NotFloat(String),
    /// An input or output has another shape than the metadata's input size implies.
    ShapeMismatch {
        /// The input or output.
        name: String,
        /// The shape the contract asks for.
        expected: Vec<usize>,
        /// The shape the graph declares (`?` for an unknown dimension).
        found: String,
    },
    /// A `gyrofuse.*` metadata property is absent.
    MissingMetadata(&'static str),
    /// A `gyrofuse.*` metadata property has a value this runtime does not implement.
    BadMetadata {
        /// The key.
        key: &'static str,
        /// Its value.
        value: String,
        /// What is accepted.
        expected: &'static str,
    },
    /// The graph uses operators tract 0.23 does not implement (their ONNX op types).
    UnsupportedOp(Vec<String>),
    /// tract could not analyse, type or optimise the graph (its error text).
    Load(String),
    /// The thread pool for `threads > 1` could not be started.
    Threads(String),
    /// tract failed while running the graph (its error text).
    Run(String),
    /// A frame or gyro field has unusable dimensions or a buffer of the wrong length.
    FrameSize(String),
}

impl fmt::Display for RuntimeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io(p, e) => write!(f, "{}: {e}", p.display()),
            Self::NotOnnx(why) => write!(f, "not an ONNX model: {why}"),
            Self::MissingInput(n) => write!(f, "the model has no input named {n:?}"),
            Self::MissingOutput(n) => write!(f, "the model has no output named {n:?}"),
            Self::NotFloat(n) => write!(f, "the model's {n:?} is not float32"),
            Self::ShapeMismatch { name, expected, found } => {
                write!(
                    f,
                    "the model's {name:?} is {found}, not {expected:?} (the size its metadata declares)"
                )
            }
            Self::MissingMetadata(key) => write!(f, "the model has no metadata property {key:?}"),
            Self::BadMetadata { key, value, expected } => {
                write!(
                    f,
                    "the model's metadata {key:?} is {value:?}; this runtime takes {expected}"
                )
            }
            Self::UnsupportedOp(ops) => {
                write!(f, "tract 0.23 does not implement the operators {}", ops.join(", "))
            }
            Self::Load(e) => write!(f, "tract could not prepare the model: {e}"),
            Self::Threads(e) => write!(f, "could not start the thread pool: {e}"),
            Self::Run(e) => write!(f, "running the model failed: {e}"),
            Self::FrameSize(e) => f.write_str(e),
        }
    }
}

impl std::error::Error for RuntimeError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io(_, e) => Some(e),
            _ => None,
        }
    }
}
