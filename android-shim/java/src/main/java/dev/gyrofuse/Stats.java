package dev.gyrofuse;

/** Push and history counters, as {@link GyroFuse#stats()} gives them (the C {@code gyrofuse_stats}). */
public final class Stats {
    /** Samples stored in the history. */
    public final long accepted;
    /** Exact repeats of a held sample, ignored. */
    public final long duplicates;
    /**
     * Samples refused: at push (negative time, non-finite or absurd rate, implausible time, bad
     * event record) or at drain (out of order, conflicting duplicate).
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
    /** Push calls refused because another thread was pushing at the same time (nothing queued). */
    public final long concurrentPushes;
    /** Samples refused as outside the plausibility window (also counted in {@link #rejected}). */
    public final long implausible;
    /** Times the native queue's indices were found impossible and the queue emptied (a bug). */
    public final long queueResets;
    /** {@link GyroFuse#reset()} calls. */
    public final long resets;

    /** The thirteen counters in field order (the order ffi/src/jni writes them: keep in sync). */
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
        concurrentPushes = v[9];
        implausible = v[10];
        queueResets = v[11];
        resets = v[12];
    }

    /** The number of counters. */
    static final int COUNT = 13;

    @Override
    public String toString() {
        return "Stats{accepted=" + accepted + ", duplicates=" + duplicates + ", rejected=" + rejected
                + ", droppedOldest=" + droppedOldest + ", queueDropped=" + queueDropped + ", gaps=" + gaps
                + ", longestSpacingNs=" + longestSpacingNs + ", held=" + held + ", framesHeld=" + framesHeld + ", concurrentPushes=" + concurrentPushes
                + ", implausible=" + implausible + ", queueResets=" + queueResets + ", resets=" + resets + "}";
    }
}
