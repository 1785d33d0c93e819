//! The engine behind the C API, as safe Rust: a gyro queue the sensor thread fills without
//! waiting, and the core engine plus the last [`FRAME_HISTORY`] frames behind a mutex that only
//! compute-side calls take. Every compute-side call first drains the queue into the core
//! history, so samples reach the history in push order.
//!
//! Memory: allocations at creation only (the engine, the core engine, the queue; see
//! [`Engine::new`] for the helper thread that builds them), none after. The footprint per engine
//! ([`Engine::footprint_bytes`]) is the core history of the configured capacity (2048, 8192 or
//! 16384 samples × 32 bytes: 64, 256 or 512 KiB), the queue of [`QUEUE_CAPACITY`] (4096) × 24
//! bytes = 96 KiB, 64 frames × 40 bytes, and a few hundred bytes of camera model and counters:
//! about 163, 355 or 611 KiB. An engine made with sync ([`Engine::new_with_sync`]) also holds
//! the estimator, the tracker's workspace and a match buffer ([`SyncState::footprint_bytes`],
//! about 1.9 MiB for planes up to 400 × 300 and the default history), allocated at creation too.
//!
//! Sync (`sync_*`) is compute side. The sync state has its own lock, taken before the compute
//! lock (never the other way round): pairs and estimates run under it, taking the compute lock
//! only to read frames and to copy the gyro history, so that a long estimate never holds up
//! the per-frame calls. An applied estimate is kept as an offset and
//! a readout beside the core engine, whose camera keeps the configured offset: every frame is
//! handed to the core with its timestamp moved by the change of offset and the estimated
//! readout as its skew, which is exact, since the core only ever adds the offset to a frame's
//! timestamp.
//!
//! Checks that need no history (negative time, non-finite or absurd rate, a time outside the
//! plausibility window) happen at push time and are reported to the pusher; ordering and
//! duplicate checks need the history and happen at drain time: they appear in the statistics
//! only.
//!
//! One producer at a time is enforced: a push while another thread is inside a push on the same
//! engine queues nothing and returns `GYROFUSE_GYRO_CONCURRENT_PRODUCER` (see [`crate::queue`]).
//!
//! The plausibility window: a sample more than [`GYROFUSE_MAX_SAMPLE_LEAD_NS`] after the
//! reference (the newest plausible sample pushed, queued or dropped for a full queue, or the newest
//! frame on the gyro clock, whichever is
//! later) is refused with `GYROFUSE_GYRO_IMPLAUSIBLE_TIME`, unless it follows, by at most that
//! lead, a sample refused that way just before it: one far-future sample (t = INT64_MAX) is
//! refused alone, while a real jump (a sensor paused for a minute) costs one sample. Before the
//! first sample and the first frame there is no reference. A clock that jumps is
//! [`Engine::reset`]'s case.

use std::sync::atomic::{AtomicI64, AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard, PoisonError};

use gyrofuse_core::log::{GyroKind, sensor_event};
use gyrofuse_core::warp::{Border, Pixel, Plane, PlaneMut};
use gyrofuse_core::{FieldDirection, Frame, GyroRejectReason, GyroSample, PatchHomographies};

use crate::alloc::{try_box, try_zeroed};
use crate::config::gyrofuse_config;
use crate::queue::{GyroQueue, Pop, Producer, QUEUE_CAPACITY, RawSample};
use crate::result::gyrofuse_result::{self, *};
use crate::sync::{SyncState, gyrofuse_point_match, gyrofuse_sync_config, gyrofuse_sync_estimate};

/// Frames remembered for pairs: the last 64 pushed (2 s at 30 fps).
pub const FRAME_HISTORY: usize = 64;

/// `direction`: the field maps frame a's pixels to where they are in frame b.
pub const GYROFUSE_DIRECTION_FORWARD: i32 = 0;
/// `direction`: the field maps frame b's pixels back to frame a.
pub const GYROFUSE_DIRECTION_BACKWARD: i32 = 1;
/// `direction`: the forward field negated (the authors' convention).
pub const GYROFUSE_DIRECTION_NEGATED_FORWARD: i32 = 2;

/// The plausibility window at push: a gyro sample may lead the newest sample pushed (or the
/// newest frame, on the gyro clock) by at most this much, ns (1 s).
pub const GYROFUSE_MAX_SAMPLE_LEAD_NS: i64 = 1_000_000_000;

/// The largest |`gyro_time_offset_ns`| a configuration may have, ns (2^62, about 146 years):
/// a larger offset overflows every frame's window (`GYROFUSE_BAD_FRAME` forever).
pub const GYROFUSE_MAX_TIME_OFFSET_NS: i64 = 4_611_686_018_427_387_904;

/// The engine's magic word while it is live; cleared by `gyrofuse_engine_free`.
pub(crate) const MAGIC: u64 = u64::from_le_bytes(*b"gyrofuse");
/// The word `gyrofuse_engine_free` leaves behind.
const FREED: u64 = u64::from_le_bytes(*b"freed!!!");
/// No time yet (producer reference, frame reference, refused candidate).
const NO_TIME: i64 = i64::MIN;

/// `border`: a tap outside the source reads `border_value` in every channel.
pub const GYROFUSE_BORDER_CONSTANT: i32 = 0;
/// `border`: a tap outside the source reads the nearest edge pixel.
pub const GYROFUSE_BORDER_REPLICATE: i32 = 1;

/// Push and history counters, as `gyrofuse_engine_stats` gives them.
#[allow(non_camel_case_types)] // The C name.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct gyrofuse_stats {
    /// Samples stored in the history.
    pub accepted: u64,
    /// Exact repeats of a held sample, ignored.
    pub duplicates: u64,
    /// Samples refused: at push (negative time, non-finite or absurd rate, implausible time,
    /// bad event record) or at drain (out of order, conflicting duplicate).
    pub rejected: u64,
    /// Oldest samples overwritten by the full history.
    pub dropped_oldest: u64,
    /// Samples dropped because the sensor queue was full.
    pub queue_dropped: u64,
    /// Accepted samples that followed a gap above `max_gap_ns`.
    pub gaps: u64,
    /// Longest spacing between consecutive accepted samples, ns.
    pub longest_spacing_ns: i64,
    /// Samples in the history now.
    pub held: u64,
    /// Frames remembered now (at most 64).
    pub frames_held: u64,
    /// Push calls refused because another thread was pushing at the same time (nothing of
    /// them was queued, so they are in no other counter).
    pub concurrent_pushes: u64,
    /// Samples refused as outside the plausibility window (also counted in `rejected`).
    pub implausible: u64,
    /// Times the drain found the sensor queue's indices impossible and emptied it (a bug or
    /// memory corruption; the queued samples are lost, uncounted elsewhere).
    pub queue_resets: u64,
    /// `gyrofuse_engine_reset` calls.
    pub resets: u64,
}

/// The engine. `Sync`: push calls from one producer thread at a time (a second is refused),
/// compute calls from any threads.
#[derive(Debug)]
#[repr(C)] // `magic` first, where a freed block's first word is.
pub struct Engine {
    /// [`MAGIC`] while live: what `gyrofuse_engine_*` check on entry (best effort). First, so
    /// that it can be read through a raw pointer without a reference to the whole engine.
    pub(crate) magic: AtomicU64,
    queue: GyroQueue,
    max_abs_rate: f64,
    uncalibrated: bool,
    push_rejected: AtomicU64,
    queue_dropped: AtomicU64,
    concurrent_pushes: AtomicU64,
    implausible: AtomicU64,
    queue_resets: AtomicU64,
    resets: AtomicU64,
    /// Bumped by every reset; the producer forgets its references when it sees a new value.
    reset_epoch: AtomicU64,
    /// The newest frame's start on the gyro clock, ns, or [`NO_TIME`] (compute side writes).
    newest_frame_ns: AtomicI64,
    /// The producer's own state; only the holder of the queue's producer flag touches it.
    window: Window,
    compute: Mutex<Compute>,
    /// The estimator and its buffers (`gyrofuse_engine_new_with_sync`), or `None`. Locked
    /// before `compute` when both are needed.
    sync: Option<Mutex<Box<SyncState>>>,
}

