/* The parts of the C clients of a gyrofuse recording that read it and feed an engine: the
 * CHECK and EXPECT macros with their failure count, bit patterns of floats and doubles, the
 * camera records into a gyrofuse_config, frame times, the gyro samples pushed in batches up to
 * a time (with a compute-side call after each batch, as a camera thread would), the frames
 * FIRST_FRAME..LAST_FRAME, and a plane file "gyrofuse-plane LEVEL W H C\n" + W * H * C bytes.
 * Included by replay.c and fused_flow.c; every function is static inline, so a client that
 * uses some of them gets no unused-function warning. */
#ifndef GYROFUSE_TEST_RECORDING_H
#define GYROFUSE_TEST_RECORDING_H

#include "gyrofuse.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FIRST_FRAME 90
#define LAST_FRAME 120
#define PAIR_FROM 100
#define BATCH 64

/* Checks failed so far (one program per translation unit includes this header). */
static int failures = 0;

#define CHECK(cond)                                                                 \
    do {                                                                            \
        if (!(cond)) {                                                              \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
            failures++;                                                             \
        }                                                                           \
    } while (0)

#define EXPECT(call, code)                                                                  \
    do {                                                                                    \
        gyrofuse_result r_ = (call);                                                        \
        if (r_ != (code)) {                                                                 \
            fprintf(stderr, "%s:%d: %s gave %d (%s), expected %d\n", __FILE__, __LINE__, #call, \
                    (int)r_, gyrofuse_result_message((int)r_), (int)(code));               \
            failures++;                                                                     \
        }                                                                                   \
    } while (0)

static inline uint64_t bits64(double v) {
    uint64_t b;
    memcpy(&b, &v, sizeof b);
    return b;
}

static inline uint32_t bits32(float v) {
    uint32_t b;
    memcpy(&b, &v, sizeof b);
    return b;
}

/* Value of "key=VALUE" among the tokens of a frame line, or `fallback`. */
static inline long long frame_field(const char *line, const char *key, long long fallback) {
    const char *p = strstr(line, key);
    return p ? strtoll(p + strlen(key), NULL, 10) : fallback;
}

static inline int read_config(FILE *f, gyrofuse_config *c) {
    char line[512];
    int have_size = 0, have_k = 0;
    while (fgets(line, sizeof line, f)) {
        double k[5];
        unsigned w, h, deg;
        long long v;
        char word[64];
        if (sscanf(line, "camera stream_size %u %u", &w, &h) == 2) {
            c->stream_width = w;
            c->stream_height = h;
            have_size = 1;
        } else if (sscanf(line, "camera stream_intrinsics %lf %lf %lf %lf %lf", &k[0], &k[1], &k[2], &k[3],
                          &k[4]) == 5) {
            c->intrinsics_at_stream_size = 1;
            memcpy(c->stream_intrinsics, k, sizeof k);
            have_k = 1;
        } else if (sscanf(line, "camera sensor_orientation %u", &deg) == 1) {
            c->sensor_orientation = deg;
        } else if (sscanf(line, "camera lens_facing %63s", word) == 1) {
            c->lens_facing = strcmp(word, "front") == 0 ? GYROFUSE_LENS_FACING_FRONT : GYROFUSE_LENS_FACING_BACK;
        } else if (sscanf(line, "camera readout_time_ns %lld", &v) == 1) {
            c->readout_ns = v;
        } else if (sscanf(line, "camera gyro_time_offset_ns %lld", &v) == 1) {
            c->gyro_time_offset_ns = v;
        } else if (sscanf(line, "camera readout_direction %63s", word) == 1) {
            c->readout_direction = strcmp(word, "bottom-to-top") == 0 ? GYROFUSE_READOUT_BOTTOM_TO_TOP
                                                                      : GYROFUSE_READOUT_TOP_TO_BOTTOM;
        } else if (sscanf(line, "camera row_instant %63s", word) == 1) {
            c->row_instant = strcmp(word, "mid-exposure") == 0 ? GYROFUSE_ROW_INSTANT_MID_EXPOSURE
                                                               : GYROFUSE_ROW_INSTANT_EXPOSURE_START;
        }
    }
    return have_size && have_k;
}

/* Timestamp of frame `number`, or -1. */
static inline long long frame_time(FILE *f, long long number) {
    char line[512];
    rewind(f);
    while (fgets(line, sizeof line, f)) {
        if (strncmp(line, "frame ", 6) == 0 && frame_field(line, "number=", -1) == number) {
            return strtoll(line + 6, NULL, 10);
        }
    }
    return -1;
}

static inline void push_gyro_until(FILE *f, const gyrofuse_engine *e, long long until_ns) {
    char line[512];
    int64_t t[BATCH];
    float r[3 * BATCH];
    size_t n = 0;
    gyrofuse_stats s;
    rewind(f);
    while (fgets(line, sizeof line, f)) {
        char *p;
        int i;
        if (strncmp(line, "gyro ", 5) != 0) continue;
        t[n] = strtoll(line + 5, &p, 10);
        if (t[n] > until_ns) continue;
        for (i = 0; i < 3; i++) r[3 * n + (size_t)i] = (float)strtod(p, &p);
        if (++n == BATCH) {
            EXPECT(gyrofuse_engine_push_gyro(e, t, r, n), GYROFUSE_OK);
            EXPECT(gyrofuse_engine_stats(e, &s), GYROFUSE_OK); /* drains the queue */
            n = 0;
        }
    }
    EXPECT(gyrofuse_engine_push_gyro(e, t, r, n), GYROFUSE_OK);
}

static inline void push_frames(FILE *f, const gyrofuse_engine *e) {
    char line[512];
    rewind(f);
    while (fgets(line, sizeof line, f)) {
        long long number;
        if (strncmp(line, "frame ", 6) != 0) continue;
        number = frame_field(line, "number=", -1);
        if (number < FIRST_FRAME || number > LAST_FRAME) continue;
        EXPECT(gyrofuse_engine_push_frame(e, number, strtoll(line + 6, NULL, 10), frame_field(line, "exposure_ns=", 0),
                                          frame_field(line, "skew_ns=", -1)),
               GYROFUSE_OK);
    }
}

/* The source plane of the warps: "gyrofuse-plane LEVEL W H C\n" then W * H * C bytes. */
static inline unsigned char *read_plane(const char *path, unsigned *level, size_t *w, size_t *h, size_t *c) {
    FILE *f = fopen(path, "rb");
    unsigned char *data = NULL;
    unsigned lw, lh, lc;
    if (!f) return NULL;
    if (fscanf(f, "gyrofuse-plane %u %u %u %u", level, &lw, &lh, &lc) == 4 && fgetc(f) == '\n') {
        *w = lw, *h = lh, *c = lc;
        data = (unsigned char *)malloc(*w * *h * *c);
        if (data && fread(data, 1, *w * *h * *c, f) != *w * *h * *c) {
            free(data);
            data = NULL;
        }
    }
    fclose(f);
    return data;
}

#endif /* GYROFUSE_TEST_RECORDING_H */
