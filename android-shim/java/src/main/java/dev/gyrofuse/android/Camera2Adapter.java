package dev.gyrofuse.android;

import android.graphics.Rect;
import android.hardware.camera2.CameraCharacteristics;
import android.util.Size;

import java.util.List;

/**
 * Reads a camera's {@link CameraCharacteristics} into a gyrofuse configuration. Thin: the values
 * are copied into a {@link CameraDescription} and every decision is taken by the plain
 * {@link CameraMetadataConversion}, which the host tests cover.
 *
 * <pre>{@code
 * CameraCharacteristics chars = cameraManager.getCameraCharacteristics(cameraId);
 * CameraMetadataConversion.CameraSetup setup = Camera2Adapter.toConfig(chars, new Size(1920, 1080),
 *         new CameraMetadataConversion.Options());
 * setup.config().patches = 14;                     // any other engine setting
 * GyroFuse engine = new GyroFuse(setup.config());
 * }</pre>
 *
 * <p>Keys (all in API 23): {@code LENS_INTRINSIC_CALIBRATION}, {@code LENS_POSE_ROTATION},
 * {@code SENSOR_INFO_PRE_CORRECTION_ACTIVE_ARRAY_SIZE}, {@code SENSOR_INFO_TIMESTAMP_SOURCE}
 * (API 23); {@code SENSOR_INFO_ACTIVE_ARRAY_SIZE}, {@code SENSOR_ORIENTATION},
 * {@code LENS_FACING} (API 21). {@code DISTORTION_CORRECTION_AVAILABLE_MODES} (API 28) is found
 * by its name among {@link CameraCharacteristics#getKeys()}, so this class runs on API 23.
 */
public final class Camera2Adapter {
    private Camera2Adapter() {}

    /** The values gyrofuse needs from {@code chars}, each null when absent. */
    public static CameraDescription describe(CameraCharacteristics chars) {
        if (chars == null) {
            throw new IllegalArgumentException("camera characteristics are null");
        }
        CameraDescription d = new CameraDescription();
        d.intrinsicCalibration = chars.get(CameraCharacteristics.LENS_INTRINSIC_CALIBRATION);
        d.preCorrectionActiveArray = ltrb(chars.get(CameraCharacteristics.SENSOR_INFO_PRE_CORRECTION_ACTIVE_ARRAY_SIZE));
        d.activeArray = ltrb(chars.get(CameraCharacteristics.SENSOR_INFO_ACTIVE_ARRAY_SIZE));
        d.sensorOrientation = chars.get(CameraCharacteristics.SENSOR_ORIENTATION);
        d.lensFacing = chars.get(CameraCharacteristics.LENS_FACING);
        d.poseRotation = chars.get(CameraCharacteristics.LENS_POSE_ROTATION);
        d.timestampSource = chars.get(CameraCharacteristics.SENSOR_INFO_TIMESTAMP_SOURCE);
        List<CameraCharacteristics.Key<?>> keys = chars.getKeys();
        if (keys != null) {
            for (CameraCharacteristics.Key<?> key : keys) {
                if (CameraMetadataConversion.KEY_DISTORTION_CORRECTION_MODES.equals(key.getName())) {
                    d.supportsDistortionCorrectionControl = true;
                }
            }
        }
        return d;
    }

    /**
     * The configuration for a stream of {@code streamSize} from the camera {@code chars}.
     *
     * @throws CameraMetadataException a missing or impossible key, with the override to use
     */
    public static CameraMetadataConversion.CameraSetup toConfig(CameraCharacteristics chars, Size streamSize,
            CameraMetadataConversion.Options options) {
        if (streamSize == null) {
            throw new IllegalArgumentException("stream size is null");
        }
        return CameraMetadataConversion.toConfig(describe(chars), streamSize.getWidth(), streamSize.getHeight(), options);
    }

    /** {@code r} as {@code {left, top, right, bottom}}, or null. */
    static int[] ltrb(Rect r) {
        return r == null ? null : new int[] {r.left, r.top, r.right, r.bottom};
    }
}
