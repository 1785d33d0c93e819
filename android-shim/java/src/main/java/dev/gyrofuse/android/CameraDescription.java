package dev.gyrofuse.android;

/**
 * The values of a camera's {@code CameraCharacteristics} that gyrofuse needs, as Camera2 gives
 * them, each null when the key is absent. {@link Camera2Adapter#describe} fills it from a real
 * {@code CameraCharacteristics}; tests and apps with their own metadata source fill it by hand.
 *
 * <p>Rectangles are Camera2's {@code android.graphics.Rect} as {@code {left, top, right,
 * bottom}} (right and bottom exclusive), NOT the {@code {left, top, width, height}} of the
 * NDK's {@code int32[4]} and of {@link dev.gyrofuse.Config}; {@link CameraMetadataConversion}
 * converts them.
 */
public final class CameraDescription {
    /** {@code LENS_FACING_FRONT}. */
    public static final int LENS_FACING_FRONT = 0;
    /** {@code LENS_FACING_BACK}. */
    public static final int LENS_FACING_BACK = 1;
    /** {@code LENS_FACING_EXTERNAL} (API 23). */
    public static final int LENS_FACING_EXTERNAL = 2;
    /** {@code SENSOR_INFO_TIMESTAMP_SOURCE_UNKNOWN}. */
    public static final int TIMESTAMP_SOURCE_UNKNOWN = 0;
    /** {@code SENSOR_INFO_TIMESTAMP_SOURCE_REALTIME}: the clock of {@code SensorEvent.timestamp}. */
    public static final int TIMESTAMP_SOURCE_REALTIME = 1;

    /** {@code android.lens.intrinsicCalibration} {@code [fx, fy, cx, cy, s]}, pre-correction array px (API 23). */
    public float[] intrinsicCalibration;
    /** {@code android.sensor.info.preCorrectionActiveArraySize}, {@code {l, t, r, b}} in the pixel array (API 23). */
    public int[] preCorrectionActiveArray;
    /** {@code android.sensor.info.activeArraySize}, {@code {l, t, r, b}} in the pixel array. */
    public int[] activeArray;
    /** {@code android.sensor.orientation}, degrees. */
    public Integer sensorOrientation;
    /** {@code android.lens.facing}: {@link #LENS_FACING_FRONT}, {@link #LENS_FACING_BACK} or {@link #LENS_FACING_EXTERNAL}. */
    public Integer lensFacing;
    /** {@code android.lens.poseRotation} {@code [x, y, z, w]} (API 23). */
    public float[] poseRotation;
    /** {@code android.sensor.info.timestampSource} (API 23). */
    public Integer timestampSource;
    /**
     * Whether the camera lists {@code android.distortionCorrection.availableModes} (API 28): only
     * then can {@code android.distortionCorrection.mode} be OFF, which moves the crop region and
     * the output into pre-correction array coordinates.
     */
    public boolean supportsDistortionCorrectionControl;
}
