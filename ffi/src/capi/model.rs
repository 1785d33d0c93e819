//! The `extern "C"` functions of the GyroFlow+ network: load a model (file or bytes), ask what
//! it is, run it on two frames and a gyro field, or on two frames of an engine, and read the
//! message of the last failed model call. Built always; without the feature `network` every load
//! returns `GYROFUSE_MODEL_NOT_BUILT` ([`crate::network`]) and no tract is linked.
//!
//! Unlike the engine's calls these allocate (tract): load once, run on a thread where
//! allocation is acceptable. A model may be run from several threads at once; it must not be
//! freed while a call on it runs.

use core::ffi::{CStr, c_char};
use std::cell::RefCell;
use std::ffi::CString;

use super::{boundary, fits_a_slice, gyrofuse_engine, span};
use crate::network::{ModelError, Network, Outputs, Rgb8, gyrofuse_model_info};
use crate::result::gyrofuse_result::{self, *};

/// A loaded GyroFlow+ model. Opaque; made by `gyrofuse_flow_model_load_file` or
/// `gyrofuse_flow_model_load_bytes`, freed by `gyrofuse_flow_model_free`.
#[allow(non_camel_case_types)] // The C name.
pub struct gyrofuse_flow_model {
    _private: [u8; 0],
}

/// An interleaved 8-bit RGB frame the caller owns: `width × height` pixels, rows `stride`
/// bytes apart (at least `3 * width`), in `data` of `len` bytes (at least
/// `stride * (height - 1) + 3 * width`).
#[allow(non_camel_case_types)] // The C name.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct gyrofuse_rgb8_frame {
    /// The first byte of the first row.
    pub data: *const u8,
    /// Bytes readable at `data`.
    pub len: usize,
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// Bytes from one row to the next.
    pub stride: usize,
}

/// Where a run writes, at the frame size and tightly packed. `flow` is required: interleaved
/// (u, v) floats, px, `2 * width * height`. The others may be NULL: `fusion_map`
/// (`width * height` floats in [0, 1], the weight of the image-based flow), `homography_field`
/// (as `flow`), `homography` (9 doubles, row-major, `h33 = 1`; NaN where the field is
/// degenerate). Nothing is written on error.
#[allow(non_camel_case_types)] // The C name.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct gyrofuse_flow_outputs {
    /// The fused forward flow a → b.
    pub flow: *mut f32,
    /// Floats writable at `flow`.
    pub flow_len: usize,
    /// The SGF fusion map, or NULL.
    pub fusion_map: *mut f32,
    /// Floats writable at `fusion_map`.
    pub fusion_map_len: usize,
    /// The homography decoder's dense field, or NULL.
    pub homography_field: *mut f32,
    /// Floats writable at `homography_field`.
    pub homography_field_len: usize,
    /// The fitted 3×3 homography (9 doubles), or NULL.
    pub homography: *mut f64,
}

thread_local! {
    /// The message of the calling thread's last failed model call.
    static LAST_ERROR: RefCell<Option<CString>> = const { RefCell::new(None) };
}

/// Remembers `e`'s message for `gyrofuse_model_last_error` and returns its code.
fn fail(e: ModelError) -> gyrofuse_result {
    let text: Vec<u8> = e.message.into_bytes().into_iter().filter(|b| *b != 0).collect();
    let message = CString::new(text).unwrap_or_default();
    LAST_ERROR.with(|m| *m.borrow_mut() = Some(message));
    e.code
}

/// What went wrong in the last model call (`gyrofuse_flow_model_*`, `gyrofuse_engine_fused_flow`)
/// that failed on the calling thread, naming the cause (a path, a metadata key, a buffer size,
/// tract's own error): a NUL-terminated English string, "" if none failed. Valid until the next
/// model call on this thread.
#[unsafe(no_mangle)]
pub extern "C" fn gyrofuse_model_last_error() -> *const c_char {
    const EMPTY: &CStr = c"";
    boundary(EMPTY.as_ptr(), || {
        LAST_ERROR.with(|m| m.borrow().as_ref().map_or(EMPTY.as_ptr(), |s| s.as_ptr()))
    })
}

