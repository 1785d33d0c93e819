//! Dense gyro fields: per-pixel motion `(u, v) = (H p)_xy / (H p)_z − p` of frame a's pixels
//! into frame b, written into a caller buffer of interleaved `u, v` f32 with any row stride.
//!
//! Which homography a row uses is the field mode:
//! - [`FieldMode::Banded`]: the authors' convention. Band `i` of `P` covers rows
//!   `[i·(H/P), (i+1)·(H/P))` (integer division, the last band takes the remainder) and uses
//!   patch `i`'s homography.
//! - [`FieldMode::Slerp`]: the paper's. The row at stream fraction `φ` (its top edge, readout
//!   order) takes the rotation SLERPed between the two patches around it, at `s = φ·P − anchor`;
//!   rows beyond the first or last anchor extrapolate along the same geodesic. No steps between
//!   bands.
//! - [`FieldMode::PerRow`]: every row at its own time (the limit of infinitely many patches).
//!
//! Pyramid level `k` is evaluated directly at the level's pixels (`W >> k` × `H >> k`), with
//! intrinsics `f / 2^k`, `c' = (c + ½)/2^k − ½` and row times of the level's rows: it equals the
//! field of a camera `2^k` times smaller, in that camera's pixels. The backward field (frame b's
//! pixels into frame a) uses the inverse rotations; the authors' approximation, the negated
//! forward field, is [`FieldDirection::NegatedForward`].
//!
//! Once [`write_field`] has checked the buffer and the pair's coverage, it cannot fail; nothing
//! here panics or allocates. Points that a homography maps to infinity (`z = 0`, a rotation of
//! more than the half field of view) give non-finite values.

use core::fmt;

use heapless::Vec;
use nalgebra::{Matrix3, Vector3};

use crate::camera::{CameraModel, ReadoutDirection};
use crate::frame::Frame;
use crate::gyro::GyroHistory;
use crate::integrate::{Integrator, Pair, PairError};
use crate::patches::{MAX_PATCHES, PatchHomographies, PatchLayout};
use crate::rotation::{self, Rotation};

/// Deepest pyramid level accepted.
pub const MAX_LEVEL: u32 = 12;

/// How rows between patch anchors get their rotation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FieldMode {
    /// One homography per band (the authors' released code).
    Banded,
    /// SLERP between patch rotations for every row (the paper).
    #[default]
    Slerp,
    /// Every row integrated at its own time.
    PerRow,
}

/// Which way the field points.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FieldDirection {
    /// Frame a's pixels into frame b.
    #[default]
    Forward,
    /// Frame b's pixels into frame a, from the inverse rotations.
    Backward,
    /// The negated forward field (the authors' approximation of the backward field).
    NegatedForward,
}

/// Everything that chooses how a field is computed. The default is the most accurate set
/// measured against continuous motion (docs/accuracy.md): `Exact(Linear)`, 14 patches at the
/// band centres, SLERP.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FieldSettings {
    /// Rates → rotations.
    pub integrator: Integrator,
    /// Row patches.
    pub layout: PatchLayout,
    /// Rows between patches.
    pub mode: FieldMode,
    /// Which row of the other frame a pixel is read at.
    pub landing: LandingRow,
}

/// Which row's instant of the other frame a pixel's homography uses.
///
/// A point seen on row `y` of frame a that lands on row `y_b` of frame b is exposed there at
/// `t_b(y_b)`, not at `t_b(y)`: pairing row `y` with row `y` (the paper, the authors' code) is
/// off by the camera's rotation during `skew · (y_b − y) / H`, a few hundredths of a pixel at
/// hand-shake rates and more with fast motion. [`LandingRow::Solved`] corrects it per pixel:
/// `q' = (I − K [ω Δ + ω̇ Δ²/2]× K⁻¹) H_y p` with `Δ = dt/dy · (y_b − y)`, `ω` the camera-axis
/// rate at `t_b(y)` (linear between samples), `ω̇` its slope there, and `y_b` found by two
/// fixed-point steps. The neglected terms (second order in `ω Δ`, the rate's curvature over
/// `Δ`) stay far below 1e-3 px at hand-shake rates. The backward field solves the landing row in
/// frame a the same way; the negated forward
/// field, an approximation already, does not.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LandingRow {
    /// Row `y` of one frame with row `y` of the other (the paper's and authors' field).
    #[default]
    SameRow,
    /// The row where the pixel lands, solved per pixel.
    Solved,
}

