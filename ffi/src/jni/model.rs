//! The natives of `dev.gyrofuse.FlowModel` and `GyroFuse.nativeFusedFlow`: the GyroFlow+
//! network over the same [`Network`] as the C API (`gyrofuse_flow_model_*`). Without the
//! feature `network` the loads throw `ModelException` (`GYROFUSE_MODEL_NOT_BUILT`).
//!
//! The model is a `long` handle to a `Box<Network>`, guarded in Java as the engine is
//! (FlowModel.java's in-flight guard; `close()` waits for the runs in flight). Frames, gyro
//! field and outputs are direct buffers read and written in place; the ONNX bytes come as a
//! `byte[]` (copied once) or a direct `ByteBuffer` (read in place, e.g. a mapped asset).

use jni::objects::{JByteArray, JClass, JDoubleArray, JIntArray, JString};
use jni::sys::{jint, jlong};
use jni::{Env, EnvUnowned};

use super::buffers::{self, JBuffer, Region};
use super::policy::{Error, ProjectPolicy};
use crate::network::{Network, Outputs, Rgb8};
use crate::result::gyrofuse_result::*;

/// The network of a handle from a `nativeLoad*`.
fn network<'a>(handle: jlong) -> Result<&'a Network, Error> {
    if handle == 0 {
        return Err(Error::detail(GYROFUSE_NULL_POINTER, "the model handle is 0"));
    }
    // SAFETY: a non-zero handle came from a `nativeLoad*` (FlowModel.java keeps it private)
    // and is freed only by `nativeFree`, from `close()`, which first refuses new calls and
    // waits for every call in flight, so no native call outlives it.
    Ok(unsafe { &*(handle as *const Network) })
}

/// A loaded network as a Java `long`.
fn into_handle(n: Box<Network>) -> jlong {
    Box::into_raw(n) as jlong
}

