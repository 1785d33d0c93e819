package dev.gyrofuse;

import java.nio.Buffer;
import java.nio.ByteBuffer;
import java.nio.ByteOrder;
import java.nio.FloatBuffer;

/**
 * A gyrofuse engine: gyro history, camera model, field settings and the last 64 frames, in the
 * native library {@code libgyrofuse} (loaded once, by this class's static initializer, with
 * {@code System.loadLibrary("gyrofuse")}).
 *
 * <p>Threads: {@link #pushGyro(long, float, float, float)}, {@link #pushGyro(long[], float[])}
 * and {@link #pushSensorEvents(ByteBuffer)} are wait-free on the native side (no lock, no
 * allocation) and must be called from one producer thread at a time, typically the sensor
 * thread. Every other call may come from any thread. {@link #close()} must not race with
 * another call on the same engine.
 *
 * <p>Errors: every failure is an unchecked {@link GyroFuseException} subclass carrying the
 * native {@link Result} code and message: {@link InvalidArgumentException} for 1xx codes (a null
 * array, buffer or configuration is {@link Result#NULL_POINTER}; a buffer that is not direct, is
 * read-only where written, is not in native byte order or is misaligned is
 * {@link Result#BAD_LENGTH}; a capacity too small is {@link Result#BUFFER_TOO_SMALL}),
 * {@link GyroRejectedException} for 2xx, {@link FrameUnavailableException} for 3xx,
 * {@link GyroFuseInternalException} for 9xx (a caught Rust panic is {@link Result#PANIC}, a
 * failed JNI call {@link Result#INTERNAL}). If the JVM itself raised an exception inside a call
 * (for example an {@code OutOfMemoryError}), that exception propagates unchanged. A call after
 * {@link #close()} throws {@link IllegalStateException}. Nothing already pushed is lost on an
 * error.
 */
public final class GyroFuse implements AutoCloseable {
    // Keep in sync with the GYROFUSE_* constants of ffi/src (config.rs, engine.rs) and
    // ffi/include/gyrofuse.h.

    /** {@code lensFacing}: front camera. */
    public static final int LENS_FACING_FRONT = 0;
    /** {@code lensFacing}: back camera. */
    public static final int LENS_FACING_BACK = 1;
    /** {@code readoutDirection}: row 0 is read first. */
    public static final int READOUT_TOP_TO_BOTTOM = 0;
    /** {@code readoutDirection}: the last row is read first. */
    public static final int READOUT_BOTTOM_TO_TOP = 1;
    /** {@code rowInstant}: a row is taken at the start of its exposure. */
    public static final int ROW_INSTANT_EXPOSURE_START = 0;
    /** {@code rowInstant}: a row is taken at the middle of its exposure. */
    public static final int ROW_INSTANT_MID_EXPOSURE = 1;
    /** {@code patchAnchor}: a patch's rotation is taken at the centre of its band of rows. */
    public static final int PATCH_ANCHOR_CENTER = 0;
    /** {@code patchAnchor}: at the first row of its band (the authors' choice). */
    public static final int PATCH_ANCHOR_START = 1;
    /** {@code fieldMode}: rotations SLERPed between patch centres, per row. */
    public static final int FIELD_MODE_SLERP = 0;
    /** {@code fieldMode}: one homography per band of rows (the authors' field). */
    public static final int FIELD_MODE_BANDED = 1;
    /** {@code fieldMode}: an integrated rotation for every row. */
    public static final int FIELD_MODE_PER_ROW = 2;
    /** {@code integrator}: physically ordered product, rate linear between samples (default). */
    public static final int INTEGRATOR_EXACT_LINEAR = 0;
    /** {@code integrator}: physically ordered product, rate held until the next sample. */
    public static final int INTEGRATOR_EXACT_HOLD = 1;
    /** {@code integrator}: the authors' released integrator, for parity with their data. */
    public static final int INTEGRATOR_OFFICIAL = 2;
    /** {@code landingRow}: row y of one frame with row y of the other (the paper's field). */
    public static final int LANDING_ROW_SAME = 0;
    /** {@code landingRow}: the row where each pixel lands in the other frame, solved per pixel. */
    public static final int LANDING_ROW_SOLVED = 1;
        /** {@code gyroSensorType}: take {@code TYPE_GYROSCOPE} (4) events. */
    public static final int GYRO_CALIBRATED = 0;
    /** {@code gyroSensorType}: take {@code TYPE_GYROSCOPE_UNCALIBRATED} (16) events. */
    public static final int GYRO_UNCALIBRATED = 1;
    /** Field direction: frame a's pixels to where they are in frame b. */
    public static final int DIRECTION_FORWARD = 0;
    /** Field direction: frame b's pixels back to frame a. */
    public static final int DIRECTION_BACKWARD = 1;
    /** Field direction: the forward field negated (the authors' convention). */
    public static final int DIRECTION_NEGATED_FORWARD = 2;
    /** Warp border: pixels mapped outside the source take {@code borderValue}. */
    public static final int BORDER_CONSTANT = 0;
    /** Warp border: pixels mapped outside the source take the nearest edge pixel. */
    public static final int BORDER_REPLICATE = 1;

