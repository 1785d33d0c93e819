//! Warping an image plane by the per-row gyro homographies: frame a resampled onto frame b's
//! pixel grid (how a frame is aligned onto the next), bilinear, into a caller buffer.
//!
//! Output pixel `p` of frame b (row `y`) samples frame a at `H⁻¹_y p`, with `H⁻¹_y` the
//! backward homography of that row in the chosen field mode. Samples are taken with pixel
//! centres at integer coordinates; a tap outside the source reads the [`Border`] value
//! (`Constant`) or the nearest edge pixel (`Replicate`). u8 results are rounded to nearest and
//! saturated. Planes are interleaved with 1–4 channels (gray, RGB8, RGBA, …) and a row stride
//! in elements.
//!
//! [`row`] projects a row a block of pixels at a time and samples blocks lying wholly inside the
//! source without border logic; [`sample`] takes every other pixel. Both form the same f32 sums,
//! so which path a pixel takes never changes its value. Once the planes pass the checks of
//! [`warp_plane`] or [`warp_by_homography`], nothing here can panic, whatever the homography
//! (NaN and infinities included: such a point reads the border).

use crate::camera::CameraModel;
use crate::field::{
    FieldDirection, FieldError, FieldSettings, RowHomographies, check_buffer, level_size,
};
use crate::frame::Frame;
use crate::gyro::GyroHistory;

mod row;
mod sample;

use row::{RowProjection, warp_row};

/// A sample type of an image plane.
pub trait Pixel: Copy {
    /// As f32 for interpolation.
    fn to_f32(self) -> f32;
    /// From an interpolated f32 (u8: rounded, saturated to 0..=255; NaN gives 0).
    fn from_f32(v: f32) -> Self;
}

impl Pixel for u8 {
    #[inline]
    fn to_f32(self) -> f32 {
        f32::from(self)
    }
    #[inline]
    #[allow(clippy::manual_clamp)] // `clamp` keeps NaN; `max` turns it into 0, as the cast does.
    fn from_f32(v: f32) -> Self {
        // `(v + 0.5) as u8` exactly (NaN: 0, as `max` drops it), but the saturating `as` has no
        // packed form on SSE2: clamped first and floored in f32 arithmetic, the blend packs.
        row::floor_small((v + 0.5).max(0.0).min(255.0)) as u8
    }
}

impl Pixel for f32 {
    #[inline]
    fn to_f32(self) -> f32 {
        self
    }
    #[inline]
    fn from_f32(v: f32) -> Self {
        v
    }
}

/// What a tap outside the source reads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Border<T> {
    /// This value, in every channel.
    Constant(T),
    /// The nearest edge pixel.
    Replicate,
}

/// A read-only interleaved image plane.
#[derive(Clone, Copy, Debug)]
pub struct Plane<'a, T> {
    /// Samples; row `y` starts at `y · stride`.
    pub data: &'a [T],
    /// Pixels per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Elements from one row's start to the next.
    pub stride: usize,
    /// Interleaved channels per pixel, 1..=4.
    pub channels: usize,
}

/// A writable interleaved image plane, laid out as [`Plane`].
#[derive(Debug)]
pub struct PlaneMut<'a, T> {
    /// Samples; row `y` starts at `y · stride`.
    pub data: &'a mut [T],
    /// Pixels per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Elements from one row's start to the next.
    pub stride: usize,
    /// Interleaved channels per pixel, 1..=4.
    pub channels: usize,
}

/// Warps `src` (frame a, at pyramid `level`) onto frame b's grid in `dst`. Both planes must be
/// [`level_size`]`(camera, level)` with the same channel count; nothing is written on error.
#[allow(clippy::too_many_arguments)] // Every argument is a separate input of the one operation.
pub fn warp_plane<T: Pixel, const N: usize>(
    history: &GyroHistory<N>,
    camera: &CameraModel,
    settings: &FieldSettings,
    a: &Frame,
    b: &Frame,
    level: u32,
    src: &Plane<'_, T>,
    dst: &mut PlaneMut<'_, T>,
    border: Border<T>,
) -> Result<(), FieldError> {
    let expected = level_size(camera, level)?;
    for given in [(src.width, src.height), (dst.width, dst.height)] {
        if given != expected {
            return Err(FieldError::SizeMismatch { expected, given });
        }
    }
    check_planes(src, dst)?;
    let mut rows =
        RowHomographies::new(history, camera, settings, a, b, level, FieldDirection::Backward)?;
    rows.for_each(|y, m| {
        let row = [m.m11, m.m12, m.m13, m.m21, m.m22, m.m23, m.m31, m.m32, m.m33];
        write_row(src, dst, y, &row_projection(&row, y), border);
    });
    Ok(())
}

