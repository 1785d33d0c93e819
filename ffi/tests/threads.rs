//! One sensor thread pushing through the C API while a camera thread pushes frames and computes
//! homographies and fields: every sample pushed is either in the history's count or in the
//! queue-full count, never silently lost.
#![allow(unsafe_code)] // Reason: calls the C API, whose functions are `unsafe extern "C"`.

mod common;

use std::sync::atomic::{AtomicBool, AtomicI64, AtomicU64, Ordering};

use gyrofuse::capi::*;
use gyrofuse::engine::gyrofuse_stats;
use gyrofuse::gyrofuse_result::*;

struct Handle(*mut gyrofuse_engine);
// SAFETY: the engine is documented as usable from one producer and any compute threads.
unsafe impl Sync for Handle {}

impl Handle {
    fn get(&self) -> *mut gyrofuse_engine {
        self.0
    }
}

#[test]
fn producer_and_consumer_threads_count_every_sample() {
    let config = common::mi_cc9_config();
    let mut e = std::ptr::null_mut();
    // SAFETY: valid pointers.
    assert_eq!(unsafe { gyrofuse_engine_new(&config, &mut e) }, GYROFUSE_OK);
    let engine = Handle(e);
    let samples: i64 = 100_000; // 100 s at 1 kHz
    let done = AtomicBool::new(false);
    let pushed_until = AtomicI64::new(0);
    // Consumer iterations: every 1024 batches the producer waits for one more, so that the two
    // threads interleave even on a loaded machine and pairs are computed while samples arrive.
    let consumer_rounds = AtomicU64::new(0);
    let (full, computed) = std::thread::scope(|s| {
        let producer = s.spawn(|| {
            let mut full = 0u64;
            let mut seen = 0;
            for batch in 0..samples / 4 {
                if batch % 1024 == 0 {
                    while consumer_rounds.load(Ordering::Acquire) <= seen {
                        std::thread::yield_now();
                    }
                    seen = consumer_rounds.load(Ordering::Acquire);
                }
                let t: [i64; 4] = std::array::from_fn(|i| (batch * 4 + i as i64) * 1_000_000);
                let r = [0.01f32, 0.2, -0.05].repeat(4);
                // SAFETY: 4 times and 12 rates.
                let code =
                    unsafe { gyrofuse_engine_push_gyro(engine.get(), t.as_ptr(), r.as_ptr(), 4) };
                match code {
                    GYROFUSE_OK => {}
                    GYROFUSE_GYRO_QUEUE_FULL => full += 1,
                    other => panic!("{other:?}"),
                }
                pushed_until.store(t[3], Ordering::Relaxed);
            }
            done.store(true, Ordering::Release);
            full
        });
        let consumer = s.spawn(|| {
            let (mut frame, mut ok) = (0i64, 0u64);
            let mut h = vec![0.0f64; 14 * 9];
            let mut f = vec![0.0f32; 200 * 150 * 2];
            let mut written = 0;
            while !done.load(Ordering::Acquire) {
                consumer_rounds.fetch_add(1, Ordering::Release);
                frame += 1;
                // A frame 100 ms before the newest sample pushed: usually covered.
                let t = (pushed_until.load(Ordering::Relaxed) - 100_000_000).max(0);
                // SAFETY: valid pointers and lengths.
                unsafe {
                    assert_eq!(
                        gyrofuse_engine_push_frame(engine.get(), frame, t, 1_000_000, -1),
                        GYROFUSE_OK
                    );
                    if frame > 1 {
                        let a = gyrofuse_engine_homographies(
                            engine.get(),
                            frame - 1,
                            frame,
                            h.as_mut_ptr(),
                            h.len(),
                            &mut written,
                        );
                        let b = gyrofuse_engine_field(
                            engine.get(),
                            frame - 1,
                            frame,
                            2,
                            0,
                            f.as_mut_ptr(),
                            f.len(),
                            200,
                            150,
                            400,
                        );
                        // Samples the full ring dropped (counted below) leave a gap in the
                        // history, and a pair across it is refused as a gap: also correct.
                        let fine =
                            |r| matches!(r, GYROFUSE_OK | GYROFUSE_NOT_COVERED | GYROFUSE_GAP);
                        assert!(fine(a), "{a:?}");
                        assert!(fine(b), "{b:?}");
                        ok += u64::from(a == GYROFUSE_OK);
                    }
                }
            }
            ok
        });
        (producer.join().unwrap(), consumer.join().unwrap())
    });
    let mut st = gyrofuse_stats::default();
    // SAFETY: valid pointers.
    assert_eq!(unsafe { gyrofuse_engine_stats(engine.get(), &mut st) }, GYROFUSE_OK);
    assert_eq!(st.accepted + st.queue_dropped, samples as u64, "{st:?}");
    assert_eq!((st.rejected, st.duplicates), (0, 0));
    // A push that found the ring full dropped at least one sample, and only such pushes drop.
    assert_eq!(full > 0, st.queue_dropped > 0, "{full} full pushes, {st:?}");
    assert!(st.queue_dropped >= full);
    eprintln!("{computed} pairs computed while pushing; {st:?}");
    assert!(computed > 0, "the consumer computed pairs while the producer pushed");
    // SAFETY: from gyrofuse_engine_new, no other call running.
    unsafe { gyrofuse_engine_free(engine.get()) };
}