/// A non-negative `jint`, or `code` naming `what`.
fn count(v: jint, code: crate::result::gyrofuse_result, what: &str) -> Result<usize, Error> {
    usize::try_from(v).map_err(|_| Error::detail(code, format!("{what} is {v}")))
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_FlowModel_nativeLoadPath<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    path: JString<'l>,
    threads: jint,
) -> jlong {
    env.with_env(|env| {
        if path.is_null() {
            return Err(Error::detail(GYROFUSE_NULL_POINTER, "path is null"));
        }
        let path = path.try_to_string(env)?;
        let threads = count(threads, GYROFUSE_BAD_CONFIG, "threads")? as u32;
        Ok(into_handle(Network::from_path(&path, threads)?))
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_FlowModel_nativeLoadArray<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    bytes: JByteArray<'l>,
    threads: jint,
) -> jlong {
    env.with_env(|env| {
        if bytes.is_null() {
            return Err(Error::detail(GYROFUSE_NULL_POINTER, "onnx is null"));
        }
        let bytes: Vec<u8> = env.convert_byte_array(&bytes)?;
        let threads = count(threads, GYROFUSE_BAD_CONFIG, "threads")? as u32;
        Ok(into_handle(Network::from_bytes(&bytes, threads)?))
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_FlowModel_nativeLoadBuffer<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    bytes: JBuffer<'l>,
    offset: jint,
    len: jint,
    threads: jint,
) -> jlong {
    env.with_env(|env| {
        let all = buffers::slice::<u8>(env, &bytes, "onnx")?;
        let (offset, len) = (
            count(offset, GYROFUSE_BAD_LENGTH, "offset")?,
            count(len, GYROFUSE_BAD_LENGTH, "length")?,
        );
        let Some(bytes) = all.get(offset..offset.saturating_add(len)) else {
            return Err(Error::detail(
                GYROFUSE_BAD_LENGTH,
                format!("{len} bytes from {offset} of a {}-byte buffer", all.len()),
            ));
        };
        let threads = count(threads, GYROFUSE_BAD_CONFIG, "threads")? as u32;
        Ok(into_handle(Network::from_bytes(bytes, threads)?))
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_FlowModel_nativeFree<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
) {
    env.with_env(|_| -> Result<(), Error> {
        if handle != 0 {
            // SAFETY: from a `nativeLoad*`, freed once (`close()` frees behind a compare-and-set),
            // after every call in flight returned.
            drop(unsafe { Box::from_raw(handle as *mut Network) });
        }
        Ok(())
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_FlowModel_nativeInfo<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
    out: JIntArray<'l>,
) {
    env.with_env(|env| {
        let info = network(handle)?.info();
        if out.is_null() {
            return Err(Error::detail(GYROFUSE_NULL_POINTER, "out is null"));
        }
        let as_int = |v: u32| jint::try_from(v).unwrap_or(jint::MAX);
        let values =
            [info.input_width, info.input_height, info.precision, info.field_mode, info.threads]
                .map(as_int);
        if out.len(env)? < values.len() {
            return Err(Error::detail(GYROFUSE_BUFFER_TOO_SMALL, "info needs an int[5]"));
        }
        out.set_region(env, 0, &values)?;
        Ok(())
    })
    .resolve::<ProjectPolicy>()
}

/// The Java arguments of a run: two frames, then the outputs.
struct Run<'a, 'l> {
    frame_a: &'a JBuffer<'l>,
    frame_b: &'a JBuffer<'l>,
    width: jint,
    height: jint,
    stride: jint,
    flow: &'a JBuffer<'l>,
    fusion_map: &'a JBuffer<'l>,
    homography_field: &'a JBuffer<'l>,
    homography: &'a JDoubleArray<'l>,
}

impl Run<'_, '_> {
    /// The frames and outputs as checked slices (direct, aligned, no output overlapping
    /// another buffer of the call); `gyro` is the gyro field's region when Java gave one. Calls
    /// `f` with them, then copies the homography into the Java array.
    fn with_slices(
        &self,
        env: &mut Env<'_>,
        gyro: Option<Region>,
        f: impl FnOnce(Rgb8<'_>, Rgb8<'_>, Outputs<'_>) -> Result<(), Error>,
    ) -> Result<(), Error> {
        let (w, h) = (
            count(self.width, GYROFUSE_SIZE_MISMATCH, "width")?,
            count(self.height, GYROFUSE_SIZE_MISMATCH, "height")?,
        );
        let stride = count(self.stride, GYROFUSE_STRIDE_TOO_SMALL, "strideBytes")?;
        let mut regions = vec![
            buffers::region::<u8>(env, self.frame_a, "frameA")?,
            buffers::region::<u8>(env, self.frame_b, "frameB")?,
        ];
        regions.extend(gyro);
        let outputs = [
            (self.flow, "flowOut", true),
            (self.fusion_map, "fusionMapOut", false),
            (self.homography_field, "homographyFieldOut", false),
        ];
        for (buf, name, required) in outputs {
            if !required && buf.is_null() {
                continue;
            }
            let r = buffers::region::<f32>(env, buf, name)?;
            if regions.iter().any(|o| o.overlaps(&r)) {
                return Err(Error::detail(
                    GYROFUSE_BAD_BUFFER,
                    format!("{name} overlaps another buffer of the call"),
                ));
            }
            regions.push(r);
        }
        let a = Rgb8 {
            data: buffers::slice::<u8>(env, self.frame_a, "frameA")?,
            width: w,
            height: h,
            stride,
        };
        let b = Rgb8 {
            data: buffers::slice::<u8>(env, self.frame_b, "frameB")?,
            width: w,
            height: h,
            stride,
        };
        let fusion_map = optional_slice(env, self.fusion_map, "fusionMapOut")?;
        let homography_field = optional_slice(env, self.homography_field, "homographyFieldOut")?;
        let flow = buffers::slice_mut::<f32>(env, self.flow, "flowOut")?;
        if !self.homography.is_null() && self.homography.len(env)? < 9 {
            return Err(Error::detail(
                GYROFUSE_BUFFER_TOO_SMALL,
                "homographyOut needs a double[9]",
            ));
        }
        let mut homography = [f64::NAN; 9];
        f(a, b, Outputs { flow, fusion_map, homography_field, homography: Some(&mut homography) })?;
        if !self.homography.is_null() {
            self.homography.set_region(env, 0, &homography)?;
        }
        Ok(())
    }
}

/// A writable direct buffer's floats, or `None` for a null buffer (an output not asked for).
fn optional_slice<'b>(
    env: &Env<'_>,
    buf: &'b JBuffer<'_>,
    name: &str,
) -> Result<Option<&'b mut [f32]>, Error> {
    if buf.is_null() { Ok(None) } else { buffers::slice_mut::<f32>(env, buf, name).map(Some) }
}

#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)] // The Java method's arguments, one each.
extern "system" fn Java_dev_gyrofuse_FlowModel_nativeRun<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
    frame_a: JBuffer<'l>,
    frame_b: JBuffer<'l>,
    width: jint,
    height: jint,
    stride: jint,
    gyro_field: JBuffer<'l>,
    flow: JBuffer<'l>,
    fusion_map: JBuffer<'l>,
    homography_field: JBuffer<'l>,
    homography: JDoubleArray<'l>,
) {
    env.with_env(|env| {
        let n = network(handle)?;
        let gyro_region = buffers::region::<f32>(env, &gyro_field, "gyroField")?;
        let gyro = buffers::slice::<f32>(env, &gyro_field, "gyroField")?;
        let run = Run {
            frame_a: &frame_a,
            frame_b: &frame_b,
            width,
            height,
            stride,
            flow: &flow,
            fusion_map: &fusion_map,
            homography_field: &homography_field,
            homography: &homography,
        };
        // The gyro field buffer may be larger than the frame's; the network takes its start.
        let (w, h) = (
            count(width, GYROFUSE_SIZE_MISMATCH, "width")?,
            count(height, GYROFUSE_SIZE_MISMATCH, "height")?,
        );
        let needed = w.saturating_mul(h).saturating_mul(2);
        let Some(gyro) = gyro.get(..needed) else {
            return Err(Error::detail(
                GYROFUSE_BUFFER_TOO_SMALL,
                format!("gyroField holds {} floats, not {needed}", gyro.len()),
            ));
        };
        run.with_slices(env, Some(gyro_region), |a, b, out| Ok(n.run(a, b, gyro, out)?))
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)] // The Java method's arguments, one each.
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeFusedFlow<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    engine: jlong,
    model: jlong,
    a: jlong,
    b: jlong,
    frame_a: JBuffer<'l>,
    frame_b: JBuffer<'l>,
    width: jint,
    height: jint,
    stride: jint,
    flow: JBuffer<'l>,
    fusion_map: JBuffer<'l>,
    homography_field: JBuffer<'l>,
    homography: JDoubleArray<'l>,
) {
    env.with_env(|env| {
        let e = super::engine(engine)?;
        let n = network(model)?;
        let run = Run {
            frame_a: &frame_a,
            frame_b: &frame_b,
            width,
            height,
            stride,
            flow: &flow,
            fusion_map: &fusion_map,
            homography_field: &homography_field,
            homography: &homography,
        };
        run.with_slices(env, None, |fa, fb, out| Ok(e.fused_flow(n, a, b, fa, fb, out)?))
    })
    .resolve::<ProjectPolicy>()
}
