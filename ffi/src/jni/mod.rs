//! The JNI binding (feature `jni`): the natives of `dev.gyrofuse.GyroFuse`
//! (android-shim/java/src/main/java/dev/gyrofuse/GyroFuse.java), over the same safe
//! [`Engine`] as the C API. Each entry point is a few lines:
//! `env.with_env(|env| inner(env, ..)).resolve::<ProjectPolicy>()`, with the one error policy
//! of [`policy`] turning every error and panic into a typed Java exception.
//!
//! - The Java object holds the `Box<Engine>` as a `long` handle; a 0 handle is refused here
//!   (`GYROFUSE_NULL_POINTER`). Use after `close()` is refused in Java, where every native call
//!   passes an in-flight guard that `close()` waits on before `nativeFree`, so a push racing a
//!   close from another thread never reaches freed memory.
//! - A direct buffer that is unusable (not direct, misaligned, overlapping the other buffer of
//!   the call; read-only or foreign byte order, refused in Java) is `GYROFUSE_BAD_BUFFER`.
//! - Fields and warps (8-bit and float planes, separate source and destination strides) go
//!   straight into direct buffers ([`buffers`]), without a copy; the homographies and counters
//!   (a few hundred bytes) are copied into Java arrays.
//! - The gyro pushes copy Java arrays in chunks into stack buffers: no allocation and no lock,
//!   like the C push.
//! - `JNI_OnLoad` caches the exception classes, on the thread that loads the library.
//! - Sync ([`sync`]): an engine made with a `SyncConfig`, luma planes from direct buffers,
//!   matches from a direct `FloatBuffer`, the estimate copied into two small arrays.
//!
//! Not here: the Android-facing adapters (`dev.gyrofuse.android`) and any Java-to-native
//! callback: native code never calls into Java except to throw.
#![allow(unsafe_code)] // Reason: JNI entry points are `#[unsafe(no_mangle)]`, and the `long` handle is a pointer.

pub mod buffers;
pub mod config;
pub mod model;
pub mod policy;
pub mod sync;

use core::ffi::c_void;

use jni::objects::{JClass, JDoubleArray, JFloatArray, JLongArray, JString};
use jni::sys::{jfloat, jint, jlong};
use jni::{Env, EnvUnowned, JavaVM};

use self::buffers::JBuffer;
use self::policy::{Error, ProjectPolicy, check};
use crate::config::gyrofuse_config;
use crate::engine::Engine;
use crate::result::gyrofuse_result::{self, *};
use gyrofuse_core::warp::{Pixel, Plane, PlaneMut};

/// Samples copied from Java per chunk of a `pushGyro(long[], float[])` (6 KiB of stack).
const PUSH_CHUNK: usize = 256;

/// Called by the JVM when `System.loadLibrary("gyrofuse")` loads the library: caches the
/// exception classes. A failure (classes not found) is described on stderr and the library
/// refused, so that the load fails with `UnsatisfiedLinkError` instead of a later call.
///
/// # Safety
/// Only the JVM calls it, with its own `JavaVM` pointer.
#[unsafe(no_mangle)]
pub unsafe extern "system" fn JNI_OnLoad(
    vm: *mut jni::sys::JavaVM,
    _reserved: *mut c_void,
) -> jint {
    let loaded = std::panic::catch_unwind(|| {
        if vm.is_null() {
            return false;
        }
        // SAFETY: the JVM passes its own, valid JavaVM pointer.
        let vm = unsafe { JavaVM::from_raw(vm) };
        vm.attach_current_thread(|env| -> jni::errors::Result<bool> {
            let cached = policy::cache_classes(env).is_ok();
            if env.exception_check() {
                env.exception_describe();
                env.exception_clear();
            }
            Ok(cached)
        })
        .unwrap_or(false)
    });
    if loaded.unwrap_or(false) { jni::sys::JNI_VERSION_1_6 } else { jni::sys::JNI_ERR }
}

/// The engine of a handle from `nativeNew`.
fn engine<'a>(handle: jlong) -> Result<&'a Engine, Error> {
    if handle == 0 {
        return Err(Error::detail(GYROFUSE_NULL_POINTER, "the engine handle is 0"));
    }
    // SAFETY: a non-zero handle came from `nativeNew` (GyroFuse.java keeps it private) and is
    // freed only by `nativeFree`, from `close()`, which first refuses new calls and waits for
    // every call in flight (GyroFuse.java's in-flight guard), so no native call outlives it.
    let e = unsafe { &*(handle as *const Engine) };
    if !e.is_live() {
        return Err(Error::detail(GYROFUSE_BAD_HANDLE, "the engine handle is not a live engine"));
    }
    Ok(e)
}