/// A frame from C, or the code of what is wrong with its pointer or length; its size, stride
/// and length are checked by the call it goes to (`Rgb8::check`).
///
/// # Safety
/// `f.data` is NULL or holds `f.len` readable bytes.
unsafe fn frame<'a>(f: &gyrofuse_rgb8_frame, which: &str) -> Result<Rgb8<'a>, ModelError> {
    if f.data.is_null() {
        return Err(ModelError::new(GYROFUSE_NULL_POINTER, format!("{which}'s data is NULL")));
    }
    if !fits_a_slice(f.data, f.len) {
        return Err(ModelError::new(
            GYROFUSE_BAD_LENGTH,
            format!("{which}'s length {} is too large", f.len),
        ));
    }
    // SAFETY: non-NULL, the size fits isize (checked); the caller promises `len` readable bytes.
    let data = unsafe { core::slice::from_raw_parts(f.data, f.len) };
    Ok(Rgb8 { data, width: f.width as usize, height: f.height as usize, stride: f.stride })
}

/// The output slices from C, checked: `flow` non-NULL, every pointer aligned, every length
/// within `isize::MAX` bytes, no output overlapping another or an input.
///
/// # Safety
/// Each non-NULL pointer of `o` holds its length of writable elements.
unsafe fn outputs<'a>(
    o: &gyrofuse_flow_outputs,
    inputs: &[(usize, usize)],
) -> Result<Outputs<'a>, ModelError> {
    let bad = |what: &str| {
        ModelError::new(GYROFUSE_BAD_BUFFER, format!("the {what} buffer is misaligned"))
    };
    if o.flow.is_null() {
        return Err(ModelError::new(GYROFUSE_NULL_POINTER, "the flow buffer is NULL"));
    }
    if !o.flow.is_aligned() {
        return Err(bad("flow"));
    }
    if !o.fusion_map.is_null() && !o.fusion_map.is_aligned() {
        return Err(bad("fusion map"));
    }
    if !o.homography_field.is_null() && !o.homography_field.is_aligned() {
        return Err(bad("homography field"));
    }
    if !o.homography.is_null() && !o.homography.is_aligned() {
        return Err(bad("homography"));
    }
    let lengths = [
        fits_a_slice(o.flow.cast_const(), o.flow_len),
        o.fusion_map.is_null() || fits_a_slice(o.fusion_map.cast_const(), o.fusion_map_len),
        o.homography_field.is_null()
            || fits_a_slice(o.homography_field.cast_const(), o.homography_field_len),
    ];
    if lengths.contains(&false) {
        return Err(ModelError::new(GYROFUSE_BAD_LENGTH, "an output length is too large"));
    }
    let mut spans = vec![span(o.flow.cast_const(), o.flow_len)];
    if !o.fusion_map.is_null() {
        spans.push(span(o.fusion_map.cast_const(), o.fusion_map_len));
    }
    if !o.homography_field.is_null() {
        spans.push(span(o.homography_field.cast_const(), o.homography_field_len));
    }
    if !o.homography.is_null() {
        spans.push(span(o.homography.cast_const(), 9));
    }
    for (i, a) in spans.iter().enumerate() {
        let clash = spans.iter().skip(i + 1).chain(inputs).any(|b| a.0 < b.1 && b.0 < a.1);
        if clash {
            return Err(ModelError::new(
                GYROFUSE_BAD_BUFFER,
                "an output buffer overlaps another buffer of the call",
            ));
        }
    }
    // SAFETY (all four): non-NULL where made, aligned, sizes fit isize (checked); the caller
    // promises the lengths writable and not aliased (overlaps with the call's other buffers
    // were refused above).
    Ok(Outputs {
        flow: unsafe { core::slice::from_raw_parts_mut(o.flow, o.flow_len) },
        fusion_map: (!o.fusion_map.is_null())
            .then(|| unsafe { core::slice::from_raw_parts_mut(o.fusion_map, o.fusion_map_len) }),
        homography_field: (!o.homography_field.is_null()).then(|| unsafe {
            core::slice::from_raw_parts_mut(o.homography_field, o.homography_field_len)
        }),
        homography: (!o.homography.is_null())
            .then(|| unsafe { &mut *o.homography.cast::<[f64; 9]>() }),
    })
}

