//! The GyroFlow+ network behind the C ABI and JNI: a loaded model ([`Network`], over
//! `gyrofuse_runtime::FlowModel` on tract) and the checks of its frames and output
//! buffers, turning every runtime error into a result code plus the runtime's message.
//!
//! Only with the feature `network`; without it the same calls exist and fail with
//! `GYROFUSE_MODEL_NOT_BUILT`, so that a HAL that only wants the gyro field links no tract.
//!
//! Unlike the engine's calls, loading and running a model allocate (tract's plan, its
//! intermediate tensors, the frame-size outputs before they are copied out): a camera HAL
//! loads once at start-up and runs on a thread where allocation is acceptable.

use crate::result::gyrofuse_result::{self, *};

/// `gyrofuse_model_info.precision`: float32 weights.
pub const GYROFUSE_PRECISION_F32: u32 = 0;
/// `gyrofuse_model_info.precision`: int8 (quantised) weights; inputs and outputs stay float.
pub const GYROFUSE_PRECISION_INT8: u32 = 1;

/// What a loaded model is: its metadata and threads.
#[allow(non_camel_case_types)] // The C name.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct gyrofuse_model_info {
    /// The network's input width, px (frames of any size are resized to it).
    pub input_width: u32,
    /// The network's input height, px.
    pub input_height: u32,
    /// `GYROFUSE_PRECISION_F32` or `GYROFUSE_PRECISION_INT8`.
    pub precision: u32,
    /// The gyro field mode the network was trained with (`GYROFUSE_FIELD_MODE_*`); an engine
    /// feeding it must be configured with the same `field_mode`.
    pub field_mode: u32,
    /// Threads the model runs on.
    pub threads: u32,
}

/// A failed model call: its code and the runtime's message naming the cause.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ModelError {
    /// The result code.
    pub code: gyrofuse_result,
    /// What went wrong, in English.
    pub message: String,
}

impl ModelError {
    /// An error of `code` with `message`.
    pub fn new(code: gyrofuse_result, message: impl Into<String>) -> Self {
        Self { code, message: message.into() }
    }
}

/// An interleaved RGB8 frame borrowed from the caller: `width × height` pixels, rows `stride`
/// bytes apart, in `data`.
#[derive(Clone, Copy, Debug)]
pub struct Rgb8<'a> {
    /// The bytes, at least `stride · (height − 1) + 3 · width`.
    pub data: &'a [u8],
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
    /// Bytes from one row to the next.
    pub stride: usize,
}

impl Rgb8<'_> {
    /// The frame's own checks, as result codes: a zero size is `GYROFUSE_SIZE_MISMATCH`, a
    /// stride under `3 · width` `GYROFUSE_STRIDE_TOO_SMALL`, too few bytes `GYROFUSE_BAD_LENGTH`.
    pub fn check(&self, which: &str) -> Result<(), ModelError> {
        let (w, h, stride) = (self.width, self.height, self.stride);
        if w == 0 || h == 0 {
            return Err(ModelError::new(
                GYROFUSE_SIZE_MISMATCH,
                format!("{which} is {w}×{h} pixels"),
            ));
        }
        if stride < w.saturating_mul(3) {
            return Err(ModelError::new(
                GYROFUSE_STRIDE_TOO_SMALL,
                format!("{which}'s stride of {stride} bytes is shorter than {w} RGB pixels"),
            ));
        }
        let needed = stride.saturating_mul(h - 1).saturating_add(w.saturating_mul(3));
        if self.data.len() < needed {
            return Err(ModelError::new(
                GYROFUSE_BAD_LENGTH,
                format!(
                    "{which} ({w}×{h}, stride {stride}) needs {needed} bytes, not {}",
                    self.data.len()
                ),
            ));
        }
        Ok(())
    }
}

/// Where a run writes, all at the frame size and tightly packed: `flow` (interleaved u, v, px,
/// `2 · width · height` floats) always; the fusion map (`width · height`), the homography field
/// (as `flow`) and the fitted 3×3 homography (row-major, `h33 = 1`) where given.
#[derive(Debug)]
pub struct Outputs<'a> {
    /// The fused flow a → b.
    pub flow: &'a mut [f32],
    /// The SGF fusion map, in [0, 1].
    pub fusion_map: Option<&'a mut [f32]>,
    /// The homography decoder's dense field.
    pub homography_field: Option<&'a mut [f32]>,
    /// The homography fitted to the homography field (NaN where the field is degenerate).
    pub homography: Option<&'a mut [f64; 9]>,
}

