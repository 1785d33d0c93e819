package dev.gyrofuse;

/**
 * Engine configuration, the C {@code gyrofuse_config}: plain mutable fields. Start from
 * {@link #defaults()} and set the stream size, the intrinsics and {@code readoutNs}.
 * Rectangles are {@code {left, top, width, height}} in pixels, as the camera metadata's
 * {@code int32[4]}. {@link GyroFuse#GyroFuse(Config)} checks every field (a bad one is an
 * {@link InvalidArgumentException} with {@link Result#BAD_CONFIG}) and copies the values: later
 * changes do not reach an engine already made.
 */
public final class Config {
    /** Stream (output image) width, px, 1..=65535. */
    public int streamWidth;
    /** Stream height, px, 1..=65535. */
    public int streamHeight;
    /** True: use {@link #streamIntrinsics}, already at the stream size; false: derive them from the Android metadata. */
    public boolean intrinsicsAtStreamSize;
    /** {@code {fx, fy, cx, cy, skew}} at the stream size, px, origin at the centre of pixel (0, 0). */
    public double[] streamIntrinsics = new double[5];
    /** {@code LENS_INTRINSIC_CALIBRATION} {@code {fx, fy, cx, cy, s}} (pre-correction array px). */
    public double[] intrinsicCalibration = new double[5];
    /** {@code SENSOR_INFO_PRE_CORRECTION_ACTIVE_ARRAY_SIZE}. */
    public double[] preCorrectionActiveArray = new double[4];
    /** {@code SENSOR_INFO_ACTIVE_ARRAY_SIZE}. */
    public double[] activeArray = new double[4];
    /** True: {@link #cropRegion} holds {@code SCALER_CROP_REGION}; false: the whole array. */
    public boolean hasCropRegion;
    /** {@code SCALER_CROP_REGION} (active-array px). */
    public double[] cropRegion = new double[4];
    /** {@code SENSOR_ORIENTATION}, degrees: 0, 90, 180 or 270. */
    public int sensorOrientation;
    /** {@code LENS_FACING}: {@link GyroFuse#LENS_FACING_FRONT} or {@link GyroFuse#LENS_FACING_BACK}. */
    public int lensFacing;
    /** True: use {@link #poseRotation} instead of orientation and facing. */
    public boolean hasPoseRotation;
    /** {@code LENS_POSE_ROTATION} {@code {x, y, z, w}}, a unit quaternion. */
    public double[] poseRotation = new double[4];
    /** Rolling-shutter readout, first row to one past the last, ns: used for frames pushed without a skew. */
    public long readoutNs;
    /** Gyro clock minus camera clock, ns. */
    public long gyroTimeOffsetNs;
    /** {@code GyroFuse.READOUT_*}. */
    public int readoutDirection;
    /** {@code GyroFuse.ROW_INSTANT_*}. */
    public int rowInstant;
    /** Row patches per frame, 1..=64 (default 14). */
    public int patches;
    /** {@code GyroFuse.PATCH_ANCHOR_*}. */
    public int patchAnchor;
    /** {@code GyroFuse.FIELD_MODE_*}. */
    public int fieldMode;
    /** {@code GyroFuse.INTEGRATOR_*}. */
    public int integrator;
    /** Longest spacing between gyro samples that still counts as continuous, ns (default 20 ms). */
    public long maxGapNs;
    /** Largest plausible |rate| per axis, rad/s (default 70); larger samples are rejected. */
    public double maxAbsRate;
    /** {@code GyroFuse.GYRO_*}: which sensor type {@link GyroFuse#pushSensorEvents} takes. */
    public int gyroSensorType;
    /**
     * {@code GyroFuse.LANDING_ROW_*}: which row of the other frame a pixel's field uses (default
     * {@code LANDING_ROW_SAME}, the paper's; {@code LANDING_ROW_SOLVED} is more accurate with a
     * rolling shutter). Applies to fields; warps and homographies are unchanged.
     */
    public int landingRow;
    /**
     * Gyro samples the history holds: {@code GyroFuse.HISTORY_2048}, {@code HISTORY_8192}
     * (default) or {@code HISTORY_16384} (32 bytes each).
     */
    public int historyCapacity;

