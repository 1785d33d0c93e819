package dev.gyrofuse;

/**
 * Every result code of the native library, with its stable number: 0 success, 1xx arguments,
 * 2xx gyro samples, 3xx frames and frame pairs, 4xx the network, 5xx gyro–camera sync, 9xx
 * internal. An error code reaches Java as a
 * {@link GyroFuseException} subclass chosen by its area.
 *
 * <p>Keep in sync with {@code ffi/src/result.rs} (the {@code gyrofuse_result} enum); the JVM
 * test checks that every code here has a native message and that no native code is missing.
 */
public enum Result {
    /** Success. */
    OK(0),
    /** A required argument (array, buffer, configuration) is null. */
    NULL_POINTER(100),
    /** A length is not a whole number of elements or records, or overflows. */
    BAD_LENGTH(101),
    /** The output buffer is too small for the result. */
    BUFFER_TOO_SMALL(102),
    /** The configuration is invalid (stream size, intrinsics, orientation, patches, ...). */
    BAD_CONFIG(103),
    /** The pyramid level is above 12 or leaves no pixel. */
    BAD_LEVEL(104),
    /** The width and height given are not the level's size. */
    SIZE_MISMATCH(105),
    /** The row stride is shorter than a row. */
    STRIDE_TOO_SMALL(106),
    /** The field direction is not one of {@code GyroFuse.DIRECTION_*}. */
    BAD_DIRECTION(107),
    /** An image plane's channel count is not 1..=4. */
    BAD_CHANNELS(108),
    /** The warp border mode is not one of {@code GyroFuse.BORDER_*}. */
    BAD_BORDER(109),
    /**
     * A buffer is unusable: not direct, read-only where it is written, not in native byte
     * order, misaligned for its elements, or overlapping another buffer of the same call.
     */
    BAD_BUFFER(110),
    /** The engine handle is not a live engine (freed already); a best-effort check. */
    BAD_HANDLE(111),
    /** A gyro sample has a negative timestamp. */
    GYRO_NEGATIVE_TIMESTAMP(200),
    /** A gyro sample has a NaN or infinite rate. */
    GYRO_NON_FINITE_RATE(201),
    /** A gyro sample's rate is beyond the configured {@code maxAbsRate}. */
    GYRO_ABSURD_RATE(202),
    /** A gyro sample is older than the newest held sample (found when the queue is drained). */
    GYRO_OUT_OF_ORDER(203),
    /** A gyro sample repeats a held time with other rates (found when the queue is drained). */
    GYRO_CONFLICTING_DUPLICATE(204),
    /** The sensor queue was full: the samples that did not fit were dropped and counted. */
    GYRO_QUEUE_FULL(205),
    /** A sensor event record's {@code version} field is not 104. */
    GYRO_BAD_EVENT(206),
    /**
     * Another thread was pushing gyro samples into this engine at the same moment: this push
     * queued nothing (one producer at a time; it may be retried).
     */
    GYRO_CONCURRENT_PRODUCER(207),
    /**
     * A gyro sample's time is more than 1 s after the newest sample queued or frame pushed
     * (for example {@code Long.MAX_VALUE}); after a clock jump, {@link GyroFuse#reset()}.
     */
    GYRO_IMPLAUSIBLE_TIME(208),
    /** A frame number of the pair is not among the last 64 frames pushed. */
    UNKNOWN_FRAME(300),
    /** The gyro samples held do not cover the pair's exposure window (yet, or any more). */
    NOT_COVERED(301),
    /** The gyro samples inside the pair's window have a gap above {@code maxGapNs}. */
    GAP(302),
    /** A frame's timestamp, exposure or skew is impossible, or overflows with the offsets. */
    BAD_FRAME(303),
    /** The model file could not be read (missing, unreadable, or a path that is not UTF-8). */
    MODEL_UNREADABLE(400),
    /**
     * The bytes are not a GyroFlow+ ONNX model of gyrofuse's contract: not ONNX, or inputs,
     * outputs, element types, shapes or {@code gyrofuse.*} metadata other than the runtime takes.
     */
    MODEL_INVALID(401),
    /** The model uses operators tract does not implement. */
    MODEL_UNSUPPORTED(402),
    /** tract could not analyse, type or optimise the model. */
    MODEL_LOAD_FAILED(403),
    /** tract failed while running the model. */
    MODEL_RUN_FAILED(404),
    /** The engine's {@code fieldMode} is not the gyro field mode the model was trained with. */
    MODEL_FIELD_MODE(405),
    /** The model's thread pool could not be started. */
    MODEL_THREADS(406),
    /** The native library was built without the {@code model} feature: no network. */
    MODEL_NOT_BUILT(407),
    /** The engine was made without sync (no {@code SyncConfig} given). */
    SYNC_NOT_ENABLED(500),
    /** The luma plane is larger than {@code SyncConfig}'s maximum plane size. */
    SYNC_PLANE_TOO_LARGE(501),
    /** The tracker cannot use the luma planes (empty, or too small for its pyramid and window). */
    SYNC_BAD_PLANE(502),
    /** The plane-to-stream scale is not finite and positive. */
    SYNC_BAD_SCALE(503),
    /** Frame b of the sync pair does not start after frame a. */
    SYNC_FRAMES_OUT_OF_ORDER(504),
    /** No match of the pair is finite and inside the frame: the pair is not held (harmless). */
    SYNC_NO_USABLE_MATCHES(505),
    /** The frames declare no rolling-shutter skew and no readout to start from is configured. */
    SYNC_NO_READOUT(506),
    /** Sync refused: fewer usable frame pairs (covered by the gyro history) than needed. */
    SYNC_TOO_FEW_PAIRS(507),
    /** Sync refused: fewer usable point matches than needed. */
    SYNC_TOO_FEW_POINTS(508),
    /** Sync refused: the motion does not tell the offset (a still or steadily turning camera). */
    SYNC_MOTION_TOO_WEAK(509),
    /** Sync refused: the best offset is at the edge of the search range. */
    SYNC_AT_SEARCH_EDGE(510),
    /** Sync refused: the readout went to a bound of its allowed interval. */
    SYNC_READOUT_AT_BOUND(511),
    /** Sync refused: the pairs disagree, the offset's deviation is above the maximum. */
    SYNC_UNCERTAIN(512),
    /** Sync refused: too many gyro samples in a pair's search window. */
    SYNC_GYRO_TOO_DENSE(513),
    /** The estimate given to {@code GyroFuse.syncApply} is impossible, or a held frame would be. */
    SYNC_BAD_ESTIMATE(514),
    /** A bug in gyrofuse was caught (a Rust panic); the engine is still usable. */
    PANIC(900),
    /** An error gyrofuse does not know how to classify (a bug), or a failed JNI call. */
    INTERNAL(901),
    /** An allocation failed (nothing was changed). */
    OUT_OF_MEMORY(902);

    private final int code;

    Result(int code) {
        this.code = code;
    }

    /** The stable number of this code, as the C API returns it. */
    public int code() {
        return code;
    }

    /**
     * The result with number {@code code}.
     *
     * @throws IllegalArgumentException if no result has that number
     */
    public static Result of(int code) {
        for (Result r : values()) {
            if (r.code == code) {
                return r;
            }
        }
        throw new IllegalArgumentException("no gyrofuse result has code " + code);
    }
}
