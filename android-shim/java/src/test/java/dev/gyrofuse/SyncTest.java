package dev.gyrofuse;

import java.nio.ByteBuffer;
import java.nio.ByteOrder;
import java.nio.FloatBuffer;
import java.util.Arrays;

/**
 * The sync API of {@link GyroFuse} in a real JVM, run by ffi/tests/jvm.rs with
 * {@code -Xcheck:jni}.
 *
 * <ol>
 *   <li>{@link SyncConfig#defaults()} packs back into the native {@code gyrofuse_sync_config_default()}
 *       (its fields are read in the order they are packed).
 *   <li>An engine without sync refuses the sync calls with {@link SyncRefusedException}
 *       ({@link Result#SYNC_NOT_ENABLED}); a null or bad {@link SyncConfig} is refused.
 *   <li>Synthetic matches made by a "truth" engine with a 7 ms offset and a 20 ms readout (its
 *       per-row field with solved landing rows is the exact rolling-shutter motion), given to an
 *       engine that declares offset 0 and an 18 ms readout through a direct {@code FloatBuffer}:
 *       {@link GyroFuse#syncEstimate()} finds the offset within 0.3 ms and the readout within
 *       1 ms; applied, the homographies come within a tenth of their gap to the truth's;
 *       {@link GyroFuse#syncReset()} brings them back.
 *   <li>Luma planes in direct buffers from a still camera: the pairs are taken, the estimate is
 *       refused and names its reason ({@link Result#SYNC_TOO_FEW_PAIRS} with one pair, then
 *       {@link Result#SYNC_AT_SEARCH_EDGE} or {@link Result#SYNC_MOTION_TOO_WEAK}); heap, null
 *       and short buffers, unknown frames and impossible estimates are refused with their codes.
 * </ol>
 *
 * Prints "SyncTest: every check passed" and exits 0, or names each failed check and exits 1.
 */
public final class SyncTest {
    private static int failures = 0;

    private SyncTest() {}

    private static void check(boolean ok, String what) {
        if (!ok) {
            System.err.println("SyncTest: failed: " + what);
            failures++;
        }
    }

    private interface Call {
        void run();
    }

    /** Runs {@code call}, which must throw {@code type} with {@code result}. */
    private static void expect(Class<? extends GyroFuseException> type, Result result, Call call, String what) {
        try {
            call.run();
            check(false, what + ": no exception, expected " + result);
        } catch (GyroFuseException e) {
            check(type.isInstance(e) && e.result() == result, what + ": " + e + ", expected " + type.getSimpleName()
                    + " " + result);
        }
    }

    static Config camera(int w, int h, double f, long offsetNs, long readoutNs) {
        Config c = Config.defaults();
        c.streamWidth = w;
        c.streamHeight = h;
        c.intrinsicsAtStreamSize = true;
        c.streamIntrinsics = new double[] {f, f, (w - 1) / 2.0, (h - 1) / 2.0, 0.0};
        c.sensorOrientation = 90;
        c.readoutNs = readoutNs;
        c.gyroTimeOffsetNs = offsetNs;
        return c;
    }

    /** A hand's swing about two axes at 400 Hz up to {@code untilNs}. */
    static void swing(GyroFuse g, long untilNs) {
        int n = (int) (untilNs / 2_500_000L) + 1;
        long[] t = new long[n];
        float[] r = new float[3 * n];
        for (int i = 0; i < n; i++) {
            t[i] = i * 2_500_000L;
            double s = t[i] * 1e-9;
            r[3 * i] = (float) (0.6 * Math.sin(2 * Math.PI * 1.3 * s));
            r[3 * i + 1] = (float) (0.4 * Math.cos(2 * Math.PI * 0.9 * s + 0.5));
            r[3 * i + 2] = (float) (0.1 * Math.sin(2 * Math.PI * 2.1 * s));
        }
        g.pushGyro(t, r);
    }

    static long frameTime(int n) {
        return 200_000_000L + n * 33_333_333L;
    }

    static double gap(double[] a, double[] b) {
        double m = 0;
        for (int i = 0; i < a.length; i++) {
            m = Math.max(m, Math.abs(a[i] - b[i]));
        }
        return m;
    }

    static void defaults() {
        check(Arrays.equals(SyncConfig.defaults().packScalars(), GyroFuse.nativeDefaultSyncScalars()),
                "SyncConfig.defaults() scalars are the native defaults");
        check(Arrays.equals(SyncConfig.defaults().packReals(), GyroFuse.nativeDefaultSyncReals()),
                "SyncConfig.defaults() reals are the native defaults");
    }