/// Why a field could not be written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum FieldError {
    /// The frames or the gyro history do not allow the pair.
    Pair(PairError),
    /// The level is above [`MAX_LEVEL`] or leaves no pixel.
    BadLevel,
    /// The buffer's width and height are not the level's.
    SizeMismatch {
        /// Expected (width, height) at the level.
        expected: (usize, usize),
        /// Given (width, height).
        given: (usize, usize),
    },
    /// The row stride is below the row's length (elements).
    StrideTooSmall,
    /// A plane's channel count is not 1..=4 or differs between source and destination.
    BadChannels,
    /// The buffer is shorter than `(height − 1) · stride + row length` elements.
    BufferTooSmall {
        /// Elements needed.
        needed: usize,
        /// Elements given.
        given: usize,
    },
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Pair(e) => write!(f, "{e}"),
            Self::BadLevel => {
                write!(f, "pyramid level must be 0..={MAX_LEVEL} and leave at least one pixel")
            }
            Self::SizeMismatch { expected, given } => {
                write!(
                    f,
                    "buffer is {}x{} but the level is {}x{}",
                    given.0, given.1, expected.0, expected.1
                )
            }
            Self::StrideTooSmall => f.write_str("row stride is shorter than a row"),
            Self::BadChannels => {
                f.write_str("planes need 1..=4 channels, the same in source and destination")
            }
            Self::BufferTooSmall { needed, given } => {
                write!(f, "buffer holds {given} elements but {needed} are needed")
            }
        }
    }
}

impl core::error::Error for FieldError {}

impl FieldSettings {
    /// The authors' released pipeline: their integrator, `patches` row patches at the band
    /// starts, banded field. For parity with their data and their network's weights.
    pub fn authors(patches: usize) -> Result<Self, crate::patches::PatchLayoutError> {
        Ok(Self {
            integrator: Integrator::Official,
            layout: PatchLayout::new(patches, crate::patches::PatchAnchor::BandStart)?,
            mode: FieldMode::Banded,
            landing: LandingRow::SameRow,
        })
    }
}

impl From<PairError> for FieldError {
    fn from(e: PairError) -> Self {
        Self::Pair(e)
    }
}

/// (width, height) of pyramid level `level` of the camera's stream: `(W >> k, H >> k)`.
pub fn level_size(camera: &CameraModel, level: u32) -> Result<(usize, usize), FieldError> {
    if level > MAX_LEVEL {
        return Err(FieldError::BadLevel);
    }
    let (w, h) = ((camera.width() >> level) as usize, (camera.height() >> level) as usize);
    if w == 0 || h == 0 {
        return Err(FieldError::BadLevel);
    }
    Ok((w, h))
}

/// A caller's buffer of `height` rows, each `stride` elements apart, of which the first
/// `width · channels` are written.
pub(crate) fn check_buffer(
    len: usize,
    width: usize,
    height: usize,
    channels: usize,
    stride: usize,
) -> Result<(), FieldError> {
    let row = width.saturating_mul(channels);
    if stride < row {
        return Err(FieldError::StrideTooSmall);
    }
    let needed = (height.saturating_sub(1)).saturating_mul(stride).saturating_add(row);
    if len < needed {
        return Err(FieldError::BufferTooSmall { needed, given: len });
    }
    Ok(())
}

