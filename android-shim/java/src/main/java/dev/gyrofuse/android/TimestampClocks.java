package dev.gyrofuse.android;

import android.os.SystemClock;

/**
 * Clock readings for cameras whose {@code SENSOR_INFO_TIMESTAMP_SOURCE} is UNKNOWN. Their
 * {@code SENSOR_TIMESTAMP} is monotonic but not on the gyroscope's clock; in practice it is
 * CLOCK_MONOTONIC, which stops in deep sleep, while {@code SensorEvent.timestamp} is
 * CLOCK_BOOTTIME, which does not. Android promises nothing for UNKNOWN: prove the offset with a
 * sensor-fusion check (Camera ITS {@code test_sensor_fusion} style) before trusting it.
 */
public final class TimestampClocks {
    private TimestampClocks() {}

    /**
     * CLOCK_BOOTTIME minus CLOCK_MONOTONIC, ns: {@code SystemClock.elapsedRealtimeNanos()} read
     * around {@code System.nanoTime()} 16 times, the narrowest bracket kept
     * ({@link ClockOffset#estimate}). The gyro-to-camera offset for a camera on CLOCK_MONOTONIC;
     * it grows by the time of each deep sleep, so measure it again after one.
     */
    public static long monotonicToBoottimeOffsetNs() {
        int n = 16;
        long[] before = new long[n];
        long[] mono = new long[n];
        long[] after = new long[n];
        for (int i = 0; i < n; i++) {
            before[i] = SystemClock.elapsedRealtimeNanos();
            mono[i] = System.nanoTime();
            after[i] = SystemClock.elapsedRealtimeNanos();
        }
        return ClockOffset.estimate(before, mono, after);
    }
}