impl Outputs<'_> {
    /// `GYROFUSE_BUFFER_TOO_SMALL` unless every given buffer holds a `width × height` output.
    pub fn check(&self, width: usize, height: usize) -> Result<(), ModelError> {
        let pixels = width.saturating_mul(height);
        let need = |name: &str, have: usize, per_pixel: usize| {
            let want = pixels.saturating_mul(per_pixel);
            if have < want {
                Err(ModelError::new(
                    GYROFUSE_BUFFER_TOO_SMALL,
                    format!("{name} holds {have} floats, not {want}"),
                ))
            } else {
                Ok(())
            }
        };
        need("the flow buffer", self.flow.len(), 2)?;
        if let Some(f) = &self.fusion_map {
            need("the fusion map buffer", f.len(), 1)?;
        }
        if let Some(f) = &self.homography_field {
            need("the homography field buffer", f.len(), 2)?;
        }
        Ok(())
    }
}

#[cfg(feature = "network")]
pub use built::Network;
#[cfg(not(feature = "network"))]
pub use stub::Network;

/// The error of every network call in a library built without the feature `network`.
pub fn not_built() -> ModelError {
    ModelError::new(GYROFUSE_MODEL_NOT_BUILT, "libgyrofuse was built without the feature `network`")
}

/// Without the feature `network`: the same calls, each failing with `GYROFUSE_MODEL_NOT_BUILT`;
/// no network can be made, so the methods on one are unreachable.
#[cfg(not(feature = "network"))]
mod stub {
    use gyrofuse_core::FieldMode;

    use super::*;

    /// No network: this library was built without the feature `network`.
    #[derive(Debug)]
    pub struct Network {
        never: core::convert::Infallible,
    }

    impl Network {
        /// Always `GYROFUSE_MODEL_NOT_BUILT`.
        pub fn from_bytes(_: &[u8], _: u32) -> Result<Box<Self>, ModelError> {
            Err(not_built())
        }

        /// Always `GYROFUSE_MODEL_NOT_BUILT`.
        pub fn from_path(_: &str, _: u32) -> Result<Box<Self>, ModelError> {
            Err(not_built())
        }

        /// Unreachable: no network exists.
        pub fn info(&self) -> gyrofuse_model_info {
            match self.never {}
        }

        /// Unreachable: no network exists.
        pub fn field_mode(&self) -> FieldMode {
            match self.never {}
        }

        /// Unreachable: no network exists.
        pub fn run(
            &self,
            _: Rgb8<'_>,
            _: Rgb8<'_>,
            _: &[f32],
            _: Outputs<'_>,
        ) -> Result<(), ModelError> {
            match self.never {}
        }
    }
}

/// The network, when the crate is built with the feature `network`.
#[cfg(feature = "network")]
mod built {
    use gyrofuse_core::FieldMode;
    use gyrofuse_runtime::{FlowModel, Options, Precision, RgbView, RuntimeError};

    use super::*;
    use crate::config::{
        GYROFUSE_FIELD_MODE_BANDED, GYROFUSE_FIELD_MODE_PER_ROW, GYROFUSE_FIELD_MODE_SLERP,
    };

    /// A loaded, optimised GyroFlow+ model. `Sync`: runs may come from several threads at once.
    #[derive(Debug)]
    pub struct Network {
        model: FlowModel,
    }

    impl Network {
        /// Loads the ONNX bytes of a model (copied by the loader; the caller may free them after).
        /// `threads`: 1 runs on the calling thread, more start a private pool, 0 takes the
        /// machine's parallelism.
        pub fn from_bytes(bytes: &[u8], threads: u32) -> Result<Box<Self>, ModelError> {
            let options = Options { threads: threads as usize };
            FlowModel::from_bytes(bytes, &options)
                .map(|model| Box::new(Self { model }))
                .map_err(|e| from_runtime(&e))
        }

        /// Loads an `.onnx` file (see [`Network::from_bytes`]).
        pub fn from_path(path: &str, threads: u32) -> Result<Box<Self>, ModelError> {
            let options = Options { threads: threads as usize };
            FlowModel::from_path(path, &options)
                .map(|model| Box::new(Self { model }))
                .map_err(|e| from_runtime(&e))
        }

