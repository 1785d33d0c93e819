//! Warping an image plane by the per-row gyro homographies: frame a resampled onto frame b's
//! pixel grid (how a frame is aligned onto the next), bilinear, into a caller buffer.
//!
//! Output pixel `p` of frame b (row `y`) samples frame a at `H⁻¹_y p`, with `H⁻¹_y` the
//! backward homography of that row in the chosen field mode. Samples are taken with pixel
//! centres at integer coordinates; a tap outside the source reads the [`Border`] value
//! (`Constant`) or the nearest edge pixel (`Replicate`). u8 results are rounded to nearest and
//! saturated. Planes are interleaved with 1–4 channels (gray, RGB8, RGBA, …) and a row stride
//! in elements.

use crate::camera::CameraModel;
use crate::field::{
    FieldDirection, FieldError, FieldSettings, RowHomographies, check_buffer, level_size,
};
use crate::frame::Frame;
use crate::gyro::GyroHistory;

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
    fn from_f32(v: f32) -> Self {
        // `as` saturates and maps NaN to 0.
        (v + 0.5) as u8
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
    let channels = src.channels;
    if !(1..=4).contains(&channels) || dst.channels != channels {
        return Err(FieldError::BadChannels);
    }
    check_buffer(src.data.len(), src.width, src.height, channels, src.stride)?;
    check_buffer(dst.data.len(), dst.width, dst.height, channels, dst.stride)?;
    let mut rows =
        RowHomographies::new(history, camera, settings, a, b, level, FieldDirection::Backward)?;
    let (w, h) = expected;
    rows.for_each(|y, m| {
        let start = y.saturating_mul(dst.stride);
        let Some(out) = dst.data.get_mut(start..start.saturating_add(w * channels)) else { return };
        let yf = y as f64;
        // Per-row constants of H p, in f64, then the pixel loop in f32.
        let row = [
            (m.m11 as f32, (m.m12 * yf + m.m13) as f32),
            (m.m21 as f32, (m.m22 * yf + m.m23) as f32),
            (m.m31 as f32, (m.m32 * yf + m.m33) as f32),
        ];
        for (x, px) in out.chunks_exact_mut(channels).enumerate() {
            let xf = x as f32;
            let z = row[2].0 * xf + row[2].1;
            let sx = (row[0].0 * xf + row[0].1) / z;
            let sy = (row[1].0 * xf + row[1].1) / z;
            sample_bilinear(src, w, h, sx, sy, border, px);
        }
    });
    Ok(())
}

