//! Orientation from gyro rates: relative rotations between any two times inside the history.
//!
//! Two integrators:
//! - [`Integrator::Official`] reproduces the authors' released code (`gyro_readings_to_H.py`):
//!   zero-order hold forward (the rate of sample k-1 holds on `[t_{k-1}, t_k]`), partial first
//!   and last intervals, one rotation per interval, factors right-multiplied in time order. Their
//!   factor is `exp([M ω dt]×)ᵀ` (their axis permutation equals the proper `M` of a back camera
//!   at 90° up to this transpose), and their homography is `K R K⁻¹`.
//! - [`Integrator::Exact`] is the physical model: `C_b C_aᵀ = (E_1 ⋯ E_n)ᵀ` with
//!   `E = exp([ω_cam dt]×)` in true time order, `H = K (E_1 ⋯ E_n)ᵀ K⁻¹`, with a choice of rate
//!   model. [`RateModel::Linear`] interpolates the rate linearly between samples (samples are
//!   instantaneous rates at their timestamps) and integrates each interval with the fourth-order
//!   Magnus step `θ = h(ω₀+ω₁)/2 + h²/12 ω₀×ω₁`.
//!
//! Both work through a cursor that integrates once from the first sample of a window and hands
//! out the orientation at non-decreasing times, so a frame pair costs one pass over its samples.

use nalgebra::{Matrix3, Vector3};

use crate::camera::{self, CameraModel, RowInstant};
use crate::frame::{Frame, FrameError};
use crate::gyro::{CoverageError, GyroHistory, GyroSample};
use crate::rotation::{self, Rotation};

/// How the rate is modelled between samples in [`Integrator::Exact`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RateModel {
    /// The rate of a sample holds until the next sample (as the authors).
    ZeroOrderHold,
    /// The rate varies linearly between samples.
    #[default]
    Linear,
}

/// Which integrator turns rates into rotations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integrator {
    /// The authors' released code, factor for factor (for parity with their data and weights).
    Official,
    /// Physically ordered product with the given rate model.
    Exact(RateModel),
}

impl Default for Integrator {
    /// `Exact(Linear)`: the lowest error against continuous trajectories (see `docs/`).
    fn default() -> Self {
        Self::Exact(RateModel::Linear)
    }
}

/// Why a frame pair cannot be integrated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum PairError {
    /// Frame a is not a possible frame.
    FrameA(FrameError),
    /// Frame b is not a possible frame.
    FrameB(FrameError),
    /// The gyro history does not cover the pair's window.
    Coverage(CoverageError),
}

impl core::fmt::Display for PairError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::FrameA(e) => write!(f, "frame a: {e}"),
            Self::FrameB(e) => write!(f, "frame b: {e}"),
            Self::Coverage(e) => write!(f, "{e}"),
        }
    }
}

impl core::error::Error for PairError {}

/// Readout clock of one frame on the gyro clock: `t(u) = base + skew · u` ns for the readout
/// fraction `u` in [0, 1].
#[derive(Clone, Copy, Debug)]
struct FrameClock {
    base_ns: i64,
    skew_ns: f64,
}

impl FrameClock {
    fn new(camera: &CameraModel, frame: &Frame) -> Result<Self, FrameError> {
        frame.validate()?;
        let mid = match camera.row_instant() {
            RowInstant::ExposureStart => 0,
            RowInstant::MidExposure => frame.exposure_ns / 2,
        };
        let base_ns = frame
            .timestamp_ns
            .checked_add(camera.gyro_time_offset_ns())
            .and_then(|t| t.checked_add(mid))
            .ok_or(FrameError::TimeOverflow)?;
        Ok(Self { base_ns, skew_ns: frame.rolling_shutter_skew_ns as f64 })
    }

    /// Integer-ns bounds of `t(u)` for `u` in [lo, hi].
    fn bounds_ns(&self, u_lo: f64, u_hi: f64) -> (i64, i64) {
        let lo = crate::math::floor(self.skew_ns * u_lo) as i64;
        let hi = -(crate::math::floor(-self.skew_ns * u_hi) as i64);
        (self.base_ns.saturating_add(lo), self.base_ns.saturating_add(hi))
    }
}

