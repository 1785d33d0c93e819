//! The point tracker against synthetic motion with known answers, and its refusals.
//!
//! Frames are rendered from an analytic texture (a sum of plane waves of 6–150 px wavelength in
//! random directions, deterministic per seed): frame b samples the texture at the inverse of a
//! known motion at each pixel centre, so the truth never passes through the tracker's own
//! interpolation. Both frames are rounded to u8, as a camera's luma is.

use gyrofuse_core::track::{ConfigField, PlaneFault, PlaneId};
use gyrofuse_core::{Plane, PointMatch, TrackError, TrackerConfig, track, workspace_len};
use proptest::prelude::*;

/// A smooth random texture: `Σ aᵢ sin(kᵢ · p + φᵢ)` around mid-grey.
struct Texture {
    waves: Vec<([f64; 2], f64, f64)>,
}

impl Texture {
    fn new(seed: u64) -> Self {
        let mut state = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
        let mut next = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let waves = (0..24)
            .map(|i| {
                // Wavelengths spread log-uniformly over 6..150 px, amplitude rising with the
                // wavelength as in natural images (whose spectra fall about as 1/f).
                let wavelength = 6.0 * (150.0f64 / 6.0).powf(i as f64 / 23.0);
                let angle = next() * std::f64::consts::TAU;
                let k = std::f64::consts::TAU / wavelength;
                let amp = 12.0 * (wavelength / 150.0).powf(0.75) * (0.5 + next());
                ([k * angle.cos(), k * angle.sin()], next() * std::f64::consts::TAU, amp)
            })
            .collect();
        Self { waves }
    }

    fn at(&self, x: f64, y: f64) -> f64 {
        128.0
            + self
                .waves
                .iter()
                .map(|(k, phi, a)| a * (k[0] * x + k[1] * y + phi).sin())
                .sum::<f64>()
    }
}

/// A `w` × `h` u8 frame whose pixel `p` shows the texture at `inverse(p)`.
fn render(tex: &Texture, w: usize, h: usize, inverse: impl Fn(f64, f64) -> (f64, f64)) -> Vec<u8> {
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let (sx, sy) = inverse(x as f64, y as f64);
            out.push(tex.at(sx, sy).round().clamp(0.0, 255.0) as u8);
        }
    }
    out
}

fn plane(data: &[u8], w: usize, h: usize) -> Plane<'_, u8> {
    Plane { data, width: w, height: h, stride: w, channels: 1 }
}

fn run(a: &[u8], b: &[u8], w: usize, h: usize, config: &TrackerConfig) -> Vec<PointMatch> {
    let mut ws = vec![0.0f32; workspace_len(w, h, config).unwrap()];
    let mut out = vec![PointMatch::default(); config.max_corners];
    let n = track(&plane(a, w, h), &plane(b, w, h), config, &mut ws, &mut out).unwrap();
    out.truncate(n);
    out
}

