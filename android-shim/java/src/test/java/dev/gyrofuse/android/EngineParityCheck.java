package dev.gyrofuse.android;

import static dev.gyrofuse.android.Check.isTrue;
import static dev.gyrofuse.android.Check.test;

import dev.gyrofuse.Config;
import dev.gyrofuse.GyroFuse;
import dev.gyrofuse.android.CameraMetadataConversion.Options;

/**
 * End to end through the native engine (needs libgyrofuse with the jni feature on
 * java.library.path; scripts/test-android-java.sh runs it when it can build one): the Mi CC9
 * profile's stream intrinsics (fx 573.8534, fy 575.0448, cx 406.0101, cy 309.0112, skew -0.6974
 * at 800x600) against the same camera described the Camera2 way, derived by hand from
 * REFERENCE.md §1: a 4000x3000 active array at (8, 8) inside a 4016x3016 pre-correction array,
 * the calibration in pre-correction px with pixel centres at i + 0.5, so
 * {@code f_pre = 5 f}, {@code c_pre = 5 (c + 0.5) + 8}. Both engines get the same synthetic
 * shake; their homographies must agree within 1e-9 (calibration in double) and 1e-4 (the float[]
 * Camera2 gives, whose rounding is ~1e-7 relative).
 */
public final class EngineParityCheck {
    public static void main(String[] args) {
        test("Camera2-path config = profile config, through the engine", () -> {
            double fx = 573.8534;
            double fy = 575.0448;
            double cx = 406.0101;
            double cy = 309.0112;
            double skew = -0.6974;
            CameraDescription d = new CameraDescription();
            d.lensFacing = CameraDescription.LENS_FACING_BACK;
            d.sensorOrientation = 90;
            d.timestampSource = CameraDescription.TIMESTAMP_SOURCE_REALTIME;
            d.preCorrectionActiveArray = new int[] {0, 0, 4016, 3016};
            d.activeArray = new int[] {8, 8, 4008, 3008};
            double[] pre = {5 * fx, 5 * fy, 5 * (cx + 0.5) + 8, 5 * (cy + 0.5) + 8, 5 * skew};

            Config profile = CameraMetadataConversion.toConfig(d, 800, 600,
                    new Options().streamIntrinsics(fx, fy, cx, cy, skew).readoutNs(33_312_000)).config();
            Config camera2 = CameraMetadataConversion.toConfig(d, 800, 600,
                    new Options().intrinsicCalibration(pre[0], pre[1], pre[2], pre[3], pre[4]).readoutNs(33_312_000))
                    .config();
            d.intrinsicCalibration = new float[] {(float) pre[0], (float) pre[1], (float) pre[2], (float) pre[3],
                (float) pre[4]};
            Config floats = CameraMetadataConversion.toConfig(d, 800, 600, new Options().readoutNs(33_312_000))
                    .config();

            double[] a = shake(profile);
            double[] b = shake(camera2);
            double[] c = shake(floats);
            double db = maxDiff(a, b);
            double dc = maxDiff(a, c);
            System.out.println("    max |H_profile - H_camera2| = " + db + " (double), " + dc + " (float[])");
            isTrue(db <= 1e-9, "double calibration: " + db);
            isTrue(dc <= 1e-4, "float calibration: " + dc);
            boolean moved = false;
            for (int i = 0; i < a.length; i++) {
                moved |= Math.abs(a[i] - (i % 9 % 4 == 0 ? 1 : 0)) > 1e-3;
            }
            isTrue(moved, "the shake moves the homographies away from identity");
        });
        System.exit(Check.exitStatus());
    }

    /** 1 kHz samples of a smooth shake, two frames 33.3 ms apart; the homographies of 0 → 1. */
    private static double[] shake(Config config) {
        try (GyroFuse engine = new GyroFuse(config)) {
            long t0 = 1_000_000_000L;
            int n = 400;
            long[] t = new long[n];
            float[] w = new float[3 * n];
            for (int i = 0; i < n; i++) {
                t[i] = t0 + 1_000_000L * i;
                double s = i * 1e-3;
                w[3 * i] = (float) (0.8 * Math.sin(2 * Math.PI * 3 * s));
                w[3 * i + 1] = (float) (-0.5 * Math.cos(2 * Math.PI * 2 * s));
                w[3 * i + 2] = (float) (0.3 * Math.sin(2 * Math.PI * 5 * s + 1));
            }
            engine.pushGyro(t, w);
            engine.pushFrame(0, t0 + 100_000_000L, 10_000_000L, 33_312_000L);
            engine.pushFrame(1, t0 + 133_333_333L, 10_000_000L, 33_312_000L);
            return engine.homographies(0, 1);
        }
    }

    private static double maxDiff(double[] a, double[] b) {
        double m = a.length == b.length ? 0 : Double.POSITIVE_INFINITY;
        for (int i = 0; i < Math.min(a.length, b.length); i++) {
            m = Math.max(m, Math.abs(a[i] - b[i]));
        }
        return m;
    }
}
