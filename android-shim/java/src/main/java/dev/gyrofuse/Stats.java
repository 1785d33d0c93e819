package dev.gyrofuse;

/** Push and history counters, as {@link GyroFuse#stats()} gives them (the C {@code gyrofuse_stats}). */
public final class Stats {
    /** Samples stored in the history. */
    public final long accepted;
    /** Exact repeats of a held sample, ignored. */
    public final long duplicates;
    /**
     * Samples refused: at push (negative time, non-finite or absurd rate, bad event record) or
     * at drain (out of order, conflicting duplicate).
     */
    public final long rejected;
    /** Oldest samples overwritten by the full history. */
    public final long droppedOldest;
    /** Samples dropped because the sensor queue was full. */
    public final long queueDropped;
    /** Accepted samples that followed a gap above {@code maxGapNs}. */
    public final long gaps;
    /** Longest spacing between consecutive accepted samples, ns. */
    public final long longestSpacingNs;
    /** Samples in the history now. */
    public final long held;
    /** Frames remembered now (at most 64). */
    public final long framesHeld;

    /** The nine counters in field order (the order ffi/src/jni writes them: keep in sync). */
    Stats(long[] v) {
        accepted = v[0];
        duplicates = v[1];
        rejected = v[2];
        droppedOldest = v[3];
        queueDropped = v[4];
        gaps = v[5];
        longestSpacingNs = v[6];
        held = v[7];
        framesHeld = v[8];
    }

    /** The number of counters. */
    static final int COUNT = 9;

    @Override
    public String toString() {
        return "Stats{accepted=" + accepted + ", duplicates=" + duplicates + ", rejected=" + rejected
                + ", droppedOldest=" + droppedOldest + ", queueDropped=" + queueDropped + ", gaps=" + gaps
                + ", longestSpacingNs=" + longestSpacingNs + ", held=" + held + ", framesHeld=" + framesHeld + "}";
    }
}
