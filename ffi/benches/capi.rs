//! Criterion benchmarks of the C API against the core it wraps, on one core.
//!
//! Measured:
//! - `push/gyro_one_sample`: one `gyrofuse_engine_push_gyro` call with one sample (the sensor
//!   thread's cost per event; the goal is ≤ 50 ns). Timed in batches of 2048 calls; the queue is
//!   drained between batches, untimed, so every timed push finds room.
//! - `push/sensor_event_one_record`: one `gyrofuse_engine_push_sensor_events` call with one
//!   104-byte `ASensorEvent` record (decode + queue).
//! - `field/800x600/{core,c_api}`: the dense forward field of one frame pair at level 0, by
//!   `gyrofuse_core::Engine::write_field` directly and through `gyrofuse_engine_field` (which
//!   also takes the engine lock, drains the empty queue and looks the two frames up). The goal:
//!   the C API within 5% of the core.
//! - `homographies/14/{core,c_api}`: the 14 patch homographies of one pair, the same way.
//! - `warp/800x600_rgb8/c_api`: `gyrofuse_engine_warp_u8` of a 3-channel plane at level 0.
//!
//! The camera is the Mi CC9 Pro's (800×600, the real recording's), default settings (exact
//! linear integrator, 14 patches at band centres, SLERP field); the gyro stream is 1 kHz of
//! smooth sinusoidal rates. Run with `cargo bench -p gyrofuse-ffi --bench capi`; see
//! `docs/benchmarks.md`.
#![allow(unsafe_code)] // Reason: the benchmark calls the `extern "C"` functions, which are unsafe.
#![allow(missing_docs)] // criterion_group! generates undocumented items.

#[path = "../tests/common/mod.rs"]
mod common;

use std::f64::consts::TAU;
use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use gyrofuse::capi::*;
use gyrofuse::engine::gyrofuse_stats;
use gyrofuse::gyrofuse_result::GYROFUSE_OK;
use gyrofuse_core::log::{GyroKind, sensor_event};
use gyrofuse_core::{FieldDirection, Frame, GyroSample};

const STREAM_MS: i64 = 1000;
const FRAME_A: Frame = Frame {
    number: 1,
    timestamp_ns: 400_000_000,
    exposure_ns: 5_000_000,
    rolling_shutter_skew_ns: 33_312_000,
};
const FRAME_B: Frame = Frame { number: 2, timestamp_ns: 433_333_333, ..FRAME_A };

fn rate(ms: i64) -> [f64; 3] {
    let t = ms as f64 * 1e-3;
    [0.3 * (TAU * 1.3 * t).sin(), 0.3 * (TAU * 0.7 * t + 1.0).sin(), 0.3 * (TAU * 0.9 * t).cos()]
}

/// A C-API engine and a core engine holding the same samples and frames.
struct Engines {
    c: *mut gyrofuse_engine,
    core: Box<gyrofuse_core::Engine>,
}

impl Engines {
    fn new() -> Self {
        let config = common::mi_cc9_config();
        let mut c = std::ptr::null_mut();
        // SAFETY: valid pointers.
        assert_eq!(unsafe { gyrofuse_engine_new(&config, &mut c) }, GYROFUSE_OK);
        let checked = config.check().expect("the Mi CC9 config is valid");
        let mut core = Box::new(
            gyrofuse_core::Engine::new(checked.camera, checked.settings, checked.history)
                .expect("valid"),
        );
        for ms in 0..=STREAM_MS {
            let r = rate(ms).map(|v| v as f32);
            let t = ms * 1_000_000;
            // SAFETY: one sample, valid pointers.
            assert_eq!(unsafe { gyrofuse_engine_push_gyro(c, &t, r.as_ptr(), 1) }, GYROFUSE_OK);
            core.push_gyro(GyroSample::new(t, r.map(f64::from))).expect("valid sample");
        }
        for f in [FRAME_A, FRAME_B] {
            let code = unsafe {
                // SAFETY: a live engine.
                gyrofuse_engine_push_frame(
                    c,
                    f.number as i64,
                    f.timestamp_ns,
                    f.exposure_ns,
                    f.rolling_shutter_skew_ns,
                )
            };
            assert_eq!(code, GYROFUSE_OK);
        }
        Self { c, core }
    }

    /// Drains the C engine's queue (a compute-side call).
    fn drain(&self) {
        let mut s = gyrofuse_stats::default();
        // SAFETY: a live engine, a writable struct.
        assert_eq!(unsafe { gyrofuse_engine_stats(self.c, &mut s) }, GYROFUSE_OK);
    }
}

impl Drop for Engines {
    fn drop(&mut self) {
        // SAFETY: from gyrofuse_engine_new, freed once.
        unsafe { gyrofuse_engine_free(self.c) };
    }
}

/// Samples per timed batch: half the queue, so a batch always fits.
const BATCH: u64 = 2048;

