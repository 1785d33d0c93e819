//! The sync natives of `dev.gyrofuse.GyroFuse` (`syncAddLuma`, `syncAddMatches`,
//! `syncEstimate`, `syncApply`, `syncReset`, and the constructor taking a `SyncConfig`), over
//! the engine's `sync_*` as the C calls are. `dev.gyrofuse.SyncConfig` crosses as a `long[11]`
//! and a `double[5]` (`SyncConfig.packScalars` / `packReals`, keep the order in sync), an
//! estimate as a `long[5]` and a `double[5]` (`SyncEstimate`'s constructor order). Luma planes
//! are read straight from direct buffers; matches from a direct `FloatBuffer` (4 floats each),
//! both without a copy. A sync refusal reaches Java as `SyncRefusedException` (5xx, see
//! [`super::policy`]).

use jni::objects::{JClass, JDoubleArray, JLongArray};
use jni::sys::{jfloat, jint, jlong};
use jni::{Env, EnvUnowned};

use super::buffers::{self, JBuffer};
use super::policy::{Error, ProjectPolicy};
use super::{config, engine, unsigned};
use crate::engine::Engine;
use crate::result::gyrofuse_result::{self, *};
use crate::sync::{gyrofuse_sync_config, gyrofuse_sync_estimate};

/// Values in `SyncConfig.packScalars()`.
pub(crate) const SYNC_SCALARS: usize = 11;
/// Values in `SyncConfig.packReals()`.
pub(crate) const SYNC_REALS: usize = 5;

/// The sync configuration of the packed arrays (an integer that does not fit its C field is
/// `GYROFUSE_BAD_CONFIG`).
pub fn unpack(
    s: &[i64; SYNC_SCALARS],
    r: &[f64; SYNC_REALS],
) -> Result<gyrofuse_sync_config, gyrofuse_result> {
    let u = |v: i64| u32::try_from(v).map_err(|_| GYROFUSE_BAD_CONFIG);
    let [
        range,
        step,
        start,
        width,
        height,
        estimate_readout,
        pairs,
        points,
        iterations,
        corners,
        estimate_translation,
    ] = *s;
    let [scale, min_factor, max_factor, sensitivity, max_std] = *r;
    Ok(gyrofuse_sync_config {
        search_range_ns: range,
        search_step_ns: step,
        readout_start_ns: start,
        robust_scale_px: scale,
        readout_min_factor: min_factor,
        readout_max_factor: max_factor,
        min_sensitivity_px_per_ms: sensitivity,
        max_offset_std_ns: max_std,
        max_plane_width: u(width)?,
        max_plane_height: u(height)?,
        estimate_readout: u32::from(estimate_readout != 0),
        min_pairs: u(pairs)?,
        min_points: u(points)?,
        iterations: u(iterations)?,
        tracker_max_corners: u(corners)?,
        estimate_translation: u32::from(estimate_translation != 0),
    })
}

/// The packed arrays of `c`, as `SyncConfig.packScalars` / `packReals` would give them.
pub fn pack(c: &gyrofuse_sync_config) -> ([i64; SYNC_SCALARS], [f64; SYNC_REALS]) {
    (
        [
            c.search_range_ns,
            c.search_step_ns,
            c.readout_start_ns,
            c.max_plane_width.into(),
            c.max_plane_height.into(),
            i64::from(c.estimate_readout != 0),
            c.min_pairs.into(),
            c.min_points.into(),
            c.iterations.into(),
            c.tracker_max_corners.into(),
            i64::from(c.estimate_translation != 0),
        ],
        [
            c.robust_scale_px,
            c.readout_min_factor,
            c.readout_max_factor,
            c.min_sensitivity_px_per_ms,
            c.max_offset_std_ns,
        ],
    )
}

