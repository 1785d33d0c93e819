//! No call after `gyrofuse_engine_new` allocates: a counting global allocator counts this
//! thread's allocations around pushes (a refused far-future one included), frames, homographies,
//! fields, warps, statistics and a reset made through the C API. And creation keeps what the
//! docs say: the bytes it leaves allocated, counted over every thread (the engine is built on a
//! helper thread), are the documented footprint. The same for an engine with sync: creation
//! keeps the engine's and the sync state's documented footprints, and tracking luma planes,
//! adding matches, estimating, applying and resetting allocate nothing.
#![allow(unsafe_code)] // Reason: a global allocator is an `unsafe impl` by definition.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};

use gyrofuse::capi::*;
use gyrofuse::config::gyrofuse_config;
use gyrofuse::engine::gyrofuse_stats;
use gyrofuse::gyrofuse_result::GYROFUSE_OK;
use gyrofuse_core::log::{GyroKind, sensor_event};

struct Counting;

/// Net bytes allocated by every thread while `EVERY_THREAD` is on.
static NET_BYTES: AtomicI64 = AtomicI64::new(0);
static EVERY_THREAD: AtomicBool = AtomicBool::new(false);

fn note_bytes(delta: i64) {
    if EVERY_THREAD.load(Ordering::Relaxed) {
        NET_BYTES.fetch_add(delta, Ordering::Relaxed);
    }
}

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

fn note() {
    // `try_with`: the thread-locals may be gone while the thread exits.
    let _ = COUNTING.try_with(|on| {
        if on.get() {
            let _ = COUNT.try_with(|c| c.set(c.get() + 1));
        }
    });
}

// SAFETY: forwards to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        note_bytes(layout.size() as i64);
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        note_bytes(-(layout.size() as i64));
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        note_bytes(new_size as i64 - layout.size() as i64);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn allocations<R>(f: impl FnOnce() -> R) -> (R, u64) {
    COUNT.with(|c| c.set(0));
    COUNTING.with(|on| on.set(true));
    let r = f();
    COUNTING.with(|on| on.set(false));
    (r, COUNT.with(Cell::get))
}

/// One test, so that no other test thread of the harness allocates while creations are
/// counted over every thread.
#[test]
fn nothing_allocates_after_creation() {
    without_sync();
    with_sync();
}

