//! The `extern "C"` functions. Each body runs inside [`boundary`], which catches any panic and
//! turns it into `GYROFUSE_PANIC`; pointer checks return early through [`try_ref!`] and
//! [`try_slice!`]; outputs are written only once everything has succeeded. The logic lives in
//! [`crate::engine`]; this module only turns pointers into references and slices.
//!
//! Threads: `gyrofuse_engine_push_gyro` and `gyrofuse_engine_push_sensor_events` are wait-free
//! and meant for one producer thread at a time (the sensor thread); a push that overlaps another
//! is refused with `GYROFUSE_GYRO_CONCURRENT_PRODUCER`, never corrupting or hanging. Every other
//! engine call may come from any number of threads: they are serialized by the engine's lock,
//! which the push calls never take. `gyrofuse_engine_free` must not race with any other call.
//!
//! Handles: every call checks the engine's magic word on entry, and `gyrofuse_engine_free`
//! clears it, so that a second free or a call after free is, at best effort, refused with
//! `GYROFUSE_BAD_HANDLE` (reading freed memory is still undefined behaviour in C's terms: the
//! check catches the common case, it cannot promise; docs/c-api.md).
#![allow(unsafe_code)] // Reason: the C ABI must dereference the pointers C passes in.

use core::ffi::{c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

use crate::config::gyrofuse_config;
use crate::engine::{Engine, gyrofuse_stats};
use crate::result::gyrofuse_result::{self, *};
use gyrofuse_core::warp::{Pixel, Plane, PlaneMut};

/// An engine: gyro history, camera model, field settings and the last 64 frames. Opaque; made by
/// `gyrofuse_engine_new`, freed by `gyrofuse_engine_free`.
///
/// Threads: `gyrofuse_engine_push_gyro` and `gyrofuse_engine_push_sensor_events` are wait-free
/// (no lock, no allocation, no system call) and must be called from ONE producer thread at a
/// time, typically the sensor thread; they never block on the compute calls. Every other call
/// on the engine may come from any number of threads at once: they are serialized by a lock
/// inside the engine that the push calls never take, and each first moves the queued samples
/// into the history. A push from a second thread while one is in progress is refused with
/// `GYROFUSE_GYRO_CONCURRENT_PRODUCER` (nothing queued). `gyrofuse_engine_free` must not race
/// with any other call. No call allocates after `gyrofuse_engine_new`, and none lets a panic
/// escape: a bug is reported as `GYROFUSE_PANIC`.
#[allow(non_camel_case_types)] // The C name.
pub struct gyrofuse_engine {
    _private: [u8; 0],
}

/// Runs `f`, turning a panic into `on_panic`: no unwinding crosses into C.
fn boundary<T>(on_panic: T, f: impl FnOnce() -> T) -> T {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or(on_panic)
}

/// `&T` from a pointer, or return `GYROFUSE_NULL_POINTER` (NULL) or `GYROFUSE_BAD_BUFFER`
/// (misaligned for `T`).
macro_rules! try_ref {
    ($p:expr) => {{
        let p = $p;
        if p.is_null() {
            return GYROFUSE_NULL_POINTER;
        }
        if !p.is_aligned() {
            return GYROFUSE_BAD_BUFFER;
        }
        // SAFETY: non-NULL and aligned (checked); the caller promises it points to a live value.
        unsafe { &*p }
    }};
}

/// Return `GYROFUSE_NULL_POINTER` or `GYROFUSE_BAD_BUFFER` unless `$p` is a non-NULL pointer
/// aligned for its type (an output the call will write through).
macro_rules! check_out {
    ($p:expr) => {{
        let p = $p;
        if p.is_null() {
            return GYROFUSE_NULL_POINTER;
        }
        if !p.is_aligned() {
            return GYROFUSE_BAD_BUFFER;
        }
    }};
}

/// Whether `len` elements of `T` stay within `isize::MAX` bytes, as a Rust slice must (a
/// larger length is a caller's error, reported as `GYROFUSE_BAD_LENGTH`).
fn fits_a_slice<T>(_: *const T, len: usize) -> bool {
    len.checked_mul(size_of::<T>()).is_some_and(|bytes| bytes <= isize::MAX as usize)
}

/// A slice of `$len` elements from a pointer, or return `GYROFUSE_NULL_POINTER` (NULL),
/// `GYROFUSE_BAD_BUFFER` (misaligned for the element type) or `GYROFUSE_BAD_LENGTH` (more than
/// `isize::MAX` bytes).
macro_rules! try_slice {
    ($p:expr, $len:expr) => {{
        let p = $p;
        if p.is_null() {
            return GYROFUSE_NULL_POINTER;
        }
        if !p.is_aligned() {
            return GYROFUSE_BAD_BUFFER;
        }
        let len = $len;
        if !fits_a_slice(p, len) {
            return GYROFUSE_BAD_LENGTH;
        }
        // SAFETY: non-NULL, aligned, its size fits `isize` (checked); the caller promises `len`
        // readable elements.
        unsafe { core::slice::from_raw_parts(p, len) }
    }};
    (mut $p:expr, $len:expr) => {{
        let p = $p;
        if p.is_null() {
            return GYROFUSE_NULL_POINTER;
        }
        if !p.is_aligned() {
            return GYROFUSE_BAD_BUFFER;
        }
        let len = $len;
        if !fits_a_slice(p.cast_const(), len) {
            return GYROFUSE_BAD_LENGTH;
        }
        // SAFETY: non-NULL, aligned, its size fits `isize` (checked); the caller promises `len`
        // writable elements not aliased by anything else during the call.
        unsafe { core::slice::from_raw_parts_mut(p, len) }
    }};
}

/// Whether `a_len` elements at `a` and `b_len` at `b` share any byte (a read-only and a
/// writable slice of the same memory would be undefined behaviour in Rust).
fn overlap<T>(a: *const T, a_len: usize, b: *const T, b_len: usize) -> bool {
    let ((a0, a1), (b0, b1)) = (span(a, a_len), span(b, b_len));
    a0 < b1 && b0 < a1
}

/// Whether an output of `len` elements at `p` lies over the engine `e` itself (writing it
/// would corrupt the engine under the call).
fn over_engine<T>(e: &Engine, p: *const T, len: usize) -> bool {
    let engine = (e as *const Engine).cast::<u8>();
    overlap(engine, size_of::<Engine>(), p.cast::<u8>(), len.saturating_mul(size_of::<T>()))
}

/// The byte range `[start, end)` of `len` elements at `p`.
fn span<T>(p: *const T, len: usize) -> (usize, usize) {
    let start = p as usize;
    (start, start.saturating_add(len.saturating_mul(size_of::<T>())))
}

/// The engine behind a handle: `GYROFUSE_NULL_POINTER` for NULL, `GYROFUSE_BAD_HANDLE` for a
/// misaligned pointer or one without the live magic word (freed, or never an engine).
fn engine<'a>(e: *const gyrofuse_engine) -> Result<&'a Engine, gyrofuse_result> {
    let e = e.cast::<Engine>();
    if e.is_null() {
        return Err(GYROFUSE_NULL_POINTER);
    }
    if !e.is_aligned() {
        return Err(GYROFUSE_BAD_HANDLE);
    }
    // SAFETY: a non-NULL handle came from gyrofuse_engine_new and is not yet freed (caller's
    // promise); it is a `Box<Engine>` cast to the opaque type. The magic word, read alone
    // (the engine's first field, no reference to the rest), catches a broken promise in the
    // common cases only (docs/c-api.md).
    let magic = unsafe { (*e).magic.load(std::sync::atomic::Ordering::Acquire) };
    if magic != crate::engine::MAGIC {
        return Err(GYROFUSE_BAD_HANDLE);
    }
    // SAFETY: as above; the magic word says it is a live engine.
    Ok(unsafe { &*e })
}

macro_rules! try_engine {
    ($e:expr) => {
        match engine($e) {
            Ok(e) => e,
            Err(code) => return code,
        }
    };
}

/// The version of the library, "MAJOR.MINOR.PATCH", a static NUL-terminated string.
#[unsafe(no_mangle)]
pub extern "C" fn gyrofuse_version() -> *const c_char {
    const VERSION: &core::ffi::CStr = match core::ffi::CStr::from_bytes_with_nul(
        concat!(env!("CARGO_PKG_VERSION"), "\0").as_bytes(),
    ) {
        Ok(v) => v,
        Err(_) => panic!("the version has a NUL"),
    };
    boundary(VERSION.as_ptr(), || VERSION.as_ptr())
}

/// The message of result code `result`, a static NUL-terminated English string; never NULL
/// ("unknown result code" for a number that is no `gyrofuse_result`). Takes an `int` so that any
/// value C holds is safe to pass.
#[unsafe(no_mangle)]
pub extern "C" fn gyrofuse_result_message(result: c_int) -> *const c_char {
    const UNKNOWN: &core::ffi::CStr = c"unknown result code";
    boundary(UNKNOWN.as_ptr(), || {
        gyrofuse_result::from_number(i64::from(result))
            .map_or(UNKNOWN, gyrofuse_result::message)
            .as_ptr()
    })
}

/// The default configuration (see `gyrofuse_config`): set at least the stream size, the
/// intrinsics and `readout_ns` before `gyrofuse_engine_new`.
#[unsafe(no_mangle)]
pub extern "C" fn gyrofuse_config_default() -> gyrofuse_config {
    boundary(gyrofuse_config::DEFAULT, || gyrofuse_config::DEFAULT)
}

/// Creates an engine for `*config` into `*out`. Allocates about 163, 355 or 611 KiB (history
/// capacity 2048, 8192 or 16384), once, and builds the
/// engine on a short-lived helper thread (8 MiB stack) so that the caller's stack needs little;
/// no later call allocates. On error `*out` is untouched.
///
/// # Safety
/// `config` and `out` are NULL or valid for reading / writing.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_engine_new(
    config: *const gyrofuse_config,
    out: *mut *mut gyrofuse_engine,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        check_out!(out);
        if overlap(
            config.cast::<u8>(),
            size_of::<gyrofuse_config>(),
            out.cast_const().cast::<u8>(),
            size_of::<usize>(),
        ) {
            return GYROFUSE_BAD_BUFFER;
        }
        let config = try_ref!(config);
        match Engine::new(config) {
            Ok(e) => {
                // SAFETY: `out` is non-NULL and writable (caller's promise).
                unsafe { out.write(Box::into_raw(e).cast()) };
                GYROFUSE_OK
            }
            Err(code) => code,
        }
    })
}

