//! Frame b (N+1) aligned onto frame a's (N's) grid by a forward field a → b or by the core's
//! gyro warp, scored against frame a and drawn: what `gyrofuse align` and `gyrofuse demo`
//! share (neither needs the network, so this builds without the `runtime` feature).
//!
//! A forward field `f` lives on a's grid, so b is resampled at `p + f(p)` ([`remap`]) and lands
//! on a's grid without inverting `f`. The gyro alternative is `gyrofuse-core`'s `warp_plane`
//! with the pair taken from b to a ([`gyro_warp`]). An [`Alignment`] is scored over the pixels at
//! least `margin` px from the border whose source `p + f(p)` lies inside b ([`score`]), and drawn
//! as `aligned-<method>.png`, `ghost-<method>.png` (50/50 blend with a: sharp where aligned,
//! doubled where not) and `error-<method>.png` (the |a − aligned| heat map of
//! [`crate::photometric::error_map_rgb8`], black outside the valid mask) by [`write_pictures`].
//!
//! ```
//! use gyrofuse_eval::align::{remap, score};
//! // A 4×1 ramp moving one pixel right: b sampled at x + 1 is a again where the source exists.
//! let a: Vec<u8> = [10u8, 20, 30, 40].iter().flat_map(|v| [*v; 3]).collect();
//! let b: Vec<u8> = [0u8, 10, 20, 30].iter().flat_map(|v| [*v; 3]).collect();
//! let flow = [1.0f32, 0.0].repeat(4);
//! let aligned = remap(&b, 4, 1, &flow);
//! assert_eq!(&aligned[..9], &a[..9]);
//! let s = score("shift", &a, 4, 1, aligned, &flow, 0);
//! assert_eq!(s.valid, [true, true, true, false]);
//! assert!(s.psnr.is_infinite());
//! ```

use std::path::{Path, PathBuf};

use gyrofuse_core::{Border, FieldSettings, Plane, PlaneMut};

use crate::error::EvalError;
use gyrofuse_io::replay::Replay;

/// One method's alignment of b onto a's grid and its score.
#[derive(Clone, Debug)]
pub struct Alignment {
    /// The method's name (`none`, `gyro`, `homography`, `flow`, ...), used in file names.
    pub method: &'static str,
    /// Frame b on frame a's grid, RGB8.
    pub aligned: Vec<u8>,
    /// The pixels scored.
    pub valid: Vec<bool>,
    /// PSNR of frame a against `aligned` over `valid`, dB (NaN when nothing is valid).
    pub psnr: f64,
}

impl Alignment {
    /// The share of the frame that was scored.
    pub fn coverage(&self) -> f64 {
        self.valid.iter().filter(|v| **v).count() as f64 / self.valid.len().max(1) as f64
    }
}

/// Scores `aligned` (b on a's grid, RGB8 `width × height`) against `frame_a` over the pixels at
/// least `margin` from the border whose source `p + flow(p)` lies inside the frame.
pub fn score(
    method: &'static str,
    frame_a: &[u8],
    width: usize,
    height: usize,
    aligned: Vec<u8>,
    flow: &[f32],
    margin: usize,
) -> Alignment {
    let (w, h) = (width, height);
    let valid: Vec<bool> = (0..w * h)
        .map(|i| {
            let (x, y) = (i % w, i / w);
            let (sx, sy) =
                (x as f64 + f64::from(flow[2 * i]), y as f64 + f64::from(flow[2 * i + 1]));
            x >= margin
                && y >= margin
                && x + margin < w
                && y + margin < h
                && (0.0..=(w - 1) as f64).contains(&sx)
                && (0.0..=(h - 1) as f64).contains(&sy)
        })
        .collect();
    let (mut squared, mut count) = (0.0f64, 0usize);
    for (i, _) in valid.iter().enumerate().filter(|(_, v)| **v) {
        for c in 0..3 {
            let d = f64::from(frame_a[3 * i + c]) - f64::from(aligned[3 * i + c]);
            squared += d * d;
            count += 1;
        }
    }
    let psnr = if count == 0 {
        f64::NAN
    } else {
        10.0 * (255.0f64 * 255.0 / (squared / count as f64)).log10()
    };
    Alignment { method, aligned, valid, psnr }
}

