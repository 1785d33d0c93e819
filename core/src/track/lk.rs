//! Pyramidal Lucas–Kanade, forward-additive (Bouguet's formulation), one point at a time.

use super::TrackerConfig;
use super::pyramid::{Level, Pyramid};
use crate::math::sqrtf;

/// Level-0 pixels (inclusive x and y ranges) whose template window fits on every level.
#[derive(Clone, Copy, Debug)]
pub(super) struct Margin {
    pub x: (usize, usize),
    pub y: (usize, usize),
}

/// Smallest side of the coarsest level that leaves room for a window of radius `r`: the
/// template reads `r + 1` px around the point and bilinear taps one more.
pub(super) fn min_level_side(r: usize) -> usize {
    2 * r + 4
}

/// Smallest side of level 0 for `levels` levels of radius `r`: `⌈w / 2^(L−1)⌉ ≥ 2r + 4`.
pub(super) fn min_side(levels: usize, r: usize) -> usize {
    (min_level_side(r) - 1).saturating_mul(1usize << levels.saturating_sub(1).min(16)) + 1
}

/// f32 elements of one point's scratch: the template patch, its gradients and the window of
/// the other frame.
pub(super) fn scratch_len(r: usize) -> usize {
    (2 * r + 3) * (2 * r + 3) + 3 * (2 * r + 1) * (2 * r + 1)
}

/// The level-0 pixels whose window, scaled to every level of `pyr`, fits inside it.
pub(super) fn margins(pyr: &Pyramid<'_>, r: usize) -> Margin {
    let mut m = Margin { x: (0, usize::MAX), y: (0, usize::MAX) };
    for k in 0..pyr.count() {
        let Some(level) = pyr.level(k) else { continue };
        let scale = 1usize << k;
        // Level-k coordinates in [r + 1, side − r − 3] keep every tap inside.
        let range = |side: usize| {
            let hi = side.checked_sub(r + 3).map_or(0, |v| v * scale);
            ((r + 1) * scale, hi)
        };
        let (x, y) = (range(level.w), range(level.h));
        m.x = (m.x.0.max(x.0), m.x.1.min(x.1));
        m.y = (m.y.0.max(y.0), m.y.1.min(y.1));
    }
    m
}

/// A point tracked into the other frame.
#[derive(Clone, Copy, Debug)]
pub(super) struct Tracked {
    /// Where it landed, level-0 px.
    pub at: [f32; 2],
    /// The standard deviation of `at` along its least certain direction, level-0 px: the
    /// Lucas–Kanade system's own covariance `σ² G⁻¹`, with `σ²` the mean squared residual of
    /// the converged window and `G` its gradient matrix. Noise and weak texture raise it; the
    /// forward–backward check cannot see them, since both directions read the same noise.
    /// 0 when not measured.
    pub std_px: f32,
}

/// Tracks `p` (level-0 px of `from`) into `to`; `None` if a window leaves an image, a system
/// is ill-conditioned or the result is not finite. `scratch` is at least [`scratch_len`].
/// `measure_std`: also measure [`Tracked::std_px`] (one more window read and sum), which the
/// backward track of the forward–backward check does not need.
pub(super) fn track_point(
    from: &Pyramid<'_>,
    to: &Pyramid<'_>,
    p: [f32; 2],
    config: &TrackerConfig,
    scratch: &mut [f32],
    measure_std: bool,
) -> Option<Tracked> {
    let r = config.window_radius;
    let (n, m) = (2 * r + 1, 2 * r + 3);
    let (patch, rest) = scratch.split_at_mut_checked(m * m)?;
    let (gxs, rest) = rest.split_at_mut_checked(n * n)?;
    let (gys, rest) = rest.split_at_mut_checked(n * n)?;
    let win = rest.get_mut(..n * n)?;
    let pixels = (n * n) as f32;
    let stop = config.stop_step_px * config.stop_step_px;
    let mut d = [0.0f32; 2];
    let mut min_eig_0 = 0.0f32;
    for k in (0..from.count()).rev() {
        let (la, lb) = (from.level(k)?, to.level(k)?);
        let scale = 1.0 / (1u32 << k) as f32;
        let pk = [p[0] * scale, p[1] * scale];
        if !sample_window(la, pk, r + 1, patch) {
            return None;
        }
        let (mut gxx, mut gxy, mut gyy) = (0.0f32, 0.0f32, 0.0f32);
        for (j, (gx_row, gy_row)) in
            gxs.chunks_exact_mut(n).zip(gys.chunks_exact_mut(n)).enumerate()
        {
            let (up, mid, down) = (
                patch.get(j * m..(j + 1) * m)?,
                patch.get((j + 1) * m..(j + 2) * m)?,
                patch.get((j + 2) * m..(j + 3) * m)?,
            );
            let lr = mid.iter().zip(mid.iter().skip(2));
            let ud = up.iter().skip(1).zip(down.iter().skip(1));
            for (((gx, gy), (l, rgt)), (u, dn)) in
                gx_row.iter_mut().zip(gy_row.iter_mut()).zip(lr).zip(ud)
            {
                *gx = 0.5 * (rgt - l);
                *gy = 0.5 * (dn - u);
                gxx += *gx * *gx;
                gxy += *gx * *gy;
                gyy += *gy * *gy;
            }
        }
        let det = gxx * gyy - gxy * gxy;
        let half_diff = 0.5 * (gxx - gyy);
        let min_eig = 0.5 * (gxx + gyy) - sqrtf(half_diff * half_diff + gxy * gxy);
        if !(det > 0.0 && min_eig.is_finite() && min_eig >= config.min_eigenvalue * pixels) {
            return None;
        }
        min_eig_0 = min_eig;
        let inv_det = 1.0 / det;
        for _ in 0..config.iterations {
            if !sample_window(lb, [pk[0] + d[0], pk[1] + d[1]], r, win) {
                return None;
            }
            let (mut bx, mut by) = (0.0f32, 0.0f32);
            for (((t, b), gx), gy) in
                template(patch, r).zip(win.iter()).zip(gxs.iter()).zip(gys.iter())
            {
                let e = t - b;
                bx += e * gx;
                by += e * gy;
            }
            let step = [(gyy * bx - gxy * by) * inv_det, (gxx * by - gxy * bx) * inv_det];
            if !(step[0].is_finite() && step[1].is_finite()) {
                return None;
            }
            d = [d[0] + step[0], d[1] + step[1]];
            if step[0] * step[0] + step[1] * step[1] < stop {
                break;
            }
        }
        if k > 0 {
            d = [2.0 * d[0], 2.0 * d[1]];
        }
    }
    let q = [p[0] + d[0], p[1] + d[1]];
    let l0 = to.level(0)?;
    let inside =
        |v: f32, side: usize| v.is_finite() && v >= 0.0 && v <= side.saturating_sub(1) as f32;
    if !(inside(q[0], l0.w) && inside(q[1], l0.h)) {
        return None;
    }
    if !measure_std {
        return Some(Tracked { at: q, std_px: 0.0 });
    }
    // The residual of the converged level-0 window (the loop above left level 0's template in
    // `patch`): its mean square is the noise that the step solved through `G` carries.
    if !sample_window(l0, q, r, win) {
        return None;
    }
    let sse: f32 = template(patch, r).zip(win.iter()).map(|(t, b)| (t - b) * (t - b)).sum();
    let variance = sse / (pixels - 2.0).max(1.0);
    // Noise has gradients too: with i.i.d. noise of variance σ² in each frame (the residual's
    // variance is 2σ²), a central difference carries σ²/2 of it, which inflates `G` by
    // `pixels · σ²/2` in every direction. What is left is the texture's own.
    // No texture left above the noise: unbounded (refused unless the gate is off).
    let texture_eig = min_eig_0 - pixels * variance * 0.25;
    let std_px = if texture_eig > 0.0 { sqrtf(variance / texture_eig) } else { f32::INFINITY };
    (!std_px.is_nan()).then_some(Tracked { at: q, std_px })
}

