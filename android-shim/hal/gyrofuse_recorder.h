/* gyrofuse recorder: writes a camera session in the gyrofuse recording format (version 1,
 * docs/recording-format.md) so that it can be replayed on the host (`gyrofuse homographies
 * --log rec.txt ...`). SPDX-License-Identifier: MIT OR Apache-2.0
 *
 * The sensor thread and the camera thread never touch the disk: each hands its records to a
 * fixed ring allocated at `gyrofuse_recorder_new` (wait-free, no lock, no allocation, no system
 * call), and a low-priority thread calls `gyrofuse_recorder_flush`, which formats what the
 * rings hold into a buffer allocated at creation and hands it to the sink (by default write(2)
 * on a file descriptor). When a ring is full the records that do not fit are dropped and
 * counted; what reaches the file is always whole lines, in the order each producer gave them.
 *
 * Threads (each role one thread at a time; the roles may be three different threads):
 *   - gyro producer: gyrofuse_recorder_add_sensor_events, gyrofuse_recorder_add_gyro;
 *   - frame producer: gyrofuse_recorder_add_frame;
 *   - consumer: gyrofuse_recorder_flush (calls the sink; may block on the disk);
 *   - any thread: gyrofuse_recorder_stats;
 *   - gyrofuse_recorder_new / _free: no other call on the recorder may race with them.
 *
 * Memory: `gyrofuse_recorder_new` allocates once (the two rings and the text buffer, about
 * 24 * event_capacity + 40 * frame_capacity + 64 KiB bytes); nothing else allocates. Reals are
 * written with snprintf("%.17g") of their double value (for a float rate, its exact double), so
 * that they read back to the same bits; integers plain.
 *
 * Results are `int`: GYROFUSE_OK (0), the gyrofuse_result codes of gyrofuse.h where one fits
 * (GYROFUSE_NULL_POINTER, GYROFUSE_BAD_LENGTH, GYROFUSE_BAD_CONFIG), and the GYROFUSE_HAL_*
 * codes below. The header compiles as C99 and C++; the implementation needs C11 atomics. */

#ifndef GYROFUSE_RECORDER_H
#define GYROFUSE_RECORDER_H

#include <stddef.h>
#include <stdint.h>

#include "asensor_event_compat.h"
#include "gyrofuse.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Codes of the HAL glue, above every gyrofuse_result (1000..1099 is reserved for them). */

/* A recorder ring was full: the records that did not fit were dropped and counted. */
#define GYROFUSE_HAL_RECORDER_FULL 1000
/* The sink failed (or failed before); nothing more is written. */
#define GYROFUSE_HAL_SINK_FAILED 1001
/* The recorder options are invalid (a capacity is 0, not a power of two, or above 2^24). */
#define GYROFUSE_HAL_BAD_OPTIONS 1002
/* The one allocation at creation failed. */
#define GYROFUSE_HAL_OUT_OF_MEMORY 1003
/* A frame number is negative (the recording numbers frames from 0 up). */
#define GYROFUSE_HAL_BAD_FRAME_NUMBER 1004
/* A sensor type that is not a gyroscope (4 or 16) was given to gyrofuse_recorder_add_gyro. */
#define GYROFUSE_HAL_BAD_SENSOR_TYPE 1005

/* Default ring sizes: 16384 gyro events (8 s of two 1 kHz gyroscopes between flushes) and
 * 256 capture results. */
#define GYROFUSE_RECORDER_DEFAULT_EVENTS 16384u
#define GYROFUSE_RECORDER_DEFAULT_FRAMES 256u

/* A sink: writes `len` bytes of whole lines; returns 0 on success, anything else on failure
 * (after which the recorder writes nothing more). Called only from gyrofuse_recorder_flush. */
typedef int (*gyrofuse_recorder_write_fn)(void *context, const char *bytes, size_t len);

/* What to record to. Start from gyrofuse_recorder_options_default(). */
typedef struct {
    /* Gyro events the ring holds between two flushes: a power of two, 1..=2^24. */
    uint32_t event_capacity;
    /* Capture results the ring holds between two flushes: a power of two, 1..=2^24. */
    uint32_t frame_capacity;
    /* Where the text goes when `write` is NULL: a file descriptor open for writing (the
     * recorder writes with write(2), retrying short writes and EINTR; it never closes it). */
    int fd;
    /* A sink of one's own (then `fd` is unused), with its context. */
    gyrofuse_recorder_write_fn write;
    void *write_context;
    /* A comment written as `# <comment>` after the first line (one line; NULL: none). Copied
     * at creation. */
    const char *comment;
} gyrofuse_recorder_options;