/// Writes the gyro field of frames `a` → `b` at pyramid `level` into `out`: row `y` starts at
/// `out[y · stride]` and holds `u, v` (px at the level, f32) for `x = 0..width`.
///
/// `width`, `height` must be [`level_size`]`(camera, level)`. Nothing is written on error.
#[allow(clippy::too_many_arguments)] // Every argument is a separate input of the one operation.
pub fn write_field<const N: usize>(
    history: &GyroHistory<N>,
    camera: &CameraModel,
    settings: &FieldSettings,
    a: &Frame,
    b: &Frame,
    level: u32,
    direction: FieldDirection,
    out: &mut [f32],
    width: usize,
    height: usize,
    stride: usize,
) -> Result<(), FieldError> {
    let expected = level_size(camera, level)?;
    if expected != (width, height) {
        return Err(FieldError::SizeMismatch { expected, given: (width, height) });
    }
    check_buffer(out.len(), width, height, 2, stride)?;
    let mut rows = RowHomographies::new(history, camera, settings, a, b, level, direction)?;
    let negate = direction == FieldDirection::NegatedForward;
    let landing = match (settings.landing, direction) {
        (LandingRow::Solved, FieldDirection::Forward) => {
            Some(Landing::new(history, camera, b, &rows))
        }
        (LandingRow::Solved, FieldDirection::Backward) => {
            Some(Landing::new(history, camera, a, &rows))
        }
        _ => None,
    };
    rows.for_each(|y, h| {
        let start = y.saturating_mul(stride);
        if let Some(row) = out.get_mut(start..start.saturating_add(2 * width)) {
            match &landing {
                Some(l) => l.fill_row(row, y, h),
                None => fill_row(row, y as f64, h),
            }
            if negate {
                row.iter_mut().for_each(|v| *v = -*v);
            }
        }
    });
    Ok(())
}

/// Writes `u, v` for `x = 0..row.len()/2` on image row `y` of homography `h`.
///
/// The numerators are formed as `H p − p (H p)_z` per row in f64, so the f32 loop works on
/// flow-sized numbers and keeps ~1e-7 relative precision of the flow, not of the coordinates.
#[inline]
pub(crate) fn fill_row(row: &mut [f32], y: f64, h: &Matrix3<f64>) {
    // z = h20 x + c;  u·z = x (p0 − h20 x) + a;  v·z = x r + s.
    let c = h.m32 * y + h.m33;
    let a = h.m12 * y + h.m13;
    let p0 = (h.m11 - c) as f32;
    let q = h.m31 as f32;
    let r = (h.m21 - y * h.m31) as f32;
    let s = (h.m22 * y + h.m23 - y * c) as f32;
    let (a, c) = (a as f32, c as f32);
    // The column comes from an i32 counter: i32 → f32 is one packed instruction on SSE2
    // (`cvtdq2ps`), while usize → f32 has no packed form before AVX-512, so the vectorised loop
    // converted lane by lane and ran at less than half the speed. Both give the same f32 for
    // every column; rows are at most 65535 px, far below the i32::MAX where the zip stops.
    for (uv, i) in row.as_chunks_mut::<2>().0.iter_mut().zip(0..i32::MAX) {
        let x = i as f32;
        let inv_z = 1.0 / (q * x + c);
        let u = (x * (p0 - q * x) + a) * inv_z;
        let v = (x * r + s) * inv_z;
        uv[0] = u;
        uv[1] = v;
    }
}

/// What [`LandingRow::Solved`] needs: the frame the pixels land in, its row timing at the level
/// and the intrinsics.
struct Landing<'h, const N: usize> {
    history: &'h GyroHistory<N>,
    camera: CameraModel,
    frame: Frame,
    k: Matrix3<f64>,
    k_inv: Matrix3<f64>,
    rows: usize,
    rows_exact: f64,
    /// Seconds per image row of the level (negative when the last row is read first).
    dt_dy: f64,
}

