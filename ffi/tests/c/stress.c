/* Two threads on one engine through the C API, as a camera HAL drives it:
 *
 *   stress SECONDS          the stress run (tests/c_stress.rs runs it for 4 s)
 *   stress --race-canary    a deliberate data race between C and the library (see race_canary)
 *
 * Sensor thread: SECONDS * 1000 samples of a synthetic smooth rotation, timestamps at exact 1 ms
 * steps from T0, released at 1 kHz by absolute-deadline clock_nanosleep on CLOCK_MONOTONIC and
 * pushed in batches of 1 to 4 as an event queue delivers them (catching up in the same batches
 * when it wakes late); every fifth push goes through gyrofuse_engine_push_sensor_events as
 * 104-byte ASensorEvent records. Some pushes carry one deliberately bad sample: NaN rate,
 * negative time, absurd rate (refused at push), out of order, conflicting duplicate (refused at
 * drain), exact duplicate (ignored and counted); some event pushes carry an accelerometer record
 * (skipped, counted by nobody) or a record of the wrong version (refused). Then it holds the
 * camera thread between two frames (a stalled compute side), takes a statistics snapshot (a
 * compute-side call from the sensor thread: any thread may make one), which empties the queue,
 * and pushes a backlog of BURST samples back to back while nothing drains: exactly
 * BURST - GYROFUSE_QUEUE_CAPACITY of them must be dropped and counted. Then it lets the camera
 * thread go on.
 *
 * Camera thread: every 33.3 ms (absolute deadlines) pushes frame n, whose capture started
 * FRAME_LAG_NS before the wall time mapped onto the sensor clock, and asks for the homographies
 * and the level-LEVEL field of pair (n - 1, n); counts the outcomes; an OK field must be finite
 * and move some pixel by more than MIN_MOTION_PX; it also asks for the statistics now and then.
 *
 * After joining: the statistics must account for every gyro sample handed over,
 * accepted + duplicates + rejected + queue_dropped == pushed (the header's counters: a sample is
 * stored, an ignored exact repeat, refused at push or at drain, or dropped by the full queue;
 * dropped_oldest counts stored samples later overwritten, so held + dropped_oldest == accepted);
 * at the snapshot, while the queue had dropped nothing, each counter must equal what was pushed
 * of its kind exactly. The last OK field is computed again, quiescent, and must be bit-identical.
 * Prints one "stress key=value ..." line that tests/c_stress.rs parses and checks again.
 * Exit status 0 = every check passed. */
#define _POSIX_C_SOURCE 200809L
#include "gyrofuse.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define T0_NS 1000000000LL     /* synthetic sensor clock of sample 0 */
#define SAMPLE_NS 1000000LL    /* 1 kHz */
#define FRAME_NS 33333333LL    /* 30 fps */
#define FRAME_LAG_NS 80000000LL /* a capture result arrives after its readout (33.3 ms) ends */
#define EXPOSURE_NS 2000000LL
#define BURST 6000 /* > GYROFUSE_QUEUE_CAPACITY, < the 8192-sample history */
#define BURST_CHUNK 64
#define MAX_ITEMS 8 /* samples (records) per push: up to 4 good, 1 bad, 1 accelerometer, 1 bad version */
#define LEVEL 2
#define FW (800 >> LEVEL)
#define FH (600 >> LEVEL)
#define MIN_MOTION_PX 0.1f
#define RECORD 104

static atomic_int failures;

#define CHECK(cond)                                                                 \
    do {                                                                            \
        if (!(cond)) {                                                              \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
            atomic_fetch_add(&failures, 1);                                         \
        }                                                                           \
    } while (0)

#define EXPECT(call, code)                                                                  \
    do {                                                                                    \
        gyrofuse_result r_ = (call);                                                        \
        if (r_ != (code)) {                                                                 \
            fprintf(stderr, "%s:%d: %s gave %d (%s), expected %d\n", __FILE__, __LINE__, #call, \
                    (int)r_, gyrofuse_result_message((int)r_), (int)(code));               \
            atomic_fetch_add(&failures, 1);                                                 \
        }                                                                                   \
    } while (0)

