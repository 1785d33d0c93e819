/* The sync calls of the C ABI under abuse, built with AddressSanitizer and
 * UndefinedBehaviorSanitizer (tests/c_abuse.rs). Every plane and match array is a heap block of
 * exactly the length passed, so that a read past it is a sanitizer report.
 *
 * 1. An engine without sync: the sync calls say GYROFUSE_SYNC_NOT_ENABLED, the estimate's
 *    output is untouched; gyrofuse_engine_sync_apply and _reset still work.
 * 2. gyrofuse_engine_new_with_sync with NULLs, a sync configuration out of range, and an
 *    output inside the configuration: refused, the output untouched.
 * 3. gyrofuse_engine_sync_add_luma with NULL planes, a short buffer, a short stride, a plane
 *    above the configured maximum, a zero or NaN scale, unknown frame numbers, frames out of
 *    order: each its own code, nothing held. Then good pairs: GYROFUSE_OK.
 * 4. gyrofuse_engine_sync_add_matches with NULL, too many matches, none usable.
 * 5. gyrofuse_engine_sync_estimate refused: too few pairs, then a still camera; the output
 *    untouched and the message names the refusal. Every 5xx code has a message.
 * 6. gyrofuse_engine_sync_apply: NULL, an impossible estimate (refused, nothing changes), a good
 *    one (the homographies change), gyrofuse_engine_sync_reset (they come back).
 * Exit status 0 = every check passed; prints "sync ok" last. */
#include "recording.h" /* CHECK, EXPECT, failures */

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define W 400
#define H 300

static gyrofuse_config config(void) {
    gyrofuse_config c = gyrofuse_config_default();
    const double k[5] = {573.8534, 575.0448, 406.0101, 309.0112, -0.6974};
    c.stream_width = 800;
    c.stream_height = 600;
    c.intrinsics_at_stream_size = 1;
    memcpy(c.stream_intrinsics, k, sizeof k);
    c.sensor_orientation = 90;
    c.readout_ns = 33312000;
    return c;
}

/* A blobby texture moved by (dx, dy) px, in a heap block of exactly W * H bytes. */
static uint8_t *texture(double dx, double dy) {
    uint8_t *p = malloc(W * H);
    int x, y;
    if (!p) exit(1);
    for (y = 0; y < H; y++) {
        for (x = 0; x < W; x++) {
            double u = x - dx, v = y - dy;
            double t = 128.0 + 60.0 * sin(0.31 * u) * cos(0.23 * v) + 40.0 * sin(0.17 * u + 0.29 * v);
            p[y * W + x] = (uint8_t)t;
        }
    }
    return p;
}

/* Gyro samples every ms over [0, 400) ms at `rate` rad/s about every axis, then frames 1..6
 * 33.3 ms apart from 100 ms. */
static void feed(gyrofuse_engine *e, float rate) {
    int64_t i;
    for (i = 0; i < 400; i++) {
        int64_t t = i * 1000000;
        const float r[3] = {rate, rate, rate};
        EXPECT(gyrofuse_engine_push_gyro(e, &t, r, 1), GYROFUSE_OK);
    }
    for (i = 1; i <= 6; i++) {
        EXPECT(gyrofuse_engine_push_frame(e, i, 100000000 + (i - 1) * 33333333, 5000000, -1),
               GYROFUSE_OK);
    }
}

static int same_bytes(const void *a, const void *b, size_t n) { return memcmp(a, b, n) == 0; }