impl<'h, const N: usize> Landing<'h, N> {
    fn new(
        history: &'h GyroHistory<N>,
        camera: &CameraModel,
        frame: &Frame,
        rows: &RowHomographies<'_, N>,
    ) -> Self {
        let timing = camera.row_timing();
        let du_dphi = timing.readout_fraction(1.0) - timing.readout_fraction(0.0);
        let sign = match camera.readout_direction() {
            ReadoutDirection::TopToBottom => 1.0,
            ReadoutDirection::BottomToTop => -1.0,
        };
        let dt_dy = sign * frame.rolling_shutter_skew_ns as f64 * 1e-9 * du_dphi / rows.rows_exact;
        Self {
            history,
            camera: *camera,
            frame: *frame,
            k: rows.k,
            k_inv: rows.k_inv,
            rows: rows.rows,
            rows_exact: rows.rows_exact,
            dt_dy,
        }
    }

    /// Row `y` of homography `h` with the landing row solved per pixel (see [`LandingRow`]).
    fn fill_row(&self, row: &mut [f32], y: usize, h: &Matrix3<f64>) {
        fill_row(row, y as f64, h);
        let Some(correction) = self.correction(y, h) else { return };
        // The same-row field at full speed, then the correction, which is smooth along the row
        // (hundredths of a pixel at hand-shake rates, varying slowly over the width), exact every
        // KNOT columns and linear between: the interpolation error is about 2e-4 of the
        // correction (4e-4 px on a 2.1 px correction at 1.5 rad/s; tested).
        let (mut x0, mut c0) = (0usize, correction(0.0));
        for (chunk_index, chunk) in row.as_chunks_mut::<2>().0.chunks_mut(KNOT).enumerate() {
            let x1 = (chunk_index + 1) * KNOT;
            let c1 = correction(x1 as f64);
            let span = (x1 - x0) as f64;
            let (u0, v0) = (c0.0 as f32, c0.1 as f32);
            let (du, dv) = (((c1.0 - c0.0) / span) as f32, ((c1.1 - c0.1) / span) as f32);
            for (uv, j) in chunk.iter_mut().zip(0..i32::MAX) {
                let t = j as f32;
                uv[0] += u0 + du * t;
                uv[1] += v0 + dv * t;
            }
            (x0, c0) = (x1, c1);
        }
    }

    /// The exact correction of row `y` at column `x`: the solved position minus the same-row
    /// one, px; `None` when the history holds no rate there (the row stays same-row).
    fn correction(&self, y: usize, h: &Matrix3<f64>) -> Option<impl Fn(f64) -> (f64, f64)> {
        let i = match self.camera.readout_direction() {
            ReadoutDirection::TopToBottom => y,
            ReadoutDirection::BottomToTop => self.rows.saturating_sub(1 + y),
        };
        let u = self.camera.row_timing().readout_fraction(i as f64 / self.rows_exact);
        let (w, dw) = crate::integrate::camera_rate_at(self.history, &self.camera, &self.frame, u)?;
        let cross = |v: Vector3<f64>| Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0);
        // The rotation over Δ is θ = ω Δ + ω̇ Δ²/2: q' = q − Δ (B₀ + Δ/2 · B₁) p.
        let b0 = self.k * cross(w) * self.k_inv * h;
        let b1 = self.k * cross(dw * 0.5) * self.k_inv * h;
        let yf = y as f64;
        // M (x, y, 1) = (column 0) x + (a per-row constant), for H, B₀ and B₁.
        let at = move |m: Matrix3<f64>| {
            let c = [m.m12 * yf + m.m13, m.m22 * yf + m.m23, m.m32 * yf + m.m33];
            move |x: f64| [m.m11 * x + c[0], m.m21 * x + c[1], m.m31 * x + c[2]]
        };
        let (hq, b0q, b1q) = (at(*h), at(b0), at(b1));
        let dt_dy = self.dt_dy;
        Some(move |x: f64| {
            let ([qx, qy, qz], [ax, ay, az], [bx, by, bz]) = (hq(x), b0q(x), b1q(x));
            let (mut px, mut py, mut pz) = (qx, qy, qz);
            for _ in 0..2 {
                let delta = dt_dy * (py / pz - yf);
                px = qx - delta * (ax + delta * bx);
                py = qy - delta * (ay + delta * by);
                pz = qz - delta * (az + delta * bz);
            }
            (px / pz - qx / qz, py / pz - qy / qz)
        })
    }
}