/// `arr`'s `N` values, or `GYROFUSE_NULL_POINTER` / `GYROFUSE_BAD_CONFIG` (wrong length).
macro_rules! region {
    ($env:expr, $arr:expr, $n:expr, $zero:expr, $what:expr) => {{
        if $arr.is_null() {
            return Err(Error::detail(GYROFUSE_NULL_POINTER, format!("{} is null", $what)));
        }
        if $arr.len($env)? != $n {
            return Err(Error::detail(
                GYROFUSE_BAD_CONFIG,
                format!("{} of the wrong length", $what),
            ));
        }
        let mut v = [$zero; $n];
        $arr.get_region($env, 0, &mut v)?;
        v
    }};
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeNewWithSync<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    scalars: JLongArray<'l>,
    reals: JDoubleArray<'l>,
    sync_scalars: JLongArray<'l>,
    sync_reals: JDoubleArray<'l>,
) -> jlong {
    env.with_env(|env| -> Result<jlong, Error> {
        let s = region!(env, scalars, config::SCALARS, 0, "config scalars");
        let r = region!(env, reals, config::REALS, 0.0, "config reals");
        let ss = region!(env, sync_scalars, SYNC_SCALARS, 0, "sync config scalars");
        let sr = region!(env, sync_reals, SYNC_REALS, 0.0, "sync config reals");
        let (config, sync) = (config::unpack(&s, &r)?, unpack(&ss, &sr)?);
        let engine = Engine::new_with_sync(&config, Some(&sync))?;
        Ok(Box::into_raw(engine) as jlong)
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
#[allow(clippy::too_many_arguments)] // The Java method's arguments, one each.
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeSyncAddLuma<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
    frame_a: jlong,
    frame_b: jlong,
    a: JBuffer<'l>,
    b: JBuffer<'l>,
    width: jint,
    height: jint,
    stride: jint,
    scale: jfloat,
) {
    env.with_env(|env| -> Result<(), Error> {
        let e = engine(handle)?;
        let (pa, pb) = (buffers::slice::<u8>(env, &a, "a")?, buffers::slice::<u8>(env, &b, "b")?);
        let w = unsigned(width, GYROFUSE_SIZE_MISMATCH, "width")?;
        let h = unsigned(height, GYROFUSE_SIZE_MISMATCH, "height")?;
        let stride = unsigned(stride, GYROFUSE_STRIDE_TOO_SMALL, "strideBytes")? as usize;
        if stride < w as usize {
            return Err(Error::detail(GYROFUSE_STRIDE_TOO_SMALL, "strideBytes < width"));
        }
        let needed =
            (h as usize).saturating_sub(1).saturating_mul(stride).saturating_add(w as usize);
        if pa.len() < needed || pb.len() < needed {
            return Err(Error::detail(
                GYROFUSE_BAD_LENGTH,
                format!("a plane needs {needed} bytes: a has {}, b {}", pa.len(), pb.len()),
            ));
        }
        e.sync_add_luma(frame_a, frame_b, pa, pb, w, h, stride, scale)?;
        Ok(())
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeSyncAddMatches<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
    frame_a: jlong,
    frame_b: jlong,
    matches: JBuffer<'l>,
    count: jint,
) {
    env.with_env(|env| -> Result<(), Error> {
        let e = engine(handle)?;
        let all = buffers::slice::<f32>(env, &matches, "matches")?;
        let count = unsigned(count, GYROFUSE_BAD_LENGTH, "count")? as usize;
        let Some(xy) = count.checked_mul(4).and_then(|n| all.get(..n)) else {
            return Err(Error::detail(
                GYROFUSE_BAD_LENGTH,
                format!("{count} matches need {} floats, matches holds {}", 4 * count, all.len()),
            ));
        };
        e.sync_add_matches_xy(frame_a, frame_b, xy)?;
        Ok(())
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeSyncEstimate<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
    ints: JLongArray<'l>,
    reals: JDoubleArray<'l>,
) {
    env.with_env(|env| -> Result<(), Error> {
        let e = engine(handle)?;
        if ints.is_null() || reals.is_null() || ints.len(env)? < 5 || reals.len(env)? < 5 {
            return Err(Error::detail(
                GYROFUSE_BUFFER_TOO_SMALL,
                "an estimate needs long[5], double[5]",
            ));
        }
        let s = e.sync_estimate()?;
        write_estimate(env, &s, &ints, &reals)
    })
    .resolve::<ProjectPolicy>()
}

/// `s` into the arrays in `SyncEstimate`'s constructor order.
fn write_estimate(
    env: &Env<'_>,
    s: &gyrofuse_sync_estimate,
    ints: &JLongArray<'_>,
    reals: &JDoubleArray<'_>,
) -> Result<(), Error> {
    let count = |c: u64| i64::try_from(c).unwrap_or(i64::MAX);
    let i = [
        s.gyro_time_offset_ns,
        s.readout_ns,
        count(s.pairs_used),
        count(s.pairs_uncovered),
        count(s.points_used),
    ];
    let r = [
        s.offset_std_ns,
        s.readout_std_ns,
        s.inlier_fraction,
        s.inlier_rms_px,
        s.sensitivity_px_per_ms,
    ];
    ints.set_region(env, 0, &i)?;
    reals.set_region(env, 0, &r)?;
    Ok(())
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeSyncApply<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
    offset_ns: jlong,
    readout_ns: jlong,
) {
    env.with_env(|_| -> Result<(), Error> {
        let estimate = gyrofuse_sync_estimate {
            gyro_time_offset_ns: offset_ns,
            readout_ns,
            ..Default::default()
        };
        Ok(engine(handle)?.sync_apply(&estimate)?)
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeSyncReset<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
    handle: jlong,
) {
    env.with_env(|_| -> Result<(), Error> {
        engine(handle)?.sync_reset();
        Ok(())
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeDefaultSyncScalars<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
) -> JLongArray<'l> {
    env.with_env(|env| -> Result<_, Error> {
        let (s, _) = pack(&gyrofuse_sync_config::defaults());
        let out = JLongArray::new(env, s.len())?;
        out.set_region(env, 0, &s)?;
        Ok(out)
    })
    .resolve::<ProjectPolicy>()
}

#[unsafe(no_mangle)]
extern "system" fn Java_dev_gyrofuse_GyroFuse_nativeDefaultSyncReals<'l>(
    mut env: EnvUnowned<'l>,
    _: JClass<'l>,
) -> JDoubleArray<'l> {
    env.with_env(|env| -> Result<_, Error> {
        let (_, r) = pack(&gyrofuse_sync_config::defaults());
        let out = JDoubleArray::new(env, r.len())?;
        out.set_region(env, 0, &r)?;
        Ok(out)
    })
    .resolve::<ProjectPolicy>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pack_then_unpack_is_the_config() {
        let c = gyrofuse_sync_config {
            max_plane_width: 640,
            readout_start_ns: 12_345,
            ..gyrofuse_sync_config::defaults()
        };
        let (s, r) = pack(&c);
        assert_eq!(unpack(&s, &r), Ok(c));
        let mut bad = s;
        bad[3] = -1;
        assert_eq!(unpack(&bad, &r), Err(GYROFUSE_BAD_CONFIG));
    }
}
