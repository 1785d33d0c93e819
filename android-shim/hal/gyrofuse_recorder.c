/* gyrofuse recorder (see gyrofuse_recorder.h). SPDX-License-Identifier: MIT OR Apache-2.0
 *
 * Two single-producer single-consumer rings, one for gyro events (sensor thread) and one for
 * capture results (camera thread), both drained by gyrofuse_recorder_flush. Each ring has a
 * producer-owned `head` and a consumer-owned `tail`, free-running 32-bit counters (capacity a
 * power of two <= 2^24, so `head - tail` never wraps past the capacity): the producer fills
 * slots, then publishes them with a release store of `head`; the consumer reads `head` with
 * acquire, formats the slots, then hands them back with a release store of `tail`. Counters
 * are written by one thread only (plain load + store, so wait-free) and read by any. */

#define _POSIX_C_SOURCE 200809L /* write(2) under -std=c11 */
#include "gyrofuse_recorder.h"

#include <errno.h>
#include <math.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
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
    char pad_producer[CACHE_LINE];
    /* Consumer side. */
    _Atomic uint32_t tail;
    char pad_consumer[CACHE_LINE];
    uint32_t mask;
} ring;

struct gyrofuse_recorder {
    ring gyro;
    ring frames;
    _Atomic uint64_t skipped; /* gyro producer */
    /* Consumer side. */
    _Atomic uint64_t lines_written;
    _Atomic uint64_t bytes_written;
    _Atomic uint64_t lines_lost;
    _Atomic uint32_t sink_failed;
    int header_written;
    gyrofuse_config config;
    int fd;
    gyrofuse_recorder_write_fn write;
    void *write_context;
    const char *comment; /* in the allocation, or NULL */
    gyro_slot *gyro_slots;
    frame_slot *frame_slots;
    char *text;
    size_t text_len;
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
    atomic_init(&r->lines_written, 0);
    atomic_init(&r->bytes_written, 0);
    atomic_init(&r->lines_lost, 0);
    atomic_init(&r->sink_failed, 0);
    r->header_written = 0;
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

void gyrofuse_recorder_free(gyrofuse_recorder *recorder) { free(recorder); }

/* ---- producers ------------------------------------------------------------------------- */

/* Slots free for the producer now. */
static uint32_t ring_free(ring *r) {
    uint32_t head = atomic_load_explicit(&r->head, memory_order_relaxed);
    uint32_t tail = atomic_load_explicit(&r->tail, memory_order_acquire);
    return (r->mask + 1) - (head - tail);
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
    return dropped ? GYROFUSE_HAL_RECORDER_FULL : GYROFUSE_OK;
}

int gyrofuse_recorder_add_gyro(gyrofuse_recorder *recorder, int32_t sensor_type, int64_t t_ns, const float rate[3]) {
    uint32_t head;
    gyro_slot *slot;

    if (!recorder || !rate) return GYROFUSE_NULL_POINTER;
    if (!is_gyro_type(sensor_type)) return GYROFUSE_HAL_BAD_SENSOR_TYPE;
    if (ring_free(&recorder->gyro) == 0) {
        bump(&recorder->gyro.dropped, 1);
        return GYROFUSE_HAL_RECORDER_FULL;
    }
    head = atomic_load_explicit(&recorder->gyro.head, memory_order_relaxed);
    slot = &recorder->gyro_slots[head & recorder->gyro.mask];
    slot->t_ns = t_ns;
    memcpy(slot->rate, rate, sizeof slot->rate);
    slot->type = sensor_type;
    atomic_store_explicit(&recorder->gyro.head, head + 1, memory_order_release);
    bump(&recorder->gyro.queued, 1);
    return GYROFUSE_OK;
}

int gyrofuse_recorder_add_frame(gyrofuse_recorder *recorder, int64_t frame_number, int64_t timestamp_ns,
                                int64_t exposure_ns, int64_t rolling_shutter_skew_ns, int64_t frame_duration_ns) {
    uint32_t head;
    frame_slot *slot;

    if (!recorder) return GYROFUSE_NULL_POINTER;
    if (frame_number < 0) return GYROFUSE_HAL_BAD_FRAME_NUMBER;
    if (ring_free(&recorder->frames) == 0) {
        bump(&recorder->frames.dropped, 1);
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

static int sink_write(gyrofuse_recorder *r, const char *bytes, size_t len) {
    if (r->write) return r->write(r->write_context, bytes, len);
    while (len > 0) {
        ssize_t n = write(r->fd, bytes, len);
        if (n < 0) {
            if (errno == EINTR) continue;
            return -1;
        }
        if (n == 0) return -1;
        bytes += n;
        len -= (size_t)n;
    }
    return 0;
}

/* Hands the text buffer to the sink; `lines` is how many records it holds. */
static void emit(gyrofuse_recorder *r, uint64_t lines) {
    if (r->text_len == 0) return;
    if (atomic_load_explicit(&r->sink_failed, memory_order_relaxed)) {
        bump(&r->lines_lost, lines);
    } else if (sink_write(r, r->text, r->text_len) != 0) {
        atomic_store_explicit(&r->sink_failed, 1, memory_order_relaxed);
        bump(&r->lines_lost, lines);
    } else {
        bump(&r->lines_written, lines);
        bump(&r->bytes_written, r->text_len);
    }
    r->text_len = 0;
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
    /* The header counts as no record; its bytes are counted by emit's caller below. */
    if (atomic_load_explicit(&r->sink_failed, memory_order_relaxed) == 0) {
        if (sink_write(r, r->text, r->text_len) != 0) {
            atomic_store_explicit(&r->sink_failed, 1, memory_order_relaxed);
        } else {
            bump(&r->bytes_written, r->text_len);
        }
    }
    r->text_len = 0;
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
 * they are formatted (before the sink may block), and the text to the sink when it is full. */
static void drain(gyrofuse_recorder *r, ring *q, int gyro) {
    uint32_t tail = atomic_load_explicit(&q->tail, memory_order_relaxed);
    uint32_t head = atomic_load_explicit(&q->head, memory_order_acquire);
    uint64_t lines = 0;
    while (tail != head) {
        if (gyro) {
            format_gyro(r, &r->gyro_slots[tail & q->mask]);
        } else {
            format_frame(r, &r->frame_slots[tail & q->mask]);
        }
        tail++;
        lines++;
        if (TEXT_CAPACITY - r->text_len < LINE_RESERVE) {
            atomic_store_explicit(&q->tail, tail, memory_order_release);
            emit(r, lines);
            lines = 0;
        }
    }
    atomic_store_explicit(&q->tail, tail, memory_order_release);
    emit(r, lines);
}

int gyrofuse_recorder_flush(gyrofuse_recorder *recorder) {
    if (!recorder) return GYROFUSE_NULL_POINTER;
    if (!recorder->header_written) write_header(recorder);
    drain(recorder, &recorder->frames, 0);
    drain(recorder, &recorder->gyro, 1);
    return atomic_load_explicit(&recorder->sink_failed, memory_order_relaxed) ? GYROFUSE_HAL_SINK_FAILED : GYROFUSE_OK;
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
        default:
            return gyrofuse_result_message(result);
    }
}
