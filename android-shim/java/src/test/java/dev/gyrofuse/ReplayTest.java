package dev.gyrofuse;

import java.io.BufferedReader;
import java.io.FileInputStream;
import java.io.FileOutputStream;
import java.io.IOException;
import java.io.InputStreamReader;
import java.io.OutputStreamWriter;
import java.io.PrintWriter;
import java.nio.ByteBuffer;
import java.nio.ByteOrder;
import java.nio.FloatBuffer;
import java.nio.charset.StandardCharsets;
import java.util.ArrayList;
import java.util.Arrays;
import java.util.List;

/**
 * Replays a gyrofuse recording through {@link GyroFuse} and checks bad input.
 *
 * <pre>
 *   java -Xcheck:jni -Djava.library.path=DIR dev.gyrofuse.ReplayTest RECORDING OUT EXPECTED_VERSION
 *   java -Djava.library.path=DIR dev.gyrofuse.ReplayTest --bench RECORDING
 * </pre>
 *
 * Pushes the recording's gyro samples up to frame LAST_FRAME (the first half with
 * {@code pushGyro(long[], float[])} in batches, the rest one at a time with
 * {@code pushGyro(long, float, float, float)}, draining with {@code stats()} as a camera thread
 * would), then frames FIRST_FRAME..LAST_FRAME; writes to OUT the accepted count, the
 * homographies of pairs (n, n + 1), n = PAIR_FROM..PAIR_TO, the level-2 forward field of the
 * first pair and the level-2 warp of a synthetic 8-bit plane, as hex bits (ffi/tests/jvm.rs
 * compares them with gyrofuse_core); then checks every documented exception. Exit status 0 =
 * every check passed. No JUnit: a plain main with its own checks.
 */
public final class ReplayTest {
    static final int FIRST_FRAME = 90;
    static final int LAST_FRAME = 120;
    static final int PAIR_FROM = 100;
    static final int PAIR_TO = 110;
    static final int BATCH = 64;
    static final int LEVEL = 2;

    private static int failures = 0;

    private ReplayTest() {}

    /** Checks failed so far, also by the other clients of these helpers (FusedFlowTest). */
    static int failures() {
        return failures;
    }

    static void check(boolean ok, String what) {
        if (!ok) {
            System.err.println("check failed: " + what);
            failures++;
        }
    }

    interface Call {
        void run();
    }

    /** Runs {@code call}, which must throw {@code type} with {@code result}. */
    static void expect(Class<? extends RuntimeException> type, Result result, String what, Call call) {
        try {
            call.run();
            check(false, what + ": no exception, expected " + type.getSimpleName() + " " + result);
        } catch (RuntimeException e) {
            if (!type.isInstance(e)) {
                check(false, what + ": threw " + e + ", expected " + type.getSimpleName());
                return;
            }
            if (result != null) {
                GyroFuseException g = (GyroFuseException) e;
                check(g.result() == result && g.code() == result.code(), what + ": " + g.result() + ", expected " + result);
                String want = GyroFuse.nativeResultMessage(result.code());
                check(e.getMessage().startsWith(want) && e.getMessage().endsWith("(gyrofuse code " + result.code() + ")"),
                        what + ": message '" + e.getMessage() + "' lacks '" + want + "'");
            }
        }
    }

    /** The recording: camera, gyro samples up to LAST_FRAME's timestamp, frames FIRST..LAST. */
    static final class Recording {
        final Config config = Config.defaults();
        final List<long[]> frames = new ArrayList<>(); // number, timestamp, exposure, skew
        long[] t;
        float[] rates;
    }

    static String value(String line, String key) {
        for (String tok : line.trim().split("\\s+")) {
            if (tok.startsWith(key)) {
                return tok.substring(key.length());
            }
        }
        return null;
    }

