/* gyrofuse recorder (see gyrofuse_recorder.h). SPDX-License-Identifier: MIT OR Apache-2.0
 *
 * Two single-producer single-consumer rings, one for gyro events (sensor thread) and one for
 * capture results (camera thread), both drained by gyrofuse_recorder_flush. Each ring has a
 * producer-owned `head` and a consumer-owned `tail`, free-running 32-bit counters (capacity a
 * power of two <= 2^24, so `head - tail` never wraps past the capacity): the producer fills
 * slots, then publishes them with a release store of `head`; the consumer reads `head` with
 * acquire, formats the slots, then hands them back with a release store of `tail`. Counters
 * are written by one thread only (plain load + store, so wait-free) and read by any.
 *
 * One thread per role is enforced: each producer role and the flush take an atomic flag with
 * an exchange on entry (wait-free; a second thread is refused with
 * GYROFUSE_HAL_CONCURRENT_CALL, never waits) and clear it on return. Before that flag, two
 * producers could publish a stale `head`, and the flush then formatted 2^32 stale slots into
 * the file (issue 24). The consumer also checks: `head - tail` above the capacity empties the
 * ring and is counted (`ring_resets`).
 *
 * The sink (write(2) on the descriptor) takes whole lines only: the recorder counts the bytes
 * each write(2) took; a write cut short by a full disk or a size limit is truncated back to the
 * last whole line (ftruncate, on a seekable descriptor), and the lines not written are counted
 * as lost. SIGPIPE and SIGXFSZ are blocked on the flushing thread around the writes (and one
 * the writes raised is taken back with sigtimedwait), so a gone reader or a size limit is an
 * error code, not a dead process. EINTR is retried; EAGAIN is waited out with poll(2) for at
 * most STALL_POLLS * STALL_POLL_MS, then the flush returns GYROFUSE_HAL_SINK_STALLED and keeps
 * the unwritten text for the next flush. Every flush tries the sink again, so recording
 * resumes once the reader or the disk is back. */

#define _POSIX_C_SOURCE 200809L /* write(2), pthread_sigmask, sigtimedwait, poll under -std=c11 */
#include "gyrofuse_recorder.h"

#include <errno.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#if ATOMIC_INT_LOCK_FREE != 2 || ATOMIC_LLONG_LOCK_FREE != 2
#error "the recorder needs lock-free 32- and 64-bit atomics"
#endif

#define MAX_CAPACITY (1u << 24)
#define TEXT_CAPACITY (64u * 1024u)
/* No line is longer: "gyro_uncal" + 20 digits + 3 reals of at most 24 characters; a frame
 * line has at most 5 integers with their keys; a camera line at most 5 reals. */
#define LINE_RESERVE 512u
#define CACHE_LINE 64
/* EAGAIN: poll(2) for POLLOUT this many times, this long each, before the flush gives up. */
#define STALL_POLLS 5
#define STALL_POLL_MS 20

typedef struct {
    int64_t t_ns;
    float rate[3];
    int32_t type;
} gyro_slot;

typedef struct {
    int64_t number;
    int64_t timestamp_ns;
    int64_t exposure_ns;
    int64_t skew_ns;
    int64_t duration_ns;
} frame_slot;

typedef struct {
    /* Producer side. */
    _Atomic uint32_t head;
    _Atomic uint64_t queued;
    _Atomic uint64_t dropped;
    _Atomic int producing; /* taken with an exchange by the one producer in */
    char pad_producer[CACHE_LINE];
    /* Consumer side. */
    _Atomic uint32_t tail;
    char pad_consumer[CACHE_LINE];
    uint32_t mask;
} ring;

