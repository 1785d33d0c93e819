//! One output row of the warp: sample points projected a block of pixels at a time, blocks whose
//! every tap lies inside the source sampled without any border logic, the rest pixel by pixel
//! through [`sample`](super::sample).
//!
//! A block is a few fixed-size arrays, so the projection (two divides a pixel), the floors and
//! the tap weights run as packed arithmetic. Where the block's taps are consecutive pixels of one
//! row pair (a gyro warp's small rotation gives that almost everywhere) the taps are two slices
//! and the blend is packed too; otherwise the taps are loaded and blended pixel by pixel (no
//! gather without `unsafe`). Every sum is formed in the order of [`sample_bilinear`], so an
//! interior pixel gets the bits of the per-pixel path: the fast paths change speed, not results.
//! Cannot panic: a read the block cannot prove in range sends the block to the per-pixel path.

use super::sample::sample_bilinear;
use super::{Border, Pixel, Plane};

/// Pixels projected and blended together: a multiple of the widest f32 vector of the targets
/// (4 lanes on SSE2 and NEON, 8 on AVX2, 16 on AVX-512), and short enough that a block touching
/// the source's edge sends few pixels to the per-pixel path.
const BLOCK: usize = 16;

/// The most channels a plane has; sizes the blend's buffers.
const MAX_CHANNELS: usize = 4;

/// Column offsets within a block, as f32.
const LANE: [f32; BLOCK] =
    [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0];

/// Row `y` of a backward homography: column `x` samples the source at
/// `((x.0·x + x.1) / (z.0·x + z.1), (y.0·x + y.1) / (z.0·x + z.1))`.
#[derive(Clone, Copy, Debug)]
pub(super) struct RowProjection {
    pub x: (f32, f32),
    pub y: (f32, f32),
    pub z: (f32, f32),
}

impl RowProjection {
    /// The sample point of column `xf`, the arithmetic of every path.
    #[inline(always)]
    fn at(&self, xf: f32) -> (f32, f32) {
        let z = self.z.0 * xf + self.z.1;
        ((self.x.0 * xf + self.x.1) / z, (self.y.0 * xf + self.y.1) / z)
    }
}

/// Writes one output row `out` (`C` channels a pixel) from `src` through `projection`.
pub(super) fn warp_row<T: Pixel, const C: usize>(
    src: &Plane<'_, T>,
    projection: &RowProjection,
    border: Border<T>,
    out: &mut [T],
) {
    const { assert!(C >= 1 && C <= MAX_CHANNELS) };
    let (w, h) = (src.width, src.height);
    // Strict upper bounds, as in `sample_bilinear`: the right and lower taps stay inside.
    let (x_end, y_end) = (w.saturating_sub(1) as f32, h.saturating_sub(1) as f32);
    let pixels = out.len() / C;
    let mut blocks = out.chunks_exact_mut(BLOCK * C);
    // Columns count in i32 (rows are at most 65535 px): i32 → f32 is packed on every target.
    for (block, x0) in (&mut blocks).zip((0..i32::MAX).step_by(BLOCK)) {
        let x0 = x0 as f32;
        let (mut sx, mut sy) = ([0.0f32; BLOCK], [0.0f32; BLOCK]);
        let mut inside = true;
        for ((sx, sy), lane) in sx.iter_mut().zip(&mut sy).zip(LANE) {
            (*sx, *sy) = projection.at(x0 + lane);
            // `&`, not `&&`: no branch per lane. NaN fails every comparison.
            inside &= (*sx >= 0.0) & (*sy >= 0.0) & (*sx < x_end) & (*sy < y_end);
        }
        if !(inside && blend_interior::<T, C>(src, &sx, &sy, block)) {
            for ((px, sx), sy) in block.chunks_exact_mut(C).zip(sx).zip(sy) {
                sample_bilinear(src, w, h, sx, sy, border, px);
            }
        }
    }
    let tail = blocks.into_remainder();
    let first = pixels - tail.len() / C;
    for (px, x) in tail.chunks_exact_mut(C).zip(first..) {
        let (sx, sy) = projection.at(x as f32);
        sample_bilinear(src, w, h, sx, sy, border, px);
    }
}

