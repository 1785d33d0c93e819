//! The on-line sync of the C API gives the host tool's estimate.
//!
//! The real recording (`../shared/data/xiaomi-cc9-20200109`, or `$GYROFUSE_DATA`) goes through
//! the C functions as a HAL would feed them: an engine made with
//! `gyrofuse_engine_new_with_sync` (default sync settings), its gyro samples pushed, frames
//! 99..=150 pushed, the half-size BT.601 luma of each pair 99→100 … 149→150
//! (`gyrofuse_io::sync::Luma::from_rgb(..).half()`) given to `gyrofuse_engine_sync_add_luma`,
//! then `gyrofuse_engine_sync_estimate`. The reference is the host pipeline,
//! `gyrofuse_io::sync::sync_recording(.., (99, 149), &TrackerConfig::default(),
//! SyncConfig::default())`, on the same log. Tolerance: none. Both hold the same estimator
//! type, tracker and configuration, so the same offset and readout to the ns, the same
//! statistics to the bit, or the same refusal (its `gyrofuse_result`).
//!
//! Two things are made equal on purpose, and said here: the C API takes rates as float32, so
//! the log's rates are rounded to float32 before the host pipeline gets them too; and the
//! engine is given the gyro samples the host's replay holds when it estimates (its history is
//! fed up to 200 ms past the last pair, `Replay::prepare_pair`), so that both histories hold
//! the same samples, the first pairs' included.
//!
//! A second case on synthetic data, where the estimator is not refused: matches made from a
//! known rotation, offset and readout with the core's own projection, given to
//! `gyrofuse_engine_sync_add_matches`, against `StandardSyncEstimator` fed the same matches
//! directly; and the estimate must find the offset it was made with.
#![allow(unsafe_code)] // Reason: calls the C API, whose functions are `unsafe extern "C"`.

use std::path::{Path, PathBuf};

use gyrofuse::capi::*;
use gyrofuse::gyrofuse_result::{self, *};
use gyrofuse::{
    gyrofuse_config, gyrofuse_point_match, gyrofuse_sync_config, gyrofuse_sync_estimate,
};
use gyrofuse_core::{
    CameraModel, DeviceToCamera, Frame, GyroHistory, GyroSample, HistoryConfig, Intrinsics,
    LensFacing, PointMatch, ReadoutDirection, RowInstant, SyncConfig, SyncError, SyncEstimate,
    TrackerConfig,
};
use gyrofuse_io::sync::Luma;

const FIRST_PAIR: u64 = 99;
const LAST_PAIR: u64 = 149;
/// `Replay`'s look-ahead (model/io/src/replay.rs `LOOKAHEAD_NS`).
const LOOKAHEAD_NS: i64 = 200_000_000;

fn data_dir() -> PathBuf {
    std::env::var_os("GYROFUSE_DATA").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/xiaomi-cc9-20200109"),
        PathBuf::from,
    )
}

/// The engine configuration of `camera` (stream intrinsics, back camera at `degrees`).
fn engine_config(camera: &CameraModel, degrees: u32, readout_ns: i64) -> gyrofuse_config {
    let k = camera.intrinsics();
    gyrofuse_config {
        stream_width: camera.width(),
        stream_height: camera.height(),
        intrinsics_at_stream_size: 1,
        stream_intrinsics: [k.fx, k.fy, k.cx, k.cy, k.skew],
        sensor_orientation: degrees,
        readout_ns,
        gyro_time_offset_ns: camera.gyro_time_offset_ns(),
        ..gyrofuse_config::DEFAULT
    }
}

/// An engine with default sync, or with the translating model too.
fn new_engine(config: &gyrofuse_config, translation: bool) -> *mut gyrofuse_engine {
    let sync = gyrofuse_sync_config {
        estimate_translation: u32::from(translation),
        ..gyrofuse_sync_config_default()
    };
    let mut e = std::ptr::null_mut();
    // SAFETY: valid pointers.
    assert_eq!(unsafe { gyrofuse_engine_new_with_sync(config, &sync, &mut e) }, GYROFUSE_OK);
    e
}

/// Pushes `samples` in chunks that fit the sensor queue, draining it between chunks.
fn push_gyro(e: *mut gyrofuse_engine, samples: &[GyroSample]) {
    for chunk in samples.chunks(1000) {
        let t: Vec<i64> = chunk.iter().map(|s| s.t_ns).collect();
        let r: Vec<f32> = chunk.iter().flat_map(|s| s.rate.map(|v| v as f32)).collect();
        // SAFETY: `t` holds `chunk.len()` times and `r` three rates each.
        let code = unsafe { gyrofuse_engine_push_gyro(e, t.as_ptr(), r.as_ptr(), t.len()) };
        assert!(code == GYROFUSE_OK, "push: {code:?}");
        let mut s = gyrofuse::gyrofuse_stats::default();
        // SAFETY: valid pointers; this drains the queue.
        assert_eq!(unsafe { gyrofuse_engine_stats(e, &mut s) }, GYROFUSE_OK);
    }
}

