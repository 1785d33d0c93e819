package dev.gyrofuse;

import java.util.concurrent.atomic.AtomicInteger;
import java.util.concurrent.atomic.AtomicLong;

/**
 * {@link GyroFuse} under abuse from the JVM (issue 24), run by ffi/tests/jvm.rs with
 * {@code -Xcheck:jni} after {@link ReplayTest}.
 *
 * <ol>
 *   <li>Two Java threads call {@code pushGyro} at once while a third asks for {@code stats()},
 *       then {@code close()} races them: this used to hang the engine (and {@code close()} spun
 *       on it). A watchdog thread ends a hung run with exit status 3. Every push either returns
 *       or throws {@link GyroRejectedException} with {@link Result#GYRO_CONCURRENT_PRODUCER} or
 *       {@link Result#GYRO_QUEUE_FULL}, and the statistics account for every sample.
 *   <li>One sample at {@code Long.MAX_VALUE} among good ones: refused with
 *       {@link Result#GYRO_IMPLAUSIBLE_TIME}, the rest kept; {@link GyroFuse#reset()} after a
 *       clock jump back.
 * </ol>
 *
 * Prints "AbuseTest: every check passed" and exits 0, or names each failed check and exits 1.
 */
public final class AbuseTest {
    static final int PUSHES = 20000;
    static final long WATCHDOG_MS = 120_000;

    private AbuseTest() {}

    static Config config() {
        Config c = Config.defaults();
        c.streamWidth = 800;
        c.streamHeight = 600;
        c.intrinsicsAtStreamSize = true;
        c.streamIntrinsics = new double[] {573.8534, 575.0448, 406.0101, 309.0112, -0.6974};
        c.sensorOrientation = 90;
        c.readoutNs = 33_312_000;
        return c;
    }

    static void twoProducers() throws InterruptedException {
        final GyroFuse g = new GyroFuse(config());
        final AtomicLong queued = new AtomicLong();
        final AtomicLong full = new AtomicLong();
        final AtomicLong refused = new AtomicLong();
        final AtomicLong implausible = new AtomicLong();
        final AtomicInteger other = new AtomicInteger();
        final AtomicInteger done = new AtomicInteger();
        Thread[] producers = new Thread[2];
        for (int k = 0; k < 2; k++) {
            final long parity = k;
            producers[k] = new Thread(() -> {
                for (long i = 0; i < PUSHES; i++) {
                    try {
                        g.pushGyro((2 * i + parity) * 500_000, 0f, 0.1f, 0f);
                        queued.incrementAndGet();
                    } catch (GyroRejectedException e) {
                        if (e.result() == Result.GYRO_CONCURRENT_PRODUCER) {
                            refused.incrementAndGet();
                            Thread.yield();
                        } else if (e.result() == Result.GYRO_QUEUE_FULL) {
                            full.incrementAndGet();
                        } else if (e.result() == Result.GYRO_IMPLAUSIBLE_TIME) {
                            // This producer's refused pushes still advanced its clock: after 1 s
                            // of them its next sample leads everything queued by more than the
                            // plausibility window.
                            implausible.incrementAndGet();
                        } else {
                            other.incrementAndGet();
                        }
                    }
                }
                done.incrementAndGet();
            });
            producers[k].start();
        }
        Thread consumer = new Thread(() -> {
            while (done.get() < 2) {
                g.stats();
            }
        });
        consumer.start();
        for (Thread t : producers) {
            t.join();
        }
        consumer.join();
        Stats s = g.stats();
        ReplayTest.check(other.get() == 0, "pushes failed otherwise: " + other.get());
        ReplayTest.check(queued.get() + full.get() + refused.get() + implausible.get() == 2 * PUSHES,
                "every push accounted for");
        ReplayTest.check(s.concurrentPushes == refused.get(), s + " vs " + refused.get() + " refused");
        ReplayTest.check(s.queueDropped == full.get(), s + " vs " + full.get() + " full");
        ReplayTest.check(s.implausible == implausible.get(), s + " vs " + implausible.get() + " implausible");
        // The implausible samples are counted as rejected at push, the queued ones at drain.
        ReplayTest.check(s.accepted + s.duplicates + s.rejected == queued.get() + implausible.get(),
                s + " vs " + queued.get() + " queued");
        ReplayTest.check(s.queueResets == 0, "queue resets: " + s);
        System.out.println("AbuseTest: two producers: " + queued.get() + " queued, " + refused.get()
                + " refused as concurrent, " + full.get() + " dropped, " + implausible.get() + " implausible");

        // close() while both push again: it must return, and the pushes then fail cleanly.
        for (int k = 0; k < 2; k++) {
            final long base = (2 * PUSHES + 10L * k) * 500_000;
            producers[k] = new Thread(() -> {
                try {
                    for (long i = 0; ; i++) {
                        try {
                            g.pushGyro(base + i * 1_000_000, 0f, 0f, 0f);
                        } catch (GyroRejectedException e) {
                            Thread.yield();
                        }
                    }
                } catch (IllegalStateException closed) {
                    // the engine was closed under the loop: the expected way out
                }
            });
            producers[k].start();
        }
        Thread.sleep(50);
        g.close();
        for (Thread t : producers) {
            t.join();
        }
    }

    static void farFuture() {
        try (GyroFuse g = new GyroFuse(config())) {
            for (long i = 0; i < 100; i++) {
                g.pushGyro(i * 1_000_000, 0f, 0f, 0f);
            }
            ReplayTest.expect(GyroRejectedException.class, Result.GYRO_IMPLAUSIBLE_TIME, "Long.MAX_VALUE",
                    () -> g.pushGyro(Long.MAX_VALUE, 0f, 0f, 0f));
            for (long i = 100; i < 300; i++) {
                g.pushGyro(i * 1_000_000, 0f, 0f, 0f);
            }
            Stats s = g.stats();
            ReplayTest.check(s.accepted == 300 && s.rejected == 1 && s.implausible == 1, "far future: " + s);
            g.pushFrame(1, 50_000_000, 5_000_000, -1);
            g.pushFrame(2, 83_333_333, 5_000_000, -1);
            ReplayTest.check(g.homographies(1, 2).length == 9 * 14, "a pair after the far-future sample");
            g.reset();
            s = g.stats();
            ReplayTest.check(s.held == 0 && s.framesHeld == 0 && s.resets == 1, "after reset: " + s);
            g.pushGyro(5_000_000, 0f, 0f, 0f);
            ReplayTest.check(g.stats().held == 1, "a sample before the old ones, after reset");
        }
    }

    public static void main(String[] args) throws InterruptedException {
        Thread watchdog = new Thread(() -> {
            try {
                Thread.sleep(WATCHDOG_MS);
                System.err.println("AbuseTest: watchdog: still running after " + WATCHDOG_MS + " ms (a hang)");
                Runtime.getRuntime().halt(3);
            } catch (InterruptedException e) {
                // finished in time
            }
        });
        watchdog.setDaemon(true);
        watchdog.start();
        twoProducers();
        farFuture();
        watchdog.interrupt();
        if (ReplayTest.failures() > 0) {
            System.err.println("AbuseTest: " + ReplayTest.failures() + " checks failed");
            System.exit(1);
        }
        System.out.println("AbuseTest: every check passed");
    }
}
