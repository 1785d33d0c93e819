package dev.gyrofuse.android;

import static dev.gyrofuse.android.Check.eq;
import static dev.gyrofuse.android.Check.isTrue;
import static dev.gyrofuse.android.Check.near;
import static dev.gyrofuse.android.Check.refuses;
import static dev.gyrofuse.android.Check.test;

import dev.gyrofuse.Config;
import dev.gyrofuse.android.CameraMetadataConversion.CameraSetup;
import dev.gyrofuse.android.CameraMetadataConversion.Options;
import dev.gyrofuse.android.CameraMetadataConversion.PosePolicy;
import dev.gyrofuse.android.CameraMetadataException.Reason;

import java.nio.charset.StandardCharsets;
import java.nio.file.Files;
import java.nio.file.Paths;
import java.util.regex.Matcher;
import java.util.regex.Pattern;

/**
 * Host tests of the metadata conversion. Expected values come from outside the code under test:
 * the Mi CC9 Pro profile (model/cameras/xiaomi-mi-cc9-pro.toml, path in argument 0), the
 * device→camera matrix REFERENCE.md §1 states for a back camera at 90°, matrices derived by hand
 * from the Android axis definitions, the zoom-ratio example of Android's CONTROL_ZOOM_RATIO
 * documentation, and Camera2's {left, top, right, bottom} rectangles worked out by hand.
 */
public final class CameraMetadataConversionTest {
    private static final String K = CameraMetadataConversion.KEY_INTRINSIC_CALIBRATION;
    private static final float H = (float) Math.sqrt(0.5);
    /** REFERENCE.md §1: back camera, sensor orientation 90: ω_cam = M ω_device. */
    private static final double[][] BACK_90 = {{0, -1, 0}, {-1, 0, 0}, {0, 0, -1}};