/// The plausibility window's producer-side state (atomics only so that `Engine` is `Sync`;
/// the producer flag orders every access).
#[derive(Debug)]
struct Window {
    epoch: AtomicU64,
    newest_ns: AtomicI64,
    candidate_ns: AtomicI64,
}

/// The core engine at the configured history capacity (a const generic in the core).
#[derive(Debug)]
enum CoreEngine {
    Small(Box<gyrofuse_core::Engine<2048>>),
    Default(Box<gyrofuse_core::Engine<8192>>),
    Large(Box<gyrofuse_core::Engine<16384>>),
}

/// `$body` with `$e` bound to the core engine of `$c`, whatever its capacity.
macro_rules! with_core {
    ($c:expr, $e:ident => $body:expr) => {
        match $c {
            CoreEngine::Small($e) => $body,
            CoreEngine::Default($e) => $body,
            CoreEngine::Large($e) => $body,
        }
    };
}

impl CoreEngine {
    fn new(c: &crate::config::Checked) -> Result<Self, gyrofuse_result> {
        // Boxed at once, so the moves below are small.
        fn boxed<const N: usize>(
            c: &crate::config::Checked,
        ) -> Result<Box<gyrofuse_core::Engine<N>>, gyrofuse_result> {
            let e = gyrofuse_core::Engine::new(c.camera, c.settings, c.history)
                .map_err(|_| GYROFUSE_BAD_CONFIG)?;
            try_box(e).ok_or(GYROFUSE_OUT_OF_MEMORY)
        }
        Ok(match c.history_capacity {
            2048 => Self::Small(boxed(c)?),
            8192 => Self::Default(boxed(c)?),
            16384 => Self::Large(boxed(c)?),
            _ => return Err(GYROFUSE_BAD_CONFIG),
        })
    }
}

#[derive(Debug)]
struct Compute {
    core: CoreEngine,
    frames: [Option<Frame>; FRAME_HISTORY],
    next_frame: usize,
    readout_ns: i64,
    patches: usize,
    /// The offset and readout `gyrofuse_engine_sync_apply` set, or `None` (the configured
    /// offset and each frame's own skew).
    applied: Option<Applied>,
}

/// An applied sync estimate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Applied {
    offset_ns: i64,
    readout_ns: i64,
}

impl Engine {
    /// Heap bytes of one engine whose history holds `capacity` samples (2048, 8192 or 16384):
    /// its box, the core engine's box and the queue; 0 for an unsupported capacity.
    pub const fn footprint_bytes(capacity: u32) -> usize {
        let core = match capacity {
            2048 => size_of::<gyrofuse_core::Engine<2048>>(),
            8192 => size_of::<gyrofuse_core::Engine<8192>>(),
            16384 => size_of::<gyrofuse_core::Engine<16384>>(),
            _ => return 0,
        };
        size_of::<Self>() + core + QUEUE_CAPACITY * size_of::<(i64, [u32; 3])>()
    }

    /// Stack of the helper thread that builds an engine (see [`Engine::new`]).
    const BUILD_STACK_BYTES: usize = 8 << 20;

    /// A new engine for `config`, on the heap.
    ///
    /// The core engine (256 KiB) has no in-place constructor: it is built by value and moved,
    /// which on x86-64 fitted a 1 MiB thread stack in a release build and needed between 1.5
    /// and 2 MiB in a debug build (measured with threads of given stack sizes). A camera HAL thread
    /// may have less, so the engine is built on a short-lived
    /// helper thread with an 8 MiB stack, at the cost of one thread start per creation. If no
    /// thread can be started the creation fails with `GYROFUSE_INTERNAL` rather than risk the
    /// caller's stack (an overflow there could not be caught).
    pub fn new(config: &gyrofuse_config) -> Result<Box<Self>, gyrofuse_result> {
        Self::new_with_sync(config, None)
    }

    /// As [`Engine::new`], with on-line sync when `sync` is given: the estimator, the
    /// tracker's workspace for the largest plane and the match buffer are allocated here,
    /// once ([`SyncState::footprint_bytes`]).
    pub fn new_with_sync(
        config: &gyrofuse_config,
        sync: Option<&gyrofuse_sync_config>,
    ) -> Result<Box<Self>, gyrofuse_result> {
        let (config, sync) = (*config, sync.copied());
        let built = std::thread::Builder::new()
            .name("gyrofuse-new".into())
            .stack_size(Self::BUILD_STACK_BYTES)
            .spawn(move || Self::build(&config, sync.as_ref()));
        match built {
            Ok(handle) => handle.join().unwrap_or(Err(GYROFUSE_PANIC)),
            Err(_) => Err(GYROFUSE_INTERNAL),
        }
    }

    fn build(
        config: &gyrofuse_config,
        sync: Option<&gyrofuse_sync_config>,
    ) -> Result<Box<Self>, gyrofuse_result> {
        let c = config.check()?;
        let sync = sync
            .map(|s| SyncState::new(s, c.history_capacity, c.history))
            .transpose()?
            .map(Mutex::new);
        let core = CoreEngine::new(&c)?;
        let queue = GyroQueue::try_new().ok_or(GYROFUSE_OUT_OF_MEMORY)?;
        try_box(Self {
            magic: AtomicU64::new(MAGIC),
            queue,
            max_abs_rate: c.history.max_abs_rate,
            uncalibrated: c.uncalibrated,
            push_rejected: AtomicU64::new(0),
            queue_dropped: AtomicU64::new(0),
            concurrent_pushes: AtomicU64::new(0),
            implausible: AtomicU64::new(0),
            queue_resets: AtomicU64::new(0),
            resets: AtomicU64::new(0),
            reset_epoch: AtomicU64::new(0),
            newest_frame_ns: AtomicI64::new(NO_TIME),
            window: Window {
                epoch: AtomicU64::new(0),
                newest_ns: AtomicI64::new(NO_TIME),
                candidate_ns: AtomicI64::new(NO_TIME),
            },
            compute: Mutex::new(Compute {
                core,
                frames: [None; FRAME_HISTORY],
                next_frame: 0,
                readout_ns: c.readout_ns,
                patches: c.settings.layout.count(),
                applied: None,
            }),
            sync,
        })
        .ok_or(GYROFUSE_OUT_OF_MEMORY)
    }

    /// Whether this is a live engine: its magic word is there. Best effort: a freed engine's
    /// memory may have been reused and hold anything (docs/c-api.md).
    pub fn is_live(&self) -> bool {
        self.magic.load(Ordering::Acquire) == MAGIC
    }

    /// Clears the magic word before the engine is freed; `false` if it was not live (a second
    /// free), in which case the caller must not free it.
    pub fn retire(&self) -> bool {
        self.magic.compare_exchange(MAGIC, FREED, Ordering::AcqRel, Ordering::Acquire).is_ok()
    }