int main(void) {
    gyrofuse_config c = config();
    gyrofuse_sync_config s = gyrofuse_sync_config_default();
    gyrofuse_engine *plain = NULL, *e = NULL;
    gyrofuse_sync_estimate est, untouched;
    uint8_t *planes[4];
    int i;

    memset(&untouched, 0xA5, sizeof untouched);
    for (i = 0; i < 4; i++) planes[i] = texture(1.5 * i, 0.75 * i);

    /* 1. Without sync. */
    EXPECT(gyrofuse_engine_new(&c, &plain), GYROFUSE_OK);
    if (!plain) return 1;
    feed(plain, 0.0f);
    EXPECT(gyrofuse_engine_sync_add_luma(plain, 1, 2, planes[0], W * H, planes[1], W * H, W, H, W,
                                         2.0f),
           GYROFUSE_SYNC_NOT_ENABLED);
    EXPECT(gyrofuse_engine_sync_add_matches(plain, 1, 2, NULL, 0), GYROFUSE_SYNC_NOT_ENABLED);
    est = untouched;
    EXPECT(gyrofuse_engine_sync_estimate(plain, &est), GYROFUSE_SYNC_NOT_ENABLED);
    CHECK(same_bytes(&est, &untouched, sizeof est));
    EXPECT(gyrofuse_engine_sync_reset(plain), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_sync_reset(NULL), GYROFUSE_NULL_POINTER);

    /* 2. Creation. */
    EXPECT(gyrofuse_engine_new_with_sync(NULL, &s, &e), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_new_with_sync(&c, NULL, &e), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_new_with_sync(&c, &s, NULL), GYROFUSE_NULL_POINTER);
    {
        gyrofuse_sync_config bad = s;
        bad.min_pairs = 1;
        EXPECT(gyrofuse_engine_new_with_sync(&c, &bad, &e), GYROFUSE_BAD_CONFIG);
        bad = s;
        bad.search_step_ns = 0;
        EXPECT(gyrofuse_engine_new_with_sync(&c, &bad, &e), GYROFUSE_BAD_CONFIG);
        bad = s;
        bad.iterations = 0;
        EXPECT(gyrofuse_engine_new_with_sync(&c, &bad, &e), GYROFUSE_BAD_CONFIG);
        CHECK(e == NULL);
        /* The output pointer inside the sync configuration. */
        EXPECT(gyrofuse_engine_new_with_sync(&c, &bad, (gyrofuse_engine **)(void *)&bad),
               GYROFUSE_BAD_BUFFER);
    }
    EXPECT(gyrofuse_engine_new_with_sync(&c, &s, &e), GYROFUSE_OK);
    if (!e) return 1;
    feed(e, 0.0f); /* a still camera */

    /* 3. Luma planes. */
    {
        uint8_t *big = malloc((W + 2) * H);
        if (!big) return 1;
        memset(big, 0, (W + 2) * H);
        EXPECT(gyrofuse_engine_sync_add_luma(NULL, 1, 2, planes[0], W * H, planes[1], W * H, W, H,
                                             W, 2.0f),
               GYROFUSE_NULL_POINTER);
        EXPECT(gyrofuse_engine_sync_add_luma(e, 1, 2, NULL, W * H, planes[1], W * H, W, H, W, 2.0f),
               GYROFUSE_NULL_POINTER);
        EXPECT(gyrofuse_engine_sync_add_luma(e, 1, 2, planes[0], W * H, NULL, W * H, W, H, W, 2.0f),
               GYROFUSE_NULL_POINTER);
        EXPECT(gyrofuse_engine_sync_add_luma(e, 1, 2, planes[0], W * H - 1, planes[1], W * H, W, H,
                                             W, 2.0f),
               GYROFUSE_BAD_LENGTH);
        EXPECT(gyrofuse_engine_sync_add_luma(e, 1, 2, planes[0], W * H, planes[1], W * H, W, H,
                                             W + 1, 2.0f),
               GYROFUSE_BAD_LENGTH);
        EXPECT(gyrofuse_engine_sync_add_luma(e, 1, 2, planes[0], W * H, planes[1], W * H, W, H,
                                             W - 1, 2.0f),
               GYROFUSE_STRIDE_TOO_SMALL);
        EXPECT(gyrofuse_engine_sync_add_luma(e, 1, 2, big, (W + 2) * H, big, (W + 2) * H, W + 2, H,
                                             W + 2, 2.0f),
               GYROFUSE_SYNC_PLANE_TOO_LARGE);
        EXPECT(gyrofuse_engine_sync_add_luma(e, 1, 2, planes[0], W * H, planes[1], W * H, W, H, W,
                                             0.0f),
               GYROFUSE_SYNC_BAD_SCALE);
        EXPECT(gyrofuse_engine_sync_add_luma(e, 1, 2, planes[0], W * H, planes[1], W * H, W, H, W,
                                             (float)NAN),
               GYROFUSE_SYNC_BAD_SCALE);
        EXPECT(gyrofuse_engine_sync_add_luma(e, 1, 99, planes[0], W * H, planes[1], W * H, W, H, W,
                                             2.0f),
               GYROFUSE_UNKNOWN_FRAME);
        EXPECT(gyrofuse_engine_sync_add_luma(e, -1, 2, planes[0], W * H, planes[1], W * H, W, H, W,
                                             2.0f),
               GYROFUSE_UNKNOWN_FRAME);
        EXPECT(gyrofuse_engine_sync_add_luma(e, 2, 1, planes[0], W * H, planes[1], W * H, W, H, W,
                                             2.0f),
               GYROFUSE_SYNC_FRAMES_OUT_OF_ORDER);
        EXPECT(gyrofuse_engine_sync_add_luma(e, 1, 2, planes[0], 4, planes[1], 4, 2, 2, 2, 2.0f),
               GYROFUSE_SYNC_BAD_PLANE);
        free(big);
    }
    /* Nothing is held yet: the estimate names too few pairs. */
    est = untouched;
    EXPECT(gyrofuse_engine_sync_estimate(e, &est), GYROFUSE_SYNC_TOO_FEW_PAIRS);
    CHECK(same_bytes(&est, &untouched, sizeof est));
    EXPECT(gyrofuse_engine_sync_add_luma(e, 1, 2, planes[0], W * H, planes[1], W * H, W, H, W, 2.0f),
           GYROFUSE_OK);
    est = untouched;
    EXPECT(gyrofuse_engine_sync_estimate(e, &est), GYROFUSE_SYNC_TOO_FEW_PAIRS);
    CHECK(same_bytes(&est, &untouched, sizeof est));
    for (i = 1; i < 3; i++) {
        EXPECT(gyrofuse_engine_sync_add_luma(e, i + 1, i + 2, planes[i], W * H, planes[i + 1],
                                             W * H, W, H, W, 2.0f),
               GYROFUSE_OK);
    }

    /* 4. Matches. */
    {
        gyrofuse_point_match *m = malloc(sizeof *m * 40);
        gyrofuse_point_match *off = malloc(sizeof *off * 2);
        if (!m || !off) return 1;
        for (i = 0; i < 40; i++) {
            m[i].a[0] = 20.0f * (float)i;
            m[i].a[1] = 15.0f * (float)i;
            m[i].b[0] = m[i].a[0] + 1.0f;
            m[i].b[1] = m[i].a[1] + 0.5f;
        }
        off[0] = m[0];
        off[0].a[0] = -5.0f;
        off[1] = m[1];
        off[1].b[1] = (float)NAN;
        EXPECT(gyrofuse_engine_sync_add_matches(e, 4, 5, NULL, 3), GYROFUSE_NULL_POINTER);
        EXPECT(gyrofuse_engine_sync_add_matches(e, 4, 5, m, GYROFUSE_SYNC_MAX_MATCHES + 1),
               GYROFUSE_BAD_LENGTH);
        EXPECT(gyrofuse_engine_sync_add_matches(e, 4, 5, NULL, 0), GYROFUSE_SYNC_NO_USABLE_MATCHES);
        EXPECT(gyrofuse_engine_sync_add_matches(e, 4, 5, off, 2), GYROFUSE_SYNC_NO_USABLE_MATCHES);
        EXPECT(gyrofuse_engine_sync_add_matches(e, 4, 77, m, 40), GYROFUSE_UNKNOWN_FRAME);
        EXPECT(gyrofuse_engine_sync_add_matches(e, 4, 5, m, 40), GYROFUSE_OK);
        free(m);
        free(off);
    }

    /* 5. A still camera cannot tell the offset. */
    EXPECT(gyrofuse_engine_sync_estimate(e, NULL), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_sync_estimate(NULL, &est), GYROFUSE_NULL_POINTER);
    est = untouched;
    {
        gyrofuse_result r = gyrofuse_engine_sync_estimate(e, &est);
        const char *why = gyrofuse_result_message((int)r);
        printf("still camera: %d (%s)\n", (int)r, why);
        CHECK(r == GYROFUSE_SYNC_AT_SEARCH_EDGE || r == GYROFUSE_SYNC_MOTION_TOO_WEAK);
        CHECK(strstr(why, "sync refused") != NULL);
        CHECK(same_bytes(&est, &untouched, sizeof est));
    }
    for (i = GYROFUSE_SYNC_NOT_ENABLED; i <= GYROFUSE_SYNC_BAD_ESTIMATE; i++) {
        CHECK(strcmp(gyrofuse_result_message(i), "unknown result code") != 0);
    }

    /* 6. Applying. */
    {
        double before[14 * 9], after[14 * 9], again[14 * 9];
        size_t written = 0;
        gyrofuse_sync_estimate good, bad;
        memset(&good, 0, sizeof good);
        good.gyro_time_offset_ns = 3000000;
        good.readout_ns = 30000000;
        bad = good;
        bad.readout_ns = -1;
        EXPECT(gyrofuse_engine_homographies(plain, 2, 3, before, 14 * 9, &written), GYROFUSE_OK);
        EXPECT(gyrofuse_engine_sync_apply(plain, NULL), GYROFUSE_NULL_POINTER);
        EXPECT(gyrofuse_engine_sync_apply(NULL, &good), GYROFUSE_NULL_POINTER);
        EXPECT(gyrofuse_engine_sync_apply(plain, &bad), GYROFUSE_SYNC_BAD_ESTIMATE);
        bad = good;
        bad.gyro_time_offset_ns = INT64_MIN;
        EXPECT(gyrofuse_engine_sync_apply(plain, &bad), GYROFUSE_SYNC_BAD_ESTIMATE);
        EXPECT(gyrofuse_engine_homographies(plain, 2, 3, after, 14 * 9, &written), GYROFUSE_OK);
        CHECK(same_bytes(before, after, sizeof before));
        EXPECT(gyrofuse_engine_free(plain), GYROFUSE_OK);

        /* A turning camera, so that the time base matters. */
        EXPECT(gyrofuse_engine_new(&c, &plain), GYROFUSE_OK);
        if (!plain) return 1;
        feed(plain, 0.3f);
        EXPECT(gyrofuse_engine_homographies(plain, 2, 3, before, 14 * 9, &written), GYROFUSE_OK);
        EXPECT(gyrofuse_engine_sync_apply(plain, &good), GYROFUSE_OK);
        EXPECT(gyrofuse_engine_homographies(plain, 2, 3, after, 14 * 9, &written), GYROFUSE_OK);
        CHECK(!same_bytes(before, after, sizeof before));
        EXPECT(gyrofuse_engine_sync_reset(plain), GYROFUSE_OK);
        EXPECT(gyrofuse_engine_homographies(plain, 2, 3, again, 14 * 9, &written), GYROFUSE_OK);
        CHECK(same_bytes(before, again, sizeof before));
    }

    EXPECT(gyrofuse_engine_free(e), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_free(plain), GYROFUSE_OK);
    for (i = 0; i < 4; i++) free(planes[i]);
    if (failures) {
        fprintf(stderr, "%d checks failed\n", failures);
        return 1;
    }
    printf("sync ok\n");
    return 0;
}