    static Recording read(String path) throws IOException {
        Recording r = new Recording();
        Config c = r.config;
        List<String> gyro = new ArrayList<>();
        try (BufferedReader in = new BufferedReader(new InputStreamReader(new FileInputStream(path), StandardCharsets.UTF_8))) {
            String line;
            while ((line = in.readLine()) != null) {
                String[] f = line.trim().split("\\s+");
                if (line.startsWith("camera stream_size ")) {
                    c.streamWidth = Integer.parseInt(f[2]);
                    c.streamHeight = Integer.parseInt(f[3]);
                } else if (line.startsWith("camera stream_intrinsics ")) {
                    c.intrinsicsAtStreamSize = true;
                    for (int i = 0; i < 5; i++) {
                        c.streamIntrinsics[i] = Double.parseDouble(f[2 + i]);
                    }
                } else if (line.startsWith("camera sensor_orientation ")) {
                    c.sensorOrientation = Integer.parseInt(f[2]);
                } else if (line.startsWith("camera lens_facing ")) {
                    c.lensFacing = f[2].equals("front") ? GyroFuse.LENS_FACING_FRONT : GyroFuse.LENS_FACING_BACK;
                } else if (line.startsWith("camera readout_time_ns ")) {
                    c.readoutNs = Long.parseLong(f[2]);
                } else if (line.startsWith("camera gyro_time_offset_ns ")) {
                    c.gyroTimeOffsetNs = Long.parseLong(f[2]);
                } else if (line.startsWith("camera readout_direction ")) {
                    c.readoutDirection = f[2].equals("bottom-to-top") ? GyroFuse.READOUT_BOTTOM_TO_TOP : GyroFuse.READOUT_TOP_TO_BOTTOM;
                } else if (line.startsWith("camera row_instant ")) {
                    c.rowInstant = f[2].equals("mid-exposure") ? GyroFuse.ROW_INSTANT_MID_EXPOSURE : GyroFuse.ROW_INSTANT_EXPOSURE_START;
                } else if (line.startsWith("frame ")) {
                    long number = Long.parseLong(value(line, "number="));
                    if (number >= FIRST_FRAME && number <= LAST_FRAME) {
                        String e = value(line, "exposure_ns=");
                        String s = value(line, "skew_ns=");
                        r.frames.add(new long[] {number, Long.parseLong(f[1]), e == null ? 0 : Long.parseLong(e),
                            s == null ? -1 : Long.parseLong(s)});
                    }
                } else if (line.startsWith("gyro ")) {
                    gyro.add(line);
                }
            }
        }
        long until = -1;
        for (long[] f : r.frames) {
            if (f[0] == LAST_FRAME) {
                until = f[1];
            }
        }
        check(until > 0, "frame " + LAST_FRAME + " is in the recording");
        long[] t = new long[gyro.size()];
        float[] rates = new float[3 * gyro.size()];
        int n = 0;
        for (String line : gyro) {
            String[] f = line.trim().split("\\s+");
            long ts = Long.parseLong(f[1]);
            if (ts > until) {
                continue;
            }
            t[n] = ts;
            for (int i = 0; i < 3; i++) {
                // Correctly rounded to double, then to float: as Rust's parse::<f64>() as f32.
                rates[3 * n + i] = (float) Double.parseDouble(f[2 + i]);
            }
            n++;
        }
        r.t = Arrays.copyOf(t, n);
        r.rates = Arrays.copyOf(rates, 3 * n);
        return r;
    }

    static void pushGyro(GyroFuse g, Recording r) {
        int half = r.t.length / 2;
        for (int at = 0; at < half; at += BATCH) {
            int n = Math.min(BATCH, half - at);
            g.pushGyro(Arrays.copyOfRange(r.t, at, at + n), Arrays.copyOfRange(r.rates, 3 * at, 3 * (at + n)));
            g.stats(); // drains the queue, as a camera-thread call would
        }
        for (int i = half; i < r.t.length; i++) {
            g.pushGyro(r.t[i], r.rates[3 * i], r.rates[3 * i + 1], r.rates[3 * i + 2]);
            if ((i - half) % BATCH == BATCH - 1) {
                g.stats();
            }
        }
    }

    static ByteBuffer direct(int bytes) {
        return ByteBuffer.allocateDirect(bytes).order(ByteOrder.nativeOrder());
    }

    /** The synthetic plane: sample (x, y, ch) of a width-w plane; ffi/tests/jvm.rs has the same formula. */
    static int pattern(int x, int y, int ch) {
        return ((x * 7 + y * 13 + ch * 50) ^ (x * y)) & 0xff;
    }

    /** The synthetic float plane (one channel); ffi/tests/jvm.rs has the same formula. */
    static float floatPattern(int x, int y) {
        return pattern(x, y, 0) * 0.37f - 20f;
    }