fn network<'a>(m: *const gyrofuse_flow_model) -> Result<&'a Network, ModelError> {
    if m.is_null() {
        return Err(ModelError::new(GYROFUSE_NULL_POINTER, "the model is NULL"));
    }
    // SAFETY: a non-NULL handle came from a gyrofuse_flow_model_load_* call and is not yet freed
    // (caller's promise); it is a `Box<Network>` cast to the opaque type.
    Ok(unsafe { &*m.cast::<Network>() })
}

/// Writes a loaded network into `*out`.
///
/// # Safety
/// `out` is non-NULL, aligned and writable.
unsafe fn store(
    loaded: Result<Box<Network>, ModelError>,
    out: *mut *mut gyrofuse_flow_model,
) -> gyrofuse_result {
    match loaded {
        Ok(n) => {
            // SAFETY: checked by the caller.
            unsafe { out.write(Box::into_raw(n).cast()) };
            GYROFUSE_OK
        }
        Err(e) => fail(e),
    }
}

/// `GYROFUSE_NULL_POINTER` / `GYROFUSE_BAD_BUFFER` unless `out` is non-NULL and aligned.
fn check_out_handle(out: *mut *mut gyrofuse_flow_model) -> Result<(), ModelError> {
    if out.is_null() {
        return Err(ModelError::new(GYROFUSE_NULL_POINTER, "out is NULL"));
    }
    if !out.is_aligned() {
        return Err(ModelError::new(GYROFUSE_BAD_BUFFER, "out is misaligned"));
    }
    Ok(())
}

/// Loads the GyroFlow+ ONNX model at `path` (NUL-terminated, UTF-8) into `*out`: checks its
/// inputs, outputs and `gyrofuse.*` metadata against the runtime's contract, fixes the input
/// size, optimises and plans it (hundreds of ms; allocates). `threads`: 1 runs every inference
/// on the calling thread, more start a private pool of that many threads, 0 takes the
/// machine's parallelism. On error `*out` is untouched and `gyrofuse_model_last_error` names
/// the cause.
///
/// # Safety
/// `path` is NULL or a NUL-terminated string; `out` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_flow_model_load_file(
    path: *const c_char,
    threads: u32,
    out: *mut *mut gyrofuse_flow_model,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        if let Err(e) = check_out_handle(out) {
            return fail(e);
        }
        if path.is_null() {
            return fail(ModelError::new(GYROFUSE_NULL_POINTER, "path is NULL"));
        }
        // SAFETY: non-NULL; the caller promises a NUL-terminated string.
        let path = unsafe { CStr::from_ptr(path) };
        let Ok(path) = path.to_str() else {
            return fail(ModelError::new(GYROFUSE_MODEL_UNREADABLE, "the model path is not UTF-8"));
        };
        // SAFETY: `out` checked above.
        unsafe { store(Network::from_path(path, threads), out) }
    })
}

/// Loads a GyroFlow+ ONNX model from the `len` bytes at `bytes` (an app's asset, a file
/// mapped in memory) into `*out`, as `gyrofuse_flow_model_load_file`. The bytes are not kept:
/// the caller may free them once the call returns.
///
/// # Safety
/// `bytes` is NULL or holds `len` readable bytes; `out` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_flow_model_load_bytes(
    bytes: *const u8,
    len: usize,
    threads: u32,
    out: *mut *mut gyrofuse_flow_model,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        if let Err(e) = check_out_handle(out) {
            return fail(e);
        }
        if bytes.is_null() {
            return fail(ModelError::new(GYROFUSE_NULL_POINTER, "bytes is NULL"));
        }
        if !fits_a_slice(bytes, len) {
            return fail(ModelError::new(GYROFUSE_BAD_LENGTH, format!("a model of {len} bytes")));
        }
        // SAFETY: non-NULL, the size fits isize (checked); the caller promises `len` bytes.
        let bytes = unsafe { core::slice::from_raw_parts(bytes, len) };
        // SAFETY: `out` checked above.
        unsafe { store(Network::from_bytes(bytes, threads), out) }
    })
}

/// Frees a model; NULL is a no-op. No other call on it may run or follow.
///
/// # Safety
/// `model` is NULL or came from a `gyrofuse_flow_model_load_*` call and was not freed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_flow_model_free(model: *mut gyrofuse_flow_model) {
    boundary((), || {
        if !model.is_null() {
            // SAFETY: from Box::into_raw in a load call, freed once (caller's promise).
            drop(unsafe { Box::from_raw(model.cast::<Network>()) });
        }
    });
}