/// The template window of radius `r` inside `patch`, which holds it with a one-pixel rim (for
/// its gradients), row-major.
fn template(patch: &[f32], r: usize) -> impl Iterator<Item = &f32> {
    let (n, m) = (2 * r + 1, 2 * r + 3);
    patch.chunks_exact(m).skip(1).take(n).flat_map(move |row| row.iter().skip(1).take(n))
}

/// Samples `level` bilinearly on the `(2·half + 1)²` grid of integer offsets around `c` into
/// `out`, row-major; `false` (nothing promised in `out`) if a tap would leave the level or
/// `c` is not finite.
fn sample_window(level: Level<'_>, c: [f32; 2], half: usize, out: &mut [f32]) -> bool {
    let n = 2 * half + 1;
    let (lx, ly) = (c[0] - half as f32, c[1] - half as f32);
    let (hx, hy) = (c[0] + half as f32, c[1] + half as f32);
    // NaN fails every comparison, so it is refused here too.
    if !(lx >= 0.0
        && ly >= 0.0
        && hx < level.w.saturating_sub(1) as f32
        && hy < level.h.saturating_sub(1) as f32)
    {
        return false;
    }
    let (x0, y0) = (lx as usize, ly as usize);
    let (ax, ay) = (lx - x0 as f32, ly - y0 as f32);
    let w = [(1.0 - ax) * (1.0 - ay), ax * (1.0 - ay), (1.0 - ax) * ay, ax * ay];
    for (j, row) in out.chunks_exact_mut(n).take(n).enumerate() {
        let top = (y0 + j) * level.w + x0;
        let bottom = top + level.w;
        let (Some(t), Some(b)) =
            (level.data.get(top..top + n + 1), level.data.get(bottom..bottom + n + 1))
        else {
            return false;
        };
        for (o, (tt, bb)) in row.iter_mut().zip(t.windows(2).zip(b.windows(2))) {
            if let ([t0, t1], [b0, b1]) = (tt, bb) {
                *o = w[0] * t0 + w[1] * t1 + w[2] * b0 + w[3] * b1;
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_read_exact_pixels_at_integer_points_and_refuse_the_edge() {
        let data: [f32; 30] = core::array::from_fn(|i| i as f32);
        let level = Level { data: &data, w: 6, h: 5 };
        let mut out = [0.0f32; 9];
        assert!(sample_window(level, [2.0, 2.0], 1, &mut out));
        assert_eq!(out, [7.0, 8.0, 9.0, 13.0, 14.0, 15.0, 19.0, 20.0, 21.0]);
        assert!(sample_window(level, [2.5, 2.0], 1, &mut out));
        assert_eq!(out[0], 7.5);
        assert!(!sample_window(level, [0.5, 2.0], 1, &mut out));
        assert!(!sample_window(level, [3.0, 3.0], 1, &mut out), "bottom row has no tap below");
        assert!(!sample_window(level, [f32::NAN, 2.0], 1, &mut out));
        assert_eq!(min_side(3, 4), 45);
    }
}
