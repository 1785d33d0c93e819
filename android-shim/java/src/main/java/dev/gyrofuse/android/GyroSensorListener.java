package dev.gyrofuse.android;

import android.hardware.Sensor;
import android.hardware.SensorEvent;
import android.hardware.SensorEventListener;
import android.hardware.SensorManager;
import android.os.Handler;
import android.os.Looper;
import android.os.SystemClock;

import dev.gyrofuse.GyroFuse;

import java.util.concurrent.CountDownLatch;
import java.util.concurrent.TimeUnit;

/**
 * Feeds the gyroscope into a gyrofuse engine: a {@link SensorEventListener} for
 * {@code TYPE_GYROSCOPE} or {@code TYPE_GYROSCOPE_UNCALIBRATED} that pushes every event with
 * {@link GyroFuse#pushGyro(long, float, float, float)} ({@code SensorEvent.timestamp}, ns on
 * CLOCK_BOOTTIME = {@code SystemClock.elapsedRealtimeNanos()}; {@code values[0..3]}, rad/s,
 * device axes; for the uncalibrated sensor the raw rate, the bias estimate is not subtracted).
 *
 * <pre>{@code
 * HandlerThread sensorThread = new HandlerThread("gyrofuse-gyro", Process.THREAD_PRIORITY_URGENT_DISPLAY);
 * sensorThread.start();
 * GyroSensorListener gyro = new GyroSensorListener(engine, config.gyroSensorType);
 * gyro.start(sensorManager, new Handler(sensorThread.getLooper()));   // fastest rate
 * ...
 * gyro.close();      // stops the callbacks: none runs after this returns
 * engine.close();    // waits for a push in flight, if any, then frees the engine
 * sensorThread.quitSafely();
 * }</pre>
 *
 * <p>Never throws into the sensor framework: an exception of the engine (a refused sample, an
 * engine already closed) is caught and counted ({@link #forwarder()}); the engine counts its
 * refusals in {@code Stats} too. Events come on the app's handler thread, the engine's single
 * producer: push gyro samples into one engine from this listener only.
 *
 * <p>Compile-checked against android.jar API 23; needs API 18 ({@code
 * TYPE_GYROSCOPE_UNCALIBRATED}) and API 19 (report latency) at run time.
 */
public final class GyroSensorListener implements SensorEventListener, AutoCloseable {
    /** {@code SensorManager.SENSOR_DELAY_FASTEST}: as fast as the sensor goes (200 Hz cap on Android 12+ without the permission). */
    public static final int SAMPLING_FASTEST = SensorManager.SENSOR_DELAY_FASTEST;

    private final GyroEventForwarder forwarder;
    private SensorManager manager;
    private Handler handler;
    private Sensor sensor;
    private volatile int accuracy = -1;
    private volatile long firstEventAgeNs = Long.MIN_VALUE;

    /**
     * A listener for {@code engine}, of the sensor type {@code gyroSensorType} names
     * ({@link GyroFuse#GYRO_CALIBRATED} or {@link GyroFuse#GYRO_UNCALIBRATED}; use the value of
     * the engine's {@code Config.gyroSensorType}).
     */
    public GyroSensorListener(final GyroFuse engine, int gyroSensorType) {
        this(sinkOf(engine), gyroSensorType);
    }

    /** A listener that pushes into any {@link GyroSink}. */
    public GyroSensorListener(GyroSink sink, int gyroSensorType) {
        this.forwarder = new GyroEventForwarder(sink, gyroSensorType);
    }

    private static GyroSink sinkOf(final GyroFuse engine) {
        if (engine == null) {
            throw new IllegalArgumentException("engine is null");
        }
        // An anonymous class, not a method reference: API 23's java.lang.invoke lacks what
        // javac needs for invokedynamic (and the app need not desugar).
        return new GyroSink() {
            @Override
            public void pushGyro(long timestampNs, float x, float y, float z) {
                engine.pushGyro(timestampNs, x, y, z);
            }
        };
    }

    /** {@link #start(SensorManager, Handler, int, int)} at the fastest rate, without batching. */
    public Sensor start(SensorManager sensorManager, Handler sensorHandler) {
        return start(sensorManager, sensorHandler, SAMPLING_FASTEST, 0);
    }