/// Frees an engine: `GYROFUSE_OK`; NULL is a no-op (`GYROFUSE_OK`). No other call on it may
/// run or follow. A second free, or a pointer that is no engine, is caught at best effort by
/// the magic word and returns `GYROFUSE_BAD_HANDLE`, freeing nothing.
///
/// # Safety
/// `engine` is NULL or came from `gyrofuse_engine_new` and was not freed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_engine_free(engine: *mut gyrofuse_engine) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        if engine.is_null() {
            return GYROFUSE_OK;
        }
        let e = try_engine!(engine);
        if !e.retire() {
            return GYROFUSE_BAD_HANDLE; // another free got there first
        }
        // SAFETY: it is the box gyrofuse_engine_new leaked (caller's promise), live until now
        // (its magic word), and this call retired it, so no other free drops it.
        drop(unsafe { Box::from_raw(engine.cast::<Engine>()) });
        GYROFUSE_OK
    })
}

/// Starts the engine over, for example after the gyro clock jumped: forgets the queued and
/// held gyro samples, the frames and the plausibility window's references (counters stay;
/// `resets` counts the calls). Compute side: takes the engine's lock. A push racing the reset
/// may land on either side of it.
///
/// # Safety
/// `engine` is NULL or live.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_engine_reset(engine: *const gyrofuse_engine) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        try_engine!(engine).reset();
        GYROFUSE_OK
    })
}