        /// The model's metadata and threads.
        pub fn info(&self) -> gyrofuse_model_info {
            let info = self.model.info();
            gyrofuse_model_info {
                input_width: info.input_width as u32,
                input_height: info.input_height as u32,
                precision: match info.precision {
                    Precision::F32 => GYROFUSE_PRECISION_F32,
                    Precision::Int8 => GYROFUSE_PRECISION_INT8,
                },
                field_mode: field_mode_code(info.gyro_mode),
                threads: u32::try_from(info.threads).unwrap_or(u32::MAX),
            }
        }

        /// The gyro field mode the network was trained with.
        pub fn field_mode(&self) -> FieldMode {
            self.model.info().gyro_mode
        }

        /// Runs the network on frames a and b (same size) and `gyro_field` (the forward gyro
        /// field a → b at the frame size, interleaved, px) into `out`. `out` is written only
        /// once everything has succeeded.
        pub fn run(
            &self,
            a: Rgb8<'_>,
            b: Rgb8<'_>,
            gyro_field: &[f32],
            out: Outputs<'_>,
        ) -> Result<(), ModelError> {
            a.check("frame a")?;
            b.check("frame b")?;
            let (w, h) = (a.width, a.height);
            if (b.width, b.height) != (w, h) {
                return Err(ModelError::new(
                    GYROFUSE_SIZE_MISMATCH,
                    format!("frame a is {w}×{h} but frame b is {}×{}", b.width, b.height),
                ));
            }
            if gyro_field.len() != 2 * w * h {
                return Err(ModelError::new(
                    GYROFUSE_BAD_LENGTH,
                    format!("the gyro field has {} floats, not 2×{w}×{h}", gyro_field.len()),
                ));
            }
            out.check(w, h)?;
            let va = RgbView::with_stride(a.data, w, h, a.stride).map_err(|e| from_runtime(&e))?;
            let vb = RgbView::with_stride(b.data, w, h, b.stride).map_err(|e| from_runtime(&e))?;
            let result = self.model.run(va, vb, gyro_field).map_err(|e| from_runtime(&e))?;
            let n = w * h;
            copy_prefix(out.flow, &result.flow, 2 * n);
            if let Some(f) = out.fusion_map {
                copy_prefix(f, &result.fusion_map, n);
            }
            if let Some(f) = out.homography_field {
                copy_prefix(f, &result.homography_field, 2 * n);
            }
            if let Some(m) = out.homography {
                *m = result.homography;
            }
            Ok(())
        }
    }

    /// `dst[..n] = src[..n]` (both hold at least `n`: checked before the run).
    fn copy_prefix(dst: &mut [f32], src: &[f32], n: usize) {
        dst.iter_mut().zip(src).take(n).for_each(|(d, s)| *d = *s);
    }

    /// The `GYROFUSE_FIELD_MODE_*` value of a core field mode.
    pub(crate) fn field_mode_code(mode: FieldMode) -> u32 {
        match mode {
            FieldMode::Banded => GYROFUSE_FIELD_MODE_BANDED,
            FieldMode::PerRow => GYROFUSE_FIELD_MODE_PER_ROW,
            _ => GYROFUSE_FIELD_MODE_SLERP,
        }
    }

    /// The result code and message of a runtime error.
    fn from_runtime(e: &RuntimeError) -> ModelError {
        let code = match e {
            RuntimeError::Io(..) => GYROFUSE_MODEL_UNREADABLE,
            RuntimeError::NotOnnx(_)
            | RuntimeError::MissingInput(_)
            | RuntimeError::MissingOutput(_)
            | RuntimeError::NotFloat(_)
            | RuntimeError::ShapeMismatch { .. }
            | RuntimeError::MissingMetadata(_)
            | RuntimeError::BadMetadata { .. } => GYROFUSE_MODEL_INVALID,
            RuntimeError::UnsupportedOp(_) => GYROFUSE_MODEL_UNSUPPORTED,
            RuntimeError::Load(_) => GYROFUSE_MODEL_LOAD_FAILED,
            RuntimeError::Threads(_) => GYROFUSE_MODEL_THREADS,
            RuntimeError::Run(_) => GYROFUSE_MODEL_RUN_FAILED,
            RuntimeError::FrameSize(_) => GYROFUSE_SIZE_MISMATCH,
            _ => GYROFUSE_INTERNAL,
        };
        ModelError::new(code, e.to_string())
    }
}
