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

/// A built pyramid: up to [`super::MAX_LEVELS`] levels, finest first.
pub(super) struct Pyramid<'a> {
    levels: [Level<'a>; super::MAX_LEVELS],
    count: usize,
}

impl<'a> Pyramid<'a> {
    /// Builds `levels` levels of the luma plane `src` in `buf` (at least [`len`] f32), with
    /// `tmp` (at least `width` f32) as one row of scratch; `None` if `buf` or `tmp` is short or
    /// `levels` is out of range (callers check all three first).
    pub fn build(
        src: &Plane<'_, u8>,
        levels: usize,
        buf: &'a mut [f32],
        tmp: &mut [f32],
    ) -> Option<Self> {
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
            downsample(Level { data: prev, w: pw, h: ph }, next, nw, tmp.get_mut(..pw)?);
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

/// Level `src` smoothed and halved into `dst` (`nw` wide, `⌈h/2⌉` rows), separably: each
/// output row's vertical 5-tap sum into `tmp` (`src.w` long), then the horizontal taps.
fn downsample(src: Level<'_>, dst: &mut [f32], nw: usize, tmp: &mut [f32]) {
    let (w, h) = (src.w, src.h);
    if w == 0 || h == 0 || nw == 0 {
        return;
    }
    let clamp = |c: usize, d: usize, n: usize| (c + d).saturating_sub(2).min(n - 1);
    let row = |y: usize| src.data.get(y * w..(y + 1) * w).unwrap_or(&[]);
    for (j, out) in dst.chunks_exact_mut(nw).enumerate() {
        let [r0, r1, r2, r3, r4]: [&[f32]; 5] = core::array::from_fn(|d| row(clamp(2 * j, d, h)));
        let taps = r0.iter().zip(r1).zip(r2).zip(r3).zip(r4);
        for (t, ((((a, b), c), d), e)) in tmp.iter_mut().zip(taps) {
            *t = a + e + 4.0 * (b + d) + 6.0 * c;
        }
        // Interior outputs, whose five taps 2i − 2..=2i + 2 are all inside: windows at 0, 2, …
        let interior = tmp.windows(5).step_by(2).zip(out.iter_mut().skip(1));
        let mut done = 1;
        for (win, o) in interior {
            if let [a, b, c, d, e] = win {
                *o = (a + e + 4.0 * (b + d) + 6.0 * c) * (1.0 / 256.0);
            }
            done += 1;
        }
        // The edges, with replicated taps.
        for (i, o) in out.iter_mut().enumerate().filter(|(i, _)| *i == 0 || *i >= done) {
            let tap = |d: usize| tmp.get(clamp(2 * i, d, w)).copied().unwrap_or(0.0);
            *o = (tap(0) + tap(4) + 4.0 * (tap(1) + tap(3)) + 6.0 * tap(2)) * (1.0 / 256.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The direct 25-tap sum with replicated edges, as the pyramid's definition reads.
    fn reference(src: &[f32], w: usize, h: usize) -> std::vec::Vec<f32> {
        let taps = [1.0f32, 4.0, 6.0, 4.0, 1.0];
        let (nw, nh) = (w.div_ceil(2), h.div_ceil(2));
        let mut out = std::vec![0.0f32; nw * nh];
        for j in 0..nh {
            for i in 0..nw {
                let mut acc = 0.0;
                for (dy, wy) in taps.iter().enumerate() {
                    for (dx, wx) in taps.iter().enumerate() {
                        let y = (2 * j + dy).saturating_sub(2).min(h - 1);
                        let x = (2 * i + dx).saturating_sub(2).min(w - 1);
                        acc += wy * wx * src[y * w + x];
                    }
                }
                out[j * nw + i] = acc / 256.0;
            }
        }
        out
    }

    #[test]
    fn the_separable_filter_is_the_binomial_at_every_size() {
        for (w, h) in [(1, 1), (2, 3), (5, 4), (6, 7), (9, 2), (13, 11)] {
            let data: std::vec::Vec<u8> = (0..w * h).map(|i| ((i * 73 + 11) % 256) as u8).collect();
            let src = Plane { data: &data, width: w, height: h, stride: w, channels: 1 };
            let mut buf = std::vec![0.0f32; len(w, h, 2).unwrap()];
            let mut tmp = std::vec![0.0f32; w];
            let p = Pyramid::build(&src, 2, &mut buf, &mut tmp).unwrap();
            let full: std::vec::Vec<f32> = data.iter().map(|&v| f32::from(v)).collect();
            let want = reference(&full, w, h);
            let got = p.level(1).unwrap().data;
            for (g, r) in got.iter().zip(&want) {
                assert!((g - r).abs() < 1e-3, "{w}x{h}: {got:?} vs {want:?}");
            }
            assert_eq!(got.len(), want.len());
        }
    }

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
        let p = Pyramid::build(&src, 3, &mut buf, &mut [0.0; 7]).unwrap();
        assert_eq!(p.count(), 3);
        for k in 0..3 {
            let l = p.level(k).unwrap();
            assert!(l.data.iter().all(|&v| v == 77.0), "level {k}");
        }
        // A horizontal ramp: level-1 pixel i sits at level-0 x = 2i (interior pixels).
        let ramp: [u8; 40] = core::array::from_fn(|i| (i % 8) as u8 * 10);
        let src = Plane { data: &ramp, width: 8, height: 5, stride: 8, channels: 1 };
        let mut buf = [0.0f32; 40 + 12];
        let p = Pyramid::build(&src, 2, &mut buf, &mut [0.0; 8]).unwrap();
        let l1 = p.level(1).unwrap();
        assert_eq!((l1.w, l1.h), (4, 3));
        for i in 1..3 {
            assert_eq!(l1.data[l1.w + i], 20.0 * i as f32);
        }
    }
}