/// Sensor thread: queues `count` gyro samples, `t_ns[i]` (ns, CLOCK_BOOTTIME) with rates
/// `rates_xyz[3i..3i+3]` (rad/s, Android device axes). Wait-free, takes no lock, allocates
/// nothing; one producer thread at a time: while another thread is inside a push on this
/// engine, the call queues nothing and returns `GYROFUSE_GYRO_CONCURRENT_PRODUCER` (counted in
/// `concurrent_pushes`). Samples with a negative time, a non-finite or absurd rate, or a time
/// more than `GYROFUSE_MAX_SAMPLE_LEAD_NS` after the newest sample or frame pushed
/// (`GYROFUSE_GYRO_IMPLAUSIBLE_TIME`, docs/c-api.md) are refused and counted; when the queue
/// (4096 samples) is full the rest are dropped and counted. Every other sample is queued,
/// whatever the result, which is the code of the first sample not queued (`GYROFUSE_GYRO_*`)
/// or `GYROFUSE_OK`. Ordering and duplicates are checked when a compute-side call drains the
/// queue (see the statistics).
/// Pointers must be non-NULL even when `count` is 0 (then nothing happens).
///
/// # Safety
/// `engine` is NULL or live; `t_ns` holds `count` values and `rates_xyz` `3 * count`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_engine_push_gyro(
    engine: *const gyrofuse_engine,
    t_ns: *const i64,
    rates_xyz: *const f32,
    count: usize,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        let e = try_engine!(engine);
        let Some(n3) = count.checked_mul(3) else { return GYROFUSE_BAD_LENGTH };
        let t = try_slice!(t_ns, count);
        let r = try_slice!(rates_xyz, n3);
        e.push_gyro(t, r)
    })
}

