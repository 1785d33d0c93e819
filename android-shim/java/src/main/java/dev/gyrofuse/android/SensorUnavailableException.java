package dev.gyrofuse.android;

/**
 * The gyroscope cannot be listened to: the device has no sensor of the requested type, or the
 * sensor framework refused the registration (on Android 12+, rates above 200 Hz need the
 * {@code android.permission.HIGH_SAMPLING_RATE_SENSORS} permission). Unchecked.
 */
public class SensorUnavailableException extends RuntimeException {
    private static final long serialVersionUID = 1L;

    /** An exception with {@code message}. */
    public SensorUnavailableException(String message) {
        super(message);
    }

    /** An exception with {@code message} and its {@code cause}. */
    public SensorUnavailableException(String message, Throwable cause) {
        super(message, cause);
    }
}