/* Counters, as gyrofuse_recorder_stats gives them. */
typedef struct {
    /* Gyro events (calibrated and uncalibrated) taken into the ring. */
    uint64_t events_queued;
    /* Gyro events dropped because the ring was full. */
    uint64_t events_dropped;
    /* Events of other sensor types, and records whose `version` is not 104, not recorded. */
    uint64_t events_skipped;
    /* Capture results taken into the ring. */
    uint64_t frames_queued;
    /* Capture results dropped because the ring was full. */
    uint64_t frames_dropped;
    /* Gyro and frame lines handed to the sink. */
    uint64_t lines_written;
    /* Bytes handed to the sink, header included. */
    uint64_t bytes_written;
    /* Lines thrown away because the sink had failed. */
    uint64_t lines_lost;
    /* Non-zero once the sink has failed. */
    uint32_t sink_failed;
} gyrofuse_recorder_stats_t;

typedef struct gyrofuse_recorder gyrofuse_recorder;

/* Defaults: the default capacities, fd -1, no sink, no comment. */
gyrofuse_recorder_options gyrofuse_recorder_options_default(void);

/* Creates a recorder for the camera `config` (written as the recording's `camera` lines at the
 * first flush) into `*out`; allocates once. On error `*out` is untouched. */
int gyrofuse_recorder_new(const gyrofuse_config *config, const gyrofuse_recorder_options *options,
                          gyrofuse_recorder **out);

/* Frees a recorder without flushing (flush first to keep what the rings hold); NULL is a
 * no-op. */
void gyrofuse_recorder_free(gyrofuse_recorder *recorder);

/* Gyro producer: queues the gyroscope events (types 4 and 16, `version` 104) among `count`
 * events; the rest are counted as skipped. Wait-free. GYROFUSE_OK, or
 * GYROFUSE_HAL_RECORDER_FULL when some did not fit (they are dropped and counted). `events`
 * must be non-NULL even when `count` is 0 (then nothing happens). */
int gyrofuse_recorder_add_sensor_events(gyrofuse_recorder *recorder, const ASensorEvent *events, size_t count);

/* Gyro producer: queues one gyro sample of `sensor_type` (4 or 16; others are
 * GYROFUSE_HAL_BAD_SENSOR_TYPE), ns and rad/s as gyrofuse_engine_push_gyro takes them.
 * Wait-free. */
int gyrofuse_recorder_add_gyro(gyrofuse_recorder *recorder, int32_t sensor_type, int64_t t_ns, const float rate[3]);

/* Frame producer: queues one capture result: frame number (>= 0), android.sensor.timestamp,
 * exposure time, rolling-shutter skew and frame duration (ns; a negative exposure, skew or
 * duration is left out of the line). Wait-free. */
int gyrofuse_recorder_add_frame(gyrofuse_recorder *recorder, int64_t frame_number, int64_t timestamp_ns,
                                int64_t exposure_ns, int64_t rolling_shutter_skew_ns, int64_t frame_duration_ns);

/* Consumer: writes the header (first call only), then every queued capture result and gyro
 * event, as whole lines, to the sink. May block on the sink. GYROFUSE_OK or
 * GYROFUSE_HAL_SINK_FAILED (once the sink has failed, flushes still drain the rings and count
 * what they throw away as `lines_lost`, so that a failed disk never fills a ring). */
int gyrofuse_recorder_flush(gyrofuse_recorder *recorder);

/* Any thread: the counters into `*out`. */
int gyrofuse_recorder_stats(const gyrofuse_recorder *recorder, gyrofuse_recorder_stats_t *out);

/* The message of any code the glue returns (gyrofuse_result and GYROFUSE_HAL_*); never NULL. */
const char *gyrofuse_hal_result_message(int result);

#ifdef __cplusplus
}
#endif

#endif /* GYROFUSE_RECORDER_H */
