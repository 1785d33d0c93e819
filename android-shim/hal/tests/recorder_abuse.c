/* The recorder when its sink misbehaves, and with two producers at once (issue 24).
 *
 *   recorder_abuse SCRATCH_DIR
 *
 * 1. Full disk: RLIMIT_FSIZE lower than the recording, mid-flush. The process must survive
 *    SIGXFSZ, the file must end in a whole line, hold exactly `lines_written` records and be
 *    `bytes_written` long; the lines not written are `lines_lost`. With the limit raised again
 *    (the disk has room) the next flush resumes. Leaves SCRATCH_DIR/full-disk.txt for
 *    tests/hal_glue.rs, which reads it with the host's RecordingParser.
 * 2. A pipe whose reader is gone: the flush returns GYROFUSE_HAL_SINK_FAILED with EPIPE, the
 *    process is not killed by SIGPIPE, and no SIGPIPE is left pending.
 * 3. A non-blocking pipe that fills (EAGAIN): the flush returns GYROFUSE_HAL_SINK_STALLED and
 *    keeps the rest; as the reader drains the pipe, later flushes write everything, in order,
 *    whole lines only.
 * 4. Two threads add gyro samples to one recorder while a third flushes, five rounds (the old
 *    code failed about one round in three): every call is OK, FULL or CONCURRENT_CALL;
 *    written + dropped + refused is all that was fed, and the flush ends (it could write 2^32
 *    stale lines; a watchdog turns a hang into a failure).
 * 5. gyrofuse_recorder_free flushes what the rings hold and returns that flush's code;
 *    gyrofuse_hal_session_free returns its last flush's code; the fsync policies fsync.
 * Exit status 0 = every check passed; prints "recorder_abuse ok" last. */
#define _GNU_SOURCE /* F_SETPIPE_SZ */
#include "check.h"

#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#define WATCHDOG_S 120
#define T0 1000000000LL
#define DT 1000LL


static gyrofuse_recorder *recorder_on(int fd, uint32_t events) {
    gyrofuse_recorder_options o = gyrofuse_recorder_options_default();
    gyrofuse_recorder *r = NULL;
    o.fd = fd;
    o.event_capacity = events;
    EXPECT(gyrofuse_recorder_new(camera(), &o, &r), GYROFUSE_OK);
    if (!r) exit(1);
    return r;
}

/* Gyro event i: T0 + i * DT, rates with many digits. */
static void add(gyrofuse_recorder *r, uint32_t from, uint32_t to) {
    uint32_t i;
    for (i = from; i < to; i++) {
        const float rate[3] = {0.1234567891f * (float)(i % 97), -1.0f / 3.0f, 2.5e-7f * (float)i};
        EXPECT(gyrofuse_recorder_add_gyro(r, 4, T0 + (int64_t)i * DT, rate), GYROFUSE_OK);
    }
}

/* The gyro events of `text` (`len` bytes) must be whole lines and a strictly increasing run of
 * the generator's events; returns how many. A last line without its newline is a failure. */
static uint64_t check_text(const char *text, size_t len, int64_t *last_i) {
    uint64_t n = 0;
    size_t at = 0;
    *last_i = -1;
    CHECK(len == 0 || text[len - 1] == '\n');
    while (at < len) {
        const char *nl = memchr(text + at, '\n', len - at);
        long long t;
        if (!nl) break;
        if (strncmp(text + at, "gyro ", 5) == 0) {
            CHECK(sscanf(text + at, "gyro %lld", &t) == 1);
            CHECK((t - T0) % DT == 0 && (t - T0) / DT > *last_i);
            *last_i = (t - T0) / DT;
            n++;
        }
        at = (size_t)(nl - text) + 1;
    }
    return n;
}

static char *slurp(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    char *buf;
    long size;
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    size = ftell(f);
    fseek(f, 0, SEEK_SET);
    buf = (char *)malloc((size_t)size + 1);
    if (buf) *len = fread(buf, 1, (size_t)size, f);
    fclose(f);
    return buf;
}

static int pending(int sig) {
    sigset_t p;
    sigpending(&p);
    return sigismember(&p, sig);
}

/* ---- 1. full disk ------------------------------------------------------------------------ */

