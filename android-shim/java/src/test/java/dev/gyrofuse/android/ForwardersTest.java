package dev.gyrofuse.android;

import static dev.gyrofuse.android.Check.eq;
import static dev.gyrofuse.android.Check.isTrue;
import static dev.gyrofuse.android.Check.near;
import static dev.gyrofuse.android.Check.test;

import dev.gyrofuse.FrameUnavailableException;
import dev.gyrofuse.GyroRejectedException;
import dev.gyrofuse.Result;
import dev.gyrofuse.android.CameraMetadataConversion.CameraSetup;
import dev.gyrofuse.android.CameraMetadataConversion.Options;

import java.util.ArrayList;
import java.util.List;

/**
 * Host tests of what the sensor listener and the capture callback do with each event and result,
 * against recording sinks (no native library): which events are pushed with which values, that
 * nothing is thrown, what is counted, and which frames the crop policy keeps.
 */
public final class ForwardersTest {
    /** Records pushes; throws {@code next} once when set. */
    static final class Recorder implements GyroSink, FrameSink {
        final List<long[]> frames = new ArrayList<>();
        final List<float[]> rates = new ArrayList<>();
        final List<Long> times = new ArrayList<>();
        RuntimeException next;

        @Override
        public void pushGyro(long timestampNs, float x, float y, float z) {
            throwIfAsked();
            times.add(timestampNs);
            rates.add(new float[] {x, y, z});
        }

        @Override
        public void pushFrame(long frameNumber, long timestampNs, long exposureNs, long skewNs) {
            throwIfAsked();
            frames.add(new long[] {frameNumber, timestampNs, exposureNs, skewNs});
        }

        private void throwIfAsked() {
            RuntimeException e = next;
            next = null;
            if (e != null) {
                throw e;
            }
        }
    }