enum kind { GOOD, NAN_RATE, NEGATIVE_TIME, ABSURD_RATE, OUT_OF_ORDER, CONFLICT, DUPLICATE, ACCEL, BAD_VERSION, KINDS };
static const char *const kind_name[KINDS] = {"good",     "nan",       "negative", "absurd",     "out_of_order",
                                             "conflict", "duplicate", "accel",    "bad_version"};

struct item {
    enum kind kind;
    int64_t t;
    float r[3];
};

struct shared {
    const gyrofuse_engine *e;
    struct timespec start;
    long long samples; /* timed samples */
    atomic_int sensor_done;
    atomic_int hold_camera, camera_held; /* the sensor thread asks, the camera thread answers */
    /* Written by the sensor thread, read by main after joining it. */
    unsigned long long pushed[KINDS];
    unsigned long long pushes, event_pushes, queue_full_results, burst_pushed;
    gyrofuse_stats snapshot;
    /* Written by the camera thread, read by main after joining it. */
    unsigned long long frames, h[4], f[4], stats_calls; /* [0] OK, [1] NOT_COVERED, [2] GAP, [3] other */
    float max_motion;
    long long last_ok_a;
    float last_ok[2 * FW * FH];
};

/* The synthetic rotation, rad/s, Android device axes, at sample i: smooth, a few tenths rad/s. */
static void rate_at(long long i, float r[3]) {
    const double pi = 3.14159265358979323846, t = (double)i * 1e-3;
    r[0] = (float)(0.30 * sin(2 * pi * 0.5 * t));
    r[1] = (float)(0.20 * cos(2 * pi * 0.7 * t) + 0.10);
    r[2] = (float)(0.10 * sin(2 * pi * 1.3 * t + 0.4));
}

static int64_t sample_t(long long i) { return T0_NS + i * SAMPLE_NS; }

static long long ns_between(const struct timespec *a, const struct timespec *b) {
    return (long long)(b->tv_sec - a->tv_sec) * 1000000000LL + (b->tv_nsec - a->tv_nsec);
}

static void add_ns(struct timespec *ts, long long ns) {
    long long total = (long long)ts->tv_nsec + ns;
    ts->tv_sec += (time_t)(total / 1000000000LL);
    ts->tv_nsec = (long)(total % 1000000000LL);
}

static void sleep_until(const struct timespec *deadline) {
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, deadline, NULL) == EINTR) {
    }
}

static void nap(void) {
    const struct timespec ms = {0, 1000000};
    nanosleep(&ms, NULL);
}

/* A small deterministic generator for the batch sizes. */
static unsigned next_rand(unsigned *s) {
    *s = *s * 1103515245u + 12345u;
    return (*s >> 16) & 0x7fff;
}

static void put_i32(unsigned char *p, int32_t v) { memcpy(p, &v, 4); }

/* One ASensorEvent record (the NDK's layout, little-endian on every Android ABI). */
static void encode(unsigned char *rec, int32_t version, int32_t type, int64_t t, const float r[3]) {
    memset(rec, 0, RECORD);
    put_i32(rec, version);
    put_i32(rec + 4, 1); /* sensor handle */
    put_i32(rec + 8, type);
    memcpy(rec + 16, &t, 8);
    memcpy(rec + 24, r, 12);
}

/* The code the push must give: the first sample refused at push, else OK. */
static gyrofuse_result expected_code(const struct item *items, size_t n) {
    size_t i;
    for (i = 0; i < n; i++) {
        switch (items[i].kind) {
        case NAN_RATE: return GYROFUSE_GYRO_NON_FINITE_RATE;
        case NEGATIVE_TIME: return GYROFUSE_GYRO_NEGATIVE_TIMESTAMP;
        case ABSURD_RATE: return GYROFUSE_GYRO_ABSURD_RATE;
        case BAD_VERSION: return GYROFUSE_GYRO_BAD_EVENT;
        default: break;
        }
    }
    return GYROFUSE_OK;
}