    /**
     * Registers for the default sensor of the type, every {@code samplingPeriodUs} µs (or
     * {@link #SAMPLING_FASTEST}), with events batched up to {@code maxReportLatencyUs} µs (0:
     * each event as it comes), delivered on {@code sensorHandler}'s thread.
     *
     * @return the sensor registered for
     * @throws SensorUnavailableException no such sensor, or the framework refused
     * @throws IllegalStateException already started
     * @throws IllegalArgumentException a null manager or handler, a negative period or latency
     */
    public synchronized Sensor start(SensorManager sensorManager, Handler sensorHandler, int samplingPeriodUs,
            int maxReportLatencyUs) {
        if (sensorManager == null || sensorHandler == null) {
            throw new IllegalArgumentException("the sensor manager and the handler must not be null");
        }
        if (samplingPeriodUs < 0 || maxReportLatencyUs < 0) {
            throw new IllegalArgumentException("the sampling period and report latency must not be negative");
        }
        if (manager != null) {
            throw new IllegalStateException("GyroSensorListener is already started");
        }
        int type = forwarder.sensorType();
        Sensor s = sensorManager.getDefaultSensor(type);
        if (s == null) {
            throw new SensorUnavailableException("this device has no "
                    + (type == Sensor.TYPE_GYROSCOPE ? "TYPE_GYROSCOPE" : "TYPE_GYROSCOPE_UNCALIBRATED") + " sensor");
        }
        boolean ok;
        try {
            ok = sensorManager.registerListener(this, s, samplingPeriodUs, maxReportLatencyUs, sensorHandler);
        } catch (SecurityException e) {
            throw new SensorUnavailableException("registering for " + s.getName() + " was refused; on Android 12+ a "
                    + "rate above 200 Hz needs android.permission.HIGH_SAMPLING_RATE_SENSORS", e);
        }
        if (!ok) {
            throw new SensorUnavailableException("SensorManager.registerListener refused " + s.getName());
        }
        manager = sensorManager;
        handler = sensorHandler;
        sensor = s;
        return s;
    }

    /** Sensor thread (called by the framework). Never throws. */
    @Override
    public void onSensorChanged(SensorEvent event) {
        if (event == null || event.sensor == null) {
            return;
        }
        if (firstEventAgeNs == Long.MIN_VALUE) {
            firstEventAgeNs = SystemClock.elapsedRealtimeNanos() - event.timestamp;
        }
        forwarder.onEvent(event.sensor.getType(), event.timestamp, event.values);
    }

    /** Sensor thread (called by the framework): remembers the accuracy ({@link #accuracy()}). */
    @Override
    public void onAccuracyChanged(Sensor changed, int newAccuracy) {
        accuracy = newAccuracy;
    }

    /**
     * Unregisters. When this returns, no {@link #onSensorChanged} runs or will run (an event
     * already being delivered on the handler thread is waited for, up to 1 s), so no sample is
     * pushed after it and the counters are final. Idempotent. This order is not what keeps the
     * engine safe: {@link GyroFuse#close()} may come first or from another thread, it waits for
     * a push in flight, and a push after it is caught and counted as after close.
     */
    @Override
    public void close() {
        SensorManager m;
        Handler h;
        synchronized (this) {
            m = manager;
            h = handler;
            manager = null;
            handler = null;
        }
        if (m == null) {
            return;
        }
        m.unregisterListener(this);
        if (Looper.myLooper() != h.getLooper()) {
            // The handler's thread may be inside onSensorChanged right now: a message posted
            // behind it runs only after that delivery has returned.
            final CountDownLatch done = new CountDownLatch(1);
            Runnable barrier = new Runnable() {
                @Override
                public void run() {
                    done.countDown();
                }
            };
            if (h.post(barrier)) {
                try {
                    done.await(1, TimeUnit.SECONDS);
                } catch (InterruptedException e) {
                    Thread.currentThread().interrupt();
                }
            }
        }
    }

    /** The sensor registered for, or null before {@link #start}. */
    public synchronized Sensor sensor() {
        return sensor;
    }

    /** The counters: forwarded, skipped, rejected, after close, other exceptions, the last one. */
    public GyroEventForwarder forwarder() {
        return forwarder;
    }

    /** The last {@code SENSOR_STATUS_*} accuracy reported, -1 before any. */
    public int accuracy() {
        return accuracy;
    }

    /**
     * {@code SystemClock.elapsedRealtimeNanos()} minus the first event's timestamp, ns, when it
     * arrived ({@code Long.MIN_VALUE} before): a few ms on a device whose sensor timestamps are
     * on CLOCK_BOOTTIME, as Android requires; seconds or more (or negative) show a sensor HAL on
     * another clock.
     */
    public long firstEventAgeNs() {
        return firstEventAgeNs;
    }
}