/// Columns between exact evaluations of the landing-row correction.
const KNOT: usize = 16;

/// The homography of every row of one level, in readout order.
pub(crate) struct RowHomographies<'h, const N: usize> {
    source: Source<'h, N>,
    k: Matrix3<f64>,
    k_inv: Matrix3<f64>,
    rows: usize,
    rows_exact: f64,
    readout: ReadoutDirection,
    inverse: bool,
    camera: CameraModel,
}

#[allow(clippy::large_enum_variant)] // One lives on the stack per field call; boxing needs a heap.
enum Source<'h, const N: usize> {
    Banded(PatchHomographies),
    /// The patches and, per neighbouring pair, `log(G_n⁻¹ G_{n+1})`, so that a row costs one
    /// exponential instead of a full SLERP.
    Slerp(PatchHomographies, Vec<Vector3<f64>, MAX_PATCHES>),
    PerRow(Pair<'h, N>),
}

impl<'h, const N: usize> RowHomographies<'h, N> {
    pub(crate) fn new(
        history: &'h GyroHistory<N>,
        camera: &CameraModel,
        settings: &FieldSettings,
        a: &Frame,
        b: &Frame,
        level: u32,
        direction: FieldDirection,
    ) -> Result<Self, FieldError> {
        let (_, rows) = level_size(camera, level)?;
        let rows_exact = f64::from(camera.height()) / crate::camera::level_scale(level);
        let patches = || {
            PatchHomographies::compute(history, camera, settings.integrator, settings.layout, a, b)
        };
        let source = match settings.mode {
            FieldMode::PerRow => {
                let timing = camera.row_timing();
                let last = (rows - 1) as f64 / rows_exact;
                let (lo, hi) = (timing.readout_fraction(0.0), timing.readout_fraction(last));
                Source::PerRow(Pair::new(history, camera, settings.integrator, a, b, lo, hi)?)
            }
            FieldMode::Banded => Source::Banded(patches()?),
            FieldMode::Slerp => {
                let patches = patches()?;
                let steps = patches
                    .rotations()
                    .windows(2)
                    .filter_map(|g| match g {
                        [g0, g1] => Some(rotation::to_rotation_vector(&(g0.inverse() * g1))),
                        _ => None,
                    })
                    .collect();
                Source::Slerp(patches, steps)
            }
        };
        let intrinsics = camera.intrinsics().at_level(level);
        Ok(Self {
            source,
            k: intrinsics.matrix(),
            k_inv: crate::patches::inverse_intrinsics(&intrinsics),
            rows,
            rows_exact,
            readout: camera.readout_direction(),
            inverse: direction == FieldDirection::Backward,
            camera: *camera,
        })
    }

    /// Calls `f(y, H_y)` for every image row `y` of the level, in readout order.
    pub(crate) fn for_each(&mut self, mut f: impl FnMut(usize, &Matrix3<f64>)) {
        // A banded field changes its homography only between bands: build it once per band.
        let mut band_h: Option<(usize, Matrix3<f64>)> = None;
        for i in 0..self.rows {
            let y = match self.readout {
                ReadoutDirection::TopToBottom => i,
                ReadoutDirection::BottomToTop => self.rows - 1 - i,
            };
            let (g, band) = self.rotation(i);
            let h = match (band, band_h) {
                (Some(b), Some((held, h))) if b == held => h,
                _ => {
                    let g = if self.inverse { g.inverse() } else { g };
                    let h = self.k * rotation::to_matrix(&g) * self.k_inv;
                    band_h = band.map(|b| (b, h));
                    h
                }
            };
            f(y, &h);
        }
    }