/// Each match's error against the true map of a's points into b, px, sorted.
fn errors(matches: &[PointMatch], truth: impl Fn(f64, f64) -> (f64, f64)) -> Vec<f64> {
    let mut e: Vec<f64> = matches
        .iter()
        .map(|m| {
            let (x, y) = truth(f64::from(m.a[0]), f64::from(m.a[1]));
            (f64::from(m.b[0]) - x).hypot(f64::from(m.b[1]) - y)
        })
        .collect();
    e.sort_by(f64::total_cmp);
    e
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

const W: usize = 320;
const H: usize = 240;

fn shifted_pair(seed: u64, sx: f64, sy: f64) -> (Vec<u8>, Vec<u8>) {
    let tex = Texture::new(seed);
    (render(&tex, W, H, |x, y| (x, y)), render(&tex, W, H, |x, y| (x - sx, y - sy)))
}

#[test]
fn a_sub_pixel_shift_is_found_to_a_few_hundredths() {
    let (sx, sy) = (1.3, -0.7);
    let (a, b) = shifted_pair(1, sx, sy);
    let m = run(&a, &b, W, H, &TrackerConfig::default());
    let e = errors(&m, |x, y| (x + sx, y + sy));
    eprintln!(
        "{} matches, median {:.3} px, 90th percentile {:.3}, worst {:.3}",
        e.len(),
        quantile(&e, 0.5),
        quantile(&e, 0.9),
        e[e.len() - 1]
    );
    // Measured: 136 matches, median 0.030 px, 90th percentile 0.060, worst 0.099 (bilinear
    // sampling of frame b smooths by a fraction-dependent amount, and both frames are rounded
    // to u8). Bounds with margin: 90 % within 0.1 px, every match within 0.25 px.
    assert!(m.len() >= 100, "{} matches", m.len());
    assert!(quantile(&e, 0.9) < 0.1, "90th percentile {} px", quantile(&e, 0.9));
    assert!(e[e.len() - 1] < 0.25, "worst {} px", e[e.len() - 1]);
}

#[test]
fn identical_frames_give_every_corner_back_in_place() {
    let (a, _) = shifted_pair(5, 0.0, 0.0);
    let m = run(&a, &a, W, H, &TrackerConfig::default());
    assert!(m.len() >= 100, "{} matches", m.len());
    for p in &m {
        assert!((p.a[0] - p.b[0]).abs() < 1e-3 && (p.a[1] - p.b[1]).abs() < 1e-3, "{p:?}");
        assert_eq!(p.a.map(f32::fract), [0.0, 0.0], "corners sit on pixel centres");
    }
}

#[test]
fn a_twelve_pixel_shift_needs_and_uses_the_pyramid() {
    let (sx, sy) = (12.4, -9.6);
    let (a, b) = shifted_pair(2, sx, sy);
    let good =
        |m: &[PointMatch]| errors(m, |x, y| (x + sx, y + sy)).iter().filter(|&&v| v < 0.1).count();
    let m = run(&a, &b, W, H, &TrackerConfig::default());
    let e = errors(&m, |x, y| (x + sx, y + sy));
    eprintln!(
        "{} matches, median {:.3} px, 90th percentile {:.3}, worst {:.3}",
        e.len(),
        quantile(&e, 0.5),
        quantile(&e, 0.9),
        e[e.len() - 1]
    );
    // Measured with the default 3 levels: 112 matches, median 0.026 px, 90th percentile
    // 0.056, one mismatch that the forward–backward check passes (13.7 px off). Bound: 80 matches, 90 % within 0.1 px.
    assert!(m.len() >= 80, "{} matches", m.len());
    assert!(good(&m) * 10 >= m.len() * 9, "{} of {} within 0.1 px", good(&m), m.len());
    // A 15.7 px motion is beyond one 9×9 window's reach: with one level, measured 19
    // matches, 10 of them right.
    let one = run(&a, &b, W, H, &TrackerConfig { levels: 1, ..TrackerConfig::default() });
    eprintln!("one level: {} matches, {} within 0.1 px", one.len(), good(&one));
    assert!(good(&one) * 3 < good(&m), "one level: {} right, three: {}", good(&one), good(&m));
}

#[test]
fn a_rotation_with_zoom_is_followed_point_by_point() {
    let tex = Texture::new(3);
    let (cx, cy) = (W as f64 / 2.0, H as f64 / 2.0);
    let (angle, scale): (f64, f64) = (2.0f64.to_radians(), 1.02);
    let (c, s) = (scale * angle.cos(), scale * angle.sin());
    // A similarity about the centre, then a (2, −1) px shift.
    let forward = move |x: f64, y: f64| {
        let (dx, dy) = (x - cx, y - cy);
        (cx + c * dx - s * dy + 2.0, cy + s * dx + c * dy - 1.0)
    };
    let inverse = move |x: f64, y: f64| {
        let (dx, dy) = (x - 2.0 - cx, y + 1.0 - cy);
        let d = c * c + s * s;
        (cx + (c * dx + s * dy) / d, cy + (-s * dx + c * dy) / d)
    };
    let a = render(&tex, W, H, |x, y| (x, y));
    let b = render(&tex, W, H, inverse);
    let m = run(&a, &b, W, H, &TrackerConfig::default());
    let e = errors(&m, forward);
    eprintln!(
        "{} matches, median {:.3} px, 90th percentile {:.3}, worst {:.3}",
        e.len(),
        quantile(&e, 0.5),
        quantile(&e, 0.9),
        e[e.len() - 1]
    );
    // The window moves by translation only, so its 9×9 px are off by up to
    // (0.035 rad + 2 %) · 4√2 ≈ 0.3 px at its corners. Measured: 136 matches, median 0.077 px,
    // 90th percentile 0.124, worst 0.20. Bounds: 90 % within 0.2 px, all within 0.4 px.
    assert!(m.len() >= 100, "{} matches", m.len());
    assert!(quantile(&e, 0.9) < 0.2, "90th percentile {} px", quantile(&e, 0.9));
    assert!(e[e.len() - 1] < 0.4, "worst {} px", e[e.len() - 1]);
}

#[test]
fn the_forward_backward_check_drops_points_on_a_replaced_region() {
    let (tex, other) = (Texture::new(4), Texture::new(99));
    let (sx, sy) = (2.5, 1.5);
    let region = |x: f64, y: f64| (80.0..240.0).contains(&x) && (50.0..190.0).contains(&y);
    let a = render(&tex, W, H, |x, y| (x, y));
    let mut b = render(&tex, W, H, |x, y| (x - sx, y - sy));
    let mover = render(&other, W, H, |x, y| (x, y));
    for y in 0..H {
        for x in 0..W {
            if region(x as f64, y as f64) {
                b[y * W + x] = mover[y * W + x];
            }
        }
    }
    // Points of a whose whole window lands inside the replaced region in b, and those whose
    // window stays clear of it.
    let r = 5.0;
    let inside = |m: &PointMatch| {
        let (x, y) = (f64::from(m.a[0]) + sx, f64::from(m.a[1]) + sy);
        region(x - r, y - r) && region(x + r, y + r)
    };
    let clear = |m: &PointMatch| {
        let (x, y) = (f64::from(m.a[0]) + sx, f64::from(m.a[1]) + sy);
        !(-5..=5).any(|dy| (-5..=5).any(|dx| region(x + f64::from(dx), y + f64::from(dy))))
    };
    // The covariance gate off too: it refuses most of these on its own (their residual is large).
    let unchecked = TrackerConfig {
        max_forward_backward_px: 1e6,
        max_match_std_px: f32::INFINITY,
        ..TrackerConfig::default()
    };
    let all = run(&a, &b, W, H, &unchecked);
    let kept = run(&a, &b, W, H, &TrackerConfig::default());
    let all_in = all.iter().filter(|m| inside(m)).count();
    let kept_in = kept.iter().filter(|m| inside(m)).count();
    let all_out = all.iter().filter(|m| clear(m)).count();
    let kept_out = kept.iter().filter(|m| clear(m)).count();
    eprintln!("occlusion: inside {kept_in} of {all_in} kept, clear of it {kept_out} of {all_out}");
    // Measured: without the check 20 points tracked on the region, with it none kept; 65 of
    // the 74 clear of it kept (the others fail the 0.5 px check on their own).
    assert!(all_in >= 10, "only {all_in} points tracked on the region without the check");
    assert!(kept_in * 5 <= all_in, "the check kept {kept_in} of {all_in} on the region");
    assert!(kept_out * 10 >= all_out * 8, "the check kept {kept_out} of {all_out} elsewhere");
}

#[test]
fn every_row_band_keeps_points_when_the_texture_is_uneven() {
    // The top half is textured 4 times more strongly than the bottom (corner scores 16 times): the strongest corners
    // overall would all lie in the top half; taken round-robin over the grid rows, the
    // bottom rows keep theirs.
    let tex = Texture::new(6);
    let render_uneven = |sx: f64| {
        let mut out = vec![0u8; W * H];
        for y in 0..H {
            for x in 0..W {
                let gain = if y < H / 2 { 1.0 } else { 0.25 };
                let v = 128.0 + gain * (tex.at(x as f64 - sx, y as f64) - 128.0);
                out[y * W + x] = v.round().clamp(0.0, 255.0) as u8;
            }
        }
        out
    };
    let (a, b) = (render_uneven(0.0), render_uneven(0.6));
    let config = TrackerConfig { max_corners: 40, ..TrackerConfig::default() };
    let m = run(&a, &b, W, H, &config);
    let d = config.min_distance;
    // The default 3 levels of radius 4 leave corners at y in 20..=212: grid rows 1..=10.
    let mut rows = [0usize; 12];
    for p in &m {
        rows[p.a[1] as usize / d] += 1;
    }
    assert!(rows[1..=10].iter().all(|&n| n >= 2), "points per grid row: {rows:?}");
    assert!(m.len() <= 40);
}

#[test]
fn output_comes_in_grid_order_and_repeats_exactly() {
    let (a, b) = shifted_pair(7, 0.8, 2.1);
    let config = TrackerConfig::default();
    let m = run(&a, &b, W, H, &config);
    let d = config.min_distance as f32;
    let key = |p: &PointMatch| ((p.a[1] / d).floor() as i64, (p.a[0] / d).floor() as i64);
    assert!(m.windows(2).all(|w| key(&w[0]) < key(&w[1])), "one per cell, row by row");
    assert_eq!(m, run(&a, &b, W, H, &config));
}

#[test]
fn a_short_output_is_filled_and_spread_over_the_rows() {
    let (a, b) = shifted_pair(8, 1.0, 1.0);
    let config = TrackerConfig::default();
    let mut ws = vec![0.0f32; workspace_len(W, H, &config).unwrap()];
    let sentinel = PointMatch { a: [-7.0, -7.0], b: [-7.0, -7.0] };
    let mut out = vec![sentinel; 13];
    let n = track(&plane(&a, W, H), &plane(&b, W, H), &config, &mut ws, &mut out[..10]).unwrap();
    assert_eq!(n, 10);
    assert!(out[10..].iter().all(|m| *m == sentinel));
    // Ten points, one from each of the ten grid rows the margins leave.
    let mut rows: Vec<usize> = out[..n].iter().map(|m| m.a[1] as usize / 20).collect();
    rows.dedup();
    assert_eq!(rows.len(), 10, "{:?}", out);
}

#[test]
fn flat_frames_give_no_matches() {
    let flat = vec![90u8; W * H];
    let (textured, _) = shifted_pair(9, 0.0, 0.0);
    assert_eq!(run(&flat, &flat, W, H, &TrackerConfig::default()).len(), 0);
    assert_eq!(run(&textured, &flat, W, H, &TrackerConfig::default()).len(), 0);
}

/// `pixels` with i.i.d. Gaussian noise of `sigma` levels added (Box–Muller on a fixed LCG),
/// rounded and saturated to u8.
fn noisy(pixels: &[u8], sigma: f64, seed: u64) -> Vec<u8> {
    let mut state = seed.wrapping_mul(2_862_933_555_777_941_757).wrapping_add(3_037_000_493);
    let mut uniform = move || {
        state =
            state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    pixels
        .iter()
        .map(|&p| {
            let n = (-2.0 * uniform().ln()).sqrt() * (std::f64::consts::TAU * uniform()).cos();
            (f64::from(p) + sigma * n).round().clamp(0.0, 255.0) as u8
        })
        .collect()
}

#[test]
fn matches_that_noise_makes_uncertain_are_refused_and_clean_ones_kept() {
    // Outside reference: the true shift. The left half of the frames is the usual texture
    // with 1 level of noise; the right half the same texture at a fifth of its contrast under
    // 8 levels, independent in the two frames. The forward–backward check passes many of the
    // right half's wrong matches (both directions read the same noise); the covariance gate
    // must refuse them and keep the left half's.
    let (sx, sy) = (1.3, -0.7);
    let (a, b) = shifted_pair(6, sx, sy);
    let degrade = |frame: &[u8], seed: u64| -> Vec<u8> {
        let (low, high) = (noisy(frame, 1.0, seed), noisy(frame, 8.0, seed + 100));
        let mut out = low;
        for (i, o) in out.iter_mut().enumerate() {
            if i % W >= W / 2 {
                let faint = 128.0 + (f64::from(frame[i]) - 128.0) * 0.2;
                *o = (faint + f64::from(high[i]) - f64::from(frame[i])).round().clamp(0.0, 255.0)
                    as u8;
            }
        }
        out
    };
    let (a, b) = (degrade(&a, 1), degrade(&b, 2));
    let ungated = TrackerConfig { max_match_std_px: f32::INFINITY, ..TrackerConfig::default() };
    let truth = |x: f64, y: f64| (x + sx, y + sy);
    let half = |m: &[PointMatch], right: bool| -> Vec<f64> {
        let side: Vec<PointMatch> =
            m.iter().copied().filter(|p| (p.a[0] >= (W / 2) as f32) == right).collect();
        errors(&side, truth)
    };
    let (loose, gated) =
        (run(&a, &b, W, H, &ungated), run(&a, &b, W, H, &TrackerConfig::default()));
    let (loose_noisy, gated_noisy) = (half(&loose, true), half(&gated, true));
    let (loose_clean, gated_clean) = (half(&loose, false), half(&gated, false));
    eprintln!(
        "noisy half: {} matches ungated (median {:.2} px), {} gated; clean half: {} ungated, {} \
         gated (90th percentile {:.3} px)",
        loose_noisy.len(),
        quantile(&loose_noisy, 0.5),
        gated_noisy.len(),
        loose_clean.len(),
        gated_clean.len(),
        quantile(&gated_clean, 0.9),
    );
    assert!(loose_noisy.len() >= 5 && quantile(&loose_noisy, 0.5) > 0.5, "{loose_noisy:?}");
    assert!(gated_noisy.len() * 5 <= loose_noisy.len(), "{gated_noisy:?}");
    assert!(gated_clean.len() * 10 >= loose_clean.len() * 9, "{gated_clean:?} of {loose_clean:?}");
    assert!(quantile(&gated_clean, 0.9) < 0.25, "{gated_clean:?}");
}

#[test]
fn each_bad_input_gives_its_error() {
    let config = TrackerConfig::default();
    let data = vec![0u8; 100 * 100 + 10];
    let ok = Plane { data: &data, width: 100, height: 100, stride: 100, channels: 1 };
    let needed = workspace_len(100, 100, &config).unwrap();
    let mut ws = vec![0.0f32; needed];
    let mut out = [PointMatch::default(); 4];
    let mut call = |a: &Plane<'_, u8>, b: &Plane<'_, u8>, c: &TrackerConfig, len: usize| {
        track(a, b, c, &mut ws[..len], &mut out)
    };
    assert!(call(&ok, &ok, &config, needed).is_ok());
    assert_eq!(
        call(&ok, &ok, &config, needed - 1),
        Err(TrackError::WorkspaceTooSmall { needed, got: needed - 1 })
    );
    let bad = |fault| Err(TrackError::BadPlane { frame: PlaneId::B, fault });
    let cases = [
        (Plane { width: 0, ..ok }, PlaneFault::Empty),
        (Plane { height: 0, ..ok }, PlaneFault::Empty),
        (Plane { channels: 3, ..ok }, PlaneFault::NotLuma { channels: 3 }),
        (Plane { stride: 99, ..ok }, PlaneFault::StrideTooSmall),
        (
            Plane { stride: 101, ..ok },
            PlaneFault::DataTooShort { needed: 99 * 101 + 100, got: 10010 },
        ),
        (
            Plane { data: &data[..9999], ..ok },
            PlaneFault::DataTooShort { needed: 10000, got: 9999 },
        ),
    ];
    for (plane, fault) in cases {
        assert_eq!(call(&ok, &plane, &config, needed), bad(fault), "{plane:?}");
        let err = call(&plane, &ok, &config, needed).unwrap_err();
        assert_eq!(err, TrackError::BadPlane { frame: PlaneId::A, fault });
        assert!(!err.to_string().is_empty());
    }
    let small = Plane { width: 60, ..ok };
    assert_eq!(
        call(&ok, &small, &config, needed),
        Err(TrackError::SizeMismatch { a: (100, 100), b: (60, 100) })
    );
    // Three levels of radius 4 need ⌈side / 4⌉ ≥ 2·4 + 4: 45 px.
    let min = Plane { width: 45, height: 45, stride: 45, ..ok };
    assert!(call(&min, &min, &config, needed).is_ok());
    for (w, h) in [(44, 45), (45, 44)] {
        let tiny = Plane { width: w, height: h, stride: w, ..ok };
        assert_eq!(
            call(&tiny, &tiny, &config, needed),
            Err(TrackError::BadPlane {
                frame: PlaneId::A,
                fault: PlaneFault::TooSmall { min: 45 }
            })
        );
    }
    assert_eq!(
        workspace_len(44, 100, &config),
        Err(TrackError::BadPlane { frame: PlaneId::A, fault: PlaneFault::TooSmall { min: 45 } })
    );
    let d = TrackerConfig::default();
    let configs = [
        (TrackerConfig { levels: 0, ..d }, ConfigField::Levels),
        (TrackerConfig { levels: 9, ..d }, ConfigField::Levels),
        (TrackerConfig { window_radius: 0, ..d }, ConfigField::WindowRadius),
        (TrackerConfig { window_radius: 16, ..d }, ConfigField::WindowRadius),
        (TrackerConfig { iterations: 0, ..d }, ConfigField::Iterations),
        (TrackerConfig { iterations: 101, ..d }, ConfigField::Iterations),
        (TrackerConfig { max_corners: 0, ..d }, ConfigField::MaxCorners),
        (TrackerConfig { min_distance: 0, ..d }, ConfigField::MinDistance),
        (TrackerConfig { quality: -0.1, ..d }, ConfigField::Quality),
        (TrackerConfig { quality: f32::NAN, ..d }, ConfigField::Quality),
        (TrackerConfig { quality: 1.5, ..d }, ConfigField::Quality),
        (
            TrackerConfig { max_forward_backward_px: f32::INFINITY, ..d },
            ConfigField::MaxForwardBackward,
        ),
        (TrackerConfig { max_forward_backward_px: -1.0, ..d }, ConfigField::MaxForwardBackward),
        (TrackerConfig { stop_step_px: 0.0, ..d }, ConfigField::StopStep),
        (TrackerConfig { stop_step_px: f32::NAN, ..d }, ConfigField::StopStep),
        (TrackerConfig { min_eigenvalue: -1.0, ..d }, ConfigField::MinEigenvalue),
        (TrackerConfig { min_eigenvalue: f32::INFINITY, ..d }, ConfigField::MinEigenvalue),
        (TrackerConfig { max_match_std_px: 0.0, ..d }, ConfigField::MaxMatchStd),
        (TrackerConfig { max_match_std_px: -0.1, ..d }, ConfigField::MaxMatchStd),
        (TrackerConfig { max_match_std_px: f32::NAN, ..d }, ConfigField::MaxMatchStd),
    ];
    for (c, field) in configs {
        assert_eq!(c.validate(), Err(TrackError::BadConfig(field)));
        assert_eq!(call(&ok, &ok, &c, needed), Err(TrackError::BadConfig(field)));
        assert_eq!(workspace_len(100, 100, &c), Err(TrackError::BadConfig(field)));
    }
    assert_eq!(d.validate(), Ok(()));
    assert_eq!(TrackerConfig { max_match_std_px: f32::INFINITY, ..d }.validate(), Ok(()));
}

/// A config within the ranges `validate` accepts, kept small so that cases stay fast.
fn any_config() -> impl Strategy<Value = TrackerConfig> {
    (
        1usize..=4,
        1usize..=6,
        1usize..=8,
        1usize..=40,
        1usize..=24,
        0.0f32..=1.0,
        0.0f32..5.0,
        0.0f32..4.0,
    )
        .prop_map(
            |(levels, window_radius, iterations, max_corners, min_distance, quality, fb, eig)| {
                TrackerConfig {
                    levels,
                    window_radius,
                    iterations,
                    max_corners,
                    min_distance,
                    quality,
                    max_forward_backward_px: fb,
                    stop_step_px: 0.01,
                    min_eigenvalue: eig,
                    max_match_std_px: 0.2,
                }
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn never_panics_and_writes_only_finite_points_inside(
        width in 1usize..90,
        height in 1usize..70,
        pad in 0usize..4,
        seed in any::<u64>(),
        smooth in any::<bool>(),
        same in any::<bool>(),
        short_data in 0usize..3,
        out_len in 0usize..48,
        spare in 0usize..3,
        config in any_config(),
    ) {
        let stride = width + pad;
        let len = (height - 1) * stride + width;
        // Random bytes, or a smooth texture moved a little: the second tracks for real.
        let tex = Texture::new(seed);
        let mut state = seed | 1;
        let mut make = |shift: f64| -> Vec<u8> {
            (0..len + 2)
                .map(|i| {
                    if smooth {
                        let (x, y) = ((i % stride) as f64, (i / stride) as f64);
                        tex.at(x - shift, y + 0.5 * shift).round().clamp(0.0, 255.0) as u8
                    } else {
                        state ^= state << 13;
                        state ^= state >> 7;
                        state ^= state << 17;
                        (state >> 24) as u8
                    }
                })
                .collect()
        };
        let da = make(0.0);
        let db = if same { da.clone() } else { make(1.7) };
        let cut = len + 2 - short_data.min(len + 2);
        let a = Plane { data: &da[..cut], width, height, stride, channels: 1 };
        let b = Plane { data: &db[..len], width, height, stride, channels: 1 };
        let need = workspace_len(width, height, &config).unwrap_or(64);
        let mut ws = vec![f32::NAN; need + spare];
        let sentinel = PointMatch { a: [-9.0; 2], b: [-9.0; 2] };
        let mut out = vec![sentinel; out_len + 2];
        let result = track(&a, &b, &config, &mut ws[..need.saturating_sub(spare % 2)], &mut out[..out_len]);
        prop_assert!(out[out_len..].iter().all(|m| *m == sentinel));
        match result {
            Ok(n) => {
                prop_assert!(n <= out_len && n <= config.max_corners);
                let (w, h) = ((width - 1) as f32, (height - 1) as f32);
                for m in &out[..n] {
                    prop_assert!(m.is_finite(), "{m:?}");
                    for p in [m.a, m.b] {
                        prop_assert!((0.0..=w).contains(&p[0]) && (0.0..=h).contains(&p[1]), "{m:?}");
                    }
                }
                prop_assert!(out[n..out_len].iter().all(|m| *m == sentinel));
            }
            Err(_) => prop_assert!(out.iter().all(|m| *m == sentinel)),
        }
    }
}
