package dev.gyrofuse.android;

/**
 * Estimates the offset between two clocks from bracketed readings: clock A read before and after
 * one reading of clock B. The reading with the narrowest bracket is the most precise; its
 * offset is the bracket's middle minus B's reading, within half the bracket.
 *
 * <p>For a camera whose {@code SENSOR_INFO_TIMESTAMP_SOURCE} is UNKNOWN, {@link
 * TimestampClocks#monotonicToBoottimeOffsetNs()} reads A = {@code
 * SystemClock.elapsedRealtimeNanos()} (CLOCK_BOOTTIME, the gyroscope's clock) around B = {@code
 * System.nanoTime()} (CLOCK_MONOTONIC on Android). That is the right offset only if the HAL
 * stamps frames on CLOCK_MONOTONIC, which Android does not promise for UNKNOWN; and it changes
 * after every deep sleep (CLOCK_MONOTONIC stops, CLOCK_BOOTTIME does not), so measure it when the
 * session starts and again after the screen was off.
 *
 * <p>Plain Java: tested on the host JVM.
 */
public final class ClockOffset {
    private ClockOffset() {}

    /**
     * A minus B, ns, from the reading {@code i} with the smallest {@code aAfter[i] - aBefore[i]}:
     * {@code aBefore[i] + (aAfter[i] - aBefore[i]) / 2 - b[i]}.
     *
     * @throws IllegalArgumentException for null or empty arrays, arrays of different lengths, or
     *     no reading with {@code aBefore[i] <= aAfter[i]}
     */
    public static long estimate(long[] aBefore, long[] b, long[] aAfter) {
        if (aBefore == null || b == null || aAfter == null || aBefore.length == 0 || aBefore.length != b.length
                || b.length != aAfter.length) {
            throw new IllegalArgumentException("three non-empty arrays of the same length are needed");
        }
        int best = -1;
        long bestWidth = Long.MAX_VALUE;
        for (int i = 0; i < aBefore.length; i++) {
            long width = aAfter[i] - aBefore[i];
            if (width >= 0 && width < bestWidth) {
                bestWidth = width;
                best = i;
            }
        }
        if (best < 0) {
            throw new IllegalArgumentException("no reading has its bracket in order (before <= after)");
        }
        return aBefore[best] + bestWidth / 2 - b[best];
    }

    /** Half the narrowest bracket, ns: the uncertainty of {@link #estimate}. */
    public static long uncertainty(long[] aBefore, long[] aAfter) {
        long bestWidth = Long.MAX_VALUE;
        for (int i = 0; i < aBefore.length; i++) {
            long width = aAfter[i] - aBefore[i];
            if (width >= 0 && width < bestWidth) {
                bestWidth = width;
            }
        }
        return bestWidth == Long.MAX_VALUE ? -1 : (bestWidth + 1) / 2;
    }
}