    static {
        System.loadLibrary("gyrofuse");
    }

    /** The native engine (a Rust {@code Box<Engine>}), 0 once closed. */
    private long handle;
    /** Patches per frame, fixed at creation: the homographies' length is 9 times this. */
    private final int patches;

    /**
     * A new engine for {@code config} (the values are copied). Allocates about 355 KiB once.
     *
     * @throws InvalidArgumentException {@link Result#NULL_POINTER} for a null config,
     *     {@link Result#BAD_CONFIG} for an invalid one
     */
    public GyroFuse(Config config) {
        if (config == null) {
            throw invalid(Result.NULL_POINTER, "config is null");
        }
        long[] scalars = config.packScalars();
        double[] reals = config.packReals();
        this.handle = nativeNew(scalars, reals);
        this.patches = config.patches;
    }

    /** The version of the native library, "MAJOR.MINOR.PATCH". */
    public static String version() {
        return nativeVersion();
    }

    /**
     * Sensor thread: queues one gyro sample, {@code timestampNs} (ns, CLOCK_BOOTTIME, the
     * {@code SensorEvent.timestamp}) with rates x, y, z (rad/s, device axes). Wait-free.
     *
     * @throws GyroRejectedException for a negative time, a non-finite or absurd rate, or a
     *     full queue (the sample is counted in {@link #stats()})
     */
    public void pushGyro(long timestampNs, float x, float y, float z) {
        nativePushOne(live(), timestampNs, x, y, z);
    }

    /**
     * Sensor thread: queues {@code timestampsNs.length} samples, sample i with rates
     * {@code ratesXyz[3i..3i+3]}. Every acceptable sample is queued, even when another is
     * refused; the exception names the first refused one.
     *
     * @throws InvalidArgumentException {@link Result#NULL_POINTER} for a null array,
     *     {@link Result#BAD_LENGTH} if {@code ratesXyz.length != 3 * timestampsNs.length}
     *     (then nothing is queued)
     * @throws GyroRejectedException as {@link #pushGyro(long, float, float, float)}
     */
    public void pushGyro(long[] timestampsNs, float[] ratesXyz) {
        nativePushMany(live(), timestampsNs, ratesXyz);
    }

    /**
     * Sensor thread: queues the gyroscope events among the back-to-back 104-byte
     * {@code ASensorEvent} records between {@code events}' position and limit (a direct
     * buffer; its position is not changed), taking events of the configured
     * {@code gyroSensorType} and skipping every other sensor type.
     *
     * @throws InvalidArgumentException {@link Result#NULL_POINTER}, {@link Result#BAD_LENGTH}
     *     (not direct, or the remaining bytes are not a multiple of 104: nothing queued)
     * @throws GyroRejectedException {@link Result#GYRO_BAD_EVENT} for a record whose version
     *     is not 104, or as {@link #pushGyro(long, float, float, float)}
     */
    public void pushSensorEvents(ByteBuffer events) {
        long h = live();
        if (events == null) {
            throw invalid(Result.NULL_POINTER, "events is null");
        }
        nativePushSensorEvents(h, events, events.position(), events.remaining());
    }

    /**
     * Camera thread: remembers frame {@code frameNumber}'s capture result:
     * {@code SENSOR_TIMESTAMP} (ns, start of exposure of the first row), exposure time and
     * rolling-shutter skew (ns; negative: the configured {@code readoutNs}). The last 64 frames
     * are kept.
     *
     * @throws FrameUnavailableException {@link Result#BAD_FRAME} for an impossible frame
     */
    public void pushFrame(long frameNumber, long timestampNs, long exposureNs, long rollingShutterSkewNs) {
        nativePushFrame(live(), frameNumber, timestampNs, exposureNs, rollingShutterSkewNs);
    }

    /**
     * The per-patch homographies of frame {@code frameA} → {@code frameB} (pixels of a to
     * pixels of b): 9 doubles per patch, top to bottom, row-major 3×3 with {@code H[2][2] = 1}.
     *
     * @throws FrameUnavailableException an unknown frame, a pair the gyro samples do not cover
     *     or that spans a gap
     */
    public double[] homographies(long frameA, long frameB) {
        long h = live();
        double[] out = new double[9 * patches];
        nativeHomographies(h, frameA, frameB, out);
        return out;
    }