    static void withoutSync() {
        final Config c = camera(320, 240, 300.0, 0, 18_000_000L);
        try (GyroFuse g = new GyroFuse(c)) {
            expect(SyncRefusedException.class, Result.SYNC_NOT_ENABLED, g::syncEstimate, "estimate without sync");
            final ByteBuffer p = ByteBuffer.allocateDirect(160 * 120);
            g.pushFrame(1, frameTime(1), 5_000_000L, -1);
            g.pushFrame(2, frameTime(2), 5_000_000L, -1);
            expect(SyncRefusedException.class, Result.SYNC_NOT_ENABLED,
                    () -> g.syncAddLuma(1, 2, p, p, 160, 120, 160, 2.0f), "luma without sync");
            g.syncReset();
        }
        expect(InvalidArgumentException.class, Result.NULL_POINTER, () -> new GyroFuse(c, null).close(),
                "a null SyncConfig");
        final SyncConfig bad = SyncConfig.defaults();
        bad.minPairs = 1;
        expect(InvalidArgumentException.class, Result.BAD_CONFIG, () -> new GyroFuse(c, bad).close(),
                "minPairs = 1");
    }

    static void synthetic() {
        final int w = 320;
        final int h = 240;
        final int pairs = 8;
        long until = frameTime(pairs + 4);
        Config truthConfig = camera(w, h, 300.0, 7_000_000L, 20_000_000L);
        truthConfig.fieldMode = GyroFuse.FIELD_MODE_PER_ROW;
        truthConfig.landingRow = GyroFuse.LANDING_ROW_SOLVED;
        try (GyroFuse truth = new GyroFuse(truthConfig);
                GyroFuse g = new GyroFuse(camera(w, h, 300.0, 0, 18_000_000L), SyncConfig.defaults())) {
            swing(truth, until);
            swing(g, until);
            for (int n = 0; n <= pairs; n++) {
                truth.pushFrame(n, frameTime(n), 5_000_000L, -1);
                g.pushFrame(n, frameTime(n), 5_000_000L, -1);
            }
            FloatBuffer field =
                    ByteBuffer.allocateDirect(4 * 2 * w * h).order(ByteOrder.nativeOrder()).asFloatBuffer();
            int count = (w / 16) * (h / 16);
            final FloatBuffer matches =
                    ByteBuffer.allocateDirect(4 * 4 * count).order(ByteOrder.nativeOrder()).asFloatBuffer();
            for (int n = 0; n < pairs; n++) {
                truth.field(n, n + 1, 0, GyroFuse.DIRECTION_FORWARD, field, w, h, 2 * w);
                int k = 0;
                for (int y = 8; y < h; y += 16) {
                    for (int x = 8; x < w; x += 16) {
                        int at = 2 * (y * w + x);
                        matches.put(4 * k, x);
                        matches.put(4 * k + 1, y);
                        matches.put(4 * k + 2, x + field.get(at));
                        matches.put(4 * k + 3, y + field.get(at + 1));
                        k++;
                    }
                }
                g.syncAddMatches(n, n + 1, matches, count);
            }
            expect(InvalidArgumentException.class, Result.BAD_LENGTH,
                    () -> g.syncAddMatches(0, 1, matches, count + 1), "more matches than the buffer holds");
            expect(InvalidArgumentException.class, Result.BAD_BUFFER,
                    () -> g.syncAddMatches(0, 1, FloatBuffer.allocate(4 * count), count), "a heap FloatBuffer");
            expect(InvalidArgumentException.class, Result.NULL_POINTER, () -> g.syncAddMatches(0, 1, null, 1),
                    "null matches");

            SyncEstimate e = g.syncEstimate();
            System.out.println("SyncTest: synthetic " + e);
            check(Math.abs(e.gyroTimeOffsetNs - 7_000_000L) < 300_000L, "offset " + e.gyroTimeOffsetNs);
            check(Math.abs(e.readoutNs - 20_000_000L) < 1_000_000L, "readout " + e.readoutNs);
            check(e.pairsUsed == pairs && e.pointsUsed == (long) pairs * Math.min(count, 256), "pairs and points " + e);
            check(e.equals(g.syncEstimate()), "the same estimate twice");

            double[] before = g.homographies(3, 4);
            double gapBefore = gap(before, truth.homographies(3, 4));
            g.syncApply(e);
            double gapAfter = gap(g.homographies(3, 4), truth.homographies(3, 4));
            System.out.println("SyncTest: homography gap to the truth " + gapBefore + " before, " + gapAfter
                    + " applied");
            check(gapAfter < gapBefore / 10, "applied: " + gapAfter + " vs " + gapBefore);
            final SyncEstimate impossible = new SyncEstimate(0, -1, 0, 0, 0, 0, 0, 0, 0, 0);
            expect(SyncRefusedException.class, Result.SYNC_BAD_ESTIMATE, () -> g.syncApply(impossible),
                    "a negative readout");
            expect(InvalidArgumentException.class, Result.NULL_POINTER, () -> g.syncApply(null), "a null estimate");
            g.syncReset();
            check(Arrays.equals(before, g.homographies(3, 4)), "syncReset goes back to the configured time base");
        }
    }