struct gyrofuse_recorder {
    ring gyro;
    ring frames;
    _Atomic uint64_t skipped;  /* gyro producer */
    _Atomic uint64_t refused;  /* any refused caller (fetch_add: refused threads race) */
    /* Consumer side. */
    _Atomic int flushing;
    _Atomic uint64_t lines_written;
    _Atomic uint64_t bytes_written;
    _Atomic uint64_t lines_lost;
    _Atomic uint32_t sink_failed;
    _Atomic uint64_t ring_resets;
    _Atomic uint64_t sink_stalls;
    _Atomic uint64_t sink_errors;
    _Atomic uint64_t truncations;
    _Atomic uint64_t fsyncs;
    _Atomic int32_t last_errno;
    int header_written;
    uint32_t fsync_policy;
    uint32_t fsync_interval_ms;
    int64_t last_fsync_ms;
    int unsynced; /* bytes written since the last fsync */
    gyrofuse_config config;
    int fd;
    gyrofuse_recorder_write_fn write;
    void *write_context;
    const char *comment; /* in the allocation, or NULL */
    gyro_slot *gyro_slots;
    frame_slot *frame_slots;
    char *text;
    size_t text_len;  /* bytes formatted */
    size_t text_sent; /* of those, bytes the sink took (non-zero only while stalled) */
    size_t header_end; /* the header's bytes at the start of the text: no records */
};

/* ---- counters owned by one thread ------------------------------------------------------ */

static void bump(_Atomic uint64_t *counter, uint64_t by) {
    atomic_store_explicit(counter, atomic_load_explicit(counter, memory_order_relaxed) + by, memory_order_relaxed);
}

static uint64_t read_counter(const _Atomic uint64_t *counter) {
    return atomic_load_explicit((_Atomic uint64_t *)counter, memory_order_relaxed);
}

/* ---- creation --------------------------------------------------------------------------- */

static int valid_capacity(uint32_t c) { return c >= 1 && c <= MAX_CAPACITY && (c & (c - 1)) == 0; }

static size_t round_up8(size_t n) { return (n + 7u) & ~(size_t)7u; }

gyrofuse_recorder_options gyrofuse_recorder_options_default(void) {
    gyrofuse_recorder_options o;
    memset(&o, 0, sizeof o);
    o.event_capacity = GYROFUSE_RECORDER_DEFAULT_EVENTS;
    o.frame_capacity = GYROFUSE_RECORDER_DEFAULT_FRAMES;
    o.fd = -1;
    o.write = NULL;
    o.write_context = NULL;
    o.comment = NULL;
    return o;
}

static void ring_init(ring *r, uint32_t capacity) {
    atomic_init(&r->head, 0);
    atomic_init(&r->tail, 0);
    atomic_init(&r->queued, 0);
    atomic_init(&r->dropped, 0);
    r->mask = capacity - 1;
}

int gyrofuse_recorder_new(const gyrofuse_config *config, const gyrofuse_recorder_options *options,
                          gyrofuse_recorder **out) {
    size_t comment_len = 0, at, total;
    unsigned char *block;
    gyrofuse_recorder *r;

    if (!config || !options || !out) return GYROFUSE_NULL_POINTER;
    if (!valid_capacity(options->event_capacity) || !valid_capacity(options->frame_capacity)) {
        return GYROFUSE_HAL_BAD_OPTIONS;
    }
    if (!options->write && options->fd < 0) return GYROFUSE_HAL_BAD_OPTIONS;
    if (options->fsync_policy > GYROFUSE_RECORDER_FSYNC_INTERVAL) return GYROFUSE_HAL_BAD_OPTIONS;
    if (options->comment) {
        comment_len = strlen(options->comment);
        if (comment_len > LINE_RESERVE - 8 || strchr(options->comment, '\n') || strchr(options->comment, '\r')) {
            return GYROFUSE_HAL_BAD_OPTIONS;
        }
    }
    /* One block: the recorder, both rings' slots, the text buffer and the comment. Sizes are
     * at most 2^24 * 40 bytes each, far from overflowing a size_t of 32 bits or more. */
    at = round_up8(sizeof *r);
    total = at + round_up8((size_t)options->event_capacity * sizeof(gyro_slot));
    total += round_up8((size_t)options->frame_capacity * sizeof(frame_slot));
    total += TEXT_CAPACITY + comment_len + 1;
    block = (unsigned char *)malloc(total);
    if (!block) return GYROFUSE_HAL_OUT_OF_MEMORY;
    memset(block, 0, total);
    r = (gyrofuse_recorder *)block;
    ring_init(&r->gyro, options->event_capacity);
    ring_init(&r->frames, options->frame_capacity);
    atomic_init(&r->skipped, 0);
    atomic_init(&r->refused, 0);
    atomic_init(&r->flushing, 0);
    atomic_init(&r->lines_written, 0);
    atomic_init(&r->bytes_written, 0);
    atomic_init(&r->lines_lost, 0);
    atomic_init(&r->sink_failed, 0);
    atomic_init(&r->ring_resets, 0);
    atomic_init(&r->sink_stalls, 0);
    atomic_init(&r->sink_errors, 0);
    atomic_init(&r->truncations, 0);
    atomic_init(&r->fsyncs, 0);
    atomic_init(&r->last_errno, 0);
    r->header_written = 0;
    r->fsync_policy = options->fsync_policy;
    r->fsync_interval_ms = options->fsync_interval_ms;
    r->last_fsync_ms = 0;
    r->unsynced = 0;
    r->text_sent = 0;
    r->header_end = 0;
    r->config = *config;
    r->fd = options->fd;
    r->write = options->write;
    r->write_context = options->write_context;
    r->gyro_slots = (gyro_slot *)(block + at);
    at += round_up8((size_t)options->event_capacity * sizeof(gyro_slot));
    r->frame_slots = (frame_slot *)(block + at);
    at += round_up8((size_t)options->frame_capacity * sizeof(frame_slot));
    r->text = (char *)(block + at);
    at += TEXT_CAPACITY;
    r->text_len = 0;
    if (options->comment) {
        memcpy(block + at, options->comment, comment_len + 1);
        r->comment = (const char *)(block + at);
    } else {
        r->comment = NULL;
    }
    *out = r;
    return GYROFUSE_OK;
}