/* Pushes good samples [first, first + n) plus the bad ones push number `p` carries. */
static void push_batch(struct shared *s, long long first, size_t n) {
    struct item items[MAX_ITEMS];
    unsigned char records[MAX_ITEMS * RECORD];
    int64_t t[MAX_ITEMS];
    float r[3 * MAX_ITEMS];
    size_t k = 0, i;
    const unsigned long long p = s->pushes++;
    const int as_events = p % 5 == 2;
    const long long newest = first + (long long)n - 1;
    gyrofuse_result code, want;

    for (i = 0; i < n; i++, k++) {
        items[k].kind = GOOD;
        items[k].t = sample_t(first + (long long)i);
        rate_at(first + (long long)i, items[k].r);
    }
    /* At most one bad sample per push, after the good ones. */
    items[k].t = sample_t(newest);
    rate_at(newest, items[k].r);
    if (p % 97 == 13) {
        items[k].kind = NAN_RATE;
        items[k++].r[1] = NAN;
    } else if (p % 101 == 29) {
        items[k].kind = NEGATIVE_TIME;
        items[k++].t = -(int64_t)SAMPLE_NS * (int64_t)(p + 1);
    } else if (p % 103 == 41) {
        items[k].kind = ABSURD_RATE;
        items[k++].r[2] = 100.0f; /* the default max_abs_rate is 70 rad/s */
    } else if (p % 107 == 53 && newest >= 2) {
        items[k].kind = OUT_OF_ORDER; /* between two held samples: none at that time */
        items[k++].t = sample_t(newest) - 3 * SAMPLE_NS / 2;
    } else if (p % 109 == 67) {
        items[k].kind = CONFLICT; /* the newest time again, another rate */
        items[k++].r[0] += 0.01f;
    } else if (p % 113 == 79 && newest >= 3) {
        items[k].kind = DUPLICATE; /* an exact repeat of a sample held 3 ms earlier */
        items[k].t = sample_t(newest - 3);
        rate_at(newest - 3, items[k++].r);
    }
    if (as_events) {
        if (s->event_pushes % 7 == 3) {
            items[k].kind = ACCEL; /* ASENSOR_TYPE_ACCELEROMETER: skipped */
            items[k].t = sample_t(newest);
            items[k].r[0] = 0.1f, items[k].r[1] = 9.8f, items[k].r[2] = 0.2f;
            k++;
        }
        if (s->event_pushes % 11 == 5) {
            items[k].kind = BAD_VERSION;
            items[k].t = sample_t(newest);
            rate_at(newest, items[k++].r);
        }
        s->event_pushes++;
    }

    want = expected_code(items, k);
    for (i = 0; i < k; i++) {
        s->pushed[items[i].kind]++;
        t[i] = items[i].t;
        memcpy(&r[3 * i], items[i].r, sizeof items[i].r);
        encode(&records[i * RECORD], items[i].kind == BAD_VERSION ? 0 : RECORD, items[i].kind == ACCEL ? 1 : 4,
               items[i].t, items[i].r);
    }
    code = as_events ? gyrofuse_engine_push_sensor_events(s->e, records, k * RECORD)
                     : gyrofuse_engine_push_gyro(s->e, t, r, k);
    if (code == GYROFUSE_GYRO_QUEUE_FULL) {
        s->queue_full_results++; /* it may come before the expected code: not a failure */
    } else if (code != want) {
        fprintf(stderr, "push %llu gave %d (%s), expected %d\n", p, (int)code, gyrofuse_result_message((int)code),
                (int)want);
        atomic_fetch_add(&failures, 1);
    }
}

