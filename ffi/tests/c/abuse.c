/* The C ABI under abuse (issue 24), one finding per part:
 *
 *   abuse               parts 1-4, built with AddressSanitizer and UndefinedBehaviorSanitizer
 *   abuse --after-free  part 5, built without sanitizers (it reads freed memory on purpose)
 *
 * 1. Two threads push gyro samples into one engine at once while a third asks for statistics
 *    and homographies. This used to leave the queue's head behind its tail and hang every
 *    compute call for good; a watchdog (alarm) turns a hang into a failure. Every push must be
 *    OK, QUEUE_FULL or CONCURRENT_PRODUCER, and the statistics must account for every sample.
 * 2. 100 good samples, one at t = INT64_MAX, 200 good ones: the far one is refused at push
 *    (IMPLAUSIBLE_TIME), the rest accepted, and a pair in them is computed (it was GAP); a
 *    clock jump back is cured by gyrofuse_engine_reset.
 * 3. Aliasing: `written` inside `out` (it used to return OK and corrupt out[5]), `out` of
 *    gyrofuse_engine_new inside the config.
 * 4. A config with gyro_time_offset_ns = INT64_MAX (it was accepted, then every frame refused);
 *    a pointer to zeroed memory passed as an engine.
 * 5. A second gyrofuse_engine_free and a push after free: GYROFUSE_BAD_HANDLE (best effort: the
 *    magic word is cleared on free and the freed block is not reused here).
 * Exit status 0 = every check passed; prints "abuse ok" last. */
#define _POSIX_C_SOURCE 200809L
#include "recording.h" /* CHECK, EXPECT, failures */

#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define PUSHES 20000
#define WATCHDOG_S 120


/* The Mi CC9's camera, as stress.c's mi_cc9_config. */
static gyrofuse_config config(void) {
    gyrofuse_config c = gyrofuse_config_default();
    const double k[5] = {573.8534, 575.0448, 406.0101, 309.0112, -0.6974};
    c.stream_width = 800;
    c.stream_height = 600;
    c.intrinsics_at_stream_size = 1;
    memcpy(c.stream_intrinsics, k, sizeof k);
    c.sensor_orientation = 90;
    c.readout_ns = 33312000;
    return c;
}

static gyrofuse_engine *new_engine(void) {
    gyrofuse_config c = config();
    gyrofuse_engine *e = NULL;
    EXPECT(gyrofuse_engine_new(&c, &e), GYROFUSE_OK);
    if (!e) exit(1);
    return e;
}

static gyrofuse_result push_ms(gyrofuse_engine *e, int64_t from, int64_t to) {
    gyrofuse_result first = GYROFUSE_OK;
    int64_t i;
    for (i = from; i < to; i++) {
        int64_t t = i * 1000000;
        const float r[3] = {0.01f, 0.2f, -0.05f};
        gyrofuse_result code = gyrofuse_engine_push_gyro(e, &t, r, 1);
        if (first == GYROFUSE_OK) first = code;
    }
    return first;
}

/* ---- 1. two producers ------------------------------------------------------------------- */

typedef struct {
    gyrofuse_engine *e;
    int64_t parity;
    uint64_t ok, full, refused, implausible, other;
} producer;

static atomic_int producers_done;

static void *produce(void *arg) {
    producer *p = (producer *)arg;
    int64_t i;
    for (i = 0; i < PUSHES; i++) {
        int64_t t = (2 * i + p->parity) * 500000;
        const float r[3] = {0.0f, 0.1f, 0.0f};
        gyrofuse_result code = gyrofuse_engine_push_gyro(p->e, &t, r, 1);
        if (code == GYROFUSE_OK) {
            p->ok++;
        } else if (code == GYROFUSE_GYRO_QUEUE_FULL) {
            p->full++;
        } else if (code == GYROFUSE_GYRO_CONCURRENT_PRODUCER) {
            p->refused++;
            sched_yield(); /* let the other producer out, so that the two interleave */
        } else if (code == GYROFUSE_GYRO_IMPLAUSIBLE_TIME) {
            /* This producer's refused pushes still advanced its clock: after 1 s of them its
             * next sample leads everything queued by more than the plausibility window. */
            p->implausible++;
        } else {
            p->other++;
        }
    }
    producers_done++;
    return NULL;
}