/// What the model is (input size, precision, its gyro field mode, threads) into `*out`.
///
/// # Safety
/// `model` is NULL or live; `out` is NULL or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_flow_model_info(
    model: *const gyrofuse_flow_model,
    out: *mut gyrofuse_model_info,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        if out.is_null() {
            return fail(ModelError::new(GYROFUSE_NULL_POINTER, "out is NULL"));
        }
        if !out.is_aligned() {
            return fail(ModelError::new(GYROFUSE_BAD_BUFFER, "out is misaligned"));
        }
        match network(model) {
            Ok(n) => {
                // SAFETY: non-NULL, aligned (checked) and writable (caller's promise).
                unsafe { out.write(n.info()) };
                GYROFUSE_OK
            }
            Err(e) => fail(e),
        }
    })
}

/// The inputs' byte ranges, for the overlap check of the outputs.
fn input_spans(
    a: &gyrofuse_rgb8_frame,
    b: &gyrofuse_rgb8_frame,
    gyro: (*const f32, usize),
) -> [(usize, usize); 3] {
    [span(a.data, a.len), span(b.data, b.len), span(gyro.0, gyro.1)]
}

/// Runs the network on frames `*frame_a` → `*frame_b` (same size, any size: they are resized
/// to the network's input) with `gyro_field`, the forward gyro field a → b at the frame size
/// (`gyro_field_len` = `2 * width * height` interleaved floats, px, e.g. from
/// `gyrofuse_engine_field` at level 0, direction forward, with the model's field mode), into
/// `*outputs` at the frame size. Allocates (tract). On error nothing is written and
/// `gyrofuse_model_last_error` names the cause.
///
/// # Safety
/// `model` is NULL or live; the frames' and outputs' pointers hold their lengths; `gyro_field`
/// is NULL or holds `gyro_field_len` readable floats.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_flow_model_run(
    model: *const gyrofuse_flow_model,
    frame_a: *const gyrofuse_rgb8_frame,
    frame_b: *const gyrofuse_rgb8_frame,
    gyro_field: *const f32,
    gyro_field_len: usize,
    outputs: *const gyrofuse_flow_outputs,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        // SAFETY: the caller's promises, as documented; each helper checks before it reads.
        let run = || unsafe {
            let (fa, fb, o) = (
                handle_ref(frame_a, "frame_a")?,
                handle_ref(frame_b, "frame_b")?,
                handle_ref(outputs, "outputs")?,
            );
            if gyro_field.is_null() {
                return Err(ModelError::new(GYROFUSE_NULL_POINTER, "gyro_field is NULL"));
            }
            if !gyro_field.is_aligned() {
                return Err(ModelError::new(GYROFUSE_BAD_BUFFER, "gyro_field is misaligned"));
            }
            if !fits_a_slice(gyro_field, gyro_field_len) {
                return Err(ModelError::new(GYROFUSE_BAD_LENGTH, "gyro_field_len is too large"));
            }
            let (a, b) = (frame(fa, "frame a")?, frame(fb, "frame b")?);
            let out = self::outputs(o, &input_spans(fa, fb, (gyro_field, gyro_field_len)))?;
            let gyro = core::slice::from_raw_parts(gyro_field, gyro_field_len);
            network(model)?.run(a, b, gyro, out)
        };
        run().map_or_else(fail, |()| GYROFUSE_OK)
    })
}

/// `&T` from a pointer, or the error naming `what`.
///
/// # Safety
/// `p` is NULL or points to a live `T`.
unsafe fn handle_ref<'a, T>(p: *const T, what: &str) -> Result<&'a T, ModelError> {
    if p.is_null() {
        return Err(ModelError::new(GYROFUSE_NULL_POINTER, format!("{what} is NULL")));
    }
    if !p.is_aligned() {
        return Err(ModelError::new(GYROFUSE_BAD_BUFFER, format!("{what} is misaligned")));
    }
    // SAFETY: non-NULL and aligned (checked); the caller promises a live value.
    Ok(unsafe { &*p })
}

