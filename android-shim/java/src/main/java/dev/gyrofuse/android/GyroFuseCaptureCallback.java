package dev.gyrofuse.android;

import android.graphics.Rect;
import android.hardware.camera2.CameraCaptureSession;
import android.hardware.camera2.CameraCharacteristics;
import android.hardware.camera2.CaptureRequest;
import android.hardware.camera2.CaptureResult;
import android.hardware.camera2.TotalCaptureResult;

import dev.gyrofuse.GyroFuse;

import java.util.List;

/**
 * Feeds Camera2 capture results into a gyrofuse engine: {@link #onCaptureCompleted} pushes
 * {@code getFrameNumber()}, {@code SENSOR_TIMESTAMP}, {@code SENSOR_EXPOSURE_TIME} and
 * {@code SENSOR_ROLLING_SHUTTER_SKEW} (absent: -1, the engine's {@code readoutNs}) with
 * {@link GyroFuse#pushFrame}, after checking the result's {@code SCALER_CROP_REGION},
 * {@code CONTROL_ZOOM_RATIO} (API 30) and {@code DISTORTION_CORRECTION_MODE} (API 28) against the
 * configured geometry ({@link FrameForwarder} says what happens to frames that differ). Never
 * throws into the camera framework; everything is counted in {@link #forwarder()}.
 *
 * <pre>{@code
 * GyroFuseCaptureCallback frames = new GyroFuseCaptureCallback(engine, chars, setup);
 * session.setRepeatingRequest(request, frames, cameraHandler);
 * }</pre>
 *
 * An app with its own {@code CaptureCallback} calls {@link #onCaptureResult(CaptureResult)} from
 * its {@code onCaptureCompleted}, or extends this class and calls {@code super}.
 *
 * <p>Threads: results come on the handler given to the session; the engine's frame and
 * compute calls may come from any thread (the engine serialises them). The frame number is the
 * key of {@link GyroFuse#homographies(long, long)} and {@link GyroFuse#field}: match an
 * {@code Image} to its frame through {@code Image.getTimestamp() == SENSOR_TIMESTAMP}.
 *
 * <p>API 30's zoom-ratio and API 28's distortion-mode keys are not in the API 23 jar: they are
 * looked up once, by name, among {@link CameraCharacteristics#getAvailableCaptureResultKeys()},
 * so the class runs on API 23 and uses them where the device has them.
 */
public class GyroFuseCaptureCallback extends CameraCaptureSession.CaptureCallback {
    private final FrameForwarder forwarder;
    private final CaptureResult.Key<?> zoomRatioKey;
    private final CaptureResult.Key<?> distortionModeKey;

    /** Frames of the camera {@code chars}, configured as {@code setup}, into {@code engine}; default crop policy. */
    public GyroFuseCaptureCallback(GyroFuse engine, CameraCharacteristics chars,
            CameraMetadataConversion.CameraSetup setup) {
        this(sinkOf(engine), chars, setup, FrameForwarder.CropPolicy.DROP_MISMATCHED, 2.0, null);
    }

    /**
     * Frames into any {@link FrameSink}, with a crop policy, a tolerance in array px and a
     * geometry listener (null: none); see {@link FrameForwarder}.
     */
    public GyroFuseCaptureCallback(FrameSink sink, CameraCharacteristics chars,
            CameraMetadataConversion.CameraSetup setup, FrameForwarder.CropPolicy policy, double tolerancePx,
            FrameForwarder.GeometryListener listener) {
        if (chars == null) {
            throw new IllegalArgumentException("camera characteristics are null");
        }
        this.forwarder = new FrameForwarder(sink, setup, policy, tolerancePx, listener);
        CaptureResult.Key<?> zoom = null;
        CaptureResult.Key<?> distortion = null;
        List<CaptureResult.Key<?>> keys = chars.getAvailableCaptureResultKeys();
        if (keys != null) {
            for (CaptureResult.Key<?> key : keys) {
                String name = key.getName();
                if (CameraMetadataConversion.KEY_ZOOM_RATIO.equals(name)) {
                    zoom = key;
                } else if (CameraMetadataConversion.KEY_DISTORTION_CORRECTION_MODE.equals(name)) {
                    distortion = key;
                }
            }
        }
        this.zoomRatioKey = zoom;
        this.distortionModeKey = distortion;
    }

    private static FrameSink sinkOf(final GyroFuse engine) {
        if (engine == null) {
            throw new IllegalArgumentException("engine is null");
        }
        // An anonymous class, not a method reference: see GyroSensorListener.sinkOf.
        return new FrameSink() {
            @Override
            public void pushFrame(long frameNumber, long timestampNs, long exposureNs, long rollingShutterSkewNs) {
                engine.pushFrame(frameNumber, timestampNs, exposureNs, rollingShutterSkewNs);
            }
        };
    }

    /** Camera thread (called by the framework): {@link #onCaptureResult(CaptureResult)}. */
    @Override
    public void onCaptureCompleted(CameraCaptureSession session, CaptureRequest request, TotalCaptureResult result) {
        onCaptureResult(result);
    }

    /**
     * Pushes one capture result's frame. Never throws.
     *
     * @return whether the engine took the frame
     */
    public boolean onCaptureResult(CaptureResult result) {
        if (result == null) {
            return false;
        }
        try {
            return forward(result);
        } catch (RuntimeException e) {
            // A broken metadata entry must not reach the camera framework's thread.
            forwarder.countError(e);
            return false;
        }
    }

    private boolean forward(CaptureResult result) {
        Rect crop = result.get(CaptureResult.SCALER_CROP_REGION);
        Float zoom = null;
        if (zoomRatioKey != null) {
            Object v = result.get(zoomRatioKey);
            if (v instanceof Float) {
                zoom = (Float) v;
            }
        }
        Integer mode = null;
        if (distortionModeKey != null) {
            Object v = result.get(distortionModeKey);
            if (v instanceof Integer) {
                mode = (Integer) v;
            }
        }
        return forwarder.onFrame(result.getFrameNumber(), result.get(CaptureResult.SENSOR_TIMESTAMP),
                result.get(CaptureResult.SENSOR_EXPOSURE_TIME), result.get(CaptureResult.SENSOR_ROLLING_SHUTTER_SKEW),
                Camera2Adapter.ltrb(crop), zoom, mode);
    }

    /** The counters: frames pushed, dropped (no timestamp, other geometry), defaults used, errors. */
    public FrameForwarder forwarder() {
        return forwarder;
    }
}