    public static void main(String[] args) throws IOException {
        if (args.length == 2 && args[0].equals("--bench")) {
            bench(read(args[1]));
            return;
        }
        if (args.length != 3) {
            System.err.println("usage: ReplayTest RECORDING OUT EXPECTED_VERSION | --bench RECORDING");
            System.exit(2);
        }
        check(GyroFuse.version().equals(args[2]), "version " + GyroFuse.version() + " is " + args[2]);
        Recording r = read(args[0]);
        try (GyroFuse g = new GyroFuse(r.config);
                PrintWriter out = new PrintWriter(new OutputStreamWriter(new FileOutputStream(args[1]), StandardCharsets.UTF_8))) {
            pushGyro(g, r);
            for (long[] f : r.frames) {
                g.pushFrame(f[0], f[1], f[2], f[3]);
            }
            out.println("accepted " + g.stats().accepted);
            for (int n = PAIR_FROM; n <= PAIR_TO; n++) {
                StringBuilder line = new StringBuilder("pair " + n);
                for (double v : g.homographies(n, n + 1)) {
                    line.append(' ').append(String.format("%016x", Double.doubleToRawLongBits(v)));
                }
                out.println(line);
            }
            int w = r.config.streamWidth >> LEVEL;
            int h = r.config.streamHeight >> LEVEL;
            out.println("field " + w + " " + h);
            FloatBuffer field = direct(4 * 2 * w * h).asFloatBuffer();
            g.field(PAIR_FROM, PAIR_FROM + 1, LEVEL, GyroFuse.DIRECTION_FORWARD, field, w, h, 2 * w);
            for (int i = 0; i < 2 * w * h; i++) {
                out.println(String.format("%08x", Float.floatToRawIntBits(field.get(i))));
            }
            int channels = 2;
            int stride = channels * w + 3;
            ByteBuffer src = direct(stride * h);
            for (int y = 0; y < h; y++) {
                for (int x = 0; x < w; x++) {
                    for (int ch = 0; ch < channels; ch++) {
                        src.put(y * stride + channels * x + ch, (byte) pattern(x, y, ch));
                    }
                }
            }
            ByteBuffer dst = direct(stride * h);
            g.warp(PAIR_FROM, PAIR_FROM + 1, LEVEL, src, dst, w, h, stride, channels, GyroFuse.BORDER_CONSTANT, 17);
            out.println("warp " + w + " " + h + " " + stride + " " + channels + " 17");
            StringBuilder hex = new StringBuilder();
            for (int i = 0; i < stride * h; i++) {
                hex.append(String.format("%02x", dst.get(i) & 0xff));
            }
            out.println(hex);

            // The same plane with separate strides (dst rows wider than src rows) and the
            // replicated border; dst's padding bytes keep their 0xee.
            int dstStride = channels * w + 7;
            ByteBuffer wide = direct(dstStride * h);
            for (int i = 0; i < dstStride * h; i++) {
                wide.put(i, (byte) 0xee);
            }
            g.warp(PAIR_FROM, PAIR_FROM + 1, LEVEL, src, stride, wide, dstStride, w, h, channels,
                    GyroFuse.BORDER_REPLICATE, 0);
            out.println("warp-strided " + w + " " + h + " " + stride + " " + dstStride + " " + channels);
            hex.setLength(0);
            for (int i = 0; i < dstStride * h; i++) {
                hex.append(String.format("%02x", wide.get(i) & 0xff));
            }
            out.println(hex);

            // A float plane: one channel, rows padded differently, a constant border of -1.5.
            int fSrcStride = w + 5;
            int fDstStride = w + 2;
            FloatBuffer fsrc = direct(4 * fSrcStride * h).asFloatBuffer();
            for (int y = 0; y < h; y++) {
                for (int x = 0; x < w; x++) {
                    fsrc.put(y * fSrcStride + x, floatPattern(x, y));
                }
            }
            FloatBuffer fdst = direct(4 * fDstStride * h).asFloatBuffer();
            g.warpFloat(PAIR_FROM, PAIR_FROM + 1, LEVEL, fsrc, fSrcStride, fdst, fDstStride, w, h, 1,
                    GyroFuse.BORDER_CONSTANT, -1.5f);
            out.println("warp-f32 " + w + " " + h + " " + fSrcStride + " " + fDstStride + " 1 -1.5");
            hex.setLength(0);
            for (int i = 0; i < fDstStride * h; i++) {
                hex.append(String.format("%08x", Float.floatToRawIntBits(fdst.get(i))));
            }
            out.println(hex);
            badInput(g, r);
        }
        closed(r.config);
        closeRace(r);
        staticChecks();
        if (failures > 0) {
            System.err.println(failures + " checks failed");
            System.exit(1);
        }
        System.out.println("ReplayTest: every check passed");
    }