/// Bilinear samples of a block whose taps all lie inside `src`, into `out` (`BLOCK · C`
/// elements). False, with `out` partly written, where a tap cannot be read (a buffer shorter
/// than its plane claims, which `warp_plane`'s checks rule out).
#[inline(always)]
fn blend_interior<T: Pixel, const C: usize>(
    src: &Plane<'_, T>,
    sx: &[f32; BLOCK],
    sy: &[f32; BLOCK],
    out: &mut [T],
) -> bool {
    // Struct-of-arrays, so that each step here is one packed operation.
    let (mut x0, mut y0) = ([0i32; BLOCK], [0i32; BLOCK]);
    let mut weights = [[0.0f32; BLOCK]; 4];
    let [w00, w10, w01, w11] = &mut weights;
    let lanes = w00.iter_mut().zip(w10.iter_mut()).zip(w01.iter_mut()).zip(w11.iter_mut());
    let points = sx.iter().zip(sy).zip(x0.iter_mut().zip(y0.iter_mut()));
    for ((((w00, w10), w01), w11), ((sx, sy), (x0, y0))) in lanes.zip(points) {
        (*x0, *y0) = (floor_small(*sx), floor_small(*sy));
        let (fx, fy) = (sx - *x0 as f32, sy - *y0 as f32);
        *w00 = (1.0 - fx) * (1.0 - fy);
        *w10 = fx * (1.0 - fy);
        *w01 = (1.0 - fx) * fy;
        *w11 = fx * fy;
    }
    let ([x_first, ..], [y_first, ..]) = (x0, y0);
    let steps_by_one =
        x0.iter().zip(&y0).zip(x_first..).all(|((x, y), i)| *x == i && *y == y_first);
    if steps_by_one {
        let top = y_first as usize * src.stride + x_first as usize * C;
        return blend_run::<T, C>(src, top, &weights, out);
    }
    // The loads stay scalar and so does the blend: packing loaded taps for a packed blend goes
    // through the stack, where a wide load after narrow stores stalls on store forwarding.
    // Results go to a local block first and out in one copy: a camera frame and its warp are
    // often page-aligned alike, and single stores to `out` among loads of nearby source
    // addresses then stall on 4 KiB aliasing.
    let mut blended = [T::from_f32(0.0); BLOCK * MAX_CHANNELS];
    let [w00, w10, w01, w11] = &weights;
    let weights = w00.iter().zip(w10).zip(w01).zip(w11);
    for ((px, (x0, y0)), (((w00, w10), w01), w11)) in
        blended.chunks_exact_mut(C).zip(x0.iter().zip(&y0)).zip(weights)
    {
        // `C` is the planes' channel count (`warp_row`'s dispatch), so this is a shift or lea.
        let top = *y0 as usize * src.stride + *x0 as usize * C;
        let (Some((tl, tr)), Some((bl, br))) =
            (pair::<T, C>(src.data, top), pair::<T, C>(src.data, top + src.stride))
        else {
            return false;
        };
        for ((((o, p00), p10), p01), p11) in px.iter_mut().zip(tl).zip(tr).zip(bl).zip(br) {
            let mut acc = 0.0f32;
            acc += w00 * p00.to_f32();
            acc += w10 * p10.to_f32();
            acc += w01 * p01.to_f32();
            acc += w11 * p11.to_f32();
            *o = T::from_f32(acc);
        }
    }
    let Some(blended) = blended.get(..out.len()) else { return false };
    out.copy_from_slice(blended);
    true
}

/// `⌊v⌋` for `v` in `0..2²³` (coordinates inside a plane of at most 65535 px, u8 values) in
/// packable arithmetic: `v + 2²³` rounds `v` to an integer held in the low mantissa bits, and
/// the comparison steps a rounding up back down. `v as i32` gives the same, but its saturation
/// has no packed form on SSE2, so the compiler converted lane by lane.
#[inline(always)]
pub(super) fn floor_small(v: f32) -> i32 {
    const MAGIC: f32 = 8_388_608.0;
    let t = v + MAGIC;
    let rounded = (t.to_bits() & 0x007f_ffff) as i32;
    rounded - i32::from(t - MAGIC > v)
}

