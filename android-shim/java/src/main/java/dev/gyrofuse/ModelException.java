package dev.gyrofuse;

/**
 * The GyroFlow+ network failed (codes 4xx): the model file could not be read, is not a model of
 * gyrofuse's contract, uses operators tract does not implement, could not be prepared or run,
 * was trained with another gyro field mode than the engine's, or the native library was built
 * without the {@code model} feature. The message names the cause (a path, a metadata key,
 * tract's own error).
 */
public class ModelException extends GyroFuseException {
    private static final long serialVersionUID = 1L;

    /** Called by the native error policy (keep the (int, String) signature in sync with ffi/src/jni/policy.rs). */
    ModelException(int code, String message) {
        super(code, message);
    }

    /** An exception of {@code result}, with {@code message}. */
    public ModelException(Result result, String message) {
        super(result.code(), message);
    }
}
