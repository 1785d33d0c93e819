//! The sync calls from several threads at once: one thread adding pairs and estimating, one
//! computing homographies per frame, one resetting sync and the engine now and then, and the
//! sensor thread pushing. The sync state's lock is taken before the compute lock by every call
//! that takes both; a call that took them the other way round would deadlock here, which a
//! watchdog turns into a failure. The watchdog reads progress, not time: every thread counts its
//! calls, and only a whole minute without a call returning anywhere is a deadlock, so a machine
//! slowed by other work (the estimates take seconds of one core) does not fail it. Every code
//! must be one the calls document.
#![allow(unsafe_code)] // Reason: calls the C API, whose functions are `unsafe extern "C"`.

mod common;

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use gyrofuse::capi::*;
use gyrofuse::gyrofuse_result::*;
use gyrofuse::{gyrofuse_point_match, gyrofuse_sync_estimate};

/// Estimates the sync thread makes (one per 8 pairs added, a pair a ms): about 200 ms of
/// calls, against a reset every 5 ms.
const ESTIMATES: usize = 20;

/// How long no call may return, anywhere, before the watchdog calls it a deadlock.
const STALL: Duration = Duration::from_secs(60);

/// Tells the watchdog that a thread has ended, and whether by a panic, when dropped.
struct Finished(mpsc::Sender<bool>);

impl Drop for Finished {
    fn drop(&mut self) {
        let _ = self.0.send(std::thread::panicking());
    }
}

/// The engine, shared by the threads (the C API is `Sync` behind the handle).
#[derive(Clone, Copy)]
struct Handle(*mut gyrofuse_engine);
// SAFETY: the engine is made for concurrent calls (docs/c-api.md); it is freed after every
// thread has been joined.
unsafe impl Send for Handle {}
// SAFETY: as above.
unsafe impl Sync for Handle {}

