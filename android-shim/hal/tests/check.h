/* CHECK and EXPECT of the HAL glue's C tests, with their count of failed checks (atomic: the
 * tests' producer threads check too). EXPECT names any code with gyrofuse_hal_result_message.
 * Included by replay_hal.c, recorder_stress.c and recorder_abuse.c, once per program. */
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

#endif /* GYROFUSE_HAL_TEST_CHECK_H */
