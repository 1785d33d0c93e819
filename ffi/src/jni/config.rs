//! `dev.gyrofuse.Config` crosses JNI as two arrays, `long[19]` and `double[27]`
//! (`Config.packScalars` / `packReals`), rather than through 23 field look-ups; this module
//! turns them into a [`gyrofuse_config`] and back. Keep the order in sync with
//! android-shim/java/src/main/java/dev/gyrofuse/Config.java. An integer that does not fit its
//! C field (a negative width, say) is `GYROFUSE_BAD_CONFIG`, where C would have wrapped it.

use crate::config::gyrofuse_config;
use crate::result::gyrofuse_result::{self, GYROFUSE_BAD_CONFIG};

/// Values in `Config.packScalars()` (crate-private: cbindgen would put a public one in the C
/// header).
pub(crate) const SCALARS: usize = 19;
/// Values in `Config.packReals()`.
pub(crate) const REALS: usize = 27;

/// The configuration of the packed arrays.
pub fn unpack(s: &[i64; SCALARS], r: &[f64; REALS]) -> Result<gyrofuse_config, gyrofuse_result> {
    let u = |v: i64| u32::try_from(v).map_err(|_| GYROFUSE_BAD_CONFIG);
    let flag = |v: i64| u32::from(v != 0);
    let [
        width,
        height,
        at_stream,
        has_crop,
        orientation,
        facing,
        has_pose,
        readout,
        offset,
        direction,
        instant,
        patches,
        anchor,
        mode,
        integrator,
        max_gap,
        sensor,
        landing,
        capacity,
    ] = *s;
    let take = |from: usize| move |i: usize| r[from + i];
    Ok(gyrofuse_config {
        stream_width: u(width)?,
        stream_height: u(height)?,
        intrinsics_at_stream_size: flag(at_stream),
        stream_intrinsics: core::array::from_fn(take(0)),
        intrinsic_calibration: core::array::from_fn(take(5)),
        pre_correction_active_array: core::array::from_fn(take(10)),
        active_array: core::array::from_fn(take(14)),
        has_crop_region: flag(has_crop),
        crop_region: core::array::from_fn(take(18)),
        sensor_orientation: u(orientation)?,
        lens_facing: i32::try_from(facing).map_err(|_| GYROFUSE_BAD_CONFIG)?,
        has_pose_rotation: flag(has_pose),
        pose_rotation: core::array::from_fn(take(22)),
        readout_ns: readout,
        gyro_time_offset_ns: offset,
        readout_direction: u(direction)?,
        row_instant: u(instant)?,
        patches: u(patches)?,
        patch_anchor: u(anchor)?,
        field_mode: u(mode)?,
        integrator: u(integrator)?,
        max_gap_ns: max_gap,
        max_abs_rate: r[26],
        gyro_sensor_type: u(sensor)?,
        landing_row: u(landing)?,
        history_capacity: u(capacity)?,
    })
}

/// The packed arrays of `c`, as `Config.packScalars` / `packReals` would give them.
pub fn pack(c: &gyrofuse_config) -> ([i64; SCALARS], [f64; REALS]) {
    let flag = |v: u32| i64::from(v != 0);
    let s = [
        c.stream_width.into(),
        c.stream_height.into(),
        flag(c.intrinsics_at_stream_size),
        flag(c.has_crop_region),
        c.sensor_orientation.into(),
        c.lens_facing.into(),
        flag(c.has_pose_rotation),
        c.readout_ns,
        c.gyro_time_offset_ns,
        c.readout_direction.into(),
        c.row_instant.into(),
        c.patches.into(),
        c.patch_anchor.into(),
        c.field_mode.into(),
        c.integrator.into(),
        c.max_gap_ns,
        c.gyro_sensor_type.into(),
        c.landing_row.into(),
        c.history_capacity.into(),
    ];
    let mut r = [0.0; REALS];
    let parts: [&[f64]; 7] = [
        &c.stream_intrinsics,
        &c.intrinsic_calibration,
        &c.pre_correction_active_array,
        &c.active_array,
        &c.crop_region,
        &c.pose_rotation,
        &[c.max_abs_rate],
    ];
    for (dst, src) in r.iter_mut().zip(parts.into_iter().flatten()) {
        *dst = *src;
    }
    (s, r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_of_every_field() {
        // Every field distinct, so a swapped position shows.
        let c = gyrofuse_config {
            stream_width: 1,
            stream_height: 2,
            intrinsics_at_stream_size: 1,
            stream_intrinsics: [3.0, 4.0, 5.0, 6.0, 7.0],
            intrinsic_calibration: [8.0, 9.0, 10.0, 11.0, 12.0],
            pre_correction_active_array: [13.0, 14.0, 15.0, 16.0],
            active_array: [17.0, 18.0, 19.0, 20.0],
            has_crop_region: 1,
            crop_region: [21.0, 22.0, 23.0, 24.0],
            sensor_orientation: 25,
            lens_facing: 26,
            has_pose_rotation: 1,
            pose_rotation: [27.0, 28.0, 29.0, 30.0],
            readout_ns: 31,
            gyro_time_offset_ns: -32,
            readout_direction: 33,
            row_instant: 34,
            patches: 35,
            patch_anchor: 36,
            field_mode: 37,
            integrator: 38,
            max_gap_ns: 39,
            max_abs_rate: 40.5,
            gyro_sensor_type: 41,
            landing_row: 42,
            history_capacity: 43,
        };
        let (s, r) = pack(&c);
        assert_eq!(unpack(&s, &r), Ok(c));
        assert_eq!(r[26], 40.5);
        assert_eq!(s[16], 41);
        assert_eq!(s[17], 42);
        assert_eq!(s[18], 43);
    }

    #[test]
    fn out_of_range_integers_are_bad_config() {
        let (mut s, r) = pack(&gyrofuse_config::DEFAULT);
        s[0] = -1;
        assert_eq!(unpack(&s, &r), Err(GYROFUSE_BAD_CONFIG));
        let (mut s, r) = pack(&gyrofuse_config::DEFAULT);
        s[5] = i64::from(i32::MAX) + 1;
        assert_eq!(unpack(&s, &r), Err(GYROFUSE_BAD_CONFIG));
        let (mut s, r) = pack(&gyrofuse_config::DEFAULT);
        s[2] = 7;
        assert_eq!(unpack(&s, &r).unwrap().intrinsics_at_stream_size, 1, "a flag is 0 or 1");
    }
}