static void full_disk(const char *dir) {
    char path[4096];
    struct rlimit old, small;
    gyrofuse_recorder *r;
    gyrofuse_recorder_stats_t st;
    struct stat sb;
    size_t len = 0;
    int64_t last;
    uint64_t lines;
    char *text;
    int fd;

    snprintf(path, sizeof path, "%s/full-disk.txt", dir);
    fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    CHECK(fd >= 0);
    r = recorder_on(fd, 1024);
    CHECK(getrlimit(RLIMIT_FSIZE, &old) == 0);
    small = old;
    small.rlim_cur = 4000; /* the header and a few dozen lines */
    CHECK(setrlimit(RLIMIT_FSIZE, &small) == 0);
    add(r, 0, 500);
    EXPECT(gyrofuse_recorder_flush(r), GYROFUSE_HAL_SINK_FAILED);
    CHECK(!pending(SIGXFSZ));
    EXPECT(gyrofuse_recorder_stats(r, &st), GYROFUSE_OK);
    CHECK(st.sink_failed == 1 && st.last_errno == EFBIG && st.truncations == 1);
    CHECK(st.lines_written > 0 && st.lines_written + st.lines_lost == 500);
    CHECK(fstat(fd, &sb) == 0 && (uint64_t)sb.st_size == st.bytes_written);
    text = slurp(path, &len);
    CHECK(text && len == st.bytes_written);
    lines = text ? check_text(text, len, &last) : 0;
    CHECK(lines == st.lines_written && last == (int64_t)lines - 1);
    free(text);
    printf("full disk: %llu lines written (%llu bytes), %llu lost, file ends in a whole line\n",
           (unsigned long long)st.lines_written, (unsigned long long)st.bytes_written,
           (unsigned long long)st.lines_lost);

    /* The disk has room again: the next flush resumes. */
    CHECK(setrlimit(RLIMIT_FSIZE, &old) == 0);
    add(r, 500, 600);
    EXPECT(gyrofuse_recorder_flush(r), GYROFUSE_OK);
    EXPECT(gyrofuse_recorder_stats(r, &st), GYROFUSE_OK);
    CHECK(st.sink_failed == 0 && st.lines_written == lines + 100);
    EXPECT(gyrofuse_recorder_free(r), GYROFUSE_OK);
    CHECK(fstat(fd, &sb) == 0 && (uint64_t)sb.st_size == st.bytes_written);
    text = slurp(path, &len);
    CHECK(text && check_text(text, len, &last) == lines + 100 && last == 599);
    free(text);
    close(fd);
}

/* ---- 2. closed pipe ---------------------------------------------------------------------- */

static void closed_pipe(void) {
    int p[2];
    gyrofuse_recorder *r;
    gyrofuse_recorder_stats_t st;

    CHECK(pipe(p) == 0);
    close(p[0]);
    r = recorder_on(p[1], 64);
    add(r, 0, 10);
    EXPECT(gyrofuse_recorder_flush(r), GYROFUSE_HAL_SINK_FAILED); /* alive: no SIGPIPE */
    CHECK(!pending(SIGPIPE));
    EXPECT(gyrofuse_recorder_stats(r, &st), GYROFUSE_OK);
    CHECK(st.last_errno == EPIPE && st.sink_failed == 1 && st.lines_lost == 10 && st.lines_written == 0);
    add(r, 10, 20);
    EXPECT(gyrofuse_recorder_free(r), GYROFUSE_HAL_SINK_FAILED);
    close(p[1]);
    printf("closed pipe: EPIPE reported, no SIGPIPE\n");
}

/* ---- 3. EAGAIN --------------------------------------------------------------------------- */