/// Bilinear sample of `src` at (`sx`, `sy`) into the channels of `out`.
#[inline]
fn sample_bilinear<T: Pixel>(
    src: &Plane<'_, T>,
    w: usize,
    h: usize,
    sx: f32,
    sy: f32,
    border: Border<T>,
    out: &mut [T],
) {
    // All four taps inside (almost every pixel): no clamping, no border, truncation is the floor
    // (the coordinates are non-negative). The same arithmetic as below, so the same bits.
    if sx >= 0.0 && sy >= 0.0 && sx < w.saturating_sub(1) as f32 && sy < h.saturating_sub(1) as f32
    {
        let (x0, y0) = (sx as usize, sy as usize);
        let (fx, fy) = (sx - x0 as f32, sy - y0 as f32);
        let weights = [(1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy];
        let ch = src.channels;
        let i00 = y0 * src.stride + x0 * ch;
        let taps = [i00, i00 + ch, i00 + src.stride, i00 + src.stride + ch];
        for (c, o) in out.iter_mut().enumerate() {
            let mut acc = 0.0f32;
            for (i, wgt) in taps.iter().zip(weights) {
                acc += wgt * src.data.get(i + c).map_or(0.0, |v| v.to_f32());
            }
            *o = T::from_f32(acc);
        }
        return;
    }
    sample_bilinear_general(src, w, h, sx, sy, border, out);
}

/// [`sample_bilinear`] for any sample point: taps outside the source read the border.
#[inline(never)]
fn sample_bilinear_general<T: Pixel>(
    src: &Plane<'_, T>,
    w: usize,
    h: usize,
    sx: f32,
    sy: f32,
    border: Border<T>,
    out: &mut [T],
) {
    if !(sx.is_finite() && sy.is_finite()) {
        let fill = match border {
            Border::Constant(v) => v,
            Border::Replicate => T::from_f32(0.0),
        };
        out.iter_mut().for_each(|o| *o = fill);
        return;
    }
    // Anything beyond one pixel outside reads the border alike; clamping keeps the integer
    // arithmetic below far from overflow.
    let (sx, sy) = (sx.clamp(-2.0, w as f32 + 1.0), sy.clamp(-2.0, h as f32 + 1.0));
    let (x0f, y0f) = (crate::math::floorf(sx), crate::math::floorf(sy));
    let (fx, fy) = (sx - x0f, sy - y0f);
    let (x0, y0) = (x0f as i64, y0f as i64);
    let weights = [(1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy, fx * fy];
    let taps = [(x0, y0), (x0 + 1, y0), (x0, y0 + 1), (x0 + 1, y0 + 1)];
    let (wi, hi) = (w as i64, h as i64);
    for (c, o) in out.iter_mut().enumerate() {
        let mut acc = 0.0f32;
        for ((tx, ty), wgt) in taps.iter().zip(weights) {
            let inside = (0..wi).contains(tx) && (0..hi).contains(ty);
            let value = match (inside, border) {
                (false, Border::Constant(v)) => v.to_f32(),
                _ => {
                    let (cx, cy) =
                        ((*tx).clamp(0, wi - 1) as usize, (*ty).clamp(0, hi - 1) as usize);
                    let idx = cy * src.stride + cx * src.channels + c;
                    src.data.get(idx).map_or(0.0, |v| v.to_f32())
                }
            };
            acc += wgt * value;
        }
        *o = T::from_f32(acc);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_inside_path_gives_the_bits_of_the_general_one() {
        let data: [f32; 105] = core::array::from_fn(|i| ((i * 37) % 101) as f32 * 0.731 - 20.0);
        let src = Plane { data: &data, width: 7, height: 5, stride: 21, channels: 3 };
        let bytes: [u8; 35] = core::array::from_fn(|i| ((i * 53) % 256) as u8);
        let gray = Plane { data: &bytes, width: 7, height: 5, stride: 7, channels: 1 };
        let mut state = 12345u32;
        for _ in 0..2000 {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let sx = (state >> 8) as f32 / (1u32 << 24) as f32 * 5.999;
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let sy = (state >> 8) as f32 / (1u32 << 24) as f32 * 3.999;
            let (mut fast, mut general) = ([0.0f32; 3], [0.0f32; 3]);
            sample_bilinear(&src, 7, 5, sx, sy, Border::Replicate, &mut fast);
            sample_bilinear_general(&src, 7, 5, sx, sy, Border::Replicate, &mut general);
            assert_eq!(fast.map(f32::to_bits), general.map(f32::to_bits), "({sx}, {sy})");
            let (mut fast, mut general) = ([0u8], [0u8]);
            sample_bilinear(&gray, 7, 5, sx, sy, Border::Constant(9), &mut fast);
            sample_bilinear_general(&gray, 7, 5, sx, sy, Border::Constant(9), &mut general);
            assert_eq!(fast, general, "({sx}, {sy})");
        }
    }

    #[test]
    fn far_off_and_non_finite_sample_points_read_the_border() {
        let data = [10u8, 20, 30, 40];
        let src = Plane { data: &data, width: 2, height: 2, stride: 2, channels: 1 };
        for (sx, sy) in [
            (1e30, 0.0),
            (-1e30, 1e30),
            (f32::MAX, f32::MIN),
            (f32::NAN, 0.0),
            (0.0, f32::INFINITY),
        ] {
            let mut out = [0u8];
            sample_bilinear(&src, 2, 2, sx, sy, Border::Constant(7), &mut out);
            assert_eq!(out, [7], "({sx}, {sy})");
        }
        let mut out = [0u8];
        sample_bilinear(&src, 2, 2, 1e30, -1e30, Border::Replicate, &mut out);
        assert_eq!(out, [20], "top-right corner");
        sample_bilinear(&src, 2, 2, 0.5, 0.5, Border::Replicate, &mut out);
        assert_eq!(out, [25]);
    }
}