int gyrofuse_recorder_free(gyrofuse_recorder *recorder) {
    int code;
    if (!recorder) return GYROFUSE_OK;
    code = gyrofuse_recorder_flush(recorder);
    free(recorder);
    return code;
}

/* ---- one thread per role ---------------------------------------------------------------- */

/* Takes `flag` for the calling thread, or counts a refusal; wait-free. */
static int enter(gyrofuse_recorder *r, _Atomic int *flag) {
    if (atomic_exchange_explicit(flag, 1, memory_order_acquire) == 0) return 1;
    atomic_fetch_add_explicit(&r->refused, 1, memory_order_relaxed);
    return 0;
}

static void leave(_Atomic int *flag) { atomic_store_explicit(flag, 0, memory_order_release); }

/* ---- producers ------------------------------------------------------------------------- */

/* Slots free for the producer now; none when the indices are impossible (the consumer will
 * reset the ring). */
static uint32_t ring_free(ring *r) {
    uint32_t head = atomic_load_explicit(&r->head, memory_order_relaxed);
    uint32_t tail = atomic_load_explicit(&r->tail, memory_order_acquire);
    uint32_t used = head - tail;
    return used > r->mask + 1 ? 0 : (r->mask + 1) - used;
}

static int is_gyro_type(int32_t type) {
    return type == GYROFUSE_SENSOR_TYPE_GYROSCOPE || type == GYROFUSE_SENSOR_TYPE_GYROSCOPE_UNCALIBRATED;
}

int gyrofuse_recorder_add_sensor_events(gyrofuse_recorder *recorder, const ASensorEvent *events, size_t count) {
    uint32_t head, room, taken = 0;
    uint64_t skipped = 0, dropped = 0;
    size_t i;

    if (!recorder || !events) return GYROFUSE_NULL_POINTER;
    if (count == 0) return GYROFUSE_OK;
    if (!enter(recorder, &recorder->gyro.producing)) return GYROFUSE_HAL_CONCURRENT_CALL;
    head = atomic_load_explicit(&recorder->gyro.head, memory_order_relaxed);
    room = ring_free(&recorder->gyro);
    for (i = 0; i < count; i++) {
        const ASensorEvent *e = &events[i];
        gyro_slot *slot;
        if (e->version != GYROFUSE_SENSOR_EVENT_SIZE || !is_gyro_type(e->type)) {
            skipped++;
            continue;
        }
        if (taken == room) {
            room = ring_free(&recorder->gyro); /* from the unpublished head: the consumer may have made room */
            if (taken == room) {
                dropped++;
                continue;
            }
        }
        slot = &recorder->gyro_slots[(head + taken) & recorder->gyro.mask];
        slot->t_ns = e->timestamp;
        slot->rate[0] = e->data[0];
        slot->rate[1] = e->data[1];
        slot->rate[2] = e->data[2];
        slot->type = e->type;
        taken++;
    }
    atomic_store_explicit(&recorder->gyro.head, head + taken, memory_order_release);
    bump(&recorder->gyro.queued, taken);
    bump(&recorder->gyro.dropped, dropped);
    bump(&recorder->skipped, skipped);
    leave(&recorder->gyro.producing);
    return dropped ? GYROFUSE_HAL_RECORDER_FULL : GYROFUSE_OK;
}