/// The camera-axis body rate (rad/s) at readout fraction `u` of `frame` and its time
/// derivative (rad/s²): the history's rate interpolated linearly between the samples around that
/// instant (gyro clock), `ω_cam = M ω`, and the slope of that interval. `None` when the frame is
/// impossible or the history does not hold samples on both sides.
pub(crate) fn camera_rate_at<const N: usize>(
    history: &GyroHistory<N>,
    camera: &CameraModel,
    frame: &Frame,
    u: f64,
) -> Option<(Vector3<f64>, Vector3<f64>)> {
    let clock = FrameClock::new(camera, frame).ok()?;
    let offset = clock.skew_ns * u;
    let whole = crate::math::floor(offset);
    let t_ns = clock.base_ns.checked_add(whole as i64)?;
    let window = history.window(t_ns, t_ns.checked_add(1)?).ok()?;
    let (s0, s1) = (history.get(window.first)?, history.get(window.last)?);
    let span_ns = s1.t_ns.saturating_sub(s0.t_ns) as f64;
    let m = camera.device_to_camera();
    let (r0, r1) = (m * Vector3::from(s0.rate), m * Vector3::from(s1.rate));
    if span_ns <= 0.0 {
        return Some((r0, Vector3::zeros()));
    }
    let w = ((t_ns.saturating_sub(s0.t_ns)) as f64 + (offset - whole)) / span_ns;
    Some((r0 + (r1 - r0) * w.clamp(0.0, 1.0), (r1 - r0) / (span_ns * 1e-9)))
}

/// The orientation track of one window of samples.
struct Track<'h, const N: usize> {
    history: &'h GyroHistory<N>,
    first: usize,
    last: usize,
    origin_ns: i64,
    m: Matrix3<f64>,
    integrator: Integrator,
}

/// Integration state: orientation `q` at sample `k` (time `t_k` ns after the origin).
#[derive(Clone, Copy, Debug)]
struct Cursor {
    k: usize,
    t_k: f64,
    q: Rotation,
}

impl<const N: usize> Track<'_, N> {
    fn start(&self) -> Cursor {
        Cursor { k: self.first, t_k: 0.0, q: Rotation::identity() }
    }

    fn sample(&self, k: usize) -> Option<(f64, Vector3<f64>)> {
        self.history.get(k).map(|s: &GyroSample| {
            ((s.t_ns - self.origin_ns) as f64, camera::to_camera(&self.m, &s.rate))
        })
    }

    /// Orientation at `t` ns after the origin. Calls with non-decreasing `t` cost one pass over
    /// the window in total; an earlier `t` restarts from the window's first sample.
    fn orientation(&self, c: &mut Cursor, t: f64) -> Rotation {
        if t < c.t_k {
            *c = self.start();
        }
        let Some((_, mut w_k)) = self.sample(c.k) else { return c.q };
        while c.k < self.last {
            let Some((t_next, w_next)) = self.sample(c.k + 1) else { break };
            if t_next > t {
                let step = self.step(w_k, w_next, t_next - c.t_k, t - c.t_k);
                return rotation::compose(&c.q, &step);
            }
            let step = self.step(w_k, w_next, t_next - c.t_k, t_next - c.t_k);
            c.q = rotation::compose(&c.q, &step);
            c.k += 1;
            c.t_k = t_next;
            w_k = w_next;
        }
        // At or past the window's last sample: hold its rate (only reached within rounding).
        let step = self.step(w_k, w_k, 1.0, t - c.t_k);
        rotation::compose(&c.q, &step)
    }

    /// `G` from the track's relative orientation `F(t_a)⁻¹ F(t_b)`: the authors use it as it is,
    /// the physical model transposes it (`C_b C_aᵀ = (E_1 ⋯ E_n)ᵀ`).
    fn homography_rotation(&self, relative: Rotation) -> Rotation {
        match self.integrator {
            Integrator::Official => relative,
            Integrator::Exact(_) => relative.inverse(),
        }
    }

    /// Rotation over the first `tau` ns of the interval of `span` ns whose end rates are `w0`,
    /// `w1`.
    #[inline]
    fn step(&self, w0: Vector3<f64>, w1: Vector3<f64>, span: f64, tau: f64) -> Rotation {
        let h = tau * 1e-9;
        let v = match self.integrator {
            Integrator::Official => -w0 * h,
            Integrator::Exact(RateModel::ZeroOrderHold) => w0 * h,
            Integrator::Exact(RateModel::Linear) => return linear_step(w0, w1, span, tau),
        };
        rotation::from_rotation_vector(v)
    }
}