/// Warps `src` onto `dst`'s grid by one backward homography `h` (row-major): output pixel
/// `(x, y)` samples `src` at `h · (x, y, 1)`, as [`warp_plane`] does with each row's homography.
/// The planes may differ in size, not in channels; nothing is written on error.
///
/// ```
/// use gyrofuse_core::{Border, Plane, PlaneMut, warp::warp_by_homography};
/// let data = [0u8, 10, 20, 30, 40, 50];
/// let src = Plane { data: &data, width: 3, height: 2, stride: 3, channels: 1 };
/// let mut out = [0u8; 2];
/// let mut dst = PlaneMut { data: &mut out, width: 2, height: 1, stride: 2, channels: 1 };
/// // Half a pixel right and down.
/// let h = [1.0, 0.0, 0.5, 0.0, 1.0, 0.5, 0.0, 0.0, 1.0];
/// warp_by_homography(&h, &src, &mut dst, Border::Replicate).unwrap();
/// assert_eq!(out, [20, 30]);
/// ```
pub fn warp_by_homography<T: Pixel>(
    h: &[f64; 9],
    src: &Plane<'_, T>,
    dst: &mut PlaneMut<'_, T>,
    border: Border<T>,
) -> Result<(), FieldError> {
    check_planes(src, dst)?;
    for y in 0..dst.height {
        write_row(src, dst, y, &row_projection(h, y), border);
    }
    Ok(())
}

/// The checks both warps make of their planes: 1–4 channels, the same in both, and buffers
/// that hold every row at its stride.
fn check_planes<T>(src: &Plane<'_, T>, dst: &PlaneMut<'_, T>) -> Result<(), FieldError> {
    let channels = src.channels;
    if !(1..=4).contains(&channels) || dst.channels != channels {
        return Err(FieldError::BadChannels);
    }
    check_buffer(src.data.len(), src.width, src.height, channels, src.stride)?;
    check_buffer(dst.data.len(), dst.width, dst.height, channels, dst.stride)
}

/// Row `y`'s constants of the row-major homography `h`, formed in f64 so that the f32 pixel
/// loop adds only its own rounding.
fn row_projection(h: &[f64; 9], y: usize) -> RowProjection {
    let y = y as f64;
    RowProjection {
        x: (h[0] as f32, (h[1] * y + h[2]) as f32),
        y: (h[3] as f32, (h[4] * y + h[5]) as f32),
        z: (h[6] as f32, (h[7] * y + h[8]) as f32),
    }
}

/// Output row `y` of `dst` (checked planes; a row past the buffer is skipped, not a panic).
fn write_row<T: Pixel>(
    src: &Plane<'_, T>,
    dst: &mut PlaneMut<'_, T>,
    y: usize,
    projection: &RowProjection,
    border: Border<T>,
) {
    let start = y.saturating_mul(dst.stride);
    let len = dst.width.saturating_mul(dst.channels);
    let Some(out) = dst.data.get_mut(start..start.saturating_add(len)) else { return };
    // One kernel per channel count, so the channel loops unroll.
    match dst.channels {
        1 => warp_row::<T, 1>(src, projection, border, out),
        2 => warp_row::<T, 2>(src, projection, border, out),
        3 => warp_row::<T, 3>(src, projection, border, out),
        4 => warp_row::<T, 4>(src, projection, border, out),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn u8_from_f32_rounds_and_saturates_as_the_cast_does() {
        let cast = |v: f32| (v + 0.5) as u8;
        let specials = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, f32::MAX, f32::MIN, -0.0, 0.0];
        let steps = (-4_000..=70_000).map(|k| k as f32 / 256.0);
        let ties = (-3..=300).map(|k| k as f32 + 0.5).flat_map(|t| [t, t.next_up(), t.next_down()]);
        let mut state = 7u32;
        let random = core::iter::repeat_with(move || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            f32::from_bits(state)
        });
        for v in specials.into_iter().chain(steps).chain(ties).chain(random.take(200_000)) {
            assert_eq!(u8::from_f32(v), cast(v), "{v} ({:#x})", v.to_bits());
        }
    }
}
