package dev.gyrofuse.android;

import dev.gyrofuse.Config;
import dev.gyrofuse.GyroFuse;

/**
 * Turns a camera's Camera2 metadata ({@link CameraDescription}) and a stream size into a
 * gyrofuse {@link Config}, with typed errors ({@link CameraMetadataException}) that say which
 * key is missing and which {@link Options} override fixes it. Also the per-frame geometry
 * arithmetic of {@link FrameForwarder} (crop region and zoom ratio) and the device→camera
 * matrices used to check {@code LENS_POSE_ROTATION}.
 *
 * <p>What it hands the engine (ffi {@code gyrofuse_config}, core {@code CameraModel::from_android}):
 * the calibration {@code [fx, fy, cx, cy, s]} unchanged, in pre-correction active array pixels;
 * both arrays and the crop region converted from Camera2's {@code {left, top, right, bottom}}
 * to {@code {left, top, width, height}}; the core moves the calibration into the active array,
 * through the crop (cut to the stream's aspect ratio, centred) and scales it to the stream. It
 * does not undistort: the gyro field is a pinhole model.
 *
 * <p>Plain Java, no {@code android.*} import: tested on the host JVM.
 */
public final class CameraMetadataConversion {
    /** Camera2 key names (the strings {@code CameraCharacteristics.Key.getName()} returns). */
    public static final String KEY_INTRINSIC_CALIBRATION = "android.lens.intrinsicCalibration";
    /** {@code SENSOR_INFO_PRE_CORRECTION_ACTIVE_ARRAY_SIZE}. */
    public static final String KEY_PRE_CORRECTION_ACTIVE_ARRAY = "android.sensor.info.preCorrectionActiveArraySize";
    /** {@code SENSOR_INFO_ACTIVE_ARRAY_SIZE}. */
    public static final String KEY_ACTIVE_ARRAY = "android.sensor.info.activeArraySize";
    /** {@code SENSOR_ORIENTATION}. */
    public static final String KEY_SENSOR_ORIENTATION = "android.sensor.orientation";
    /** {@code LENS_FACING}. */
    public static final String KEY_LENS_FACING = "android.lens.facing";
    /** {@code LENS_POSE_ROTATION}. */
    public static final String KEY_POSE_ROTATION = "android.lens.poseRotation";
    /** {@code SENSOR_INFO_TIMESTAMP_SOURCE}. */
    public static final String KEY_TIMESTAMP_SOURCE = "android.sensor.info.timestampSource";
    /** {@code SCALER_CROP_REGION}. */
    public static final String KEY_CROP_REGION = "android.scaler.cropRegion";
    /** {@code CONTROL_ZOOM_RATIO}, API 30: not in the API 23 jar, looked up by name. */
    public static final String KEY_ZOOM_RATIO = "android.control.zoomRatio";
    /** {@code DISTORTION_CORRECTION_MODE}, API 28: looked up by name. */
    public static final String KEY_DISTORTION_CORRECTION_MODE = "android.distortionCorrection.mode";
    /** {@code DISTORTION_CORRECTION_AVAILABLE_MODES}, API 28: looked up by name. */
    public static final String KEY_DISTORTION_CORRECTION_MODES = "android.distortionCorrection.availableModes";

    /** {@code DISTORTION_CORRECTION_MODE_OFF}. */
    public static final int DISTORTION_CORRECTION_MODE_OFF = 0;

    /** The core's tolerance on the pose quaternion's norm (core/src/camera.rs). */
    static final double POSE_NORM_TOLERANCE = 1e-3;

    private CameraMetadataConversion() {}

    /** How {@code LENS_POSE_ROTATION} is used. */
    public enum PosePolicy {
        /**
         * Default: the pose when present, of unit norm and within
         * {@link Options#poseToleranceDegrees} of the rotation that {@code SENSOR_ORIENTATION}
         * and {@code LENS_FACING} give; otherwise orientation and facing (many devices report an
         * identity or otherwise wrong pose, while the orientation is checked by CTS).
         */
        AUTO,
        /** The pose, required: absent or not a unit quaternion is an error. */
        ALWAYS,
        /** Orientation and facing only; the pose is ignored. */
        NEVER,
    }

