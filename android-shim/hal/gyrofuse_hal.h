/* gyrofuse HAL glue: what a vendor camera HAL calls from its sensor event-queue callback and
 * from its capture-result path. SPDX-License-Identifier: MIT OR Apache-2.0
 *
 * A session wraps one gyrofuse_engine (gyrofuse.h) and, optionally, a recorder
 * (gyrofuse_recorder.h) that writes the session in the gyrofuse recording format for replay on
 * the host. docs/android-hal.md shows the integration.
 *
 * Threads:
 *   - sensor thread (ONE at a time): gyrofuse_hal_on_sensor_events. Wait-free: no lock, no
 *     allocation, no system call, never waits for the other threads or the disk.
 *   - capture-result thread (ONE at a time): gyrofuse_hal_on_capture_result. Takes the
 *     engine's lock briefly (it drains the gyro queue), never touches the disk.
 *   - any thread: gyrofuse_hal_session_engine and the engine's compute calls on it
 *     (gyrofuse_engine_homographies, gyrofuse_engine_field, ...), gyrofuse_hal_session_recorder
 *     and gyrofuse_recorder_stats.
 *   - a low-priority thread (ONE at a time): gyrofuse_hal_flush, which writes the recording
 *     and may block on the disk.
 *   - gyrofuse_hal_session_new / _free: nothing else may run on the session.
 *
 * Memory: gyrofuse_hal_session_new allocates the session, the engine and the recorder once;
 * no later call allocates.
 *
 * Results are `int`: GYROFUSE_OK (0), a gyrofuse_result code, or a GYROFUSE_HAL_* code;
 * gyrofuse_hal_result_message names each. The header compiles as C99 and C++. */

#ifndef GYROFUSE_HAL_H
#define GYROFUSE_HAL_H

#include <stddef.h>
#include <stdint.h>

#include "asensor_event_compat.h"
#include "gyrofuse.h"
#include "gyrofuse_recorder.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct gyrofuse_hal_session gyrofuse_hal_session;

/* Creates a session for `*config` into `*out`: an engine, and a recorder when `recording` is
 * not NULL. Codes: GYROFUSE_NULL_POINTER (config or out NULL), the engine's
 * (GYROFUSE_BAD_CONFIG, ...), the recorder's (GYROFUSE_HAL_BAD_OPTIONS, ...),
 * GYROFUSE_HAL_OUT_OF_MEMORY. On error `*out` is untouched and nothing is left allocated. */
int gyrofuse_hal_session_new(const gyrofuse_config *config, const gyrofuse_recorder_options *recording,
                             gyrofuse_hal_session **out);

/* Flushes the recorder one last time (may block on the disk), then frees everything; returns
 * that flush's code (GYROFUSE_OK without a recorder; NULL is a no-op, GYROFUSE_OK). No other
 * call on the session may run or follow. */
int gyrofuse_hal_session_free(gyrofuse_hal_session *session);

/* Sensor thread: `count` events as ASensorEventQueue_getEvents gives them (any sensor types;
 * the engine takes the configured gyroscope, the recorder both gyroscopes, the rest are
 * skipped). Wait-free. Codes: GYROFUSE_NULL_POINTER (session or events NULL, even for count 0),
 * GYROFUSE_BAD_LENGTH (count * 104 overflows), else the engine's code for the first sample it
 * did not queue (GYROFUSE_GYRO_*, see gyrofuse_engine_push_sensor_events), else
 * GYROFUSE_HAL_RECORDER_FULL if the recorder dropped some, else GYROFUSE_OK (count 0 included).
 * Whatever the code, every event either side could take was taken. */
int gyrofuse_hal_on_sensor_events(gyrofuse_hal_session *session, const ASensorEvent *events, size_t count);

/* Capture-result thread: frame `frame_number`'s ACAMERA_SENSOR_TIMESTAMP,
 * ACAMERA_SENSOR_EXPOSURE_TIME, ACAMERA_SENSOR_ROLLING_SHUTTER_SKEW (negative: unknown, the
 * configured readout is used) and ACAMERA_SENSOR_FRAME_DURATION (negative: unknown, only
 * recorded), ns. The recorder records it whatever the engine says (a replay then sees the same
 * verdict), unless the number is negative. Codes: GYROFUSE_NULL_POINTER, the engine's
 * (GYROFUSE_BAD_FRAME), else GYROFUSE_HAL_RECORDER_FULL, else GYROFUSE_OK. */
int gyrofuse_hal_on_capture_result(gyrofuse_hal_session *session, int64_t frame_number, int64_t timestamp_ns,
                                   int64_t exposure_ns, int64_t rolling_shutter_skew_ns, int64_t frame_duration_ns);

/* Low-priority thread: writes what the recorder holds (gyrofuse_recorder_flush); GYROFUSE_OK
 * when the session records nothing. GYROFUSE_NULL_POINTER for a NULL session. */
int gyrofuse_hal_flush(gyrofuse_hal_session *session);

/* The session's engine, for the compute calls of gyrofuse.h (any thread); NULL for NULL. */
const gyrofuse_engine *gyrofuse_hal_session_engine(const gyrofuse_hal_session *session);

/* The session's recorder (for gyrofuse_recorder_stats), or NULL when it records nothing. */
gyrofuse_recorder *gyrofuse_hal_session_recorder(const gyrofuse_hal_session *session);

#ifdef __cplusplus
}
#endif

#endif /* GYROFUSE_HAL_H */
