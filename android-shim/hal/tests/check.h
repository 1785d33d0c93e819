/* CHECK and EXPECT of the HAL glue's C tests, with their count of failed checks (atomic: the
 * tests' producer threads check too; EXPECT names any code with gyrofuse_hal_result_message),
 * and camera(), the Mi CC9's 800x600 stream as the synthetic tests configure it. Included by
 * replay_hal.c, recorder_stress.c and recorder_abuse.c, once per program. */
#ifndef GYROFUSE_HAL_TEST_CHECK_H
#define GYROFUSE_HAL_TEST_CHECK_H

#include <stdatomic.h>
#include <stdio.h>

#include "gyrofuse_hal.h"

static atomic_int failures;

#define CHECK(cond)                                                                  \
    do {                                                                             \
        if (!(cond)) {                                                               \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
            failures++;                                                              \
        }                                                                            \
    } while (0)

#define EXPECT(call, code)                                                                          \
    do {                                                                                            \
        int r_ = (call);                                                                            \
        if (r_ != (code)) {                                                                         \
            fprintf(stderr, "%s:%d: %s gave %d (%s), expected %d\n", __FILE__, __LINE__, #call, r_, \
                    gyrofuse_hal_result_message(r_), (int)(code));                                 \
            failures++;                                                                             \
        }                                                                                           \
    } while (0)

/* Made on the first call (from the main thread). */
static inline const gyrofuse_config *camera(void) {
    static gyrofuse_config c;
    static int made = 0;
    if (!made) {
        c = gyrofuse_config_default();
        c.stream_width = 800;
        c.stream_height = 600;
        c.intrinsics_at_stream_size = 1;
        c.stream_intrinsics[0] = 573.8534;
        c.stream_intrinsics[1] = 575.0448;
        c.stream_intrinsics[2] = 406.0101;
        c.stream_intrinsics[3] = 309.0112;
        c.stream_intrinsics[4] = -0.6974;
        c.sensor_orientation = 90;
        c.readout_ns = 33312000;
        made = 1;
    }
    return &c;
}

#endif /* GYROFUSE_HAL_TEST_CHECK_H */