    /** The app's overrides and choices. Every setter returns {@code this}. */
    public static final class Options {
        double[] streamIntrinsics;
        double[] intrinsicCalibration;
        int[] cropRegion;
        float zoomRatio = 1f;
        boolean hasGyroTimeOffset;
        long gyroTimeOffsetNs;
        long readoutNs;
        PosePolicy posePolicy = PosePolicy.AUTO;
        double poseToleranceDegrees = 10.0;
        boolean distortionCorrectionOff;
        int gyroSensorType = GyroFuse.GYRO_CALIBRATED;

        /**
         * Intrinsics already at the stream size, {@code fx, fy, cx, cy, skew} px with the
         * origin at the centre of the top-left pixel (a calibration of your own, or a gyrofuse
         * camera profile's {@code [intrinsics]}). The calibration keys are then not read.
         */
        public Options streamIntrinsics(double fx, double fy, double cx, double cy, double skew) {
            streamIntrinsics = new double[] {fx, fy, cx, cy, skew};
            return this;
        }

        /**
         * {@code [fx, fy, cx, cy, s]} in pre-correction active array pixels, for a device
         * without {@code LENS_INTRINSIC_CALIBRATION} (or to replace it).
         */
        public Options intrinsicCalibration(double fx, double fy, double cx, double cy, double s) {
            intrinsicCalibration = new double[] {fx, fy, cx, cy, s};
            return this;
        }

        /**
         * The {@code SCALER_CROP_REGION} the app requests, {@code {left, top, right, bottom}} in
         * the crop's coordinate system (the active array; the pre-correction array with
         * distortion correction OFF). Default: none, the whole array. Frames whose result
         * reports another crop are handled by {@link FrameForwarder}'s crop policy.
         */
        public Options cropRegion(int left, int top, int right, int bottom) {
            cropRegion = new int[] {left, top, right, bottom};
            return this;
        }

        /**
         * The {@code CONTROL_ZOOM_RATIO} the app requests (API 30; default 1). The crop region
         * is then in post-zoom coordinates: the configuration takes the centred
         * {@code 1/zoomRatio} part of it ({@link CameraMetadataConversion#effectiveCrop}). A
         * ratio that makes a logical camera switch lenses changes the intrinsics too: open the
         * physical camera instead.
         */
        public Options zoomRatio(float ratio) {
            zoomRatio = ratio;
            return this;
        }

        /**
         * Gyro clock minus camera clock, ns: a frame time {@code t} is {@code t + offset} on the
         * gyro clock. Required when the timestamp source is UNKNOWN; 0 by default with
         * REALTIME.
         */
        public Options gyroTimeOffsetNs(long offsetNs) {
            hasGyroTimeOffset = true;
            gyroTimeOffsetNs = offsetNs;
            return this;
        }

        /**
         * Readout time (first row to one past the last, ns) for frames whose result has no
         * {@code SENSOR_ROLLING_SHUTTER_SKEW}. Default 0: such frames are taken as a global
         * shutter.
         */
        public Options readoutNs(long ns) {
            readoutNs = ns;
            return this;
        }

        /** How {@code LENS_POSE_ROTATION} is used (default {@link PosePolicy#AUTO}). */
        public Options posePolicy(PosePolicy policy) {
            posePolicy = policy;
            return this;
        }

        /** The largest angle between pose and orientation that {@link PosePolicy#AUTO} accepts (default 10°). */
        public Options poseToleranceDegrees(double degrees) {
            poseToleranceDegrees = degrees;
            return this;
        }

        /**
         * True when the app requests {@code DISTORTION_CORRECTION_MODE_OFF} on a camera that
         * lists the distortion-correction modes (API 28): the output and the crop region are
         * then in pre-correction array coordinates.
         */
        public Options distortionCorrectionOff(boolean off) {
            distortionCorrectionOff = off;
            return this;
        }

