package dev.gyrofuse;

/**
 * An error of the native library: a {@link Result} code other than {@link Result#OK} and its
 * message. Unchecked. Thrown only as one of its six subclasses, chosen by the code's area:
 * {@link InvalidArgumentException} (1xx), {@link GyroRejectedException} (2xx),
 * {@link FrameUnavailableException} (3xx), {@link ModelException} (4xx), {@link SyncRefusedException} (5xx),
 * {@link GyroFuseInternalException} (9xx).
 *
 * <p>A call that throws changes nothing it did not report: samples pushed before the refused
 * one stay queued, output buffers are untouched unless the call succeeded.
 */
public class GyroFuseException extends RuntimeException {
    private static final long serialVersionUID = 1L;

    private final int code;

    GyroFuseException(int code, String message) {
        super(message + " (gyrofuse code " + code + ")");
        this.code = code;
    }

    /** The result code. */
    public Result result() {
        return Result.of(code);
    }

    /** The result code's number. */
    public int code() {
        return code;
    }
}
