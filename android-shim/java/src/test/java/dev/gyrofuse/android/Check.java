package dev.gyrofuse.android;

import java.util.Arrays;

/**
 * The host tests' assertions (no JUnit offline): each failed check prints its name and what
 * differed; {@link #exitStatus()} is non-zero when any failed.
 */
final class Check {
    private static int checks;
    private static int failures;

    private Check() {}

    interface Body {
        void run() throws Exception;
    }

    /** Runs one named test; an exception it throws is a failure. */
    static void test(String name, Body body) {
        int before = failures;
        try {
            body.run();
        } catch (Throwable t) {
            fail(name + ": threw " + t);
        }
        System.out.println((failures == before ? "ok   " : "FAIL ") + name);
    }

    static void isTrue(boolean condition, String what) {
        checks++;
        if (!condition) {
            fail(what);
        }
    }

    static void eq(long expected, long actual, String what) {
        checks++;
        if (expected != actual) {
            fail(what + ": expected " + expected + ", got " + actual);
        }
    }

    static void eq(Object expected, Object actual, String what) {
        checks++;
        if (expected == null ? actual != null : !expected.equals(actual)) {
            fail(what + ": expected " + expected + ", got " + actual);
        }
    }

    static void near(double expected, double actual, double tolerance, String what) {
        checks++;
        if (!(Math.abs(expected - actual) <= tolerance)) {
            fail(what + ": expected " + expected + " ± " + tolerance + ", got " + actual);
        }
    }

    static void near(double[] expected, double[] actual, double tolerance, String what) {
        checks++;
        boolean ok = actual != null && expected.length == actual.length;
        for (int i = 0; ok && i < expected.length; i++) {
            ok = Math.abs(expected[i] - actual[i]) <= tolerance;
        }
        if (!ok) {
            fail(what + ": expected " + Arrays.toString(expected) + " ± " + tolerance + ", got "
                    + Arrays.toString(actual));
        }
    }

    static void near(double[][] expected, double[][] actual, double tolerance, String what) {
        for (int i = 0; i < expected.length; i++) {
            near(expected[i], actual[i], tolerance, what + " row " + i);
        }
    }

    /** Runs {@code body}, which must throw a {@link CameraMetadataException} of {@code reason} about {@code key}. */
    static CameraMetadataException refuses(CameraMetadataException.Reason reason, String key, Runnable body,
            String what) {
        checks++;
        try {
            body.run();
        } catch (CameraMetadataException e) {
            if (e.reason() != reason || (key == null ? e.key() != null : !key.equals(e.key()))) {
                fail(what + ": expected " + reason + " about " + key + ", got " + e.reason() + " about " + e.key()
                        + " (" + e.getMessage() + ")");
            }
            return e;
        }
        fail(what + ": expected CameraMetadataException " + reason + ", nothing was thrown");
        return null;
    }

    static void fail(String message) {
        failures++;
        System.out.println("    failed: " + message);
    }

    /** 0 when every check passed, 1 otherwise; prints the totals. */
    static int exitStatus() {
        System.out.println(checks + " checks, " + failures + " failures");
        return failures == 0 && checks > 0 ? 0 : 1;
    }
}