        /** {@link GyroFuse#GYRO_CALIBRATED} (default) or {@link GyroFuse#GYRO_UNCALIBRATED}. */
        public Options gyroSensorType(int type) {
            gyroSensorType = type;
            return this;
        }
    }

    /**
     * A configuration and what was chosen on the way. {@link #config()} is the same mutable
     * object on every call: set the engine's other fields (patches, integrator, ...) on it
     * before {@code new GyroFuse(setup.config())}.
     */
    public static final class CameraSetup {
        private final Config config;
        private final boolean poseRotationUsed;
        private final double poseDisagreementDegrees;
        private final String orientationNote;
        private final double[] cropSpace;
        private final double[] expectedCrop;
        private final boolean distortionCorrectionOff;

        CameraSetup(Config config, boolean poseRotationUsed, double poseDisagreementDegrees, String orientationNote,
                double[] cropSpace, double[] expectedCrop, boolean distortionCorrectionOff) {
            this.config = config;
            this.poseRotationUsed = poseRotationUsed;
            this.poseDisagreementDegrees = poseDisagreementDegrees;
            this.orientationNote = orientationNote;
            this.cropSpace = cropSpace;
            this.expectedCrop = expectedCrop;
            this.distortionCorrectionOff = distortionCorrectionOff;
        }

        /** The configuration for {@code new GyroFuse(..)}. */
        public Config config() {
            return config;
        }

        /** Whether the device→camera rotation comes from {@code LENS_POSE_ROTATION}. */
        public boolean poseRotationUsed() {
            return poseRotationUsed;
        }

        /** Angle between the pose and the orientation-and-facing rotation, degrees; NaN without a usable pose. */
        public double poseDisagreementDegrees() {
            return poseDisagreementDegrees;
        }

        /** One sentence on where the device→camera rotation comes from, and why. */
        public String orientationNote() {
            return orientationNote;
        }

        /**
         * The crop region frames must report to match the configuration, {@code {left, top,
         * width, height}} in the crop's coordinate system (a copy).
         */
        public double[] expectedCrop() {
            return expectedCrop.clone();
        }

        /** Width and height of the crop's coordinate system (active or pre-correction array), a copy. */
        public double[] cropSpace() {
            return cropSpace.clone();
        }

        /** Whether the configuration is for distortion correction OFF (pre-correction coordinates). */
        public boolean distortionCorrectionOff() {
            return distortionCorrectionOff;
        }
    }

