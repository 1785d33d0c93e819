//! The sync estimator against a closed-form trajectory: a camera turning about one fixed axis
//! by `θ(t)`, whose orientation `exp(θ(t) [n]×)` needs no integrator, seen through a rolling
//! shutter whose true offset and readout differ from the declared ones. The matches are made
//! here by projecting points with that closed form, so nothing of the estimator's model (its
//! table, its integrator, its row timing) produces the expected values.

use gyrofuse_core::{
    CameraModel, DeviceToCamera, Frame, GyroHistory, GyroSample, HistoryConfig, Intrinsics,
    LensFacing, PointMatch, ReadoutDirection, RowInstant, SyncConfig, SyncError, SyncEstimator,
};
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

const W: u32 = 800;
const H: u32 = 600;
const ORIGIN_NS: i64 = 5_000_000_000;
const FRAME_NS: i64 = 33_333_333;
const DECLARED_SKEW_NS: i64 = 30_000_000;

/// Rotation angle about the axis, rad, and its rate, rad/s, at `t` s.
#[derive(Clone, Copy)]
enum Motion {
    Shake,
    Still,
    ConstantRate,
}

impl Motion {
    fn theta(self, t: f64) -> (f64, f64) {
        use std::f64::consts::TAU;
        match self {
            Motion::Shake => (
                0.012 * (TAU * 3.1 * t).sin() + 0.006 * (TAU * 7.3 * t + 1.0).sin(),
                0.012 * TAU * 3.1 * (TAU * 3.1 * t).cos()
                    + 0.006 * TAU * 7.3 * (TAU * 7.3 * t + 1.0).cos(),
            ),
            Motion::Still => (0.0, 0.0),
            Motion::ConstantRate => (0.3 * t, 0.3),
        }
    }
}

fn axis() -> Unit<Vector3<f64>> {
    Unit::new_normalize(Vector3::new(0.6, 1.0, 0.25))
}

fn camera(declared_offset_ns: i64) -> CameraModel {
    let k = Intrinsics { fx: 573.9, fy: 575.0, cx: 406.0, cy: 309.0, skew: 0.0 };
    let orientation = DeviceToCamera::SensorOrientation { degrees: 90, facing: LensFacing::Back };
    CameraModel::from_stream_intrinsics(
        W,
        H,
        k,
        orientation,
        declared_offset_ns,
        ReadoutDirection::TopToBottom,
        RowInstant::ExposureStart,
    )
    .unwrap()
}

/// Tiny deterministic generator for noise and outliers.
struct Lcg(u64);
impl Lcg {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.unit().max(1e-12), self.unit());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// The gyro at `rate_hz` on the gyro clock (camera time + `true_offset_ns`), device axes.
fn gyro(
    motion: Motion,
    cam: &CameraModel,
    rate_hz: f64,
    noise: f64,
    true_offset_ns: i64,
) -> Box<GyroHistory<4096>> {
    let mut h = Box::new(GyroHistory::new(HistoryConfig::default()).unwrap());
    let mut rng = Lcg(7);
    let period = (1e9 / rate_hz) as i64;
    let m = cam.device_to_camera();
    for i in 0..(1_000_000_000 / period) {
        let t_cam = ORIGIN_NS + i * period;
        let (_, rate) = motion.theta((t_cam - ORIGIN_NS) as f64 * 1e-9);
        let w_cam = axis().into_inner() * rate;
        let n = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * noise;
        let w_dev = m.transpose() * w_cam + n;
        h.push(GyroSample::new(t_cam + true_offset_ns, [w_dev.x, w_dev.y, w_dev.z])).unwrap();
    }
    h
}

/// Camera-to-world orientation at camera time `t_ns`.
fn orientation(motion: Motion, t_ns: f64) -> Rotation3<f64> {
    let (theta, _) = motion.theta((t_ns - ORIGIN_NS as f64) * 1e-9);
    Rotation3::from_axis_angle(&axis(), theta)
}

