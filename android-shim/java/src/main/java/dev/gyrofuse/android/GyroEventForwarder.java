package dev.gyrofuse.android;

import dev.gyrofuse.GyroFuse;
import dev.gyrofuse.GyroRejectedException;

import java.util.concurrent.atomic.AtomicLong;

/**
 * The logic of {@link GyroSensorListener}, without Android: takes one sensor event (type,
 * timestamp, values), keeps it if it is of the configured gyroscope type and pushes its rate to a
 * {@link GyroSink}, and never throws: every exception of the sink is caught and counted here
 * (the engine counts its own refusals in {@code Stats.rejected} and {@code Stats.queueDropped}).
 *
 * <p>Rates: {@code values[0..3]} for both types, in rad/s, Android device axes. For
 * {@code TYPE_GYROSCOPE_UNCALIBRATED} these are the raw rates "without drift compensation"; the
 * driver's bias estimate in {@code values[3..6]} is NOT subtracted, as the engine's
 * {@code GYRO_UNCALIBRATED} means for sensor-event records. (The calibrated sensor already gives
 * raw minus bias; its bias estimate can jump while it runs, which is why a pipeline may prefer
 * the raw rate and a constant bias it estimates itself.)
 *
 * <p>Threads: {@link #onEvent} is called from one thread at a time (the sensor handler's); the
 * counters may be read from any thread.
 */
public final class GyroEventForwarder {
    /** {@code Sensor.TYPE_GYROSCOPE}. */
    public static final int TYPE_GYROSCOPE = 4;
    /** {@code Sensor.TYPE_GYROSCOPE_UNCALIBRATED} (API 18). */
    public static final int TYPE_GYROSCOPE_UNCALIBRATED = 16;

    private final GyroSink sink;
    private final int sensorType;
    private final AtomicLong forwarded = new AtomicLong();
    private final AtomicLong skipped = new AtomicLong();
    private final AtomicLong malformed = new AtomicLong();
    private final AtomicLong rejected = new AtomicLong();
    private final AtomicLong afterClose = new AtomicLong();
    private final AtomicLong otherErrors = new AtomicLong();
    private volatile RuntimeException lastError;

    /**
     * Forwards events of the sensor type that {@code gyroSensorType} names
     * ({@link GyroFuse#GYRO_CALIBRATED} or {@link GyroFuse#GYRO_UNCALIBRATED}) to {@code sink}.
     *
     * @throws IllegalArgumentException for a null sink or an unknown type
     */
    public GyroEventForwarder(GyroSink sink, int gyroSensorType) {
        if (sink == null) {
            throw new IllegalArgumentException("sink is null");
        }
        this.sink = sink;
        this.sensorType = sensorTypeOf(gyroSensorType);
    }

    /**
     * The Android sensor type ({@code Sensor.TYPE_*}) that a gyrofuse {@code gyroSensorType}
     * takes.
     *
     * @throws IllegalArgumentException for an unknown value
     */
    public static int sensorTypeOf(int gyroSensorType) {
        if (gyroSensorType == GyroFuse.GYRO_CALIBRATED) {
            return TYPE_GYROSCOPE;
        }
        if (gyroSensorType == GyroFuse.GYRO_UNCALIBRATED) {
            return TYPE_GYROSCOPE_UNCALIBRATED;
        }
        throw new IllegalArgumentException(
                "gyroSensorType must be GyroFuse.GYRO_CALIBRATED or GYRO_UNCALIBRATED, not " + gyroSensorType);
    }

    /** The Android sensor type this forwarder takes. */
    public int sensorType() {
        return sensorType;
    }

    /**
     * One sensor event: {@code SensorEvent.sensor.getType()}, {@code .timestamp} (ns,
     * CLOCK_BOOTTIME) and {@code .values}. Never throws.
     *
     * @return whether the sample reached the sink without an exception
     */
    public boolean onEvent(int type, long timestampNs, float[] values) {
        if (type != sensorType) {
            skipped.incrementAndGet();
            return false;
        }
        if (values == null || values.length < 3) {
            malformed.incrementAndGet();
            return false;
        }
        try {
            sink.pushGyro(timestampNs, values[0], values[1], values[2]);
            forwarded.incrementAndGet();
            return true;
        } catch (GyroRejectedException e) {
            rejected.incrementAndGet();
            lastError = e;
        } catch (IllegalStateException e) {
            // The engine was closed before the listener: harmless, but the app's order is wrong.
            afterClose.incrementAndGet();
            lastError = e;
        } catch (RuntimeException e) {
            otherErrors.incrementAndGet();
            lastError = e;
        }
        return false;
    }

    /** Samples the sink took. */
    public long forwarded() {
        return forwarded.get();
    }

    /** Events of another sensor type, ignored. */
    public long skipped() {
        return skipped.get();
    }

    /** Gyroscope events with fewer than 3 values, ignored. */
    public long malformed() {
        return malformed.get();
    }

    /** Samples the engine refused ({@link GyroRejectedException}: bad time or rate, full queue). */
    public long rejected() {
        return rejected.get();
    }

    /** Samples that arrived after the engine was closed. */
    public long afterClose() {
        return afterClose.get();
    }

    /** Other exceptions of the sink (a bug, or a native error outside the gyro codes). */
    public long otherErrors() {
        return otherErrors.get();
    }

    /** All exceptions caught: {@code rejected + afterClose + otherErrors}. */
    public long exceptionsCaught() {
        return rejected.get() + afterClose.get() + otherErrors.get();
    }

    /** The last exception caught, or null. */
    public RuntimeException lastError() {
        return lastError;
    }
}