static void *consume(void *arg) {
    gyrofuse_engine *e = (gyrofuse_engine *)arg;
    gyrofuse_stats s;
    double h[14 * 9];
    size_t n;
    while (producers_done < 2) {
        EXPECT(gyrofuse_engine_stats(e, &s), GYROFUSE_OK);
        (void)gyrofuse_engine_homographies(e, 1, 2, h, 14 * 9, &n);
    }
    return NULL;
}

static void two_producers(void) {
    gyrofuse_engine *e = new_engine();
    producer p[2];
    pthread_t threads[3];
    gyrofuse_stats s;
    uint64_t ok, full, refused, implausible;
    int i;

    memset(p, 0, sizeof p);
    for (i = 0; i < 2; i++) {
        p[i].e = e;
        p[i].parity = i;
        CHECK(pthread_create(&threads[i], NULL, produce, &p[i]) == 0);
    }
    CHECK(pthread_create(&threads[2], NULL, consume, e) == 0);
    for (i = 0; i < 3; i++) pthread_join(threads[i], NULL);
    ok = p[0].ok + p[1].ok;
    full = p[0].full + p[1].full;
    refused = p[0].refused + p[1].refused;
    implausible = p[0].implausible + p[1].implausible;
    CHECK(p[0].other + p[1].other == 0);
    CHECK(ok + full + refused + implausible == 2 * PUSHES);
    EXPECT(gyrofuse_engine_stats(e, &s), GYROFUSE_OK);
    CHECK(s.concurrent_pushes == refused);
    CHECK(s.queue_dropped == full);
    CHECK(s.implausible == implausible);
    /* The implausible samples are counted as rejected at push, the queued ones at drain. */
    CHECK(s.accepted + s.duplicates + s.rejected == ok + implausible);
    CHECK(s.queue_resets == 0);
    if (s.accepted + s.duplicates + s.rejected != ok + implausible) {
        fprintf(stderr, "accepted %llu duplicates %llu rejected %llu held %llu\n", (unsigned long long)s.accepted,
                (unsigned long long)s.duplicates, (unsigned long long)s.rejected, (unsigned long long)s.held);
    }
    printf("producer 0: %llu ok %llu refused; producer 1: %llu ok %llu refused\n", (unsigned long long)p[0].ok, (unsigned long long)p[0].refused, (unsigned long long)p[1].ok, (unsigned long long)p[1].refused);
    printf("two producers: %llu queued, %llu refused as concurrent, %llu dropped (queue full), %llu implausible\n",
           (unsigned long long)ok, (unsigned long long)refused, (unsigned long long)full,
           (unsigned long long)implausible);
    /* Still working: a later sample is taken. */
    EXPECT(push_ms(e, PUSHES, PUSHES + 1), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_free(e), GYROFUSE_OK);
}

/* ---- 2. far future, reset ---------------------------------------------------------------- */

static void far_future(void) {
    gyrofuse_engine *e = new_engine();
    gyrofuse_stats s;
    int64_t t = INT64_MAX;
    const float r[3] = {0, 0, 0};
    double h[14 * 9];
    size_t n = 0;

    EXPECT(push_ms(e, 0, 100), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_push_gyro(e, &t, r, 1), GYROFUSE_GYRO_IMPLAUSIBLE_TIME);
    EXPECT(push_ms(e, 100, 300), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_stats(e, &s), GYROFUSE_OK);
    CHECK(s.accepted == 300 && s.rejected == 1 && s.implausible == 1);
    EXPECT(gyrofuse_engine_push_frame(e, 1, 50000000, 5000000, -1), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_push_frame(e, 2, 83333333, 5000000, -1), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_homographies(e, 1, 2, h, 14 * 9, &n), GYROFUSE_OK);
    CHECK(n == 14 * 9);

    /* The clock jumps back: out of order until a reset. */
    EXPECT(push_ms(e, 10, 20), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_stats(e, &s), GYROFUSE_OK);
    CHECK(s.accepted == 300 && s.rejected + s.duplicates == 11);
    EXPECT(gyrofuse_engine_reset(e), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_reset(NULL), GYROFUSE_NULL_POINTER);
    EXPECT(push_ms(e, 10, 200), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_stats(e, &s), GYROFUSE_OK);
    CHECK(s.held == 190 && s.frames_held == 0 && s.resets == 1 && s.accepted == 490);
    EXPECT(gyrofuse_engine_free(e), GYROFUSE_OK);
}