/// Matches of frame `n` → `n + 1` on a grid, with the true readout; `noise` px per coordinate
/// and every `outlier_every`-th match moved at random. The camera centre moves at `velocity`
/// (world, m/s) past points 1.5–6 m away.
fn matches(
    motion: Motion,
    n: i64,
    true_skew_ns: f64,
    noise: f64,
    outlier_every: usize,
    rng: &mut Lcg,
) -> (Frame, Frame, Vec<PointMatch>) {
    travelling_matches(motion, Vector3::zeros(), n, true_skew_ns, noise, outlier_every, rng)
}

fn travelling_matches(
    motion: Motion,
    velocity: Vector3<f64>,
    n: i64,
    true_skew_ns: f64,
    noise: f64,
    outlier_every: usize,
    rng: &mut Lcg,
) -> (Frame, Frame, Vec<PointMatch>) {
    let cam = camera(0);
    let k = cam.intrinsics().matrix();
    let k_inv = k.try_inverse().unwrap();
    let frame = |i: i64| Frame {
        number: i as u64,
        timestamp_ns: ORIGIN_NS + 200_000_000 + i * FRAME_NS,
        exposure_ns: 4_000_000,
        rolling_shutter_skew_ns: DECLARED_SKEW_NS,
    };
    let (a, b) = (frame(n), frame(n + 1));
    let row_time = |f: &Frame, y: f64| f.timestamp_ns as f64 + true_skew_ns * y / f64::from(H);
    let mut out = Vec::new();
    for gy in 0..12 {
        for gx in 0..16 {
            let (xa, ya) = (25.0 + gx as f64 * 50.0 + 3.0 * gy as f64, 20.0 + gy as f64 * 50.0);
            let centre = |t_ns: f64| velocity * ((t_ns - ORIGIN_NS as f64) * 1e-9);
            let ca = orientation(motion, row_time(&a, ya));
            let ray = k_inv * Vector3::new(xa, ya, 1.0);
            let depth = 1.5 + 4.5 * f64::from((gx * 7 + gy * 3) % 10) / 9.0;
            let world = centre(row_time(&a, ya)) + ca * ray * depth;
            // The row that sees it in b depends on when that row is read: fixed point.
            let mut yb = ya;
            let mut xb = xa;
            for _ in 0..8 {
                let t_b = row_time(&b, yb);
                let p = k * (orientation(motion, t_b).inverse() * (world - centre(t_b)));
                (xb, yb) = (p.x / p.z, p.y / p.z);
            }
            let mut m = PointMatch {
                a: [xa as f32, ya as f32],
                b: [(xb + noise * rng.normal()) as f32, (yb + noise * rng.normal()) as f32],
            };
            if outlier_every > 0 && out.len() % outlier_every == 0 {
                m.b = [(rng.unit() * 799.0) as f32, (rng.unit() * 599.0) as f32];
            }
            if (0.0..799.0).contains(&m.b[0]) && (0.0..599.0).contains(&m.b[1]) {
                out.push(m);
            }
        }
    }
    (a, b, out)
}

fn estimator(config: SyncConfig) -> Box<SyncEstimator<16, 256>> {
    Box::new(SyncEstimator::new(config).unwrap())
}

#[test]
fn a_shaking_camera_gives_the_true_offset_and_readout() {
    let (true_offset, true_skew) = (7_300_000i64, 27_000_000.0);
    let cam = camera(0);
    let history = gyro(Motion::Shake, &cam, 1000.0, 0.0, true_offset);
    let mut sync = estimator(SyncConfig::default());
    let mut rng = Lcg(3);
    for n in 0..11 {
        let (a, b, m) = matches(Motion::Shake, n, true_skew, 0.1, 0, &mut rng);
        sync.add_pair(&cam, &a, &b, &m).unwrap();
    }
    let e = sync.estimate(&history, &cam).unwrap();
    let offset_error = (e.gyro_time_offset_ns - true_offset).abs();
    assert!(offset_error < 30_000, "offset {} ns vs {true_offset}: {e:?}", e.gyro_time_offset_ns);
    assert!((e.readout_ns as f64 / true_skew - 1.0).abs() < 0.005, "readout {e:?}");
    assert!(e.offset_std_ns > 0.0 && e.offset_std_ns < 100_000.0, "{e:?}");
    assert_eq!(e.pairs_used, 11);
    assert!(e.inlier_fraction > 0.99 && e.inlier_rms_px < 0.2, "{e:?}");
}