/// RGB8 `img` resampled at `p + flow(p)` (bilinear, pixel centres at integers, 0 outside).
pub fn remap(img: &[u8], w: usize, h: usize, flow: &[f32]) -> Vec<u8> {
    let mut out = vec![0u8; 3 * w * h];
    for (i, px) in out.chunks_exact_mut(3).enumerate() {
        let (x, y) = ((i % w) as f64, (i / w) as f64);
        let (sx, sy) = (x + f64::from(flow[2 * i]), y + f64::from(flow[2 * i + 1]));
        if !(0.0..=(w - 1) as f64).contains(&sx) || !(0.0..=(h - 1) as f64).contains(&sy) {
            continue;
        }
        let (x0, y0) = (sx.floor() as usize, sy.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
        let (fx, fy) = (sx - x0 as f64, sy - y0 as f64);
        let at = |xi: usize, yi: usize, c: usize| f64::from(img[3 * (yi * w + xi) + c]);
        for (c, v) in px.iter_mut().enumerate() {
            let top = at(x0, y0, c) * (1.0 - fx) + at(x1, y0, c) * fx;
            let bottom = at(x0, y1, c) * (1.0 - fx) + at(x1, y1, c) * fx;
            *v = (top * (1.0 - fy) + bottom * fy).round().clamp(0.0, 255.0) as u8;
        }
    }
    out
}

/// Frame b (RGB8, the camera's stream size `width × height`) of pair `n` → `n + 1` of a replay
/// warped onto frame a's grid by the core's `warp_plane` with `settings` (0 outside b).
pub fn gyro_warp(
    replay: &mut Replay<'_>,
    n: u64,
    settings: FieldSettings,
    frame_b: &[u8],
    width: usize,
    height: usize,
) -> Result<Vec<u8>, EvalError> {
    let (fa, fb) = replay.prepare_pair(n)?;
    let camera = replay.profile().camera;
    let mut aligned = vec![0u8; 3 * width * height];
    let src = Plane { data: frame_b, width, height, stride: 3 * width, channels: 3 };
    let mut dst = PlaneMut { data: &mut aligned, width, height, stride: 3 * width, channels: 3 };
    // (b, a): the core resamples its first frame onto its second's grid.
    gyrofuse_core::warp_plane(
        replay.history(),
        &camera,
        &settings,
        &fb,
        &fa,
        0,
        &src,
        &mut dst,
        Border::Constant(0),
    )
    .map_err(EvalError::Field)?;
    Ok(aligned)
}

/// Writes `aligned-<method>.png`, `ghost-<method>.png` and `error-<method>.png` of `r` into
/// `dir` (`frame_a`: RGB8 `width × height`) and returns their paths.
pub fn write_pictures(
    dir: &Path,
    frame_a: &[u8],
    width: usize,
    height: usize,
    r: &Alignment,
) -> Result<[PathBuf; 3], EvalError> {
    let ghost: Vec<u8> = frame_a
        .iter()
        .zip(&r.aligned)
        .map(|(a, b)| (u16::from(*a) + u16::from(*b)).div_ceil(2) as u8)
        .collect();
    let error: Vec<u8> = crate::photometric::error_map_rgb8(frame_a, &r.aligned)
        .into_iter()
        .zip(&r.valid)
        .map(|(e, v)| if *v { e } else { 0 })
        .collect();
    let mut paths = [PathBuf::new(), PathBuf::new(), PathBuf::new()];
    for (slot, (name, channels, data)) in paths.iter_mut().zip([
        ("aligned", 3, &r.aligned),
        ("ghost", 3, &ghost),
        ("error", 1, &error),
    ]) {
        let path = dir.join(format!("{name}-{}.png", r.method));
        gyrofuse_io::image::write_png(&path, width, height, channels, data)?;
        *slot = path;
    }
    Ok(paths)
}