/* ---- 3. aliasing ------------------------------------------------------------------------- */

static void aliasing(void) {
    gyrofuse_engine *e = new_engine();
    double h[14 * 9];
    size_t i, n = 0;
    gyrofuse_config c = config();

    EXPECT(push_ms(e, 0, 200), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_push_frame(e, 1, 10000000, 5000000, -1), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_push_frame(e, 2, 43333333, 5000000, -1), GYROFUSE_OK);
    for (i = 0; i < 14 * 9; i++) h[i] = 7.0;
    EXPECT(gyrofuse_engine_homographies(e, 1, 2, h, 14 * 9, (size_t *)(void *)&h[5]), GYROFUSE_BAD_BUFFER);
    for (i = 0; i < 14 * 9; i++) CHECK(h[i] == 7.0);
    EXPECT(gyrofuse_engine_homographies(e, 1, 2, h, 14 * 9, &n), GYROFUSE_OK);
    CHECK(n == 14 * 9 && h[8] == 1.0);
    EXPECT(gyrofuse_engine_free(e), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_new(&c, (gyrofuse_engine **)(void *)&c), GYROFUSE_BAD_BUFFER);
}

/* ---- 4. configs that fail every later call, handles that are no engine --------------------- */

static void bad_config_and_handles(void) {
    gyrofuse_config c = config();
    gyrofuse_engine *e = NULL;
    uint64_t fake[64];
    gyrofuse_stats s;
    int64_t t = 1;
    const float r[3] = {0, 0, 0};

    c.gyro_time_offset_ns = INT64_MAX;
    EXPECT(gyrofuse_engine_new(&c, &e), GYROFUSE_BAD_CONFIG);
    CHECK(e == NULL);
    c.gyro_time_offset_ns = -GYROFUSE_MAX_TIME_OFFSET_NS - 1;
    EXPECT(gyrofuse_engine_new(&c, &e), GYROFUSE_BAD_CONFIG);
    memset(fake, 0, sizeof fake);
    EXPECT(gyrofuse_engine_push_gyro((const gyrofuse_engine *)(void *)fake, &t, r, 1), GYROFUSE_BAD_HANDLE);
    EXPECT(gyrofuse_engine_stats((const gyrofuse_engine *)(void *)fake, &s), GYROFUSE_BAD_HANDLE);
    EXPECT(gyrofuse_engine_free((gyrofuse_engine *)(void *)fake), GYROFUSE_BAD_HANDLE);
    EXPECT(gyrofuse_engine_free(NULL), GYROFUSE_OK);
}

/* ---- 5. after free (no sanitizer) --------------------------------------------------------- */

static void after_free(void) {
    gyrofuse_engine *e = new_engine();
    gyrofuse_stats s;
    int64_t t = 1;
    const float r[3] = {0, 0, 0};
    EXPECT(gyrofuse_engine_free(e), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_free(e), GYROFUSE_BAD_HANDLE);
    EXPECT(gyrofuse_engine_push_gyro(e, &t, r, 1), GYROFUSE_BAD_HANDLE);
    EXPECT(gyrofuse_engine_stats(e, &s), GYROFUSE_BAD_HANDLE);
}

int main(int argc, char **argv) {
    alarm(WATCHDOG_S); /* the watchdog: SIGALRM's default action ends a hung run */
    if (argc > 1 && strcmp(argv[1], "--after-free") == 0) {
        after_free();
    } else {
        two_producers();
        far_future();
        aliasing();
        bad_config_and_handles();
    }
    if (failures) {
        fprintf(stderr, "abuse: %d checks failed\n", (int)failures);
        return 1;
    }
    printf("abuse ok\n");
    return 0;
}
