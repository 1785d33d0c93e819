package dev.gyrofuse;

/**
 * A sync call refused (codes 5xx): the estimator's refusals, whose {@link #reason()} names
 * why no estimate was given ({@link Result#SYNC_TOO_FEW_PAIRS}, {@link Result#SYNC_TOO_FEW_POINTS},
 * {@link Result#SYNC_MOTION_TOO_WEAK}, {@link Result#SYNC_AT_SEARCH_EDGE},
 * {@link Result#SYNC_READOUT_AT_BOUND}, {@link Result#SYNC_UNCERTAIN},
 * {@link Result#SYNC_GYRO_TOO_DENSE}, {@link Result#SYNC_NO_READOUT}), and the sync inputs
 * refused ({@link Result#SYNC_NOT_ENABLED}, {@link Result#SYNC_PLANE_TOO_LARGE},
 * {@link Result#SYNC_BAD_PLANE}, {@link Result#SYNC_BAD_SCALE},
 * {@link Result#SYNC_FRAMES_OUT_OF_ORDER}, {@link Result#SYNC_NO_USABLE_MATCHES},
 * {@link Result#SYNC_BAD_ESTIMATE}). Nothing changed when it is thrown.
 */
public class SyncRefusedException extends GyroFuseException {
    private static final long serialVersionUID = 1L;

    /** Called by the native error policy (keep the (int, String) signature in sync with ffi/src/jni/policy.rs). */
    SyncRefusedException(int code, String message) {
        super(code, message);
    }

    /** An exception of {@code result}, with {@code message}. */
    public SyncRefusedException(Result result, String message) {
        super(result.code(), message);
    }

    /** Why: the result code (the same as {@link #result()}). */
    public Result reason() {
        return result();
    }
}
