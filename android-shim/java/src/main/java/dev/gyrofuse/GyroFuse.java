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
 * allocation) and are meant for one producer thread at a time, typically the sensor thread: a
 * push from a second thread while one is in progress queues nothing and throws
 * {@link GyroRejectedException} with {@link Result#GYRO_CONCURRENT_PRODUCER} (it never corrupts
 * or hangs the engine). Every other call may come from any thread, the sync calls
 * ({@link #syncAddLuma}, {@link #syncEstimate()}, ...) included: they take the engine's lock, never the
 * pushes' path. {@link #close()} may be called from any
 * thread, also while other threads are inside calls on the same engine: it refuses new calls,
 * waits for the calls in flight to return, then frees the native engine, so a push racing a
 * close never touches freed memory. Each call passes a lock-free guard (an atomic increment
 * and decrement of a counter and a volatile read), so the push path stays wait-free while the
 * engine is open.
 *
 * <p>Errors: every failure is an unchecked {@link GyroFuseException} subclass carrying the
 * native {@link Result} code and message: {@link InvalidArgumentException} for 1xx codes (a null
 * array, buffer or configuration is {@link Result#NULL_POINTER}; a buffer that is not direct, is
 * read-only where written, is not in native byte order, is misaligned or overlaps the other
 * buffer of the call is {@link Result#BAD_BUFFER}; a capacity too small is
 * {@link Result#BUFFER_TOO_SMALL}),
 * {@link GyroRejectedException} for 2xx, {@link FrameUnavailableException} for 3xx,
 * {@link SyncRefusedException} for 5xx (sync), {@link GyroFuseInternalException} for 9xx (a caught Rust panic is {@link Result#PANIC}, a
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
    /** {@code historyCapacity}: 2048 gyro samples (2 s at 1 kHz). */
    public static final int HISTORY_2048 = 2048;
    /** {@code historyCapacity}: 8192 gyro samples (8 s at 1 kHz), the default. */
    public static final int HISTORY_8192 = 8192;
    /** {@code historyCapacity}: 16384 gyro samples (16 s at 1 kHz). */
    public static final int HISTORY_16384 = 16384;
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

    /** The native engine (a Rust {@code Box<Engine>}) behind its in-flight guard. */
    private final NativeHandle engine;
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
        this.engine = new NativeHandle(nativeNew(scalars, reals), "GyroFuse engine") {
            @Override
            void free(long handle) {
                nativeFree(handle);
            }
        };
        this.patches = config.patches;
    }

    /**
     * A new engine for {@code config} with on-line gyro–camera sync set up by {@code sync} (the
     * values are copied): allocates the engine (about 355 KiB) and the estimator, the tracker's
     * workspace for the largest plane, a match buffer and a copy of the gyro history (about 1.9 MiB
     * at 400 × 300 and the default history) once; no
     * sync call allocates after.
     *
     * @throws InvalidArgumentException {@link Result#NULL_POINTER} for a null config,
     *     {@link Result#BAD_CONFIG} for an invalid one
     */
    public GyroFuse(Config config, SyncConfig sync) {
        if (config == null || sync == null) {
            throw invalid(Result.NULL_POINTER, config == null ? "config is null" : "sync is null");
        }
        long[] scalars = config.packScalars();
        double[] reals = config.packReals();
        this.engine = new NativeHandle(nativeNewWithSync(scalars, reals, sync.packScalars(), sync.packReals()),
                "GyroFuse engine") {
            @Override
            void free(long handle) {
                nativeFree(handle);
            }
        };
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
     * @throws GyroRejectedException for a negative time, a non-finite or absurd rate, a time
     *     more than 1 s after the newest sample or frame ({@link Result#GYRO_IMPLAUSIBLE_TIME}),
     *     or a full queue (the sample is counted in {@link #stats()}); and
     *     {@link Result#GYRO_CONCURRENT_PRODUCER} when another thread is pushing into this engine
     *     at the same moment (nothing is queued then; one producer thread at a time)
     */
    public void pushGyro(long timestampNs, float x, float y, float z) {
        long h = enter();
        try {
            nativePushOne(h, timestampNs, x, y, z);
        } finally {
            exit();
        }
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
        long h = enter();
        try {
            nativePushMany(h, timestampsNs, ratesXyz);
        } finally {
            exit();
        }
    }

    /**
     * Sensor thread: queues the gyroscope events among the back-to-back 104-byte
     * {@code ASensorEvent} records between {@code events}' position and limit (a direct
     * buffer; its position is not changed), taking events of the configured
     * {@code gyroSensorType} and skipping every other sensor type.
     *
     * @throws InvalidArgumentException {@link Result#NULL_POINTER}, {@link Result#BAD_BUFFER}
     *     (not direct), {@link Result#BAD_LENGTH} (the remaining bytes are not a multiple of
     *     104); nothing is queued then
     * @throws GyroRejectedException {@link Result#GYRO_BAD_EVENT} for a record whose version
     *     is not 104, or as {@link #pushGyro(long, float, float, float)}
     */
    public void pushSensorEvents(ByteBuffer events) {
        long h = enter();
        try {
            if (events == null) {
                throw invalid(Result.NULL_POINTER, "events is null");
            }
            nativePushSensorEvents(h, events, events.position(), events.remaining());
        } finally {
            exit();
        }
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
        long h = enter();
        try {
            nativePushFrame(h, frameNumber, timestampNs, exposureNs, rollingShutterSkewNs);
        } finally {
            exit();
        }
    }

    /**
     * The per-patch homographies of frame {@code frameA} → {@code frameB} (pixels of a to
     * pixels of b): 9 doubles per patch, top to bottom, row-major 3×3 with {@code H[2][2] = 1}.
     *
     * @throws FrameUnavailableException an unknown frame, a pair the gyro samples do not cover
     *     or that spans a gap
     */
    public double[] homographies(long frameA, long frameB) {
        long h = enter();
        try {
            double[] out = new double[9 * patches];
            nativeHomographies(h, frameA, frameB, out);
            return out;
        } finally {
            exit();
        }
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
     * @throws InvalidArgumentException {@link Result#NULL_POINTER} (null buffer),
     *     {@link Result#BAD_BUFFER} (non-direct, read-only, foreign-order or misaligned buffer),
     *     {@link Result#BUFFER_TOO_SMALL}, bad level, size, stride or direction
     * @throws FrameUnavailableException as {@link #homographies(long, long)}
     */
    public void field(long frameA, long frameB, int level, int direction, FloatBuffer out, int width, int height,
            int strideFloats) {
        long h = enter();
        try {
            checkNativeOrder(out, "out");
            checkWritable(out, "out");
            nativeField(h, frameA, frameB, level, direction, out, width, height, strideFloats);
        } finally {
            exit();
        }
    }

    /**
     * Warps 8-bit plane {@code src} (frame a, {@code channels} interleaved channels,
     * {@code srcStrideBytes} per row, {@code width × height} = the level's size) into
     * {@code dst} (same size and channels, {@code dstStrideBytes} per row) along the field of
     * {@code frameA} → {@code frameB} at {@code level}: output pixel p samples {@code src}
     * bilinearly where the field maps p, rounded to nearest; a tap outside {@code src} reads
     * {@code borderValue} (0..=255, {@link #BORDER_CONSTANT}) or the nearest edge pixel
     * ({@link #BORDER_REPLICATE}). Both buffers are direct, used from index 0 (whatever their
     * position) and must not overlap; {@code dst} is writable and untouched on error. As C's
     * {@code gyrofuse_engine_warp_u8}.
     *
     * @throws InvalidArgumentException {@link Result#NULL_POINTER} (null buffer),
     *     {@link Result#BAD_BUFFER} (non-direct buffer, read-only {@code dst}, overlapping
     *     buffers), {@link Result#BUFFER_TOO_SMALL}, bad level, size, stride, channel count,
     *     border or border value
     * @throws FrameUnavailableException as {@link #homographies(long, long)}
     */
    public void warp(long frameA, long frameB, int level, ByteBuffer src, int srcStrideBytes, ByteBuffer dst,
            int dstStrideBytes, int width, int height, int channels, int border, int borderValue) {
        long h = enter();
        try {
            checkWritable(dst, "dst");
            nativeWarp(h, frameA, frameB, level, src, srcStrideBytes, dst, dstStrideBytes, width, height, channels,
                    border, borderValue);
        } finally {
            exit();
        }
    }

    /**
     * {@link #warp(long, long, int, ByteBuffer, int, ByteBuffer, int, int, int, int, int, int)}
     * with the same stride, {@code strideBytes}, for {@code src} and {@code dst}.
     */
    public void warp(long frameA, long frameB, int level, ByteBuffer src, ByteBuffer dst, int width, int height,
            int strideBytes, int channels, int border, int borderValue) {
        warp(frameA, frameB, level, src, strideBytes, dst, strideBytes, width, height, channels, border, borderValue);
    }

    /**
     * As {@link #warp(long, long, int, ByteBuffer, int, ByteBuffer, int, int, int, int, int, int)}
     * for float planes: strides count floats, values are not rounded, {@code borderValue} is any
     * float. Both buffers are direct and in native byte order (for example
     * {@code ByteBuffer.allocateDirect(4 * n).order(ByteOrder.nativeOrder()).asFloatBuffer()}).
     * As C's {@code gyrofuse_engine_warp_f32}.
     *
     * @throws InvalidArgumentException {@link Result#NULL_POINTER} (null buffer),
     *     {@link Result#BAD_BUFFER} (non-direct, foreign-order or misaligned buffer, read-only
     *     {@code dst}, overlapping buffers), {@link Result#BUFFER_TOO_SMALL}, bad level, size,
     *     stride, channel count or border
     * @throws FrameUnavailableException as {@link #homographies(long, long)}
     */
    public void warpFloat(long frameA, long frameB, int level, FloatBuffer src, int srcStrideFloats, FloatBuffer dst,
            int dstStrideFloats, int width, int height, int channels, int border, float borderValue) {
        long h = enter();
        try {
            checkNativeOrder(src, "src");
            checkNativeOrder(dst, "dst");
            checkWritable(dst, "dst");
            nativeWarpFloat(h, frameA, frameB, level, src, srcStrideFloats, dst, dstStrideFloats, width, height,
                    channels, border, borderValue);
        } finally {
            exit();
        }
    }

    /**
     * Starts over, for example after the gyro clock jumped: forgets the queued and held gyro
     * samples, the frames and the plausibility window's references; the counters stay. Any
     * thread; a push racing it may land on either side.
     */
    public void reset() {
        long h = enter();
        try {
            nativeReset(h);
        } finally {
            exit();
        }
    }

    /** The push and history counters, after moving the queued samples into the history. */
    public Stats stats() {
        long h = enter();
        try {
            long[] v = new long[Stats.COUNT];
            nativeStats(h, v);
            return new Stats(v);
        } finally {
            exit();
        }
    }

    /**
     * The whole pipeline on frames {@code frameA} → {@code frameB} of this engine: the forward
     * gyro field at the stream size (as {@link #field} at level 0), then {@code model} on the
     * two frames' RGB8 images ({@code width × height} = the stream size, rows
     * {@code strideBytes} apart, direct buffers used from index 0), writing the fused flow and,
     * where not null, the fusion map, the homography field and the homography, as
     * {@link FlowModel#run}. This engine's {@code fieldMode} must be the model's
     * ({@link FlowModel#fieldMode()}). The engine is locked only while the gyro field is
     * computed: the sensor thread's pushes are never blocked by the network. Allocates native
     * memory; takes as long as the network (tens to hundreds of ms).
     *
     * @throws ModelException {@link Result#MODEL_FIELD_MODE}, {@link Result#MODEL_RUN_FAILED}
     * @throws FrameUnavailableException as {@link #homographies(long, long)}
     * @throws InvalidArgumentException as {@link FlowModel#run}; a size other than the stream's
     *     is {@link Result#SIZE_MISMATCH}
     * @throws IllegalStateException this engine or the model is closed
     */
    public void fusedFlow(FlowModel model, long frameA, long frameB, ByteBuffer imageA, ByteBuffer imageB, int width,
            int height, int strideBytes, FloatBuffer flowOut, FloatBuffer fusionMapOut,
            FloatBuffer homographyFieldOut, double[] homographyOut) {
        if (model == null) {
            throw invalid(Result.NULL_POINTER, "model is null");
        }
        FlowModel.checkOutputs(flowOut, fusionMapOut, homographyFieldOut);
        long h = enter();
        try {
            long m = model.enter();
            try {
                nativeFusedFlow(h, m, frameA, frameB, imageA, imageB, width, height, strideBytes, flowOut, fusionMapOut,
                        homographyFieldOut, homographyOut);
            } finally {
                model.exit();
            }
        } finally {
            exit();
        }
    }

    /**
     * Compute side: tracks the 8-bit luma plane {@code a} of frame {@code frameA} into the plane
     * {@code b} of frame {@code frameB} (Shi–Tomasi corners, pyramidal Lucas–Kanade, a
     * forward-backward check) and adds the pair to the sync estimator. Both frames must be among
     * the last 64 pushed; each plane is {@code width × height} bytes, rows {@code strideBytes}
     * apart, from the start of a direct buffer (its position is ignored, as the warps'), covering
     * the whole stream; {@code scale} is stream px per plane px (2 for a half-size plane). The
     * estimator keeps the last 64 pairs: feed consecutive pairs.
     *
     * @throws InvalidArgumentException {@link Result#NULL_POINTER}, {@link Result#BAD_BUFFER}
     *     (not direct), {@link Result#BAD_LENGTH} (a buffer too short),
     *     {@link Result#STRIDE_TOO_SMALL}
     * @throws FrameUnavailableException {@link Result#UNKNOWN_FRAME}, {@link Result#BAD_FRAME}
     * @throws SyncRefusedException {@link Result#SYNC_NOT_ENABLED}, {@link Result#SYNC_PLANE_TOO_LARGE},
     *     {@link Result#SYNC_BAD_PLANE}, {@link Result#SYNC_BAD_SCALE},
     *     {@link Result#SYNC_FRAMES_OUT_OF_ORDER}, {@link Result#SYNC_NO_USABLE_MATCHES} (the
     *     tracker found nothing: harmless, the pair is not held)
     */
    public void syncAddLuma(long frameA, long frameB, ByteBuffer a, ByteBuffer b, int width, int height,
            int strideBytes, float scale) {
        long h = enter();
        try {
            nativeSyncAddLuma(h, frameA, frameB, a, b, width, height, strideBytes, scale);
        } finally {
            exit();
        }
    }

    /**
     * Compute side: adds frames {@code frameA} → {@code frameB} with {@code count} point matches
     * (stream px, for example an ISP's motion vectors), {@code {ax, ay, bx, by}} per match from
     * the start of a direct {@code FloatBuffer} in native byte order; at most 4096.
     *
     * @throws InvalidArgumentException {@link Result#NULL_POINTER}, {@link Result#BAD_BUFFER},
     *     {@link Result#BAD_LENGTH} (the buffer holds fewer, or more than 4096 matches)
     * @throws FrameUnavailableException as {@link #syncAddLuma}
     * @throws SyncRefusedException as {@link #syncAddLuma}
     */
    public void syncAddMatches(long frameA, long frameB, FloatBuffer matches, int count) {
        long h = enter();
        try {
            checkNativeOrder(matches, "matches");
            nativeSyncAddMatches(h, frameA, frameB, matches, count);
        } finally {
            exit();
        }
    }

    /**
     * Compute side: the gyro time offset and readout that best explain the held pairs under the
     * engine's gyro history and camera, searched around the offset in use. Costs
     * O(pairs · points · (grid points + iterations · (pairs + 1))): 0.79 s for 51 pairs on one
     * x86 core, more on a phone; call it every N frames (say once a second) on a worker thread,
     * not per frame. It runs on a copy of the gyro history, so the per-frame calls on other
     * threads are not held up. Allocates nothing native.
     *
     * @throws SyncRefusedException naming the reason ({@link SyncRefusedException#reason()}):
     *     {@link Result#SYNC_TOO_FEW_PAIRS}, {@link Result#SYNC_TOO_FEW_POINTS},
     *     {@link Result#SYNC_MOTION_TOO_WEAK}, {@link Result#SYNC_AT_SEARCH_EDGE},
     *     {@link Result#SYNC_READOUT_AT_BOUND}, {@link Result#SYNC_UNCERTAIN},
     *     {@link Result#SYNC_GYRO_TOO_DENSE}, {@link Result#SYNC_NO_READOUT}, or
     *     {@link Result#SYNC_NOT_ENABLED}
     */
    public SyncEstimate syncEstimate() {
        long h = enter();
        try {
            long[] ints = new long[5];
            double[] reals = new double[5];
            nativeSyncEstimate(h, ints, reals);
            return SyncEstimate.of(ints, reals);
        } finally {
            exit();
        }
    }

    /**
     * Compute side: from now on the camera's time base has {@code e}'s offset and every frame
     * the engine uses (held or pushed later) has its readout as skew, for fields,
     * homographies, warps and later sync pairs. Reads only the offset and the readout; needs no
     * sync (a stored calibration may be applied to any engine).
     *
     * @throws InvalidArgumentException {@link Result#NULL_POINTER} for a null estimate
     * @throws SyncRefusedException {@link Result#SYNC_BAD_ESTIMATE}: an impossible offset or
     *     readout, or a held frame it makes impossible; nothing changes
     */
    public void syncApply(SyncEstimate e) {
        long h = enter();
        try {
            if (e == null) {
                throw invalid(Result.NULL_POINTER, "the estimate is null");
            }
            nativeSyncApply(h, e.gyroTimeOffsetNs, e.readoutNs);
        } finally {
            exit();
        }
    }

    /**
     * Compute side: starts sync over: forgets the held pairs and any applied estimate (back to
     * the configured offset and each frame's own skew). {@link #reset()} forgets the pairs too
     * but keeps an applied estimate.
     */
    public void syncReset() {
        long h = enter();
        try {
            nativeSyncReset(h);
        } finally {
            exit();
        }
    }

    /**
     * Frees the native engine. May be called from any thread, also while other threads are
     * inside calls on this engine: from now on every call throws {@link IllegalStateException};
     * the calls already in flight are waited for (they are short: no call blocks on anything
     * but the engine's own lock), then the engine is freed, once. Idempotent; a second close
     * racing the first may return before the first has freed the engine.
     */
    @Override
    public void close() {
        engine.close();
    }

    /** Enters a native call: the handle, or {@link IllegalStateException} once closed. Pair with {@link #exit()}. */
    private long enter() {
        return engine.enter();
    }

    /** Leaves a native call entered with {@link #enter()} (in a {@code finally}). */
    private void exit() {
        engine.exit();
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
            throw invalid(Result.BAD_BUFFER, name + " is a read-only buffer");
        }
    }

    private static void checkNativeOrder(FloatBuffer b, String name) {
        if (b != null && b.order() != ByteOrder.nativeOrder()) {
            throw invalid(Result.BAD_BUFFER, name + " is not in native byte order");
        }
    }

    // Native side: ffi/src/jni/mod.rs. Every method checks a 0 handle and throws through the
    // project's error policy (ffi/src/jni/policy.rs). Each call with a handle runs between
    // enter() and exit(), so that close() can wait for it.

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
            int srcStrideBytes, ByteBuffer dst, int dstStrideBytes, int width, int height, int channels, int border,
            int borderValue);

    private static native void nativeWarpFloat(long handle, long frameA, long frameB, int level, FloatBuffer src,
            int srcStrideFloats, FloatBuffer dst, int dstStrideFloats, int width, int height, int channels,
            int border, float borderValue);

    private static native void nativeStats(long handle, long[] out);

    private static native void nativeReset(long handle);

    private static native void nativeFusedFlow(long engine, long model, long frameA, long frameB, ByteBuffer imageA,
            ByteBuffer imageB, int width, int height, int strideBytes, FloatBuffer flowOut, FloatBuffer fusionMapOut,
            FloatBuffer homographyFieldOut, double[] homographyOut);

    private static native long nativeNewWithSync(long[] scalars, double[] reals, long[] syncScalars,
            double[] syncReals);

    private static native void nativeSyncAddLuma(long handle, long frameA, long frameB, ByteBuffer a, ByteBuffer b,
            int width, int height, int strideBytes, float scale);

    private static native void nativeSyncAddMatches(long handle, long frameA, long frameB, FloatBuffer matches,
            int count);

    private static native void nativeSyncEstimate(long handle, long[] ints, double[] reals);

    private static native void nativeSyncApply(long handle, long offsetNs, long readoutNs);

    private static native void nativeSyncReset(long handle);

    /** For {@link SyncConfig#defaults()}: {@code gyrofuse_sync_config_default()} packed as {@link SyncConfig#packScalars()}. */
    static native long[] nativeDefaultSyncScalars();

    /** For {@link SyncConfig#defaults()}: {@code gyrofuse_sync_config_default()} packed as {@link SyncConfig#packReals()}. */
    static native double[] nativeDefaultSyncReals();

    /** For the tests: the native message of result code {@code code}. */
    static native String nativeResultMessage(int code);

    /** For the tests: {@code gyrofuse_config_default()} packed as {@link Config#packScalars()}. */
    static native long[] nativeDefaultScalars();

    /** For the tests: {@code gyrofuse_config_default()} packed as {@link Config#packReals()}. */
    static native double[] nativeDefaultReals();
}
