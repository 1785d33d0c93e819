package dev.gyrofuse;

/**
 * A bug in gyrofuse (codes 9xx): a Rust panic caught at the JNI boundary (PANIC; the engine is still usable), or an unclassified failure, including a failed JNI call (INTERNAL).
 */
public class GyroFuseInternalException extends GyroFuseException {
    private static final long serialVersionUID = 1L;

    /** Called by the native error policy (keep the (int, String) signature in sync with ffi/src/jni/policy.rs). */
    GyroFuseInternalException(int code, String message) {
        super(code, message);
    }

    /** An exception of {@code result}, with {@code message}. */
    public GyroFuseInternalException(Result result, String message) {
        super(result.code(), message);
    }
}