fn without_sync() {
    let config = common::mi_cc9_config();
    let mut engine = std::ptr::null_mut();
    NET_BYTES.store(0, Ordering::SeqCst);
    EVERY_THREAD.store(true, Ordering::SeqCst);
    // SAFETY: valid pointers.
    assert_eq!(unsafe { gyrofuse_engine_new(&config, &mut engine) }, GYROFUSE_OK);
    EVERY_THREAD.store(false, Ordering::SeqCst);
    let kept = NET_BYTES.load(Ordering::SeqCst);
    let footprint = gyrofuse::engine::Engine::footprint_bytes(config.history_capacity) as i64;
    // The engine's boxes stay; the helper thread's own allocations are freed when it is joined.
    assert!(
        kept >= footprint && kept <= footprint + 1024,
        "creation keeps {kept} bytes, documented {footprint}"
    );
    assert!(
        (350 << 10..=360 << 10).contains(&footprint),
        "the docs say about 355 KiB: {footprint} bytes"
    );
    // The other capacities keep what footprint_bytes says too (about 163 and 611 KiB).
    for (capacity, kib) in [(2048u32, 163i64), (16384, 611)] {
        let small = gyrofuse_config { history_capacity: capacity, ..config };
        let mut other = std::ptr::null_mut();
        NET_BYTES.store(0, Ordering::SeqCst);
        EVERY_THREAD.store(true, Ordering::SeqCst);
        // SAFETY: valid pointers.
        assert_eq!(unsafe { gyrofuse_engine_new(&small, &mut other) }, GYROFUSE_OK);
        EVERY_THREAD.store(false, Ordering::SeqCst);
        let kept = NET_BYTES.load(Ordering::SeqCst);
        let footprint = gyrofuse::engine::Engine::footprint_bytes(capacity) as i64;
        assert!(
            kept >= footprint && kept <= footprint + 1024,
            "{capacity}: keeps {kept}, documented {footprint}"
        );
        assert!(
            (kept >> 10) - kib <= 1 && kib - (kept >> 10) <= 1,
            "{capacity}: {} KiB, the docs say about {kib}",
            kept >> 10
        );
        // SAFETY: from gyrofuse_engine_new.
        unsafe { gyrofuse_engine_free(other) };
    }
    let t: Vec<i64> = (0..=200).map(|i| i * 1_000_000).collect();
    let r: Vec<f32> = t.iter().flat_map(|_| [0.01, 0.2, -0.05]).collect();
    let events: Vec<u8> = (201..=300)
        .flat_map(|i| {
            sensor_event::encode(
                GyroKind::Calibrated,
                1,
                i * 1_000_000,
                [0.01, 0.2, -0.05],
                [0.0; 3],
            )
        })
        .collect();
    let mut h = vec![0.0f64; 14 * 9];
    let mut f = vec![0.0f32; 800 * 600 * 2];
    let src: Vec<u8> = (0..800 * 600 * 3).map(|i| (i % 251) as u8).collect();
    let mut dst = vec![0u8; src.len()];
    let src_f: Vec<f32> = (0..200 * 150).map(|i| i as f32).collect();
    let mut dst_f = vec![0.0f32; src_f.len()];
    let mut stats = gyrofuse_stats::default();
    let mut written = 0usize;

    let (codes, n) = allocations(|| {
        // SAFETY: every pointer is valid for the length passed.
        unsafe {
            [
                gyrofuse_engine_push_gyro(engine, t.as_ptr(), r.as_ptr(), t.len()),
                gyrofuse_engine_push_sensor_events(engine, events.as_ptr().cast(), events.len()),
                gyrofuse_engine_push_frame(engine, 1, 10_000_000, 5_000_000, -1),
                gyrofuse_engine_push_frame(engine, 2, 43_333_333, 5_000_000, -1),
                gyrofuse_engine_homographies(engine, 1, 2, h.as_mut_ptr(), h.len(), &mut written),
                gyrofuse_engine_field(engine, 1, 2, 0, 0, f.as_mut_ptr(), f.len(), 800, 600, 1600),
                gyrofuse_engine_field(engine, 2, 1, 2, 1, f.as_mut_ptr(), f.len(), 200, 150, 400),
                gyrofuse_engine_warp_u8(
                    engine,
                    1,
                    2,
                    0,
                    src.as_ptr(),
                    src.len(),
                    2400,
                    dst.as_mut_ptr(),
                    dst.len(),
                    2400,
                    800,
                    600,
                    3,
                    1,
                    0,
                ),
                gyrofuse_engine_warp_f32(
                    engine,
                    1,
                    2,
                    2,
                    src_f.as_ptr(),
                    src_f.len(),
                    200,
                    dst_f.as_mut_ptr(),
                    dst_f.len(),
                    200,
                    200,
                    150,
                    1,
                    0,
                    -1.0,
                ),
                gyrofuse_engine_homographies(engine, 1, 99, h.as_mut_ptr(), h.len(), &mut written),
                gyrofuse_engine_stats(engine, &mut stats),
                gyrofuse_engine_push_gyro(engine, [i64::MAX].as_ptr(), r.as_ptr(), 1),
                gyrofuse_engine_reset(engine),
            ]
        }
    });
    assert_eq!(n, 0, "allocations after creation: {n}");
    assert_eq!(allocations(|| drop(std::hint::black_box(vec![1u8]))).1, 1, "the counter counts");
    assert_eq!(&codes[..9], &[GYROFUSE_OK; 9]);
    assert_eq!(codes[9], gyrofuse::gyrofuse_result::GYROFUSE_UNKNOWN_FRAME);
    assert_eq!(codes[10], GYROFUSE_OK);
    assert_eq!(codes[11], gyrofuse::gyrofuse_result::GYROFUSE_GYRO_IMPLAUSIBLE_TIME);
    assert_eq!(codes[12], GYROFUSE_OK);
    assert!(dst.iter().any(|v| *v != 0) && dst_f.iter().any(|v| *v != 0.0), "the warps wrote");
    assert_eq!((written, stats.accepted), (14 * 9, 301));
    // SAFETY: from gyrofuse_engine_new.
    unsafe { gyrofuse_engine_free(engine) };
}

/// A blobby texture of `w × h` moved by `(dx, dy)` px.
fn texture(w: usize, h: usize, dx: f32, dy: f32) -> Vec<u8> {
    let tex = |x: f32, y: f32| {
        128.0 + 60.0 * (0.31 * x).sin() * (0.23 * y).cos() + 40.0 * (0.17 * x + 0.29 * y).sin()
    };
    (0..w * h).map(|i| tex((i % w) as f32 - dx, (i / w) as f32 - dy) as u8).collect()
}