    public static void main(String[] args) throws Exception {
        String profile = args.length > 0 ? args[0] : "model/cameras/xiaomi-mi-cc9-pro.toml";
        final String toml = new String(Files.readAllBytes(Paths.get(profile)), StandardCharsets.UTF_8);

        test("the Mi CC9 profile's stream intrinsics pass through the override", () -> {
            CameraDescription d = cc9Back();
            refuses(Reason.MISSING_KEY, K, () -> CameraMetadataConversion.toConfig(d, 800, 600, null),
                    "no calibration and no override");
            double fx = number(toml, "fx");
            double fy = number(toml, "fy");
            double cx = number(toml, "cx");
            double cy = number(toml, "cy");
            double skew = number(toml, "skew");
            CameraSetup s = CameraMetadataConversion.toConfig(d, (int) number(toml, "width"), (int) number(toml, "height"),
                    new Options().streamIntrinsics(fx, fy, cx, cy, skew));
            Config c = s.config();
            eq(800, c.streamWidth, "width");
            eq(600, c.streamHeight, "height");
            isTrue(c.intrinsicsAtStreamSize, "intrinsics at stream size");
            near(new double[] {573.8534, 575.0448, 406.0101, 309.0112, -0.6974}, c.streamIntrinsics, 0, "K");
            eq((long) number(toml, "sensor_orientation"), c.sensorOrientation, "orientation");
            eq(1, c.lensFacing, "GYROFUSE_LENS_FACING_BACK is 1");
            isTrue(!c.hasPoseRotation, "no pose");
            eq(0, c.gyroTimeOffsetNs, "REALTIME: no offset");
            eq(14, c.patches, "engine defaults are kept (GYROFUSE_DEFAULT_PATCHES)");
            eq(0, c.gyroSensorType, "calibrated by default");
        });

        test("orientation matrices: REFERENCE's back 90, hand-derived back 0 and front 0, all proper", () -> {
            near(BACK_90, CameraMetadataConversion.orientationMatrix(90, false), 0, "back 90");
            // Back at 0: image right = device right, image down = device down, optical axis = -z.
            near(new double[][] {{1, 0, 0}, {0, -1, 0}, {0, 0, -1}}, CameraMetadataConversion.orientationMatrix(0, false),
                    0, "back 0");
            // Front at 0, looking at the user: image right = device left, down = down, axis = +z.
            near(new double[][] {{-1, 0, 0}, {0, -1, 0}, {0, 0, 1}}, CameraMetadataConversion.orientationMatrix(0, true),
                    0, "front 0");
            for (int deg = 0; deg < 360; deg += 90) {
                for (boolean front : new boolean[] {false, true}) {
                    double[][] m = CameraMetadataConversion.orientationMatrix(deg, front);
                    near(1.0, det(m), 1e-15, "det " + deg + " " + front);
                    near(new double[] {0, 0, front ? 1 : -1}, m[2], 0, "optical axis " + deg + " " + front);
                }
            }
            refuses(Reason.BAD_VALUE, CameraMetadataConversion.KEY_SENSOR_ORIENTATION,
                    () -> CameraMetadataConversion.orientationMatrix(45, false), "45°");
        });

        test("a pose that agrees with the orientation is used (AUTO)", () -> {
            CameraDescription d = cc9Back();
            d.intrinsicCalibration = new float[] {3000f, 3000f, 2000f, 1500f, 0f};
            d.poseRotation = new float[] {H, -H, 0f, 0f};
            near(BACK_90, CameraMetadataConversion.poseMatrix(d.poseRotation), 1e-7, "R(q) is REFERENCE's M");
            CameraSetup s = CameraMetadataConversion.toConfig(d, 800, 600, null);
            isTrue(s.poseRotationUsed(), "pose used: " + s.orientationNote());
            isTrue(s.config().hasPoseRotation, "hasPoseRotation");
            near(new double[] {H, -H, 0, 0}, s.config().poseRotation, 0, "the pose as given");
            near(0, s.poseDisagreementDegrees(), 1e-4, "disagreement");
        });

        test("a pose tilted 3° is used within 10°, refused within 2°", () -> {
            // q = tilt ⊗ q0: R(q) = R(tilt) R(q0), 3° about the camera's optical axis.
            double a = Math.toRadians(3) / 2;
            double[] tilt = {0, 0, Math.sin(a), Math.cos(a)};
            double[] q = hamilton(tilt, new double[] {H, -H, 0, 0});
            CameraDescription d = cc9Back();
            d.intrinsicCalibration = new float[] {3000f, 3000f, 2000f, 1500f, 0f};
            d.poseRotation = new float[] {(float) q[0], (float) q[1], (float) q[2], (float) q[3]};
            CameraSetup s = CameraMetadataConversion.toConfig(d, 800, 600, null);
            isTrue(s.poseRotationUsed(), "used at 10°");
            near(3.0, s.poseDisagreementDegrees(), 1e-3, "3° apart");
            CameraSetup strict = CameraMetadataConversion.toConfig(d, 800, 600, new Options().poseToleranceDegrees(2));
            isTrue(!strict.poseRotationUsed() && !strict.config().hasPoseRotation, "refused at 2°");
        });

        test("an identity pose on a back camera falls back to the orientation; ALWAYS and NEVER obey", () -> {
            CameraDescription d = cc9Back();
            d.intrinsicCalibration = new float[] {3000f, 3000f, 2000f, 1500f, 0f};
            d.poseRotation = new float[] {0f, 0f, 0f, 1f};
            CameraSetup auto = CameraMetadataConversion.toConfig(d, 800, 600, null);
            isTrue(!auto.config().hasPoseRotation, "AUTO falls back: " + auto.orientationNote());
            // M of a back camera at 90° is a half turn (symmetric, trace -1): 180° from identity.
            near(180.0, auto.poseDisagreementDegrees(), 1e-9, "180° apart");
            isTrue(CameraMetadataConversion.toConfig(d, 800, 600, new Options().posePolicy(PosePolicy.ALWAYS))
                    .config().hasPoseRotation, "ALWAYS uses it");
            d.poseRotation = new float[] {H, -H, 0f, 0f};
            isTrue(!CameraMetadataConversion.toConfig(d, 800, 600, new Options().posePolicy(PosePolicy.NEVER))
                    .config().hasPoseRotation, "NEVER ignores a good pose");
            d.poseRotation = new float[] {0.71f, -0.71f, 0f, 0f};
            isTrue(!CameraMetadataConversion.toConfig(d, 800, 600, null).config().hasPoseRotation,
                    "AUTO ignores a pose of norm 1.004");
            refuses(Reason.BAD_VALUE, CameraMetadataConversion.KEY_POSE_ROTATION,
                    () -> CameraMetadataConversion.toConfig(d, 800, 600, new Options().posePolicy(PosePolicy.ALWAYS)),
                    "ALWAYS with a bad pose");
            d.poseRotation = null;
            refuses(Reason.MISSING_KEY, CameraMetadataConversion.KEY_POSE_ROTATION,
                    () -> CameraMetadataConversion.toConfig(d, 800, 600, new Options().posePolicy(PosePolicy.ALWAYS)),
                    "ALWAYS without a pose");
        });

        test("rectangles: Camera2 {l, t, r, b} become {l, t, w, h}", () -> {
            CameraDescription d = cc9Back();
            d.intrinsicCalibration = new float[] {3000.25f, 2999.5f, 2008.75f, 1516.5f, 0.125f};
            d.preCorrectionActiveArray = new int[] {0, 0, 4016, 3032};
            d.activeArray = new int[] {8, 16, 4008, 3016};
            Config c = CameraMetadataConversion.toConfig(d, 800, 600, new Options().cropRegion(500, 375, 1500, 1125))
                    .config();
            near(new double[] {0, 0, 4016, 3032}, c.preCorrectionActiveArray, 0, "pre-correction array");
            near(new double[] {8, 16, 4000, 3000}, c.activeArray, 0, "active array");
            isTrue(c.hasCropRegion, "crop set");
            near(new double[] {500, 375, 1000, 750}, c.cropRegion, 0, "crop");
            isTrue(!c.intrinsicsAtStreamSize, "calibration path");
            near(new double[] {3000.25, 2999.5, 2008.75, 1516.5, 0.125}, c.intrinsicCalibration, 0, "calibration as given");
            refuses(Reason.BAD_OPTION, null, () -> CameraMetadataConversion.toConfig(d, 800, 600,
                    new Options().cropRegion(3500, 0, 4001, 3000)), "crop beyond the active array's 4000 columns");
            refuses(Reason.BAD_OPTION, null, () -> CameraMetadataConversion.toConfig(d, 800, 600,
                    new Options().cropRegion(10, 10, 10, 20)), "crop without area");
            d.activeArray = new int[] {8, 16, 8, 3016};
            refuses(Reason.BAD_VALUE, CameraMetadataConversion.KEY_ACTIVE_ARRAY,
                    () -> CameraMetadataConversion.toConfig(d, 800, 600, null), "active array without width");
            d.activeArray = null;
            refuses(Reason.MISSING_KEY, CameraMetadataConversion.KEY_ACTIVE_ARRAY,
                    () -> CameraMetadataConversion.toConfig(d, 800, 600, null), "no active array");
            d.activeArray = new int[] {8, 16, 4008, 3016};
            d.preCorrectionActiveArray = null;
            near(new double[] {8, 16, 4000, 3000},
                    CameraMetadataConversion.toConfig(d, 800, 600, null).config().preCorrectionActiveArray, 0,
                    "no pre-correction array: the active array, as the camera framework does");
        });

        test("distortion correction OFF puts the core's active array on the pre-correction array", () -> {
            CameraDescription d = cc9Back();
            d.intrinsicCalibration = new float[] {3000f, 3000f, 2008f, 1516f, 0f};
            d.preCorrectionActiveArray = new int[] {0, 0, 4016, 3032};
            d.activeArray = new int[] {8, 16, 4008, 3016};
            refuses(Reason.BAD_OPTION, null, () -> CameraMetadataConversion.toConfig(d, 800, 600,
                    new Options().distortionCorrectionOff(true)), "a camera without the API 28 control");
            d.supportsDistortionCorrectionControl = true;
            CameraSetup s = CameraMetadataConversion.toConfig(d, 800, 600, new Options().distortionCorrectionOff(true));
            near(new double[] {0, 0, 4016, 3032}, s.config().activeArray, 0, "active = pre-correction");
            near(new double[] {0, 0, 4016, 3032}, s.expectedCrop(), 0, "full pre-correction crop expected");
            isTrue(s.distortionCorrectionOff(), "flag");
        });

        test("intrinsic calibration: missing, zero, non-finite, overridden", () -> {
            CameraDescription d = cc9Back();
            CameraMetadataException e = refuses(Reason.MISSING_KEY, K,
                    () -> CameraMetadataConversion.toConfig(d, 800, 600, null), "missing");
            isTrue(e != null && e.getMessage().contains("streamIntrinsics"), "the message names the override");
            d.intrinsicCalibration = new float[5];
            refuses(Reason.MISSING_KEY, K, () -> CameraMetadataConversion.toConfig(d, 800, 600, null), "all zero");
            d.intrinsicCalibration = new float[] {Float.NaN, 3000f, 2000f, 1500f, 0f};
            refuses(Reason.BAD_VALUE, K, () -> CameraMetadataConversion.toConfig(d, 800, 600, null), "NaN");
            d.intrinsicCalibration = new float[] {-3000f, 3000f, 2000f, 1500f, 0f};
            refuses(Reason.BAD_VALUE, K, () -> CameraMetadataConversion.toConfig(d, 800, 600, null), "negative fx");
            d.intrinsicCalibration = new float[] {3000f, 3000f, 2000f, 1500f};
            refuses(Reason.BAD_VALUE, K, () -> CameraMetadataConversion.toConfig(d, 800, 600, null), "4 values");
            Config c = CameraMetadataConversion.toConfig(d, 800, 600,
                    new Options().intrinsicCalibration(2900, 2901, 1999, 1498, 0)).config();
            near(new double[] {2900, 2901, 1999, 1498, 0}, c.intrinsicCalibration, 0, "override");
            refuses(Reason.BAD_OPTION, null, () -> CameraMetadataConversion.toConfig(d, 800, 600,
                    new Options().streamIntrinsics(0, 600, 400, 300, 0)), "zero focal override");
        });

        test("timestamp source: REALTIME needs no offset, UNKNOWN needs one", () -> {
            CameraDescription d = cc9Back();
            d.intrinsicCalibration = new float[] {3000f, 3000f, 2000f, 1500f, 0f};
            eq(0, CameraMetadataConversion.toConfig(d, 800, 600, null).config().gyroTimeOffsetNs, "REALTIME");
            eq(-7, CameraMetadataConversion.toConfig(d, 800, 600, new Options().gyroTimeOffsetNs(-7)).config()
                    .gyroTimeOffsetNs, "REALTIME with an explicit offset");
            d.timestampSource = CameraDescription.TIMESTAMP_SOURCE_UNKNOWN;
            refuses(Reason.TIMESTAMP_SOURCE_UNKNOWN, CameraMetadataConversion.KEY_TIMESTAMP_SOURCE,
                    () -> CameraMetadataConversion.toConfig(d, 800, 600, null), "UNKNOWN without offset");
            eq(123_456_789_012L, CameraMetadataConversion.toConfig(d, 800, 600,
                    new Options().gyroTimeOffsetNs(123_456_789_012L)).config().gyroTimeOffsetNs, "UNKNOWN with offset");
            d.timestampSource = null;
            refuses(Reason.TIMESTAMP_SOURCE_UNKNOWN, CameraMetadataConversion.KEY_TIMESTAMP_SOURCE,
                    () -> CameraMetadataConversion.toConfig(d, 800, 600, null), "absent is UNKNOWN");
            d.timestampSource = 7;
            refuses(Reason.BAD_VALUE, CameraMetadataConversion.KEY_TIMESTAMP_SOURCE,
                    () -> CameraMetadataConversion.toConfig(d, 800, 600, null), "unknown value");
        });

        test("facing, orientation, stream size and options are checked", () -> {
            CameraDescription d = cc9Back();
            d.intrinsicCalibration = new float[] {3000f, 3000f, 2000f, 1500f, 0f};
            d.lensFacing = CameraDescription.LENS_FACING_FRONT;
            d.sensorOrientation = 270;
            Config front = CameraMetadataConversion.toConfig(d, 640, 480,
                    new Options().gyroSensorType(1).readoutNs(16_000_000)).config();
            eq(0, front.lensFacing, "GYROFUSE_LENS_FACING_FRONT is 0");
            eq(270, front.sensorOrientation, "270");
            eq(1, front.gyroSensorType, "uncalibrated");
            eq(16_000_000, front.readoutNs, "readout");
            d.lensFacing = CameraDescription.LENS_FACING_EXTERNAL;
            refuses(Reason.EXTERNAL_CAMERA, CameraMetadataConversion.KEY_LENS_FACING,
                    () -> CameraMetadataConversion.toConfig(d, 800, 600, null), "external");
            d.lensFacing = null;
            refuses(Reason.MISSING_KEY, CameraMetadataConversion.KEY_LENS_FACING,
                    () -> CameraMetadataConversion.toConfig(d, 800, 600, null), "no facing");
            d.lensFacing = CameraDescription.LENS_FACING_BACK;
            d.sensorOrientation = 45;
            refuses(Reason.BAD_VALUE, CameraMetadataConversion.KEY_SENSOR_ORIENTATION,
                    () -> CameraMetadataConversion.toConfig(d, 800, 600, null), "45°");
            d.sensorOrientation = null;
            refuses(Reason.MISSING_KEY, CameraMetadataConversion.KEY_SENSOR_ORIENTATION,
                    () -> CameraMetadataConversion.toConfig(d, 800, 600, null), "no orientation");
            d.sensorOrientation = 90;
            refuses(Reason.BAD_OPTION, null, () -> CameraMetadataConversion.toConfig(d, 0, 600, null), "width 0");
            refuses(Reason.BAD_OPTION, null, () -> CameraMetadataConversion.toConfig(d, 800, 65536, null), "height");
            refuses(Reason.BAD_OPTION, null, () -> CameraMetadataConversion.toConfig(d, 800, 600,
                    new Options().gyroSensorType(2)), "sensor type 2");
            refuses(Reason.BAD_OPTION, null, () -> CameraMetadataConversion.toConfig(d, 800, 600,
                    new Options().readoutNs(-1)), "negative readout");
        });

        test("zoom ratio: Android's example, 2x of the full 2000x1500 array is its centre quarter", () -> {
            near(new double[] {500, 375, 1000, 750},
                    CameraMetadataConversion.effectiveCrop(new int[] {0, 0, 2000, 1500}, 2.0f, 2000, 1500), 1e-12, "2x");
            near(new double[] {0, 187, 2000, 1125},
                    CameraMetadataConversion.effectiveCrop(new int[] {0, 187, 2000, 1312}, 1.0f, 2000, 1500), 0, "1x");
            isTrue(CameraMetadataConversion.effectiveCrop(new int[] {0, 0, 2000, 1500}, 0f, 2000, 1500) == null, "0x");
            isTrue(CameraMetadataConversion.effectiveCrop(new int[] {0, 0, 2000, 1500}, Float.NaN, 2000, 1500) == null,
                    "NaN");
            isTrue(CameraMetadataConversion.effectiveCrop(new int[] {5, 0, 5, 1500}, 1f, 2000, 1500) == null, "empty");
        });

        test("clock offset: the narrowest bracket wins", () -> {
            // B = A - 1_000_000_000 (A runs 1 s ahead); bracket widths 40, 6, 20 ns.
            long[] before = {5_000_000_000L, 6_000_000_000L, 7_000_000_000L};
            long[] b = {4_000_000_030L, 5_000_000_001L, 6_000_000_010L};
            long[] after = {5_000_000_040L, 6_000_000_006L, 7_000_000_020L};
            eq(1_000_000_002L, ClockOffset.estimate(before, b, after), "offset from reading 1");
            eq(3, ClockOffset.uncertainty(before, after), "half of 6 ns");
            boolean threw = false;
            try {
                ClockOffset.estimate(new long[] {2}, new long[] {1}, new long[] {1});
            } catch (IllegalArgumentException e) {
                threw = true;
            }
            isTrue(threw, "a reversed bracket is refused");
        });

        System.exit(Check.exitStatus());
    }