static void would_block(void) {
    enum { EVENTS = 3000, CAP = 1 << 20 };
    int p[2], code = GYROFUSE_HAL_SINK_STALLED, rounds = 0;
    gyrofuse_recorder *r;
    gyrofuse_recorder_stats_t st;
    char *got = (char *)malloc(CAP);
    size_t len = 0;
    int64_t last;

    if (!got) return;
    CHECK(pipe(p) == 0);
    CHECK(fcntl(p[1], F_SETFL, O_NONBLOCK) == 0);
    CHECK(fcntl(p[1], F_SETPIPE_SZ, 4096) >= 4096);
    CHECK(fcntl(p[0], F_SETFL, O_NONBLOCK) == 0);
    r = recorder_on(p[1], 4096);
    add(r, 0, EVENTS);
    EXPECT(gyrofuse_recorder_flush(r), GYROFUSE_HAL_SINK_STALLED);
    /* The reader comes back: read what the pipe holds, flush again, until all is through. */
    while (code == GYROFUSE_HAL_SINK_STALLED && rounds++ < 10000) {
        ssize_t n;
        while ((n = read(p[0], got + len, CAP - len)) > 0) len += (size_t)n;
        code = gyrofuse_recorder_flush(r);
    }
    EXPECT(code, GYROFUSE_OK);
    {
        ssize_t n;
        while ((n = read(p[0], got + len, CAP - len)) > 0) len += (size_t)n;
    }
    EXPECT(gyrofuse_recorder_stats(r, &st), GYROFUSE_OK);
    CHECK(st.sink_stalls > 0 && st.sink_failed == 0 && st.lines_lost == 0);
    CHECK(st.lines_written == EVENTS && st.bytes_written == len);
    CHECK(check_text(got, len, &last) == EVENTS && last == EVENTS - 1);
    CHECK(len > 21 && strncmp(got, "gyrofuse-recording 1\n", 21) == 0);
    printf("EAGAIN: %llu stalls, all %d lines through after %d flushes\n", (unsigned long long)st.sink_stalls,
           EVENTS, rounds);
    EXPECT(gyrofuse_recorder_free(r), GYROFUSE_OK);
    close(p[0]);
    close(p[1]);
    free(got);
}

/* ---- 4. two producers -------------------------------------------------------------------- */

typedef struct {
    char *text;
    size_t len, cap;
    uint64_t lines;
} counting_sink;

static int counting_write(void *context, const char *bytes, size_t len) {
    counting_sink *c = (counting_sink *)context;
    size_t i;
    for (i = 0; i < len; i++) c->lines += bytes[i] == '\n';
    if (len <= c->cap - c->len) {
        memcpy(c->text + c->len, bytes, len);
        c->len += len;
    }
    return 0;
}

typedef struct {
    gyrofuse_recorder *r;
    uint32_t parity;
    uint64_t ok, full, refused, other;
} producer;

static atomic_int producers_done;

static void *produce(void *arg) {
    producer *p = (producer *)arg;
    uint32_t i;
    for (i = 0; i < 100000; i++) {
        const float rate[3] = {0.5f, 0.25f, 0.125f};
        int code = gyrofuse_recorder_add_gyro(p->r, 4, T0 + (int64_t)(2 * i + p->parity) * DT, rate);
        if (code == GYROFUSE_OK) {
            p->ok++;
        } else if (code == GYROFUSE_HAL_RECORDER_FULL) {
            p->full++;
            sched_yield(); /* let the flush make room, so that the run is not all drops */
        } else if (code == GYROFUSE_HAL_CONCURRENT_CALL) {
            p->refused++;
            sched_yield();
        } else {
            p->other++;
        }
    }
    producers_done++;
    return NULL;
}

static void *flush_until_done(void *arg) {
    gyrofuse_recorder *r = (gyrofuse_recorder *)arg;
    while (producers_done < 2) EXPECT(gyrofuse_recorder_flush(r), GYROFUSE_OK);
    return NULL;
}

static void two_producers(void) {
    gyrofuse_recorder_options o = gyrofuse_recorder_options_default();
    gyrofuse_recorder *r = NULL;
    gyrofuse_recorder_stats_t st;
    counting_sink sink;
    producer p[2];
    pthread_t t[3];
    uint64_t ok, full, refused;
    int i;

    memset(&sink, 0, sizeof sink);
    memset(p, 0, sizeof p);
    producers_done = 0;
    o.write = counting_write;
    o.write_context = &sink;
    o.event_capacity = 256;
    EXPECT(gyrofuse_recorder_new(camera(), &o, &r), GYROFUSE_OK);
    if (!r) return;
    for (i = 0; i < 2; i++) {
        p[i].r = r;
        p[i].parity = (uint32_t)i;
        CHECK(pthread_create(&t[i], NULL, produce, &p[i]) == 0);
    }
    CHECK(pthread_create(&t[2], NULL, flush_until_done, r) == 0);
    for (i = 0; i < 3; i++) pthread_join(t[i], NULL);
    EXPECT(gyrofuse_recorder_flush(r), GYROFUSE_OK);
    ok = p[0].ok + p[1].ok;
    full = p[0].full + p[1].full;
    refused = p[0].refused + p[1].refused;
    EXPECT(gyrofuse_recorder_stats(r, &st), GYROFUSE_OK);
    CHECK(p[0].other + p[1].other == 0 && ok + full + refused == 200000);
    CHECK(st.events_queued == ok && st.events_dropped == full && st.concurrent_refused == refused);
    CHECK(st.lines_written == ok && st.ring_resets == 0 && st.lines_lost == 0);
    printf("two producers: %llu written, %llu dropped, %llu refused as concurrent\n", (unsigned long long)ok,
           (unsigned long long)full, (unsigned long long)refused);
    EXPECT(gyrofuse_recorder_free(r), GYROFUSE_OK);
}