/// Sensor thread: queues the gyroscope events among `bytes / 104` back-to-back `ASensorEvent`
/// records (for example straight from `ASensorEventQueue_getEvents`). Takes events of the
/// configured `gyro_sensor_type`, skips every other sensor type. Same guarantees and result
/// rules as `gyrofuse_engine_push_gyro`; a record whose `version` is not 104 is
/// `GYROFUSE_GYRO_BAD_EVENT`; `bytes` not a multiple of 104 is `GYROFUSE_BAD_LENGTH` and queues
/// nothing.
///
/// # Safety
/// `engine` is NULL or live; `events` holds `bytes` readable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_engine_push_sensor_events(
    engine: *const gyrofuse_engine,
    events: *const c_void,
    bytes: usize,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        let e = try_engine!(engine);
        let b = try_slice!(events.cast::<u8>(), bytes);
        e.push_sensor_events(b)
    })
}

/// Camera thread: remembers frame `frame_number`'s capture result: `android.sensor.timestamp`
/// (ns, start of exposure of the first row), exposure time and rolling-shutter skew (ns;
/// negative: the configured `readout_ns`). The last 64 frames are kept. Also drains the gyro
/// queue into the history.
///
/// # Safety
/// `engine` is NULL or live.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_engine_push_frame(
    engine: *const gyrofuse_engine,
    frame_number: i64,
    timestamp_ns: i64,
    exposure_ns: i64,
    rolling_shutter_skew_ns: i64,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        let e = try_engine!(engine);
        e.push_frame(frame_number, timestamp_ns, exposure_ns, rolling_shutter_skew_ns)
    })
}

/// Per-patch homographies of frame `frame_a` → `frame_b` (pixels of a to pixels of b): for each
/// of the configured patches, top to bottom, 9 doubles row-major with `H[2][2] = 1`, into
/// `out` (`out_len` doubles, at least `9 * patches`); `*written` = values written. On error
/// neither `out` nor `*written` is touched; `written` inside `out`, or either over the engine's
/// own memory, is `GYROFUSE_BAD_BUFFER`.
///
/// # Safety
/// `engine` is NULL or live; `out` holds `out_len` writable doubles; `written` is writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_engine_homographies(
    engine: *const gyrofuse_engine,
    frame_a: i64,
    frame_b: i64,
    out: *mut f64,
    out_len: usize,
    written: *mut usize,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        let e = try_engine!(engine);
        check_out!(written);
        let (out_c, written_c) = (out.cast_const(), written.cast_const());
        if overlap(out_c.cast::<u8>(), out_len.saturating_mul(8), written_c.cast::<u8>(), 8)
            || over_engine(e, out_c, out_len)
            || over_engine(e, written_c, 1)
        {
            return GYROFUSE_BAD_BUFFER;
        }
        let out = try_slice!(mut out, out_len);
        match e.homographies(frame_a, frame_b, out) {
            Ok(n) => {
                // SAFETY: non-NULL and writable (caller's promise).
                unsafe { written.write(n) };
                GYROFUSE_OK
            }
            Err(code) => code,
        }
    })
}

