package dev.gyrofuse;

import java.nio.ByteBuffer;
import java.nio.ByteOrder;
import java.nio.FloatBuffer;

/**
 * The GyroFlow+ network: an ONNX model of gyrofuse's contract (the shipped
 * {@code gyroflow-mobile-int8.onnx}, say), loaded once by tract inside {@code libgyrofuse} and
 * run on many frame pairs: two RGB frames and the gyro field in; the fused optical flow, the
 * fusion map, the homography field and a 3×3 homography out, at the frame size. Run it on
 * frames of a {@link GyroFuse} engine with
 * {@link GyroFuse#fusedFlow(FlowModel, long, long, ByteBuffer, ByteBuffer, int, int, int, FloatBuffer, FloatBuffer, FloatBuffer, double[])},
 * or on a gyro field of your own with {@link #run}.
 *
 * <p>Frames are interleaved 8-bit RGB (R, G, B per pixel; an Android {@code RGB_888} or a
 * {@code YUV_420_888} frame converted to it) in direct {@code ByteBuffer}s, any size (the
 * network resizes them to its own input). Flow-sized buffers are direct {@code FloatBuffer}s in
 * native byte order (for example
 * {@code ByteBuffer.allocateDirect(4 * n).order(ByteOrder.nativeOrder()).asFloatBuffer()}),
 * read and written in place from index 0 whatever their position.
 *
 * <p>Unlike the engine, loading and running allocate native memory (tract); a run takes tens
 * to hundreds of milliseconds, so call it off the camera and sensor threads. Runs may come from
 * several threads at once. {@link #close()} may be called from any thread: it refuses new
 * calls, waits for the runs in flight, then frees the model.
 *
 * <p>Errors: {@link ModelException} (4xx: unreadable file, not a model of the contract, an
 * operator tract lacks, a failed run, a field mode other than the engine's, a library built
 * without the {@code model} feature), {@link InvalidArgumentException} (null, non-direct,
 * read-only, foreign-order, misaligned, overlapping or too small buffers; bad sizes), and as
 * {@link GyroFuse} otherwise. Output buffers are untouched unless the call succeeded.
 */
public final class FlowModel implements AutoCloseable {
    /** {@link #precision()}: float32 weights. */
    public static final int PRECISION_F32 = 0;
    /** {@link #precision()}: int8 (quantised) weights; inputs and outputs stay float. */
    public static final int PRECISION_INT8 = 1;

    static {
        // The natives live in libgyrofuse, which GyroFuse's static initializer loads.
        GyroFuse.version();
    }

    /** The native model (a Rust {@code Box<Network>}) behind its in-flight guard. */
    private final NativeHandle model;
    /** {@code nativeInfo}: input width, input height, precision, field mode, threads. */
    private final int[] info = new int[5];

    private FlowModel(long handle) {
        this.model = new NativeHandle(handle, "FlowModel") {
            @Override
            void free(long h) {
                nativeFree(h);
            }
        };
        long h = model.enter();
        try {
            nativeInfo(h, info);
        } finally {
            model.exit();
        }
    }

    /**
     * Loads the model file at {@code path} and prepares it (hundreds of ms). {@code threads}: 1
     * runs every inference on the calling thread, more start a private pool of that many
     * threads, 0 takes the machine's parallelism.
     *
     * @throws ModelException {@link Result#MODEL_UNREADABLE}, {@link Result#MODEL_INVALID},
     *     {@link Result#MODEL_UNSUPPORTED}, {@link Result#MODEL_LOAD_FAILED},
     *     {@link Result#MODEL_THREADS}, {@link Result#MODEL_NOT_BUILT}
     * @throws InvalidArgumentException a null path, negative threads
     */
    public static FlowModel load(String path, int threads) {
        return new FlowModel(nativeLoadPath(path, threads));
    }

    /**
     * Loads a model from its ONNX bytes (an app's asset read into an array), as
     * {@link #load(String, int)}. The array is copied; it may be reused after the call.
     */
    public static FlowModel load(byte[] onnx, int threads) {
        return new FlowModel(nativeLoadArray(onnx, threads));
    }

    /**
     * Loads a model from the {@code remaining()} bytes of a direct {@code ByteBuffer} from its
     * position (a memory-mapped asset, say), read in place, as {@link #load(String, int)}.
     */
    public static FlowModel load(ByteBuffer onnx, int threads) {
        if (onnx == null) {
            throw GyroFuse.invalid(Result.NULL_POINTER, "onnx is null");
        }
        return new FlowModel(nativeLoadBuffer(onnx, onnx.position(), onnx.remaining(), threads));
    }