    /** Bad input: the documented exceptions, outputs untouched, nothing pushed is lost. */
    static void badInput(GyroFuse g, Recording r) {
        expect(InvalidArgumentException.class, Result.NULL_POINTER, "null config", () -> new GyroFuse(null));
        Config bad = copy(r.config);
        bad.patches = 0;
        expect(InvalidArgumentException.class, Result.BAD_CONFIG, "0 patches", () -> new GyroFuse(bad));
        Config negative = copy(r.config);
        negative.streamWidth = -800;
        expect(InvalidArgumentException.class, Result.BAD_CONFIG, "negative width", () -> new GyroFuse(negative));
        Config shortK = copy(r.config);
        shortK.streamIntrinsics = new double[3];
        expect(InvalidArgumentException.class, Result.BAD_CONFIG, "3 intrinsics", () -> new GyroFuse(shortK));
        Config nullArray = copy(r.config);
        nullArray.cropRegion = null;
        expect(InvalidArgumentException.class, Result.BAD_CONFIG, "null cropRegion", () -> new GyroFuse(nullArray));

        Stats before = g.stats();
        long t = r.t[r.t.length - 1] + 1_000_000;
        expect(GyroRejectedException.class, Result.GYRO_NON_FINITE_RATE, "NaN rate", () -> g.pushGyro(t, Float.NaN, 0, 0));
        expect(GyroRejectedException.class, Result.GYRO_NEGATIVE_TIMESTAMP, "negative time", () -> g.pushGyro(-5, 0, 0, 0));
        expect(GyroRejectedException.class, Result.GYRO_ABSURD_RATE, "100 rad/s", () -> g.pushGyro(t, 100f, 0, 0));
        expect(InvalidArgumentException.class, Result.NULL_POINTER, "null times", () -> g.pushGyro(null, new float[3]));
        expect(InvalidArgumentException.class, Result.NULL_POINTER, "null rates", () -> g.pushGyro(new long[1], null));
        expect(InvalidArgumentException.class, Result.BAD_LENGTH, "5 rates for 2 samples",
                () -> g.pushGyro(new long[] {t, t + 1}, new float[5]));
        // One refused sample among three: the other two are queued.
        expect(GyroRejectedException.class, Result.GYRO_NON_FINITE_RATE, "NaN among good",
                () -> g.pushGyro(new long[] {t, t + 1_000_000, t + 2_000_000}, new float[] {0, 0, 0, Float.POSITIVE_INFINITY, 0, 0, 0, 0, 0}));
        expect(InvalidArgumentException.class, Result.BAD_LENGTH, "100 event bytes", () -> g.pushSensorEvents(direct(100)));
        expect(InvalidArgumentException.class, Result.BAD_BUFFER, "heap events", () -> g.pushSensorEvents(ByteBuffer.allocate(104)));
        expect(InvalidArgumentException.class, Result.NULL_POINTER, "null events", () -> g.pushSensorEvents(null));
        ByteBuffer event = direct(104);
        event.putInt(0, 7); // version 7, not 104
        expect(GyroRejectedException.class, Result.GYRO_BAD_EVENT, "event version 7", () -> g.pushSensorEvents(event));
        Stats after = g.stats();
        check(after.accepted == before.accepted + 2, "the two good samples were kept: " + before + " -> " + after);
        check(after.rejected == before.rejected + 5, "five refusals counted: " + before + " -> " + after);

        expect(FrameUnavailableException.class, Result.UNKNOWN_FRAME, "unknown pair", () -> g.homographies(PAIR_FROM, 100_000));
        expect(FrameUnavailableException.class, Result.BAD_FRAME, "negative frame time", () -> g.pushFrame(500, -1, 0, -1));
        long last = r.frames.get(r.frames.size() - 1)[1];
        g.pushFrame(1000, last + 10_000_000_000L, 5_000_000, -1);
        expect(FrameUnavailableException.class, Result.NOT_COVERED, "pair beyond the gyro", () -> g.homographies(LAST_FRAME, 1000));

        int w = r.config.streamWidth >> LEVEL;
        int h = r.config.streamHeight >> LEVEL;
        FloatBuffer field = direct(4 * 2 * w * h).asFloatBuffer();
        for (int i = 0; i < 2 * w * h; i++) {
            field.put(i, 7f);
        }
        int a = PAIR_FROM;
        int b = PAIR_FROM + 1;
        int fw = GyroFuse.DIRECTION_FORWARD;
        expect(InvalidArgumentException.class, Result.NULL_POINTER, "null field", () -> g.field(a, b, LEVEL, fw, null, w, h, 2 * w));
        expect(InvalidArgumentException.class, Result.BAD_BUFFER, "heap field",
                () -> g.field(a, b, LEVEL, fw, FloatBuffer.allocate(2 * w * h), w, h, 2 * w));
        ByteOrder foreign = ByteOrder.nativeOrder() == ByteOrder.BIG_ENDIAN ? ByteOrder.LITTLE_ENDIAN : ByteOrder.BIG_ENDIAN;
        expect(InvalidArgumentException.class, Result.BAD_BUFFER, "foreign byte order",
                () -> g.field(a, b, LEVEL, fw, ByteBuffer.allocateDirect(8 * w * h).order(foreign).asFloatBuffer(), w, h, 2 * w));
        expect(InvalidArgumentException.class, Result.BAD_BUFFER, "read-only field",
                () -> g.field(a, b, LEVEL, fw, field.asReadOnlyBuffer(), w, h, 2 * w));
        expect(InvalidArgumentException.class, Result.BUFFER_TOO_SMALL, "small field",
                () -> g.field(a, b, LEVEL, fw, direct(4 * w * h).asFloatBuffer(), w, h, 2 * w));
        expect(InvalidArgumentException.class, Result.BAD_DIRECTION, "direction 5", () -> g.field(a, b, LEVEL, 5, field, w, h, 2 * w));
        expect(InvalidArgumentException.class, Result.BAD_LEVEL, "level -1", () -> g.field(a, b, -1, fw, field, w, h, 2 * w));
        expect(InvalidArgumentException.class, Result.BAD_LEVEL, "level 13", () -> g.field(a, b, 13, fw, field, 0, 0, 0));
        expect(InvalidArgumentException.class, Result.SIZE_MISMATCH, "wrong width", () -> g.field(a, b, LEVEL, fw, field, w - 1, h, 2 * w));
        expect(InvalidArgumentException.class, Result.STRIDE_TOO_SMALL, "short stride", () -> g.field(a, b, LEVEL, fw, field, w, h, w));
        expect(FrameUnavailableException.class, Result.UNKNOWN_FRAME, "field of unknown pair",
                () -> g.field(a, 100_000, LEVEL, fw, field, w, h, 2 * w));
        boolean untouched = true;
        for (int i = 0; i < 2 * w * h; i++) {
            untouched &= field.get(i) == 7f;
        }
        check(untouched, "the field is untouched by the failed calls");

        ByteBuffer src = direct(w * h);
        ByteBuffer dst = direct(w * h);
        expect(InvalidArgumentException.class, Result.BAD_CHANNELS, "5 channels", () -> g.warp(a, b, LEVEL, src, dst, w, h, w, 5, 0, 0));
        expect(InvalidArgumentException.class, Result.BAD_BORDER, "border 7", () -> g.warp(a, b, LEVEL, src, dst, w, h, w, 1, 7, 0));
        expect(InvalidArgumentException.class, Result.BAD_BORDER, "border value 300",
                () -> g.warp(a, b, LEVEL, src, dst, w, h, w, 1, GyroFuse.BORDER_CONSTANT, 300));
        expect(InvalidArgumentException.class, Result.BAD_BUFFER, "src is dst", () -> g.warp(a, b, LEVEL, src, src, w, h, w, 1, 0, 0));
        expect(InvalidArgumentException.class, Result.BUFFER_TOO_SMALL, "small dst",
                () -> g.warp(a, b, LEVEL, src, direct(w), w, h, w, 1, 0, 0));
        expect(InvalidArgumentException.class, Result.NULL_POINTER, "null src", () -> g.warp(a, b, LEVEL, null, dst, w, h, w, 1, 0, 0));
        expect(InvalidArgumentException.class, Result.BAD_BUFFER, "read-only dst",
                () -> g.warp(a, b, LEVEL, src, dst.asReadOnlyBuffer(), w, h, w, 1, 0, 0));
        // A misaligned float buffer: a view one byte into a direct buffer.
        ByteBuffer odd = direct(4 * w * h + 1);
        odd.position(1);
        FloatBuffer misaligned = odd.slice().order(ByteOrder.nativeOrder()).asFloatBuffer();
        expect(InvalidArgumentException.class, Result.BAD_BUFFER, "misaligned field",
                () -> g.field(a, b, LEVEL, fw, misaligned, w, h, 2 * w));
        stridedWarps(g, w, h);
        expect(GyroFuseInternalException.class, Result.PANIC, "a Rust panic", PanicProbe::panic);
        // The engine still works after all of that.
        check(g.homographies(PAIR_FROM, PAIR_FROM + 1).length == 9 * r.config.patches, "still usable");
    }

