//! The `extern "C"` functions of on-line gyro–camera sync: an engine made with sync, pairs
//! added from luma planes (tracked here) or from matches (an ISP's motion vectors), the
//! estimate, applying it, starting over. The logic is [`crate::engine::Engine`]'s `sync_*` and
//! [`crate::sync`]; this module only turns pointers into references and slices.
//!
//! Threads: every call here is compute side, from any thread. The sync state has its own lock,
//! taken before the engine's: an estimate runs on a copy of the gyro history and holds up only
//! the other sync calls and `gyrofuse_engine_reset`, never the per-frame calls or the sensor
//! thread's pushes. Allocation: none after `gyrofuse_engine_new_with_sync`.

use super::{boundary, engine, fits_a_slice, gyrofuse_engine, over_engine};
use crate::config::gyrofuse_config;
use crate::engine::Engine;
use crate::result::gyrofuse_result;
use crate::result::gyrofuse_result::*;
use crate::sync::{gyrofuse_point_match, gyrofuse_sync_config, gyrofuse_sync_estimate};

/// The default sync settings (see `gyrofuse_sync_config`): the host tool's (the core's
/// `SyncConfig` and `TrackerConfig` defaults), planes up to 400 × 300 (a half-size 800 × 600
/// stream). Read the values from it rather than assuming them: they follow the estimator's.
#[unsafe(no_mangle)]
pub extern "C" fn gyrofuse_sync_config_default() -> gyrofuse_sync_config {
    // Should reading the defaults ever panic, the zeroed configuration, which every check
    // refuses (no pairs needed, no search step), is given instead.
    boundary(gyrofuse_sync_config::ZEROED, gyrofuse_sync_config::defaults)
}

/// As `gyrofuse_engine_new`, with on-line sync set up by `*sync`: the estimator (64 frame
/// pairs × 256 matches, about 330 KiB), the tracker's workspace for a plane of
/// `max_plane_width × max_plane_height` (about 1.3 MB at 400 × 300), a buffer of
/// `GYROFUSE_SYNC_MAX_MATCHES` matches (64 KiB) and a copy of the gyro history (32 bytes a
/// sample of `history_capacity`) are allocated here, once; no sync call allocates. A `*sync` out of range is `GYROFUSE_BAD_CONFIG`. On error `*out` is untouched.
///
/// # Safety
/// `config`, `sync` and `out` are NULL or valid for reading / writing.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_engine_new_with_sync(
    config: *const gyrofuse_config,
    sync: *const gyrofuse_sync_config,
    out: *mut *mut gyrofuse_engine,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        check_out!(out);
        let (o, n) = (out.cast_const().cast::<u8>(), size_of::<usize>());
        if super::overlap(config.cast::<u8>(), size_of::<gyrofuse_config>(), o, n)
            || super::overlap(sync.cast::<u8>(), size_of::<gyrofuse_sync_config>(), o, n)
        {
            return GYROFUSE_BAD_BUFFER;
        }
        let config = try_ref!(config);
        let sync = try_ref!(sync);
        match Engine::new_with_sync(config, Some(sync)) {
            Ok(e) => {
                // SAFETY: `out` is non-NULL and writable (caller's promise).
                unsafe { out.write(Box::into_raw(e).cast()) };
                GYROFUSE_OK
            }
            Err(code) => code,
        }
    })
}

/// A byte slice of `$len` at `$p`: NULL is `GYROFUSE_NULL_POINTER`, a length beyond
/// `isize::MAX` `GYROFUSE_BAD_LENGTH`.
macro_rules! try_bytes {
    ($p:expr, $len:expr) => {{
        let (p, len): (*const u8, usize) = ($p, $len);
        if p.is_null() {
            return GYROFUSE_NULL_POINTER;
        }
        if !fits_a_slice(p, len) {
            return GYROFUSE_BAD_LENGTH;
        }
        // SAFETY: non-NULL, `u8` needs no alignment, the size fits `isize` (checked); the
        // caller promises `len` readable bytes.
        unsafe { core::slice::from_raw_parts(p, len) }
    }};
}