    public static void main(String[] args) {
        test("calibrated: gyroscope events pushed as given, uncalibrated ones skipped", () -> {
            Recorder r = new Recorder();
            GyroEventForwarder f = new GyroEventForwarder(r, 0);
            eq(4, f.sensorType(), "Sensor.TYPE_GYROSCOPE");
            isTrue(f.onEvent(4, 4_328_040_426_741_000L, new float[] {0.5f, -0.25f, 1e-3f}), "pushed");
            isTrue(!f.onEvent(16, 4_328_040_426_742_000L, new float[] {1, 2, 3, 0, 0, 0}), "uncalibrated skipped");
            eq(1, r.times.size(), "one push");
            eq(4_328_040_426_741_000L, (long) r.times.get(0), "timestamp untouched");
            near(new double[] {0.5, -0.25, 1e-3f}, toDouble(r.rates.get(0)), 0, "rates untouched");
            eq(1, f.forwarded(), "forwarded");
            eq(1, f.skipped(), "skipped");
        });

        test("uncalibrated: the raw rate, the bias estimate is not subtracted", () -> {
            Recorder r = new Recorder();
            GyroEventForwarder f = new GyroEventForwarder(r, 1);
            eq(16, f.sensorType(), "Sensor.TYPE_GYROSCOPE_UNCALIBRATED");
            isTrue(f.onEvent(16, 1000, new float[] {0.1f, 0.2f, 0.3f, 0.01f, 0.02f, 0.03f}), "pushed");
            isTrue(!f.onEvent(4, 2000, new float[] {0.09f, 0.18f, 0.27f}), "calibrated skipped");
            near(new double[] {0.1f, 0.2f, 0.3f}, toDouble(r.rates.get(0)), 0, "values[0..3]");
        });

        test("the sensor path never throws: refusals, a closed engine and bugs are counted", () -> {
            Recorder r = new Recorder();
            GyroEventForwarder f = new GyroEventForwarder(r, 0);
            r.next = new GyroRejectedException(Result.GYRO_ABSURD_RATE, "absurd");
            isTrue(!f.onEvent(4, 1, new float[] {100, 0, 0}), "refused");
            r.next = new IllegalStateException("GyroFuse engine is closed");
            isTrue(!f.onEvent(4, 2, new float[] {0, 0, 0}), "closed");
            r.next = new NullPointerException("bug");
            isTrue(!f.onEvent(4, 3, new float[] {0, 0, 0}), "bug");
            isTrue(!f.onEvent(4, 4, new float[] {0, 0}), "two values");
            isTrue(!f.onEvent(4, 5, null), "no values");
            isTrue(f.onEvent(4, 6, new float[] {0, 0, 0}), "then fine again");
            eq(1, f.rejected(), "rejected");
            eq(1, f.afterClose(), "after close");
            eq(1, f.otherErrors(), "other");
            eq(3, f.exceptionsCaught(), "caught");
            eq(2, f.malformed(), "malformed");
            eq(1, f.forwarded(), "forwarded");
            isTrue(f.lastError() instanceof NullPointerException, "last error kept");
            boolean threw = false;
            try {
                new GyroEventForwarder(r, 2);
            } catch (IllegalArgumentException e) {
                threw = true;
            }
            isTrue(threw, "an unknown gyroSensorType is refused at construction");
        });

        test("frames: values pushed, missing skew is -1, missing exposure 0, no timestamp dropped", () -> {
            Recorder r = new Recorder();
            FrameForwarder f = new FrameForwarder(r, setup(null));
            int[] full = {0, 0, 4000, 3000};
            isTrue(f.onFrame(7, 1_000_000L, 10_000L, 33_312_000L, full, null, null), "frame 7");
            isTrue(f.onFrame(8, 2_000_000L, 10_000L, null, full, null, null), "frame 8 without skew");
            isTrue(f.onFrame(9, 3_000_000L, null, -5L, full, null, null), "frame 9, negative skew, no exposure");
            isTrue(!f.onFrame(10, null, 10_000L, 33_312_000L, full, null, null), "frame 10 without timestamp");
            isTrue(f.onFrame(11, 4_000_000L, 10_000L, 0L, null, null, null), "frame 11 without crop");
            eq(4, r.frames.size(), "four pushed");
            near(new double[] {7, 1_000_000, 10_000, 33_312_000}, toDouble(r.frames.get(0)), 0, "frame 7 values");
            eq(-1, r.frames.get(1)[3], "no skew: -1");
            eq(-1, r.frames.get(2)[3], "negative skew: -1");
            eq(0, r.frames.get(2)[2], "no exposure: 0");
            eq(0, r.frames.get(3)[3], "a global shutter's 0 skew stays 0");
            eq(2, f.withoutSkew(), "without skew");
            eq(1, f.withoutExposure(), "without exposure");
            eq(1, f.droppedNoTimestamp(), "no timestamp");
            eq(1, f.withoutCrop(), "without crop");
        });

        test("crop policy: other crops dropped, the listener hears each change once", () -> {
            Recorder r = new Recorder();
            final List<double[]> changes = new ArrayList<>();
            FrameForwarder f = new FrameForwarder(r, setup(null), FrameForwarder.CropPolicy.DROP_MISMATCHED, 2.0,
                    (frame, crop, off) -> changes.add(crop));
            int[] full = {0, 0, 4000, 3000};
            int[] zoomed = {1000, 750, 3000, 2250};
            isTrue(f.onFrame(1, 100L, 1L, 1L, full, null, null), "full");
            isTrue(f.onFrame(2, 200L, 1L, 1L, new int[] {1, 2, 4001, 3001}, null, null), "2 px off: kept");
            isTrue(!f.onFrame(3, 300L, 1L, 1L, new int[] {3, 0, 4000, 3000}, null, null), "3 px off: dropped");
            isTrue(!f.onFrame(4, 400L, 1L, 1L, zoomed, null, null), "zoomed: dropped");
            isTrue(!f.onFrame(5, 500L, 1L, 1L, zoomed, null, null), "still zoomed");
            isTrue(f.onFrame(6, 600L, 1L, 1L, full, null, null), "back");
            isTrue(!f.onFrame(7, 700L, 1L, 1L, zoomed, null, null), "zoomed again");
            eq(4, f.droppedGeometry(), "dropped");
            eq(3, r.frames.size(), "pushed 1, 2, 6");
            eq(3, changes.size(), "changes at 3, 4, 7");
            near(new double[] {1000, 750, 2000, 1500}, changes.get(1), 0, "the new crop, {l, t, w, h}");
            isTrue(!f.onFrame(8, 800L, 1L, 1L, full, null, 0), "distortion correction OFF reported: dropped");
        });

        test("zoom ratio: 2x of the full array matches a configured centre crop", () -> {
            Recorder r = new Recorder();
            FrameForwarder f = new FrameForwarder(r, setup(new int[] {1000, 750, 3000, 2250}));
            isTrue(f.onFrame(1, 100L, 1L, 1L, new int[] {0, 0, 4000, 3000}, 2.0f, null), "2x full = centre half");
            isTrue(!f.onFrame(2, 200L, 1L, 1L, new int[] {0, 0, 4000, 3000}, 1.0f, null), "1x full is not");
            isTrue(!f.onFrame(3, 300L, 1L, 1L, new int[] {0, 0, 4000, 3000}, Float.NaN, null), "NaN zoom is not");
            // The same geometry configured through Options.zoomRatio: the core gets the centre half.
            CameraSetup zoomed = setup(null, 2.0f);
            near(new double[] {1000, 750, 2000, 1500}, zoomed.config().cropRegion, 0, "config crop at 2x");
            isTrue(zoomed.config().hasCropRegion, "hasCropRegion at 2x");
            FrameForwarder g = new FrameForwarder(r, zoomed);
            isTrue(g.onFrame(4, 400L, 1L, 1L, new int[] {0, 0, 4000, 3000}, 2.0f, null), "2x result matches 2x config");
            boolean threw = false;
            try {
                setup(null, 0.5f);
            } catch (CameraMetadataException e) {
                threw = e.reason() == CameraMetadataException.Reason.BAD_OPTION;
            }
            isTrue(threw, "zoom below 1 is refused");
        });

        test("PUSH_ALL pushes other crops but counts them; engine refusals are counted", () -> {
            Recorder r = new Recorder();
            FrameForwarder f = new FrameForwarder(r, setup(null), FrameForwarder.CropPolicy.PUSH_ALL, 2.0,
                    (frame, crop, off) -> {
                        throw new IllegalStateException("a listener bug");
                    });
            isTrue(f.onFrame(1, 100L, 1L, 1L, new int[] {0, 0, 2000, 1500}, null, null), "pushed anyway");
            eq(1, f.geometryMismatches(), "counted");
            eq(1, f.otherErrors(), "the listener's exception is caught");
            r.next = new FrameUnavailableException(Result.BAD_FRAME, "bad frame");
            isTrue(!f.onFrame(2, -1L, 1L, 1L, null, null, null), "refused");
            r.next = new IllegalStateException("GyroFuse engine is closed");
            isTrue(!f.onFrame(3, 300L, 1L, 1L, null, null, null), "closed");
            eq(1, f.rejected(), "rejected");
            eq(1, f.afterClose(), "after close");
        });

        System.exit(Check.exitStatus());
    }

    private static CameraSetup setup(int[] crop) {
        return setup(crop, 1f);
    }

    private static CameraSetup setup(int[] crop, float zoom) {
        CameraDescription d = new CameraDescription();
        d.lensFacing = CameraDescription.LENS_FACING_BACK;
        d.sensorOrientation = 90;
        d.activeArray = new int[] {0, 0, 4000, 3000};
        d.timestampSource = CameraDescription.TIMESTAMP_SOURCE_REALTIME;
        d.intrinsicCalibration = new float[] {3000f, 3000f, 2000f, 1500f, 0f};
        Options o = new Options().zoomRatio(zoom);
        if (crop != null) {
            o.cropRegion(crop[0], crop[1], crop[2], crop[3]);
        }
        return CameraMetadataConversion.toConfig(d, 800, 600, o);
    }

    private static double[] toDouble(float[] v) {
        double[] out = new double[v.length];
        for (int i = 0; i < v.length; i++) {
            out[i] = v[i];
        }
        return out;
    }

    private static double[] toDouble(long[] v) {
        double[] out = new double[v.length];
        for (int i = 0; i < v.length; i++) {
            out[i] = v[i];
        }
        return out;
    }
}