static void *sensor_thread(void *arg) {
    struct shared *s = arg;
    struct timespec deadline = s->start, now;
    long long next = 0;
    unsigned seed = 12345;
    size_t batch = 1 + next_rand(&seed) % 4;
    int64_t t[BURST_CHUNK];
    float r[3 * BURST_CHUNK];
    long long i, j;

    while (next < s->samples) {
        long long due;
        add_ns(&deadline, SAMPLE_NS);
        sleep_until(&deadline);
        clock_gettime(CLOCK_MONOTONIC, &now);
        due = ns_between(&s->start, &now) / SAMPLE_NS;
        if (due > s->samples) due = s->samples;
        /* An event queue hands over what has accumulated, `batch` at a time; the last few go
         * out together. */
        while (next < due && (due - next >= (long long)batch || due == s->samples)) {
            size_t n = due - next < (long long)batch ? (size_t)(due - next) : batch;
            push_batch(s, next, n);
            next += (long long)n;
            batch = 1 + next_rand(&seed) % 4;
        }
    }
    /* Stall the compute side between two frames, then empty the queue. */
    atomic_store(&s->hold_camera, 1);
    while (!atomic_load(&s->camera_held)) nap();
    EXPECT(gyrofuse_engine_stats(s->e, &s->snapshot), GYROFUSE_OK);

    /* The backlog: BURST more samples of the same timeline, back to back, nothing draining. */
    for (i = 0; i < BURST; i += BURST_CHUNK) {
        size_t n = BURST - i < BURST_CHUNK ? (size_t)(BURST - i) : BURST_CHUNK;
        gyrofuse_result code;
        for (j = 0; j < (long long)n; j++) {
            t[j] = sample_t(s->samples + i + j);
            rate_at(s->samples + i + j, &r[3 * j]);
        }
        code = gyrofuse_engine_push_gyro(s->e, t, r, n);
        if (code == GYROFUSE_GYRO_QUEUE_FULL) {
            s->queue_full_results++;
        } else {
            EXPECT(code, GYROFUSE_OK);
        }
        s->burst_pushed += n;
    }
    atomic_store(&s->sensor_done, 1);
    atomic_store(&s->hold_camera, 0);
    return NULL;
}

static int outcome(gyrofuse_result r) {
    switch (r) {
    case GYROFUSE_OK: return 0;
    case GYROFUSE_NOT_COVERED: return 1;
    case GYROFUSE_GAP: return 2;
    default: return 3;
    }
}

static void *camera_thread(void *arg) {
    struct shared *s = arg;
    struct timespec deadline = s->start;
    static float field[2 * FW * FH];
    double h[9 * GYROFUSE_MAX_PATCHES];
    long long n = 0;
    size_t written, i;

    while (!atomic_load(&s->sensor_done)) {
        gyrofuse_result hr, fr;
        int64_t ts;
        add_ns(&deadline, FRAME_NS);
        sleep_until(&deadline);
        if (atomic_load(&s->hold_camera)) {
            atomic_store(&s->camera_held, 1);
            while (atomic_load(&s->hold_camera)) nap();
            clock_gettime(CLOCK_MONOTONIC, &deadline); /* a stalled camera skips frames */
        }
        n++;
        ts = T0_NS + n * FRAME_NS - FRAME_LAG_NS;
        EXPECT(gyrofuse_engine_push_frame(s->e, n, ts, EXPOSURE_NS, -1), GYROFUSE_OK);
        s->frames++;
        if (n % 10 == 0) {
            gyrofuse_stats st;
            EXPECT(gyrofuse_engine_stats(s->e, &st), GYROFUSE_OK);
            s->stats_calls++;
        }
        if (n < 2) continue;
        written = 0;
        hr = gyrofuse_engine_homographies(s->e, n - 1, n, h, sizeof h / sizeof h[0], &written);
        s->h[outcome(hr)]++;
        if (hr == GYROFUSE_OK) {
            int moves = 0;
            CHECK(written == 9 * GYROFUSE_DEFAULT_PATCHES);
            for (i = 0; i < written; i++) {
                const size_t j = i % 9; /* element j of a row-major 3x3 */
                CHECK(isfinite(h[i]));
                if (fabs(h[i] - (j == 0 || j == 4 || j == 8 ? 1.0 : 0.0)) > 1e-6) moves = 1;
                if (j == 8) CHECK(h[i] == 1.0);
            }
            CHECK(moves);
        } else if (outcome(hr) == 3) {
            fprintf(stderr, "homographies %lld: %s\n", n, gyrofuse_result_message((int)hr));
        }
        fr = gyrofuse_engine_field(s->e, n - 1, n, LEVEL, GYROFUSE_DIRECTION_FORWARD, field, 2 * FW * FH, FW, FH,
                                   2 * FW);
        s->f[outcome(fr)]++;
        if (fr == GYROFUSE_OK) {
            float most = 0;
            int finite = 1;
            for (i = 0; i < 2 * FW * FH; i++) {
                finite &= isfinite(field[i]) != 0;
                if (fabsf(field[i]) > most) most = fabsf(field[i]);
            }
            CHECK(finite);
            CHECK(most > MIN_MOTION_PX);
            if (most > s->max_motion) s->max_motion = most;
            s->last_ok_a = n - 1;
            memcpy(s->last_ok, field, sizeof field);
        } else if (outcome(fr) == 3) {
            fprintf(stderr, "field %lld: %s\n", n, gyrofuse_result_message((int)fr));
        }
    }
    return NULL;
}