    /** The two-stride 8-bit warp and the float warp: their documented exceptions, dst untouched. */
    static void stridedWarps(final GyroFuse g, final int w, final int h) {
        final int a = PAIR_FROM;
        final int b = PAIR_FROM + 1;
        final int c = GyroFuse.BORDER_CONSTANT;
        final ByteBuffer src = direct(w * h);
        final ByteBuffer dst = direct((w + 4) * h);
        for (int i = 0; i < (w + 4) * h; i++) {
            dst.put(i, (byte) 0x5a);
        }
        Class<InvalidArgumentException> inv = InvalidArgumentException.class;
        expect(inv, Result.STRIDE_TOO_SMALL, "short src stride", () -> g.warp(a, b, LEVEL, src, w - 1, dst, w + 4, w, h, 1, c, 0));
        expect(inv, Result.STRIDE_TOO_SMALL, "short dst stride", () -> g.warp(a, b, LEVEL, src, w, dst, w - 1, w, h, 1, c, 0));
        expect(inv, Result.STRIDE_TOO_SMALL, "negative dst stride", () -> g.warp(a, b, LEVEL, src, w, dst, -1, w, h, 1, c, 0));
        expect(inv, Result.BUFFER_TOO_SMALL, "dst stride beyond dst", () -> g.warp(a, b, LEVEL, src, w, dst, w + 5, w, h, 1, c, 0));
        expect(inv, Result.BUFFER_TOO_SMALL, "src stride beyond src", () -> g.warp(a, b, LEVEL, src, w + 1, dst, w + 4, w, h, 1, c, 0));
        expect(inv, Result.BAD_BUFFER, "heap src", () -> g.warp(a, b, LEVEL, ByteBuffer.allocate(w * h), w, dst, w + 4, w, h, 1, c, 0));
        expect(inv, Result.NULL_POINTER, "null dst", () -> g.warp(a, b, LEVEL, src, w, null, w + 4, w, h, 1, c, 0));
        // Two slices of one direct buffer, 16 bytes apart: they overlap.
        ByteBuffer shared = direct(2 * w * h);
        final ByteBuffer first = shared.slice();
        shared.position(16);
        final ByteBuffer second = shared.slice();
        expect(inv, Result.BAD_BUFFER, "overlapping slices", () -> g.warp(a, b, LEVEL, first, w, second, w, w, h, 1, c, 0));
        expect(FrameUnavailableException.class, Result.UNKNOWN_FRAME, "strided warp of unknown pair",
                () -> g.warp(a, 100_000, LEVEL, src, w, dst, w + 4, w, h, 1, c, 0));
        boolean untouched = true;
        for (int i = 0; i < (w + 4) * h; i++) {
            untouched &= dst.get(i) == 0x5a;
        }
        check(untouched, "the strided warp's dst is untouched by the failed calls");

        final FloatBuffer fsrc = direct(4 * w * h).asFloatBuffer();
        final FloatBuffer fdst = direct(4 * (w + 1) * h).asFloatBuffer();
        for (int i = 0; i < (w + 1) * h; i++) {
            fdst.put(i, 3.25f);
        }
        final int s = w + 1;
        expect(inv, Result.NULL_POINTER, "null float src", () -> g.warpFloat(a, b, LEVEL, null, w, fdst, s, w, h, 1, c, 0f));
        expect(inv, Result.BAD_BUFFER, "heap float dst",
                () -> g.warpFloat(a, b, LEVEL, fsrc, w, FloatBuffer.allocate(s * h), s, w, h, 1, c, 0f));
        ByteOrder foreign = ByteOrder.nativeOrder() == ByteOrder.BIG_ENDIAN ? ByteOrder.LITTLE_ENDIAN : ByteOrder.BIG_ENDIAN;
        final FloatBuffer foreignSrc = ByteBuffer.allocateDirect(4 * w * h).order(foreign).asFloatBuffer();
        expect(inv, Result.BAD_BUFFER, "foreign-order float src", () -> g.warpFloat(a, b, LEVEL, foreignSrc, w, fdst, s, w, h, 1, c, 0f));
        expect(inv, Result.BAD_BUFFER, "read-only float dst",
                () -> g.warpFloat(a, b, LEVEL, fsrc, w, fdst.asReadOnlyBuffer(), s, w, h, 1, c, 0f));
        ByteBuffer odd = direct(4 * w * h + 1);
        odd.position(1);
        final FloatBuffer misaligned = odd.slice().order(ByteOrder.nativeOrder()).asFloatBuffer();
        expect(inv, Result.BAD_BUFFER, "misaligned float src", () -> g.warpFloat(a, b, LEVEL, misaligned, w, fdst, s, w, h, 1, c, 0f));
        expect(inv, Result.BAD_BUFFER, "float src is dst", () -> g.warpFloat(a, b, LEVEL, fdst, s, fdst, s, w, h, 1, c, 0f));
        expect(inv, Result.BUFFER_TOO_SMALL, "small float dst",
                () -> g.warpFloat(a, b, LEVEL, fsrc, w, direct(4 * w).asFloatBuffer(), w, w, h, 1, c, 0f));
        expect(inv, Result.STRIDE_TOO_SMALL, "short float src stride", () -> g.warpFloat(a, b, LEVEL, fsrc, w - 1, fdst, s, w, h, 1, c, 0f));
        expect(inv, Result.BAD_CHANNELS, "0 float channels", () -> g.warpFloat(a, b, LEVEL, fsrc, w, fdst, s, w, h, 0, c, 0f));
        expect(inv, Result.BAD_BORDER, "float border 7", () -> g.warpFloat(a, b, LEVEL, fsrc, w, fdst, s, w, h, 1, 7, 0f));
        expect(inv, Result.BAD_LEVEL, "float level 13", () -> g.warpFloat(a, b, 13, fsrc, w, fdst, s, w, h, 1, c, 0f));
        expect(inv, Result.SIZE_MISMATCH, "float wrong height", () -> g.warpFloat(a, b, LEVEL, fsrc, w, fdst, s, w, h + 1, 1, c, 0f));
        expect(FrameUnavailableException.class, Result.UNKNOWN_FRAME, "float warp of unknown pair",
                () -> g.warpFloat(a, 100_000, LEVEL, fsrc, w, fdst, s, w, h, 1, c, 0f));
        untouched = true;
        for (int i = 0; i < s * h; i++) {
            untouched &= fdst.get(i) == 3.25f;
        }
        check(untouched, "the float warp's dst is untouched by the failed calls");
    }