fn with_sync() {
    use gyrofuse::gyrofuse_result::*;
    use gyrofuse::{gyrofuse_point_match, gyrofuse_sync_estimate};
    let config = common::mi_cc9_config();
    let sync = gyrofuse_sync_config_default();
    let mut engine = std::ptr::null_mut();
    NET_BYTES.store(0, Ordering::SeqCst);
    EVERY_THREAD.store(true, Ordering::SeqCst);
    // SAFETY: valid pointers.
    assert_eq!(unsafe { gyrofuse_engine_new_with_sync(&config, &sync, &mut engine) }, GYROFUSE_OK);
    EVERY_THREAD.store(false, Ordering::SeqCst);
    let kept = NET_BYTES.load(Ordering::SeqCst);
    let footprint = (gyrofuse::engine::Engine::footprint_bytes(config.history_capacity)
        + gyrofuse::sync::SyncState::footprint_bytes(&sync, config.history_capacity))
        as i64;
    assert!(
        kept >= footprint && kept <= footprint + 1024,
        "creation with sync keeps {kept} bytes, documented {footprint}"
    );
    let sync_bytes =
        gyrofuse::sync::SyncState::footprint_bytes(&sync, config.history_capacity) >> 10;
    assert!((1800..=2000).contains(&sync_bytes), "the docs say about 1.9 MiB: {sync_bytes} KiB");

    let t: Vec<i64> = (0..=400).map(|i| i * 1_000_000).collect();
    let r: Vec<f32> = t.iter().flat_map(|i| [0.01, 0.2 + *i as f32 * 1e-9, -0.05]).collect();
    let (w, h) = (400usize, 300usize);
    let planes: Vec<Vec<u8>> = (0..4).map(|i| texture(w, h, 2.0 * i as f32, i as f32)).collect();
    let matches: Vec<gyrofuse_point_match> = (0..50)
        .map(|i| gyrofuse_point_match {
            a: [10.0 + 15.0 * i as f32, 300.0],
            b: [12.0 + 15.0 * i as f32, 301.0],
        })
        .collect();
    let mut estimate = gyrofuse_sync_estimate::default();
    let applied = gyrofuse_sync_estimate {
        gyro_time_offset_ns: 2_000_000,
        readout_ns: 30_000_000,
        ..gyrofuse_sync_estimate::default()
    };
    let mut h9 = vec![0.0f64; 14 * 9];
    let mut written = 0usize;
    let mut codes = Vec::with_capacity(16);

    let (codes, n) = allocations(|| {
        // SAFETY: every pointer is valid for the length passed.
        unsafe {
            codes.push(gyrofuse_engine_push_gyro(engine, t.as_ptr(), r.as_ptr(), t.len()));
            for i in 0..4 {
                let ts = 100_000_000 + i * 33_333_333;
                codes.push(gyrofuse_engine_push_frame(engine, i + 1, ts, 5_000_000, -1));
            }
            for i in 0..3 {
                let (a, b) = (&planes[i], &planes[i + 1]);
                codes.push(gyrofuse_engine_sync_add_luma(
                    engine,
                    i as i64 + 1,
                    i as i64 + 2,
                    a.as_ptr(),
                    a.len(),
                    b.as_ptr(),
                    b.len(),
                    w as u32,
                    h as u32,
                    w,
                    2.0,
                ));
            }
            codes.push(gyrofuse_engine_sync_add_matches(
                engine,
                1,
                3,
                matches.as_ptr(),
                matches.len(),
            ));
            codes.push(gyrofuse_engine_sync_estimate(engine, &mut estimate));
            codes.push(gyrofuse_engine_sync_apply(engine, &applied));
            codes.push(gyrofuse_engine_homographies(
                engine,
                1,
                2,
                h9.as_mut_ptr(),
                h9.len(),
                &mut written,
            ));
            codes.push(gyrofuse_engine_sync_reset(engine));
            codes.push(gyrofuse_engine_reset(engine));
            codes
        }
    });
    assert_eq!(n, 0, "allocations after creation: {n}");
    assert_eq!(&codes[..8], &[GYROFUSE_OK; 8], "the pushes and pairs are taken");
    assert_eq!(codes[8], GYROFUSE_OK, "the matches are taken");
    assert!(codes[9] != GYROFUSE_PANIC, "an estimate or a typed refusal: {:?}", codes[9]);
    assert_eq!(&codes[10..], &[GYROFUSE_OK; 4]);
    assert_eq!(written, 14 * 9);
    // SAFETY: from gyrofuse_engine_new_with_sync.
    unsafe { gyrofuse_engine_free(engine) };
}
