package dev.gyrofuse;

/**
 * A frame or frame pair cannot be used (codes 3xx): an unknown frame number, gyro samples that do not cover the pair or have a gap inside it, or an impossible frame.
 */
public class FrameUnavailableException extends GyroFuseException {
    private static final long serialVersionUID = 1L;

    /** Called by the native error policy (keep the (int, String) signature in sync with ffi/src/jni/policy.rs). */
    FrameUnavailableException(int code, String message) {
        super(code, message);
    }

    /** An exception of {@code result}, with {@code message}. */
    public FrameUnavailableException(Result result, String message) {
        super(result.code(), message);
    }
}