    /// Rotation of the row `i`-th in readout order, and its band when the mode has bands.
    fn rotation(&mut self, i: usize) -> (Rotation, Option<usize>) {
        let phi = i as f64 / self.rows_exact;
        match &mut self.source {
            Source::PerRow(pair) => {
                let u = self.camera.row_timing().readout_fraction(phi);
                (pair.rotation(u, u), None)
            }
            Source::Banded(patches) => {
                let p = patches.len();
                let band_rows = self.rows / p;
                // Fewer rows than patches: spread the rows over the patches instead.
                let band = i.checked_div(band_rows).unwrap_or(i * p / self.rows).min(p - 1);
                (patches.rotations().get(band).copied().unwrap_or_default(), Some(band))
            }
            Source::Slerp(patches, steps) => {
                let g = patches.rotations();
                let Some(first) = g.first() else { return (Rotation::identity(), None) };
                if steps.is_empty() {
                    return (*first, None);
                }
                let s = phi * g.len() as f64 - patches.layout().anchor().offset();
                let n = (crate::math::floor(s).max(0.0) as usize).min(steps.len() - 1);
                match (g.get(n), steps.get(n)) {
                    // slerp(G_n, G_{n+1}, t) = G_n exp(t log(G_n⁻¹ G_{n+1})).
                    (Some(g0), Some(step)) => {
                        (g0 * rotation::from_rotation_vector(step * (s - n as f64)), None)
                    }
                    _ => (*first, None),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{DeviceToCamera, Intrinsics, LensFacing, RowInstant};
    use crate::gyro::{GyroSample, HistoryConfig};

    #[test]
    fn the_interpolated_landing_correction_is_the_exact_one() {
        let mut history = GyroHistory::<512>::new(HistoryConfig::default()).unwrap();
        for i in 0..=200i64 {
            let t = i as f64 * 1e-3;
            let w = [1.5 * (12.0 * t).sin(), 1.2 * (8.0 * t).cos(), 0.4 * (18.0 * t).sin()];
            history.push(GyroSample::new(10_000_000 + i * 1_000_000, w)).unwrap();
        }
        let k = Intrinsics { fx: 500.0, fy: 505.0, cx: 321.0, cy: 238.0, skew: 0.3 };
        let facing = DeviceToCamera::SensorOrientation { degrees: 90, facing: LensFacing::Back };
        let cam = CameraModel::from_stream_intrinsics(
            640,
            480,
            k,
            facing,
            0,
            ReadoutDirection::TopToBottom,
            RowInstant::ExposureStart,
        )
        .unwrap();
        let frame = |t| Frame {
            number: 0,
            timestamp_ns: t,
            exposure_ns: 0,
            rolling_shutter_skew_ns: 30_000_000,
        };
        let (a, b) = (frame(50_000_000), frame(83_333_333));
        let settings = FieldSettings {
            mode: FieldMode::PerRow,
            landing: LandingRow::Solved,
            ..FieldSettings::default()
        };
        let mut rows =
            RowHomographies::new(&history, &cam, &settings, &a, &b, 0, FieldDirection::Forward)
                .unwrap();
        let landing = Landing::new(&history, &cam, &b, &rows);
        let (mut worst, mut largest) = (0.0f64, 0.0f64);
        rows.for_each(|y, h| {
            let mut same = [0.0f32; 2 * 640];
            let mut solved = [0.0f32; 2 * 640];
            fill_row(&mut same, y as f64, h);
            landing.fill_row(&mut solved, y, h);
            let exact = landing.correction(y, h).unwrap();
            for x in 0..640 {
                let (cu, cv) = exact(x as f64);
                largest = largest.max(cu.hypot(cv));
                let du = f64::from(solved[2 * x] - same[2 * x]) - cu;
                let dv = f64::from(solved[2 * x + 1] - same[2 * x + 1]) - cv;
                worst = worst.max(du.hypot(dv));
            }
        });
        assert!(largest > 0.05, "the motion makes a correction worth testing ({largest} px)");
        // Linear interpolation between knots 16 columns apart: measured 2.1e-4 of the largest
        // correction on this violent motion.
        assert!(
            worst < 1e-3 * largest,
            "interpolated vs exact correction: {worst} px (largest correction {largest} px)"
        );
    }
}
