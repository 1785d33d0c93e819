/* ASensorEvent for the gyrofuse HAL glue. SPDX-License-Identifier: MIT OR Apache-2.0
 *
 * The glue takes sensor events as the NDK's `ASensorEvent` (104 bytes, the same layout as the
 * sensors HAL's `sensors_event_t`). Where the NDK's <android/sensor.h> is there it is used, and
 * this header checks at compile time that its struct has the layout gyrofuse reads. Elsewhere
 * (a host build, a vendor tree without the NDK headers) it defines a layout-identical
 * `ASensorEvent` with the fields gyrofuse and most HAL code touch (`version`, `sensor`, `type`,
 * `timestamp`, `data[16]`, `vector`, `gyro`, `uncalibrated_gyro`, `u64`, `flags`) and checks
 * that one the same way.
 *
 * Choosing: GYROFUSE_HAVE_ANDROID_SENSOR_H = 1 forces <android/sensor.h>, = 0 forces the
 * compat struct; undefined, <android/sensor.h> is used when building for Android and the
 * header can be found. GYROFUSE_ASSERT_SENSOR_EVENT_LAYOUT(T) checks any other struct that is
 * handed to the glue as an ASensorEvent, for example AOSP's sensors_event_t.
 *
 * The layout (REFERENCE.md §1): int32 version @0 (= 104), int32 sensor @4, int32 type @8,
 * int32 reserved0 @12, int64 timestamp @16 (ns, CLOCK_BOOTTIME), float data[16] @24 (gyro:
 * x, y, z rad/s; uncalibrated: x, y, z, bias x, y, z), uint32 flags @88, int32 reserved1[3] @92.
 * Compiles as C99 (with GCC or Clang), C11 and C++11. */

#ifndef GYROFUSE_ASENSOR_EVENT_COMPAT_H
#define GYROFUSE_ASENSOR_EVENT_COMPAT_H

#include <stddef.h>
#include <stdint.h>

/* ---- compile-time checks --------------------------------------------------------------- */

#if defined(__cplusplus) && __cplusplus >= 201103L
#define GYROFUSE_STATIC_ASSERT(cond, tag) static_assert(cond, #tag)
#elif defined(__STDC_VERSION__) && __STDC_VERSION__ >= 201112L
#define GYROFUSE_STATIC_ASSERT(cond, tag) _Static_assert(cond, #tag)
#else
/* C99: an array of negative size is an error; `tag` keeps the typedef names apart. */
#define GYROFUSE_STATIC_ASSERT(cond, tag) typedef char gyrofuse_static_assert_##tag[(cond) ? 1 : -1]
#endif

/* Size of one sensor event record, bytes; also the value of its `version` field. */
#define GYROFUSE_SENSOR_EVENT_SIZE 104

/* `type` of a calibrated gyroscope event (ASENSOR_TYPE_GYROSCOPE). */
#define GYROFUSE_SENSOR_TYPE_GYROSCOPE 4

/* `type` of an uncalibrated gyroscope event (ASENSOR_TYPE_GYROSCOPE_UNCALIBRATED). */
#define GYROFUSE_SENSOR_TYPE_GYROSCOPE_UNCALIBRATED 16

/* Every field gyrofuse reads of struct type T, where it reads it. `data` is the first float of
 * the payload union (the NDK's anonymous `data[16]`). */
