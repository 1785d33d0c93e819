//! Shi–Tomasi corners spread over a grid, chosen round-robin over the grid's rows.

use super::TrackerConfig;
use super::lk::Margin;
use super::pyramid::Pyramid;

/// f32 elements of the scorer's rows for a `width`-px plane: three rolling rows of the three
/// structure-tensor products summed across, and one row of them as computed.
pub(super) fn rows_len(width: usize) -> Option<usize> {
    width.checked_mul(12)
}

/// f32 elements of the grid tables: score, x, y and a sorted copy per cell, one per grid row.
pub(super) fn cells_len(width: usize, height: usize, min_distance: usize) -> Option<usize> {
    let (gx, gy) = grid(width, height, min_distance);
    gx.checked_mul(gy)?.checked_mul(4)?.checked_add(gy)
}

fn grid(width: usize, height: usize, d: usize) -> (usize, usize) {
    (width.div_ceil(d.max(1)), height.div_ceil(d.max(1)))
}

/// The chosen corners, level-0 pixel centres, in grid order.
pub(super) struct Corners<'a> {
    xs: &'a [f32],
    ys: &'a [f32],
}

impl<'a> Corners<'a> {
    /// Scores level 0 of `pyr` inside `margin`, keeps each cell's best and chooses at most
    /// `limit` round-robin over the grid rows. `rows` and `cells` are at least [`rows_len`] and
    /// [`cells_len`] long (shorter ones give fewer or no corners, never a panic).
    pub fn find(
        pyr: &Pyramid<'_>,
        margin: Margin,
        config: &TrackerConfig,
        limit: usize,
        rows: &mut [f32],
        cells: &'a mut [f32],
    ) -> Self {
        let empty = Self { xs: &[], ys: &[] };
        let Some(level) = pyr.level(0) else { return empty };
        let (gx, gy) = grid(level.w, level.h, config.min_distance);
        let n = gx * gy;
        let Some((score, rest)) = cells.split_at_mut_checked(n) else { return empty };
        let Some((xs, rest)) = rest.split_at_mut_checked(n) else { return empty };
        let Some((ys, rest)) = rest.split_at_mut_checked(n) else { return empty };
        let Some((sorted, rest)) = rest.split_at_mut_checked(n) else { return empty };
        let Some(round) = rest.get_mut(..gy) else { return empty };
        score.fill(-1.0);
        if margin.x.0 > margin.x.1 || margin.y.0 > margin.y.1 || margin.x.0 < 2 || margin.y.0 < 2 {
            return empty;
        }
        score_cells(pyr, margin, config.min_distance, gx, rows, score, xs, ys);

        let best = score.iter().copied().fold(0.0f32, f32::max);
        if best <= 0.0 {
            return empty;
        }
        let threshold = config.quality * best;
        let qualifies = |s: f32| s > 0.0 && s >= threshold;
        sorted.iter_mut().zip(score.iter()).for_each(|(d, &s)| {
            *d = if qualifies(s) { s } else { -1.0 };
        });
        for row in sorted.chunks_exact_mut(gx) {
            row.sort_unstable_by(|a, b| b.total_cmp(a));
        }
        let avail = |r: &[f32]| r.iter().take_while(|&&s| s >= 0.0).count();
        let total = |rounds: usize| -> usize {
            sorted.chunks_exact(gx).map(|r| avail(r).min(rounds)).sum()
        };
        // The most full rounds that fit in `limit`, by bisection: total() grows with rounds.
        let (mut lo, mut hi) = (0usize, gx);
        if total(gx) <= limit {
            lo = gx;
        } else {
            while lo + 1 < hi {
                let mid = lo + (hi - lo) / 2;
                if total(mid) <= limit { lo = mid } else { hi = mid }
            }
        }
        let rounds = lo;
        let mut rem = limit.saturating_sub(total(rounds));
        // The partial round: the strongest next-ranked corners of the rows that have one.
        round.iter_mut().zip(sorted.chunks_exact(gx)).for_each(|(d, r)| {
            *d = if avail(r) > rounds { r.get(rounds).copied().unwrap_or(-1.0) } else { -1.0 };
        });
        let partial_cut =
            if rem > 0 { kth_largest(round, rem).unwrap_or(-1.0) } else { f32::INFINITY };
        let above_cut = round.iter().filter(|&&s| s >= 0.0 && s > partial_cut).count();
        let mut tie_budget = rem.saturating_sub(above_cut);

        let mut written = 0usize;
        for r in 0..gy {
            let start = r * gx;
            let Some(row_sorted) = sorted.get(start..start + gx) else { break };
            let mut quota = avail(row_sorted).min(rounds);
            let next = round.get(r).copied().unwrap_or(-1.0);
            if rem > 0 && next >= 0.0 {
                if next > partial_cut {
                    quota += 1;
                    rem -= 1;
                } else if next == partial_cut && tie_budget > 0 {
                    quota += 1;
                    rem -= 1;
                    tie_budget -= 1;
                }
            }
            if quota == 0 {
                continue;
            }
            let cut = row_sorted.get(quota - 1).copied().unwrap_or(f32::INFINITY);
            let mut ties = quota - row_sorted.iter().filter(|&&s| s > cut).count();
            let mut taken = 0;
            for c in start..start + gx {
                let (Some(&s), Some(&x), Some(&y)) = (score.get(c), xs.get(c), ys.get(c)) else {
                    break;
                };
                let take = if s > cut {
                    true
                } else if s == cut && ties > 0 {
                    ties -= 1;
                    true
                } else {
                    false
                };
                if take && taken < quota {
                    // In place: `written` never passes the cell being read.
                    if let (Some(dx), Some(dy)) = (xs.get_mut(written), ys.get_mut(written)) {
                        *dx = x;
                        *dy = y;
                    }
                    written += 1;
                    taken += 1;
                }
            }
        }
        let xs: &'a [f32] = xs;
        let ys: &'a [f32] = ys;
        Self { xs: xs.get(..written).unwrap_or(&[]), ys: ys.get(..written).unwrap_or(&[]) }
    }