    /** The Mi CC9 Pro's back camera as Camera2 would describe it, without a calibration. */
    private static CameraDescription cc9Back() {
        CameraDescription d = new CameraDescription();
        d.lensFacing = CameraDescription.LENS_FACING_BACK;
        d.sensorOrientation = 90;
        d.activeArray = new int[] {0, 0, 4000, 3000};
        d.preCorrectionActiveArray = new int[] {0, 0, 4000, 3000};
        d.timestampSource = CameraDescription.TIMESTAMP_SOURCE_REALTIME;
        return d;
    }

    /** The number of {@code key = <number>} in the TOML text (first occurrence). */
    private static double number(String toml, String key) {
        Matcher m = Pattern.compile("(?m)^\\s*" + Pattern.quote(key) + "\\s*=\\s*(-?[0-9.]+)").matcher(toml);
        if (!m.find()) {
            throw new IllegalStateException("the profile has no " + key);
        }
        return Double.parseDouble(m.group(1));
    }

    /** Hamilton product of quaternions {x, y, z, w}. */
    private static double[] hamilton(double[] p, double[] q) {
        return new double[] {
            p[3] * q[0] + p[0] * q[3] + p[1] * q[2] - p[2] * q[1],
            p[3] * q[1] - p[0] * q[2] + p[1] * q[3] + p[2] * q[0],
            p[3] * q[2] + p[0] * q[1] - p[1] * q[0] + p[2] * q[3],
            p[3] * q[3] - p[0] * q[0] - p[1] * q[1] - p[2] * q[2],
        };
    }

    private static double det(double[][] m) {
        return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    }
}
