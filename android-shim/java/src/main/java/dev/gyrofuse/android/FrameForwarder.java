package dev.gyrofuse.android;

import dev.gyrofuse.FrameUnavailableException;

import java.util.concurrent.atomic.AtomicLong;

/**
 * The logic of {@link GyroFuseCaptureCallback}, without Android: takes the values of one capture
 * result and pushes the frame to a {@link FrameSink}, or drops it when its geometry is not the
 * configured one. Never throws: exceptions of the sink are caught and counted.
 *
 * <ul>
 *   <li>{@code SENSOR_TIMESTAMP} absent: the frame is dropped (counted), nothing can time it.
 *   <li>{@code SENSOR_ROLLING_SHUTTER_SKEW} absent (or negative): pushed with skew -1, so the
 *       engine uses the configured {@code readoutNs} (counted).
 *   <li>{@code SENSOR_EXPOSURE_TIME} absent: pushed with exposure 0 (counted); it matters only
 *       for {@code ROW_INSTANT_MID_EXPOSURE}.
 *   <li>Crop: the engine's camera model is fixed when it is made, from one crop region. Each
 *       result's {@code SCALER_CROP_REGION} (after {@code CONTROL_ZOOM_RATIO}, API 30, when the
 *       result has it) is compared with {@link CameraMetadataConversion.CameraSetup#expectedCrop()};
 *       a result whose crop differs by more than the tolerance (default 2 px of the array), or
 *       whose {@code DISTORTION_CORRECTION_MODE} (API 28) is not the configured one, describes
 *       another camera model. With {@link CropPolicy#DROP_MISMATCHED} (default) such a frame is
 *       not pushed, so a pair across a zoom change fails with {@code UNKNOWN_FRAME} instead of
 *       giving a wrong field; the {@link GeometryListener} hears of each change so that the app
 *       can make a new engine for the new crop. {@link CropPolicy#PUSH_ALL} pushes every frame
 *       (the app guarantees a fixed crop, or accepts the error). A result without a crop region
 *       is taken as unchanged (counted).
 * </ul>
 *
 * <p>Threads: {@link #onFrame} from one thread at a time (the capture callback's handler);
 * counters readable from any thread.
 */
public final class FrameForwarder {
    /** What to do with a frame whose crop region is not the configured one. */
    public enum CropPolicy {
        /** Do not push it (default). */
        DROP_MISMATCHED,
        /** Push it anyway. */
        PUSH_ALL,
    }

    /** Hears when frames stop (or start again) matching the configured geometry. */
    public interface GeometryListener {
        /**
         * Called on the capture callback's thread for the first frame of a run of frames with
         * the same mismatching geometry. {@code effectiveCrop} is that frame's crop,
         * {@code {left, top, width, height}} in the configuration's array coordinates (null when
         * only the distortion-correction mode differs). Must not throw (exceptions are caught).
         */
        void onGeometryChanged(long frameNumber, double[] effectiveCrop, boolean distortionCorrectionOff);
    }

    private final FrameSink sink;
    private final double[] expectedCrop;
    private final double[] cropSpace;
    private final boolean distortionCorrectionOff;
    private final CropPolicy policy;
    private final double tolerancePx;
    private final GeometryListener listener;
    private double[] lastMismatch;
    private boolean inMismatch;

    private final AtomicLong pushed = new AtomicLong();
    private final AtomicLong droppedNoTimestamp = new AtomicLong();
    private final AtomicLong droppedGeometry = new AtomicLong();
    private final AtomicLong geometryMismatches = new AtomicLong();
    private final AtomicLong withoutSkew = new AtomicLong();
    private final AtomicLong withoutExposure = new AtomicLong();
    private final AtomicLong withoutCrop = new AtomicLong();
    private final AtomicLong rejected = new AtomicLong();
    private final AtomicLong afterClose = new AtomicLong();
    private final AtomicLong otherErrors = new AtomicLong();
    private volatile RuntimeException lastError;

    /**
     * Forwards frames to {@code sink} for the geometry of {@code setup}.
     *
     * @param policy null: {@link CropPolicy#DROP_MISMATCHED}
     * @param tolerancePx largest difference of a crop edge or size, array px (finite, at least 0)
     * @param listener null: none
     * @throws IllegalArgumentException for a null sink or setup, or a bad tolerance
     */
    public FrameForwarder(FrameSink sink, CameraMetadataConversion.CameraSetup setup, CropPolicy policy,
            double tolerancePx, GeometryListener listener) {
        if (sink == null || setup == null) {
            throw new IllegalArgumentException("sink and setup must not be null");
        }
        if (!(tolerancePx >= 0) || Double.isInfinite(tolerancePx)) {
            throw new IllegalArgumentException("tolerancePx must be finite and at least 0, not " + tolerancePx);
        }
        this.sink = sink;
        this.expectedCrop = setup.expectedCrop();
        this.cropSpace = setup.cropSpace();
        this.distortionCorrectionOff = setup.distortionCorrectionOff();
        this.policy = policy != null ? policy : CropPolicy.DROP_MISMATCHED;
        this.tolerancePx = tolerancePx;
        this.listener = listener;
    }

