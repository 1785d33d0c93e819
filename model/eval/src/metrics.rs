//! The paper's metrics on one sample (definitions in `docs/eval.md`): optical-flow AEPE and
//! PCK-1px / PCK-5px over valid pixels, homography PME and PCK-1px over matched points, the
//! camera-motion field error, the AEPE split into the static scene and the movers; and the fields of homographies (one, or the authors' bands).
//! Pure functions over slices: no files, no threads. Sums are in f64.

/// Optical-flow scores of one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlowScores {
    /// Mean end-point error over valid pixels, px.
    pub aepe: f64,
    /// Share of valid pixels with EPE < 1 px.
    pub pck1: f64,
    /// Share of valid pixels with EPE < 5 px.
    pub pck5: f64,
}

/// Matched-point scores of one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointScores {
    /// Mean point matching error, px.
    pub pme: f64,
    /// Share of points with error < 1 px.
    pub pck1: f64,
}

/// End-point error of one pixel: `|f − g|`.
#[inline]
fn epe(f: &[f32], g: &[f32]) -> f64 {
    (f64::from(f[0]) - f64::from(g[0])).hypot(f64::from(f[1]) - f64::from(g[1]))
}

/// AEPE, PCK-1px and PCK-5px of `flow` against `gt` (interleaved `u, v`) over the pixels where
/// `valid` holds. `None` when no pixel is valid or the lengths disagree.
pub fn flow_scores(flow: &[f32], gt: &[f32], valid: &[bool]) -> Option<FlowScores> {
    if flow.len() != gt.len() || gt.len() != 2 * valid.len() {
        return None;
    }
    let (mut sum, mut under1, mut under5, mut n) = (0.0f64, 0usize, 0usize, 0usize);
    for ((f, g), v) in flow.chunks_exact(2).zip(gt.chunks_exact(2)).zip(valid) {
        if !*v {
            continue;
        }
        let e = epe(f, g);
        sum += e;
        under1 += usize::from(e < 1.0);
        under5 += usize::from(e < 5.0);
        n += 1;
    }
    (n > 0).then(|| {
        let n = n as f64;
        FlowScores { aepe: sum / n, pck1: under1 as f64 / n, pck5: under5 as f64 / n }
    })
}

/// Mean EPE of `flow` against `gt` over `valid` (the camera-motion field error).
pub fn mean_epe(flow: &[f32], gt: &[f32], valid: &[bool]) -> Option<f64> {
    flow_scores(flow, gt, valid).map(|s| s.aepe)
}

/// How far (px) a pixel's true flow must be from the camera-motion field there (the static
/// scene's flow) to count as independently moving in [`static_and_moving_aepe`]: the movers of
/// `gyrofuse synth` move by pixels, the camera-motion field is exact to 1e-7 px.
pub const MOVING_PX: f64 = 1.0;

/// AEPE of `flow` against `gt` over the valid pixels that move with the camera and over those
/// that move on their own (true flow more than [`MOVING_PX`] from the camera-motion field
/// `camera`), `(static, moving)`: where a method's error is, on the static scene or the movers.
/// A pixel either mask leaves out counts in neither; a part without pixels, or lengths that
/// disagree, give `None`.
pub fn static_and_moving_aepe(
    flow: &[f32],
    gt: &[f32],
    valid: &[bool],
    camera: &[f32],
    camera_valid: &[bool],
) -> (Option<f64>, Option<f64>) {
    let n = valid.len();
    if flow.len() != 2 * n || gt.len() != 2 * n || camera.len() != 2 * n || camera_valid.len() != n
    {
        return (None, None);
    }
    let mut sums = [(0.0f64, 0usize); 2];
    for i in 0..n {
        if !(valid[i] && camera_valid[i]) {
            continue;
        }
        let (f, g, c) = (&flow[2 * i..2 * i + 2], &gt[2 * i..2 * i + 2], &camera[2 * i..2 * i + 2]);
        let part = &mut sums[usize::from(epe(g, c) > MOVING_PX)];
        part.0 += epe(f, g);
        part.1 += 1;
    }
    let mean = |(sum, count): (f64, usize)| (count > 0).then(|| sum / count as f64);
    (mean(sums[0]), mean(sums[1]))
}