    /// The corners, `[x, y]` px on level 0, in grid order.
    pub fn iter(&self) -> impl Iterator<Item = [f32; 2]> + '_ {
        self.xs.iter().zip(self.ys).map(|(&x, &y)| [x, y])
    }
}

/// The `k`-th largest non-negative value of `values` (1-based), without reordering them.
/// O(len · log) by bisection over the values' bit patterns (non-negative f32 order as u32).
fn kth_largest(values: &[f32], k: usize) -> Option<f32> {
    let count_ge = |t: u32| values.iter().filter(|&&v| v >= 0.0 && v.to_bits() >= t).count();
    if k == 0 || count_ge(0) < k {
        return None;
    }
    // The largest t with count_ge(t) >= k is the bit pattern of the k-th largest value.
    let (mut lo, mut hi) = (0u32, 0x7f80_0001u32);
    while lo + 1 < hi {
        let mid = lo + (hi - lo) / 2;
        if count_ge(mid) >= k { lo = mid } else { hi = mid }
    }
    Some(f32::from_bits(lo))
}

/// The best minimum eigenvalue of each cell, with its pixel, over `margin` of level 0.
///
/// Rows of products `[gx², gx·gy, gy²]` (central differences), summed over x − 1..=x + 1, roll
/// through three slots of `rows`; each output row adds the three slots and scores every pixel.
/// Slices are laid out by product (`[xx; w] [xy; w] [yy; w]`) so that the loops are plain
/// zips over slices.
#[allow(clippy::too_many_arguments)] // The scorer's tables, each its own slice of the workspace.
fn score_cells(
    pyr: &Pyramid<'_>,
    margin: Margin,
    d: usize,
    gx: usize,
    rows: &mut [f32],
    score: &mut [f32],
    xs: &mut [f32],
    ys: &mut [f32],
) {
    let Some(level) = pyr.level(0) else { return };
    let w = level.w;
    let ((x0, x1), (y0, y1)) = (margin.x, margin.y);
    if x0 < 2 || y0 < 2 || x1 + 2 >= w || y1 + 2 >= level.h || x0 > x1 || y0 > y1 {
        return;
    }
    let Some((ring, rest)) = rows.split_at_mut_checked(9 * w) else { return };
    let Some(raw) = rest.get_mut(..3 * w) else { return };
    let line = |y: usize| level.data.get(y * w..(y + 1) * w).unwrap_or(&[]);
    // Products of row `r` at x in x0 − 1..=x1 + 1 into `raw`, then their sums across at x in
    // x0..=x1 into ring slot r % 3.
    let fill = |ring: &mut [f32], raw: &mut [f32], r: usize| {
        let (up, mid, down) = (line(r - 1), line(r), line(r + 1));
        let n = x1 - x0 + 3;
        let (rxx, rest) = raw.split_at_mut(w.min(raw.len()));
        let (rxy, ryy) = rest.split_at_mut(w.min(rest.len()));
        let dx = mid.windows(3).skip(x0 - 2);
        let dy = up.iter().zip(down).skip(x0 - 1);
        let products = rxx.iter_mut().zip(rxy.iter_mut()).zip(ryy.iter_mut()).skip(x0 - 1);
        for (((xx, xy), yy), (win, (u, dn))) in products.zip(dx.zip(dy)).take(n) {
            if let [l, _, r] = win {
                let (gx, gy) = (0.5 * (r - l), 0.5 * (dn - u));
                (*xx, *xy, *yy) = (gx * gx, gx * gy, gy * gy);
            }
        }
        let Some(slot) = ring.get_mut((r % 3) * 3 * w..(r % 3 + 1) * 3 * w) else { return };
        for (dst, src) in slot.chunks_exact_mut(w).zip(raw.chunks_exact(w)) {
            for (o, win) in dst.iter_mut().skip(x0).zip(src.windows(3).skip(x0 - 1)).take(n - 2) {
                if let [a, b, c] = win {
                    *o = a + b + c;
                }
            }
        }
    };
    fill(ring, raw, y0 - 1);
    fill(ring, raw, y0);
    for y in y0..=y1 {
        fill(ring, raw, y + 1);
        // The three slots' sums into `raw`, then each pixel's smaller eigenvalue.
        for (k, sum) in raw.chunks_exact_mut(w).enumerate() {
            let slot = |s: usize| ring.get((s * 3 + k) * w..(s * 3 + k + 1) * w).unwrap_or(&[]);
            let (s0, s1, s2) = (slot(0), slot(1), slot(2));
            let parts = s0.iter().zip(s1).zip(s2).skip(x0).take(x1 - x0 + 1);
            for (o, ((a, b), c)) in sum.iter_mut().skip(x0).zip(parts) {
                *o = a + b + c;
            }
        }
        let (txx, rest) = raw.split_at(w.min(raw.len()));
        let (txy, tyy) = rest.split_at(w.min(rest.len()));
        let tensors = txx.iter().zip(txy).zip(tyy).enumerate().skip(x0).take(x1 - x0 + 1);
        let cell_row = (y / d) * gx;
        for (x, ((&a, &b), &c)) in tensors {
            let half_diff = 0.5 * (a - c);
            let eig = 0.5 * (a + c) - crate::math::sqrtf(half_diff * half_diff + b * b);
            let cell = cell_row + x / d;
            if let Some(s) = score.get_mut(cell)
                && eig > *s
            {
                *s = eig;
                if let (Some(cx), Some(cy)) = (xs.get_mut(cell), ys.get_mut(cell)) {
                    *cx = x as f32;
                    *cy = y as f32;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kth_largest_counts_ties_and_ignores_negatives() {
        let v = [3.0, -1.0, 5.0, 3.0, 0.5];
        assert_eq!(kth_largest(&v, 1), Some(5.0));
        assert_eq!(kth_largest(&v, 2), Some(3.0));
        assert_eq!(kth_largest(&v, 3), Some(3.0));
        assert_eq!(kth_largest(&v, 4), Some(0.5));
        assert_eq!(kth_largest(&v, 5), None);
        assert_eq!(kth_largest(&v, 0), None);
    }
}