int gyrofuse_recorder_add_gyro(gyrofuse_recorder *recorder, int32_t sensor_type, int64_t t_ns, const float rate[3]) {
    uint32_t head;
    gyro_slot *slot;

    if (!recorder || !rate) return GYROFUSE_NULL_POINTER;
    if (!is_gyro_type(sensor_type)) return GYROFUSE_HAL_BAD_SENSOR_TYPE;
    if (!enter(recorder, &recorder->gyro.producing)) return GYROFUSE_HAL_CONCURRENT_CALL;
    if (ring_free(&recorder->gyro) == 0) {
        bump(&recorder->gyro.dropped, 1);
        leave(&recorder->gyro.producing);
        return GYROFUSE_HAL_RECORDER_FULL;
    }
    head = atomic_load_explicit(&recorder->gyro.head, memory_order_relaxed);
    slot = &recorder->gyro_slots[head & recorder->gyro.mask];
    slot->t_ns = t_ns;
    memcpy(slot->rate, rate, sizeof slot->rate);
    slot->type = sensor_type;
    atomic_store_explicit(&recorder->gyro.head, head + 1, memory_order_release);
    bump(&recorder->gyro.queued, 1);
    leave(&recorder->gyro.producing);
    return GYROFUSE_OK;
}

int gyrofuse_recorder_add_frame(gyrofuse_recorder *recorder, int64_t frame_number, int64_t timestamp_ns,
                                int64_t exposure_ns, int64_t rolling_shutter_skew_ns, int64_t frame_duration_ns) {
    uint32_t head;
    frame_slot *slot;

    if (!recorder) return GYROFUSE_NULL_POINTER;
    if (frame_number < 0) return GYROFUSE_HAL_BAD_FRAME_NUMBER;
    if (!enter(recorder, &recorder->frames.producing)) return GYROFUSE_HAL_CONCURRENT_CALL;
    if (ring_free(&recorder->frames) == 0) {
        bump(&recorder->frames.dropped, 1);
        leave(&recorder->frames.producing);
        return GYROFUSE_HAL_RECORDER_FULL;
    }
    head = atomic_load_explicit(&recorder->frames.head, memory_order_relaxed);
    slot = &recorder->frame_slots[head & recorder->frames.mask];
    slot->number = frame_number;
    slot->timestamp_ns = timestamp_ns;
    slot->exposure_ns = exposure_ns;
    slot->skew_ns = rolling_shutter_skew_ns;
    slot->duration_ns = frame_duration_ns;
    atomic_store_explicit(&recorder->frames.head, head + 1, memory_order_release);
    bump(&recorder->frames.queued, 1);
    leave(&recorder->frames.producing);
    return GYROFUSE_OK;
}

/* ---- consumer -------------------------------------------------------------------------- */

/* A real that reads back (f64::from_str) to the same bits: 17 significant digits, and the
 * recording's spellings of the non-finite values, NaN with its sign. */
static int format_real(char *out, size_t len, double v) {
    if (isnan(v)) return snprintf(out, len, "%s", signbit(v) ? "-NaN" : "NaN");
    if (isinf(v)) return snprintf(out, len, "%s", v < 0 ? "-inf" : "inf");
    return snprintf(out, len, "%.17g", v);
}

/* What one attempt to hand the text to the sink came to. */
enum { SENT, STALLED, FAILED };

