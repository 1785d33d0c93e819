package dev.gyrofuse;

/**
 * An estimate of the gyro time offset and the rolling-shutter readout, as
 * {@link GyroFuse#syncEstimate()} gives it and {@link GyroFuse#syncApply(SyncEstimate)} takes it
 * (the C {@code gyrofuse_sync_estimate}). An immutable value: equal when every field is.
 */
public final class SyncEstimate {
    /** Gyro clock minus camera clock, ns (what {@code Config.gyroTimeOffsetNs} declares). */
    public final long gyroTimeOffsetNs;
    /** Rolling-shutter readout, first row to one past the last, ns. */
    public final long readoutNs;
    /** Frame pairs used. */
    public final long pairsUsed;
    /** Pairs held whose search window the gyro history no longer (or not yet) covers. */
    public final long pairsUncovered;
    /** Point matches used. */
    public final long pointsUsed;
    /** The offset's standard deviation, ns (a jackknife over up to 8 groups of pairs). */
    public final double offsetStdNs;
    /** The readout's standard deviation, ns (0 when the readout is not estimated). */
    public final double readoutStdNs;
    /** Share of the matches within 3 robust scales of their prediction. */
    public final double inlierFraction;
    /** RMS transfer error of those inliers, px. */
    public final double inlierRmsPx;
    /** RMS movement of the predictions per ms of offset, px: how much the motion told. */
    public final double sensitivityPxPerMs;

    /**
     * An estimate of these values; {@link GyroFuse#syncApply(SyncEstimate)} reads only the
     * offset and the readout, so a stored calibration may be applied as
     * {@code new SyncEstimate(offsetNs, readoutNs, 0, 0, 0, 0, 0, 0, 0, 0)}.
     */
    public SyncEstimate(long gyroTimeOffsetNs, long readoutNs, long pairsUsed, long pairsUncovered,
            long pointsUsed, double offsetStdNs, double readoutStdNs, double inlierFraction, double inlierRmsPx,
            double sensitivityPxPerMs) {
        this.gyroTimeOffsetNs = gyroTimeOffsetNs;
        this.readoutNs = readoutNs;
        this.pairsUsed = pairsUsed;
        this.pairsUncovered = pairsUncovered;
        this.pointsUsed = pointsUsed;
        this.offsetStdNs = offsetStdNs;
        this.readoutStdNs = readoutStdNs;
        this.inlierFraction = inlierFraction;
        this.inlierRmsPx = inlierRmsPx;
        this.sensitivityPxPerMs = sensitivityPxPerMs;
    }

    /** The estimate of the arrays ffi/src/jni/sync.rs writes (keep the order in sync). */
    static SyncEstimate of(long[] i, double[] r) {
        return new SyncEstimate(i[0], i[1], i[2], i[3], i[4], r[0], r[1], r[2], r[3], r[4]);
    }

    @Override
    public boolean equals(Object o) {
        if (!(o instanceof SyncEstimate)) {
            return false;
        }
        SyncEstimate e = (SyncEstimate) o;
        return gyroTimeOffsetNs == e.gyroTimeOffsetNs && readoutNs == e.readoutNs && pairsUsed == e.pairsUsed
                && pairsUncovered == e.pairsUncovered && pointsUsed == e.pointsUsed
                && Double.compare(offsetStdNs, e.offsetStdNs) == 0
                && Double.compare(readoutStdNs, e.readoutStdNs) == 0
                && Double.compare(inlierFraction, e.inlierFraction) == 0
                && Double.compare(inlierRmsPx, e.inlierRmsPx) == 0
                && Double.compare(sensitivityPxPerMs, e.sensitivityPxPerMs) == 0;
    }

    @Override
    public int hashCode() {
        long h = gyroTimeOffsetNs * 31 + readoutNs;
        h = h * 31 + pairsUsed;
        h = h * 31 + pointsUsed;
        h = h * 31 + Double.doubleToLongBits(offsetStdNs);
        return (int) (h ^ (h >>> 32));
    }

    @Override
    public String toString() {
        return "SyncEstimate{offset " + gyroTimeOffsetNs + " ns ± " + offsetStdNs + ", readout " + readoutNs
                + " ns ± " + readoutStdNs + ", " + pairsUsed + " pairs (" + pairsUncovered + " uncovered), "
                + pointsUsed + " points, inliers " + inlierFraction + " at " + inlierRmsPx + " px, sensitivity "
                + sensitivityPxPerMs + " px/ms}";
    }
}