    /**
     * The configuration for a stream of {@code streamWidth × streamHeight} px of the camera
     * {@code d}, with the app's {@code options} (null: the defaults).
     *
     * @throws CameraMetadataException with the key at fault and the override to use
     */
    public static CameraSetup toConfig(CameraDescription d, int streamWidth, int streamHeight, Options options) {
        if (d == null) {
            throw new CameraMetadataException(CameraMetadataException.Reason.BAD_OPTION, null, "camera description is null");
        }
        Options o = options != null ? options : new Options();
        if (streamWidth < 1 || streamWidth > 65535 || streamHeight < 1 || streamHeight > 65535) {
            throw option("the stream size must be 1..65535 px each way, not " + streamWidth + "x" + streamHeight);
        }
        if (o.readoutNs < 0 || o.readoutNs > 1_000_000_000L) {
            throw option("readoutNs must be 0..1e9 ns, not " + o.readoutNs);
        }
        if (o.gyroSensorType != GyroFuse.GYRO_CALIBRATED && o.gyroSensorType != GyroFuse.GYRO_UNCALIBRATED) {
            throw option("gyroSensorType must be GyroFuse.GYRO_CALIBRATED or GYRO_UNCALIBRATED, not " + o.gyroSensorType);
        }
        if (!(o.poseToleranceDegrees >= 0.0 && o.poseToleranceDegrees <= 180.0)) {
            throw option("poseToleranceDegrees must be 0..180, not " + o.poseToleranceDegrees);
        }
        if (o.distortionCorrectionOff && !d.supportsDistortionCorrectionControl) {
            throw option("distortionCorrectionOff needs a camera that lists " + KEY_DISTORTION_CORRECTION_MODES
                    + " (API 28); this one does not, so its output is always in active array coordinates");
        }

        Config c = Config.defaults();
        c.streamWidth = streamWidth;
        c.streamHeight = streamHeight;
        c.gyroSensorType = o.gyroSensorType;
        c.readoutNs = o.readoutNs;
        c.gyroTimeOffsetNs = gyroTimeOffset(d.timestampSource, o);

        // Facing first: an external camera is refused whatever else it reports.
        if (d.lensFacing == null) {
            throw missing(KEY_LENS_FACING, "every Camera2 device reports it; this HAL is broken");
        }
        int facing = d.lensFacing;
        if (facing == CameraDescription.LENS_FACING_EXTERNAL) {
            throw new CameraMetadataException(CameraMetadataException.Reason.EXTERNAL_CAMERA, KEY_LENS_FACING,
                    "an external camera does not move with the phone, so the phone's gyroscope says nothing about it");
        }
        if (facing != CameraDescription.LENS_FACING_FRONT && facing != CameraDescription.LENS_FACING_BACK) {
            throw bad(KEY_LENS_FACING, "unknown lens facing " + facing);
        }
        if (d.sensorOrientation == null) {
            throw missing(KEY_SENSOR_ORIENTATION, "every Camera2 device reports it; this HAL is broken");
        }
        int degrees = d.sensorOrientation;
        if (degrees != 0 && degrees != 90 && degrees != 180 && degrees != 270) {
            throw bad(KEY_SENSOR_ORIENTATION, "sensor orientation must be 0, 90, 180 or 270, not " + degrees);
        }
        c.sensorOrientation = degrees;
        c.lensFacing = facing == CameraDescription.LENS_FACING_FRONT ? GyroFuse.LENS_FACING_FRONT : GyroFuse.LENS_FACING_BACK;

        // The device→camera rotation.
        double[][] fromOrientation = orientationMatrix(degrees, facing == CameraDescription.LENS_FACING_FRONT);
        boolean usePose = false;
        double disagreement = Double.NaN;
        String note;
        float[] q = d.poseRotation;
        boolean poseUnit = q != null && q.length == 4 && isUnitQuaternion(q);
        if (poseUnit) {
            disagreement = Math.toDegrees(angleBetween(poseMatrix(q), fromOrientation));
        }
        switch (o.posePolicy) {
            case NEVER:
                note = "orientation and facing (the pose is ignored by choice)";
                break;
            case ALWAYS:
                if (q == null) {
                    throw missing(KEY_POSE_ROTATION, "PosePolicy.ALWAYS needs it; use AUTO or NEVER to fall back to "
                            + KEY_SENSOR_ORIENTATION + " and " + KEY_LENS_FACING);
                }
                if (!poseUnit) {
                    throw bad(KEY_POSE_ROTATION, "the pose must be 4 finite values of unit norm (within "
                            + POSE_NORM_TOLERANCE + "); use PosePolicy.AUTO or NEVER to fall back to the orientation");
                }
                usePose = true;
                note = "the pose rotation, by choice (" + round(disagreement) + "° from orientation and facing)";
                break;
            default:
                if (q == null) {
                    note = "orientation and facing (no pose rotation)";
                } else if (!poseUnit) {
                    note = "orientation and facing (the pose rotation is not a unit quaternion)";
                } else if (disagreement <= o.poseToleranceDegrees) {
                    usePose = true;
                    note = "the pose rotation (" + round(disagreement) + "° from orientation and facing)";
                } else {
                    note = "orientation and facing (the pose rotation is " + round(disagreement)
                            + "° from them, beyond the " + o.poseToleranceDegrees + "° tolerance)";
                }
                break;
        }
        if (usePose) {
            c.hasPoseRotation = true;
            c.poseRotation = new double[] {q[0], q[1], q[2], q[3]};
        }

        // The arrays: needed for the crop even when the intrinsics are at the stream size.
        if (d.activeArray == null) {
            throw missing(KEY_ACTIVE_ARRAY, "every Camera2 device reports it; this HAL is broken");
        }
        double[] active = rectToLtwh(d.activeArray, KEY_ACTIVE_ARRAY);
        // As the camera framework does for a HAL that omits it: the pre-correction array is the active array.
        double[] pre = d.preCorrectionActiveArray != null
                ? rectToLtwh(d.preCorrectionActiveArray, KEY_PRE_CORRECTION_ACTIVE_ARRAY)
                : active.clone();
        // With distortion correction OFF the output is the pre-correction array: the core's
        // "active array" is then the pre-correction one (no shift of the calibration).
        double[] space = o.distortionCorrectionOff ? pre : active;
        c.preCorrectionActiveArray = pre;
        c.activeArray = space.clone();
        double[] cropSpace = {space[2], space[3]};
        double[] expectedCrop = {0.0, 0.0, space[2], space[3]};
        if (!(o.zoomRatio >= 1f) || Float.isInfinite(o.zoomRatio)) {
            throw option("zoomRatio must be finite and at least 1 (below 1 a logical camera changes lenses), not "
                    + o.zoomRatio);
        }
        if (o.cropRegion != null || o.zoomRatio != 1f) {
            int[] requested = o.cropRegion != null ? o.cropRegion : new int[] {0, 0, (int) space[2], (int) space[3]};
            double[] crop = rectToLtwh(requested, null);
            if (crop[0] < 0 || crop[1] < 0 || crop[0] + crop[2] > space[2] || crop[1] + crop[3] > space[3]) {
                throw option("the crop region {" + requested[0] + ", " + requested[1] + ", " + requested[2]
                        + ", " + requested[3] + "} (left, top, right, bottom) is not inside the "
                        + (o.distortionCorrectionOff ? "pre-correction" : "active") + " array of " + (long) space[2]
                        + "x" + (long) space[3]);
            }
            crop = effectiveCrop(requested, o.zoomRatio, space[2], space[3]);
            c.hasCropRegion = true;
            c.cropRegion = crop;
            expectedCrop = crop.clone();
        }

        // The intrinsics.
        if (o.streamIntrinsics != null) {
            checkIntrinsics(o.streamIntrinsics, null, "the stream intrinsics override");
            c.intrinsicsAtStreamSize = true;
            c.streamIntrinsics = o.streamIntrinsics.clone();
        } else if (o.intrinsicCalibration != null) {
            checkIntrinsics(o.intrinsicCalibration, null, "the intrinsic calibration override");
            c.intrinsicCalibration = o.intrinsicCalibration.clone();
        } else {
            float[] k = d.intrinsicCalibration;
            if (k == null) {
                throw missing(KEY_INTRINSIC_CALIBRATION, "this device does not report its lens calibration (the key is "
                        + "optional, API 23+); give the intrinsics with Options.streamIntrinsics(fx, fy, cx, cy, skew) "
                        + "at the stream size or Options.intrinsicCalibration(..) in pre-correction array pixels");
            }
            if (k.length == 5 && k[0] == 0f && k[1] == 0f && k[2] == 0f && k[3] == 0f && k[4] == 0f) {
                throw missing(KEY_INTRINSIC_CALIBRATION, "this device reports an all-zero lens calibration, a "
                        + "placeholder; give the intrinsics with Options.streamIntrinsics(..) or "
                        + "Options.intrinsicCalibration(..)");
            }
            double[] kd = new double[k.length];
            for (int i = 0; i < k.length; i++) {
                kd[i] = k[i];
            }
            checkIntrinsics(kd, KEY_INTRINSIC_CALIBRATION, "the lens calibration");
            c.intrinsicCalibration = kd;
        }
        return new CameraSetup(c, usePose, disagreement, note, cropSpace, expectedCrop, o.distortionCorrectionOff);
    }