    /// The right to push, or the code that refuses a second concurrent producer (counted).
    fn producer(&self) -> Result<Producer<'_, QUEUE_CAPACITY>, gyrofuse_result> {
        let Some(p) = self.queue.producer() else {
            self.concurrent_pushes.fetch_add(1, Ordering::Relaxed);
            return Err(GYROFUSE_GYRO_CONCURRENT_PRODUCER);
        };
        let epoch = self.reset_epoch.load(Ordering::Acquire);
        if self.window.epoch.load(Ordering::Relaxed) != epoch {
            self.window.epoch.store(epoch, Ordering::Relaxed);
            self.window.newest_ns.store(NO_TIME, Ordering::Relaxed);
            self.window.candidate_ns.store(NO_TIME, Ordering::Relaxed);
        }
        Ok(p)
    }

    /// Whether a sample at `t` (>= 0) is inside the plausibility window (module docs); notes
    /// a refused time as the candidate a following sample may confirm. Producer side.
    fn plausible(&self, t: i64) -> bool {
        let w = &self.window;
        let reference =
            w.newest_ns.load(Ordering::Relaxed).max(self.newest_frame_ns.load(Ordering::Relaxed));
        let candidate = w.candidate_ns.load(Ordering::Relaxed);
        let ok = reference == NO_TIME
            || t <= reference.saturating_add(GYROFUSE_MAX_SAMPLE_LEAD_NS)
            || (candidate != NO_TIME
                && t > candidate
                && t <= candidate.saturating_add(GYROFUSE_MAX_SAMPLE_LEAD_NS));
        w.candidate_ns.store(if ok { NO_TIME } else { t }, Ordering::Relaxed);
        ok
    }

    /// Producer side: queues gyro samples `t_ns[i]` (ns, CLOCK_BOOTTIME) with rates
    /// `rates_xyz[3i..3i+3]` (rad/s, device axes). Wait-free. Every acceptable sample is
    /// queued; the result is the code of the first sample that was not (or OK).
    pub fn push_gyro(&self, t_ns: &[i64], rates_xyz: &[f32]) -> gyrofuse_result {
        if rates_xyz.len() != t_ns.len().saturating_mul(3) {
            return GYROFUSE_BAD_LENGTH;
        }
        let p = match self.producer() {
            Ok(p) => p,
            Err(code) => return code,
        };
        let mut first = GYROFUSE_OK;
        for (t, r) in t_ns.iter().zip(rates_xyz.chunks_exact(3)) {
            let rate = [r.first(), r.get(1), r.get(2)].map(|v| v.copied().unwrap_or(f32::NAN));
            let code = self.push_one(&p, RawSample { t_ns: *t, rate });
            if first.is_ok() {
                first = code;
            }
        }
        first
    }

    /// Producer side: queues the gyroscope events among back-to-back 104-byte `ASensorEvent`
    /// records (the configured sensor type; others are skipped). Wait-free.
    pub fn push_sensor_events(&self, bytes: &[u8]) -> gyrofuse_result {
        if !bytes.len().is_multiple_of(sensor_event::RECORD_LEN) {
            return GYROFUSE_BAD_LENGTH;
        }
        let wanted = if self.uncalibrated { GyroKind::Uncalibrated } else { GyroKind::Calibrated };
        let p = match self.producer() {
            Ok(p) => p,
            Err(code) => return code,
        };
        let mut first = GYROFUSE_OK;
        for chunk in bytes.chunks_exact(sensor_event::RECORD_LEN) {
            let code = match chunk
                .first_chunk::<{ sensor_event::RECORD_LEN }>()
                .map(sensor_event::decode)
            {
                Some(Ok(Some((s, kind)))) if kind == wanted => {
                    // The rates were f32 in the record; the cast back is exact.
                    self.push_one(&p, RawSample { t_ns: s.t_ns, rate: s.rate.map(|v| v as f32) })
                }
                Some(Ok(_)) => GYROFUSE_OK,
                Some(Err(_)) | None => {
                    self.push_rejected.fetch_add(1, Ordering::Relaxed);
                    GYROFUSE_GYRO_BAD_EVENT
                }
            };
            if first.is_ok() {
                first = code;
            }
        }
        first
    }

    /// Compute side: remembers frame `number`'s capture result (ns); a negative skew means the
    /// configured `readout_ns`. Drains the gyro queue.
    pub fn push_frame(
        &self,
        number: i64,
        timestamp_ns: i64,
        exposure_ns: i64,
        skew_ns: i64,
    ) -> gyrofuse_result {
        let mut c = self.lock();
        let skew = if skew_ns < 0 { c.readout_ns } else { skew_ns };
        let Ok(number) = u64::try_from(number) else { return GYROFUSE_BAD_FRAME };
        let frame = Frame { number, timestamp_ns, exposure_ns, rolling_shutter_skew_ns: skew };
        let offset = c.offset_ns();
        if frame.validate_with_offset(offset).is_err() || c.effective(frame).is_err() {
            return GYROFUSE_BAD_FRAME;
        }
        let at = c.next_frame % FRAME_HISTORY;
        if let Some(slot) = c.frames.get_mut(at) {
            *slot = Some(frame);
        }
        c.next_frame = (at + 1) % FRAME_HISTORY;
        // Validated above: the sum does not overflow.
        self.newest_frame_ns.fetch_max(timestamp_ns.saturating_add(offset), Ordering::Relaxed);
        self.drain(&mut c);
        GYROFUSE_OK
    }

    /// Compute side: starts over after a clock jump: forgets the queued and held gyro samples,
    /// the frames and the plausibility window's references. The counters stay, and count the
    /// queued samples too (they are drained into the history before it is cleared). A push
    /// racing the reset may land on either side of it.
    pub fn reset(&self) {
        let mut sync = self.sync_lock();
        let mut c = self.lock();
        self.reset_epoch.fetch_add(1, Ordering::Release);
        self.newest_frame_ns.store(NO_TIME, Ordering::Relaxed);
        self.drain(&mut c);
        with_core!(&mut c.core, e => e.clear_history());
        c.frames = [None; FRAME_HISTORY];
        c.next_frame = 0;
        if let Some(sync) = sync.as_mut() {
            sync.estimator.clear();
        }
        self.resets.fetch_add(1, Ordering::Relaxed);
    }

    /// Compute side: the per-patch homographies of frames `a` → `b` into `out`, 9 per patch,
    /// row-major, `H[2][2] = 1`; returns how many values were written. `out` is untouched on error.
    pub fn homographies(&self, a: i64, b: i64, out: &mut [f64]) -> Result<usize, gyrofuse_result> {
        let mut c = self.lock();
        self.drain(&mut c);
        let needed = c.patches * 9;
        if out.len() < needed {
            return Err(GYROFUSE_BUFFER_TOO_SMALL);
        }
        let (fa, fb) = (c.frame(a)?, c.frame(b)?);
        let h: PatchHomographies = with_core!(&c.core, e => e.patch_homographies(&fa, &fb))?;
        let mut written = 0;
        for (dst, m) in out.chunks_exact_mut(9).zip(h.homographies()) {
            dst.copy_from_slice(&m);
            written += 9;
        }
        Ok(written)
    }

    /// Compute side: the dense field of frames `a` → `b` at pyramid `level` into `out`
    /// (interleaved u, v floats; `stride` floats per row).
    #[allow(clippy::too_many_arguments)] // The C call's arguments, one each.
    pub fn field(
        &self,
        a: i64,
        b: i64,
        level: u32,
        direction: i32,
        out: &mut [f32],
        width: u32,
        height: u32,
        stride: usize,
    ) -> Result<(), gyrofuse_result> {
        let direction = match direction {
            GYROFUSE_DIRECTION_FORWARD => FieldDirection::Forward,
            GYROFUSE_DIRECTION_BACKWARD => FieldDirection::Backward,
            GYROFUSE_DIRECTION_NEGATED_FORWARD => FieldDirection::NegatedForward,
            _ => return Err(GYROFUSE_BAD_DIRECTION),
        };
        let mut c = self.lock();
        self.drain(&mut c);
        let (fa, fb) = (c.frame(a)?, c.frame(b)?);
        let (w, h) = (width as usize, height as usize);
        with_core!(&c.core, e => e.write_field(&fa, &fb, level, direction, out, w, h, stride))?;
        Ok(())
    }

    /// Compute side: frame `a`'s image plane `src` (at pyramid `level`) resampled onto frame
    /// `b`'s pixel grid in `dst`, bilinear (see [`gyrofuse_core::warp::warp_plane`]): how a
    /// frame is aligned onto the next. `border` is a `GYROFUSE_BORDER_*` value. `dst` is
    /// untouched on error.
    #[allow(clippy::too_many_arguments)] // The C call's arguments, one each.
    pub fn warp<T: Pixel>(
        &self,
        a: i64,
        b: i64,
        level: u32,
        src: &Plane<'_, T>,
        dst: &mut PlaneMut<'_, T>,
        border: i32,
        border_value: T,
    ) -> Result<(), gyrofuse_result> {
        let border = match border {
            GYROFUSE_BORDER_CONSTANT => Border::Constant(border_value),
            GYROFUSE_BORDER_REPLICATE => Border::Replicate,
            _ => return Err(GYROFUSE_BAD_BORDER),
        };
        let mut c = self.lock();
        self.drain(&mut c);
        let (fa, fb) = (c.frame(a)?, c.frame(b)?);
        with_core!(&c.core, e => e.warp(&fa, &fb, level, src, dst, border))?;
        Ok(())
    }

    /// Compute side: the GyroFlow+ network on frames `a` → `b`: the forward gyro field at the
    /// stream size (level 0) from this engine, then the network on the two RGB8 frames (the
    /// stream's size) into `out`. The engine's lock is held for the gyro field only, not for the
    /// network. `out` is untouched on error.
    pub fn fused_flow(
        &self,
        network: &crate::network::Network,
        a: i64,
        b: i64,
        frame_a: crate::network::Rgb8<'_>,
        frame_b: crate::network::Rgb8<'_>,
        out: crate::network::Outputs<'_>,
    ) -> Result<(), crate::network::ModelError> {
        use crate::network::ModelError;
        let mode = with_core!(&self.lock().core, e => e.settings().mode);
        if mode != network.field_mode() {
            return Err(ModelError::new(
                GYROFUSE_MODEL_FIELD_MODE,
                format!(
                    "the engine's field mode is {mode:?}, the model was trained with {:?}",
                    network.field_mode()
                ),
            ));
        }
        frame_a.check("frame a")?;
        let (w, h) = (frame_a.width, frame_a.height);
        let Some(mut gyro) =
            w.checked_mul(h).and_then(|n| n.checked_mul(2)).and_then(try_zeroed::<f32>)
        else {
            return Err(ModelError::new(
                GYROFUSE_OUT_OF_MEMORY,
                format!("the gyro field of {w}×{h} pixels"),
            ));
        };
        let (wu, hu) = (u32::try_from(w), u32::try_from(h));
        let (Ok(wu), Ok(hu)) = (wu, hu) else {
            return Err(ModelError::new(
                GYROFUSE_SIZE_MISMATCH,
                format!("a frame of {w}×{h} pixels"),
            ));
        };
        self.field(a, b, 0, GYROFUSE_DIRECTION_FORWARD, &mut gyro, wu, hu, 2 * w).map_err(
            |code| {
                let why = code.message().to_string_lossy();
                ModelError::new(
                    code,
                    format!("the gyro field of frames {a} → {b} at {w}×{h}: {why}"),
                )
            },
        )?;
        network.run(frame_a, frame_b, &gyro, out)
    }

    /// Compute side: tracks luma plane `a` (frame `frame_a`) into `b` (frame `frame_b`),
    /// `width × height` px, rows `stride` bytes apart, and adds the pair to the estimator with
    /// the matches scaled by `scale` (stream px per plane px). Both frames must be among the
    /// last 64 pushed. Returns the matches the estimator kept.
    #[allow(clippy::too_many_arguments)] // The C call's arguments, one each.
    pub fn sync_add_luma(
        &self,
        frame_a: i64,
        frame_b: i64,
        a: &[u8],
        b: &[u8],
        width: u32,
        height: u32,
        stride: usize,
        scale: f32,
    ) -> Result<usize, gyrofuse_result> {
        let mut sync = self.sync_lock();
        let sync = sync.as_mut().ok_or(GYROFUSE_SYNC_NOT_ENABLED)?;
        let (fa, fb, camera) = self.sync_pair(frame_a, frame_b)?;
        let n = sync.track(a, b, width as usize, height as usize, stride, scale)?;
        let SyncState { estimator, matches, .. } = &mut ***sync;
        let added = estimator.add_pair(&camera, &fa, &fb, matches.get(..n).unwrap_or(&[]))?;
        Ok(added.kept)
    }

    /// Compute side: adds frames `frame_a` → `frame_b` with matches `m` (stream px, at most
    /// [`crate::sync::GYROFUSE_SYNC_MAX_MATCHES`]). Returns the matches the estimator kept.
    pub fn sync_add_matches(
        &self,
        frame_a: i64,
        frame_b: i64,
        m: &[gyrofuse_point_match],
    ) -> Result<usize, gyrofuse_result> {
        let mut sync = self.sync_lock();
        let sync = sync.as_mut().ok_or(GYROFUSE_SYNC_NOT_ENABLED)?;
        let (fa, fb, camera) = self.sync_pair(frame_a, frame_b)?;
        let n = sync.take_matches(m)?;
        let SyncState { estimator, matches, .. } = &mut ***sync;
        let added = estimator.add_pair(&camera, &fa, &fb, matches.get(..n).unwrap_or(&[]))?;
        Ok(added.kept)
    }

    /// As [`Engine::sync_add_matches`] for matches as `{ax, ay, bx, by}` floats (the JNI's
    /// direct `FloatBuffer`).
    pub fn sync_add_matches_xy(
        &self,
        frame_a: i64,
        frame_b: i64,
        xy: &[f32],
    ) -> Result<usize, gyrofuse_result> {
        let mut sync = self.sync_lock();
        let sync = sync.as_mut().ok_or(GYROFUSE_SYNC_NOT_ENABLED)?;
        let (fa, fb, camera) = self.sync_pair(frame_a, frame_b)?;
        let n = sync.take_xy(xy)?;
        let SyncState { estimator, matches, .. } = &mut ***sync;
        let added = estimator.add_pair(&camera, &fa, &fb, matches.get(..n).unwrap_or(&[]))?;
        Ok(added.kept)
    }

    /// Compute side: the estimate from the held pairs on the engine's gyro history, searched
    /// around the engine's current offset. Bounded cost (see `gyrofuse_engine_sync_estimate`).
    pub fn sync_estimate(&self) -> Result<gyrofuse_sync_estimate, gyrofuse_result> {
        let mut sync = self.sync_lock();
        let sync = sync.as_mut().ok_or(GYROFUSE_SYNC_NOT_ENABLED)?;
        // With nothing held, too few pairs is the reason a HAL can act on (the core said
        // NoReadout before 2a9502a; the check costs nothing and keeps the answer whatever it
        // asks first).
        if sync.estimator.is_empty() {
            return Err(GYROFUSE_SYNC_TOO_FEW_PAIRS);
        }
        let camera = {
            let mut c = self.lock();
            self.drain(&mut c);
            with_core!(&c.core, e => sync.history.copy_from(e.history()));
            c.camera()
        };
        // The compute lock is free again: the per-frame calls go on during the estimate.
        let SyncState { estimator, history, .. } = &mut ***sync;
        Ok(history.estimate(estimator, &camera)?.into())
    }

    /// Compute side: from now on the camera's time base has `estimate`'s offset, and every
    /// frame used (held or pushed later) has its readout as skew. Needs no sync state: an
    /// estimate stored from an earlier session may be applied to any engine.
    pub fn sync_apply(&self, estimate: &gyrofuse_sync_estimate) -> Result<(), gyrofuse_result> {
        let max = GYROFUSE_MAX_TIME_OFFSET_NS;
        let (offset_ns, readout_ns) = (estimate.gyro_time_offset_ns, estimate.readout_ns);
        if !(-max..=max).contains(&offset_ns)
            || !(0..=gyrofuse_core::frame::MAX_SKEW_NS).contains(&readout_ns)
        {
            return Err(GYROFUSE_SYNC_BAD_ESTIMATE);
        }
        let mut c = self.lock();
        self.drain(&mut c);
        let before = c.applied;
        c.applied = Some(Applied { offset_ns, readout_ns });
        // A held frame that the new time base makes impossible refuses the whole estimate.
        let all_fine = c
            .frames
            .iter()
            .flatten()
            .all(|f| f.validate_with_offset(offset_ns).is_ok() && c.effective(*f).is_ok());
        if !all_fine {
            c.applied = before;
            return Err(GYROFUSE_SYNC_BAD_ESTIMATE);
        }
        let newest = c
            .frames
            .iter()
            .flatten()
            .map(|f| f.timestamp_ns.saturating_add(offset_ns))
            .max()
            .unwrap_or(NO_TIME);
        self.newest_frame_ns.fetch_max(newest, Ordering::Relaxed);
        Ok(())
    }

    /// Compute side: starts sync over: forgets the held pairs and any applied estimate (back
    /// to the configured offset and each frame's own skew).
    pub fn sync_reset(&self) {
        let mut sync = self.sync_lock();
        if let Some(sync) = sync.as_mut() {
            sync.estimator.clear();
        }
        let mut c = self.lock();
        self.drain(&mut c);
        c.applied = None;
    }

    /// Compute side: pairs the estimator holds (0 without sync).
    pub fn sync_pairs(&self) -> usize {
        self.sync_lock().as_ref().map_or(0, |s| s.estimator.len())
    }

    /// The sync state, locked (`None` without sync): taken before the compute lock.
    fn sync_lock(&self) -> Option<MutexGuard<'_, Box<SyncState>>> {
        self.sync.as_ref().map(|m| m.lock().unwrap_or_else(PoisonError::into_inner))
    }

    /// Frames `a`, `b` and the camera for a sync pair (see [`Compute::sync_pair`]), under the
    /// compute lock for as long as it takes to read them.
    fn sync_pair(
        &self,
        a: i64,
        b: i64,
    ) -> Result<(Frame, Frame, gyrofuse_core::CameraModel), gyrofuse_result> {
        let mut c = self.lock();
        self.drain(&mut c);
        c.sync_pair(a, b)
    }

    /// Compute side: the counters, after draining the queue.
    pub fn stats(&self) -> gyrofuse_stats {
        let mut c = self.lock();
        self.drain(&mut c);
        let (s, held) = with_core!(&c.core, e => (*e.stats(), e.history().len()));
        gyrofuse_stats {
            accepted: s.accepted,
            duplicates: s.duplicates,
            rejected: s.rejected.saturating_add(self.push_rejected.load(Ordering::Relaxed)),
            dropped_oldest: s.dropped_oldest,
            queue_dropped: self.queue_dropped.load(Ordering::Relaxed),
            gaps: s.gaps,
            longest_spacing_ns: s.longest_spacing_ns,
            held: held as u64,
            frames_held: c.frames.iter().flatten().count() as u64,
            concurrent_pushes: self.concurrent_pushes.load(Ordering::Relaxed),
            implausible: self.implausible.load(Ordering::Relaxed),
            queue_resets: self.queue_resets.load(Ordering::Relaxed),
            resets: self.resets.load(Ordering::Relaxed),
        }
    }

    fn push_one(&self, p: &Producer<'_, QUEUE_CAPACITY>, s: RawSample) -> gyrofuse_result {
        let reason = if s.t_ns < 0 {
            Some(GyroRejectReason::NegativeTimestamp)
        } else if !s.rate.iter().all(|r| r.is_finite()) {
            Some(GyroRejectReason::NonFiniteRate)
        } else if s.rate.iter().any(|r| f64::from(r.abs()) > self.max_abs_rate) {
            Some(GyroRejectReason::AbsurdRate)
        } else {
            None
        };
        if let Some(reason) = reason {
            self.push_rejected.fetch_add(1, Ordering::Relaxed);
            return reason.into();
        }
        if !self.plausible(s.t_ns) {
            self.push_rejected.fetch_add(1, Ordering::Relaxed);
            self.implausible.fetch_add(1, Ordering::Relaxed);
            return GYROFUSE_GYRO_IMPLAUSIBLE_TIME;
        }
        // The reference moves with every plausible sample, queued or not: a stream that went on
        // while the queue was full is still the same stream.
        let newest = &self.window.newest_ns;
        newest.store(newest.load(Ordering::Relaxed).max(s.t_ns), Ordering::Relaxed);
        match p.push(s) {
            Ok(()) => GYROFUSE_OK,
            Err(_) => {
                self.queue_dropped.fetch_add(1, Ordering::Relaxed);
                GYROFUSE_GYRO_QUEUE_FULL
            }
        }
    }

    /// The compute state. A panic while it was held (a bug, caught at the C boundary) leaves
    /// it consistent: the core never panics and every update here is a plain store.
    fn lock(&self) -> MutexGuard<'_, Compute> {
        self.compute.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Moves the queued samples into the history (the queue's one consumer: under the lock).
    /// At most one queue's worth per call, whatever the indices say: it cannot loop.
    fn drain(&self, c: &mut Compute) {
        for _ in 0..QUEUE_CAPACITY {
            match self.queue.pop() {
                Pop::Sample(s) => {
                    // Rejections are counted by the history's statistics.
                    let sample = GyroSample::new(s.t_ns, s.rate.map(f64::from));
                    let _ = with_core!(&mut c.core, e => e.push_gyro(sample).map(|_| ()));
                }
                Pop::Empty => return,
                Pop::Corrupt => {
                    self.queue_resets.fetch_add(1, Ordering::Relaxed);
                    return;
                }
            }
        }
    }
}