fn push_frame(e: *mut gyrofuse_engine, f: &Frame) {
    // SAFETY: a live engine.
    let code = unsafe {
        gyrofuse_engine_push_frame(
            e,
            f.number as i64,
            f.timestamp_ns,
            f.exposure_ns,
            f.rolling_shutter_skew_ns,
        )
    };
    assert_eq!(code, GYROFUSE_OK, "frame {}", f.number);
}

/// The estimate through C, or its refusal.
fn estimate(e: *mut gyrofuse_engine) -> Result<gyrofuse_sync_estimate, gyrofuse_result> {
    let mut out = gyrofuse_sync_estimate::default();
    // SAFETY: valid pointers.
    match unsafe { gyrofuse_engine_sync_estimate(e, &mut out) } {
        GYROFUSE_OK => Ok(out),
        code => Err(code),
    }
}

/// C's answer against the host's: the same numbers to the bit, or the same refusal.
fn same(c: Result<gyrofuse_sync_estimate, gyrofuse_result>, host: Result<SyncEstimate, SyncError>) {
    match (c, host) {
        (Ok(c), Ok(h)) => assert_eq!(c, gyrofuse_sync_estimate::from(h), "C {c:?}\nhost {h:?}"),
        (Err(code), Err(e)) => {
            assert_eq!(code, gyrofuse_result::from(e), "host refused with {e}");
        }
        (c, h) => panic!("C gave {c:?}, the host {h:?}"),
    }
}

/// Runs `f` on a thread with a 64 MiB stack: the estimator (330 KiB) and the core history
/// (256 KiB) are built by value, several copies deep in a debug build.
fn big_stack(f: impl FnOnce() + Send + 'static) {
    std::thread::Builder::new().stack_size(64 << 20).spawn(f).unwrap().join().unwrap();
}

#[test]
fn the_c_path_gives_the_host_estimate_on_the_real_recording() {
    big_stack(|| real_recording(false));
}

/// The translating model: the car drives forward, and with its direction estimated the
/// recording gets an estimate (the rotation-only model refuses it), the same through C.
#[test]
fn the_c_path_gives_the_host_estimate_with_the_translating_model() {
    big_stack(|| real_recording(true));
}

fn real_recording(translation: bool) {
    let dir = data_dir();
    let log = dir.join("gyro_dump.txt");
    assert!(log.exists(), "{} is missing (set GYROFUSE_DATA)", log.display());
    let camera_file =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../model/cameras/xiaomi-mi-cc9-pro.toml");
    let (mut loaded, profile) = gyrofuse_io::input::load(&log, None, Some(&camera_file)).unwrap();
    for s in &mut loaded.log.gyro {
        s.rate = s.rate.map(|v| f64::from(v as f32));
    }
    let frames = gyrofuse_io::image::frame_files(&dir.join("frames")).unwrap();

    let host = gyrofuse_io::sync::sync_recording(
        &loaded,
        &profile,
        &frames,
        (FIRST_PAIR, LAST_PAIR),
        &TrackerConfig::default(),
        SyncConfig { estimate_translation: translation, ..SyncConfig::default() },
    )
    .unwrap();
    if translation {
        assert!(host.estimate.is_ok(), "the translating model estimates: {:?}", host.estimate);
    }

    let camera = profile.camera;
    let e = new_engine(&engine_config(&camera, 90, profile.readout_ns), translation);
    let replay = gyrofuse_io::replay::Replay::new(
        &loaded.log.gyro,
        &loaded.frames,
        profile.clone(),
        HistoryConfig::default(),
    )
    .unwrap();
    let frame = |n: u64| replay.frame(n).unwrap();
    // What the replay's history holds at the estimate: every sample up to the first one past
    // the last pair's end plus the look-ahead.
    let last = frame(LAST_PAIR + 1);
    let target = last.timestamp_ns + last.rolling_shutter_skew_ns + last.exposure_ns + LOOKAHEAD_NS;
    let until = loaded.log.gyro.iter().position(|s| s.t_ns > target).unwrap();
    push_gyro(e, &loaded.log.gyro[..=until]);
    for n in FIRST_PAIR..=LAST_PAIR + 1 {
        push_frame(e, &frame(n));
    }

    let luma = |n: u64| {
        let (w, h, rgb) = gyrofuse_io::image::read_rgb8(&frames[&n]).unwrap();
        Luma::from_rgb(&rgb, w, h).half()
    };
    let mut a = luma(FIRST_PAIR);
    let mut refused_pairs = 0;
    for n in FIRST_PAIR..=LAST_PAIR {
        let b = luma(n + 1);
        // SAFETY: both planes hold width × height bytes, rows packed.
        let code = unsafe {
            gyrofuse_engine_sync_add_luma(
                e,
                n as i64,
                n as i64 + 1,
                a.data.as_ptr(),
                a.data.len(),
                b.data.as_ptr(),
                b.data.len(),
                a.width as u32,
                a.height as u32,
                a.width,
                2.0,
            )
        };
        match code {
            GYROFUSE_OK => {}
            GYROFUSE_SYNC_NO_USABLE_MATCHES => refused_pairs += 1,
            other => panic!("pair {n}: {other:?}"),
        }
        a = b;
    }
    let host_refused = host.pairs.iter().filter(|p| p.kept == 0).count();
    assert_eq!(refused_pairs, host_refused, "pairs without usable matches");

    let started = std::time::Instant::now();
    let c = estimate(e);
    // Printed, not asserted: the cost of one estimate of 51 pairs (docs/c-api.md quotes it).
    eprintln!("gyrofuse_engine_sync_estimate took {:?}", started.elapsed());
    eprintln!(
        "real recording, pairs {FIRST_PAIR}..={LAST_PAIR}: C {c:?}\nhost {:?} (declared offset {} ns, readout {} ns)",
        host.estimate, host.declared_offset_ns, host.declared_readout_ns
    );
    same(c, host.estimate);
    // SAFETY: a live engine, freed once.
    assert_eq!(unsafe { gyrofuse_engine_free(e) }, GYROFUSE_OK);
}