/// [`blend_interior`] where the block's taps are consecutive source pixels of one row pair
/// (the block's left taps start at `top`): what a gyro warp, a small rotation, gives almost
/// everywhere. The taps are then slices, and the blend runs packed over the block's elements.
#[inline(always)]
fn blend_run<T: Pixel, const C: usize>(
    src: &Plane<'_, T>,
    top: usize,
    weights: &[[f32; BLOCK]; 4],
    out: &mut [T],
) -> bool {
    let n = BLOCK * C;
    let bottom = top + src.stride;
    let (Some(upper), Some(lower)) =
        (src.data.get(top..top + n + C), src.data.get(bottom..bottom + n + C))
    else {
        return false;
    };
    let (Some(upper_right), Some(lower_right)) = (upper.get(C..), lower.get(C..)) else {
        return false;
    };
    // Each pixel's weights repeated over its channels, so the blend is one loop over elements.
    let spread;
    let [w00, w10, w01, w11]: [&[f32]; 4] = if C == 1 {
        let [a, b, c, d] = weights;
        [a, b, c, d]
    } else {
        let mut repeated = [[0.0f32; BLOCK * MAX_CHANNELS]; 4];
        for (repeated, weights) in repeated.iter_mut().zip(weights) {
            for (channels, w) in repeated.chunks_exact_mut(C).zip(weights) {
                channels.fill(*w);
            }
        }
        spread = repeated;
        let [a, b, c, d] = &spread;
        [a, b, c, d]
    };
    let taps = upper.iter().zip(upper_right).zip(lower).zip(lower_right);
    let weights = w00.iter().zip(w10).zip(w01).zip(w11);
    for (o, (((p00, p10), p01), p11), (((w00, w10), w01), w11)) in
        out.iter_mut().zip(taps).zip(weights).map(|((o, t), w)| (o, t, w))
    {
        let mut acc = 0.0f32;
        acc += w00 * p00.to_f32();
        acc += w10 * p10.to_f32();
        acc += w01 * p01.to_f32();
        acc += w11 * p11.to_f32();
        *o = T::from_f32(acc);
    }
    true
}

/// The two horizontally neighbouring pixels of `C` channels that start at `data[at]`.
#[inline(always)]
fn pair<T, const C: usize>(data: &[T], at: usize) -> Option<(&[T; C], &[T; C])> {
    let (left, rest) = data.get(at..)?.split_first_chunk::<C>()?;
    Some((left, rest.first_chunk::<C>()?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec::Vec;

    /// The row as the per-pixel path alone writes it.
    fn per_pixel<T: Pixel>(
        src: &Plane<'_, T>,
        p: &RowProjection,
        border: Border<T>,
        out: &mut [T],
    ) {
        for (x, px) in out.chunks_exact_mut(src.channels).enumerate() {
            let (sx, sy) = p.at(x as f32);
            sample_bilinear(src, src.width, src.height, sx, sy, border, px);
        }
    }

    fn check<T: Pixel + PartialEq + core::fmt::Debug, const C: usize>(
        seed: u32,
        texture: fn(u32) -> T,
    ) {
        let mut state = seed;
        let mut next = move || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 8) as f32 / (1u32 << 24) as f32
        };
        for case in 0..300 {
            let (w, h) = (1 + (next() * 90.0) as usize, 1 + (next() * 30.0) as usize);
            let stride = w * C + (next() * 3.0) as usize;
            let data: Vec<T> = (0..h * stride).map(|i| texture(i as u32)).collect();
            let src = Plane { data: &data, width: w, height: h, stride, channels: C };
            let y = next() * h as f32;
            // Every other row is a gyro warp's, nearly a shift: blocks of consecutive taps.
            let (scale, slope) = match case % 2 {
                0 => (1.0 + (next() - 0.5) * 0.002, (next() - 0.5) * 0.002),
                _ => (0.8 + 0.4 * next(), (next() - 0.5) * 0.2),
            };
            let projection = RowProjection {
                x: (scale, (next() - 0.5) * w as f32),
                y: (slope, y),
                z: ((next() - 0.5) * 0.01, 1.0),
            };
            let border = Border::Constant(texture(7));
            let (mut fast, mut plain) =
                (std::vec![texture(0); w * C], std::vec![texture(0); w * C]);
            warp_row::<T, C>(&src, &projection, border, &mut fast);
            per_pixel(&src, &projection, border, &mut plain);
            assert_eq!(fast, plain, "{w}×{h}, {projection:?}");
        }
    }

    #[test]
    fn blocks_give_the_bits_of_the_per_pixel_path() {
        let gray = |i: u32| (i.wrapping_mul(2_654_435_761) >> 24) as u8;
        let float = |i: u32| (i.wrapping_mul(2_654_435_761) >> 20) as f32 * 0.0137 - 9.0;
        check::<u8, 1>(1, gray);
        check::<u8, 2>(2, gray);
        check::<u8, 3>(3, gray);
        check::<u8, 4>(4, gray);
        check::<f32, 1>(5, float);
        check::<f32, 3>(6, float);
        check::<f32, 4>(7, float);
    }
}