impl Compute {
    /// The configured gyro time offset, ns (the core camera's).
    fn configured_offset_ns(&self) -> i64 {
        with_core!(&self.core, e => e.camera().gyro_time_offset_ns())
    }

    /// The offset in use: the applied estimate's, else the configured one, ns.
    fn offset_ns(&self) -> i64 {
        self.applied.map_or_else(|| self.configured_offset_ns(), |a| a.offset_ns)
    }

    /// The camera with the offset in use (what sync estimates around).
    fn camera(&self) -> gyrofuse_core::CameraModel {
        with_core!(&self.core, e => e.camera().with_gyro_time_offset(self.offset_ns()))
    }

    /// `frame` as the core engine (which keeps the configured offset) must see it for the
    /// applied estimate: the timestamp moved by the change of offset (the core only ever adds
    /// the offset to the timestamp, so this is exact) and the estimated readout as skew.
    fn effective(&self, frame: Frame) -> Result<Frame, gyrofuse_result> {
        let Some(a) = self.applied else { return Ok(frame) };
        let shift = a.offset_ns.checked_sub(self.configured_offset_ns());
        let timestamp_ns = shift.and_then(|s| frame.timestamp_ns.checked_add(s));
        match timestamp_ns {
            Some(t) if t >= 0 => {
                Ok(Frame { timestamp_ns: t, rolling_shutter_skew_ns: a.readout_ns, ..frame })
            }
            _ => Err(GYROFUSE_BAD_FRAME),
        }
    }