    /** Every call after close() throws IllegalStateException; close() is idempotent. */
    static void closed(Config config) {
        GyroFuse g = new GyroFuse(config);
        g.close();
        g.close();
        Class<IllegalStateException> ise = IllegalStateException.class;
        expect(ise, null, "pushGyro after close", () -> g.pushGyro(1, 0, 0, 0));
        expect(ise, null, "pushGyro[] after close", () -> g.pushGyro(new long[1], new float[3]));
        expect(ise, null, "pushSensorEvents after close", () -> g.pushSensorEvents(direct(104)));
        expect(ise, null, "pushFrame after close", () -> g.pushFrame(1, 1, 0, -1));
        expect(ise, null, "homographies after close", () -> g.homographies(1, 2));
        expect(ise, null, "field after close", () -> g.field(1, 2, 0, 0, direct(8).asFloatBuffer(), 1, 1, 2));
        expect(ise, null, "warp after close", () -> g.warp(1, 2, 0, direct(1), direct(1), 1, 1, 1, 1, 0, 0));
        expect(ise, null, "strided warp after close", () -> g.warp(1, 2, 0, direct(1), 1, direct(1), 1, 1, 1, 1, 0, 0));
        expect(ise, null, "warpFloat after close",
                () -> g.warpFloat(1, 2, 0, direct(4).asFloatBuffer(), 1, direct(4).asFloatBuffer(), 1, 1, 1, 1, 0, 0f));
        expect(ise, null, "stats after close", g::stats);
    }