/// Dense field of frame `frame_a` → `frame_b` at pyramid `level` (0 = stream size, each level
/// halves it) in `direction` (`GYROFUSE_DIRECTION_*`): interleaved (u, v) float displacements,
/// px of that level, `width × height` = the level's size, `stride_floats` floats per row (at
/// least `2 * width`), into `out` of `out_len` floats. `out` is untouched on error; an `out` over
/// the engine's own memory is `GYROFUSE_BAD_BUFFER`.
///
/// # Safety
/// `engine` is NULL or live; `out` holds `out_len` writable floats.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)] // The C call's arguments, one each.
pub unsafe extern "C" fn gyrofuse_engine_field(
    engine: *const gyrofuse_engine,
    frame_a: i64,
    frame_b: i64,
    level: u32,
    direction: i32,
    out: *mut f32,
    out_len: usize,
    width: u32,
    height: u32,
    stride_floats: usize,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        let e = try_engine!(engine);
        if over_engine(e, out.cast_const(), out_len) {
            return GYROFUSE_BAD_BUFFER;
        }
        let out = try_slice!(mut out, out_len);
        match e.field(frame_a, frame_b, level, direction, out, width, height, stride_floats) {
            Ok(()) => GYROFUSE_OK,
            Err(code) => code,
        }
    })
}

/// The warp behind both `gyrofuse_engine_warp_*` calls: checks the pointers and lengths, then
/// [`Engine::warp`].
///
/// # Safety
/// As `gyrofuse_engine_warp_u8`, for samples of type `T`.
#[allow(clippy::too_many_arguments)] // The C call's arguments, one each.
unsafe fn warp<T: Pixel>(
    engine: *const gyrofuse_engine,
    frame_a: i64,
    frame_b: i64,
    level: u32,
    src: *const T,
    src_len: usize,
    src_stride: usize,
    dst: *mut T,
    dst_len: usize,
    dst_stride: usize,
    width: u32,
    height: u32,
    channels: u32,
    border: i32,
    border_value: T,
) -> gyrofuse_result {
    let e = try_engine!(engine);
    if src.is_null() || dst.is_null() {
        return GYROFUSE_NULL_POINTER;
    }
    if overlap(src, src_len, dst.cast_const(), dst_len) || over_engine(e, dst.cast_const(), dst_len)
    {
        return GYROFUSE_BAD_BUFFER;
    }
    let src = try_slice!(src, src_len);
    let dst = try_slice!(mut dst, dst_len);
    let (width, height, channels) = (width as usize, height as usize, channels as usize);
    let src = Plane { data: src, width, height, stride: src_stride, channels };
    let mut dst = PlaneMut { data: dst, width, height, stride: dst_stride, channels };
    match e.warp(frame_a, frame_b, level, &src, &mut dst, border, border_value) {
        Ok(()) => GYROFUSE_OK,
        Err(code) => code,
    }
}

/// Warps frame `frame_a`'s 8-bit image plane `src` onto frame `frame_b`'s pixel grid in `dst`
/// (how a frame is aligned onto the next): output pixel `p` samples `src` bilinearly at
/// `H_y⁻¹ p`, `H_y` the field's homography of row `y`, rounded to nearest. Both planes are
/// `width × height` (the size of pyramid `level`), `channels` (1..=4) interleaved samples per
/// pixel, rows `src_stride` / `dst_stride` bytes apart, in buffers of `src_len` / `dst_len`
/// bytes. A tap outside `src` reads `border_value` (`GYROFUSE_BORDER_CONSTANT`) or the nearest
/// edge pixel (`GYROFUSE_BORDER_REPLICATE`). `dst` is untouched on error; overlapping `src`
/// and `dst`, or a `dst` over the engine's own memory, are `GYROFUSE_BAD_BUFFER`.
///
/// # Safety
/// `engine` is NULL or live; `src` holds `src_len` readable bytes, `dst` `dst_len` writable ones.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)] // The C call's arguments, one each.
pub unsafe extern "C" fn gyrofuse_engine_warp_u8(
    engine: *const gyrofuse_engine,
    frame_a: i64,
    frame_b: i64,
    level: u32,
    src: *const u8,
    src_len: usize,
    src_stride: usize,
    dst: *mut u8,
    dst_len: usize,
    dst_stride: usize,
    width: u32,
    height: u32,
    channels: u32,
    border: i32,
    border_value: u8,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        // SAFETY: the caller's promises, passed on.
        unsafe {
            warp(
                engine,
                frame_a,
                frame_b,
                level,
                src,
                src_len,
                src_stride,
                dst,
                dst_len,
                dst_stride,
                width,
                height,
                channels,
                border,
                border_value,
            )
        }
    })
}