/* ---- 5. free flushes, session free reports, fsync ------------------------------------------ */

static int failing_write(void *context, const char *bytes, size_t len) {
    (void)context;
    (void)bytes;
    (void)len;
    return -1;
}

static void frees_and_fsync(const char *dir) {
    char path[4096];
    gyrofuse_recorder_options o = gyrofuse_recorder_options_default();
    gyrofuse_recorder *r = NULL;
    gyrofuse_hal_session *s = NULL;
    gyrofuse_recorder_stats_t st;
    size_t len = 0;
    int64_t last;
    char *text;
    int fd;

    snprintf(path, sizeof path, "%s/free-flushes.txt", dir);
    fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    r = recorder_on(fd, 64);
    add(r, 0, 40);
    EXPECT(gyrofuse_recorder_free(r), GYROFUSE_OK); /* no flush before: free writes them */
    close(fd);
    text = slurp(path, &len);
    CHECK(text && check_text(text, len, &last) == 40 && last == 39);
    free(text);

    o.write = failing_write;
    EXPECT(gyrofuse_hal_session_new(camera(), &o, &s), GYROFUSE_OK);
    EXPECT(gyrofuse_hal_session_free(s), GYROFUSE_HAL_SINK_FAILED);
    EXPECT(gyrofuse_hal_session_free(NULL), GYROFUSE_OK);
    EXPECT(gyrofuse_recorder_free(NULL), GYROFUSE_OK);

    o = gyrofuse_recorder_options_default();
    o.fsync_policy = 3;
    o.fd = 1;
    EXPECT(gyrofuse_recorder_new(camera(), &o, &r), GYROFUSE_HAL_BAD_OPTIONS);
    snprintf(path, sizeof path, "%s/fsync.txt", dir);
    o.fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    o.fsync_policy = GYROFUSE_RECORDER_FSYNC_EVERY_FLUSH;
    EXPECT(gyrofuse_recorder_new(camera(), &o, &r), GYROFUSE_OK);
    add(r, 0, 10);
    EXPECT(gyrofuse_recorder_flush(r), GYROFUSE_OK);
    EXPECT(gyrofuse_recorder_flush(r), GYROFUSE_OK); /* nothing new: no fsync */
    add(r, 10, 20);
    EXPECT(gyrofuse_recorder_flush(r), GYROFUSE_OK);
    EXPECT(gyrofuse_recorder_stats(r, &st), GYROFUSE_OK);
    CHECK(st.fsyncs == 2 && st.sink_errors == 0);
    EXPECT(gyrofuse_recorder_free(r), GYROFUSE_OK);
    o.fsync_policy = GYROFUSE_RECORDER_FSYNC_INTERVAL;
    o.fsync_interval_ms = 3600000;
    EXPECT(gyrofuse_recorder_new(camera(), &o, &r), GYROFUSE_OK);
    add(r, 20, 30);
    EXPECT(gyrofuse_recorder_flush(r), GYROFUSE_OK);
    add(r, 30, 40);
    EXPECT(gyrofuse_recorder_flush(r), GYROFUSE_OK);
    EXPECT(gyrofuse_recorder_stats(r, &st), GYROFUSE_OK);
    CHECK(st.fsyncs == 1); /* the first, then not again within the hour */
    EXPECT(gyrofuse_recorder_free(r), GYROFUSE_OK);
    close(o.fd);
}

int main(int argc, char **argv) {
    int round;
    if (argc != 2) {
        fprintf(stderr, "usage: recorder_abuse SCRATCH_DIR\n");
        return 2;
    }
    alarm(WATCHDOG_S); /* the watchdog: SIGALRM's default action ends a hung run */
    full_disk(argv[1]);
    closed_pipe();
    would_block();
    for (round = 0; round < 5; round++) two_producers(); /* the producers collide now and then */
    frees_and_fsync(argv[1]);
    if (failures) {
        fprintf(stderr, "recorder_abuse: %d checks failed\n", (int)failures);
        return 1;
    }
    printf("recorder_abuse ok\n");
    return 0;
}
