package dev.gyrofuse;

/**
 * A gyro sample was refused (codes 2xx): negative time, non-finite or absurd rate, a bad sensor event record, or a full sensor queue. Every other sample of the same call was queued.
 */
public class GyroRejectedException extends GyroFuseException {
    private static final long serialVersionUID = 1L;

    /** Called by the native error policy (keep the (int, String) signature in sync with ffi/src/jni/policy.rs). */
    GyroRejectedException(int code, String message) {
        super(code, message);
    }

    /** An exception of {@code result}, with {@code message}. */
    public GyroRejectedException(Result result, String message) {
        super(result.code(), message);
    }
}