/// As `gyrofuse_engine_warp_u8` for float planes: strides and lengths count floats, values
/// are not rounded.
///
/// # Safety
/// `engine` is NULL or live; `src` holds `src_len` readable floats, `dst` `dst_len` writable ones.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)] // The C call's arguments, one each.
pub unsafe extern "C" fn gyrofuse_engine_warp_f32(
    engine: *const gyrofuse_engine,
    frame_a: i64,
    frame_b: i64,
    level: u32,
    src: *const f32,
    src_len: usize,
    src_stride: usize,
    dst: *mut f32,
    dst_len: usize,
    dst_stride: usize,
    width: u32,
    height: u32,
    channels: u32,
    border: i32,
    border_value: f32,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        // SAFETY: the caller's promises, passed on.
        unsafe {
            warp(
                engine,
                frame_a,
                frame_b,
                level,
                src,
                src_len,
                src_stride,
                dst,
                dst_len,
                dst_stride,
                width,
                height,
                channels,
                border,
                border_value,
            )
        }
    })
}

/// The push and history counters into `*out`, after draining the gyro queue. `out` inside
/// the engine is `GYROFUSE_BAD_BUFFER`.
///
/// # Safety
/// `engine` is NULL or live; `out` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_engine_stats(
    engine: *const gyrofuse_engine,
    out: *mut gyrofuse_stats,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        let e = try_engine!(engine);
        check_out!(out);
        if over_engine(e, out.cast_const(), 1) {
            return GYROFUSE_BAD_BUFFER;
        }
        let s = e.stats();
        // SAFETY: non-NULL and writable (caller's promise).
        unsafe { out.write(s) };
        GYROFUSE_OK
    })
}

mod model;
pub use model::{gyrofuse_flow_model, gyrofuse_flow_outputs, gyrofuse_rgb8_frame};
mod sync;
pub use sync::{
    gyrofuse_engine_new_with_sync, gyrofuse_engine_sync_add_luma, gyrofuse_engine_sync_add_matches,
    gyrofuse_engine_sync_apply, gyrofuse_engine_sync_estimate, gyrofuse_engine_sync_reset,
    gyrofuse_sync_config_default,
};

#[cfg(test)]
mod tests {
    use super::*;
    use core::ffi::CStr;

    #[test]
    fn version_is_cargo_version() {
        // SAFETY: gyrofuse_version returns a static C string.
        let v = unsafe { CStr::from_ptr(gyrofuse_version()) };
        assert_eq!(v.to_str().unwrap(), env!("CARGO_PKG_VERSION"));
    }

    #[test]
    fn messages_never_null() {
        for n in [-1, 0, 100, 205, 900, 12345] {
            // SAFETY: static C strings.
            let m = unsafe { CStr::from_ptr(gyrofuse_result_message(n)) };
            assert!(!m.to_bytes().is_empty());
        }
    }

    #[test]
    fn lengths_beyond_isize_are_bad_lengths() {
        let config = crate::config::gyrofuse_config {
            stream_width: 80,
            stream_height: 60,
            intrinsics_at_stream_size: 1,
            stream_intrinsics: [57.0, 57.0, 40.0, 30.0, 0.0],
            readout_ns: 30_000_000,
            ..gyrofuse_config::DEFAULT
        };
        let mut e = core::ptr::null_mut();
        // SAFETY: valid pointers.
        assert_eq!(unsafe { gyrofuse_engine_new(&config, &mut e) }, GYROFUSE_OK);
        let (t, r) = ([0i64; 1], [0f32; 3]);
        let mut f = [0f32; 4];
        // SAFETY: the lengths are refused before any slice is made.
        unsafe {
            assert_eq!(
                gyrofuse_engine_push_gyro(e, t.as_ptr(), r.as_ptr(), usize::MAX / 8),
                GYROFUSE_BAD_LENGTH
            );
            assert_eq!(
                gyrofuse_engine_push_sensor_events(e, r.as_ptr().cast(), usize::MAX),
                GYROFUSE_BAD_LENGTH
            );
            let code =
                gyrofuse_engine_field(e, 1, 2, 0, 0, f.as_mut_ptr(), usize::MAX / 2, 80, 60, 160);
            assert_eq!(code, GYROFUSE_BAD_LENGTH);
            gyrofuse_engine_free(e);
        }
    }

