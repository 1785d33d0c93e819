//! `capi`: random sequences of C ABI calls through the real exported functions of gyrofuse-ffi
//! (`gyrofuse_engine_*`), as a state machine checked against a model of what each call must
//! return and of the counters (issue 24).
//!
//! Each input byte pair is one call: gyro pushes of a few samples (good, negative, non-finite,
//! absurd, far-future, late, a jump of seconds), frames, homographies (also with `written`
//! inside `out`), statistics, resets, and a free followed by a new engine. The model knows the
//! push-time checks (their order and the plausibility window), the queue's capacity, which
//! calls drain it, which frames are remembered, and that outputs are untouched on error; at
//! every `stats` call the counters must equal the model's and account for every sample.

use gyrofuse::capi::*;
use gyrofuse::config::gyrofuse_config;
use gyrofuse::engine::{GYROFUSE_MAX_SAMPLE_LEAD_NS, gyrofuse_stats};
use gyrofuse::gyrofuse_result::{self, *};
use gyrofuse::queue::QUEUE_CAPACITY;

/// What the model expects of the engine.
#[derive(Default)]
struct Model {
    newest: Option<i64>,
    newest_frame: Option<i64>,
    candidate: Option<i64>,
    queued: usize,
    pushed_ok: u64,
    push_rejected: u64,
    implausible: u64,
    queue_full: u64,
    resets: u64,
    frames: Vec<i64>,
    t: i64,
}

impl Model {
    /// The code of one sample at push, and the model's state after it.
    fn push(&mut self, t: i64, rate: [f32; 3]) -> gyrofuse_result {
        let code = if t < 0 {
            GYROFUSE_GYRO_NEGATIVE_TIMESTAMP
        } else if !rate.iter().all(|r| r.is_finite()) {
            GYROFUSE_GYRO_NON_FINITE_RATE
        } else if rate.iter().any(|r| r.abs() > 70.0) {
            GYROFUSE_GYRO_ABSURD_RATE
        } else {
            let reference = self.newest.max(self.newest_frame);
            let lead = |from: i64| t <= from.saturating_add(GYROFUSE_MAX_SAMPLE_LEAD_NS);
            let ok = reference.is_none_or(lead) || self.candidate.is_some_and(|c| t > c && lead(c));
            self.candidate = (!ok).then_some(t);
            if ok {
                self.newest = Some(self.newest.map_or(t, |n| n.max(t)));
                if self.queued == QUEUE_CAPACITY {
                    self.queue_full += 1;
                    return GYROFUSE_GYRO_QUEUE_FULL;
                }
                self.queued += 1;
                self.pushed_ok += 1;
                return GYROFUSE_OK;
            }
            self.implausible += 1;
            GYROFUSE_GYRO_IMPLAUSIBLE_TIME
        };
        self.push_rejected += 1;
        code
    }
}

fn config() -> gyrofuse_config {
    gyrofuse_config {
        stream_width: 160,
        stream_height: 120,
        intrinsics_at_stream_size: 1,
        stream_intrinsics: [115.0, 115.0, 80.0, 60.0, 0.0],
        readout_ns: 10_000_000,
        history_capacity: 2048,
        ..gyrofuse_config::DEFAULT
    }
}

fn new_engine() -> *mut gyrofuse_engine {
    let mut e = core::ptr::null_mut();
    // SAFETY: valid pointers.
    assert_eq!(unsafe { gyrofuse_engine_new(&config(), &mut e) }, GYROFUSE_OK);
    e
}