/// Compute side: tracks the luma plane `a` of frame `frame_a` into the plane `b` of frame
/// `frame_b` (the gyrofuse tracker: Shi–Tomasi corners, pyramidal Lucas–Kanade, forward-backward
/// check; O(W·H) plus a few hundred tracks) and adds the pair to the estimator. Both frames
/// must be among the last 64 pushed with `gyrofuse_engine_push_frame`, `frame_b` after
/// `frame_a`. Each plane is `width × height` bytes of 8-bit luma, rows `stride` bytes apart,
/// in a buffer of `a_len` / `b_len` bytes (at least `stride * (height - 1) + width`);
/// `scale` is stream px per plane px (2 for a half-size plane, 1 for the stream's size; the
/// plane must cover the whole stream). Feed consecutive pairs (the host tool feeds every
/// pair): the estimator keeps the last 64 pairs.
///
/// Errors: `GYROFUSE_SYNC_NOT_ENABLED`, `GYROFUSE_UNKNOWN_FRAME`,
/// `GYROFUSE_STRIDE_TOO_SMALL`, `GYROFUSE_BAD_LENGTH` (a buffer too short),
/// `GYROFUSE_SYNC_PLANE_TOO_LARGE` (above the configured maximum), `GYROFUSE_SYNC_BAD_PLANE`,
/// `GYROFUSE_SYNC_BAD_SCALE`, `GYROFUSE_BAD_FRAME`, `GYROFUSE_SYNC_FRAMES_OUT_OF_ORDER`,
/// `GYROFUSE_SYNC_NO_USABLE_MATCHES` (the tracker found nothing: the pair is not held, which
/// is harmless). Nothing is held on error.
///
/// # Safety
/// `engine` is NULL or live; `a` holds `a_len` readable bytes, `b` `b_len`.
#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)] // The C call's arguments, one each.
pub unsafe extern "C" fn gyrofuse_engine_sync_add_luma(
    engine: *const gyrofuse_engine,
    frame_a: i64,
    frame_b: i64,
    a: *const u8,
    a_len: usize,
    b: *const u8,
    b_len: usize,
    width: u32,
    height: u32,
    stride: usize,
    scale: f32,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        let e = try_engine!(engine);
        let (a, b) = (try_bytes!(a, a_len), try_bytes!(b, b_len));
        if stride < width as usize {
            return GYROFUSE_STRIDE_TOO_SMALL;
        }
        let needed = match (height as usize).checked_sub(1) {
            Some(rows) => rows.checked_mul(stride).and_then(|n| n.checked_add(width as usize)),
            None => Some(0),
        };
        if needed.is_none_or(|n| a.len() < n || b.len() < n) {
            return GYROFUSE_BAD_LENGTH;
        }
        match e.sync_add_luma(frame_a, frame_b, a, b, width, height, stride, scale) {
            Ok(_) => GYROFUSE_OK,
            Err(code) => code,
        }
    })
}

/// Compute side: adds frames `frame_a` → `frame_b` with `count` point matches `m` (stream px,
/// e.g. an ISP's motion vectors brought to the stream's pixels), at most
/// `GYROFUSE_SYNC_MAX_MATCHES` (more is `GYROFUSE_BAD_LENGTH`). Matches that are not finite
/// or fall outside the frame are dropped; above 256 an even subset is kept. Errors as
/// `gyrofuse_engine_sync_add_luma`'s for the frames; `m` may be NULL only when `count` is 0
/// (then the pair is refused with `GYROFUSE_SYNC_NO_USABLE_MATCHES`).
///
/// # Safety
/// `engine` is NULL or live; `m` holds `count` readable matches.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_engine_sync_add_matches(
    engine: *const gyrofuse_engine,
    frame_a: i64,
    frame_b: i64,
    m: *const gyrofuse_point_match,
    count: usize,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        let e = try_engine!(engine);
        let m: &[gyrofuse_point_match] = if count == 0 {
            &[]
        } else {
            if m.is_null() {
                return GYROFUSE_NULL_POINTER;
            }
            if !m.is_aligned() {
                return GYROFUSE_BAD_BUFFER;
            }
            if count > crate::sync::GYROFUSE_SYNC_MAX_MATCHES as usize {
                return GYROFUSE_BAD_LENGTH;
            }
            // SAFETY: non-NULL, aligned, at most 4096 elements (checked); the caller promises
            // `count` readable matches.
            unsafe { core::slice::from_raw_parts(m, count) }
        };
        match e.sync_add_matches(frame_a, frame_b, m) {
            Ok(_) => GYROFUSE_OK,
            Err(code) => code,
        }
    })
}

