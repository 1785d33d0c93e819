//! The photometric score for data without ground truth (the real recording): frame a is warped
//! onto frame b's grid by each method's forward flow a → b, and compared with frame b by L1 and
//! PSNR over the pixels every method of the pair can score.
//!
//! The forward flow lives on a's grid; to sample a for b's pixel `q` the source `p` with
//! `p + f(p) = q` is found by the fixed-point iteration `p ← q − f(p)` from `p = q`, `f` bilinear
//! ([`INVERT_ITERATIONS`] steps; it contracts while the flow's gradient is below 1, as every
//! camera-motion field is). A method's mask keeps the pixels of b at least `margin` px from its
//! border whose source converged and lies inside frame a; identity's is the margin alone. The
//! methods of a pair are all scored over the **intersection** of their masks (the common mask),
//! a sampled bilinearly, so that their figures are over the same pixels; each method's own mask
//! is reported as its coverage.

use crate::error::EvalError;
use crate::metrics::sample_flow;

/// Steps of the flow inversion.
pub const INVERT_ITERATIONS: usize = 8;
/// A source is converged when its last step is below this, px.
const CONVERGED_PX: f64 = 0.01;

/// Photometric scores of one method on one pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Photometric {
    /// Mean |a_warped − b| over the common mask and the 3 channels, 0..255; `None` when the
    /// common mask is empty.
    pub l1: Option<f64>,
    /// 10·log10(255² / MSE) over the same values, dB (infinite when identical); `None` when the
    /// common mask is empty.
    pub psnr: Option<f64>,
    /// The method's own mask as a share of the frame.
    pub coverage: f64,
    /// The common mask as a share of the frame (the same for every method of the pair).
    pub scored: f64,
    /// Pixels in the common mask.
    pub scored_pixels: usize,
}

/// Each of b's pixels' source in a under `flow` (a's grid, interleaved), or NaN where the pixel
/// is outside the method's mask (the margin, no convergence, a source outside a).
fn sources(flow: &[f32], width: usize, height: usize, margin: usize) -> Vec<[f64; 2]> {
    let (xmax, ymax) = ((width - 1) as f64, (height - 1) as f64);
    let mut out = vec![[f64::NAN; 2]; width * height];
    for y in margin..height.saturating_sub(margin) {
        for x in margin..width.saturating_sub(margin) {
            let (qx, qy) = (x as f64, y as f64);
            let (mut px, mut py) = (qx, qy);
            let mut step = f64::INFINITY;
            for _ in 0..INVERT_ITERATIONS {
                let (u, v) = sample_flow(flow, width, height, px, py);
                let (nx, ny) = (qx - u, qy - v);
                step = (nx - px).hypot(ny - py);
                (px, py) = (nx, ny);
                if step < CONVERGED_PX * 1e-3 {
                    break;
                }
            }
            if step < CONVERGED_PX && (0.0..=xmax).contains(&px) && (0.0..=ymax).contains(&py) {
                out[y * width + x] = [px, py];
            }
        }
    }
    out
}

/// Warps RGB8 frame `a` onto `b`'s grid by each of `flows` (forward flows on a's grid,
/// interleaved) and scores every one against `b` over the intersection of their masks (module
/// doc). Frames of zero width or height, or buffers of the wrong length, are an error.
pub fn score_common(
    a: &[u8],
    b: &[u8],
    flows: &[&[f32]],
    width: usize,
    height: usize,
    margin: usize,
) -> Result<Vec<Photometric>, EvalError> {
    if width == 0 || height == 0 {
        return Err(EvalError::Size(format!("the frames are {width}×{height}: nothing to score")));
    }
    let pixels = width * height;
    if a.len() != 3 * pixels || b.len() != a.len() {
        return Err(EvalError::Size(format!("the frames are not {width}×{height} RGB8")));
    }
    if let Some(f) = flows.iter().find(|f| f.len() != 2 * pixels) {
        return Err(EvalError::Size(format!(
            "a flow of {} values is not {width}×{height}",
            f.len()
        )));
    }
    let all: Vec<Vec<[f64; 2]>> = flows.iter().map(|f| sources(f, width, height, margin)).collect();
    let common: Vec<bool> = (0..pixels).map(|i| all.iter().all(|s| !s[i][0].is_nan())).collect();
    let n = common.iter().filter(|c| **c).count();
    Ok(all
        .iter()
        .map(|src| {
            let (mut abs, mut squared) = (0.0f64, 0.0f64);
            for (i, p) in src.iter().enumerate().filter(|(i, _)| common[*i]) {
                let sampled = bilinear_rgb(a, width, height, p[0], p[1]);
                for (s, t) in sampled.iter().zip(&b[3 * i..3 * i + 3]) {
                    let d = s - f64::from(*t);
                    abs += d.abs();
                    squared += d * d;
                }
            }
            let values = (3 * n) as f64;
            Photometric {
                l1: (n > 0).then(|| abs / values),
                psnr: (n > 0).then(|| 10.0 * (255.0f64 * 255.0 / (squared / values)).log10()),
                coverage: src.iter().filter(|p| !p[0].is_nan()).count() as f64 / pixels as f64,
                scored: n as f64 / pixels as f64,
                scored_pixels: n,
            }
        })
        .collect())
}

