//! gyrofuse-ffi: the C ABI of gyrofuse (`libgyrofuse.a`, `libgyrofuse.so`, header
//! `include/gyrofuse.h`), a thin shell over safe, host-tested Rust.
//!
//! - [`engine`]: the engine behind the handle: a wait-free sensor queue, the core engine and
//!   the last 64 frames behind a compute-side mutex;
//! - [`config`]: `gyrofuse_config` and its checks; [`result`]: result codes and messages;
//! - [`capi`]: the `extern "C"` functions, each a few lines inside one panic-catching
//!   boundary. It is the only module with `unsafe`, apart from:
//! - `jni` (feature `jni`): the natives of the Java class `dev.gyrofuse.GyroFuse` over the same
//!   engine, one error policy turning every error into a typed Java exception, zero-copy
//!   direct buffers (its entry points and its buffer module allow `unsafe`).
//!
//! - [`network`]: the GyroFlow+ network (feature `network`, tract) behind `gyrofuse_flow_model_*`
//!   and `gyrofuse_engine_fused_flow`; without the feature those calls exist and fail with
//!   `GYROFUSE_MODEL_NOT_BUILT`.
//!
//! Image warping (`gyrofuse_engine_warp_u8` / `_f32`) goes through [`engine::Engine::warp`].
//!
//! - [`sync`]: on-line gyro–camera sync (`gyrofuse_engine_new_with_sync`,
//!   `gyrofuse_engine_sync_*`): the estimator and tracker buffers an engine holds, its C types.

// The C ABI's promise that no bug takes the host down rests on catching panics at every entry
// point; with `panic = "abort"` each caught panic would abort the camera HAL process instead.
#[cfg(all(panic = "abort", not(feature = "accept-panic-abort")))]
compile_error!(
    "gyrofuse-ffi is built with panic = \"abort\": a bug would then abort the host process instead of \
     returning GYROFUSE_PANIC. Build with panic = \"unwind\" (the default), or enable the feature \
     `accept-panic-abort` to accept that (docs/c-api.md, 'What never crash covers')."
);

pub mod alloc;
pub mod capi;
pub mod config;
pub mod engine;
#[cfg(feature = "jni")]
pub mod jni;
pub mod network;
pub mod queue;
pub mod result;
pub mod sync;

pub use config::gyrofuse_config;
pub use engine::{Engine, gyrofuse_stats};
pub use result::gyrofuse_result;
pub use sync::{gyrofuse_point_match, gyrofuse_sync_config, gyrofuse_sync_estimate};
