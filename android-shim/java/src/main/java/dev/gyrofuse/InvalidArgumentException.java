package dev.gyrofuse;

/**
 * An argument is invalid (codes 1xx): a null argument (NULL_POINTER), a bad length
 * (BAD_LENGTH), a buffer that is not direct, is read-only, in foreign byte order, misaligned or
 * overlapping the other buffer of the call (BAD_BUFFER), too small (BUFFER_TOO_SMALL), a bad
 * configuration, level, size, stride, direction, channel count or border.
 */
public class InvalidArgumentException extends GyroFuseException {
    private static final long serialVersionUID = 1L;

    /** Called by the native error policy (keep the (int, String) signature in sync with ffi/src/jni/policy.rs). */
    InvalidArgumentException(int code, String message) {
        super(code, message);
    }

    /** An exception of {@code result}, with {@code message}. */
    public InvalidArgumentException(Result result, String message) {
        super(result.code(), message);
    }
}
