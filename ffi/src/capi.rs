//! The `extern "C"` functions. Each body runs inside [`boundary`], which catches any panic and
//! turns it into `GYROFUSE_PANIC`; pointer checks return early through [`try_ref!`] and
//! [`try_slice!`]; outputs are written only once everything has succeeded. The logic lives in
//! [`crate::engine`]; this module only turns pointers into references and slices.
//!
//! Threads: `gyrofuse_engine_push_gyro` and `gyrofuse_engine_push_sensor_events` are wait-free
//! and must be called from one producer thread at a time (the sensor thread). Every other
//! engine call may come from any number of threads: they are serialized by the engine's lock,
//! which the push calls never take. `gyrofuse_engine_free` must not race with any other call.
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
/// into the history. `gyrofuse_engine_free` must not race with any other call. No call
/// allocates after `gyrofuse_engine_new`, and none lets a panic escape: a bug is reported as
/// `GYROFUSE_PANIC`.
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

/// The byte range `[start, end)` of `len` elements at `p`.
fn span<T>(p: *const T, len: usize) -> (usize, usize) {
    let start = p as usize;
    (start, start.saturating_add(len.saturating_mul(size_of::<T>())))
}

fn engine<'a>(e: *const gyrofuse_engine) -> Option<&'a Engine> {
    // SAFETY: a non-NULL handle came from gyrofuse_engine_new and is not yet freed (caller's
    // promise); it is a `Box<Engine>` cast to the opaque type.
    (!e.is_null()).then(|| unsafe { &*e.cast::<Engine>() })
}

macro_rules! try_engine {
    ($e:expr) => {
        match engine($e) {
            Some(e) => e,
            None => return GYROFUSE_NULL_POINTER,
        }
    };
}

/// The version of the library, "MAJOR.MINOR.PATCH", a static NUL-terminated string.
#[unsafe(no_mangle)]
pub extern "C" fn gyrofuse_version() -> *const c_char {
    const VERSION: &core::ffi::CStr =
        match core::ffi::CStr::from_bytes_with_nul(concat!(env!("CARGO_PKG_VERSION"), "\0").as_bytes()) {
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
        gyrofuse_result::from_number(i64::from(result)).map_or(UNKNOWN, gyrofuse_result::message).as_ptr()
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
        let config = try_ref!(config);
        check_out!(out);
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

/// Frees an engine; NULL is a no-op. No other call on it may run or follow.
///
/// # Safety
/// `engine` is NULL or came from `gyrofuse_engine_new` and was not freed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_engine_free(engine: *mut gyrofuse_engine) {
    boundary((), || {
        if !engine.is_null() {
            // SAFETY: it is the box gyrofuse_engine_new leaked (caller's promise).
            drop(unsafe { Box::from_raw(engine.cast::<Engine>()) });
        }
    })
}

/// Sensor thread: queues `count` gyro samples, `t_ns[i]` (ns, CLOCK_BOOTTIME) with rates
/// `rates_xyz[3i..3i+3]` (rad/s, Android device axes). Wait-free, takes no lock, allocates
/// nothing; one producer thread at a time. Samples with a negative time or a non-finite or
/// absurd rate are refused and counted; when the queue (4096 samples) is full the rest are
/// dropped and counted. Every other sample is queued, whatever the result, which is the code
/// of the first sample not queued (`GYROFUSE_GYRO_*`) or `GYROFUSE_OK`. Ordering and
/// duplicates are checked when a compute-side call drains the queue (see the statistics).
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
/// neither `out` nor `*written` is touched.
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
/// least `2 * width`), into `out` of `out_len` floats. `out` is untouched on error.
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
    if overlap(src, src_len, dst.cast_const(), dst_len) {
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
/// and `dst` are `GYROFUSE_BAD_BUFFER`.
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

/// The push and history counters into `*out`, after draining the gyro queue.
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
        let s = e.stats();
        // SAFETY: non-NULL and writable (caller's promise).
        unsafe { out.write(s) };
        GYROFUSE_OK
    })
}

mod model;
pub use model::{gyrofuse_flow_model, gyrofuse_flow_outputs, gyrofuse_rgb8_frame};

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
            assert_eq!(gyrofuse_engine_push_gyro(e, t.as_ptr(), r.as_ptr(), usize::MAX / 8), GYROFUSE_BAD_LENGTH);
            assert_eq!(gyrofuse_engine_push_sensor_events(e, r.as_ptr().cast(), usize::MAX), GYROFUSE_BAD_LENGTH);
            let code = gyrofuse_engine_field(e, 1, 2, 0, 0, f.as_mut_ptr(), usize::MAX / 2, 80, 60, 160);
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
        let stats_misaligned = (&raw mut stats).cast::<u8>().wrapping_add(1).cast::<crate::engine::gyrofuse_stats>();
        // SAFETY: every pointer is valid or refused before it is dereferenced.
        unsafe {
            assert_eq!(gyrofuse_engine_push_gyro(e, misaligned_t, r.as_ptr(), 1), GYROFUSE_BAD_BUFFER);
            assert_eq!(gyrofuse_engine_push_gyro(e, t.as_ptr(), misaligned_r, 1), GYROFUSE_BAD_BUFFER);
            assert_eq!(gyrofuse_engine_stats(e, stats_misaligned), GYROFUSE_BAD_BUFFER);
            let p = plane.as_mut_ptr();
            // dst starts inside src: overlapping.
            let code = gyrofuse_engine_warp_u8(e, 1, 2, 0, p, 4800, 80, p.add(100), 4800, 80, 80, 60, 1, 0, 0);
            assert_eq!(code, GYROFUSE_BAD_BUFFER);
            // Adjacent halves do not overlap: the call goes on (and finds no frames).
            let code = gyrofuse_engine_warp_u8(e, 1, 2, 0, p, 4800, 80, p.add(4800), 4800, 80, 80, 60, 1, 0, 0);
            assert_eq!(code, GYROFUSE_UNKNOWN_FRAME);
            assert_eq!(gyrofuse_engine_stats(e, &mut stats), GYROFUSE_OK);
            assert_eq!(stats.accepted, 0, "nothing refused was pushed");
            gyrofuse_engine_free(e);
        }
    }

    #[test]
    fn boundary_catches_panics() {
        assert_eq!(boundary(GYROFUSE_PANIC, || panic!("a bug")), GYROFUSE_PANIC);
    }
}
