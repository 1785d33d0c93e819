//! The warp's sampling against a plain bilinear written here, independently, in f64: random
//! homographies (some putting the sampled region across a row's start or end, some moving
//! everything outside), tiny planes, strides beyond the row, every channel count, both
//! borders, and non-finite homographies.
//!
//! Tolerances: u8 within 1 level (the warp projects in f32, so a value near .5 may round the
//! other way); f32 within 0.02 on samples of 0..255 (f32 coordinates err by about 1e-5 px on
//! planes this size, times gradients up to 255 per px, plus the f32 sums).

use gyrofuse_core::warp::warp_by_homography;
use gyrofuse_core::{Border, Pixel, Plane, PlaneMut};

/// A small deterministic generator, so that a failure names its case number.
struct Lcg(u64);

impl Lcg {
    fn unit(&mut self) -> f64 {
        self.0 =
            self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    fn below(&mut self, n: usize) -> usize {
        ((self.unit() * n as f64) as usize).min(n - 1)
    }
}

/// Sample `(c)` of pixel `(x, y)` of `data` as f64.
fn at<T: Pixel>(data: &[T], stride: usize, channels: usize, x: usize, y: usize, c: usize) -> f64 {
    f64::from(data[y * stride + x * channels + c].to_f32())
}

/// The reference: output pixel `(x, y)` samples `h · (x, y, 1)`, pixel centres at integers,
/// taps outside reading `Constant` or the nearest edge pixel; a non-finite point reads the
/// constant (0 for `Replicate`).
fn reference<T: Pixel>(
    h: &[f64; 9],
    src: &Plane<'_, T>,
    x: usize,
    y: usize,
    border: Border<T>,
) -> Vec<f64> {
    let (xf, yf) = (x as f64, y as f64);
    let z = h[6] * xf + h[7] * yf + h[8];
    let sx = (h[0] * xf + h[1] * yf + h[2]) / z;
    let sy = (h[3] * xf + h[4] * yf + h[5]) / z;
    let constant = match border {
        Border::Constant(v) => f64::from(v.to_f32()),
        Border::Replicate => 0.0,
    };
    if !(sx.is_finite() && sy.is_finite()) {
        return vec![constant; src.channels];
    }
    let (x0, y0) = (sx.floor(), sy.floor());
    let (fx, fy) = (sx - x0, sy - y0);
    let (w, hgt) = (src.width as f64, src.height as f64);
    (0..src.channels)
        .map(|c| {
            let tap = |tx: f64, ty: f64| {
                let inside = (0.0..w).contains(&tx) && (0.0..hgt).contains(&ty);
                match border {
                    Border::Constant(_) if !inside => constant,
                    _ => {
                        let cx = tx.clamp(0.0, w - 1.0) as usize;
                        let cy = ty.clamp(0.0, hgt - 1.0) as usize;
                        at(src.data, src.stride, src.channels, cx, cy, c)
                    }
                }
            };
            (1.0 - fx) * (1.0 - fy) * tap(x0, y0)
                + fx * (1.0 - fy) * tap(x0 + 1.0, y0)
                + (1.0 - fx) * fy * tap(x0, y0 + 1.0)
                + fx * fy * tap(x0 + 1.0, y0 + 1.0)
        })
        .collect()
}

/// A homography near a similarity with a little perspective, shifted by up to `shift` times the
/// plane's size, so that the sampled region may start or end anywhere along a row.
fn homography(rng: &mut Lcg, w: usize, h: usize, shift: f64) -> [f64; 9] {
    // One in three is a gyro warp's, nearly a shift, whose rows read runs of consecutive taps.
    let (angle, scale) = match rng.below(3) {
        0 => (rng.range(-0.005, 0.005), rng.range(0.999, 1.001)),
        _ => (rng.range(-0.3, 0.3), rng.range(0.7, 1.4)),
    };
    let (c, s) = (scale * angle.cos(), scale * angle.sin());
    let (tx, ty) = (rng.range(-shift, shift) * w as f64, rng.range(-shift, shift) * h as f64);
    let (px, py) = (rng.range(-0.3, 0.3) / w as f64, rng.range(-0.3, 0.3) / h as f64);
    [c, -s, tx, s, c, ty, px, py, 1.0]
}

/// Warps a random texture by `h` and returns the worst difference from the reference.
fn worst<T: Pixel>(
    rng: &mut Lcg,
    h: &[f64; 9],
    (w, hgt, channels, pad): (usize, usize, usize, usize),
    border: Border<T>,
) -> f64 {
    let stride = w * channels + pad;
    let len = (hgt - 1) * stride + w * channels;
    let data: Vec<T> = (0..len).map(|_| T::from_f32((rng.unit() * 255.0) as f32)).collect();
    let src = Plane { data: &data, width: w, height: hgt, stride, channels };
    let sentinel = T::from_f32(77.0);
    let mut out = vec![sentinel; len];
    let mut dst = PlaneMut { data: &mut out, width: w, height: hgt, stride, channels };
    warp_by_homography(h, &src, &mut dst, border).unwrap();
    let mut worst = 0.0f64;
    for y in 0..hgt {
        for x in 0..w {
            let expected = reference(h, &src, x, y, border);
            for (c, e) in expected.iter().enumerate() {
                worst = worst.max((at(&out, stride, channels, x, y, c) - e).abs());
            }
        }
        // The padding beyond each row is not the warp's to write.
        for i in w * channels..stride.min(len - y * stride) {
            assert_eq!(out[y * stride + i].to_f32(), 77.0, "padding of row {y} written");
        }
    }
    worst
}

/// Plane shapes: tiny ones, widths around the block size and beyond, padded strides.
fn shape(rng: &mut Lcg, case: usize) -> (usize, usize) {
    const TINY: [(usize, usize); 6] = [(1, 1), (2, 1), (1, 2), (2, 2), (3, 1), (1, 5)];
    match case % 4 {
        0 => TINY[rng.below(TINY.len())],
        1 => (15 + rng.below(4), 1 + rng.below(6)),
        _ => (1 + rng.below(70), 1 + rng.below(40)),
    }
}

#[test]
fn u8_warps_match_the_f64_bilinear_within_one_level() {
    let mut rng = Lcg(1);
    for case in 0..600 {
        let (w, h) = shape(&mut rng, case);
        let channels = 1 + case % 4;
        let pad = [0, 1, 5][rng.below(3)];
        let hom = homography(&mut rng, w, h, [0.05, 0.5, 1.2][case % 3]);
        let border = if case % 2 == 0 { Border::Replicate } else { Border::Constant(200) };
        let worst = worst::<u8>(&mut rng, &hom, (w, h, channels, pad), border);
        assert!(worst <= 1.0, "case {case}: {w}×{h}×{channels} +{pad}, {hom:?}: {worst}");
    }
}

#[test]
fn f32_warps_match_the_f64_bilinear() {
    let mut rng = Lcg(2);
    for case in 0..600 {
        let (w, h) = shape(&mut rng, case);
        let channels = 1 + case % 4;
        let pad = [0, 1, 5][rng.below(3)];
        let hom = homography(&mut rng, w, h, [0.05, 0.5, 1.2][case % 3]);
        let border = if case % 2 == 1 { Border::Replicate } else { Border::Constant(-3.5) };
        let worst = worst::<f32>(&mut rng, &hom, (w, h, channels, pad), border);
        assert!(worst <= 0.02, "case {case}: {w}×{h}×{channels} +{pad}, {hom:?}: {worst}");
    }
}

#[test]
fn a_pure_shift_copies_the_shifted_plane_exactly() {
    // Integer shifts put every tap's weight on one pixel: no rounding anywhere.
    let mut rng = Lcg(3);
    let (w, h) = (53, 9);
    let data: Vec<u8> = (0..w * h).map(|_| rng.below(256) as u8).collect();
    let src = Plane { data: &data, width: w, height: h, stride: w, channels: 1 };
    let mut out = vec![0u8; w * h];
    let hom = [1.0, 0.0, 3.0, 0.0, 1.0, 2.0, 0.0, 0.0, 1.0];
    let mut dst = PlaneMut { data: &mut out, width: w, height: h, stride: w, channels: 1 };
    warp_by_homography(&hom, &src, &mut dst, Border::Constant(9)).unwrap();
    for y in 0..h {
        for x in 0..w {
            let expected = if x + 3 < w && y + 2 < h { data[(y + 2) * w + x + 3] } else { 9 };
            assert_eq!(out[y * w + x], expected, "({x}, {y})");
        }
    }
}

#[test]
fn non_finite_and_degenerate_homographies_fill_with_the_border() {
    let data = [10u8; 40 * 3 * 4];
    let src = Plane { data: &data, width: 40, height: 4, stride: 120, channels: 3 };
    for hom in [
        [f64::NAN; 9],
        [f64::INFINITY, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        [0.0; 9],
        [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, f64::NEG_INFINITY],
        [1e300, 1e300, -1e300, 1e300, -1e300, 1e300, 1e-300, 0.0, 1e-300],
    ] {
        let mut out = [0u8; 40 * 3 * 4];
        let mut dst = PlaneMut { data: &mut out, width: 40, height: 4, stride: 120, channels: 3 };
        warp_by_homography(&hom, &src, &mut dst, Border::Constant(7)).unwrap();
        assert!(out.iter().all(|v| *v == 7 || *v == 10), "{hom:?}: {out:?}");
        let mut dst = PlaneMut { data: &mut out, width: 40, height: 4, stride: 120, channels: 3 };
        warp_by_homography(&hom, &src, &mut dst, Border::Replicate).unwrap();
        assert!(out.iter().all(|v| *v == 0 || *v == 10), "{hom:?}: {out:?}");
    }
    let mut out = [0u8; 40 * 3 * 4];
    let mut dst = PlaneMut { data: &mut out, width: 40, height: 4, stride: 120, channels: 3 };
    warp_by_homography(&[f64::NAN; 9], &src, &mut dst, Border::Constant(7)).unwrap();
    assert!(out.iter().all(|v| *v == 7), "a NaN homography reads the constant everywhere");
}

#[test]
fn mismatched_or_short_planes_are_refused_without_writing() {
    let data = [1u8; 12];
    let src = Plane { data: &data, width: 4, height: 3, stride: 4, channels: 1 };
    let id = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    let mut out = [5u8; 12];
    let mut dst = PlaneMut { data: &mut out, width: 2, height: 2, stride: 4, channels: 3 };
    assert!(warp_by_homography(&id, &src, &mut dst, Border::Replicate).is_err());
    let mut dst = PlaneMut { data: &mut out[..7], width: 4, height: 2, stride: 4, channels: 1 };
    assert!(warp_by_homography(&id, &src, &mut dst, Border::Replicate).is_err());
    let mut dst = PlaneMut { data: &mut out, width: 4, height: 3, stride: 3, channels: 1 };
    assert!(warp_by_homography(&id, &src, &mut dst, Border::Replicate).is_err());
    assert!(out.iter().all(|v| *v == 5));
}
