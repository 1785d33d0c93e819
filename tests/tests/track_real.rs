//! The point tracker on the real Mi CC9 Pro frames: enough matches, on every row band, that
//! agree with the motion the gyro says the camera made.
//!
//! The reference motion is the core's gyro field of the pair (default settings: SLERP between
//! 14 row patches, the shipped camera profile), looked up at each corner, which sits on a pixel
//! centre of frame a. It holds only the camera's rotation, with the profile's time offset:
//! scene parallax, the hand's translation and any error in that offset make real points
//! differ from it, so the bounds below are about whether the tracker follows the scene, not
//! about its sub-pixel precision (core/tests/track.rs measures that against exact truth).

use gyrofuse_core::{
    FieldSettings, HistoryConfig, Plane, PointMatch, TrackerConfig, track, workspace_len,
};
use gyrofuse_io::replay::Replay;
use gyrofuse_tests::{cc9_profile, frame_rgb, hal_dump};

/// BT.601 luma of an RGB8 frame.
fn luma(rgb: &[u8]) -> Vec<u8> {
    rgb.chunks_exact(3)
        .map(|p| {
            let (r, g, b) = (u32::from(p[0]), u32::from(p[1]), u32::from(p[2]));
            ((77 * r + 150 * g + 29 * b + 128) >> 8) as u8
        })
        .collect()
}

/// A half-size plane by 2×2 means: half-size pixel `i` covers full-size pixels `2i, 2i + 1`,
/// centred at `2i + ½`, which is what [`PointMatch::scaled`] assumes.
fn half(full: &[u8], w: usize, h: usize) -> Vec<u8> {
    let (hw, hh) = (w / 2, h / 2);
    let mut out = Vec::with_capacity(hw * hh);
    for y in 0..hh {
        for x in 0..hw {
            let at = |dx: usize, dy: usize| u32::from(full[(2 * y + dy) * w + 2 * x + dx]);
            out.push(((at(0, 0) + at(1, 0) + at(0, 1) + at(1, 1) + 2) / 4) as u8);
        }
    }
    out
}

fn track_pair(a: &[u8], b: &[u8], w: usize, h: usize, config: &TrackerConfig) -> Vec<PointMatch> {
    let plane = |data| Plane { data, width: w, height: h, stride: w, channels: 1 };
    let mut ws = vec![0.0f32; workspace_len(w, h, config).unwrap()];
    let mut out = vec![PointMatch::default(); config.max_corners];
    let n = track(&plane(a), &plane(b), config, &mut ws, &mut out).unwrap();
    out.truncate(n);
    out
}

/// Each match's distance (px) from where the gyro field moves its point of frame a.
fn residuals(matches: &[PointMatch], field: &[f32], w: usize) -> Vec<f32> {
    matches
        .iter()
        .map(|m| {
            let (x, y) = (m.a[0].round() as usize, m.a[1].round() as usize);
            let (u, v) = (field[2 * (y * w + x)], field[2 * (y * w + x) + 1]);
            (m.b[0] - m.a[0] - u).hypot(m.b[1] - m.a[1] - v)
        })
        .collect()
}

/// Bilinear sample of a luma plane at (x, y), `None` outside its pixel centres.
fn sample(img: &[u8], w: usize, h: usize, x: f64, y: f64) -> Option<f64> {
    if !(x >= 0.0 && y >= 0.0 && x < (w - 1) as f64 && y < (h - 1) as f64) {
        return None;
    }
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let at = |dx: usize, dy: usize| f64::from(img[(y0 + dy) * w + x0 + dx]);
    Some(
        (1.0 - fy) * ((1.0 - fx) * at(0, 0) + fx * at(1, 0))
            + fy * ((1.0 - fx) * at(0, 1) + fx * at(1, 1)),
    )
}

/// Mean absolute difference (levels) between the 9×9 window of `a` around `p` and that of `b`
/// around `q`; `None` if a window leaves its image.
fn window_difference(
    a: &[u8],
    b: &[u8],
    w: usize,
    h: usize,
    p: [f64; 2],
    q: [f64; 2],
) -> Option<f64> {
    let mut sum = 0.0;
    for dy in -4..=4 {
        for dx in -4..=4 {
            let (dx, dy) = (f64::from(dx), f64::from(dy));
            let va = sample(a, w, h, p[0] + dx, p[1] + dy)?;
            let vb = sample(b, w, h, q[0] + dx, q[1] + dy)?;
            sum += (va - vb).abs();
        }
    }
    Some(sum / 81.0)
}

fn median(v: &[f32]) -> f32 {
    let mut s = v.to_vec();
    s.sort_by(f32::total_cmp);
    s[s.len() / 2]
}

/// Where the gyro field moves a match's point of frame a (px, frame b).
fn gyro_landing(m: &PointMatch, field: &[f32], w: usize) -> [f64; 2] {
    let (x, y) = (m.a[0].round() as usize, m.a[1].round() as usize);
    let i = 2 * (y * w + x);
    [f64::from(m.a[0] + field[i]), f64::from(m.a[1] + field[i + 1])]
}