/// [`score_common`] of one flow alone: over its own mask.
pub fn score(
    a: &[u8],
    b: &[u8],
    flow: &[f32],
    width: usize,
    height: usize,
    margin: usize,
) -> Result<Photometric, EvalError> {
    Ok(score_common(a, b, &[flow], width, height, margin)?[0])
}

/// Bilinear RGB of `img` at (`x`, `y`) inside the grid.
fn bilinear_rgb(img: &[u8], width: usize, height: usize, x: f64, y: f64) -> [f64; 3] {
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(width - 1), (y0 + 1).min(height - 1));
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let at = |xi: usize, yi: usize, c: usize| f64::from(img[3 * (yi * width + xi) + c]);
    std::array::from_fn(|c| {
        let top = at(x0, y0, c) * (1.0 - fx) + at(x1, y0, c) * fx;
        let bottom = at(x0, y1, c) * (1.0 - fx) + at(x1, y1, c) * fx;
        top * (1.0 - fy) + bottom * fy
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shifted_image_is_recovered_by_its_flow() {
        // b(x, y) = a(x − 3, y): the forward flow is (3, 0) everywhere.
        let (w, h) = (40usize, 10usize);
        let a: Vec<u8> = (0..w * h).flat_map(|i| [((i % w) * 6) as u8, 7, (i / w) as u8]).collect();
        let b: Vec<u8> = (0..w * h)
            .flat_map(|i| {
                let x = (i % w).saturating_sub(3);
                [(x * 6) as u8, 7, (i / w) as u8]
            })
            .collect();
        let flow: Vec<f32> = (0..w * h).flat_map(|_| [3.0, 0.0]).collect();
        let s = score(&a, &b, &flow, w, h, 0).unwrap();
        assert_eq!(s.l1, Some(0.0));
        assert_eq!(s.psnr, Some(f64::INFINITY));
        // The first three columns have their source outside a.
        assert_eq!(s.scored_pixels, (w - 3) * h);
        assert!((s.coverage - (w - 3) as f64 / w as f64).abs() < 1e-12);
        let zero = vec![0.0; 2 * w * h];
        let identity = score(&a, &b, &zero, w, h, 0).unwrap();
        assert!(identity.l1.unwrap() > 1.0 && identity.coverage == 1.0);

        // Together, both are scored over the shifted flow's mask (the intersection), identity
        // keeping its own coverage: its L1 is then the mean |a − b| over columns 3.. alone,
        // computed here.
        let both = score_common(&a, &b, &[&zero, &flow], w, h, 0).unwrap();
        assert_eq!((both[0].scored_pixels, both[1].scored_pixels), ((w - 3) * h, (w - 3) * h));
        assert_eq!((both[0].coverage, both[1].coverage), (1.0, s.coverage));
        assert_eq!(both[1], s);
        let mut sum = 0.0;
        for y in 0..h {
            for x in 3..w {
                let i = 3 * (y * w + x);
                sum +=
                    (0..3).map(|c| (f64::from(a[i + c]) - f64::from(b[i + c])).abs()).sum::<f64>();
            }
        }
        let l1 = sum / (3 * (w - 3) * h) as f64;
        assert!((both[0].l1.unwrap() - l1).abs() < 1e-12, "{:?} vs {l1}", both[0].l1);
        assert!(both[0].l1 != identity.l1);
    }

    #[test]
    fn empty_frames_and_wrong_sizes_are_errors() {
        let e = score(&[], &[], &[], 0, 0, 0).unwrap_err().to_string();
        assert!(e.contains("0×0"), "{e}");
        assert!(score(&[], &[], &[], 0, 5, 0).is_err());
        assert!(score(&[0; 12], &[0; 12], &[0.0; 6], 2, 2, 0).is_err());
        // A margin wider than the frame leaves no pixel: absent scores, not a panic.
        let s = score(&[0; 12], &[0; 12], &[0.0; 8], 2, 2, 5).unwrap();
        assert_eq!((s.l1, s.psnr, s.scored_pixels), (None, None, 0));
    }
}