/// A camera turning back and forth about two axes (a hand's swing: the angular acceleration
/// that makes the offset observable), sampled at 400 Hz.
fn swinging_gyro(until_ns: i64) -> Vec<GyroSample> {
    (0..)
        .map(|i| i * 2_500_000)
        .take_while(|t| *t <= until_ns)
        .map(|t| {
            let s = t as f64 * 1e-9;
            let rate = [
                0.6 * (2.0 * std::f64::consts::PI * 1.3 * s).sin(),
                0.4 * (2.0 * std::f64::consts::PI * 0.9 * s + 0.5).cos(),
                0.1 * (2.0 * std::f64::consts::PI * 2.1 * s).sin(),
            ];
            // Rounded to f32, as the C API takes them.
            GyroSample::new(t, rate.map(|v| f64::from(v as f32)))
        })
        .collect()
}

/// The synthetic camera: 320 × 240, back camera at 90°.
fn synthetic_camera(offset_ns: i64) -> CameraModel {
    CameraModel::from_stream_intrinsics(
        320,
        240,
        Intrinsics { fx: 300.0, fy: 300.0, cx: 159.5, cy: 119.5, skew: 0.0 },
        DeviceToCamera::SensorOrientation { degrees: 90, facing: LensFacing::Back },
        offset_ns,
        ReadoutDirection::TopToBottom,
        RowInstant::ExposureStart,
    )
    .unwrap()
}

#[test]
fn the_c_path_gives_the_core_estimate_on_synthetic_matches_and_finds_the_offset() {
    big_stack(synthetic);
}