/// `v` as a u32, or `code`.
fn unsigned(v: jint, code: gyrofuse_result, what: &str) -> Result<u32, Error> {
    u32::try_from(v).map_err(|_| Error::detail(code, format!("{what} is negative ({v})")))
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeNew<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    scalars: JLongArray<'l>,
    reals: JDoubleArray<'l>,
) -> jlong {
    env.with_env(|env| new(env, &scalars, &reals)).resolve::<ProjectPolicy>()
}

fn new(
    env: &mut Env<'_>,
    scalars: &JLongArray<'_>,
    reals: &JDoubleArray<'_>,
) -> Result<jlong, Error> {
    if scalars.is_null() || reals.is_null() {
        return Err(Error::detail(GYROFUSE_NULL_POINTER, "config arrays are null"));
    }
    if scalars.len(env)? != config::SCALARS || reals.len(env)? != config::REALS {
        return Err(Error::detail(GYROFUSE_BAD_CONFIG, "config arrays of the wrong length"));
    }
    let (mut s, mut r) = ([0; config::SCALARS], [0.0; config::REALS]);
    scalars.get_region(env, 0, &mut s)?;
    reals.get_region(env, 0, &mut r)?;
    let engine = Engine::new(&config::unpack(&s, &r)?)?;
    Ok(Box::into_raw(engine) as jlong)
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeFree<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
) {
    env.with_env(|_| -> Result<(), Error> {
        if handle != 0 && engine(handle)?.retire() {
            // SAFETY: from `nativeNew`, freed once (`close()` frees behind a compare-and-set,
            // and `retire` refuses a second time), after every other call on it has returned
            // (its in-flight guard).
            drop(unsafe { Box::from_raw(handle as *mut Engine) });
        }
        Ok(())
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeVersion<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
) -> JString<'l> {
    env.with_env(|env| -> Result<_, Error> { Ok(env.new_string(env!("CARGO_PKG_VERSION"))?) })
        .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativePushOne<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
    t_ns: jlong,
    x: jfloat,
    y: jfloat,
    z: jfloat,
) {
    env.with_env(|_| check(engine(handle)?.push_gyro(&[t_ns], &[x, y, z])))
        .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativePushMany<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
    t_ns: JLongArray<'l>,
    rates: JFloatArray<'l>,
) {
    env.with_env(|env| push_many(env, engine(handle)?, &t_ns, &rates)).resolve::<ProjectPolicy>()
}

fn push_many(
    env: &Env<'_>,
    e: &Engine,
    t_ns: &JLongArray<'_>,
    rates: &JFloatArray<'_>,
) -> Result<(), Error> {
    if t_ns.is_null() || rates.is_null() {
        return Err(Error::detail(GYROFUSE_NULL_POINTER, "timestampsNs or ratesXyz is null"));
    }
    let n = t_ns.len(env)?;
    if rates.len(env)? != n.saturating_mul(3) {
        return Err(Error::detail(
            GYROFUSE_BAD_LENGTH,
            "ratesXyz.length must be 3 * timestampsNs.length",
        ));
    }
    let (mut t, mut r) = ([0i64; PUSH_CHUNK], [0f32; 3 * PUSH_CHUNK]);
    let mut first = GYROFUSE_OK;
    for start in (0..n).step_by(PUSH_CHUNK) {
        let len = PUSH_CHUNK.min(n - start);
        // Java arrays hold at most i32::MAX elements, so these fit.
        let (ts, rs) = (start as i32, (3 * start) as i32);
        t_ns.get_region(env, ts, &mut t[..len])?;
        rates.get_region(env, rs, &mut r[..3 * len])?;
        let code = e.push_gyro(&t[..len], &r[..3 * len]);
        if first.is_ok() {
            first = code;
        }
    }
    check(first)
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativePushSensorEvents<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
    events: JBuffer<'l>,
    offset: jint,
    bytes: jint,
) {
    env.with_env(|env| {
        let e = engine(handle)?;
        let all = buffers::slice::<u8>(env, &events, "events")?;
        let range = usize::try_from(offset)
            .ok()
            .zip(usize::try_from(bytes).ok())
            .map(|(o, n)| o..o.saturating_add(n));
        let Some(records) = range.and_then(|r| all.get(r)) else {
            return Err(Error::detail(
                GYROFUSE_BAD_LENGTH,
                "events' position and remaining are outside it",
            ));
        };
        check(e.push_sensor_events(records))
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativePushFrame<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
    number: jlong,
    t_ns: jlong,
    exposure_ns: jlong,
    skew_ns: jlong,
) {
    env.with_env(|_| check(engine(handle)?.push_frame(number, t_ns, exposure_ns, skew_ns)))
        .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeReset<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
) {
    env.with_env(|_| -> Result<(), Error> {
        engine(handle)?.reset();
        Ok(())
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeHomographies<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
    a: jlong,
    b: jlong,
    out: JDoubleArray<'l>,
) {
    env.with_env(|env| {
        let e = engine(handle)?;
        if out.is_null() {
            return Err(Error::detail(GYROFUSE_NULL_POINTER, "out is null"));
        }
        let mut h = [0.0; 9 * crate::config::GYROFUSE_MAX_PATCHES as usize];
        let len = out.len(env)?.min(h.len());
        let written = e.homographies(a, b, &mut h[..len])?;
        out.set_region(env, 0, &h[..written])?;
        Ok(())
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)] // The Java method's arguments, one each.
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeField<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
    a: jlong,
    b: jlong,
    level: jint,
    direction: jint,
    out: JBuffer<'l>,
    width: jint,
    height: jint,
    stride: jint,
) {
    env.with_env(|env| {
        let e = engine(handle)?;
        let out = buffers::slice_mut::<f32>(env, &out, "out")?;
        let level = unsigned(level, GYROFUSE_BAD_LEVEL, "level")?;
        let (w, h) = (
            unsigned(width, GYROFUSE_SIZE_MISMATCH, "width")?,
            unsigned(height, GYROFUSE_SIZE_MISMATCH, "height")?,
        );
        let stride = unsigned(stride, GYROFUSE_STRIDE_TOO_SMALL, "strideFloats")?;
        Ok(e.field(a, b, level, direction, out, w, h, stride as usize)?)
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)] // The Java method's arguments, one each.
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeWarp<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
    a: jlong,
    b: jlong,
    level: jint,
    src: JBuffer<'l>,
    src_stride: jint,
    dst: JBuffer<'l>,
    dst_stride: jint,
    width: jint,
    height: jint,
    channels: jint,
    border: jint,
    border_value: jint,
) {
    env.with_env(|env| {
        let Ok(value) = u8::try_from(border_value) else {
            return Err(Error::detail(
                GYROFUSE_BAD_BORDER,
                format!("borderValue {border_value} is not 0..=255"),
            ));
        };
        let planes = Planes {
            src: &src,
            src_stride,
            dst: &dst,
            dst_stride,
            width,
            height,
            channels,
            unit: "Bytes",
        };
        warp(env, engine(handle)?, a, b, level, planes, border, value)
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)] // The Java method's arguments, one each.
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeWarpFloat<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
    a: jlong,
    b: jlong,
    level: jint,
    src: JBuffer<'l>,
    src_stride: jint,
    dst: JBuffer<'l>,
    dst_stride: jint,
    width: jint,
    height: jint,
    channels: jint,
    border: jint,
    border_value: jfloat,
) {
    env.with_env(|env| {
        let planes = Planes {
            src: &src,
            src_stride,
            dst: &dst,
            dst_stride,
            width,
            height,
            channels,
            unit: "Floats",
        };
        warp(env, engine(handle)?, a, b, level, planes, border, border_value)
    })
    .resolve::<ProjectPolicy>()
}

/// The two planes of a warp as Java passes them; strides count elements (`unit` names them in
/// messages: `srcStrideBytes`, `dstStrideFloats`).
struct Planes<'a, 'l> {
    src: &'a JBuffer<'l>,
    src_stride: jint,
    dst: &'a JBuffer<'l>,
    dst_stride: jint,
    width: jint,
    height: jint,
    channels: jint,
    unit: &'static str,
}

/// Both warps: checks the buffers (direct, aligned, not overlapping) and the sizes, then
/// [`Engine::warp`] for samples of type `T`.
#[allow(clippy::too_many_arguments)] // Engine::warp's arguments, the planes as Java passes them.
fn warp<T: Pixel>(
    env: &Env<'_>,
    e: &Engine,
    a: jlong,
    b: jlong,
    level: jint,
    p: Planes<'_, '_>,
    border: jint,
    border_value: T,
) -> Result<(), Error> {
    let (rs, rd) =
        (buffers::region::<T>(env, p.src, "src")?, buffers::region::<T>(env, p.dst, "dst")?);
    if rs.overlaps(&rd) {
        return Err(Error::detail(GYROFUSE_BAD_BUFFER, "src and dst overlap"));
    }
    let src = buffers::slice::<T>(env, p.src, "src")?;
    let dst = buffers::slice_mut::<T>(env, p.dst, "dst")?;
    let level = unsigned(level, GYROFUSE_BAD_LEVEL, "level")?;
    let size = |v, what| unsigned(v, GYROFUSE_SIZE_MISMATCH, what).map(|v| v as usize);
    let (width, height) = (size(p.width, "width")?, size(p.height, "height")?);
    let stride =
        |v, what: &str| unsigned(v, GYROFUSE_STRIDE_TOO_SMALL, &format!("{what}{}", p.unit));
    let src_stride = stride(p.src_stride, "srcStride")? as usize;
    let dst_stride = stride(p.dst_stride, "dstStride")? as usize;
    let channels = unsigned(p.channels, GYROFUSE_BAD_CHANNELS, "channels")? as usize;
    let src = Plane { data: src, width, height, stride: src_stride, channels };
    let mut dst = PlaneMut { data: dst, width, height, stride: dst_stride, channels };
    Ok(e.warp(a, b, level, &src, &mut dst, border, border_value)?)
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeStats<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
    out: JLongArray<'l>,
) {
    env.with_env(|env| {
        let s = engine(handle)?.stats();
        if out.is_null() || out.len(env)? < 13 {
            return Err(Error::detail(GYROFUSE_BUFFER_TOO_SMALL, "stats need a long[13]"));
        }
        // The order of Stats.java's constructor (keep in sync).
        let count = |c: u64| i64::try_from(c).unwrap_or(i64::MAX);
        let v = [
            count(s.accepted),
            count(s.duplicates),
            count(s.rejected),
            count(s.dropped_oldest),
            count(s.queue_dropped),
            count(s.gaps),
            s.longest_spacing_ns,
            count(s.held),
            count(s.frames_held),
            count(s.concurrent_pushes),
            count(s.implausible),
            count(s.queue_resets),
            count(s.resets),
        ];
        out.set_region(env, 0, &v)?;
        Ok(())
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeResultMessage<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    code: jint,
) -> JString<'l> {
    env.with_env(|env| -> Result<_, Error> {
        let message = gyrofuse_result::from_number(code.into())
            .map_or(Ok("unknown result code"), |c| c.message().to_str())
            .unwrap_or("unknown result code");
        Ok(env.new_string(message)?)
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeDefaultScalars<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
) -> JLongArray<'l> {
    env.with_env(|env| -> Result<_, Error> {
        let (s, _) = config::pack(&gyrofuse_config::DEFAULT);
        let out = JLongArray::new(env, s.len())?;
        out.set_region(env, 0, &s)?;
        Ok(out)
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeDefaultReals<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
) -> JDoubleArray<'l> {
    env.with_env(|env| -> Result<_, Error> {
        let (_, r) = config::pack(&gyrofuse_config::DEFAULT);
        let out = JDoubleArray::new(env, r.len())?;
        out.set_region(env, 0, &r)?;
        Ok(out)
    })
    .resolve::<ProjectPolicy>()
}

/// Test hook (feature `jni-test-hooks`): `dev.gyrofuse.PanicProbe.panic()` panics, so the JVM
/// test can see the policy turn a panic into `GyroFuseInternalException` (`GYROFUSE_PANIC`).
#[cfg(feature = "jni-test-hooks")]
#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_PanicProbe_panic<'l>(mut env: EnvUnowned<'l>, _: JClass<'l>) {
    env.with_env(|_| -> Result<(), Error> { panic!("PanicProbe.panic was called") })
        .resolve::<ProjectPolicy>()
}