/// The fuzz entry.
pub fn fuzz_capi(data: &[u8]) {
    let mut e = new_engine();
    let mut m = Model { t: 1_000_000_000, ..Model::default() };
    for op in data.chunks(2) {
        let (kind, arg) = (op[0], op.get(1).copied().unwrap_or(0));
        // SAFETY (every call below): `e` is live, every pointer valid for its length.
        match kind % 8 {
            0..=2 => {
                let n = usize::from(arg % 6) + 1;
                let mut t = Vec::with_capacity(n);
                let mut r = Vec::with_capacity(3 * n);
                for k in 0..n {
                    let pick = arg.rotate_left(k as u32) ^ kind;
                    // The clock moves on by 1 ms or jumps 2 s; the odd sample is negative, far
                    // in the future or 5 ms late.
                    let sample = match pick % 16 {
                        0 => -1 - m.t,
                        1 => i64::MAX,
                        2 => {
                            m.t += 2_000_000_000;
                            m.t
                        }
                        3 => m.t - 5_000_000,
                        _ => {
                            m.t += 1_000_000;
                            m.t
                        }
                    };
                    t.push(sample);
                    let rate = match pick / 16 % 8 {
                        0 => [f32::NAN, 0.0, 0.0],
                        1 => [100.0, 0.0, 0.0],
                        _ => [0.01 * f32::from(pick), -0.02, 0.03],
                    };
                    r.extend(rate);
                }
                // Every sample through the model (collected first: `find` alone would stop at the
                // first refusal), then the first refusal.
                let codes: Vec<_> = t
                    .iter()
                    .zip(r.chunks(3))
                    .map(|(t, r)| m.push(*t, [r[0], r[1], r[2]]))
                    .collect();
                let want = codes.into_iter().find(|c| !c.is_ok());
                let got = unsafe { gyrofuse_engine_push_gyro(e, t.as_ptr(), r.as_ptr(), n) };
                assert_eq!(got, want.unwrap_or(GYROFUSE_OK), "push {t:?} {r:?}");
            }
            3 => {
                let number = i64::from(arg % 8);
                let ts = m.t - 40_000_000 + i64::from(arg) * 100_000;
                let got = unsafe { gyrofuse_engine_push_frame(e, number, ts, 2_000_000, -1) };
                if ts < 0 {
                    assert_eq!(got, GYROFUSE_BAD_FRAME, "refused before it drains the queue");
                } else {
                    assert_eq!(got, GYROFUSE_OK);
                    m.queued = 0;
                    m.frames.push(number);
                    m.newest_frame = Some(m.newest_frame.map_or(ts, |f| f.max(ts)));
                }
            }
            4 => {
                let (a, b) = (i64::from(arg % 8), i64::from(arg / 8 % 8));
                let mut out = [7.0f64; 14 * 9 + 1];
                let mut written = 99usize;
                if arg & 0x80 != 0 {
                    let inside = out.as_mut_ptr().wrapping_add(3).cast::<usize>();
                    let got = unsafe {
                        gyrofuse_engine_homographies(e, a, b, out.as_mut_ptr(), out.len(), inside)
                    };
                    assert_eq!(got, GYROFUSE_BAD_BUFFER);
                    assert!(out.iter().all(|v| *v == 7.0), "out touched by a refused call");
                    continue;
                }
                let got = unsafe {
                    gyrofuse_engine_homographies(e, a, b, out.as_mut_ptr(), out.len(), &mut written)
                };
                m.queued = 0;
                let remembered = |n: i64| m.frames.iter().rev().take(64).any(|f| *f == n);
                if !(remembered(a) && remembered(b)) {
                    assert_eq!(got, GYROFUSE_UNKNOWN_FRAME);
                }
                if got.is_ok() {
                    assert_eq!(written, 14 * 9);
                    assert_eq!(out[14 * 9], 7.0, "beyond what was written");
                    assert!(out[..14 * 9].iter().all(|v| v.is_finite()));
                } else {
                    assert!(
                        [
                            GYROFUSE_UNKNOWN_FRAME,
                            GYROFUSE_NOT_COVERED,
                            GYROFUSE_GAP,
                            GYROFUSE_BAD_FRAME
                        ]
                        .contains(&got)
                    );
                    assert!(
                        written == 99 && out.iter().all(|v| *v == 7.0),
                        "outputs touched on error"
                    );
                }
            }
            5 => {
                let mut s = gyrofuse_stats::default();
                assert_eq!(unsafe { gyrofuse_engine_stats(e, &mut s) }, GYROFUSE_OK);
                m.queued = 0;
                assert_eq!(
                    s.accepted + s.duplicates + s.rejected,
                    m.pushed_ok + m.push_rejected,
                    "{s:?}"
                );
                assert_eq!(
                    (s.implausible, s.queue_dropped, s.resets),
                    (m.implausible, m.queue_full, m.resets)
                );
                assert_eq!((s.concurrent_pushes, s.queue_resets), (0, 0));
                assert_eq!(s.frames_held, m.frames.len().min(64) as u64);
                assert!(s.held <= 2048 && s.held + s.dropped_oldest <= s.accepted);
            }
            6 => {
                assert_eq!(unsafe { gyrofuse_engine_reset(e) }, GYROFUSE_OK);
                m = Model { t: m.t, resets: m.resets + 1, ..keep_counts(&m) };
            }
            _ => {
                if arg % 4 == 0 {
                    assert_eq!(unsafe { gyrofuse_engine_free(e) }, GYROFUSE_OK);
                    e = new_engine();
                    m = Model { t: m.t, ..Model::default() };
                }
            }
        }
    }
    // SAFETY: live.
    assert_eq!(unsafe { gyrofuse_engine_free(e) }, GYROFUSE_OK);
}

/// The model after a reset: counters kept, history, frames, queue and references gone.
fn keep_counts(m: &Model) -> Model {
    Model {
        pushed_ok: m.pushed_ok,
        push_rejected: m.push_rejected,
        implausible: m.implausible,
        queue_full: m.queue_full,
        ..Model::default()
    }
}