/// Compute side: the gyro time offset and readout that best explain the held pairs under the
/// engine's own gyro history and camera (searched around the offset in use), into `*out`; on
/// a refusal `*out` is untouched and the code names the reason:
/// `GYROFUSE_SYNC_TOO_FEW_PAIRS` (fewer pairs than `min_pairs` still covered by the gyro
/// history: a pair needs its frames' gyro ± the search range), `GYROFUSE_SYNC_TOO_FEW_POINTS`,
/// `GYROFUSE_SYNC_MOTION_TOO_WEAK` (a still or steadily turning camera cannot tell the offset),
/// `GYROFUSE_SYNC_AT_SEARCH_EDGE`, `GYROFUSE_SYNC_READOUT_AT_BOUND`, `GYROFUSE_SYNC_UNCERTAIN`
/// (the pairs disagree), `GYROFUSE_SYNC_GYRO_TOO_DENSE`, `GYROFUSE_SYNC_NO_READOUT`;
/// `GYROFUSE_SYNC_NOT_ENABLED` without sync.
///
/// Cost: O(pairs · points · (grid points + iterations · (pairs + 1))), bounded by the
/// capacities (64 pairs × 256 points) and the configuration (at most 1001 grid points and 100
/// iterations): with the defaults (101 grid points, 30 iterations) 0.79 s for 51 pairs and
/// 6203 matches on one x86 core (release). It runs on a copy of the gyro history (taken under
/// the engine's lock in a fraction of a ms), under the sync state's own lock, so fields,
/// homographies and warps on other threads go on meanwhile. Meant to be called every N frames
/// (say once a second, or once enough pairs are held) on a worker thread, not per frame.
/// Allocates nothing.
///
/// # Safety
/// `engine` is NULL or live; `out` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_engine_sync_estimate(
    engine: *const gyrofuse_engine,
    out: *mut gyrofuse_sync_estimate,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        let e = try_engine!(engine);
        check_out!(out);
        if over_engine(e, out.cast_const(), 1) {
            return GYROFUSE_BAD_BUFFER;
        }
        match e.sync_estimate() {
            Ok(estimate) => {
                // SAFETY: non-NULL, aligned and writable (checked; caller's promise).
                unsafe { out.write(estimate) };
                GYROFUSE_OK
            }
            Err(code) => code,
        }
    })
}

/// Compute side: applies `*estimate`: from now on the camera's time base has its
/// `gyro_time_offset_ns`, and every frame the engine uses (held or pushed later) has its
/// `readout_ns` as skew, for fields, homographies, warps and later sync pairs; later estimates
/// search around the new offset. Only the offset and readout are read. Needs no sync (an
/// estimate kept from an earlier session may be applied to any engine). An offset beyond
/// `GYROFUSE_MAX_TIME_OFFSET_NS`, a readout outside 0..=1 s, or a held frame the new time base
/// makes impossible is `GYROFUSE_SYNC_BAD_ESTIMATE`, and nothing changes.
///
/// # Safety
/// `engine` is NULL or live; `estimate` is NULL or readable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_engine_sync_apply(
    engine: *const gyrofuse_engine,
    estimate: *const gyrofuse_sync_estimate,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        let e = try_engine!(engine);
        let estimate = try_ref!(estimate);
        match e.sync_apply(estimate) {
            Ok(()) => GYROFUSE_OK,
            Err(code) => code,
        }
    })
}

/// Compute side: starts sync over: forgets the held pairs and any applied estimate (back to
/// the configured `gyro_time_offset_ns` and each frame's own skew). `gyrofuse_engine_reset`
/// forgets the pairs too (their frames are gone) but keeps an applied estimate. Works on an
/// engine without sync (then only the applied estimate is forgotten).
///
/// # Safety
/// `engine` is NULL or live.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_engine_sync_reset(
    engine: *const gyrofuse_engine,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        try_engine!(engine).sync_reset();
        GYROFUSE_OK
    })
}