    /**
     * The dense field of frame {@code frameA} → {@code frameB} at pyramid {@code level} (0 =
     * stream size, each level halves it) in {@code direction} ({@code DIRECTION_*}):
     * interleaved (u, v) float displacements, px of that level, written in place without
     * copying into {@code out} from its index 0 (whatever its position), {@code strideFloats}
     * floats per row. {@code out} must be a direct, writable buffer in native byte order (for
     * example {@code ByteBuffer.allocateDirect(4 * n).order(ByteOrder.nativeOrder()).asFloatBuffer()})
     * holding {@code strideFloats * height} floats. Untouched on error.
     *
     * @throws InvalidArgumentException null, non-direct, read-only, foreign-order or too small
     *     buffer, bad level, size, stride or direction
     * @throws FrameUnavailableException as {@link #homographies(long, long)}
     */
    public void field(long frameA, long frameB, int level, int direction, FloatBuffer out, int width, int height,
            int strideFloats) {
        long h = live();
        if (out != null && out.order() != ByteOrder.nativeOrder()) {
            throw invalid(Result.BAD_LENGTH, "out is not in native byte order");
        }
        checkWritable(out, "out");
        nativeField(h, frameA, frameB, level, direction, out, width, height, strideFloats);
    }

    /**
     * Warps 8-bit plane {@code src} (frame a, {@code channels} interleaved channels,
     * {@code strideBytes} per row, {@code width × height} = the level's size) into {@code dst}
     * (same layout) along the field of {@code frameA} → {@code frameB} at {@code level}, with
     * {@code border} ({@code BORDER_*}) and {@code borderValue} (0..=255) for outside pixels.
     * Both buffers are direct and used from index 0; {@code dst} is writable.
     *
     * @throws InvalidArgumentException null, non-direct, read-only or too small buffers, bad
     *     level, size, stride, channel count, border
     * @throws FrameUnavailableException as {@link #homographies(long, long)}
     */
    public void warp(long frameA, long frameB, int level, ByteBuffer src, ByteBuffer dst, int width, int height,
            int strideBytes, int channels, int border, int borderValue) {
        long h = live();
        checkWritable(dst, "dst");
        nativeWarp(h, frameA, frameB, level, src, dst, width, height, strideBytes, channels, border, borderValue);
    }

    /** The push and history counters, after moving the queued samples into the history. */
    public Stats stats() {
        long h = live();
        long[] v = new long[Stats.COUNT];
        nativeStats(h, v);
        return new Stats(v);
    }

    /** Frees the native engine. Idempotent; every other call after it throws {@link IllegalStateException}. */
    @Override
    public synchronized void close() {
        long h = handle;
        handle = 0;
        if (h != 0) {
            nativeFree(h);
        }
    }

    private long live() {
        long h = handle;
        if (h == 0) {
            throw new IllegalStateException("GyroFuse engine is closed");
        }
        return h;
    }

    /**
     * The exception of a check made on the Java side, worded as the native ones: the C message
     * of {@code result}, then {@code detail}.
     */
    static InvalidArgumentException invalid(Result result, String detail) {
        return new InvalidArgumentException(result.code(), nativeResultMessage(result.code()) + ": " + detail);
    }

    private static void checkWritable(Buffer b, String name) {
        if (b != null && b.isReadOnly()) {
            throw invalid(Result.BAD_LENGTH, name + " is a read-only buffer");
        }
    }

    // Native side: ffi/src/jni/mod.rs. Every method checks a 0 handle and throws through the
    // project's error policy (ffi/src/jni/policy.rs).

    private static native long nativeNew(long[] scalars, double[] reals);

    private static native void nativeFree(long handle);

    private static native String nativeVersion();

    private static native void nativePushOne(long handle, long timestampNs, float x, float y, float z);

    private static native void nativePushMany(long handle, long[] timestampsNs, float[] ratesXyz);

    private static native void nativePushSensorEvents(long handle, ByteBuffer events, int offset, int bytes);

    private static native void nativePushFrame(long handle, long frameNumber, long timestampNs, long exposureNs,
            long skewNs);

    private static native void nativeHomographies(long handle, long frameA, long frameB, double[] out);

    private static native void nativeField(long handle, long frameA, long frameB, int level, int direction,
            FloatBuffer out, int width, int height, int strideFloats);

    private static native void nativeWarp(long handle, long frameA, long frameB, int level, ByteBuffer src,
            ByteBuffer dst, int width, int height, int strideBytes, int channels, int border, int borderValue);

    private static native void nativeStats(long handle, long[] out);

    /** For the tests: the native message of result code {@code code}. */
    static native String nativeResultMessage(int code);

    /** For the tests: {@code gyrofuse_config_default()} packed as {@link Config#packScalars()}. */
    static native long[] nativeDefaultScalars();

    /** For the tests: {@code gyrofuse_config_default()} packed as {@link Config#packReals()}. */
    static native double[] nativeDefaultReals();
}
