package dev.gyrofuse;

/**
 * Sync settings, the C {@code gyrofuse_sync_config}: plain mutable fields. Start from
 * {@link #defaults()} (the host tool's {@code gyrofuse sync} settings, planes up to 400 × 300).
 * {@link GyroFuse#GyroFuse(Config, SyncConfig)} checks every field (a bad one is an
 * {@link InvalidArgumentException} with {@link Result#BAD_CONFIG}), copies the values and
 * allocates the estimator, the tracker's buffers and a copy of the gyro history once (about
 * 1.9 MiB at 400 × 300 and the default history).
 */
public final class SyncConfig {
    /** The offset is searched in ± this around the current offset, ns (at most 1 s). */
    public long searchRangeNs;
    /** Spacing of the coarse grid over that range, ns (at most 1001 grid points). */
    public long searchStepNs;
    /** The readout to start from, ns; negative: the mean skew of the pairs' frames. */
    public long readoutStartNs;
    /** Largest luma plane {@link GyroFuse#syncAddLuma} takes, px. */
    public int maxPlaneWidth;
    /** See {@link #maxPlaneWidth}. */
    public int maxPlaneHeight;
    /** True: estimate the readout; false: keep the frames' skew. */
    public boolean estimateReadout;
    /** Fewest usable frame pairs, at least 2. */
    public int minPairs;
    /** Fewest usable point matches over all pairs. */
    public int minPoints;
    /** Solver iterations at most, 1..=100. */
    public int iterations;
    /** Most matches the tracker finds per pair, 1..=4096. */
    public int trackerMaxCorners;
    /**
     * True: the camera also travels (a walk, a drive); estimate one direction of travel and
     * measure each match across its epipolar line. False: rotation only.
     */
    public boolean estimateTranslation;
    /** Scale of the Cauchy loss on each match's transfer error, px. */
    public double robustScalePx;
    /** The readout stays within [min, max] × the start readout; the interval holds 1. */
    public double readoutMinFactor;
    /** See {@link #readoutMinFactor}. */
    public double readoutMaxFactor;
    /** Refuse ({@link Result#SYNC_MOTION_TOO_WEAK}) below this sensitivity, px per ms of offset. */
    public double minSensitivityPxPerMs;
    /** Refuse ({@link Result#SYNC_UNCERTAIN}) when the offset's deviation is above this, ns. */
    public double maxOffsetStdNs;

    /**
     * The defaults of {@code gyrofuse_sync_config_default()}, read from the native library (they
     * are the estimator's own, and follow it): planes up to 400 × 300.
     */
    public static SyncConfig defaults() {
        long[] s = GyroFuse.nativeDefaultSyncScalars();
        double[] r = GyroFuse.nativeDefaultSyncReals();
        SyncConfig c = new SyncConfig();
        c.searchRangeNs = s[0];
        c.searchStepNs = s[1];
        c.readoutStartNs = s[2];
        c.maxPlaneWidth = (int) s[3];
        c.maxPlaneHeight = (int) s[4];
        c.estimateReadout = s[5] != 0;
        c.minPairs = (int) s[6];
        c.minPoints = (int) s[7];
        c.iterations = (int) s[8];
        c.trackerMaxCorners = (int) s[9];
        c.estimateTranslation = s[10] != 0;
        c.robustScalePx = r[0];
        c.readoutMinFactor = r[1];
        c.readoutMaxFactor = r[2];
        c.minSensitivityPxPerMs = r[3];
        c.maxOffsetStdNs = r[4];
        return c;
    }

    /**
     * The integer fields in the order ffi/src/jni/sync.rs reads them (keep in sync):
     * searchRangeNs, searchStepNs, readoutStartNs, maxPlaneWidth, maxPlaneHeight,
     * estimateReadout (0 or 1), minPairs, minPoints, iterations, trackerMaxCorners,
     * estimateTranslation (0 or 1).
     */
    long[] packScalars() {
        return new long[] {
            searchRangeNs, searchStepNs, readoutStartNs, maxPlaneWidth, maxPlaneHeight, estimateReadout ? 1 : 0,
            minPairs, minPoints, iterations, trackerMaxCorners, estimateTranslation ? 1 : 0,
        };
    }

    /**
     * The real fields in the order ffi/src/jni/sync.rs reads them (keep in sync):
     * robustScalePx, readoutMinFactor, readoutMaxFactor, minSensitivityPxPerMs, maxOffsetStdNs.
     */
    double[] packReals() {
        return new double[] {robustScalePx, readoutMinFactor, readoutMaxFactor, minSensitivityPxPerMs, maxOffsetStdNs};
    }
}