/// Rotation over the first `tau` ns of an interval of `span` ns whose rate varies linearly from
/// `w0` to `w1` (rad/s): the fourth-order Magnus step.
#[inline]
pub(crate) fn linear_step(w0: Vector3<f64>, w1: Vector3<f64>, span: f64, tau: f64) -> Rotation {
    let h = tau * 1e-9;
    // Full steps (the common case) skip the division.
    let w_end = if tau >= span {
        w1
    } else if span > 0.0 {
        w0 + (w1 - w0) * (tau / span)
    } else {
        w0
    };
    let v = (w0 + w_end) * (0.5 * h) + w0.cross(&w_end) * (h * h * (1.0 / 12.0));
    rotation::from_rotation_vector(v)
}

/// The rotation `G` between the camera orientations at `t_a_ns` and `t_b_ns` (gyro clock, ns):
/// a far point seen along ray `r_a` at `t_a` is seen along `r_b ~ G r_a` at `t_b`, so
/// `x_b ~ K G K⁻¹ x_a`. `device_to_camera` is `M` (`ω_cam = M ω_device`). The times may come in
/// either order; the history must cover both without a gap.
pub fn relative_rotation<const N: usize>(
    history: &GyroHistory<N>,
    device_to_camera: &Matrix3<f64>,
    integrator: Integrator,
    t_a_ns: i64,
    t_b_ns: i64,
) -> Result<Rotation, CoverageError> {
    let window = history.window(t_a_ns.min(t_b_ns), t_a_ns.max(t_b_ns))?;
    let origin_ns = history.get(window.first).map_or(0, |s| s.t_ns);
    let track = Track {
        history,
        first: window.first,
        last: window.last,
        origin_ns,
        m: *device_to_camera,
        integrator,
    };
    let (mut ca, mut cb) = (track.start(), track.start());
    let q_a = track.orientation(&mut ca, t_a_ns.saturating_sub(origin_ns) as f64);
    let q_b = track.orientation(&mut cb, t_b_ns.saturating_sub(origin_ns) as f64);
    Ok(track.homography_rotation(q_a.inverse() * q_b))
}

/// Relative rotations between rows of two frames.
///
/// [`Pair::rotation`] gives `G` with `x_b ~ K G K⁻¹ x_a` for a point seen at readout fraction
/// `u_a` in frame a and `u_b` in frame b. Queries must come with non-decreasing fractions for
/// the one-pass cost (others are still right, only slower).
pub struct Pair<'h, const N: usize> {
    track: Track<'h, N>,
    clock_a: FrameClock,
    clock_b: FrameClock,
    cursor_a: Cursor,
    cursor_b: Cursor,
}

impl<'h, const N: usize> Pair<'h, N> {
    /// Prepares frames `a` → `b` for readout fractions in `[u_lo, u_hi]`; fails when a frame is
    /// impossible or the history does not cover every needed time without a gap.
    pub fn new(
        history: &'h GyroHistory<N>,
        camera: &CameraModel,
        integrator: Integrator,
        a: &Frame,
        b: &Frame,
        u_lo: f64,
        u_hi: f64,
    ) -> Result<Self, PairError> {
        let clock_a = FrameClock::new(camera, a).map_err(PairError::FrameA)?;
        let clock_b = FrameClock::new(camera, b).map_err(PairError::FrameB)?;
        let (a_lo, a_hi) = clock_a.bounds_ns(u_lo, u_hi);
        let (b_lo, b_hi) = clock_b.bounds_ns(u_lo, u_hi);
        let window = history.window(a_lo.min(b_lo), a_hi.max(b_hi)).map_err(PairError::Coverage)?;
        let origin_ns = history.get(window.first).map_or(0, |s| s.t_ns);
        let track = Track {
            history,
            first: window.first,
            last: window.last,
            origin_ns,
            m: *camera.device_to_camera(),
            integrator,
        };
        let start = track.start();
        Ok(Self { track, clock_a, clock_b, cursor_a: start, cursor_b: start })
    }