/* Record lines (the header's excluded) whose newline lies in text[from, to). */
static uint64_t record_lines(const gyrofuse_recorder *r, size_t from, size_t to) {
    uint64_t n = 0;
    size_t i;
    for (i = from < r->header_end ? r->header_end : from; i < to; i++) n += r->text[i] == '\n';
    return n;
}

static void note_error(gyrofuse_recorder *r, int err) {
    bump(&r->sink_errors, 1);
    atomic_store_explicit(&r->last_errno, err, memory_order_relaxed);
}

/* Takes back a signal that the writes raised for this thread while it was blocked, unless it
 * was pending before them (then it is not ours to swallow). */
static void take_back(int sig, const sigset_t *pending_before) {
    sigset_t one, now;
    struct timespec zero = {0, 0};
    if (sigismember(pending_before, sig) || sigpending(&now) != 0 || !sigismember(&now, sig)) return;
    sigemptyset(&one);
    sigaddset(&one, sig);
    while (sigtimedwait(&one, NULL, &zero) < 0 && errno == EINTR) {
    }
}

/* Waits up to STALL_POLL_MS for the descriptor to take more; 1 when it may. */
static int wait_writable(int fd) {
    struct pollfd p;
    int n;
    p.fd = fd;
    p.events = POLLOUT;
    p.revents = 0;
    do {
        n = poll(&p, 1, STALL_POLL_MS);
    } while (n < 0 && errno == EINTR);
    return n > 0;
}

/* write(2) of text[text_sent, text_len) to the descriptor, counting what it took; SIGPIPE and
 * SIGXFSZ blocked meanwhile. On a hard error after part of a line, a seekable descriptor is
 * truncated back to the last whole line. */
static int fd_send(gyrofuse_recorder *r) {
    sigset_t block, old, before;
    int outcome = SENT, polls = 0, err = 0;

    sigemptyset(&block);
    sigaddset(&block, SIGPIPE);
    sigaddset(&block, SIGXFSZ);
    pthread_sigmask(SIG_BLOCK, &block, &old);
    if (sigpending(&before) != 0) sigemptyset(&before);
    while (r->text_sent < r->text_len) {
        ssize_t n = write(r->fd, r->text + r->text_sent, r->text_len - r->text_sent);
        if (n > 0) {
            bump(&r->lines_written, record_lines(r, r->text_sent, r->text_sent + (size_t)n));
            bump(&r->bytes_written, (uint64_t)n);
            r->text_sent += (size_t)n;
            r->unsynced = 1;
            polls = 0;
            continue;
        }
        err = n == 0 ? EIO : errno;
        if (err == EINTR) continue;
        if (err == EAGAIN || err == EWOULDBLOCK) {
            if (polls++ < STALL_POLLS && wait_writable(r->fd)) continue;
            outcome = STALLED;
            break;
        }
        outcome = FAILED;
        break;
    }
    if (outcome == FAILED) {
        size_t cut = r->text_sent;
        while (cut > 0 && r->text[cut - 1] != '\n') cut--;
        if (cut < r->text_sent) {
            off_t at = lseek(r->fd, 0, SEEK_CUR);
            off_t partial = (off_t)(r->text_sent - cut);
            if (at >= partial && ftruncate(r->fd, at - partial) == 0 && lseek(r->fd, at - partial, SEEK_SET) >= 0) {
                atomic_store_explicit(&r->bytes_written, read_counter(&r->bytes_written) - (uint64_t)partial,
                                      memory_order_relaxed);
                bump(&r->truncations, 1);
            }
        }
        note_error(r, err);
        take_back(SIGPIPE, &before);
        take_back(SIGXFSZ, &before);
    }
    pthread_sigmask(SIG_SETMASK, &old, NULL);
    return outcome;
}

/* Hands the text buffer to the sink. SENT: all of it went (the buffer is empty again);
 * STALLED: part of it waits in the buffer for the next flush; FAILED: what was not written is
 * counted as lost and the buffer emptied. */
