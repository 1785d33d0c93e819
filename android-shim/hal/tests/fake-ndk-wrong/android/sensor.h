/* A WRONG stand-in for <android/sensor.h> (see fake-ndk/): reserved0 is three words, so the
 * timestamp and everything after it move by 8 bytes. The layout checks must refuse it. */
#ifndef FAKE_NDK_WRONG_ANDROID_SENSOR_H
#define FAKE_NDK_WRONG_ANDROID_SENSOR_H

#include <stdint.h>

typedef struct ASensorVector {
    union {
        float v[3];
        struct {
            float x, y, z;
        };
        struct {
            float azimuth, pitch, roll;
        };
    };
    int8_t status;
    uint8_t reserved[3];
} ASensorVector;

typedef struct AMetaDataEvent {
    int32_t what;
    int32_t sensor;
} AMetaDataEvent;

typedef struct AUncalibratedEvent {
    union {
        float uncalib[3];
        struct {
            float x_uncalib, y_uncalib, z_uncalib;
        };
    };
    union {
        float bias[3];
        struct {
            float x_bias, y_bias, z_bias;
        };
    };
} AUncalibratedEvent;

typedef struct AHeartRateEvent {
    float bpm;
    int8_t status;
} AHeartRateEvent;

typedef struct ASensorEvent {
    int32_t version;
    int32_t sensor;
    int32_t type;
    int32_t reserved0[3]; /* wrong on purpose: the timestamp moves to byte 24 */
    int64_t timestamp;
    union {
        union {
            float data[16];
            ASensorVector vector;
            ASensorVector acceleration;
            ASensorVector gyro;
            ASensorVector magnetic;
            float temperature;
            float distance;
            float light;
            float pressure;
            float relative_humidity;
            AUncalibratedEvent uncalibrated_acceleration;
            AUncalibratedEvent uncalibrated_gyro;
            AUncalibratedEvent uncalibrated_magnetic;
            AMetaDataEvent meta_data;
            AHeartRateEvent heart_rate;
        };
        union {
            uint64_t data[8];
            uint64_t step_counter;
        } u64;
    };
    uint32_t flags;
    int32_t reserved1[3];
} ASensorEvent;

#endif
