//! `sync`: arbitrary gyro samples, frame pairs and point matches (any f32, NaN and infinities
//! too) into a small [`SyncEstimator`], then an estimate. Nothing may panic or run unbounded;
//! an estimate that is given is finite, inside the search range and the readout bounds, and
//! counts no more pairs and points than were held.

use gyrofuse_core::{
    CameraModel, DeviceToCamera, GyroHistory, GyroSample, HistoryConfig, Intrinsics, LensFacing,
    PointMatch, ReadoutDirection, RowInstant, SyncConfig, SyncEstimator,
};

use crate::ingest::{FrameSpec, Input};

/// Pairs and matches per pair the estimator under test holds.
const PAIRS: usize = 4;
const POINTS: usize = 24;

fn config(flags: u8, more: u8) -> SyncConfig {
    let range_ns = [0, 5_000_000, 20_000_000, 50_000_000][usize::from(flags & 3)];
    let step_ns = [1_000_000, 500_000, 3_000_000, 50_000][usize::from((flags >> 2) & 3)];
    SyncConfig {
        search_range_ns: range_ns,
        search_step_ns: step_ns,
        estimate_readout: flags & 0x10 != 0,
        estimate_bias: flags & 0x20 != 0,
        // The direction of travel too with the bias's bit and `more`'s lowest.
        estimate_translation: flags & 0x20 != 0 && more & 1 != 0,
        robust_scale_px: [1.0, 0.25, 4.0, 1e-3][usize::from((flags >> 6) & 3)],
        min_pairs: 2 + usize::from(more & 3),
        min_points: usize::from(more >> 2),
        readout_start_ns: (more & 0x80 != 0).then_some(30_000_000),
        ..SyncConfig::default()
    }
}

/// The `sync` entry. Layout: config flags (two bytes), camera flags, declared offset (i16 ×
/// 10 µs), a sample count byte and the samples (a step byte mode as `ingest`, three i16 mrad/s
/// rates or raw f64 bits), then pairs until the input ends: two frame specs, a match count
/// byte and the matches (four i16 in 1/16 px, or four raw f32 bits).
pub fn fuzz_sync(data: &[u8]) {
    let mut input = Input(data);
    let config = config(input.u8(), input.u8());
    let camera_flags = input.u8();
    let declared_ns = i64::from(input.i16()) * 10_000;
    let orientation = DeviceToCamera::SensorOrientation {
        degrees: 90 * u32::from(camera_flags & 3),
        facing: if camera_flags & 4 != 0 { LensFacing::Front } else { LensFacing::Back },
    };
    let direction = if camera_flags & 8 != 0 {
        ReadoutDirection::BottomToTop
    } else {
        ReadoutDirection::TopToBottom
    };
    let instant =
        if camera_flags & 16 != 0 { RowInstant::MidExposure } else { RowInstant::ExposureStart };
    let k = Intrinsics { fx: 28.7, fy: 28.75, cx: 15.5, cy: 11.5, skew: 0.0 };
    let camera = CameraModel::from_stream_intrinsics(
        32,
        24,
        k,
        orientation,
        declared_ns,
        direction,
        instant,
    )
    .expect("a valid 32x24 camera");

    let mut history = Box::new(GyroHistory::<256>::new(HistoryConfig::default()).unwrap());
    let mut t = 1_000_000_000i64;
    for _ in 0..input.u8() {
        let mode = input.u8();
        t = match mode & 3 {
            0 => input.i64(),
            _ => t.wrapping_add(i64::from(input.i16().unsigned_abs()) * 100),
        };
        let rate = if mode & 4 != 0 {
            [input.f64(), input.f64(), input.f64()]
        } else {
            [0; 3].map(|_| f64::from(input.i16()) / 1000.0)
        };
        let _ = history.push(GyroSample::new(t, rate));
    }

    // A configuration can be refused (too fine a grid); then there is nothing more to run.
    let Ok(sync) = SyncEstimator::<PAIRS, POINTS>::new(config) else { return };
    let mut sync = Box::new(sync);
    let base = history.oldest().map_or(0, |s| s.t_ns);
    let mut held_points = [0usize; 64];
    let mut pairs = 0usize;
    while !input.is_empty() && pairs < 64 {
        let (a, b) = (FrameSpec::read(&mut input), FrameSpec::read(&mut input));
        let count = usize::from(input.u8() % 64);
        let raw = count % 2 == 1;
        let matches: Vec<PointMatch> = (0..count)
            .map(|_| {
                let mut v = [0f32; 4];
                for x in &mut v {
                    *x = if raw {
                        f32::from_le_bytes(input.bytes())
                    } else {
                        f32::from(input.i16()) / 16.0
                    };
                }
                PointMatch { a: [v[0], v[1]], b: [v[2], v[3]] }
            })
            .collect();
        if let Ok(added) = sync.add_pair(&camera, &a.frame(1, base), &b.frame(2, base), &matches) {
            assert!(added.kept <= POINTS && added.kept > 0 && added.kept + added.dropped == count);
            held_points[pairs % 64] = added.kept;
            pairs += 1;
        }
    }
    assert!(sync.len() <= PAIRS);
    let most_points: usize = held_points.iter().copied().max().unwrap_or(0) * PAIRS;
    if let Ok(e) = sync.estimate(&*history, &camera) {
        assert!(e.pairs_used + e.pairs_uncovered <= sync.len(), "{e:?}");
        assert!(e.pairs_used >= config.min_pairs && e.points_used <= most_points, "{e:?}");
        assert!(e.offset_std_ns.is_finite() && e.offset_std_ns >= 0.0, "{e:?}");
        assert!(e.readout_std_ns.is_finite() && e.readout_std_ns >= 0.0, "{e:?}");
        assert!(e.gyro_bias_rad_s.iter().all(|b| b.is_finite()), "{e:?}");
        let correction = e.gyro_time_offset_ns.saturating_sub(declared_ns);
        assert!(correction.abs() <= config.search_range_ns, "{e:?}");
        assert!(e.readout_ns >= 0, "{e:?}");
        assert!((0.0..=1.0).contains(&e.inlier_fraction), "{e:?}");
    }
}