static int emit(gyrofuse_recorder *r) {
    int outcome;
    if (r->text_sent == r->text_len) {
        r->text_len = r->text_sent = r->header_end = 0;
        return SENT;
    }
    if (r->write) {
        if (r->write(r->write_context, r->text + r->text_sent, r->text_len - r->text_sent) == 0) {
            bump(&r->lines_written, record_lines(r, r->text_sent, r->text_len));
            bump(&r->bytes_written, r->text_len - r->text_sent);
            r->text_sent = r->text_len;
            outcome = SENT;
        } else {
            note_error(r, 0);
            outcome = FAILED;
        }
    } else {
        outcome = fd_send(r);
    }
    if (outcome == STALLED) {
        bump(&r->sink_stalls, 1);
        return STALLED;
    }
    atomic_store_explicit(&r->sink_failed, outcome == FAILED, memory_order_relaxed);
    if (outcome == FAILED) {
        if (r->header_end > r->text_sent) r->header_written = 0; /* the header again, next time */
        bump(&r->lines_lost, record_lines(r, r->text_sent, r->text_len));
    }
    r->text_len = r->text_sent = r->header_end = 0;
    return outcome;
}

static int64_t now_ms(void) {
    struct timespec t;
    if (clock_gettime(CLOCK_MONOTONIC, &t) != 0) return 0;
    return (int64_t)t.tv_sec * 1000 + t.tv_nsec / 1000000;
}

/* The fsync policy, after a flush that wrote something to the descriptor. */
static void maybe_fsync(gyrofuse_recorder *r) {
    int64_t now;
    if (r->write || !r->unsynced || r->fsync_policy == GYROFUSE_RECORDER_FSYNC_NEVER) return;
    now = now_ms();
    if (r->fsync_policy == GYROFUSE_RECORDER_FSYNC_INTERVAL && r->last_fsync_ms != 0 &&
        now - r->last_fsync_ms < (int64_t)r->fsync_interval_ms) {
        return;
    }
    r->last_fsync_ms = now;
    r->unsynced = 0;
    if (fsync(r->fd) == 0) {
        bump(&r->fsyncs, 1);
    } else if (errno != EINVAL && errno != EROFS) { /* a pipe or a socket: nothing to sync */
        note_error(r, errno);
    }
}

/* Appends printf-style text to the buffer; the caller keeps LINE_RESERVE bytes free. */
static void append(gyrofuse_recorder *r, const char *text) {
    size_t n = strlen(text);
    if (n > TEXT_CAPACITY - r->text_len) n = TEXT_CAPACITY - r->text_len;
    memcpy(r->text + r->text_len, text, n);
    r->text_len += n;
}

static void append_reals(gyrofuse_recorder *r, const double *v, size_t n, char sep) {
    char num[48];
    size_t i;
    for (i = 0; i < n; i++) {
        char one[2] = {sep, 0};
        append(r, one);
        format_real(num, sizeof num, v[i]);
        append(r, num);
    }
}

static void camera_line(gyrofuse_recorder *r, const char *key, const double *v, size_t n) {
    append(r, "camera ");
    append(r, key);
    append_reals(r, v, n, ' ');
    append(r, "\n");
}

static void write_header(gyrofuse_recorder *r) {
    const gyrofuse_config *c = &r->config;
    char line[LINE_RESERVE];

    append(r, "gyrofuse-recording 1\n");
    if (r->comment) {
        append(r, "# ");
        append(r, r->comment);
        append(r, "\n");
    }
    append(r, "# written by the gyrofuse HAL recorder, gyrofuse ");
    append(r, gyrofuse_version());
    append(r, "\n");
    snprintf(line, sizeof line, "camera stream_size %lu %lu\n", (unsigned long)c->stream_width,
             (unsigned long)c->stream_height);
    append(r, line);
    if (c->intrinsics_at_stream_size) {
        camera_line(r, "stream_intrinsics", c->stream_intrinsics, 5);
    } else {
        camera_line(r, "intrinsic_calibration", c->intrinsic_calibration, 5);
        camera_line(r, "pre_correction_active_array", c->pre_correction_active_array, 4);
        camera_line(r, "active_array", c->active_array, 4);
        if (c->has_crop_region) camera_line(r, "crop_region", c->crop_region, 4);
    }
    if (c->has_pose_rotation) {
        camera_line(r, "pose_rotation", c->pose_rotation, 4);
    } else {
        snprintf(line, sizeof line, "camera sensor_orientation %lu\ncamera lens_facing %s\n",
                 (unsigned long)c->sensor_orientation, c->lens_facing == GYROFUSE_LENS_FACING_FRONT ? "front" : "back");
        append(r, line);
    }
    if (c->readout_ns >= 0) {
        snprintf(line, sizeof line, "camera readout_time_ns %lld\n", (long long)c->readout_ns);
        append(r, line);
    }
    snprintf(line, sizeof line, "camera gyro_time_offset_ns %lld\ncamera readout_direction %s\ncamera row_instant %s\n",
             (long long)c->gyro_time_offset_ns,
             c->readout_direction == GYROFUSE_READOUT_BOTTOM_TO_TOP ? "bottom-to-top" : "top-to-bottom",
             c->row_instant == GYROFUSE_ROW_INSTANT_MID_EXPOSURE ? "mid-exposure" : "exposure-start");
    append(r, line);
    /* The header counts as no record; it goes out with the first records. */
    r->header_end = r->text_len;
    r->header_written = 1;
}

