//! gyrofuse-runtime: the GyroFlow+ network on the device's runtime, tract-onnx 0.23.10 (pinned).
//! No command line, no files but the model's, no evaluation: what a camera HAL links (through
//! gyrofuse-ffi's feature `network`) and what the `gyrofuse` tool runs.
//!
//! [`FlowModel`] loads an ONNX file of the contract `gyrofuse_py.training.export` writes (opset 17;
//! inputs `frame_a`, `frame_b` f32 `[1, 3, H, W]` RGB in [0, 1] and `gyro_field` `[1, 2, H, W]`
//! px; outputs `flow` `[1, 2, H, W]`, `fusion_map` `[1, 1, H, W]`, `homography_field`
//! `[1, 2, H, W]` and, optional, `network_flow` `[1, 2, H, W]`; `gyrofuse.*` metadata), checks names, shapes and metadata into a typed
//! [`RuntimeError`], fixes the input shapes and optimises once. [`FlowModel::run`] does the
//! whole pair: frames (any size) and the frame-size gyro field resized to the network's size
//! ([`resize`]: PyTorch's bilinear with half-pixel centres), the network, then the outputs at
//! the frame size (the frame-size gyro field plus the network's residual resized back) and one
//! 3×3 homography fitted to the homography field ([`homography`]). The gyro field itself comes
//! from `gyrofuse-core`, computed by the caller with [`FlowModel::field_settings`], never here.
//!
//! Threads: tract-linalg's `multithread-mm` feature is on; [`Options::threads`] > 1 gives the
//! model its own rayon pool (tract's `Executor::MultiThread`), used by the matrix products and
//! the large element-wise ops of every run.
//!
//! It does not train, quantise or export: that is `model/python/gyrofuse_py/training/`.
//!
//! ```no_run
//! use gyrofuse_runtime::{FlowModel, Options, RgbView};
//! let model = FlowModel::from_path("model/weights/gyroflow-mobile-f32.onnx", &Options { threads: 2 })?;
//! let (w, h) = (800, 600);
//! let (a, b) = (vec![0u8; 3 * w * h], vec![0u8; 3 * w * h]);
//! let gyro = vec![0.0f32; 2 * w * h];
//! let out = model.run(RgbView::new(&a, w, h)?, RgbView::new(&b, w, h)?, &gyro)?;
//! println!("H = {:?}", out.homography);
//! # Ok::<(), gyrofuse_runtime::RuntimeError>(())
//! ```

#![forbid(unsafe_code)]

mod error;
pub mod homography;
mod model;
pub mod node_times;
pub mod resize;

pub use error::RuntimeError;
pub use model::{
    FIT_STEP, FlowModel, FlowOutput, INPUTS, ModelInfo, NETWORK_FLOW, OUTPUTS, Options, Precision,
    RgbView, Timings,
};
