/* The HAL glue and its recorder on bad input and under pressure.
 *
 *   recorder_stress OUT_RECORDING OUT_RESULTS
 *
 * 1. Bad input: every documented code for NULL sessions, recorders and events, zero and
 *    overflowing counts, negative frame numbers, bad options, a failing sink.
 * 2. A ring of 64 events fed 100 at once: exactly the first 64 are kept, 36 dropped and counted,
 *    and what is written afterwards is those 64 and the later ones, whole and in order.
 * 3. Two producer threads (gyro events in batches of 1..37, capture results one by one) feed a
 *    recorder with small rings while the main thread flushes to OUT_RECORDING. The sink blocks
 *    on its first call until the gyro producer has pushed half of its events: the producers
 *    must get through that (a push that waited for the disk would hang here; a watchdog turns
 *    a hang into a failure), so the rings overflow for certain. Rates are arbitrary float bit
 *    patterns (NaN, infinities, subnormals, -0 included) so that the text must keep every bit.
 *    OUT_RESULTS gets the counts; tests/hal_glue.rs parses OUT_RECORDING with RecordingParser
 *    and checks every line against the generator below (rate_bits, frame values).
 * Exit status 0 = every check here passed. */
#define _POSIX_C_SOURCE 200809L /* nanosleep, alarm, open under -std=c11 */
#include "check.h"

#include <fcntl.h>
#include <inttypes.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define EVENTS 200000u
#define FRAMES 5000u
#define T0 1000000000LL
#define DT 1000LL


/* The generator, mirrored in tests/hal_glue.rs: event i is at T0 + i * DT, of type 16 when
 * i % 3 == 1 (else 4), and its rate k has the bits rate_bits(i, k). */
static uint32_t rate_bits(uint32_t i, uint32_t k) {
    uint32_t x = i * 3u + k + 1u;
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return x;
}

static ASensorEvent gen_event(uint32_t i) {
    ASensorEvent e;
    uint32_t k;
    memset(&e, 0, sizeof e);
    e.version = (int32_t)sizeof e;
    e.type = i % 3 == 1 ? GYROFUSE_SENSOR_TYPE_GYROSCOPE_UNCALIBRATED : GYROFUSE_SENSOR_TYPE_GYROSCOPE;
    e.timestamp = T0 + (int64_t)i * DT;
    for (k = 0; k < 3; k++) {
        uint32_t b = rate_bits(i, k);
        memcpy(&e.data[k], &b, sizeof b);
    }
    return e;
}

/* A gyro event the engine takes: type 4, T0 + i * DT, small finite rates. */
static ASensorEvent sane_event(uint32_t i) {
    ASensorEvent e = gen_event(i);
    e.type = GYROFUSE_SENSOR_TYPE_GYROSCOPE;
    e.data[0] = 0.01f;
    e.data[1] = -0.02f;
    e.data[2] = 0.03f;
    return e;
}

/* ---- sinks ------------------------------------------------------------------------------ */

typedef struct {
    char text[1 << 16];
    size_t len;
    int calls;
    int fail_from; /* fail from this call on (0: never) */
} memory_sink;

static int memory_write(void *context, const char *bytes, size_t len) {
    memory_sink *m = (memory_sink *)context;
    m->calls++;
    if (m->fail_from && m->calls >= m->fail_from) return -1;
    if (len > sizeof m->text - m->len) return -1;
    memcpy(m->text + m->len, bytes, len);
    m->len += len;
    return 0;
}

/* ---- 1. bad input ----------------------------------------------------------------------- */