static void format_frame(gyrofuse_recorder *r, const frame_slot *f) {
    char line[LINE_RESERVE];
    int n = snprintf(line, sizeof line, "frame %lld number=%lld", (long long)f->timestamp_ns, (long long)f->number);
    if (n > 0 && f->exposure_ns >= 0 && (size_t)n < sizeof line) {
        n += snprintf(line + n, sizeof line - (size_t)n, " exposure_ns=%lld", (long long)f->exposure_ns);
    }
    if (n > 0 && f->duration_ns >= 0 && (size_t)n < sizeof line) {
        n += snprintf(line + n, sizeof line - (size_t)n, " frame_duration_ns=%lld", (long long)f->duration_ns);
    }
    if (n > 0 && f->skew_ns >= 0 && (size_t)n < sizeof line) {
        n += snprintf(line + n, sizeof line - (size_t)n, " skew_ns=%lld", (long long)f->skew_ns);
    }
    append(r, line);
    append(r, "\n");
}

static void format_gyro(gyrofuse_recorder *r, const gyro_slot *g) {
    char line[64];
    double rate[3];
    snprintf(line, sizeof line, "%s %lld", g->type == GYROFUSE_SENSOR_TYPE_GYROSCOPE ? "gyro" : "gyro_uncal",
             (long long)g->t_ns);
    append(r, line);
    rate[0] = (double)g->rate[0];
    rate[1] = (double)g->rate[1];
    rate[2] = (double)g->rate[2];
    append_reals(r, rate, 3, ' ');
    append(r, "\n");
}

/* Drains one ring: formats its slots into the text buffer, handing the slots back as soon as
 * they are formatted (before the sink may block), and the text to the sink when it is full.
 * Without a header in the file, the slots are counted as lost instead (a file of records
 * without its header could not be read). Returns the worst outcome of the sink. */
static int drain(gyrofuse_recorder *r, ring *q, int gyro) {
    uint32_t tail = atomic_load_explicit(&q->tail, memory_order_relaxed);
    uint32_t head = atomic_load_explicit(&q->head, memory_order_acquire);
    uint32_t queued = head - tail, i;
    int worst = SENT;
    if (queued > q->mask + 1) {
        atomic_store_explicit(&q->tail, head, memory_order_release);
        bump(&r->ring_resets, 1);
        return SENT;
    }
    if (!r->header_written) {
        atomic_store_explicit(&q->tail, head, memory_order_release);
        bump(&r->lines_lost, queued);
        return FAILED;
    }
    for (i = 0; i < queued; i++) {
        if (gyro) {
            format_gyro(r, &r->gyro_slots[tail & q->mask]);
        } else {
            format_frame(r, &r->frame_slots[tail & q->mask]);
        }
        tail++;
        if (TEXT_CAPACITY - r->text_len < LINE_RESERVE) {
            int outcome;
            atomic_store_explicit(&q->tail, tail, memory_order_release);
            outcome = emit(r);
            if (outcome == STALLED) return STALLED; /* the rest waits in the ring */
            if (outcome == FAILED) worst = FAILED;
            if (!r->header_written) { /* the header was lost with that text: lose the rest too */
                atomic_store_explicit(&q->tail, head, memory_order_release);
                bump(&r->lines_lost, queued - i - 1);
                return FAILED;
            }
        }
    }
    atomic_store_explicit(&q->tail, tail, memory_order_release);
    return worst;
}