#[test]
fn sync_and_per_frame_calls_from_four_threads_never_deadlock() {
    let config = common::mi_cc9_config();
    let sync = gyrofuse_sync_config_default();
    let mut e = std::ptr::null_mut();
    // SAFETY: valid pointers.
    assert_eq!(unsafe { gyrofuse_engine_new_with_sync(&config, &sync, &mut e) }, GYROFUSE_OK);
    let h = Handle(e);
    // Set by the sync thread after its estimates; the camera and reset threads go on until then.
    let stop = AtomicBool::new(false);
    let estimates = AtomicUsize::new(0);
    // Calls returned, over every thread.
    let progress = AtomicUsize::new(0);
    let frames = 120i64;
    let frame_ns = |n: i64| 200_000_000 + n * 33_333_333;
    let (done, watchdog) = mpsc::channel::<bool>();
    std::thread::scope(|scope| {
        let (stop, estimates, progress) = (&stop, &estimates, &progress);
        let sensor = Finished(done.clone());
        scope.spawn(move || {
            let _finished = sensor;
            let h = h;
            for i in 0..(frames * 34 + 400) {
                let t = i * 1_000_000;
                let s = t as f32 * 1e-9;
                let r = [0.3 * (6.0 * s).sin(), 0.2 * (4.0 * s).cos(), 0.05];
                // SAFETY: one sample.
                let code = unsafe { gyrofuse_engine_push_gyro(h.0, &t, r.as_ptr(), 1) };
                progress.fetch_add(1, Ordering::SeqCst);
                // A reset between two pushes clears the plausibility window, and a frame pushed
                // then is its only reference: a sample more than a second after that frame is
                // refused as documented (the next one is taken).
                assert!(
                    matches!(
                        code,
                        GYROFUSE_OK | GYROFUSE_GYRO_QUEUE_FULL | GYROFUSE_GYRO_IMPLAUSIBLE_TIME
                    ),
                    "push: {code:?}"
                );
                if i % 200 == 0 {
                    std::thread::yield_now();
                }
            }
        });
        let camera = Finished(done.clone());
        scope.spawn(move || {
            let _finished = camera;
            let h = h;
            let (mut out, mut written) = ([0f64; 14 * 9], 0usize);
            let mut n = 0i64;
            // Frames every 2 ms, then the last pair's homographies until sync is done.
            while n < frames || !stop.load(Ordering::SeqCst) {
                if n < frames {
                    // SAFETY: a live engine.
                    let code =
                        unsafe { gyrofuse_engine_push_frame(h.0, n, frame_ns(n), 5_000_000, -1) };
                    progress.fetch_add(1, Ordering::SeqCst);
                    assert_eq!(code, GYROFUSE_OK);
                    n += 1;
                    std::thread::sleep(Duration::from_millis(2));
                }
                let b = n - 1;
                if b > 0 {
                    // SAFETY: `out` holds 14 · 9 doubles.
                    let code = unsafe {
                        gyrofuse_engine_homographies(
                            h.0,
                            b - 1,
                            b,
                            out.as_mut_ptr(),
                            out.len(),
                            &mut written,
                        )
                    };
                    progress.fetch_add(1, Ordering::SeqCst);
                    assert!(
                        matches!(code, GYROFUSE_OK | GYROFUSE_NOT_COVERED | GYROFUSE_UNKNOWN_FRAME),
                        "homographies: {code:?}"
                    );
                }
            }
        });
        let syncer = Finished(done.clone());
        scope.spawn(move || {
            let _finished = syncer;
            let h = h;
            let m: Vec<gyrofuse_point_match> = (0..200)
                .map(|i| {
                    let (x, y) = ((i % 20) as f32 * 39.0 + 10.0, (i / 20) as f32 * 59.0 + 10.0);
                    gyrofuse_point_match { a: [x, y], b: [x + 1.5, y + 0.5] }
                })
                .collect();
            let mut k = 0i64;
            while estimates.load(Ordering::SeqCst) < ESTIMATES {
                // The pairs as the frames come (a frame not pushed yet is UNKNOWN_FRAME).
                let n = 1 + k % (frames - 1);
                // SAFETY: `m` holds `m.len()` matches.
                let code =
                    unsafe { gyrofuse_engine_sync_add_matches(h.0, n - 1, n, m.as_ptr(), m.len()) };
                progress.fetch_add(1, Ordering::SeqCst);
                assert!(matches!(code, GYROFUSE_OK | GYROFUSE_UNKNOWN_FRAME), "add: {code:?}");
                if k % 8 == 7 {
                    let mut out = gyrofuse_sync_estimate::default();
                    // SAFETY: valid pointers.
                    let code = unsafe { gyrofuse_engine_sync_estimate(h.0, &mut out) };
                    progress.fetch_add(1, Ordering::SeqCst);
                    assert!(
                        code == GYROFUSE_OK || (500..600).contains(&(code as i32)),
                        "estimate: {code:?}"
                    );
                    estimates.fetch_add(1, Ordering::SeqCst);
                }
                k += 1;
                std::thread::sleep(Duration::from_millis(1));
            }
            stop.store(true, Ordering::SeqCst);
        });
        let resetter = Finished(done.clone());
        scope.spawn(move || {
            let _finished = resetter;
            let h = h;
            let mut k = 0;
            while !stop.load(Ordering::SeqCst) {
                std::thread::sleep(Duration::from_millis(5));
                // SAFETY: a live engine.
                let code = unsafe {
                    if k % 3 == 2 {
                        gyrofuse_engine_reset(h.0)
                    } else {
                        gyrofuse_engine_sync_reset(h.0)
                    }
                };
                progress.fetch_add(1, Ordering::SeqCst);
                assert_eq!(code, GYROFUSE_OK);
                k += 1;
            }
        });
        let (mut finished, mut seen, mut stalled) =
            (0, progress.load(Ordering::SeqCst), Duration::ZERO);
        let tick = Duration::from_secs(1);
        while finished < 4 {
            match watchdog.recv_timeout(tick) {
                Ok(panicked) => {
                    finished += 1;
                    // A failed thread stops the loops that wait for the sync thread, so that the
                    // scope joins and reports the failure instead of hanging.
                    if panicked {
                        stop.store(true, Ordering::SeqCst);
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    let now = progress.load(Ordering::SeqCst);
                    stalled = if now == seen { stalled + tick } else { Duration::ZERO };
                    seen = now;
                    if stalled >= STALL {
                        eprintln!("no call returned for {STALL:?}: deadlock");
                        std::process::abort();
                    }
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
        }
    });
    assert_eq!(estimates.load(Ordering::SeqCst), ESTIMATES);
    // SAFETY: every thread has been joined; freed once.
    assert_eq!(unsafe { gyrofuse_engine_free(h.0) }, GYROFUSE_OK);
}
