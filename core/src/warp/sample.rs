//! One bilinear sample at any point, taps outside the source reading the border: the path of
//! the pixels near the source's edges and of any sample point the row kernel cannot take
//! (non-finite, far outside). Cannot panic: every read is checked and falls back.

use super::{Border, Pixel, Plane};

/// Bilinear sample of `src` at (`sx`, `sy`) into the channels of `out`.
#[inline]
pub(super) fn sample_bilinear<T: Pixel>(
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
pub(super) fn sample_bilinear_general<T: Pixel>(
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
