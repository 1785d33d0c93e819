package dev.gyrofuse;

import java.util.concurrent.atomic.AtomicBoolean;
import java.util.concurrent.atomic.AtomicInteger;
import java.util.concurrent.locks.LockSupport;

/**
 * A native object's handle with the in-flight guard that makes {@code close()} safe from any
 * thread: every native call runs between {@link #enter()} and {@link #exit()}; {@link #close()}
 * refuses new calls, waits for the calls in flight to return, then frees the handle once.
 * The guard is lock-free (an atomic increment and decrement and a volatile read), so a
 * wait-free native call stays wait-free while the object is open.
 */
abstract class NativeHandle {
    /** The native object (a Rust {@code Box}); freed once, by {@link #close()}. */
    private final long handle;
    /** What the object is, for the message of a call after close ("GyroFuse engine"). */
    private final String what;
    /** Calls between {@link #enter()} and {@link #exit()}: {@link #close()} waits for 0. */
    private final AtomicInteger inFlight = new AtomicInteger();
    /** Set by {@link #close()} before it waits: {@link #enter()} refuses calls from then on. */
    private volatile boolean closed;
    /** Whether {@link #handle} was freed (set once, by the close that frees it). */
    private final AtomicBoolean freed = new AtomicBoolean();

    NativeHandle(long handle, String what) {
        this.handle = handle;
        this.what = what;
    }

    /** Frees the native object; called once, with no call in flight. */
    abstract void free(long handle);

    /** Enters a native call: the handle, or {@link IllegalStateException} once closed. Pair with {@link #exit()}. */
    final long enter() {
        inFlight.incrementAndGet();
        if (closed) {
            inFlight.decrementAndGet();
            throw new IllegalStateException(what + " is closed");
        }
        return handle;
    }

    /** Leaves a native call entered with {@link #enter()} (in a {@code finally}). */
    final void exit() {
        inFlight.decrementAndGet();
    }

    /**
     * Refuses new calls, waits for those in flight, frees the object once. Idempotent; a second
     * close racing the first may return before the first has freed the object.
     */
    final void close() {
        closed = true;
        // Dekker-style with enter(): a caller increments inFlight then reads closed, this writes
        // closed then reads inFlight (all sequentially consistent), so either the caller sees
        // closed and backs out, or this sees its count and waits for its exit().
        for (int spins = 0; inFlight.get() != 0; spins++) {
            if (spins < 1000) {
                Thread.yield();
            } else {
                LockSupport.parkNanos(50_000L);
            }
        }
        if (freed.compareAndSet(false, true)) {
            free(handle);
        }
    }
}
