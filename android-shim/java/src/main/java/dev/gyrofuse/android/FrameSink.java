package dev.gyrofuse.android;

/**
 * Where frames go: {@code engine::pushFrame} for a {@link dev.gyrofuse.GyroFuse} engine. An
 * interface so that the forwarding logic is tested on the host JVM without the native library.
 */
public interface FrameSink {
    /** One capture result, ns; a negative skew means the configured readout. May throw (it is caught). */
    void pushFrame(long frameNumber, long timestampNs, long exposureNs, long rollingShutterSkewNs);
}