/// Matches whose 9×9 window in b is at least as close photometrically to a's as the window at
/// the gyro's landing point, of those where both windows fit.
fn photometric_wins(
    matches: &[PointMatch],
    field: &[f32],
    a: &[u8],
    b: &[u8],
    w: usize,
    h: usize,
) -> (usize, usize) {
    let (mut wins, mut compared) = (0, 0);
    for m in matches {
        let pa = m.a.map(f64::from);
        let (Some(tracked), Some(gyro)) = (
            window_difference(a, b, w, h, pa, m.b.map(f64::from)),
            window_difference(a, b, w, h, pa, gyro_landing(m, field, w)),
        ) else {
            continue;
        };
        compared += 1;
        wins += usize::from(tracked <= gyro);
    }
    (wins, compared)
}

#[test]
fn tracks_of_real_frames_cover_the_rows_and_follow_the_scene() {
    // Pairs 100..=109: a car driving down a street, the camera shaken by 2–11 px a frame; the
    // bottom fifth of each frame is the car's dashboard, nearly flat and fixed to the camera.
    let dump = hal_dump();
    let mut replay =
        Replay::new(&dump.gyro, &dump.frames, cc9_profile(), HistoryConfig::default()).unwrap();
    let config = TrackerConfig::default();
    for a in 100..=109u64 {
        let ((w, h, rgb_a), (_, _, rgb_b)) = (frame_rgb(a), frame_rgb(a + 1));
        let (la, lb) = (luma(&rgb_a), luma(&rgb_b));
        let field = replay.forward_field(a, &FieldSettings::default(), (w, h)).unwrap();
        let m = track_pair(&la, &lb, w, h, &config);
        let e = residuals(&m, &field, w);
        let gyro_motion: Vec<f32> = m
            .iter()
            .map(|p| gyro_landing(p, &field, w))
            .zip(&m)
            .map(|(g, p)| (g[0] - f64::from(p.a[0])).hypot(g[1] - f64::from(p.a[1])) as f32)
            .collect();
        let mut bands = [0usize; 10];
        for p in &m {
            bands[(p.a[1] as usize * 10 / h).min(9)] += 1;
        }
        let (wins, compared) = photometric_wins(&m, &field, &la, &lb, w, h);
        let (res, motion) = (median(&e), median(&gyro_motion));
        eprintln!(
            "pair {a}: {} matches, per 60-row band {bands:?}; residual to the gyro field: median \
             {res:.2} px (gyro motion {motion:.2} px); photometrically at least as good as the \
             gyro's point: {wins} of {compared}",
            m.len()
        );
        // Measured over these pairs: 264–284 matches of the 300 asked.
        assert!(m.len() >= 200, "pair {a}: {} matches", m.len());
        // Every band of the street keeps points (measured ≥ 33 in bands 1–6, ≥ 10 in the
        // sky's band 0); bands 8–9 are the dashboard and rightly have few or none.
        assert!(bands[1..=6].iter().all(|&n| n >= 20) && bands[0] >= 5, "pair {a}: {bands:?}");
        // The tracker follows the scene: its window matches frame a at least as well as the
        // window where the gyro puts the point, for 96–100 % of the matches measured.
        assert!(wins * 10 >= compared * 9, "pair {a}: {wins} of {compared}");
        // And it agrees with the gyro up to what a rotation-only field cannot hold: the car's
        // forward motion gives the buildings a few px of parallax a frame, vehicles move on
        // their own. Measured median residual 1.7–2.4 px; bound 3 px. Where the shake is large
        // (gyro motion above 5 px: pairs 102, 103, 107, 108, 109) the residual is 0.16–0.32 of
        // the motion; bound 0.45.
        assert!(res < 3.0, "pair {a}: median residual {res} px");
        if motion > 5.0 {
            assert!(res < 0.45 * motion, "pair {a}: residual {res} px of {motion} px motion");
        }
    }
}

#[test]
fn half_size_frames_track_into_stream_pixels() {
    // Tracking 400×300 luma and scaling the matches by PointMatch::scaled(2) lands them in the
    // 800×600 stream's pixels, where the gyro field is. Measured on pairs 100, 103, 108: 133–140
    // matches, median residual 2.4–3.1 px (each half-size window spans twice the scene, so
    // parallax mixes more), photometric wins on 93–100 %.
    let dump = hal_dump();
    let mut replay =
        Replay::new(&dump.gyro, &dump.frames, cc9_profile(), HistoryConfig::default()).unwrap();
    let config = TrackerConfig::default();
    for a in [100u64, 103, 108] {
        let ((w, h, rgb_a), (_, _, rgb_b)) = (frame_rgb(a), frame_rgb(a + 1));
        let (la, lb) = (luma(&rgb_a), luma(&rgb_b));
        let field = replay.forward_field(a, &FieldSettings::default(), (w, h)).unwrap();
        let m: Vec<PointMatch> =
            track_pair(&half(&la, w, h), &half(&lb, w, h), w / 2, h / 2, &config)
                .iter()
                .map(|p| p.scaled(2.0))
                .collect();
        let res = median(&residuals(&m, &field, w));
        let (wins, compared) = photometric_wins(&m, &field, &la, &lb, w, h);
        eprintln!(
            "pair {a} at half size: {} matches, median residual {res:.2} px, photometric {wins} of {compared}",
            m.len()
        );
        assert!(m.len() >= 100, "pair {a}: {} matches", m.len());
        assert!(res < 4.0, "pair {a}: median residual {res} px");
        assert!(wins * 10 >= compared * 8, "pair {a}: {wins} of {compared}");
    }
}
