package dev.gyrofuse.android;

/**
 * The camera's metadata cannot make a gyrofuse configuration: a key is missing, a value is
 * impossible, the camera is external, or its timestamps are on an unknown clock. Unchecked.
 * {@link #reason()} says which, {@link #key()} names the Camera2 key at fault (its string name,
 * for example {@code "android.lens.intrinsicCalibration"}), and the message says what to do
 * (usually which {@link CameraMetadataConversion.Options} override to set).
 *
 * <p>Plain Java: no Android class is involved, so the conversion is tested on the host JVM.
 */
public class CameraMetadataException extends RuntimeException {
    private static final long serialVersionUID = 1L;

    /** Why the metadata was refused. */
    public enum Reason {
        /** A key the configuration needs is absent (and no override was given). */
        MISSING_KEY,
        /** A key is present but its value is impossible (wrong length, not finite, out of range). */
        BAD_VALUE,
        /** {@code LENS_FACING_EXTERNAL}: the camera does not move with the phone's gyroscope. */
        EXTERNAL_CAMERA,
        /**
         * {@code SENSOR_INFO_TIMESTAMP_SOURCE_UNKNOWN} (or the key is absent): sensor timestamps
         * are not on the gyroscope's clock, and no explicit offset was given.
         */
        TIMESTAMP_SOURCE_UNKNOWN,
        /** An override or option given by the app is itself invalid. */
        BAD_OPTION,
    }

    private final Reason reason;
    private final String key;

    /** An exception of {@code reason} about Camera2 key {@code key} (null: no single key). */
    public CameraMetadataException(Reason reason, String key, String message) {
        super(message);
        this.reason = reason;
        this.key = key;
    }

    /** Why the metadata was refused. */
    public Reason reason() {
        return reason;
    }

    /** The Camera2 key name at fault, or null. */
    public String key() {
        return key;
    }
}