    /** A blobby texture of w × h moved by (dx, dy), in a direct buffer. */
    static ByteBuffer texture(int w, int h, double dx, double dy) {
        ByteBuffer b = ByteBuffer.allocateDirect(w * h);
        for (int y = 0; y < h; y++) {
            for (int x = 0; x < w; x++) {
                double u = x - dx;
                double v = y - dy;
                double t = 128 + 60 * Math.sin(0.31 * u) * Math.cos(0.23 * v) + 40 * Math.sin(0.17 * u + 0.29 * v);
                b.put(y * w + x, (byte) (int) t);
            }
        }
        return b;
    }

    static void stillLuma() {
        final int w = 400;
        final int h = 300;
        try (final GyroFuse g = new GyroFuse(camera(800, 600, 573.0, 0, 33_312_000L), SyncConfig.defaults())) {
            for (int i = 0; i < 400; i++) {
                g.pushGyro(i * 1_000_000L, 0f, 0f, 0f);
            }
            for (int i = 1; i <= 6; i++) {
                g.pushFrame(i, 100_000_000L + (i - 1) * 33_333_333L, 5_000_000L, -1);
            }
            final ByteBuffer[] p = new ByteBuffer[4];
            for (int i = 0; i < 4; i++) {
                p[i] = texture(w, h, 1.5 * i, 0.75 * i);
            }
            expect(InvalidArgumentException.class, Result.NULL_POINTER,
                    () -> g.syncAddLuma(1, 2, null, p[1], w, h, w, 2.0f), "a null plane");
            expect(InvalidArgumentException.class, Result.BAD_BUFFER,
                    () -> g.syncAddLuma(1, 2, ByteBuffer.allocate(w * h), p[1], w, h, w, 2.0f), "a heap plane");
            expect(InvalidArgumentException.class, Result.BAD_LENGTH,
                    () -> g.syncAddLuma(1, 2, p[0], p[1], w, h, w + 1, 2.0f), "a stride past the buffer");
            expect(FrameUnavailableException.class, Result.UNKNOWN_FRAME,
                    () -> g.syncAddLuma(1, 42, p[0], p[1], w, h, w, 2.0f), "an unknown frame");
            expect(SyncRefusedException.class, Result.SYNC_BAD_SCALE,
                    () -> g.syncAddLuma(1, 2, p[0], p[1], w, h, w, Float.NaN), "a NaN scale");
            expect(SyncRefusedException.class, Result.SYNC_FRAMES_OUT_OF_ORDER,
                    () -> g.syncAddLuma(2, 1, p[0], p[1], w, h, w, 2.0f), "frames out of order");
            g.syncAddLuma(1, 2, p[0], p[1], w, h, w, 2.0f);
            expect(SyncRefusedException.class, Result.SYNC_TOO_FEW_PAIRS, g::syncEstimate, "one pair");
            // Pair 1 → 2 reaches before the first sample: the covered pairs are 2 → 3 and later.
            for (int i = 1; i < 4; i++) {
                g.syncAddLuma(i + 1, i + 2, p[i], p[(i + 1) % 4], w, h, w, 2.0f);
            }
            try {
                SyncEstimate e = g.syncEstimate();
                check(false, "a still camera gave an estimate: " + e);
            } catch (SyncRefusedException e) {
                System.out.println("SyncTest: still camera refused: " + e.getMessage());
                check(e.reason() == Result.SYNC_AT_SEARCH_EDGE || e.reason() == Result.SYNC_MOTION_TOO_WEAK,
                        "the still camera's reason: " + e.reason());
            }
        }
    }

    public static void main(String[] args) {
        defaults();
        withoutSync();
        synthetic();
        stillLuma();
        if (failures > 0) {
            System.err.println("SyncTest: " + failures + " checks failed");
            System.exit(1);
        }
        System.out.println("SyncTest: every check passed");
    }
}