static gyrofuse_config mi_cc9_config(void) {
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

/* Deliberately racy: a C thread keeps rewriting a timestamp array while this thread hands the
 * same array to gyrofuse_engine_push_gyro, with no synchronisation. Only the library reads the
 * array, so ThreadSanitizer can report the race only if the library's own loads are
 * instrumented: tests/c_stress.rs expects a report naming push_gyro, which proves the TSan run
 * watches the Rust side too. Exits 0 if nothing was reported. */
static int64_t canary_t[16];
static atomic_int canary_stop;

static void *canary_writer(void *arg) {
    int64_t v = 0;
    (void)arg;
    while (!atomic_load_explicit(&canary_stop, memory_order_relaxed)) {
        size_t i;
        v += SAMPLE_NS;
        for (i = 0; i < 16; i++) canary_t[i] = T0_NS + v + (int64_t)i;
    }
    return NULL;
}

static int race_canary(void) {
    gyrofuse_config c = mi_cc9_config();
    gyrofuse_engine *e = NULL;
    float r[3 * 16] = {0};
    pthread_t w;
    int i;
    EXPECT(gyrofuse_engine_new(&c, &e), GYROFUSE_OK);
    if (!e) return 1;
    if (pthread_create(&w, NULL, canary_writer, NULL) != 0) return 2;
    for (i = 0; i < 2000; i++) {
        gyrofuse_stats st;
        (void)gyrofuse_engine_push_gyro(e, canary_t, r, 16);
        if (i % 100 == 0) (void)gyrofuse_engine_stats(e, &st);
    }
    atomic_store(&canary_stop, 1);
    pthread_join(w, NULL);
    gyrofuse_engine_free(e);
    return 0;
}

int main(int argc, char **argv) {
    static struct shared s;
    gyrofuse_config config = mi_cc9_config();
    gyrofuse_engine *e = NULL;
    gyrofuse_stats end;
    pthread_t sensor, camera;
    struct timespec t1;
    unsigned long long total = 0, refused_at_push, refused_at_drain;
    static float again[2 * FW * FH];
    size_t i, differ = 0;
    int k;
    char *rest;

    if (argc == 2 && strcmp(argv[1], "--race-canary") == 0) return race_canary();
    s.samples = argc == 2 ? strtoll(argv[1], &rest, 10) * 1000 : 0;
    if (argc != 2 || *rest != '\0' || s.samples <= 0) {
        fprintf(stderr, "usage: stress SECONDS | stress --race-canary\n");
        return 2;
    }
    EXPECT(gyrofuse_engine_new(&config, &e), GYROFUSE_OK);
    if (!e) return 1;
    s.e = e;
    s.last_ok_a = -1;
    clock_gettime(CLOCK_MONOTONIC, &s.start);
    if (pthread_create(&sensor, NULL, sensor_thread, &s) != 0 ||
        pthread_create(&camera, NULL, camera_thread, &s) != 0) {
        perror("pthread_create");
        return 2;
    }
    pthread_join(sensor, NULL);
    pthread_join(camera, NULL);
    clock_gettime(CLOCK_MONOTONIC, &t1);

    EXPECT(gyrofuse_engine_stats(e, &end), GYROFUSE_OK);
    for (k = 0; k < KINDS; k++) total += k == ACCEL ? 0 : s.pushed[k];
    total += s.burst_pushed;
    refused_at_push = s.pushed[NAN_RATE] + s.pushed[NEGATIVE_TIME] + s.pushed[ABSURD_RATE] + s.pushed[BAD_VERSION];
    refused_at_drain = s.pushed[OUT_OF_ORDER] + s.pushed[CONFLICT];

    /* Every sample handed over is counted once. */
    CHECK(end.accepted + end.duplicates + end.rejected + end.queue_dropped == total);
    CHECK(end.held + end.dropped_oldest == end.accepted);
    CHECK((end.queue_dropped > 0) == (s.queue_full_results > 0));
    CHECK(end.frames_held == (s.frames < GYROFUSE_FRAME_HISTORY ? s.frames : GYROFUSE_FRAME_HISTORY));
    CHECK(s.pushed[GOOD] == (unsigned long long)s.samples);
    CHECK(s.h[3] == 0 && s.f[3] == 0); /* OK, NOT_COVERED or GAP only */
    CHECK(s.h[0] > 0 && s.f[0] > 0);
    /* Refusals at push never reach the queue, so no full queue can hide them. */
    CHECK(end.rejected >= refused_at_push);
    /* Before the backlog, while the queue had dropped nothing, each kind is where it belongs. */
    if (s.snapshot.queue_dropped == 0) {
        CHECK(s.snapshot.accepted == s.pushed[GOOD]);
        CHECK(s.snapshot.duplicates == s.pushed[DUPLICATE]);
        CHECK(s.snapshot.rejected == refused_at_push + refused_at_drain);
        CHECK(s.snapshot.gaps == 0);
        CHECK(s.snapshot.longest_spacing_ns == SAMPLE_NS);
        /* The backlog is all good samples. */
        CHECK(end.rejected == s.snapshot.rejected);
        CHECK(end.duplicates == s.snapshot.duplicates);
        CHECK(end.queue_dropped == BURST - GYROFUSE_QUEUE_CAPACITY);
    } else {
        fprintf(stderr, "note: the queue dropped %" PRIu64 " samples before the backlog\n", s.snapshot.queue_dropped);
    }

    /* The last OK field again, with nothing else running: the same bits. */
    CHECK(s.last_ok_a >= 1);
    if (s.last_ok_a >= 1) {
        EXPECT(gyrofuse_engine_field(e, s.last_ok_a, s.last_ok_a + 1, LEVEL, GYROFUSE_DIRECTION_FORWARD, again,
                                     2 * FW * FH, FW, FH, 2 * FW),
               GYROFUSE_OK);
        for (i = 0; i < 2 * FW * FH; i++) differ += memcmp(&again[i], &s.last_ok[i], sizeof again[i]) != 0;
        CHECK(differ == 0);
    }

    printf("stress seconds=%lld level=%d pushed=%llu", s.samples / 1000, LEVEL, total);
    for (k = 0; k < KINDS; k++) printf(" pushed_%s=%llu", kind_name[k], s.pushed[k]);
    printf(" burst=%llu pushes=%llu event_pushes=%llu queue_full_results=%llu", s.burst_pushed, s.pushes,
           s.event_pushes, s.queue_full_results);
    printf(" refused_at_push=%llu refused_at_drain=%llu", refused_at_push, refused_at_drain);
    printf(" snapshot_accepted=%" PRIu64 " snapshot_duplicates=%" PRIu64 " snapshot_rejected=%" PRIu64
           " snapshot_queue_dropped=%" PRIu64,
           s.snapshot.accepted, s.snapshot.duplicates, s.snapshot.rejected, s.snapshot.queue_dropped);
    printf(" accepted=%" PRIu64 " duplicates=%" PRIu64 " rejected=%" PRIu64 " queue_dropped=%" PRIu64
           " dropped_oldest=%" PRIu64 " held=%" PRIu64 " gaps=%" PRIu64,
           end.accepted, end.duplicates, end.rejected, end.queue_dropped, end.dropped_oldest, end.held, end.gaps);
    printf(" frames=%llu stats_calls=%llu h_ok=%llu h_not_covered=%llu h_gap=%llu h_other=%llu", s.frames,
           s.stats_calls, s.h[0], s.h[1], s.h[2], s.h[3]);
    printf(" f_ok=%llu f_not_covered=%llu f_gap=%llu f_other=%llu max_motion_px=%.3f recompute_differ=%zu", s.f[0],
           s.f[1], s.f[2], s.f[3], (double)s.max_motion, differ);
    printf(" wall_s=%.3f failures=%d\n", (double)ns_between(&s.start, &t1) * 1e-9, atomic_load(&failures));

    gyrofuse_engine_free(e);
    return atomic_load(&failures) ? 1 : 0;
}