    /**
     * The defaults, the same values as the native {@code gyrofuse_config_default()} (the JVM
     * test checks it): no stream size or intrinsics (they must be set), back camera at 0°, top
     * to bottom, rows at exposure start, 14 patches at band centres, SLERP field, exact linear
     * integrator, 20 ms gap, 70 rad/s, calibrated gyroscope. Pure Java: loads no library.
     */
    public static Config defaults() {
        Config c = new Config();
        c.lensFacing = GyroFuse.LENS_FACING_BACK;
        c.poseRotation = new double[] {0.0, 0.0, 0.0, 1.0};
        c.readoutDirection = GyroFuse.READOUT_TOP_TO_BOTTOM;
        c.rowInstant = GyroFuse.ROW_INSTANT_EXPOSURE_START;
        c.patches = 14;
        c.patchAnchor = GyroFuse.PATCH_ANCHOR_CENTER;
        c.fieldMode = GyroFuse.FIELD_MODE_SLERP;
        c.integrator = GyroFuse.INTEGRATOR_EXACT_LINEAR;
        c.maxGapNs = 20_000_000L;
        c.maxAbsRate = 70.0;
        c.gyroSensorType = GyroFuse.GYRO_CALIBRATED;
        c.landingRow = GyroFuse.LANDING_ROW_SAME;
        c.historyCapacity = GyroFuse.HISTORY_8192;
        return c;
    }

    /** Number of values of {@link #packScalars()}. */
    static final int SCALARS = 19;
    /** Number of values of {@link #packReals()}. */
    static final int REALS = 27;

    /**
     * The integer fields in the order ffi/src/jni/config.rs reads them (keep in sync): width,
     * height, intrinsicsAtStreamSize, hasCropRegion, sensorOrientation, lensFacing,
     * hasPoseRotation, readoutNs, gyroTimeOffsetNs, readoutDirection, rowInstant, patches,
     * patchAnchor, fieldMode, integrator, maxGapNs, gyroSensorType, landingRow, historyCapacity;
     * flags as 0 or 1.
     */
    long[] packScalars() {
        return new long[] {
            streamWidth, streamHeight, flag(intrinsicsAtStreamSize), flag(hasCropRegion), sensorOrientation,
            lensFacing, flag(hasPoseRotation), readoutNs, gyroTimeOffsetNs, readoutDirection, rowInstant,
            patches, patchAnchor, fieldMode, integrator, maxGapNs, gyroSensorType, landingRow,
            historyCapacity,
        };
    }

    /**
     * The real fields in the order ffi/src/jni/config.rs reads them (keep in sync):
     * streamIntrinsics (5), intrinsicCalibration (5), preCorrectionActiveArray (4),
     * activeArray (4), cropRegion (4), poseRotation (4), maxAbsRate.
     *
     * @throws InvalidArgumentException (BAD_CONFIG) if an array is null or of the wrong length
     */
    double[] packReals() {
        double[] out = new double[REALS];
        int at = 0;
        at = put(out, at, streamIntrinsics, 5, "streamIntrinsics");
        at = put(out, at, intrinsicCalibration, 5, "intrinsicCalibration");
        at = put(out, at, preCorrectionActiveArray, 4, "preCorrectionActiveArray");
        at = put(out, at, activeArray, 4, "activeArray");
        at = put(out, at, cropRegion, 4, "cropRegion");
        at = put(out, at, poseRotation, 4, "poseRotation");
        out[at] = maxAbsRate;
        return out;
    }

    private static long flag(boolean b) {
        return b ? 1 : 0;
    }

    private static int put(double[] out, int at, double[] values, int len, String name) {
        if (values == null || values.length != len) {
            throw GyroFuse.invalid(Result.BAD_CONFIG, name + " must hold " + len + " values");
        }
        System.arraycopy(values, 0, out, at, len);
        return at + len;
    }
}