    /// Frames `a`, `b` as pushed (camera clock) with the applied readout, and the camera with
    /// the offset in use: what the estimator takes.
    fn sync_pair(
        &self,
        a: i64,
        b: i64,
    ) -> Result<(Frame, Frame, gyrofuse_core::CameraModel), gyrofuse_result> {
        let skew = |f: Frame| match self.applied {
            Some(a) => Frame { rolling_shutter_skew_ns: a.readout_ns, ..f },
            None => f,
        };
        Ok((skew(self.held(a)?), skew(self.held(b)?), self.camera()))
    }

    /// Frame `number` as the core engine uses it (see [`Compute::effective`]).
    fn frame(&self, number: i64) -> Result<Frame, gyrofuse_result> {
        self.effective(self.held(number)?)
    }

    /// Frame `number` as pushed.
    fn held(&self, number: i64) -> Result<Frame, gyrofuse_result> {
        let number = u64::try_from(number).map_err(|_| GYROFUSE_UNKNOWN_FRAME)?;
        // Newest first, so a number pushed twice means its latest capture result.
        (1..=FRAME_HISTORY)
            .filter_map(|back| {
                self.frames.get((self.next_frame + FRAME_HISTORY - back) % FRAME_HISTORY)
            })
            .flatten()
            .find(|f| f.number == number)
            .copied()
            .ok_or(GYROFUSE_UNKNOWN_FRAME)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The Mi CC9's camera at 800×600 (also the C entry points' tests').
    pub(crate) fn config() -> gyrofuse_config {
        gyrofuse_config {
            stream_width: 800,
            stream_height: 600,
            intrinsics_at_stream_size: 1,
            stream_intrinsics: [573.8534, 575.0448, 406.0101, 309.0112, -0.6974],
            sensor_orientation: 90,
            readout_ns: 33_312_000,
            ..gyrofuse_config::DEFAULT
        }
    }

    #[test]
    fn push_checks_then_drain_counts() {
        let e = Engine::new(&config()).unwrap();
        assert_eq!(e.push_gyro(&[0, 1_000_000], &[0.0; 5]), GYROFUSE_BAD_LENGTH);
        assert_eq!(e.push_gyro(&[0, 1_000_000, -5], &[0.0; 9]), GYROFUSE_GYRO_NEGATIVE_TIMESTAMP);
        assert_eq!(e.push_gyro(&[2_000_000], &[f32::NAN, 0.0, 0.0]), GYROFUSE_GYRO_NON_FINITE_RATE);
        assert_eq!(e.push_gyro(&[2_000_000], &[100.0, 0.0, 0.0]), GYROFUSE_GYRO_ABSURD_RATE);
        assert_eq!(e.push_gyro(&[500_000], &[0.0; 3]), GYROFUSE_OK, "order is checked at drain");
        let s = e.stats();
        assert_eq!((s.accepted, s.rejected, s.held), (2, 4, 2));
    }

    #[test]
    #[cfg_attr(miri, ignore = "4106 pushes and their drain: minutes under Miri")]
    fn queue_full_is_counted_and_keeps_what_fit() {
        let e = Engine::new(&config()).unwrap();
        let n = QUEUE_CAPACITY + 10;
        let t: Vec<i64> = (0..n as i64).map(|i| i * 1_000_000).collect();
        assert_eq!(e.push_gyro(&t, &vec![0.0; 3 * n]), GYROFUSE_GYRO_QUEUE_FULL);
        let s = e.stats();
        assert_eq!((s.accepted, s.queue_dropped), (QUEUE_CAPACITY as u64, 10));
    }

    /// Issue 24: two threads pushing at once could leave `head` behind `tail`, after which the
    /// drain looped about 2^64 times under the lock. Now one of two overlapping pushes is
    /// refused, whole, and everything queued is accounted for.
    ///
    /// On a loaded machine one producer can be descheduled inside its push, while the other's
    /// refused pushes run on through its timestamps: its next accepted sample can then lead the
    /// newest by more than [`GYROFUSE_MAX_SAMPLE_LEAD_NS`] and is refused as implausible, as the
    /// plausibility window says. That outcome is counted, not a failure.
    #[test]
    #[cfg_attr(miri, ignore = "thousands of pushes and drains: minutes under Miri")]
    fn a_second_concurrent_producer_is_refused_and_nothing_hangs() {
        let e = Engine::new(&config()).unwrap();
        let per_thread = 20_000i64;
        let (queued, refused, implausible) = std::thread::scope(|scope| {
            let producers: Vec<_> = (0..2i64)
                .map(|k| {
                    let e = &e;
                    scope.spawn(move || {
                        let (mut queued, mut refused, mut implausible) = (0u64, 0u64, 0u64);
                        for i in 0..per_thread {
                            match e.push_gyro(&[(2 * i + k) * 500_000], &[0.0, 0.1, 0.0]) {
                                GYROFUSE_OK => queued += 1,
                                GYROFUSE_GYRO_CONCURRENT_PRODUCER => refused += 1,
                                GYROFUSE_GYRO_IMPLAUSIBLE_TIME => implausible += 1,
                                GYROFUSE_GYRO_QUEUE_FULL => {}
                                other => panic!("{other:?}"),
                            }
                        }
                        (queued, refused, implausible)
                    })
                })
                .collect();
            let consumer = scope.spawn(|| {
                for _ in 0..2000 {
                    let _ = e.stats();
                }
            });
            consumer.join().unwrap();
            producers
                .into_iter()
                .map(|p| p.join().unwrap())
                .fold((0, 0, 0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2))
        });
        let s = e.stats();
        assert_eq!(s.concurrent_pushes, refused);
        assert_eq!(s.implausible, implausible);
        // `rejected` counts the implausible ones too (refused at push).
        assert_eq!(s.accepted + s.duplicates + s.rejected, queued + implausible, "{s:?}");
        assert_eq!(
            s.queue_dropped + queued + refused + implausible,
            2 * per_thread as u64,
            "{s:?}"
        );
        assert_eq!(s.queue_resets, 0);
        // The engine still works: a fresh, later sample is taken.
        assert_eq!(e.push_gyro(&[per_thread * 1_000_000], &[0.0; 3]), GYROFUSE_OK);
        assert_eq!(e.stats().accepted, s.accepted + 1);
    }

    /// Issue 24: one sample at t = INT64_MAX was queued with GYROFUSE_OK, and every later
    /// sample was then out of order. Now it is refused at push, and a reset starts over after
    /// a real clock jump.
    #[test]
    #[cfg_attr(miri, ignore = "600 pushes, four drains and two pairs: over 5 minutes under Miri")]
    fn a_far_future_sample_is_refused_and_reset_starts_over() {
        let e = Engine::new(&config()).unwrap();
        let ms = |i: i64| i * 1_000_000;
        let push = |from: i64, to: i64| {
            let t: Vec<i64> = (from..to).map(ms).collect();
            e.push_gyro(&t, &vec![0.0; 3 * t.len()])
        };
        assert_eq!(push(0, 100), GYROFUSE_OK);
        assert_eq!(e.push_gyro(&[i64::MAX], &[0.0; 3]), GYROFUSE_GYRO_IMPLAUSIBLE_TIME);
        assert_eq!(push(100, 300), GYROFUSE_OK);
        let s = e.stats();
        assert_eq!((s.accepted, s.rejected, s.implausible), (300, 1, 1), "{s:?}");
        assert_eq!(e.push_frame(1, ms(50), 5_000_000, -1), GYROFUSE_OK);
        assert_eq!(e.push_frame(2, ms(83), 5_000_000, -1), GYROFUSE_OK);
        let mut h = [0.0; 14 * 9];
        assert_eq!(e.homographies(1, 2, &mut h), Ok(14 * 9), "not a GAP");

        // A real jump (a sensor paused for 5 s) costs one sample: the next one confirms it.
        assert_eq!(push(5300, 5301), GYROFUSE_GYRO_IMPLAUSIBLE_TIME);
        assert_eq!(push(5301, 5400), GYROFUSE_OK);
        // A frame moves the reference too: a sample 1.5 s after the last one but 0.5 s after
        // the frame is taken.
        assert_eq!(e.push_frame(3, ms(6400), 5_000_000, -1), GYROFUSE_OK);
        assert_eq!(push(6900, 6901), GYROFUSE_OK);

        // The clock jumps back: everything is out of order until a reset.
        assert_eq!(push(10, 20), GYROFUSE_OK);
        let before = e.stats();
        assert_eq!(before.accepted, 300 + 99 + 1);
        e.reset();
        let s = e.stats();
        assert_eq!(
            (s.held, s.frames_held, s.resets, s.accepted),
            (0, 0, 1, before.accepted),
            "{s:?}"
        );
        assert_eq!(push(10, 200), GYROFUSE_OK);
        assert_eq!(e.stats().held, 190);
        assert_eq!(e.push_frame(1, ms(50), 5_000_000, -1), GYROFUSE_OK);
        assert_eq!(e.push_frame(2, ms(83), 5_000_000, -1), GYROFUSE_OK);
        assert_eq!(e.homographies(1, 2, &mut h), Ok(14 * 9));
    }

    #[test]
    fn the_magic_word_goes_with_the_first_free() {
        let e = Engine::new(&config()).unwrap();
        assert!(e.is_live());
        assert!(e.retire());
        assert!(!e.is_live() && !e.retire(), "a second free is refused");
    }

    #[test]
    #[cfg_attr(miri, ignore = "a 400×300 field: minutes under Miri")]
    fn frames_and_pairs() {
        let e = Engine::new(&config()).unwrap();
        let t: Vec<i64> = (0..=200).map(|i| i * 1_000_000).collect();
        let r: Vec<f32> = t.iter().flat_map(|_| [0.0, 0.2, 0.0]).collect();
        assert_eq!(e.push_gyro(&t, &r), GYROFUSE_OK);
        assert_eq!(e.push_frame(1, 10_000_000, 5_000_000, -1), GYROFUSE_OK);
        assert_eq!(e.push_frame(2, 43_333_333, 5_000_000, -1), GYROFUSE_OK);
        assert_eq!(e.push_frame(3, -1, 5_000_000, -1), GYROFUSE_BAD_FRAME);
        let mut h = [7.0; 14 * 9];
        assert_eq!(e.homographies(1, 9, &mut h), Err(GYROFUSE_UNKNOWN_FRAME));
        assert_eq!(e.homographies(1, 2, &mut h[..10]), Err(GYROFUSE_BUFFER_TOO_SMALL));
        assert!(h.iter().all(|v| *v == 7.0), "untouched on error");
        assert_eq!(e.homographies(1, 2, &mut h), Ok(14 * 9));
        assert_eq!(h[8], 1.0);
        let mut f = vec![0.0f32; 400 * 300 * 2];
        assert_eq!(e.field(1, 2, 1, 5, &mut f, 400, 300, 800), Err(GYROFUSE_BAD_DIRECTION));
        assert_eq!(e.field(1, 2, 1, 0, &mut f, 400, 300, 800), Ok(()));
        for i in 3..100 {
            assert_eq!(e.push_frame(i, 50_000_000 + i, 0, 0), GYROFUSE_OK);
        }
        assert_eq!(e.homographies(1, 2, &mut h), Err(GYROFUSE_UNKNOWN_FRAME), "only the last 64");
        assert_eq!(e.stats().frames_held, 64);
    }

    #[test]
    #[cfg_attr(miri, ignore = "200×150 warps: minutes under Miri")]
    fn warp_checks_then_matches_the_core() {
        let e = Engine::new(&config()).unwrap();
        let t: Vec<i64> = (0..=200).map(|i| i * 1_000_000).collect();
        let r: Vec<f32> = t.iter().flat_map(|_| [0.05, 0.2, -0.1]).collect();
        assert_eq!(e.push_gyro(&t, &r), GYROFUSE_OK);
        assert_eq!(e.push_frame(1, 10_000_000, 5_000_000, -1), GYROFUSE_OK);
        assert_eq!(e.push_frame(2, 43_333_333, 5_000_000, -1), GYROFUSE_OK);
        let (w, h) = (200, 150);
        let src: Vec<u8> =
            (0..w * h).map(|i| ((i % w) * 255 / w) as u8 ^ ((i / w) as u8)).collect();
        let plane = Plane { data: &src, width: w, height: h, stride: w, channels: 1 };
        let mut dst = vec![9u8; w * h];
        let mut out = PlaneMut { data: &mut dst, width: w, height: h, stride: w, channels: 1 };
        assert_eq!(e.warp(1, 2, 2, &plane, &mut out, 7, 0), Err(GYROFUSE_BAD_BORDER));
        assert_eq!(
            e.warp(1, 3, 2, &plane, &mut out, GYROFUSE_BORDER_CONSTANT, 0),
            Err(GYROFUSE_UNKNOWN_FRAME)
        );
        assert_eq!(
            e.warp(1, 2, 1, &plane, &mut out, GYROFUSE_BORDER_CONSTANT, 0),
            Err(GYROFUSE_SIZE_MISMATCH)
        );
        let bad = Plane { channels: 5, ..plane };
        assert_eq!(
            e.warp(1, 2, 2, &bad, &mut out, GYROFUSE_BORDER_CONSTANT, 0),
            Err(GYROFUSE_BAD_CHANNELS)
        );
        assert!(out.data.iter().all(|v| *v == 9), "untouched on error");
        assert_eq!(e.warp(1, 2, 2, &plane, &mut out, GYROFUSE_BORDER_REPLICATE, 0), Ok(()));

        // The same through the core engine directly.
        let c = e.lock();
        let (fa, fb) = (c.frame(1).unwrap(), c.frame(2).unwrap());
        let mut want = vec![0u8; w * h];
        let mut want_plane =
            PlaneMut { data: &mut want, width: w, height: h, stride: w, channels: 1 };
        with_core!(&c.core, e => e.warp(&fa, &fb, 2, &plane, &mut want_plane, Border::Replicate))
            .unwrap();
        assert_eq!(dst, want);
        assert!(dst != src, "the camera turned: the warp moves pixels");
    }

    #[test]
    #[cfg_attr(miri, ignore = "two 200×150 fields: minutes under Miri")]
    fn the_landing_row_setting_reaches_the_field() {
        let solved =
            gyrofuse_config { landing_row: crate::config::GYROFUSE_LANDING_ROW_SOLVED, ..config() };
        let fields = [config(), solved].map(|c| {
            let e = Engine::new(&c).unwrap();
            let t: Vec<i64> = (0..=200).map(|i| i * 1_000_000).collect();
            let r: Vec<f32> = t.iter().flat_map(|_| [0.4, -0.3, 0.1]).collect();
            assert_eq!(e.push_gyro(&t, &r), GYROFUSE_OK);
            assert_eq!(e.push_frame(1, 10_000_000, 5_000_000, -1), GYROFUSE_OK);
            assert_eq!(e.push_frame(2, 43_333_333, 5_000_000, -1), GYROFUSE_OK);
            let mut f = vec![0.0f32; 200 * 150 * 2];
            assert_eq!(e.field(1, 2, 2, 0, &mut f, 200, 150, 400), Ok(()));
            let c = e.lock();
            let (fa, fb) = (c.frame(1).unwrap(), c.frame(2).unwrap());
            let mut want = vec![0.0f32; f.len()];
            with_core!(&c.core, e => e.write_field(&fa, &fb, 2, FieldDirection::Forward, &mut want, 200, 150, 400))
                .unwrap();
            assert_eq!(f, want, "the C call is the core's field with the configured landing row");
            f
        });
        let moved =
            fields[0].iter().zip(&fields[1]).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
        assert!(moved > 1e-4, "solving the landing row changes the field ({moved} px)");
    }

    #[test]
    #[cfg_attr(miri, ignore = "60 000 samples: minutes under Miri")]
    fn the_history_holds_the_configured_capacity() {
        for capacity in [2048u32, 8192, 16384] {
            let e =
                Engine::new(&gyrofuse_config { history_capacity: capacity, ..config() }).unwrap();
            let n = 20_000usize;
            for chunk in (0..n as i64).collect::<Vec<_>>().chunks(2000) {
                let t: Vec<i64> = chunk.iter().map(|i| i * 1_000_000).collect();
                assert_eq!(e.push_gyro(&t, &vec![0.0; 3 * t.len()]), GYROFUSE_OK);
                let _ = e.stats(); // drains the queue between chunks
            }
            let s = e.stats();
            assert_eq!(
                (s.held, s.accepted, s.dropped_oldest),
                (u64::from(capacity), n as u64, (n - capacity as usize) as u64)
            );
        }
        assert_eq!(
            Engine::new(&gyrofuse_config { history_capacity: 1000, ..config() }).unwrap_err(),
            GYROFUSE_BAD_CONFIG
        );
        assert_eq!(Engine::footprint_bytes(1000), 0);
        assert!(Engine::footprint_bytes(2048) < Engine::footprint_bytes(8192));
    }

    /// Applying an estimate is exactly an engine configured with its offset whose frames
    /// declare its readout; a reset of sync goes back to the configured time base.
    #[test]
    #[cfg_attr(miri, ignore = "three engines and their homographies: minutes under Miri")]
    fn an_applied_estimate_is_the_engine_configured_with_it() {
        let t: Vec<i64> = (0..=300).map(|i| i * 1_000_000).collect();
        let r: Vec<f32> = t.iter().flat_map(|t| [0.3, -0.2 + *t as f32 * 2e-9, 0.1]).collect();
        let fed = |config: &gyrofuse_config, skew: i64| {
            let e = Engine::new(config).unwrap();
            assert_eq!(e.push_gyro(&t, &r), GYROFUSE_OK);
            assert_eq!(e.push_frame(1, 100_000_000, 5_000_000, skew), GYROFUSE_OK);
            assert_eq!(e.push_frame(2, 133_333_333, 5_000_000, skew), GYROFUSE_OK);
            e
        };
        let homographies = |e: &Engine| {
            let mut h = [0.0; 14 * 9];
            assert_eq!(e.homographies(1, 2, &mut h), Ok(14 * 9));
            h
        };
        let estimate = gyrofuse_sync_estimate {
            gyro_time_offset_ns: -4_321_000,
            readout_ns: 21_000_000,
            ..Default::default()
        };
        let want =
            fed(&gyrofuse_config { gyro_time_offset_ns: -4_321_000, ..config() }, 21_000_000);
        let e = fed(&config(), -1);
        let before = homographies(&e);
        assert!(before != homographies(&want), "the offset matters");
        assert_eq!(e.sync_apply(&estimate), Ok(()));
        assert_eq!(homographies(&e), homographies(&want), "the same bits");
        // A frame pushed after applying uses it too.
        assert_eq!(e.push_frame(3, 166_666_666, 5_000_000, -1), GYROFUSE_OK);
        assert_eq!(want.push_frame(3, 166_666_666, 5_000_000, 21_000_000), GYROFUSE_OK);
        let mut f = vec![0.0f32; 200 * 150 * 2];
        let mut g = f.clone();
        assert_eq!(e.field(2, 3, 2, 0, &mut f, 200, 150, 400), Ok(()));
        assert_eq!(want.field(2, 3, 2, 0, &mut g, 200, 150, 400), Ok(()));
        assert_eq!(f, g);
        // Impossible estimates change nothing.
        for bad in [
            gyrofuse_sync_estimate { readout_ns: -1, ..estimate },
            gyrofuse_sync_estimate { gyro_time_offset_ns: i64::MIN, ..estimate },
            gyrofuse_sync_estimate { gyro_time_offset_ns: -200_000_000, ..estimate },
        ] {
            assert_eq!(e.sync_apply(&bad), Err(GYROFUSE_SYNC_BAD_ESTIMATE), "{bad:?}");
        }
        assert_eq!(homographies(&e), homographies(&want));
        e.sync_reset();
        assert_eq!(homographies(&e), before, "back to the configured time base");
        // Without sync, the sync calls say so.
        assert_eq!(e.sync_estimate(), Err(GYROFUSE_SYNC_NOT_ENABLED));
        assert_eq!(e.sync_add_matches(1, 2, &[]), Err(GYROFUSE_SYNC_NOT_ENABLED));
        assert_eq!(e.sync_pairs(), 0);
    }

    #[test]
    #[cfg_attr(miri, ignore = "a 1.3 MB tracker workspace: slow under Miri")]
    fn sync_checks_its_inputs_then_holds_pairs() {
        let sync = gyrofuse_sync_config::defaults();
        let e = Engine::new_with_sync(&config(), Some(&sync)).unwrap();
        let bad = gyrofuse_sync_config { min_pairs: 0, ..sync };
        assert_eq!(Engine::new_with_sync(&config(), Some(&bad)).unwrap_err(), GYROFUSE_BAD_CONFIG);
        let t: Vec<i64> = (0..=300).map(|i| i * 1_000_000).collect();
        assert_eq!(e.push_gyro(&t, &vec![0.1; 3 * t.len()]), GYROFUSE_OK);
        assert_eq!(e.push_frame(1, 100_000_000, 5_000_000, -1), GYROFUSE_OK);
        assert_eq!(e.push_frame(2, 133_333_333, 5_000_000, -1), GYROFUSE_OK);
        let m = [gyrofuse_point_match { a: [100.0, 100.0], b: [101.0, 100.5] }; 40];
        assert_eq!(e.sync_add_matches(1, 9, &m), Err(GYROFUSE_UNKNOWN_FRAME));
        assert_eq!(e.sync_add_matches(2, 1, &m), Err(GYROFUSE_SYNC_FRAMES_OUT_OF_ORDER));
        let outside = [gyrofuse_point_match { a: [-9.0, 0.0], b: [f32::NAN, 0.0] }; 3];
        assert_eq!(e.sync_add_matches(1, 2, &outside), Err(GYROFUSE_SYNC_NO_USABLE_MATCHES));
        let too_many = vec![m[0]; 4097];
        assert_eq!(e.sync_add_matches(1, 2, &too_many), Err(GYROFUSE_BAD_LENGTH));
        let plane = vec![0u8; 402 * 300];
        assert_eq!(
            e.sync_add_luma(1, 2, &plane, &plane, 401, 300, 401, 2.0),
            Err(GYROFUSE_SYNC_PLANE_TOO_LARGE)
        );
        assert_eq!(
            e.sync_add_luma(1, 2, &plane, &plane, 400, 300, 400, f32::NAN),
            Err(GYROFUSE_SYNC_BAD_SCALE)
        );
        assert_eq!(
            e.sync_add_luma(1, 2, &plane, &plane, 2, 2, 2, 2.0),
            Err(GYROFUSE_SYNC_BAD_PLANE),
            "too small for the pyramid"
        );
        assert_eq!(e.sync_pairs(), 0, "nothing held on error");
        assert_eq!(e.sync_add_matches(1, 2, &m), Ok(40));
        assert_eq!(e.sync_pairs(), 1);
        assert_eq!(e.sync_estimate(), Err(GYROFUSE_SYNC_TOO_FEW_PAIRS));
        e.reset();
        assert_eq!(e.sync_pairs(), 0, "an engine reset forgets the pairs");
    }

    #[test]
    fn sensor_events() {
        let e = Engine::new(&config()).unwrap();
        let mut b = Vec::new();
        b.extend(sensor_event::encode(GyroKind::Calibrated, 1, 1_000, [0.1, 0.2, 0.3], [0.0; 3]));
        b.extend(sensor_event::encode(GyroKind::Uncalibrated, 1, 2_000, [0.1, 0.2, 0.3], [0.0; 3]));
        b.extend(sensor_event::encode(GyroKind::Calibrated, 1, 3_000, [0.1, 0.2, 0.3], [0.0; 3]));
        assert_eq!(e.push_sensor_events(&b[..100]), GYROFUSE_BAD_LENGTH);
        assert_eq!(e.push_sensor_events(&b), GYROFUSE_OK);
        let mut bad = b[..104].to_vec();
        bad[0] = 1;
        assert_eq!(e.push_sensor_events(&bad), GYROFUSE_GYRO_BAD_EVENT);
        let s = e.stats();
        assert_eq!((s.accepted, s.rejected), (2, 1));
    }
}