int gyrofuse_recorder_flush(gyrofuse_recorder *recorder) {
    int outcome = SENT, o;
    if (!recorder) return GYROFUSE_NULL_POINTER;
    if (!enter(recorder, &recorder->flushing)) return GYROFUSE_HAL_CONCURRENT_CALL;
    /* Text a stalled sink did not take goes first, so the stream stays in order. */
    if (recorder->text_sent > 0) outcome = emit(recorder);
    if (outcome != STALLED && !recorder->header_written) {
        write_header(recorder);
        outcome = emit(recorder); /* on its own: a sink that fails takes no records without it */
    }
    if (outcome != STALLED) {
        o = drain(recorder, &recorder->frames, 0);
        if (o != STALLED) {
            outcome = o > outcome ? o : outcome;
            o = drain(recorder, &recorder->gyro, 1);
        }
        if (o != STALLED) {
            outcome = o > outcome ? o : outcome;
            o = emit(recorder);
        }
        outcome = o == STALLED ? STALLED : (o > outcome ? o : outcome);
    }
    maybe_fsync(recorder);
    leave(&recorder->flushing);
    if (outcome == STALLED) return GYROFUSE_HAL_SINK_STALLED;
    if (outcome == FAILED || atomic_load_explicit(&recorder->sink_failed, memory_order_relaxed)) {
        return GYROFUSE_HAL_SINK_FAILED;
    }
    return GYROFUSE_OK;
}

int gyrofuse_recorder_stats(const gyrofuse_recorder *recorder, gyrofuse_recorder_stats_t *out) {
    gyrofuse_recorder_stats_t s;
    if (!recorder || !out) return GYROFUSE_NULL_POINTER;
    s.events_queued = read_counter(&recorder->gyro.queued);
    s.events_dropped = read_counter(&recorder->gyro.dropped);
    s.events_skipped = read_counter(&recorder->skipped);
    s.frames_queued = read_counter(&recorder->frames.queued);
    s.frames_dropped = read_counter(&recorder->frames.dropped);
    s.lines_written = read_counter(&recorder->lines_written);
    s.bytes_written = read_counter(&recorder->bytes_written);
    s.lines_lost = read_counter(&recorder->lines_lost);
    s.sink_failed = atomic_load_explicit((_Atomic uint32_t *)&recorder->sink_failed, memory_order_relaxed);
    s.concurrent_refused = read_counter(&recorder->refused);
    s.ring_resets = read_counter(&recorder->ring_resets);
    s.sink_stalls = read_counter(&recorder->sink_stalls);
    s.sink_errors = read_counter(&recorder->sink_errors);
    s.truncations = read_counter(&recorder->truncations);
    s.fsyncs = read_counter(&recorder->fsyncs);
    s.last_errno = atomic_load_explicit((_Atomic int32_t *)&recorder->last_errno, memory_order_relaxed);
    *out = s;
    return GYROFUSE_OK;
}

const char *gyrofuse_hal_result_message(int result) {
    switch (result) {
        case GYROFUSE_HAL_RECORDER_FULL:
            return "a recorder ring was full: the records that did not fit were dropped and counted";
        case GYROFUSE_HAL_SINK_FAILED:
            return "the recorder's sink failed; nothing more is written";
        case GYROFUSE_HAL_BAD_OPTIONS:
            return "the recorder options are invalid (capacity, file descriptor or comment)";
        case GYROFUSE_HAL_OUT_OF_MEMORY:
            return "the allocation at creation failed";
        case GYROFUSE_HAL_BAD_FRAME_NUMBER:
            return "the frame number is negative";
        case GYROFUSE_HAL_BAD_SENSOR_TYPE:
            return "the sensor type is not a gyroscope (4 or 16)";
        case GYROFUSE_HAL_CONCURRENT_CALL:
            return "another thread was in the same role on this recorder at the same time: nothing done";
        case GYROFUSE_HAL_SINK_STALLED:
            return "the file descriptor would block: the rest is kept and written by a later flush";
        default:
            return gyrofuse_result_message(result);
    }
}