#[test]
fn outliers_and_a_noisy_400_hz_gyro_still_give_the_offset() {
    let (true_offset, true_skew) = (-12_600_000i64, 33_000_000.0);
    let cam = camera(0);
    let history = gyro(Motion::Shake, &cam, 400.0, 0.004, true_offset);
    let mut sync = estimator(SyncConfig::default());
    let mut rng = Lcg(5);
    for n in 0..11 {
        let (a, b, m) = matches(Motion::Shake, n, true_skew, 0.2, 5, &mut rng);
        sync.add_pair(&cam, &a, &b, &m).unwrap();
    }
    let e = sync.estimate(&history, &cam).unwrap();
    assert!((e.gyro_time_offset_ns - true_offset).abs() < 300_000, "{e:?}");
    assert!((e.readout_ns as f64 / true_skew - 1.0).abs() < 0.02, "{e:?}");
    assert!(e.inlier_fraction > 0.7 && e.inlier_fraction < 0.9, "a fifth are outliers: {e:?}");
}

#[test]
fn a_travelling_camera_gives_the_offset_when_its_direction_is_estimated() {
    // A walk at 1 m/s, mostly sideways, past points 1.5–6 m away: parallax of 2–10 px per frame
    // against the 0.05–0.1 px that 1 ms of offset moves a point. The rotation-only model reads
    // the parallax as time; one direction of travel for the window takes it out.
    let (true_offset, true_skew) = (6_200_000i64, 28_000_000.0);
    let cam = camera(0);
    let history = gyro(Motion::Shake, &cam, 1000.0, 0.0, true_offset);
    let walk = Vector3::new(0.9, 0.1, 0.4);
    let fill = |sync: &mut SyncEstimator<16, 256>| {
        let mut rng = Lcg(23);
        for n in 0..11 {
            let (a, b, m) = travelling_matches(Motion::Shake, walk, n, true_skew, 0.1, 0, &mut rng);
            sync.add_pair(&cam, &a, &b, &m).unwrap();
        }
    };
    let translating = SyncConfig { estimate_translation: true, ..SyncConfig::default() };
    let mut sync = estimator(translating);
    fill(&mut sync);
    let e = sync.estimate(&history, &cam).unwrap();
    // Noiseless matches give it to 0.1 µs; the 0.1 px noise, measured across the lines only,
    // leaves tens of µs, which the deviation must own.
    let error = (e.gyro_time_offset_ns - true_offset).abs() as f64;
    assert!(error < 100_000.0 && error < 4.0 * e.offset_std_ns, "{e:?}");
    assert!((e.readout_ns as f64 / true_skew - 1.0).abs() < 0.01, "{e:?}");
    assert!(e.inlier_rms_px < 0.2, "the parallax is along the lines: {e:?}");
    // The same matches under the rotation-only model: refused or off by far more.
    let mut rotation_only = estimator(SyncConfig::default());
    fill(&mut rotation_only);
    let r = rotation_only.estimate(&history, &cam);
    let off = |e: &gyrofuse_core::SyncEstimate| (e.gyro_time_offset_ns - true_offset).abs();
    assert!(
        matches!(r, Err(SyncError::Uncertain { .. })) || r.as_ref().is_ok_and(|e| off(e) > 500_000),
        "{r:?}"
    );
}