fn synthetic() {
    const TRUE_OFFSET_NS: i64 = 7_000_000;
    const TRUE_READOUT_NS: i64 = 20_000_000;
    const DECLARED_READOUT_NS: i64 = 18_000_000;
    const PAIRS: i64 = 12;
    let frame = |n: i64, skew: i64| Frame {
        number: n as u64,
        timestamp_ns: 200_000_000 + n * 33_333_333,
        exposure_ns: 5_000_000,
        rolling_shutter_skew_ns: skew,
    };
    let gyro = swinging_gyro(200_000_000 + (PAIRS + 4) * 33_333_333);

    // The truth: an engine with the true offset and readout, whose per-row field with solved
    // landing rows is the exact rolling-shutter motion of each pixel; matches on a 16 px grid.
    let truth_config = gyrofuse_config {
        field_mode: gyrofuse::config::GYROFUSE_FIELD_MODE_PER_ROW,
        landing_row: gyrofuse::config::GYROFUSE_LANDING_ROW_SOLVED,
        ..engine_config(&synthetic_camera(TRUE_OFFSET_NS), 90, TRUE_READOUT_NS)
    };
    let truth = new_engine(&truth_config, false);
    push_gyro(truth, &gyro);
    let (w, h) = (320usize, 240usize);
    let mut pairs: Vec<Vec<gyrofuse_point_match>> = Vec::new();
    for n in 0..=PAIRS {
        push_frame(truth, &frame(n, -1));
    }
    for n in 0..PAIRS {
        let mut field = vec![0f32; 2 * w * h];
        // SAFETY: `field` holds 2 · w · h floats.
        let code = unsafe {
            gyrofuse_engine_field(
                truth,
                n,
                n + 1,
                0,
                gyrofuse::engine::GYROFUSE_DIRECTION_FORWARD,
                field.as_mut_ptr(),
                field.len(),
                w as u32,
                h as u32,
                2 * w,
            )
        };
        assert_eq!(code, GYROFUSE_OK);
        let matches = (8..h)
            .step_by(16)
            .flat_map(|y| (8..w).step_by(16).map(move |x| (x, y)))
            .map(|(x, y)| {
                let (u, v) = (field[2 * (y * w + x)], field[2 * (y * w + x) + 1]);
                gyrofuse_point_match { a: [x as f32, y as f32], b: [x as f32 + u, y as f32 + v] }
            })
            .collect();
        pairs.push(matches);
    }

    // Through C: an engine declaring offset 0 and a readout 10 % short.
    let e = new_engine(&engine_config(&synthetic_camera(0), 90, DECLARED_READOUT_NS), false);
    push_gyro(e, &gyro);
    for n in 0..=PAIRS {
        push_frame(e, &frame(n, -1));
    }
    for (n, m) in pairs.iter().enumerate() {
        // SAFETY: `m` holds `m.len()` matches.
        let code = unsafe {
            gyrofuse_engine_sync_add_matches(e, n as i64, n as i64 + 1, m.as_ptr(), m.len())
        };
        assert_eq!(code, GYROFUSE_OK, "pair {n}");
    }
    let c = estimate(e);

    // The core's estimator fed the same directly.
    let camera = synthetic_camera(0);
    let mut history = Box::new(GyroHistory::<8192>::new(HistoryConfig::default()).unwrap());
    for s in &gyro {
        history.push(*s).unwrap();
    }
    let mut sync =
        Box::new(gyrofuse_core::sync::StandardSyncEstimator::new(SyncConfig::default()).unwrap());
    for (n, m) in pairs.iter().enumerate() {
        let m: Vec<PointMatch> = m.iter().map(|m| PointMatch { a: m.a, b: m.b }).collect();
        let (fa, fb) =
            (frame(n as i64, DECLARED_READOUT_NS), frame(n as i64 + 1, DECLARED_READOUT_NS));
        sync.add_pair(&camera, &fa, &fb, &m).unwrap();
    }
    let core = sync.estimate(&*history, &camera);
    eprintln!("synthetic: C {c:?}\ncore {core:?}");
    same(c, core);

    let got = c.unwrap();
    assert!(
        (got.gyro_time_offset_ns - TRUE_OFFSET_NS).abs() < 200_000,
        "offset {} ns, made with {TRUE_OFFSET_NS}",
        got.gyro_time_offset_ns
    );
    assert!(
        (got.readout_ns - TRUE_READOUT_NS).abs() < 1_000_000,
        "readout {} ns, made with {TRUE_READOUT_NS}",
        got.readout_ns
    );

    // Applied, the engine's homographies come close to the truth's; before, they did not.
    let homographies = |e: *mut gyrofuse_engine| {
        let (mut out, mut written) = ([0f64; 14 * 9], 0usize);
        // SAFETY: `out` holds 14 · 9 doubles.
        let code = unsafe {
            gyrofuse_engine_homographies(e, 3, 4, out.as_mut_ptr(), out.len(), &mut written)
        };
        assert_eq!(code, GYROFUSE_OK);
        out
    };
    let gap = |a: &[f64; 126], b: &[f64; 126]| {
        a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0f64, f64::max)
    };
    let before = gap(&homographies(e), &homographies(truth));
    // SAFETY: valid pointers.
    assert_eq!(unsafe { gyrofuse_engine_sync_apply(e, &got) }, GYROFUSE_OK);
    let after = gap(&homographies(e), &homographies(truth));
    eprintln!(
        "largest homography entry gap to the truth: {before:.3e} before, {after:.3e} applied"
    );
    assert!(after < before / 10.0, "{after} vs {before}");
    for engine in [e, truth] {
        // SAFETY: live engines, freed once.
        assert_eq!(unsafe { gyrofuse_engine_free(engine) }, GYROFUSE_OK);
    }
}
