//! Image pyramids in f32, in a slice of the caller's workspace.
//!
//! Level `k + 1` is level `k` smoothed by the binomial `[1 4 6 4 1]ᵀ[1 4 6 4 1] / 256` (edges
//! replicated) at every second pixel: its pixel `i` sits at level `k`'s pixel `2i`, so a point
//! at `p` on level 0 is at `p / 2^k` on level `k`, and level `k + 1` is `⌈w/2⌉ × ⌈h/2⌉`.

use crate::warp::Plane;

/// (width, height) of level `level` of a `width` × `height` plane.
pub(super) fn level_size(width: usize, height: usize, level: usize) -> (usize, usize) {
    (0..level).fold((width, height), |(w, h), _| (w.div_ceil(2), h.div_ceil(2)))
}

/// f32 elements of one pyramid of `levels` levels, or `None` on overflow.
pub(super) fn len(width: usize, height: usize, levels: usize) -> Option<usize> {
    (0..levels).try_fold(0usize, |acc, k| {
        let (w, h) = level_size(width, height, k);
        acc.checked_add(w.checked_mul(h)?)
    })
}

/// One level: `w` × `h` samples, row-major, no padding.
#[derive(Clone, Copy)]
pub(super) struct Level<'a> {
    pub data: &'a [f32],
    pub w: usize,
    pub h: usize,
}

impl Level<'_> {
    /// The sample at (`x`, `y`), 0 outside (callers stay inside).
    #[inline]
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.data.get(y * self.w + x).copied().unwrap_or(0.0)
    }
}

/// A built pyramid: up to [`super::MAX_LEVELS`] levels, finest first.
pub(super) struct Pyramid<'a> {
    levels: [Level<'a>; super::MAX_LEVELS],
    count: usize,
}

impl<'a> Pyramid<'a> {
    /// Builds `levels` levels of the luma plane `src` in `buf` (at least [`len`] f32);
    /// `None` if `buf` is short or `levels` is out of range (callers check both first).
    pub fn build(src: &Plane<'_, u8>, levels: usize, buf: &'a mut [f32]) -> Option<Self> {
        if !(1..=super::MAX_LEVELS).contains(&levels) {
            return None;
        }
        let (w, h) = (src.width, src.height);
        let (first, mut rest) = buf.split_at_mut_checked(w.checked_mul(h)?)?;
        for (y, row) in first.chunks_exact_mut(w).enumerate() {
            let start = y.checked_mul(src.stride)?;
            let line = src.data.get(start..start.checked_add(w)?)?;
            row.iter_mut().zip(line).for_each(|(d, &s)| *d = f32::from(s));
        }
        let empty = Level { data: &[], w: 0, h: 0 };
        let mut out = [empty; super::MAX_LEVELS];
        let mut prev: &'a [f32] = first;
        let (mut pw, mut ph) = (w, h);
        if let Some(slot) = out.first_mut() {
            *slot = Level { data: prev, w, h };
        }
        for slot in out.iter_mut().take(levels).skip(1) {
            let (nw, nh) = (pw.div_ceil(2), ph.div_ceil(2));
            let (next, tail) = rest.split_at_mut_checked(nw.checked_mul(nh)?)?;
            rest = tail;
            downsample(Level { data: prev, w: pw, h: ph }, next, nw);
            prev = next;
            *slot = Level { data: prev, w: nw, h: nh };
            (pw, ph) = (nw, nh);
        }
        Some(Self { levels: out, count: levels })
    }

    /// Level `k`, if built.
    pub fn level(&self, k: usize) -> Option<Level<'a>> {
        self.levels.get(k).copied().filter(|_| k < self.count)
    }

    /// Number of levels.
    pub fn count(&self) -> usize {
        self.count
    }
}

/// Level `src` smoothed and halved into `dst` (`nw` wide, `⌈h/2⌉` rows).
fn downsample(src: Level<'_>, dst: &mut [f32], nw: usize) {
    let (w, h) = (src.w, src.h);
    if w == 0 || h == 0 || nw == 0 {
        return;
    }
    const TAPS: [f32; 5] = [1.0, 4.0, 6.0, 4.0, 1.0];
    let clamp = |c: usize, d: usize, n: usize| (c + d).saturating_sub(2).min(n - 1);
    for (j, row) in dst.chunks_exact_mut(nw).enumerate() {
        let rows: [&[f32]; 5] = core::array::from_fn(|d| {
            let y = clamp(2 * j, d, h);
            src.data.get(y * w..(y + 1) * w).unwrap_or(&[])
        });
        for (i, out) in row.iter_mut().enumerate() {
            let xs: [usize; 5] = core::array::from_fn(|d| clamp(2 * i, d, w));
            let mut acc = 0.0f32;
            for (r, wy) in rows.iter().zip(TAPS) {
                let mut line = 0.0f32;
                for (&x, wx) in xs.iter().zip(TAPS) {
                    line += wx * r.get(x).copied().unwrap_or(0.0);
                }
                acc += wy * line;
            }
            *out = acc * (1.0 / 256.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_halve_rounding_up_and_lengths_add_up() {
        assert_eq!(level_size(801, 600, 1), (401, 300));
        assert_eq!(level_size(801, 600, 2), (201, 150));
        assert_eq!(len(801, 600, 3), Some(801 * 600 + 401 * 300 + 201 * 150));
        assert_eq!(len(usize::MAX, 2, 1), None);
    }

    #[test]
    fn a_constant_plane_stays_constant_and_a_ramp_keeps_its_coordinates() {
        let data = [77u8; 35];
        let src = Plane { data: &data, width: 7, height: 5, stride: 7, channels: 1 };
        let mut buf = [0.0f32; 35 + 12 + 4];
        let p = Pyramid::build(&src, 3, &mut buf).unwrap();
        assert_eq!(p.count(), 3);
        for k in 0..3 {
            let l = p.level(k).unwrap();
            assert!(l.data.iter().all(|&v| v == 77.0), "level {k}");
        }
        // A horizontal ramp: level-1 pixel i sits at level-0 x = 2i (interior pixels).
        let ramp: [u8; 40] = core::array::from_fn(|i| (i % 8) as u8 * 10);
        let src = Plane { data: &ramp, width: 8, height: 5, stride: 8, channels: 1 };
        let mut buf = [0.0f32; 40 + 12];
        let p = Pyramid::build(&src, 2, &mut buf).unwrap();
        let l1 = p.level(1).unwrap();
        assert_eq!((l1.w, l1.h), (4, 3));
        for i in 1..3 {
            assert_eq!(l1.at(i, 1), 20.0 * i as f32);
        }
    }
}
