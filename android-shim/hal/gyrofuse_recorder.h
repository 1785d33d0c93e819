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
 * Durability (docs/android-hal.md, "What a crash loses"): the file holds whole lines only. A
 * write cut short (a full disk, RLIMIT_FSIZE) is truncated back to the last whole line and the
 * lines not written are counted as `lines_lost`; the next flush tries again, so recording
 * resumes when the disk has room. A descriptor that would block (EAGAIN) is polled for up to
 * 100 ms, then the flush returns GYROFUSE_HAL_SINK_STALLED and keeps what it could not write
 * for the next flush. A reader that is gone (EPIPE) is an error code: SIGPIPE and SIGXFSZ are
 * blocked on the flushing thread while it writes, and one its writes raised is taken back
 * (sigtimedwait), so neither can kill the HAL. What a crash of the process loses: what the
 * rings and the text buffer hold (at most one flush interval), plus, unless fsync_policy says
 * otherwise, what the kernel has not yet written back (nothing is lost to a crash of the
 * process alone once write(2) returned; a power loss can lose what was not fsynced).
 *
 * Threads (each role one thread at a time; the roles may be three different threads):
 *   - gyro producer: gyrofuse_recorder_add_sensor_events, gyrofuse_recorder_add_gyro;
 *   - frame producer: gyrofuse_recorder_add_frame;
 *   - consumer: gyrofuse_recorder_flush (calls the sink; may block on the disk);
 *   - any thread: gyrofuse_recorder_stats;
 *   - gyrofuse_recorder_new / _free: no other call on the recorder may race with them.
 * A second thread in a producer role or in the flush while one is in is refused at once with
 * GYROFUSE_HAL_CONCURRENT_CALL (nothing queued or written; counted as concurrent_refused),
 * never corrupting the rings or waiting.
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
/* Another thread was in the same role (gyro producer, frame producer, flush) on this recorder
 * at that moment: the call did nothing and may be retried. */
#define GYROFUSE_HAL_CONCURRENT_CALL 1006
/* The file descriptor would block (EAGAIN, after 100 ms of poll): what was not written is kept
 * and goes first at the next flush. */
#define GYROFUSE_HAL_SINK_STALLED 1007

/* fsync_policy: never fsync (the default: the kernel writes back on its own; a power loss can
 * lose the last ~30 s, a crash of the process alone loses nothing that write(2) took). */
#define GYROFUSE_RECORDER_FSYNC_NEVER 0u
/* fsync after every flush that wrote something: each costs a journal commit (milliseconds on
 * flash, see docs/android-hal.md), on the flushing thread only. */
#define GYROFUSE_RECORDER_FSYNC_EVERY_FLUSH 1u
/* fsync after a flush that wrote something when the last one is fsync_interval_ms or more
 * ago. */
#define GYROFUSE_RECORDER_FSYNC_INTERVAL 2u

/* Default ring sizes: 16384 gyro events (8 s of two 1 kHz gyroscopes between flushes) and
 * 256 capture results. */
#define GYROFUSE_RECORDER_DEFAULT_EVENTS 16384u
#define GYROFUSE_RECORDER_DEFAULT_FRAMES 256u

/* A sink: writes `len` bytes of whole lines; returns 0 on success, anything else on failure
 * (then those lines are counted as lost; the next flush calls the sink again). Called only from
 * gyrofuse_recorder_flush. */
typedef int (*gyrofuse_recorder_write_fn)(void *context, const char *bytes, size_t len);