    /**
     * Camera2 {@code {left, top, right, bottom}} as {@code {left, top, width, height}}.
     *
     * @throws CameraMetadataException BAD_VALUE (BAD_OPTION when {@code key} is null) for a
     *     rectangle that is not 4 values or has no area
     */
    public static double[] rectToLtwh(int[] ltrb, String key) {
        if (ltrb == null || ltrb.length != 4 || ltrb[2] <= ltrb[0] || ltrb[3] <= ltrb[1]) {
            String what = ltrb == null ? "null" : java.util.Arrays.toString(ltrb);
            String message = "a rectangle must be {left, top, right, bottom} with right > left and bottom > top, not " + what;
            throw key == null ? option(message) : bad(key, message);
        }
        // long: right - left cannot overflow.
        return new double[] {ltrb[0], ltrb[1], (double) ((long) ltrb[2] - ltrb[0]), (double) ((long) ltrb[3] - ltrb[1])};
    }

    /**
     * The gyro-to-camera offset, ns, following {@code SENSOR_INFO_TIMESTAMP_SOURCE}: REALTIME
     * timestamps are on {@code SensorEvent.timestamp}'s clock (CLOCK_BOOTTIME), so the offset is
     * 0 unless the app gives one; UNKNOWN (or an absent key) means another clock (in practice
     * CLOCK_MONOTONIC, which stops in deep sleep while CLOCK_BOOTTIME does not), so an explicit
     * offset is required.
     */
    static long gyroTimeOffset(Integer source, Options o) {
        if (source != null && source == CameraDescription.TIMESTAMP_SOURCE_REALTIME) {
            return o.hasGyroTimeOffset ? o.gyroTimeOffsetNs : 0L;
        }
        if (source != null && source != CameraDescription.TIMESTAMP_SOURCE_UNKNOWN) {
            throw bad(KEY_TIMESTAMP_SOURCE, "unknown timestamp source " + source);
        }
        if (!o.hasGyroTimeOffset) {
            throw new CameraMetadataException(CameraMetadataException.Reason.TIMESTAMP_SOURCE_UNKNOWN,
                    KEY_TIMESTAMP_SOURCE, "this camera's timestamp source is "
                    + (source == null ? "not reported" : "UNKNOWN")
                    + ": its SENSOR_TIMESTAMP is not on the clock of SensorEvent.timestamp (CLOCK_BOOTTIME), so frames "
                    + "and gyro samples cannot be matched. Give Options.gyroTimeOffsetNs(gyro clock minus camera "
                    + "clock); ClockOffset.estimate(..) measures CLOCK_BOOTTIME - CLOCK_MONOTONIC, the usual camera "
                    + "clock of such devices, but only a sensor-fusion calibration proves it");
        }
        return o.gyroTimeOffsetNs;
    }