/// PME and PCK-1px of `map` (a's pixel → b's) over `points` `[x_a, y_a, x_b, y_b]`. `None`
/// without points.
pub fn point_scores(
    points: &[[f64; 4]],
    map: impl Fn(f64, f64) -> (f64, f64),
) -> Option<PointScores> {
    if points.is_empty() {
        return None;
    }
    let (mut sum, mut under1) = (0.0f64, 0usize);
    for p in points {
        let (x, y) = map(p[0], p[1]);
        let e = (x - p[2]).hypot(y - p[3]);
        sum += e;
        under1 += usize::from(e < 1.0);
    }
    let n = points.len() as f64;
    Some(PointScores { pme: sum / n, pck1: under1 as f64 / n })
}

/// The flow of a `width × height` field at (`x`, `y`), bilinear between the four pixel centres
/// around it; coordinates outside the grid are clamped to its edge.
pub fn sample_flow(flow: &[f32], width: usize, height: usize, x: f64, y: f64) -> (f64, f64) {
    if width == 0 || height == 0 || flow.len() < 2 * width * height {
        return (0.0, 0.0);
    }
    let x = x.clamp(0.0, (width - 1) as f64);
    let y = y.clamp(0.0, (height - 1) as f64);
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(width - 1), (y0 + 1).min(height - 1));
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let at = |xi: usize, yi: usize, c: usize| f64::from(flow[2 * (yi * width + xi) + c]);
    let lerp = |c: usize| {
        let top = at(x0, y0, c) * (1.0 - fx) + at(x1, y0, c) * fx;
        let bottom = at(x0, y1, c) * (1.0 - fx) + at(x1, y1, c) * fx;
        top * (1.0 - fy) + bottom * fy
    };
    (lerp(0), lerp(1))
}

/// `H (x, y, 1)` dehomogenised; `h` row-major.
pub fn apply_homography(h: &[f64; 9], x: f64, y: f64) -> (f64, f64) {
    let z = h[6] * x + h[7] * y + h[8];
    ((h[0] * x + h[1] * y + h[2]) / z, (h[3] * x + h[4] * y + h[5]) / z)
}

/// The homography (row-major) as three printed rows, as `gyrofuse flow` prints it.
pub fn format_homography(h: &[f64; 9]) -> String {
    h.chunks_exact(3)
        .map(|r| format!("[{:+.9e}, {:+.9e}, {:+.9e}]", r[0], r[1], r[2]))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The field `H p − p` of one homography on the `width × height` pixel grid, interleaved.
pub fn homography_field(h: &[f64; 9], width: usize, height: usize) -> Vec<f32> {
    banded_field(std::slice::from_ref(h), width, height)
}

/// The authors' banded field of `P` homographies: band `i` covers rows `[i·(H/P), (i+1)·(H/P))`
/// (integer division; the last band takes the remainder) and uses `hs[i]`. Empty input gives a
/// zero field.
pub fn banded_field(hs: &[[f64; 9]], width: usize, height: usize) -> Vec<f32> {
    let mut out = vec![0.0f32; 2 * width * height];
    if hs.is_empty() {
        return out;
    }
    let band = (height / hs.len()).max(1);
    for (y, row) in out.chunks_exact_mut(2 * width.max(1)).enumerate().take(height) {
        let h = &hs[(y / band).min(hs.len() - 1)];
        for (x, uv) in row.chunks_exact_mut(2).enumerate() {
            let (xf, yf) = (x as f64, y as f64);
            let (bx, by) = apply_homography(h, xf, yf);
            uv[0] = (bx - xf) as f32;
            uv[1] = (by - yf) as f32;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_sampling_is_exact_on_an_affine_field() {
        let (w, h) = (5, 4);
        let flow: Vec<f32> =
            (0..w * h).flat_map(|i| [(i % w) as f32 * 0.5, (i / w) as f32 * 2.0]).collect();
        assert_eq!(sample_flow(&flow, w, h, 1.25, 2.5), (0.625, 5.0));
        // Clamped at the edge.
        assert_eq!(sample_flow(&flow, w, h, 9.0, -1.0), (2.0, 0.0));
    }

    #[test]
    fn banded_field_follows_the_band_rule() {
        // 7 rows, 3 bands: H//P = 2, bands [0,2), [2,4), [4,7).
        let t = |dx: f64| [1.0, 0.0, dx, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let f = banded_field(&[t(1.0), t(2.0), t(3.0)], 2, 7);
        let u: Vec<f32> = (0..7).map(|y| f[2 * (y * 2)]).collect();
        assert_eq!(u, [1.0, 1.0, 2.0, 2.0, 3.0, 3.0, 3.0]);
    }
}