/* What to record to. Start from gyrofuse_recorder_options_default(). */
typedef struct {
    /* Gyro events the ring holds between two flushes: a power of two, 1..=2^24. */
    uint32_t event_capacity;
    /* Capture results the ring holds between two flushes: a power of two, 1..=2^24. */
    uint32_t frame_capacity;
    /* Where the text goes when `write` is NULL: a file descriptor open for writing (the
     * recorder writes with write(2), retrying short writes and EINTR, polling on EAGAIN; it
     * never closes it). */
    int fd;
    /* A sink of one's own (then `fd` is unused), with its context. */
    gyrofuse_recorder_write_fn write;
    void *write_context;
    /* A comment written as `# <comment>` after the first line (one line; NULL: none). Copied
     * at creation. */
    const char *comment;
    /* GYROFUSE_RECORDER_FSYNC_* (default NEVER); only for `fd`. */
    uint32_t fsync_policy;
    /* With GYROFUSE_RECORDER_FSYNC_INTERVAL: the least time between two fsyncs, ms. */
    uint32_t fsync_interval_ms;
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
    /* Gyro and frame lines the sink took whole (their newline included). */
    uint64_t lines_written;
    /* Bytes the sink took and kept, header included (bytes truncated back are not counted):
     * for a file written from offset 0, its size. */
    uint64_t bytes_written;
    /* Gyro and frame lines not written because the sink failed (a line cut short included). */
    uint64_t lines_lost;
    /* Non-zero while the sink is failing: its last write failed (0 again after one succeeds). */
    uint32_t sink_failed;
    /* Calls refused because another thread was in the same role (GYROFUSE_HAL_CONCURRENT_CALL). */
    uint64_t concurrent_refused;
    /* Rings found with impossible indices and emptied (a bug or memory corruption). */
    uint64_t ring_resets;
    /* Flushes that stopped on a descriptor that would block (GYROFUSE_HAL_SINK_STALLED). */
    uint64_t sink_stalls;
    /* Failed writes and fsyncs (the last errno is in last_errno; 0 for a sink of one's own). */
    uint64_t sink_errors;
    /* Partial lines cut back from the file after a short write. */
    uint64_t truncations;
    /* fsync(2) calls that succeeded. */
    uint64_t fsyncs;
    /* errno of the last failed write or fsync, 0 if none. */
    int32_t last_errno;
} gyrofuse_recorder_stats_t;

typedef struct gyrofuse_recorder gyrofuse_recorder;

/* Defaults: the default capacities, fd -1, no sink, no comment. */
gyrofuse_recorder_options gyrofuse_recorder_options_default(void);

/* Creates a recorder for the camera `config` (written as the recording's `camera` lines at the
 * first flush) into `*out`; allocates once. On error `*out` is untouched. */
int gyrofuse_recorder_new(const gyrofuse_config *config, const gyrofuse_recorder_options *options,
                          gyrofuse_recorder **out);

/* Flushes what the rings hold (as gyrofuse_recorder_flush: may block on the sink), then frees
 * the recorder; returns that flush's code (what a stalled or failed sink did not take is lost).
 * NULL is a no-op (GYROFUSE_OK). */
int gyrofuse_recorder_free(gyrofuse_recorder *recorder);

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

/* Consumer: writes the header (until it is in the file), then every queued capture result and
 * gyro event, as whole lines, to the sink. May block on the sink (at most 100 ms of it on
 * EAGAIN). GYROFUSE_OK; GYROFUSE_HAL_SINK_FAILED (a write failed: the lines it could not write
 * are counted as `lines_lost`, and the rings are still drained, so that a failed disk never
 * fills a ring; the next flush tries the sink again); GYROFUSE_HAL_SINK_STALLED (the
 * descriptor would block: the rest waits for the next flush); GYROFUSE_HAL_CONCURRENT_CALL.
 * Applies the fsync policy. */
int gyrofuse_recorder_flush(gyrofuse_recorder *recorder);

/* Any thread: the counters into `*out`. */
int gyrofuse_recorder_stats(const gyrofuse_recorder *recorder, gyrofuse_recorder_stats_t *out);

/* The message of any code the glue returns (gyrofuse_result and GYROFUSE_HAL_*); never NULL. */
const char *gyrofuse_hal_result_message(int result);

#ifdef __cplusplus
}
#endif

#endif /* GYROFUSE_RECORDER_H */