    /** What a thread of {@link #closeRace} ended with. */
    static final class Worker extends Thread {
        final GyroFuse g;
        final boolean pusher;
        final java.util.concurrent.atomic.AtomicLong calls = new java.util.concurrent.atomic.AtomicLong();
        volatile Throwable ended;

        Worker(GyroFuse g, boolean pusher) {
            this.g = g;
            this.pusher = pusher;
        }

        @Override
        public void run() {
            long t = 1_000_000;
            try {
                while (true) {
                    try {
                        if (pusher) {
                            g.pushGyro(t += 1_000_000, 0.01f, 0.02f, 0.03f);
                        } else {
                            g.stats(); // drains the queue, as the camera thread would
                        }
                    } catch (GyroRejectedException e) {
                        // A full queue while the drainer is behind: counted, go on.
                    }
                    calls.incrementAndGet();
                }
            } catch (Throwable e) {
                ended = e;
            }
        }
    }

    /**
     * close() from other threads while a sensor thread pushes and a camera thread drains: the
     * natives in flight finish before the engine is freed (no crash, nothing reported by
     * -Xcheck:jni), both threads end with IllegalStateException and nothing else, and a call
     * after close throws it too.
     */
    static void closeRace(Recording r) {
        for (int round = 0; round < 20; round++) {
            final GyroFuse g = new GyroFuse(r.config);
            Worker pusher = new Worker(g, true);
            Worker drainer = new Worker(g, false);
            pusher.start();
            drainer.start();
            // Both under way (or one already dead, which the checks below report).
            while ((pusher.calls.get() < 500 || drainer.calls.get() < 20) && pusher.isAlive() && drainer.isAlive()) {
                Thread.yield();
            }
            Thread closer = new Thread(() -> g.close());
            closer.start();
            g.close();
            try {
                for (Thread t : new Thread[] {closer, pusher, drainer}) {
                    t.join(30_000);
                    check(!t.isAlive(), "round " + round + ": a thread still runs after close");
                }
            } catch (InterruptedException e) {
                throw new IllegalStateException(e);
            }
            check(pusher.ended instanceof IllegalStateException, "round " + round + ": the pusher ended with " + pusher.ended);
            check(drainer.ended instanceof IllegalStateException, "round " + round + ": the drainer ended with " + drainer.ended);
            expect(IllegalStateException.class, null, "pushGyro after a racing close", () -> g.pushGyro(1, 0, 0, 0));
        }
    }

