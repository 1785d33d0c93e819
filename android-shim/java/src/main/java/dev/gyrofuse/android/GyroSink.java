package dev.gyrofuse.android;

/**
 * Where gyro samples go: {@code engine::pushGyro} for a {@link dev.gyrofuse.GyroFuse} engine. An
 * interface so that the forwarding logic is tested on the host JVM without the native library.
 */
public interface GyroSink {
    /** One sample: ns on CLOCK_BOOTTIME, rad/s in device axes. May throw (it is caught). */
    void pushGyro(long timestampNs, float x, float y, float z);
}