    /** With the default policy ({@link CropPolicy#DROP_MISMATCHED}), a 2 px tolerance and no listener. */
    public FrameForwarder(FrameSink sink, CameraMetadataConversion.CameraSetup setup) {
        this(sink, setup, CropPolicy.DROP_MISMATCHED, 2.0, null);
    }

    /**
     * One capture result: {@code getFrameNumber()}, {@code SENSOR_TIMESTAMP},
     * {@code SENSOR_EXPOSURE_TIME}, {@code SENSOR_ROLLING_SHUTTER_SKEW} (ns), {@code
     * SCALER_CROP_REGION} as {@code {left, top, right, bottom}}, {@code CONTROL_ZOOM_RATIO} and
     * {@code DISTORTION_CORRECTION_MODE}, each null when the result lacks it. Never throws.
     *
     * @return whether the frame reached the sink without an exception
     */
    public boolean onFrame(long frameNumber, Long timestampNs, Long exposureNs, Long skewNs, int[] cropLtrb,
            Float zoomRatio, Integer distortionCorrectionMode) {
        if (timestampNs == null) {
            droppedNoTimestamp.incrementAndGet();
            return false;
        }
        if (!geometryMatches(frameNumber, cropLtrb, zoomRatio, distortionCorrectionMode)
                && policy == CropPolicy.DROP_MISMATCHED) {
            droppedGeometry.incrementAndGet();
            return false;
        }
        long skew = -1;
        if (skewNs != null && skewNs >= 0) {
            skew = skewNs;
        } else {
            withoutSkew.incrementAndGet();
        }
        long exposure = 0;
        if (exposureNs != null) {
            exposure = exposureNs;
        } else {
            withoutExposure.incrementAndGet();
        }
        try {
            sink.pushFrame(frameNumber, timestampNs, exposure, skew);
            pushed.incrementAndGet();
            return true;
        } catch (FrameUnavailableException e) {
            rejected.incrementAndGet();
            lastError = e;
        } catch (IllegalStateException e) {
            afterClose.incrementAndGet();
            lastError = e;
        } catch (RuntimeException e) {
            otherErrors.incrementAndGet();
            lastError = e;
        }
        return false;
    }

    private boolean geometryMatches(long frameNumber, int[] cropLtrb, Float zoomRatio, Integer mode) {
        boolean modeOff = mode != null ? mode == CameraMetadataConversion.DISTORTION_CORRECTION_MODE_OFF
                : distortionCorrectionOff;
        double[] crop = null;
        boolean cropOk = true;
        if (cropLtrb == null) {
            withoutCrop.incrementAndGet();
        } else {
            float zoom = zoomRatio != null ? zoomRatio : 1f;
            crop = CameraMetadataConversion.effectiveCrop(cropLtrb, zoom, cropSpace[0], cropSpace[1]);
            cropOk = crop != null && CameraMetadataConversion.maxDifference(crop, expectedCrop) <= tolerancePx;
        }
        if (cropOk && modeOff == distortionCorrectionOff) {
            inMismatch = false;
            return true;
        }
        geometryMismatches.incrementAndGet();
        boolean sameAsLast = inMismatch && sameCrop(crop, lastMismatch);
        inMismatch = true;
        lastMismatch = crop;
        if (!sameAsLast && listener != null) {
            try {
                listener.onGeometryChanged(frameNumber, crop, modeOff);
            } catch (RuntimeException e) {
                otherErrors.incrementAndGet();
                lastError = e;
            }
        }
        return false;
    }

    private boolean sameCrop(double[] a, double[] b) {
        if (a == null || b == null) {
            return a == b;
        }
        return CameraMetadataConversion.maxDifference(a, b) <= tolerancePx;
    }

    /** Counts an exception met outside {@link #onFrame} (reading the result). */
    void countError(RuntimeException e) {
        otherErrors.incrementAndGet();
        lastError = e;
    }

    /** Frames the sink took. */
    public long pushed() {
        return pushed.get();
    }

    /** Frames dropped for a missing {@code SENSOR_TIMESTAMP}. */
    public long droppedNoTimestamp() {
        return droppedNoTimestamp.get();
    }

    /** Frames dropped for a crop or distortion mode other than the configured one. */
    public long droppedGeometry() {
        return droppedGeometry.get();
    }

    /** Frames whose geometry was not the configured one (dropped or, with PUSH_ALL, pushed). */
    public long geometryMismatches() {
        return geometryMismatches.get();
    }

    /** Frames pushed without a rolling-shutter skew (the engine used its readout). */
    public long withoutSkew() {
        return withoutSkew.get();
    }

    /** Frames pushed without an exposure time (0 was pushed). */
    public long withoutExposure() {
        return withoutExposure.get();
    }

    /** Results without a crop region (taken as unchanged). */
    public long withoutCrop() {
        return withoutCrop.get();
    }

    /** Frames the engine refused ({@link FrameUnavailableException}, e.g. {@code BAD_FRAME}). */
    public long rejected() {
        return rejected.get();
    }

    /** Frames that arrived after the engine was closed. */
    public long afterClose() {
        return afterClose.get();
    }

    /** Other exceptions (of the sink or the listener). */
    public long otherErrors() {
        return otherErrors.get();
    }

    /** The last exception caught, or null. */
    public RuntimeException lastError() {
        return lastError;
    }
}