    static void staticChecks() {
        Config d = Config.defaults();
        check(Arrays.equals(d.packScalars(), GyroFuse.nativeDefaultScalars()), "Config.defaults() integers are the native defaults");
        check(Arrays.equals(d.packReals(), GyroFuse.nativeDefaultReals()), "Config.defaults() reals are the native defaults");
        // Result and the native codes agree both ways (keep-in-sync check).
        for (int code = 0; code < 1000; code++) {
            boolean nativeKnows = !GyroFuse.nativeResultMessage(code).equals("unknown result code");
            boolean javaKnows = true;
            try {
                Result.of(code);
            } catch (IllegalArgumentException e) {
                javaKnows = false;
            }
            check(nativeKnows == javaKnows, "code " + code + ": native knows " + nativeKnows + ", Java " + javaKnows);
        }
        for (Result res : Result.values()) {
            check(Result.of(res.code()) == res, "Result.of(" + res.code() + ")");
        }
    }

    static Config copy(Config c) {
        Config o = Config.defaults();
        o.streamWidth = c.streamWidth;
        o.streamHeight = c.streamHeight;
        o.intrinsicsAtStreamSize = c.intrinsicsAtStreamSize;
        o.streamIntrinsics = c.streamIntrinsics.clone();
        o.sensorOrientation = c.sensorOrientation;
        o.lensFacing = c.lensFacing;
        o.readoutNs = c.readoutNs;
        o.gyroTimeOffsetNs = c.gyroTimeOffsetNs;
        o.readoutDirection = c.readoutDirection;
        o.rowInstant = c.rowInstant;
        return o;
    }

    /** Figures, never checked: ns per pushGyro call through JNI, one sample and 64-sample arrays. */
    static void bench(Recording r) {
        try (GyroFuse g = new GyroFuse(r.config)) {
            int rounds = 200;
            int per = 4000; // below the 4096-sample queue, drained by stats() after each round
            long[] one = new long[1];
            for (int warm = 0; warm < 2; warm++) {
                long calls = 0;
                long spent = 0;
                long t = 0;
                for (int round = 0; round < rounds; round++) {
                    long start = System.nanoTime();
                    for (int i = 0; i < per; i++) {
                        g.pushGyro(t += 1_000_000, 0.01f, 0.02f, 0.03f);
                    }
                    spent += System.nanoTime() - start;
                    calls += per;
                    g.stats();
                }
                one[0] = spent / calls;
            }
            System.out.println("bench pushGyro(long, float, float, float): " + one[0] + " ns per call");
            long[] ts = new long[BATCH];
            float[] rates = new float[3 * BATCH];
            long spent = 0;
            long calls = 0;
            long t = 1L << 40;
            for (int round = 0; round < 2 * rounds; round++) {
                long start = System.nanoTime();
                for (int i = 0; i < per / BATCH; i++) {
                    for (int k = 0; k < BATCH; k++) {
                        ts[k] = t += 1_000_000;
                    }
                    g.pushGyro(ts, rates);
                }
                spent += System.nanoTime() - start;
                calls += per / BATCH;
                g.stats();
            }
            System.out.println("bench pushGyro(long[64], float[192]): " + spent / calls + " ns per call, "
                    + spent / (calls * BATCH) + " ns per sample");
        }
    }
}