    /// `G` for readout fraction `u_a` of frame a and `u_b` of frame b.
    pub fn rotation(&mut self, u_a: f64, u_b: f64) -> Rotation {
        let t_a = self.relative_time(&self.clock_a, u_a);
        let t_b = self.relative_time(&self.clock_b, u_b);
        let q_a = self.track.orientation(&mut self.cursor_a, t_a);
        let q_b = self.track.orientation(&mut self.cursor_b, t_b);
        self.track.homography_rotation(q_a.inverse() * q_b)
    }

    /// `G` for every fraction `u` in `us` (same fraction in both frames), into `out`: frame a's
    /// orientations first, then frame b's, so one cursor walks the window once.
    pub fn rotations_same_fraction(&mut self, us: &[f64], out: &mut [Rotation]) {
        let mut cursor = self.track.start();
        for (o, &u) in out.iter_mut().zip(us) {
            let t_a = self.relative_time(&self.clock_a, u);
            *o = self.track.orientation(&mut cursor, t_a);
        }
        for (o, &u) in out.iter_mut().zip(us) {
            let t_b = self.relative_time(&self.clock_b, u);
            let q_b = self.track.orientation(&mut cursor, t_b);
            *o = self.track.homography_rotation(o.inverse() * q_b);
        }
    }

    fn relative_time(&self, clock: &FrameClock, u: f64) -> f64 {
        // Integer part first so that nothing is lost to the size of boot-time stamps.
        clock.base_ns.saturating_sub(self.track.origin_ns) as f64 + clock.skew_ns * u
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gyro::HistoryConfig;

    /// Constant rate about the camera z axis (M = identity) at 1 kHz for 100 ms.
    fn spinning(rate: f64) -> GyroHistory<256> {
        let mut h = GyroHistory::new(HistoryConfig::default()).unwrap();
        for i in 0..=100 {
            h.push(GyroSample::new(i * 1_000_000, [0.0, 0.0, rate])).unwrap();
        }
        h
    }

    #[test]
    fn a_constant_rate_gives_the_closed_form_rotation_for_every_integrator() {
        // Rotating the camera by +θ about z turns world rays by −θ in camera axes: G = Rz(−θ).
        let h = spinning(0.5);
        let m = Matrix3::identity();
        let expected = Rotation::from_axis_angle(&Vector3::z_axis(), -0.5 * 0.0375);
        // The authors' order differs only in how non-commuting factors are ordered: for a
        // rotation about one fixed axis it agrees too.
        for integrator in [
            Integrator::Exact(RateModel::Linear),
            Integrator::Exact(RateModel::ZeroOrderHold),
            Integrator::Official,
        ] {
            let g = relative_rotation(&h, &m, integrator, 10_250_000, 47_750_000).unwrap();
            assert!(rotation::angle(&(g.inverse() * expected)) < 1e-14, "{integrator:?}");
        }
    }

    #[test]
    fn swapping_the_times_inverts_the_rotation() {
        let mut h = GyroHistory::<256>::new(HistoryConfig::default()).unwrap();
        for i in 0..=100i64 {
            let t = i as f64 * 1e-3;
            h.push(GyroSample::new(i * 1_000_000, [(9.0 * t).sin(), 0.3, (5.0 * t).cos()]))
                .unwrap();
        }
        let m = Matrix3::identity();
        let f = relative_rotation(&h, &m, Integrator::default(), 3_100_000, 71_900_000).unwrap();
        let b = relative_rotation(&h, &m, Integrator::default(), 71_900_000, 3_100_000).unwrap();
        assert!(rotation::angle(&(f * b)) < 1e-14);
    }

    #[test]
    fn times_outside_the_history_are_refused() {
        let h = spinning(0.5);
        let m = Matrix3::identity();
        assert!(matches!(
            relative_rotation(&h, &m, Integrator::default(), 0, 100_000_001),
            Err(CoverageError::NotCovered { .. })
        ));
    }
}