#[test]
fn a_declared_offset_is_the_centre_of_the_search() {
    // True 40 ms, declared 35 ms: the correction is 5 ms, found although 40 ms is near the edge
    // of a ±50 ms search around zero.
    let true_offset = 40_000_000i64;
    let cam = camera(35_000_000);
    let history = gyro(Motion::Shake, &cam, 1000.0, 0.0, true_offset);
    let mut sync = estimator(SyncConfig::default());
    let mut rng = Lcg(9);
    for n in 0..8 {
        let (a, b, m) = matches(Motion::Shake, n, 30_000_000.0, 0.1, 0, &mut rng);
        sync.add_pair(&cam, &a, &b, &m).unwrap();
    }
    let e = sync.estimate(&history, &cam).unwrap();
    assert!((e.gyro_time_offset_ns - true_offset).abs() < 50_000, "{e:?}");
}

#[test]
fn a_camera_at_rest_or_turning_steadily_is_refused() {
    // A noiseless still gyro makes the cost exactly flat (its grid minimum is the range's edge).
    for (motion, noise) in
        [(Motion::Still, 0.0), (Motion::Still, 0.003), (Motion::ConstantRate, 0.003)]
    {
        let cam = camera(0);
        let history = gyro(motion, &cam, 1000.0, noise, 4_000_000);
        let mut sync = estimator(SyncConfig::default());
        let mut rng = Lcg(11);
        for n in 0..11 {
            let (a, b, m) = matches(motion, n, 30_000_000.0, 0.1, 0, &mut rng);
            sync.add_pair(&cam, &a, &b, &m).unwrap();
        }
        // A still camera's cost is flat: wherever the grid's minimum falls, the reason given is
        // the motion.
        match (motion, sync.estimate(&history, &cam)) {
            (Motion::Still, Err(SyncError::MotionTooWeak { .. })) => {}
            (
                Motion::ConstantRate,
                Err(SyncError::MotionTooWeak { .. } | SyncError::Uncertain { .. }),
            ) => {}
            (_, other) => panic!(
                "{}: {other:?}",
                if matches!(motion, Motion::Still) { "still" } else { "steady" }
            ),
        }
    }
}

#[test]
fn a_narrow_search_spans_the_declared_first_row_offset_either_side() {
    // A ±5 ms search with a 30 ms readout: the search is on the centre row's time, which the
    // declared offset puts 15 ms after the first row's, so it must be centred there. A true
    // correction of +2 ms is found; one of +8 ms, beyond the range, is refused, never reported.
    let narrow = SyncConfig { search_range_ns: 5_000_000, ..SyncConfig::default() };
    for (true_offset, found) in [(2_000_000i64, true), (-2_000_000, true), (8_000_000, false)] {
        let cam = camera(0);
        let history = gyro(Motion::Shake, &cam, 1000.0, 0.0, true_offset);
        let mut sync = estimator(narrow);
        let mut rng = Lcg(17);
        for n in 0..11 {
            let (a, b, m) = matches(Motion::Shake, n, 30_000_000.0, 0.1, 0, &mut rng);
            sync.add_pair(&cam, &a, &b, &m).unwrap();
        }
        match (found, sync.estimate(&history, &cam)) {
            (true, Ok(e)) => {
                assert!((e.gyro_time_offset_ns - true_offset).abs() < 50_000, "{e:?}")
            }
            (false, Err(SyncError::AtSearchEdge { .. } | SyncError::Uncertain { .. })) => {}
            (_, other) => panic!("true offset {true_offset} ns: {other:?}"),
        }
    }
}

#[test]
fn an_offset_beyond_the_range_is_refused_at_the_edge_not_guessed() {
    let cam = camera(0);
    let history = gyro(Motion::Shake, &cam, 1000.0, 0.0, 80_000_000);
    let mut sync = estimator(SyncConfig { search_range_ns: 30_000_000, ..SyncConfig::default() });
    let mut rng = Lcg(13);
    for n in 0..11 {
        let (a, b, m) = matches(Motion::Shake, n, 30_000_000.0, 0.1, 0, &mut rng);
        sync.add_pair(&cam, &a, &b, &m).unwrap();
    }
    let e = sync.estimate(&history, &cam);
    assert!(
        matches!(e, Err(SyncError::AtSearchEdge { .. } | SyncError::Uncertain { .. })),
        "{e:?}"
    );
}