    /** The network's input width, px (frames of any size are resized to it). */
    public int inputWidth() {
        return info[0];
    }

    /** The network's input height, px. */
    public int inputHeight() {
        return info[1];
    }

    /** {@link #PRECISION_F32} or {@link #PRECISION_INT8}. */
    public int precision() {
        return info[2];
    }

    /**
     * The gyro field mode the network was trained with ({@code GyroFuse.FIELD_MODE_*}): the
     * {@link Config#fieldMode} of an engine feeding it.
     */
    public int fieldMode() {
        return info[3];
    }

    /** Threads the model runs on. */
    public int threads() {
        return info[4];
    }

    /**
     * Runs the network on frames a → b ({@code width × height} interleaved RGB8 pixels, rows
     * {@code strideBytes} apart, direct buffers used from index 0) with {@code gyroField}, the
     * forward gyro field a → b at the frame size (interleaved (u, v) floats, px, for example
     * {@link GyroFuse#field} at level 0, direction forward, with this model's field mode). Writes
     * at the frame size, tightly packed: the fused flow into {@code flowOut}
     * ({@code 2 * width * height} floats), and where not null the fusion map
     * ({@code width * height} floats in [0, 1]), the homography field (as the flow) and the
     * fitted 3×3 homography (a {@code double[9]}, row-major, {@code h33 = 1}; NaN where the
     * field is degenerate).
     *
     * @throws ModelException {@link Result#MODEL_RUN_FAILED}
     * @throws InvalidArgumentException null, non-direct, read-only, foreign-order, misaligned,
     *     overlapping or too small buffers, bad sizes or stride
     */
    public void run(ByteBuffer frameA, ByteBuffer frameB, int width, int height, int strideBytes,
            FloatBuffer gyroField, FloatBuffer flowOut, FloatBuffer fusionMapOut, FloatBuffer homographyFieldOut,
            double[] homographyOut) {
        checkOutputs(flowOut, fusionMapOut, homographyFieldOut);
        if (gyroField != null && gyroField.order() != ByteOrder.nativeOrder()) {
            throw GyroFuse.invalid(Result.BAD_BUFFER, "gyroField is not in native byte order");
        }
        long h = model.enter();
        try {
            nativeRun(h, frameA, frameB, width, height, strideBytes, gyroField, flowOut, fusionMapOut,
                    homographyFieldOut, homographyOut);
        } finally {
            model.exit();
        }
    }

    /**
     * Frees the native model. May be called from any thread, also while runs are in flight:
     * from now on every call throws {@link IllegalStateException}; the runs in flight are waited
     * for, then the model is freed, once. Idempotent.
     */
    @Override
    public void close() {
        model.close();
    }

    /** For {@link GyroFuse#fusedFlow}: enters a call on this model (pair with {@link #exit()}). */
    long enter() {
        return model.enter();
    }

    /** Leaves a call entered with {@link #enter()}. */
    void exit() {
        model.exit();
    }

    /** The Java-side checks of the output buffers: read-only or foreign byte order. */
    static void checkOutputs(FloatBuffer flow, FloatBuffer fusionMap, FloatBuffer homographyField) {
        FloatBuffer[] buffers = {flow, fusionMap, homographyField};
        String[] names = {"flowOut", "fusionMapOut", "homographyFieldOut"};
        for (int i = 0; i < buffers.length; i++) {
            FloatBuffer b = buffers[i];
            if (b != null && b.isReadOnly()) {
                throw GyroFuse.invalid(Result.BAD_BUFFER, names[i] + " is a read-only buffer");
            }
            if (b != null && b.order() != ByteOrder.nativeOrder()) {
                throw GyroFuse.invalid(Result.BAD_BUFFER, names[i] + " is not in native byte order");
            }
        }
    }

    // Native side: ffi/src/jni/model.rs, through the project's error policy.

    private static native long nativeLoadPath(String path, int threads);

    private static native long nativeLoadArray(byte[] onnx, int threads);

    private static native long nativeLoadBuffer(ByteBuffer onnx, int offset, int length, int threads);

    private static native void nativeFree(long handle);

    private static native void nativeInfo(long handle, int[] out);

    private static native void nativeRun(long handle, ByteBuffer frameA, ByteBuffer frameB, int width, int height,
            int strideBytes, FloatBuffer gyroField, FloatBuffer flowOut, FloatBuffer fusionMapOut,
            FloatBuffer homographyFieldOut, double[] homographyOut);
}
