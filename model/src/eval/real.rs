//! The photometric score for data without ground truth (the real recording): frame a is warped
//! onto frame b's grid by the method's forward flow a → b, and compared with frame b by masked
//! L1 and PSNR.
//!
//! The forward flow lives on a's grid; to sample a for b's pixel `q` the source `p` with
//! `p + f(p) = q` is found by the fixed-point iteration `p ← q − f(p)` from `p = q`, `f` bilinear
//! ([`INVERT_ITERATIONS`] steps; it contracts while the flow's gradient is below 1, as every
//! camera-motion field is). The mask keeps the pixels of b at least `margin` px from its border
//! whose source converged and lies inside frame a; a is then sampled bilinearly. Identity's
//! mask is the margin alone, so its PSNR is `photometric::psnr_rgb8`'s.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::dataset::malformed;
use super::metrics::sample_flow;
use crate::cli::CliError;

/// Steps of the flow inversion.
pub const INVERT_ITERATIONS: usize = 8;
/// A source is converged when its last step is below this, px.
const CONVERGED_PX: f64 = 0.01;

/// Photometric scores of one aligned pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Photometric {
    /// Mean |a_warped − b| over masked pixels and the 3 channels, 0..255.
    pub l1: f64,
    /// 10·log10(255² / MSE) over the same values, dB (infinite when identical).
    pub psnr: f64,
    /// Masked pixels as a share of the frame.
    pub coverage: f64,
}

/// Warps RGB8 frame `a` onto `b`'s grid by the forward flow `flow` (a's grid, interleaved) and
/// scores it against `b` over the mask of the module doc. `None` when no pixel is masked in.
pub fn score(a: &[u8], b: &[u8], flow: &[f32], width: usize, height: usize, margin: usize) -> Option<Photometric> {
    if a.len() != 3 * width * height || b.len() != a.len() || flow.len() != 2 * width * height {
        return None;
    }
    let (xmax, ymax) = ((width - 1) as f64, (height - 1) as f64);
    let (mut abs, mut squared, mut n) = (0.0f64, 0.0f64, 0usize);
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
            let converged = step < CONVERGED_PX;
            if !converged || !(0.0..=xmax).contains(&px) || !(0.0..=ymax).contains(&py) {
                continue;
            }
            let sampled = bilinear_rgb(a, width, height, px, py);
            let target = &b[3 * (y * width + x)..3 * (y * width + x) + 3];
            for (s, t) in sampled.iter().zip(target) {
                let d = s - f64::from(*t);
                abs += d.abs();
                squared += d * d;
            }
            n += 1;
        }
    }
    (n > 0).then(|| {
        let values = (3 * n) as f64;
        Photometric {
            l1: abs / values,
            psnr: 10.0 * (255.0f64 * 255.0 / (squared / values)).log10(),
            coverage: n as f64 / (width * height) as f64,
        }
    })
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

/// The frames of a folder by number: the trailing digits of each `.jpg`/`.jpeg`/`.png` name's
/// stem (`RE_frame-100.jpg` is frame 100).
pub fn frame_files(dir: &Path) -> Result<BTreeMap<u64, PathBuf>, CliError> {
    let entries = std::fs::read_dir(dir).map_err(|e| CliError::Io(dir.to_path_buf(), e))?;
    let mut frames = BTreeMap::new();
    for e in entries.flatten() {
        let path = e.path();
        let ext = path.extension().and_then(|x| x.to_str()).unwrap_or("").to_ascii_lowercase();
        if !matches!(ext.as_str(), "jpg" | "jpeg" | "png") {
            continue;
        }
        let Some(stem) = path.file_stem().and_then(|s| s.to_str()) else { continue };
        let digits = stem.len() - stem.trim_end_matches(|c: char| c.is_ascii_digit()).len();
        if let Ok(n) = stem[stem.len() - digits..].parse::<u64>() {
            frames.insert(n, path);
        }
    }
    Ok(frames)
}

/// Decodes a JPEG or PNG frame to RGB8: (width, height, pixels).
pub fn read_frame(path: &Path) -> Result<(usize, usize, Vec<u8>), CliError> {
    if path.extension().and_then(|x| x.to_str()).is_some_and(|x| x.eq_ignore_ascii_case("png")) {
        let (w, h, channels, data) = super::dataset::read_png(path)?;
        let rgb = match channels {
            3 => data,
            4 => data.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect(),
            1 => data.iter().flat_map(|v| [*v; 3]).collect(),
            _ => return Err(malformed(path, "gray+alpha frames are not supported")),
        };
        return Ok((w, h, rgb));
    }
    let bytes = std::fs::read(path).map_err(|e| CliError::Io(path.to_path_buf(), e))?;
    let mut decoder = jpeg_decoder::Decoder::new(std::io::Cursor::new(&bytes));
    let data = decoder.decode().map_err(|e| malformed(path, format!("malformed JPEG: {e}")))?;
    let info = decoder.info().ok_or_else(|| malformed(path, "no JPEG header"))?;
    let rgb = match info.pixel_format {
        jpeg_decoder::PixelFormat::RGB24 => data,
        jpeg_decoder::PixelFormat::L8 => data.iter().flat_map(|v| [*v; 3]).collect(),
        other => return Err(malformed(path, format!("unsupported JPEG pixel format {other:?}"))),
    };
    Ok((usize::from(info.width), usize::from(info.height), rgb))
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
        assert_eq!(s.l1, 0.0);
        assert_eq!(s.psnr, f64::INFINITY);
        // The first three columns have their source outside a.
        assert!((s.coverage - (w - 3) as f64 / w as f64).abs() < 1e-12);
        let identity = score(&a, &b, &vec![0.0; 2 * w * h], w, h, 0).unwrap();
        assert!(identity.l1 > 1.0 && identity.coverage == 1.0);
    }
}