    #[test]
    fn misaligned_and_overlapping_buffers_are_bad_buffers() {
        let config = crate::config::gyrofuse_config {
            stream_width: 80,
            stream_height: 60,
            intrinsics_at_stream_size: 1,
            stream_intrinsics: [57.0, 57.0, 40.0, 30.0, 0.0],
            readout_ns: 30_000_000,
            ..gyrofuse_config::DEFAULT
        };
        let mut e = core::ptr::null_mut();
        // SAFETY: valid pointers.
        assert_eq!(unsafe { gyrofuse_engine_new(&config, &mut e) }, GYROFUSE_OK);
        let t = [0i64; 3];
        let r = [0f32; 12];
        let misaligned_t = t.as_ptr().cast::<u8>().wrapping_add(1).cast::<i64>();
        let misaligned_r = r.as_ptr().cast::<u8>().wrapping_add(2).cast::<f32>();
        let mut plane = [0u8; 80 * 60 * 2];
        let mut stats = crate::engine::gyrofuse_stats::default();
        let stats_misaligned =
            (&raw mut stats).cast::<u8>().wrapping_add(1).cast::<crate::engine::gyrofuse_stats>();
        // SAFETY: every pointer is valid or refused before it is dereferenced.
        unsafe {
            assert_eq!(
                gyrofuse_engine_push_gyro(e, misaligned_t, r.as_ptr(), 1),
                GYROFUSE_BAD_BUFFER
            );
            assert_eq!(
                gyrofuse_engine_push_gyro(e, t.as_ptr(), misaligned_r, 1),
                GYROFUSE_BAD_BUFFER
            );
            assert_eq!(gyrofuse_engine_stats(e, stats_misaligned), GYROFUSE_BAD_BUFFER);
            let p = plane.as_mut_ptr();
            // dst starts inside src: overlapping.
            let code = gyrofuse_engine_warp_u8(
                e,
                1,
                2,
                0,
                p,
                4800,
                80,
                p.add(100),
                4800,
                80,
                80,
                60,
                1,
                0,
                0,
            );
            assert_eq!(code, GYROFUSE_BAD_BUFFER);
            // Adjacent halves do not overlap: the call goes on (and finds no frames).
            let code = gyrofuse_engine_warp_u8(
                e,
                1,
                2,
                0,
                p,
                4800,
                80,
                p.add(4800),
                4800,
                80,
                80,
                60,
                1,
                0,
                0,
            );
            assert_eq!(code, GYROFUSE_UNKNOWN_FRAME);
            assert_eq!(gyrofuse_engine_stats(e, &mut stats), GYROFUSE_OK);
            assert_eq!(stats.accepted, 0, "nothing refused was pushed");
            gyrofuse_engine_free(e);
        }
    }