#define GYROFUSE_ASSERT_SENSOR_EVENT_LAYOUT(T, tag)                                      \
    GYROFUSE_STATIC_ASSERT(sizeof(T) == GYROFUSE_SENSOR_EVENT_SIZE, tag##_size);          \
    GYROFUSE_STATIC_ASSERT(offsetof(T, version) == 0, tag##_version);                     \
    GYROFUSE_STATIC_ASSERT(offsetof(T, sensor) == 4, tag##_sensor);                       \
    GYROFUSE_STATIC_ASSERT(offsetof(T, type) == 8, tag##_type);                           \
    GYROFUSE_STATIC_ASSERT(offsetof(T, reserved0) == 12, tag##_reserved0);                \
    GYROFUSE_STATIC_ASSERT(offsetof(T, timestamp) == 16, tag##_timestamp);                \
    GYROFUSE_STATIC_ASSERT(sizeof(((T *)0)->timestamp) == 8, tag##_timestamp_size);       \
    GYROFUSE_STATIC_ASSERT(offsetof(T, data) == 24, tag##_data);                          \
    GYROFUSE_STATIC_ASSERT(sizeof(((T *)0)->data) == 64, tag##_data_size);                \
    GYROFUSE_STATIC_ASSERT(sizeof(((T *)0)->data[0]) == 4, tag##_data_float);             \
    GYROFUSE_STATIC_ASSERT(offsetof(T, flags) == 88, tag##_flags);                        \
    GYROFUSE_STATIC_ASSERT(offsetof(T, reserved1) == 92, tag##_reserved1);                \
    GYROFUSE_STATIC_ASSERT(sizeof(((T *)0)->reserved1) == 12, tag##_reserved1_size)

/* ---- the struct ------------------------------------------------------------------------ */

#ifndef GYROFUSE_HAVE_ANDROID_SENSOR_H
#if defined(__ANDROID__) && defined(__has_include)
#if __has_include(<android/sensor.h>)
#define GYROFUSE_HAVE_ANDROID_SENSOR_H 1
#endif
#endif
#endif
#ifndef GYROFUSE_HAVE_ANDROID_SENSOR_H
#define GYROFUSE_HAVE_ANDROID_SENSOR_H 0
#endif

#if GYROFUSE_HAVE_ANDROID_SENSOR_H

#include <android/sensor.h>

#else /* no NDK: a layout-identical ASensorEvent */

#if defined(__GNUC__) || defined(__clang__)
/* Anonymous members are C11 and C++; __extension__ lets a C99 -pedantic build take them. */
#define GYROFUSE_ANONYMOUS __extension__
#else
#define GYROFUSE_ANONYMOUS
#endif

/* A three-axis value with its accuracy (`SENSOR_STATUS_*`), the NDK's ASensorVector. */
typedef struct ASensorVector {
    GYROFUSE_ANONYMOUS union {
        float v[3];
        GYROFUSE_ANONYMOUS struct {
            float x;
            float y;
            float z;
        };
    };
    int8_t status;
    uint8_t reserved[3];
} ASensorVector;

/* An uncalibrated reading and the driver's bias estimate, the NDK's AUncalibratedEvent. C99
 * refuses a struct whose members are all anonymous, so there it has the arrays only. */
typedef struct AUncalibratedEvent {
#if defined(__cplusplus) || (defined(__STDC_VERSION__) && __STDC_VERSION__ >= 201112L)
    GYROFUSE_ANONYMOUS union {
        float uncalib[3];
        GYROFUSE_ANONYMOUS struct {
            float x_uncalib;
            float y_uncalib;
            float z_uncalib;
        };
    };
    GYROFUSE_ANONYMOUS union {
        float bias[3];
        GYROFUSE_ANONYMOUS struct {
            float x_bias;
            float y_bias;
            float z_bias;
        };
    };
#else
    float uncalib[3];
    float bias[3];
#endif
} AUncalibratedEvent;

/* One sensor event, 104 bytes. */
typedef struct ASensorEvent {
    int32_t version; /* sizeof(ASensorEvent) = 104 */
    int32_t sensor;  /* sensor handle */
    int32_t type;    /* ASENSOR_TYPE_* */
    int32_t reserved0;
    int64_t timestamp; /* ns, CLOCK_BOOTTIME */
    GYROFUSE_ANONYMOUS union {
        GYROFUSE_ANONYMOUS union {
            float data[16];
            ASensorVector vector;
            ASensorVector acceleration;
            ASensorVector gyro;
            ASensorVector magnetic;
            AUncalibratedEvent uncalibrated_gyro;
            AUncalibratedEvent uncalibrated_magnetic;
            AUncalibratedEvent uncalibrated_acceleration;
        };
        union {
            uint64_t data[8];
            uint64_t step_counter;
        } u64;
    };
    uint32_t flags;
    int32_t reserved1[3];
} ASensorEvent;

#undef GYROFUSE_ANONYMOUS

#endif /* GYROFUSE_HAVE_ANDROID_SENSOR_H */

GYROFUSE_ASSERT_SENSOR_EVENT_LAYOUT(ASensorEvent, asensor_event);
GYROFUSE_STATIC_ASSERT(sizeof(ASensorVector) == 16, asensor_vector_size);
GYROFUSE_STATIC_ASSERT(sizeof(AUncalibratedEvent) == 24, auncalibrated_event_size);

#endif /* GYROFUSE_ASENSOR_EVENT_COMPAT_H */