/// The whole pipeline on frames `frame_a` → `frame_b` of an engine: the engine's forward gyro
/// field at the stream size (as `gyrofuse_engine_field` at level 0), then the network on the
/// two RGB8 frames `*image_a`, `*image_b` (the stream's size) into `*outputs`. The engine's
/// `field_mode` must be the model's (`gyrofuse_model_info.field_mode`), else
/// `GYROFUSE_MODEL_FIELD_MODE`. The engine is locked only while its gyro field is computed;
/// the push calls are never blocked. Allocates (the gyro field and tract). On error nothing is
/// written and `gyrofuse_model_last_error` names the cause.
///
/// # Safety
/// `engine` and `model` are NULL or live; the images' and outputs' pointers hold their lengths.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn gyrofuse_engine_fused_flow(
    engine: *const gyrofuse_engine,
    model: *const gyrofuse_flow_model,
    frame_a: i64,
    frame_b: i64,
    image_a: *const gyrofuse_rgb8_frame,
    image_b: *const gyrofuse_rgb8_frame,
    outputs: *const gyrofuse_flow_outputs,
) -> gyrofuse_result {
    boundary(GYROFUSE_PANIC, || {
        // SAFETY: the caller's promises, as documented; each helper checks before it reads.
        let run = || unsafe {
            let e = super::engine(engine).map_err(|code| {
                ModelError::new(code, "the engine is NULL, or not a live engine")
            })?;
            let (ia, ib, o) = (
                handle_ref(image_a, "image_a")?,
                handle_ref(image_b, "image_b")?,
                handle_ref(outputs, "outputs")?,
            );
            let (a, b) = (frame(ia, "image a")?, frame(ib, "image b")?);
            let out = self::outputs(o, &input_spans(ia, ib, (core::ptr::null(), 0)))?;
            e.fused_flow(network(model)?, frame_a, frame_b, a, b, out)
        };
        run().map_or_else(fail, |()| GYROFUSE_OK)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn last_error() -> String {
        // SAFETY: a NUL-terminated string valid until the next model call on this thread.
        unsafe { CStr::from_ptr(gyrofuse_model_last_error()) }.to_string_lossy().into_owned()
    }

    #[test]
    fn bad_arguments_are_refused_with_a_message() {
        let mut m = core::ptr::null_mut();
        // SAFETY: NULL and valid pointers only.
        unsafe {
            assert_eq!(
                gyrofuse_flow_model_load_file(core::ptr::null(), 1, &mut m),
                GYROFUSE_NULL_POINTER
            );
            assert_eq!(last_error(), "path is NULL");
            assert_eq!(
                gyrofuse_flow_model_load_bytes(b"x".as_ptr(), 1, 1, core::ptr::null_mut()),
                GYROFUSE_NULL_POINTER
            );
            assert_eq!(last_error(), "out is NULL");
        }
        assert!(m.is_null(), "nothing written on error");
    }

    #[cfg(not(feature = "network"))]
    #[test]
    fn without_the_feature_every_call_says_so() {
        let mut m = core::ptr::null_mut();
        // SAFETY: valid pointers.
        let code = unsafe { gyrofuse_flow_model_load_bytes(b"onnx".as_ptr(), 4, 1, &mut m) };
        assert_eq!(code, GYROFUSE_MODEL_NOT_BUILT);
        assert!(last_error().contains("feature `network`"));
    }

    #[cfg(feature = "network")]
    #[test]
    fn garbage_bytes_are_an_invalid_model() {
        let mut m = core::ptr::null_mut();
        // SAFETY: valid pointers.
        let code =
            unsafe { gyrofuse_flow_model_load_bytes(b"not an onnx model".as_ptr(), 17, 1, &mut m) };
        assert_eq!(code, GYROFUSE_MODEL_INVALID);
        assert!(last_error().starts_with("not an ONNX model"), "{}", last_error());
        let missing = c"/nonexistent/gyroflow.onnx";
        // SAFETY: valid pointers.
        let code = unsafe { gyrofuse_flow_model_load_file(missing.as_ptr(), 1, &mut m) };
        assert_eq!(code, GYROFUSE_MODEL_UNREADABLE);
        assert!(last_error().contains("/nonexistent/gyroflow.onnx"), "{}", last_error());
        assert!(m.is_null());
    }
}
