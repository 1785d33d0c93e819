//! [`Engine`]: one gyro history, one camera and one set of field settings behind a small API,
//! the shape the C ABI and JNI wrap. It adds no behaviour of its own: every call forwards to
//! the module that does the work.

use crate::camera::CameraModel;
use crate::field::{self, FieldDirection, FieldError, FieldSettings};
use crate::frame::Frame;
use crate::gyro::{
    GyroHistory, GyroRejected, GyroSample, GyroStats, HistoryConfig, HistoryConfigError,
    PushOutcome,
};
use crate::integrate::PairError;
use crate::patches::PatchHomographies;
use crate::warp::{self, Border, Pixel, Plane, PlaneMut};

/// Gyro history of capacity `N`, camera model and field settings.
#[derive(Clone, Debug)]
pub struct Engine<const N: usize = { crate::gyro::DEFAULT_CAPACITY }> {
    history: GyroHistory<N>,
    camera: CameraModel,
    settings: FieldSettings,
}

impl<const N: usize> Engine<N> {
    /// An engine with an empty history.
    pub fn new(
        camera: CameraModel,
        settings: FieldSettings,
        history: HistoryConfig,
    ) -> Result<Self, HistoryConfigError> {
        Ok(Self { history: GyroHistory::new(history)?, camera, settings })
    }

    /// Stores one gyro sample (ns on CLOCK_BOOTTIME, rad/s in device axes).
    pub fn push_gyro(&mut self, sample: GyroSample) -> Result<PushOutcome, GyroRejected> {
        self.history.push(sample)
    }

    /// Forgets every held gyro sample (after a clock jump); the counters stay.
    pub fn clear_history(&mut self) {
        self.history.clear();
    }

    /// The gyro history.
    pub fn history(&self) -> &GyroHistory<N> {
        &self.history
    }

    /// Push counters.
    pub fn stats(&self) -> &GyroStats {
        self.history.stats()
    }

    /// The camera model.
    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }

    /// The field settings.
    pub fn settings(&self) -> &FieldSettings {
        &self.settings
    }

    /// Per-patch rotations and homographies of frames `a` → `b`.
    pub fn patch_homographies(&self, a: &Frame, b: &Frame) -> Result<PatchHomographies, PairError> {
        let s = &self.settings;
        PatchHomographies::compute(&self.history, &self.camera, s.integrator, s.layout, a, b)
    }

    /// Dense field of `a` → `b` at `level` into `out` (interleaved u, v; see
    /// [`field::write_field`]).
    #[allow(clippy::too_many_arguments)] // Every argument is a separate input of the one operation.
    pub fn write_field(
        &self,
        a: &Frame,
        b: &Frame,
        level: u32,
        direction: FieldDirection,
        out: &mut [f32],
        width: usize,
        height: usize,
        stride: usize,
    ) -> Result<(), FieldError> {
        field::write_field(
            &self.history,
            &self.camera,
            &self.settings,
            a,
            b,
            level,
            direction,
            out,
            width,
            height,
            stride,
        )
    }

    /// Frame a's plane `src` warped onto frame b's grid in `dst` (see [`warp::warp_plane`]).
    pub fn warp<T: Pixel>(
        &self,
        a: &Frame,
        b: &Frame,
        level: u32,
        src: &Plane<'_, T>,
        dst: &mut PlaneMut<'_, T>,
        border: Border<T>,
    ) -> Result<(), FieldError> {
        warp::warp_plane(&self.history, &self.camera, &self.settings, a, b, level, src, dst, border)
    }
}