#[test]
fn bad_pairs_are_typed_errors_and_the_window_slides() {
    let cam = camera(0);
    let mut sync = Box::new(SyncEstimator::<3, 8>::new(SyncConfig::default()).unwrap());
    let mut rng = Lcg(1);
    let (a, b, m) = matches(Motion::Shake, 0, 30e6, 0.0, 0, &mut rng);
    assert_eq!(sync.add_pair(&cam, &b, &a, &m), Err(SyncError::FramesOutOfOrder));
    let nan = [PointMatch { a: [f32::NAN, 1.0], b: [1.0, 1.0] }];
    assert_eq!(sync.add_pair(&cam, &a, &b, &nan), Err(SyncError::NoUsableMatches));
    let bad = Frame { exposure_ns: -1, ..a };
    assert!(matches!(sync.add_pair(&cam, &bad, &b, &m), Err(SyncError::FrameA(_))));
    let added = sync.add_pair(&cam, &a, &b, &m).unwrap();
    assert_eq!((added.kept, added.dropped, added.evicted), (8, m.len() - 8, false));
    for _ in 0..2 {
        assert!(!sync.add_pair(&cam, &a, &b, &m).unwrap().evicted);
    }
    assert!(sync.add_pair(&cam, &a, &b, &m).unwrap().evicted, "the fourth pushes the first out");
    assert_eq!(sync.len(), 3);
    // No gyro at all: every pair is uncovered.
    let empty = GyroHistory::<16>::new(HistoryConfig::default()).unwrap();
    assert_eq!(sync.estimate(&empty, &cam), Err(SyncError::TooFewPairs { have: 0, need: 3 }));
}

#[test]
fn the_estimate_applies_to_the_camera_and_frames() {
    let (true_offset, true_skew) = (-3_100_000i64, 31_500_000.0);
    let cam = camera(0);
    let history = gyro(Motion::Shake, &cam, 1000.0, 0.0, true_offset);
    let mut sync = estimator(SyncConfig::default());
    let mut rng = Lcg(17);
    let mut pairs = Vec::new();
    for n in 0..6 {
        let p = matches(Motion::Shake, n, true_skew, 0.05, 0, &mut rng);
        sync.add_pair(&cam, &p.0, &p.1, &p.2).unwrap();
        pairs.push(p);
    }
    let e = sync.estimate(&history, &cam).unwrap();
    let synced = e.camera(&cam);
    assert_eq!(synced.gyro_time_offset_ns(), e.gyro_time_offset_ns);
    let (a, b, m) = &pairs[2];
    // The synced gyro's homography carries the matches to within the noise; the declared one not.
    let error = |camera: &CameraModel, fa: &Frame, fb: &Frame| {
        let engine_h = gyrofuse_core::PatchHomographies::compute(
            &*history,
            camera,
            gyrofuse_core::Integrator::default(),
            gyrofuse_core::PatchLayout::new(40, gyrofuse_core::PatchAnchor::BandCenter).unwrap(),
            fa,
            fb,
        )
        .unwrap();
        let mut sum = 0.0;
        for p in m {
            let band = ((p.a[1] as f64 / f64::from(H)) * 40.0).floor().clamp(0.0, 39.0) as usize;
            let h = Matrix3::from_row_slice(&engine_h.homography(band).unwrap());
            let q = h * Vector3::new(p.a[0] as f64, p.a[1] as f64, 1.0);
            sum +=
                ((q.x / q.z - p.b[0] as f64).powi(2) + (q.y / q.z - p.b[1] as f64).powi(2)).sqrt();
        }
        sum / m.len() as f64
    };
    let before = error(&cam, a, b);
    let after = error(&synced, &e.frame(a), &e.frame(b));
    assert!(after < 0.5 * before, "before {before:.3} px, after {after:.3} px");
}
