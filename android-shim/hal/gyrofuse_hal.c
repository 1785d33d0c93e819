/* gyrofuse HAL glue (see gyrofuse_hal.h). SPDX-License-Identifier: MIT OR Apache-2.0
 *
 * A thin session over gyrofuse_engine and the recorder: the engine does the checking and the
 * counting of samples; the glue checks pointers and lengths, fans each call out to both, and
 * picks the code to return (the engine's first, since it says what the field will lack). */

#include "gyrofuse_hal.h"

#include <stdint.h>
#include <stdlib.h>

struct gyrofuse_hal_session {
    gyrofuse_engine *engine;
    gyrofuse_recorder *recorder; /* NULL: no recording */
};

int gyrofuse_hal_session_new(const gyrofuse_config *config, const gyrofuse_recorder_options *recording,
                             gyrofuse_hal_session **out) {
    gyrofuse_hal_session *s;
    int code;

    if (!config || !out) return GYROFUSE_NULL_POINTER;
    s = (gyrofuse_hal_session *)malloc(sizeof *s);
    if (!s) return GYROFUSE_HAL_OUT_OF_MEMORY;
    s->engine = NULL;
    s->recorder = NULL;
    code = (int)gyrofuse_engine_new(config, &s->engine);
    if (code == GYROFUSE_OK && recording) code = gyrofuse_recorder_new(config, recording, &s->recorder);
    if (code != GYROFUSE_OK) {
        gyrofuse_engine_free(s->engine);
        free(s);
        return code;
    }
    *out = s;
    return GYROFUSE_OK;
}

int gyrofuse_hal_session_free(gyrofuse_hal_session *session) {
    int code = GYROFUSE_OK;
    if (!session) return GYROFUSE_OK;
    if (session->recorder) code = gyrofuse_recorder_free(session->recorder); /* flushes */
    (void)gyrofuse_engine_free(session->engine);
    free(session);
    return code;
}

int gyrofuse_hal_on_sensor_events(gyrofuse_hal_session *session, const ASensorEvent *events, size_t count) {
    int engine_code, recorder_code = GYROFUSE_OK;

    if (!session || !events) return GYROFUSE_NULL_POINTER;
    if (count > SIZE_MAX / sizeof(ASensorEvent)) return GYROFUSE_BAD_LENGTH;
    if (count == 0) return GYROFUSE_OK;
    engine_code = (int)gyrofuse_engine_push_sensor_events(session->engine, events, count * sizeof(ASensorEvent));
    if (session->recorder) recorder_code = gyrofuse_recorder_add_sensor_events(session->recorder, events, count);
    return engine_code != GYROFUSE_OK ? engine_code : recorder_code;
}

int gyrofuse_hal_on_capture_result(gyrofuse_hal_session *session, int64_t frame_number, int64_t timestamp_ns,
                                   int64_t exposure_ns, int64_t rolling_shutter_skew_ns, int64_t frame_duration_ns) {
    int engine_code, recorder_code = GYROFUSE_OK;

    if (!session) return GYROFUSE_NULL_POINTER;
    engine_code = (int)gyrofuse_engine_push_frame(session->engine, frame_number, timestamp_ns, exposure_ns,
                                                  rolling_shutter_skew_ns);
    if (session->recorder && frame_number >= 0) {
        recorder_code = gyrofuse_recorder_add_frame(session->recorder, frame_number, timestamp_ns, exposure_ns,
                                                    rolling_shutter_skew_ns, frame_duration_ns);
    }
    return engine_code != GYROFUSE_OK ? engine_code : recorder_code;
}

int gyrofuse_hal_flush(gyrofuse_hal_session *session) {
    if (!session) return GYROFUSE_NULL_POINTER;
    return session->recorder ? gyrofuse_recorder_flush(session->recorder) : GYROFUSE_OK;
}

const gyrofuse_engine *gyrofuse_hal_session_engine(const gyrofuse_hal_session *session) {
    return session ? session->engine : NULL;
}

gyrofuse_recorder *gyrofuse_hal_session_recorder(const gyrofuse_hal_session *session) {
    return session ? session->recorder : NULL;
}