static void bad_input(void) {
    gyrofuse_hal_session *s = NULL, *sentinel = (gyrofuse_hal_session *)&failures, *other = sentinel;
    gyrofuse_recorder *r = NULL, *rother = (gyrofuse_recorder *)&failures;
    gyrofuse_recorder_options o = gyrofuse_recorder_options_default();
    gyrofuse_recorder_stats_t st;
    gyrofuse_config bad = *camera();
    memory_sink *m = (memory_sink *)calloc(1, sizeof *m);
    ASensorEvent ev[2];
    float rate[3] = {0.1f, 0.2f, 0.3f};
    int code;

    if (!m) return;
    ev[0] = sane_event(0);
    ev[1] = sane_event(1);

    EXPECT(gyrofuse_hal_session_new(NULL, NULL, &other), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_hal_session_new(camera(), NULL, NULL), GYROFUSE_NULL_POINTER);
    bad.patches = 0;
    EXPECT(gyrofuse_hal_session_new(&bad, NULL, &other), GYROFUSE_BAD_CONFIG);
    o.fd = -1; /* neither a descriptor nor a sink */
    EXPECT(gyrofuse_hal_session_new(camera(), &o, &other), GYROFUSE_HAL_BAD_OPTIONS);
    o.write = memory_write;
    o.write_context = m;
    o.event_capacity = 0;
    EXPECT(gyrofuse_hal_session_new(camera(), &o, &other), GYROFUSE_HAL_BAD_OPTIONS);
    o.event_capacity = 3;
    EXPECT(gyrofuse_hal_session_new(camera(), &o, &other), GYROFUSE_HAL_BAD_OPTIONS);
    o.event_capacity = 1u << 25;
    EXPECT(gyrofuse_hal_session_new(camera(), &o, &other), GYROFUSE_HAL_BAD_OPTIONS);
    o.event_capacity = 64;
    o.frame_capacity = 6;
    EXPECT(gyrofuse_hal_session_new(camera(), &o, &other), GYROFUSE_HAL_BAD_OPTIONS);
    o.frame_capacity = 8;
    o.comment = "two\nlines";
    EXPECT(gyrofuse_hal_session_new(camera(), &o, &other), GYROFUSE_HAL_BAD_OPTIONS);
    o.comment = NULL;
    CHECK(other == sentinel);
    EXPECT(gyrofuse_recorder_new(NULL, &o, &rother), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_recorder_new(camera(), NULL, &rother), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_recorder_new(camera(), &o, NULL), GYROFUSE_NULL_POINTER);
    CHECK(rother == (gyrofuse_recorder *)&failures);
    gyrofuse_hal_session_free(NULL);
    gyrofuse_recorder_free(NULL);

    /* A session without a recorder. */
    EXPECT(gyrofuse_hal_session_new(camera(), NULL, &s), GYROFUSE_OK);
    if (!s) return;
    CHECK(gyrofuse_hal_session_recorder(s) == NULL);
    CHECK(gyrofuse_hal_session_engine(s) != NULL);
    CHECK(gyrofuse_hal_session_engine(NULL) == NULL);
    CHECK(gyrofuse_hal_session_recorder(NULL) == NULL);
    EXPECT(gyrofuse_hal_on_sensor_events(NULL, ev, 1), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_hal_on_sensor_events(s, NULL, 1), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_hal_on_sensor_events(s, NULL, 0), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_hal_on_sensor_events(s, ev, 0), GYROFUSE_OK);
    EXPECT(gyrofuse_hal_on_sensor_events(s, ev, SIZE_MAX), GYROFUSE_BAD_LENGTH);
    EXPECT(gyrofuse_hal_on_sensor_events(s, ev, SIZE_MAX / sizeof(ASensorEvent) + 1), GYROFUSE_BAD_LENGTH);
    EXPECT(gyrofuse_hal_on_capture_result(NULL, 1, 5, 0, -1, -1), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_hal_on_capture_result(s, -1, 5, 0, -1, -1), GYROFUSE_BAD_FRAME);
    EXPECT(gyrofuse_hal_on_capture_result(s, 1, -5, 0, -1, -1), GYROFUSE_BAD_FRAME);
    EXPECT(gyrofuse_hal_flush(NULL), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_hal_flush(s), GYROFUSE_OK);
    gyrofuse_hal_session_free(s);
    s = NULL;

    /* A session with a recorder: bad events are skipped by the recorder, refused by the engine. */
    EXPECT(gyrofuse_hal_session_new(camera(), &o, &s), GYROFUSE_OK);
    if (!s) return;
    r = gyrofuse_hal_session_recorder(s);
    CHECK(r != NULL);
    ev[1].version = 0;
    EXPECT(gyrofuse_hal_on_sensor_events(s, ev, 2), GYROFUSE_GYRO_BAD_EVENT);
    EXPECT(gyrofuse_hal_on_sensor_events(s, ev, 0), GYROFUSE_OK);
    EXPECT(gyrofuse_hal_on_capture_result(s, -3, 5, 0, -1, -1), GYROFUSE_BAD_FRAME); /* not recorded */
    EXPECT(gyrofuse_recorder_stats(r, &st), GYROFUSE_OK);
    CHECK(st.events_queued == 1 && st.events_skipped == 1 && st.frames_queued == 0);
    EXPECT(gyrofuse_recorder_add_sensor_events(NULL, ev, 1), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_recorder_add_sensor_events(r, NULL, 1), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_recorder_add_sensor_events(r, ev, 0), GYROFUSE_OK);
    EXPECT(gyrofuse_recorder_add_gyro(NULL, 4, 1, rate), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_recorder_add_gyro(r, 4, 1, NULL), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_recorder_add_gyro(r, 1, 1, rate), GYROFUSE_HAL_BAD_SENSOR_TYPE);
    EXPECT(gyrofuse_recorder_add_frame(NULL, 1, 1, 1, 1, 1), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_recorder_add_frame(r, -1, 1, 1, 1, 1), GYROFUSE_HAL_BAD_FRAME_NUMBER);
    EXPECT(gyrofuse_recorder_flush(NULL), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_recorder_stats(NULL, &st), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_recorder_stats(r, NULL), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_recorder_stats(r, &st), GYROFUSE_OK);
    CHECK(st.events_queued == 1 && st.events_skipped == 1 && st.frames_queued == 0 && st.events_dropped == 0);

    /* A failing sink: the flush says so, the rings keep draining, nothing is ever full. */
    m->fail_from = 2; /* the header goes through, the first records do not */
    EXPECT(gyrofuse_hal_flush(s), GYROFUSE_HAL_SINK_FAILED);
    for (code = 0; code < 200; code++) {
        ASensorEvent e = sane_event((uint32_t)code + 10);
        EXPECT(gyrofuse_hal_on_sensor_events(s, &e, 1), GYROFUSE_OK);
        if (code % 50 == 49) EXPECT(gyrofuse_hal_flush(s), GYROFUSE_HAL_SINK_FAILED);
    }
    EXPECT(gyrofuse_recorder_stats(r, &st), GYROFUSE_OK);
    CHECK(st.sink_failed == 1);
    CHECK(st.events_dropped == 0);
    CHECK(st.lines_lost == 201 && st.lines_written == 0);
    CHECK(st.bytes_written == m->len && m->len > 0);
    EXPECT(gyrofuse_hal_session_free(s), GYROFUSE_HAL_SINK_FAILED); /* flushes once more: still failed */
    CHECK(strncmp(m->text, "gyrofuse-recording 1\n", 21) == 0);

    CHECK(strcmp(gyrofuse_hal_result_message(GYROFUSE_OK), gyrofuse_result_message(GYROFUSE_OK)) == 0);
    for (code = GYROFUSE_HAL_RECORDER_FULL; code <= GYROFUSE_HAL_SINK_STALLED; code++) {
        CHECK(strcmp(gyrofuse_hal_result_message(code), "unknown result code") != 0);
    }
    CHECK(strcmp(gyrofuse_hal_result_message(1099), "unknown result code") == 0);
    free(m);
}