    /**
     * {@code M} with {@code ω_cam = M ω_device} from {@code SENSOR_ORIENTATION} and facing
     * (docs/conventions.md): rows are the camera axes (OpenCV: x right, y down, z forward) in
     * device coordinates.
     */
    public static double[][] orientationMatrix(int degrees, boolean front) {
        double c;
        double s;
        switch (degrees) {
            case 0:
                c = 1;
                s = 0;
                break;
            case 90:
                c = 0;
                s = 1;
                break;
            case 180:
                c = -1;
                s = 0;
                break;
            case 270:
                c = 0;
                s = -1;
                break;
            default:
                throw bad(KEY_SENSOR_ORIENTATION, "sensor orientation must be 0, 90, 180 or 270, not " + degrees);
        }
        if (front) {
            return new double[][] {{-c, -s, 0}, {s, -c, 0}, {0, 0, 1}};
        }
        return new double[][] {{c, -s, 0}, {-s, -c, 0}, {0, 0, -1}};
    }

    /** {@code R(q)} of {@code LENS_POSE_ROTATION} {@code (x, y, z, w)}, normalised first. */
    public static double[][] poseMatrix(float[] q) {
        double x = q[0];
        double y = q[1];
        double z = q[2];
        double w = q[3];
        double n = Math.sqrt(x * x + y * y + z * z + w * w);
        x /= n;
        y /= n;
        z /= n;
        w /= n;
        return new double[][] {
            {1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)},
            {2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)},
            {2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)},
        };
    }

    /** The angle of the rotation {@code a bᵀ}, radians, 0..π. */
    public static double angleBetween(double[][] a, double[][] b) {
        double trace = 0;
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++) {
                trace += a[i][j] * b[i][j];
            }
        }
        return Math.acos(Math.max(-1.0, Math.min(1.0, (trace - 1) / 2)));
    }

    /**
     * The region of the crop's coordinate system that a capture result's crop region
     * {@code cropLtrb} (Camera2 {@code {left, top, right, bottom}}) and zoom ratio
     * {@code zoomRatio} (API 30; 1 when absent) select, {@code {left, top, width, height}}.
     * With a zoom ratio the crop region is in post-zoom coordinates: the full array then stands
     * for its centred {@code 1/zoomRatio} part, so a point {@code p} maps to
     * {@code centre + (p - centre) / zoomRatio}.
     *
     * @return null when the values are unusable (null, not 4 values, no area, zoom ratio not
     *     finite and positive)
     */
    public static double[] effectiveCrop(int[] cropLtrb, float zoomRatio, double spaceWidth, double spaceHeight) {
        if (cropLtrb == null || cropLtrb.length != 4 || cropLtrb[2] <= cropLtrb[0] || cropLtrb[3] <= cropLtrb[1]) {
            return null;
        }
        if (!(zoomRatio > 0f) || Float.isInfinite(zoomRatio)) {
            return null;
        }
        double z = zoomRatio;
        double cx = spaceWidth / 2;
        double cy = spaceHeight / 2;
        double left = cx + (cropLtrb[0] - cx) / z;
        double top = cy + (cropLtrb[1] - cy) / z;
        double width = ((double) ((long) cropLtrb[2] - cropLtrb[0])) / z;
        double height = ((double) ((long) cropLtrb[3] - cropLtrb[1])) / z;
        return new double[] {left, top, width, height};
    }

    /** The largest difference of the four values, px. */
    static double maxDifference(double[] a, double[] b) {
        double m = 0;
        for (int i = 0; i < 4; i++) {
            m = Math.max(m, Math.abs(a[i] - b[i]));
        }
        return m;
    }

    private static boolean isUnitQuaternion(float[] q) {
        double n2 = 0;
        for (float v : q) {
            if (Float.isNaN(v) || Float.isInfinite(v)) {
                return false;
            }
            n2 += (double) v * v;
        }
        return Math.abs(Math.sqrt(n2) - 1.0) <= POSE_NORM_TOLERANCE;
    }

    private static void checkIntrinsics(double[] k, String key, String what) {
        boolean ok = k.length == 5;
        for (int i = 0; ok && i < 5; i++) {
            ok = !Double.isNaN(k[i]) && !Double.isInfinite(k[i]);
        }
        if (!ok || !(k[0] > 0) || !(k[1] > 0)) {
            String message = what + " must be 5 finite values [fx, fy, cx, cy, s] with fx, fy > 0, not "
                    + java.util.Arrays.toString(k);
            throw key == null ? option(message) : bad(key, message);
        }
    }

    private static String round(double degrees) {
        return String.valueOf(Math.round(degrees * 100) / 100.0);
    }

    private static CameraMetadataException missing(String key, String why) {
        return new CameraMetadataException(CameraMetadataException.Reason.MISSING_KEY, key, key + " is missing: " + why);
    }

    private static CameraMetadataException bad(String key, String message) {
        return new CameraMetadataException(CameraMetadataException.Reason.BAD_VALUE, key, key + ": " + message);
    }

    private static CameraMetadataException option(String message) {
        return new CameraMetadataException(CameraMetadataException.Reason.BAD_OPTION, null, message);
    }
}