fn push(c: &mut Criterion) {
    let engines = Engines::new();
    let mut group = c.benchmark_group("push");
    let mut t = (STREAM_MS + 1) * 1_000_000;
    group.bench_function("gyro_one_sample", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut left = iters;
            while left > 0 {
                let n = left.min(BATCH);
                let start = Instant::now();
                for _ in 0..n {
                    t += 1_000_000;
                    let r = [0.1f32, -0.2, 0.05];
                    // SAFETY: one sample, valid pointers.
                    black_box(unsafe {
                        gyrofuse_engine_push_gyro(engines.c, &t, black_box(r.as_ptr()), 1)
                    });
                }
                total += start.elapsed();
                engines.drain();
                left -= n;
            }
            total
        })
    });
    group.bench_function("sensor_event_one_record", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut left = iters;
            while left > 0 {
                let n = left.min(BATCH);
                let records: Vec<[u8; sensor_event::RECORD_LEN]> = (0..n)
                    .map(|_| {
                        t += 1_000_000;
                        sensor_event::encode(
                            GyroKind::Calibrated,
                            1,
                            t,
                            [0.1, -0.2, 0.05],
                            [0.0; 3],
                        )
                    })
                    .collect();
                let start = Instant::now();
                for r in &records {
                    // SAFETY: one readable record.
                    black_box(unsafe {
                        gyrofuse_engine_push_sensor_events(engines.c, r.as_ptr().cast(), r.len())
                    });
                }
                total += start.elapsed();
                engines.drain();
                left -= n;
            }
            total
        })
    });
    group.finish();
}

fn field(c: &mut Criterion) {
    let engines = Engines::new();
    let (w, h) = (800usize, 600usize);
    let mut out = vec![0.0f32; 2 * w * h];
    let mut group = c.benchmark_group("field/800x600");
    group.bench_function("core", |b| {
        b.iter(|| {
            engines
                .core
                .write_field(
                    &FRAME_A,
                    &FRAME_B,
                    0,
                    FieldDirection::Forward,
                    black_box(&mut out),
                    w,
                    h,
                    2 * w,
                )
                .expect("covered pair")
        })
    });
    group.bench_function("c_api", |b| {
        b.iter(|| {
            // SAFETY: a live engine, `out` holds `out.len()` floats.
            let code = unsafe {
                gyrofuse_engine_field(
                    engines.c,
                    1,
                    2,
                    0,
                    0,
                    black_box(out.as_mut_ptr()),
                    out.len(),
                    800,
                    600,
                    1600,
                )
            };
            assert_eq!(code, GYROFUSE_OK);
        })
    });
    group.finish();

    let mut hs = [0.0f64; 14 * 9];
    let mut group = c.benchmark_group("homographies/14");
    group.bench_function("core", |b| {
        b.iter(|| {
            black_box(engines.core.patch_homographies(&FRAME_A, &FRAME_B).expect("covered pair"))
        })
    });
    group.bench_function("c_api", |b| {
        b.iter(|| {
            let mut written = 0;
            // SAFETY: a live engine, `hs` holds `hs.len()` doubles.
            let code = unsafe {
                gyrofuse_engine_homographies(
                    engines.c,
                    1,
                    2,
                    hs.as_mut_ptr(),
                    hs.len(),
                    &mut written,
                )
            };
            assert_eq!(code, GYROFUSE_OK);
            black_box(&hs);
        })
    });
    group.finish();

    let gray: Vec<u8> = (0..w * h).map(|i| (i % 251) as u8).collect();
    let mut gray_out = vec![0u8; gray.len()];
    let mut group = c.benchmark_group("warp/800x600_gray8");
    group.bench_function("c_api", |b| {
        b.iter(|| {
            // SAFETY: a live engine; both buffers hold their lengths.
            let code = unsafe {
                gyrofuse_engine_warp_u8(
                    engines.c,
                    1,
                    2,
                    0,
                    gray.as_ptr(),
                    gray.len(),
                    w,
                    gray_out.as_mut_ptr(),
                    gray_out.len(),
                    w,
                    800,
                    600,
                    1,
                    0,
                    0,
                )
            };
            assert_eq!(code, GYROFUSE_OK);
            black_box(&gray_out);
        })
    });
    group.finish();

    let src: Vec<u8> = (0..w * h * 3).map(|i| (i % 251) as u8).collect();
    let mut dst = vec![0u8; src.len()];
    let mut group = c.benchmark_group("warp/800x600_rgb8");
    group.bench_function("c_api", |b| {
        b.iter(|| {
            // SAFETY: a live engine; both buffers hold their lengths.
            let code = unsafe {
                gyrofuse_engine_warp_u8(
                    engines.c,
                    1,
                    2,
                    0,
                    src.as_ptr(),
                    src.len(),
                    3 * w,
                    dst.as_mut_ptr(),
                    dst.len(),
                    3 * w,
                    800,
                    600,
                    3,
                    0,
                    0,
                )
            };
            assert_eq!(code, GYROFUSE_OK);
            black_box(&dst);
        })
    });
    group.finish();
}

criterion_group!(benches, push, field);
criterion_main!(benches);
