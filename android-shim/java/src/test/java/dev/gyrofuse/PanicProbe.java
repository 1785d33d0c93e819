package dev.gyrofuse;

/**
 * Test hook: its one native panics in Rust (built only with the {@code jni-test-hooks}
 * feature), so the test sees the error policy turn a panic into a
 * {@link GyroFuseInternalException} with {@link Result#PANIC}.
 */
final class PanicProbe {
    private PanicProbe() {}

    static native void panic();
}