    /// Issue 24: `written` inside `out` returned 0 and corrupted `out[5]`.
    #[test]
    #[cfg_attr(miri, ignore = "builds an engine and computes homographies: minutes under Miri")]
    fn written_inside_out_is_a_bad_buffer() {
        let e = test_engine();
        let t: Vec<i64> = (0..=200).map(|i| i * 1_000_000).collect();
        let r = vec![0.1f32; 3 * t.len()];
        let mut out = [7.0f64; 14 * 9];
        // SAFETY: valid pointers; `written` points into `out` on purpose.
        unsafe {
            assert_eq!(gyrofuse_engine_push_gyro(e, t.as_ptr(), r.as_ptr(), t.len()), GYROFUSE_OK);
            assert_eq!(gyrofuse_engine_push_frame(e, 1, 10_000_000, 5_000_000, -1), GYROFUSE_OK);
            assert_eq!(gyrofuse_engine_push_frame(e, 2, 43_333_333, 5_000_000, -1), GYROFUSE_OK);
            let written = out.as_mut_ptr().add(5).cast::<usize>();
            let code = gyrofuse_engine_homographies(e, 1, 2, out.as_mut_ptr(), out.len(), written);
            assert_eq!(code, GYROFUSE_BAD_BUFFER);
            assert!(out.iter().all(|v| *v == 7.0), "untouched");
            let mut n = 0;
            assert_eq!(
                gyrofuse_engine_homographies(e, 1, 2, out.as_mut_ptr(), out.len(), &mut n),
                GYROFUSE_OK
            );
            assert_eq!(n, 14 * 9);
            let mut stats = crate::engine::gyrofuse_stats::default();
            let inside = e.cast::<crate::engine::gyrofuse_stats>();
            assert_eq!(
                gyrofuse_engine_stats(e, inside),
                GYROFUSE_BAD_BUFFER,
                "stats over the engine"
            );
            let (over, len) = (e.cast::<f32>(), size_of::<crate::engine::Engine>() / 4);
            assert_eq!(
                gyrofuse_engine_field(e, 1, 2, 4, 0, over, len, 50, 37, 100),
                GYROFUSE_BAD_BUFFER
            );
            let h = e.cast::<f64>();
            assert_eq!(
                gyrofuse_engine_homographies(e, 1, 2, h, 14 * 9, &mut n),
                GYROFUSE_BAD_BUFFER
            );
            assert!(gyrofuse_engine_stats(e, &mut stats) == GYROFUSE_OK, "the engine is intact");
            assert_eq!(gyrofuse_engine_stats(e, &mut stats), GYROFUSE_OK);
            assert_eq!(gyrofuse_engine_free(e), GYROFUSE_OK);
        }
    }

    /// A pointer that is no engine (here zeroed memory) is refused, never used; NULL frees
    /// nothing. (A second free of a real engine is the C test's, tests/c_abuse.rs: in Rust it
    /// would read freed memory.)
    #[test]
    fn a_pointer_that_is_no_engine_is_a_bad_handle() {
        // Writable memory, as an engine's is: its magic word is read with an atomic load.
        let mut fake = [0u64; 8];
        let p = fake.as_mut_ptr().cast::<gyrofuse_engine>().cast_const();
        let misaligned = p.cast::<u8>().wrapping_add(1).cast::<gyrofuse_engine>();
        let (t, r) = ([1i64], [0f32; 3]);
        let mut stats = crate::engine::gyrofuse_stats::default();
        // SAFETY: `fake` is readable; the calls refuse it before reading anything but its first
        // word.
        unsafe {
            assert_eq!(
                gyrofuse_engine_push_gyro(p, t.as_ptr(), r.as_ptr(), 1),
                GYROFUSE_BAD_HANDLE
            );
            assert_eq!(gyrofuse_engine_stats(p, &mut stats), GYROFUSE_BAD_HANDLE);
            assert_eq!(gyrofuse_engine_reset(p), GYROFUSE_BAD_HANDLE);
            assert_eq!(gyrofuse_engine_stats(misaligned, &mut stats), GYROFUSE_BAD_HANDLE);
            assert_eq!(gyrofuse_engine_free(p.cast_mut()), GYROFUSE_BAD_HANDLE);
            assert_eq!(gyrofuse_engine_free(core::ptr::null_mut()), GYROFUSE_OK);
        }
        assert_eq!(fake, [0; 8], "nothing written");
    }

    #[test]
    fn new_refuses_an_out_inside_the_config() {
        let mut config = [crate::config::gyrofuse_config::DEFAULT];
        let out = config.as_mut_ptr().cast::<*mut gyrofuse_engine>();
        // SAFETY: valid pointers; `out` overlaps `config` on purpose.
        assert_eq!(unsafe { gyrofuse_engine_new(config.as_ptr(), out) }, GYROFUSE_BAD_BUFFER);
    }

    fn test_engine() -> *mut gyrofuse_engine {
        let config = crate::engine::tests::config();
        let mut e = core::ptr::null_mut();
        // SAFETY: valid pointers.
        assert_eq!(unsafe { gyrofuse_engine_new(&config, &mut e) }, GYROFUSE_OK);
        e
    }

    #[test]
    fn boundary_catches_panics() {
        assert_eq!(boundary(GYROFUSE_PANIC, || panic!("a bug")), GYROFUSE_PANIC);
    }
}