/* ---- 2. a deterministic overflow -------------------------------------------------------- */

static void overflow(void) {
    gyrofuse_recorder_options o = gyrofuse_recorder_options_default();
    gyrofuse_recorder *r = NULL;
    gyrofuse_recorder_stats_t st;
    memory_sink *m = (memory_sink *)calloc(1, sizeof *m);
    ASensorEvent ev[100];
    uint32_t i, lines = 0;
    char *line, *save = NULL;

    if (!m) return;
    o.event_capacity = 64;
    o.frame_capacity = 2;
    o.write = memory_write;
    o.write_context = m;
    EXPECT(gyrofuse_recorder_new(camera(), &o, &r), GYROFUSE_OK);
    if (!r) return;
    for (i = 0; i < 100; i++) ev[i] = gen_event(i);
    EXPECT(gyrofuse_recorder_add_sensor_events(r, ev, 100), GYROFUSE_HAL_RECORDER_FULL);
    EXPECT(gyrofuse_recorder_add_frame(r, 1, 10, 1, -1, -1), GYROFUSE_OK);
    EXPECT(gyrofuse_recorder_add_frame(r, 2, 20, 1, -1, -1), GYROFUSE_OK);
    EXPECT(gyrofuse_recorder_add_frame(r, 3, 30, 1, -1, -1), GYROFUSE_HAL_RECORDER_FULL);
    EXPECT(gyrofuse_recorder_stats(r, &st), GYROFUSE_OK);
    CHECK(st.events_queued == 64 && st.events_dropped == 36);
    CHECK(st.frames_queued == 2 && st.frames_dropped == 1);
    EXPECT(gyrofuse_recorder_flush(r), GYROFUSE_OK);
    for (i = 0; i < 10; i++) ev[i] = gen_event(100 + i);
    EXPECT(gyrofuse_recorder_add_sensor_events(r, ev, 10), GYROFUSE_OK);
    EXPECT(gyrofuse_recorder_flush(r), GYROFUSE_OK);
    EXPECT(gyrofuse_recorder_stats(r, &st), GYROFUSE_OK);
    CHECK(st.lines_written == 76 && st.bytes_written == m->len);

    /* Every gyro line is event 0..63 or 100..109, in order, with its timestamp and type. */
    m->text[m->len < sizeof m->text ? m->len : sizeof m->text - 1] = 0;
    for (line = strtok_r(m->text, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
        long long t;
        char kind[16];
        uint32_t want;
        if (strncmp(line, "gyro ", 5) != 0 && strncmp(line, "gyro_uncal ", 11) != 0) continue;
        CHECK(sscanf(line, "%15s %lld", kind, &t) == 2);
        want = lines < 64 ? lines : 100 + (lines - 64);
        CHECK(t == T0 + (long long)want * DT);
        CHECK(strcmp(kind, want % 3 == 1 ? "gyro_uncal" : "gyro") == 0);
        lines++;
    }
    CHECK(lines == 74);
    gyrofuse_recorder_free(r);
    free(m);
}

/* ---- 2b. gyrofuse_recorder_add_gyro: the lines it writes ----------------------------------- */

static void add_gyro_lines(void) {
    gyrofuse_recorder_options o = gyrofuse_recorder_options_default();
    gyrofuse_recorder *r = NULL;
    gyrofuse_recorder_stats_t st;
    memory_sink *m = (memory_sink *)calloc(1, sizeof *m);
    const float calibrated[3] = {0.5f, -0.25f, 1e-3f};
    const float raw[3] = {-2.0f, 0.0f, 3.0f};

    if (!m) return;
    o.write = memory_write;
    o.write_context = m;
    EXPECT(gyrofuse_recorder_new(camera(), &o, &r), GYROFUSE_OK);
    if (!r) return;
    EXPECT(gyrofuse_recorder_add_gyro(r, 4, 1000, calibrated), GYROFUSE_OK);
    EXPECT(gyrofuse_recorder_add_gyro(r, 16, -2000, raw), GYROFUSE_OK);
    EXPECT(gyrofuse_recorder_flush(r), GYROFUSE_OK);
    EXPECT(gyrofuse_recorder_stats(r, &st), GYROFUSE_OK);
    CHECK(st.events_queued == 2 && st.events_dropped == 0);
    m->text[m->len < sizeof m->text ? m->len : sizeof m->text - 1] = 0;
    /* The float 1e-3f is 0.001000000047497451305389404296875 exactly; %.17g of that double
     * reads back to the same bits. A negative time is written as given (the format allows it). */
    CHECK(strstr(m->text, "\ngyro 1000 0.5 -0.25 0.0010000000474974513\n") != NULL);
    CHECK(strstr(m->text, "\ngyro_uncal -2000 -2 0 3\n") != NULL);
    gyrofuse_recorder_free(r);
    free(m);
}

/* ---- 3. threads ------------------------------------------------------------------------- */

typedef struct {
    gyrofuse_recorder *recorder;
    int fd;
    atomic_uint pushed;        /* gyro events handed to the recorder so far */
    atomic_int producers_done; /* 0, 1 or 2 */
    int sink_calls;
    unsigned long full_results;
} stress;

static void pause_briefly(void) {
    struct timespec t = {0, 200000};
    nanosleep(&t, NULL);
}

static int blocking_fd_write(void *context, const char *bytes, size_t len) {
    stress *s = (stress *)context;
    if (s->sink_calls++ == 0) {
        /* The disk stalls until the gyro producer is halfway through. */
        while (atomic_load(&s->pushed) < EVENTS / 2) pause_briefly();
    }
    while (len > 0) {
        ssize_t n = write(s->fd, bytes, len);
        if (n <= 0) return -1;
        bytes += n;
        len -= (size_t)n;
    }
    return 0;
}

static void *gyro_producer(void *arg) {
    stress *s = (stress *)arg;
    ASensorEvent batch[37];
    uint32_t i = 0, size = 1;
    while (i < EVENTS) {
        uint32_t n = 0;
        int code;
        while (n < size && i < EVENTS) batch[n++] = gen_event(i++);
        code = gyrofuse_recorder_add_sensor_events(s->recorder, batch, n);
        if (code == GYROFUSE_HAL_RECORDER_FULL) s->full_results++;
        else CHECK(code == GYROFUSE_OK);
        atomic_store(&s->pushed, i);
        size = size % 37 + 1;
        /* Past the stall, let the consumer drain while the producer goes on. */
        if (i >= EVENTS / 2 && size == 1) pause_briefly();
    }
    atomic_fetch_add(&s->producers_done, 1);
    return NULL;
}

static void *frame_producer(void *arg) {
    stress *s = (stress *)arg;
    uint32_t i;
    for (i = 0; i < FRAMES; i++) {
        int code = gyrofuse_recorder_add_frame(s->recorder, i, T0 + (int64_t)i * 33000000, i % 7 * 1000,
                                               i % 2 ? 33312000 : -1, i % 5 ? -1 : 33333333);
        CHECK(code == GYROFUSE_OK || code == GYROFUSE_HAL_RECORDER_FULL);
        if (i % 16 == 0) pause_briefly();
    }
    atomic_fetch_add(&s->producers_done, 1);
    return NULL;
}

static void threads(const char *path, FILE *results) {
    static stress s;
    gyrofuse_recorder_options o = gyrofuse_recorder_options_default();
    gyrofuse_recorder_stats_t st;
    pthread_t g, f;
    unsigned long flushes = 0;

    s.fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (s.fd < 0) {
        perror(path);
        failures++;
        return;
    }
    atomic_init(&s.pushed, 0);
    atomic_init(&s.producers_done, 0);
    o.event_capacity = 1024;
    o.frame_capacity = 16;
    o.write = blocking_fd_write;
    o.write_context = &s;
    o.comment = "recorder_stress";
    EXPECT(gyrofuse_recorder_new(camera(), &o, &s.recorder), GYROFUSE_OK);
    if (!s.recorder) return;
    if (pthread_create(&g, NULL, gyro_producer, &s) != 0 || pthread_create(&f, NULL, frame_producer, &s) != 0) {
        failures++;
        return;
    }
    while (atomic_load(&s.producers_done) < 2) {
        EXPECT(gyrofuse_recorder_flush(s.recorder), GYROFUSE_OK);
        flushes++;
        pause_briefly();
    }
    pthread_join(g, NULL);
    pthread_join(f, NULL);
    EXPECT(gyrofuse_recorder_flush(s.recorder), GYROFUSE_OK);
    EXPECT(gyrofuse_recorder_stats(s.recorder, &st), GYROFUSE_OK);
    CHECK(st.events_queued + st.events_dropped == EVENTS);
    CHECK(st.frames_queued + st.frames_dropped == FRAMES);
    CHECK(st.events_dropped > 0); /* the stalled disk made the ring overflow */
    CHECK(st.events_queued >= 1024);
    CHECK(s.full_results > 0);
    CHECK(st.lines_written == st.events_queued + st.frames_queued);
    CHECK(st.events_skipped == 0 && st.lines_lost == 0 && st.sink_failed == 0);
    fprintf(results, "events %u queued %" PRIu64 " dropped %" PRIu64 "\n", EVENTS, st.events_queued,
            st.events_dropped);
    fprintf(results, "frames %u queued %" PRIu64 " dropped %" PRIu64 "\n", FRAMES, st.frames_queued,
            st.frames_dropped);
    fprintf(results, "flushes %lu full_results %lu\n", flushes, s.full_results);
    gyrofuse_recorder_free(s.recorder);
    close(s.fd);
}

int main(int argc, char **argv) {
    FILE *results;
    if (argc != 3) {
        fprintf(stderr, "usage: recorder_stress OUT_RECORDING OUT_RESULTS\n");
        return 2;
    }
    alarm(300); /* a push that blocked would hang the stress part: fail instead */
    results = fopen(argv[2], "w");
    if (!results) {
        perror(argv[2]);
        return 2;
    }
    bad_input();
    overflow();
    add_gyro_lines();
    threads(argv[1], results);
    fclose(results);
    if (failures) fprintf(stderr, "%d checks failed\n", (int)failures);
    return failures ? 1 : 0;
}
