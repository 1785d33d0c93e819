//! gyrofuse-core: the gyro field of GyroFlow+ as a `no_std`, heap-free, panic-free engine.
//!
//! A phone's gyroscope tells how the camera turned between two frames, whatever the image
//! shows. This crate turns Android gyro readings into that motion:
//!
//! 1. [`gyro`]: validated samples (ns on CLOCK_BOOTTIME, rad/s in device axes) in a
//!    fixed-capacity history that drops duplicates, rejects bad samples and remembers gaps;
//! 2. [`integrate`]: relative rotations between any two times, by the authors' integrator
//!    ([`Integrator::Official`]) or the physical one ([`Integrator::Exact`], default);
//! 3. [`camera`]: intrinsics, device→camera rotation, time offset and rolling-shutter timing
//!    from Android metadata;
//! 4. [`patches`]: the per-row-patch homographies `H_n = K R(t_b,n) Rᵀ(t_a,n) K⁻¹`;
//! 5. [`field`]: the dense field (banded, SLERP or per-row) at any pyramid level, forward or
//!    backward, into a caller buffer; [`warp`]: an image plane aligned onto the next frame.
//!
//! Nothing allocates; every buffer is the caller's. Bad input is a typed error, and no input
//! makes any function panic. Times are integer ns throughout; rotations are f64; fields f32.
//!
//! ```
//! use gyrofuse_core::{CameraModel, DeviceToCamera, Engine, FieldDirection, FieldSettings, Frame,
//!     GyroSample, HistoryConfig, Intrinsics, LensFacing, ReadoutDirection, RowInstant};
//!
//! let k = Intrinsics { fx: 573.9, fy: 575.0, cx: 406.0, cy: 309.0, skew: 0.0 };
//! let orientation = DeviceToCamera::SensorOrientation { degrees: 90, facing: LensFacing::Back };
//! let camera = CameraModel::from_stream_intrinsics(
//!     800, 600, k, orientation, 0, ReadoutDirection::TopToBottom, RowInstant::ExposureStart,
//! )?;
//! let mut engine: Engine<1024> = Engine::new(camera, FieldSettings::default(), HistoryConfig::default())?;
//! // 0.2 rad/s about the device's y axis, sampled at 1 kHz for 100 ms.
//! for i in 0..=100 {
//!     engine.push_gyro(GyroSample::new(i * 1_000_000, [0.0, 0.2, 0.0]))?;
//! }
//! let frame = |number, t| Frame { number, timestamp_ns: t, exposure_ns: 5_000_000,
//!     rolling_shutter_skew_ns: 33_000_000 };
//! let (a, b) = (frame(1, 10_000_000), frame(2, 43_333_333));
//! let mut field = vec![0.0f32; 800 * 600 * 2];
//! engine.write_field(&a, &b, 0, FieldDirection::Forward, &mut field, 800, 600, 1600)?;
//! // Device y is camera -x for this camera: a tilt, the scene moves along image y by about
//! // fy · ω · Δt = 575 px · 0.2 rad/s · 33.3 ms.
//! let centre = (300 * 800 + 400) * 2;
//! let (u, v) = (field[centre], field[centre + 1]);
//! assert!(u.abs() < 0.01 && (v.abs() - 575.0 * 0.2 * 0.033333).abs() < 0.01);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]
#![deny(clippy::indexing_slicing, clippy::unwrap_used, clippy::expect_used, clippy::panic)]
#![cfg_attr(
    test,
    allow(clippy::indexing_slicing, clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

#[cfg(test)]
extern crate std;

pub mod camera;
pub mod engine;
pub mod field;
pub mod frame;
pub mod gyro;
pub mod integrate;
pub mod log;
mod math;
pub mod patches;
pub mod rotation;
pub mod sync;
pub mod track;
pub mod warp;

pub use camera::{
    AndroidCameraMetadata, CameraError, CameraModel, DeviceToCamera, Intrinsics, LensFacing,
    ReadoutDirection, Rect, RowInstant,
};
pub use engine::Engine;
pub use field::{
    FieldDirection, FieldError, FieldMode, FieldSettings, LandingRow, level_size, write_field,
};
pub use frame::{Frame, FrameError};
pub use gyro::{
    CoverageError, GyroHistory, GyroRejectReason, GyroRejected, GyroSample, GyroStats,
    HistoryConfig, HistoryConfigError, PushOutcome,
};
pub use integrate::{Integrator, PairError, RateModel, relative_rotation};
pub use patches::{PatchAnchor, PatchHomographies, PatchLayout};
pub use sync::{AddedPair, PointMatch, SyncConfig, SyncError, SyncEstimate, SyncEstimator};
pub use track::{TrackError, TrackerConfig, track, workspace_len};
pub use warp::{Border, Pixel, Plane, PlaneMut, warp_plane};
