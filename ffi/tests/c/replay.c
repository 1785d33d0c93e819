/* Replays a gyrofuse recording through the C API and checks bad input.
 *
 *   replay RECORDING PLANE OUT EXPECTED_VERSION
 *
 * Pushes the camera characteristics into a gyrofuse_config, every gyro sample up to frame
 * LAST_FRAME (in batches, with a compute-side call after each batch to drain the queue, as a
 * camera thread would), then frames FIRST_FRAME..LAST_FRAME; runs the bad-input checks; then
 * writes to OUT, as the hex bits of each value: for each pair (n, n + 1), n = PAIR_FROM..PAIR_TO,
 * the homographies; the level-2 forward field of the first pair; the 8-bit image PLANE warped
 * by that pair (constant border WARP_BORDER_U8) and a float plane made from its first channel
 * (v / 255 - 0.5, replicated border), both at PLANE's level. PLANE is
 * "gyrofuse-plane LEVEL WIDTH HEIGHT CHANNELS\n" and then the rows of interleaved bytes.
 * tests/common/replay.rs compares OUT bit for bit with gyrofuse_core. Rates are parsed with
 * strtod (correctly rounded) and converted to float, as Rust's `as f32` does.
 * Exit status 0 = every check passed. */
#include "gyrofuse.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "recording.h"

#define PAIR_TO 110
#define WARP_BORDER_U8 17
#define NEVER 5000 /* a frame number never pushed */

/* What bad input must leave as it was: the statistics, and the results of a pair already
 * computable (homographies and a level-7 field, bit for bit). */
struct intact {
    gyrofuse_stats stats;
    double h[9 * GYROFUSE_DEFAULT_PATCHES];
    float field[2 * 6 * 4];
};

static void snapshot(const gyrofuse_engine *e, struct intact *out) {
    size_t written = 0;
    EXPECT(gyrofuse_engine_stats(e, &out->stats), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_homographies(e, PAIR_FROM, PAIR_FROM + 1, out->h, 9 * GYROFUSE_DEFAULT_PATCHES, &written),
           GYROFUSE_OK);
    CHECK(written == 9 * GYROFUSE_DEFAULT_PATCHES);
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, PAIR_FROM + 1, 7, GYROFUSE_DIRECTION_FORWARD, out->field, 48, 6, 4, 12),
           GYROFUSE_OK);
}

/* After bad input: nothing pushed is lost, and only the `more_rejected` refused samples and
 * `more_frames` new frames are counted. */
static void check_intact(const gyrofuse_engine *e, const struct intact *before, uint64_t more_rejected,
                         uint64_t more_frames, int line) {
    struct intact now;
    snapshot(e, &now);
    if (now.stats.accepted != before->stats.accepted || now.stats.duplicates != before->stats.duplicates ||
        now.stats.rejected != before->stats.rejected + more_rejected ||
        now.stats.dropped_oldest != before->stats.dropped_oldest ||
        now.stats.queue_dropped != before->stats.queue_dropped || now.stats.gaps != before->stats.gaps ||
        now.stats.longest_spacing_ns != before->stats.longest_spacing_ns || now.stats.held != before->stats.held ||
        now.stats.frames_held != before->stats.frames_held + more_frames) {
        fprintf(stderr, "%s:%d: statistics changed by bad input\n", __FILE__, line);
        failures++;
    }
    if (memcmp(now.h, before->h, sizeof now.h) != 0 || memcmp(now.field, before->field, sizeof now.field) != 0) {
        fprintf(stderr, "%s:%d: results changed by bad input\n", __FILE__, line);
        failures++;
    }
}

/* Bad input: documented codes, nothing crashes, outputs untouched, nothing pushed is lost. */
static void bad_input(const gyrofuse_engine *e, const gyrofuse_config *good, long long last_ns) {
    struct intact before;
    gyrofuse_engine *other = (gyrofuse_engine *)&before; /* a sentinel: must stay unchanged */
    gyrofuse_config bad = *good;
    int64_t t[2] = {0, 0};
    float r[6] = {0, 0, 0, 0, 0, 0};
    double h[9 * GYROFUSE_MAX_PATCHES];
    float field[2 * 6 * 4], fsrc[6 * 4 * 3], fdst[6 * 4 * 3];
    unsigned char events[2 * 104], src[6 * 4 * 3], dst[6 * 4 * 3];
    const float inf = INFINITY;
    size_t written = 12345, i;
    int32_t word;

    snapshot(e, &before);
    t[0] = t[1] = (int64_t)before.stats.longest_spacing_ns; /* any time: these samples are refused */

    EXPECT(gyrofuse_engine_new(NULL, &other), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_new(good, NULL), GYROFUSE_NULL_POINTER);
    bad.patches = 0;
    EXPECT(gyrofuse_engine_new(&bad, &other), GYROFUSE_BAD_CONFIG);
    bad = *good;
    bad.patches = GYROFUSE_MAX_PATCHES + 1;
    EXPECT(gyrofuse_engine_new(&bad, &other), GYROFUSE_BAD_CONFIG);
    bad = *good;
    bad.stream_width = 0;
    EXPECT(gyrofuse_engine_new(&bad, &other), GYROFUSE_BAD_CONFIG);
    bad = *good;
    bad.sensor_orientation = 45;
    EXPECT(gyrofuse_engine_new(&bad, &other), GYROFUSE_BAD_CONFIG);
    bad = *good;
    bad.stream_intrinsics[0] = NAN;
    EXPECT(gyrofuse_engine_new(&bad, &other), GYROFUSE_BAD_CONFIG);
    bad = *good;
    bad.max_abs_rate = NAN;
    EXPECT(gyrofuse_engine_new(&bad, &other), GYROFUSE_BAD_CONFIG);
    bad = *good;
    bad.max_gap_ns = 0;
    EXPECT(gyrofuse_engine_new(&bad, &other), GYROFUSE_BAD_CONFIG);
    CHECK(other == (gyrofuse_engine *)&before);
    gyrofuse_engine_free(NULL);
    check_intact(e, &before, 0, 0, __LINE__);

    EXPECT(gyrofuse_engine_push_gyro(NULL, t, r, 1), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_push_gyro(e, NULL, r, 1), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_push_gyro(e, t, NULL, 1), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_push_gyro(e, NULL, NULL, 0), GYROFUSE_NULL_POINTER); /* non-NULL even for 0 */
    EXPECT(gyrofuse_engine_push_gyro(e, t, r, 0), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_push_gyro(e, t, r, SIZE_MAX), GYROFUSE_BAD_LENGTH);
    /* Misaligned arrays (an int64 and a float array starting one byte in) are refused. */
    {
        unsigned char raw[64];
        const int64_t *t_odd = (const int64_t *)(const void *)(raw + 1);
        const float *r_odd = (const float *)(const void *)(raw + 1);
        memset(raw, 0, sizeof raw);
        EXPECT(gyrofuse_engine_push_gyro(e, t_odd, r, 1), GYROFUSE_BAD_BUFFER);
        EXPECT(gyrofuse_engine_push_gyro(e, t, r_odd, 1), GYROFUSE_BAD_BUFFER);
    }
    check_intact(e, &before, 0, 0, __LINE__);
    r[1] = NAN;
    EXPECT(gyrofuse_engine_push_gyro(e, t, r, 1), GYROFUSE_GYRO_NON_FINITE_RATE);
    r[1] = 0;
    r[2] = -inf;
    EXPECT(gyrofuse_engine_push_gyro(e, t, r, 1), GYROFUSE_GYRO_NON_FINITE_RATE);
    r[2] = 0;
    r[3] = 1000.0f;
    EXPECT(gyrofuse_engine_push_gyro(e, &t[1], &r[3], 1), GYROFUSE_GYRO_ABSURD_RATE);
    r[3] = 0;
    t[0] = -1;
    EXPECT(gyrofuse_engine_push_gyro(e, t, r, 1), GYROFUSE_GYRO_NEGATIVE_TIMESTAMP);
    t[0] = t[1];
    /* Two bad samples in one call: both refused, the first one's code. */
    r[0] = NAN;
    r[4] = inf;
    EXPECT(gyrofuse_engine_push_gyro(e, t, r, 2), GYROFUSE_GYRO_NON_FINITE_RATE);
    r[0] = r[4] = 0;
    check_intact(e, &before, 6, 0, __LINE__);

    memset(events, 0, sizeof events);
    EXPECT(gyrofuse_engine_push_sensor_events(NULL, events, 104), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_push_sensor_events(e, NULL, 104), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_push_sensor_events(e, events, 103), GYROFUSE_BAD_LENGTH);
    EXPECT(gyrofuse_engine_push_sensor_events(e, events, 105), GYROFUSE_BAD_LENGTH);
    EXPECT(gyrofuse_engine_push_sensor_events(e, events, 0), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_push_sensor_events(e, events, 104), GYROFUSE_GYRO_BAD_EVENT); /* version 0 */
    check_intact(e, &before, 7, 0, __LINE__);
    /* A well-formed gyroscope event with a NaN rate, then an accelerometer event (skipped). */
    word = 104;
    memcpy(events, &word, 4);
    memcpy(events + 104, &word, 4);
    word = 4; /* ASENSOR_TYPE_GYROSCOPE */
    memcpy(events + 8, &word, 4);
    word = 1; /* ASENSOR_TYPE_ACCELEROMETER */
    memcpy(events + 104 + 8, &word, 4);
    memcpy(events + 16, &t[0], 8);
    memcpy(events + 104 + 16, &t[0], 8);
    r[0] = NAN;
    memcpy(events + 24, r, 12);
    r[0] = 0;
    EXPECT(gyrofuse_engine_push_sensor_events(e, events, 208), GYROFUSE_GYRO_NON_FINITE_RATE);
    EXPECT(gyrofuse_engine_push_sensor_events(e, events + 104, 104), GYROFUSE_OK);
    check_intact(e, &before, 8, 0, __LINE__);

    EXPECT(gyrofuse_engine_push_frame(NULL, 1, 0, 0, -1), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_push_frame(e, NEVER, -5, 0, -1), GYROFUSE_BAD_FRAME);
    EXPECT(gyrofuse_engine_push_frame(e, -3, last_ns, 0, -1), GYROFUSE_BAD_FRAME);
    EXPECT(gyrofuse_engine_push_frame(e, NEVER, last_ns, -1, -1), GYROFUSE_BAD_FRAME);
    /* The exposure window (timestamp + exposure + skew) leaves the int64 range. */
    EXPECT(gyrofuse_engine_push_frame(e, NEVER, INT64_MAX, 0, -1), GYROFUSE_BAD_FRAME);
    EXPECT(gyrofuse_engine_push_frame(e, NEVER, INT64_MAX - 1000, 1001, 0), GYROFUSE_BAD_FRAME);
    check_intact(e, &before, 8, 0, __LINE__);

    for (i = 0; i < sizeof h / sizeof h[0]; i++) h[i] = 7.0;
    EXPECT(gyrofuse_engine_homographies(NULL, PAIR_FROM, PAIR_FROM + 1, h, 9 * 14, &written), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_homographies(e, PAIR_FROM, PAIR_FROM + 1, NULL, 9 * 14, &written), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_homographies(e, PAIR_FROM, PAIR_FROM + 1, h, 9 * 14, NULL), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_homographies(e, PAIR_FROM, PAIR_FROM + 1, h, 9 * 14 - 1, &written),
           GYROFUSE_BUFFER_TOO_SMALL);
    EXPECT(gyrofuse_engine_homographies(e, PAIR_FROM, PAIR_FROM + 1, h, 0, &written), GYROFUSE_BUFFER_TOO_SMALL);
    EXPECT(gyrofuse_engine_homographies(e, NEVER, NEVER + 1, h, 9 * 14, &written), GYROFUSE_UNKNOWN_FRAME);
    EXPECT(gyrofuse_engine_homographies(e, PAIR_FROM, NEVER, h, 9 * 14, &written), GYROFUSE_UNKNOWN_FRAME);
    EXPECT(gyrofuse_engine_homographies(e, NEVER, PAIR_FROM, h, 9 * 14, &written), GYROFUSE_UNKNOWN_FRAME);
    EXPECT(gyrofuse_engine_homographies(e, -1, PAIR_FROM, h, 9 * 14, &written), GYROFUSE_UNKNOWN_FRAME);
    EXPECT(gyrofuse_engine_homographies(e, 1, 2, h, 9 * 14, &written), GYROFUSE_UNKNOWN_FRAME); /* long gone */
    for (i = 0; i < sizeof h / sizeof h[0]; i++) CHECK(h[i] == 7.0);
    CHECK(written == 12345);
    check_intact(e, &before, 8, 0, __LINE__);

    for (i = 0; i < sizeof field / sizeof field[0]; i++) field[i] = 7.0f;
    EXPECT(gyrofuse_engine_field(NULL, PAIR_FROM, PAIR_FROM + 1, 0, 0, field, 48, 4, 4, 8), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, PAIR_FROM + 1, 0, 0, NULL, 48, 4, 4, 8), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, PAIR_FROM + 1, 0, 0, field, 48, 4, 4, 8), GYROFUSE_SIZE_MISMATCH);
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, PAIR_FROM + 1, 13, 0, field, 48, 4, 4, 8), GYROFUSE_BAD_LEVEL);
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, PAIR_FROM + 1, 10, 0, field, 48, 0, 0, 0), GYROFUSE_BAD_LEVEL);
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, PAIR_FROM + 1, 7, 3, field, 48, 6, 4, 12), GYROFUSE_BAD_DIRECTION);
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, PAIR_FROM + 1, 7, -1, field, 48, 6, 4, 12), GYROFUSE_BAD_DIRECTION);
    /* Level 7 of 800x600 is 6x4: 48 floats needed. */
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, PAIR_FROM + 1, 7, 0, field, 47, 6, 4, 12), GYROFUSE_BUFFER_TOO_SMALL);
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, PAIR_FROM + 1, 7, 0, field, 0, 6, 4, 12), GYROFUSE_BUFFER_TOO_SMALL);
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, PAIR_FROM + 1, 7, 0, field, 48, 6, 4, 11), GYROFUSE_STRIDE_TOO_SMALL);
    EXPECT(gyrofuse_engine_field(e, NEVER, PAIR_FROM, 7, 0, field, 48, 6, 4, 12), GYROFUSE_UNKNOWN_FRAME);
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, NEVER, 7, 0, field, 48, 6, 4, 12), GYROFUSE_UNKNOWN_FRAME);
    for (i = 0; i < sizeof field / sizeof field[0]; i++) CHECK(field[i] == 7.0f);
    check_intact(e, &before, 8, 0, __LINE__);

    /* Warps at level 7 (6x4), 3 channels: 72 samples, rows of 18. */
    memset(src, 100, sizeof src);
    memset(dst, 7, sizeof dst);
    for (i = 0; i < 72; i++) fsrc[i] = 0.25f, fdst[i] = 7.0f;
#define WARP8(eng, a, b, level, s, slen, sstride, d, dlen, dstride, w, hh, ch, border) \
    gyrofuse_engine_warp_u8(eng, a, b, level, s, slen, sstride, d, dlen, dstride, w, hh, ch, border, 0)
    EXPECT(WARP8(NULL, PAIR_FROM, PAIR_FROM + 1, 7, src, 72, 18, dst, 72, 18, 6, 4, 3, 0), GYROFUSE_NULL_POINTER);
    EXPECT(WARP8(e, PAIR_FROM, PAIR_FROM + 1, 7, NULL, 72, 18, dst, 72, 18, 6, 4, 3, 0), GYROFUSE_NULL_POINTER);
    EXPECT(WARP8(e, PAIR_FROM, PAIR_FROM + 1, 7, src, 72, 18, NULL, 72, 18, 6, 4, 3, 0), GYROFUSE_NULL_POINTER);
    EXPECT(WARP8(e, PAIR_FROM, PAIR_FROM + 1, 7, src, 72, 18, src, 72, 18, 6, 4, 3, 0), GYROFUSE_BAD_BUFFER);
    EXPECT(WARP8(e, PAIR_FROM, PAIR_FROM + 1, 7, src, 72, 18, src + 71, 72, 18, 6, 4, 3, 0), GYROFUSE_BAD_BUFFER);
    EXPECT(WARP8(e, PAIR_FROM, PAIR_FROM + 1, 7, src, 71, 18, dst, 72, 18, 6, 4, 3, 0), GYROFUSE_BUFFER_TOO_SMALL);
    EXPECT(WARP8(e, PAIR_FROM, PAIR_FROM + 1, 7, src, 0, 18, dst, 72, 18, 6, 4, 3, 0), GYROFUSE_BUFFER_TOO_SMALL);
    EXPECT(WARP8(e, PAIR_FROM, PAIR_FROM + 1, 7, src, 72, 18, dst, 71, 18, 6, 4, 3, 0), GYROFUSE_BUFFER_TOO_SMALL);
    EXPECT(WARP8(e, PAIR_FROM, PAIR_FROM + 1, 7, src, 72, 18, dst, 0, 18, 6, 4, 3, 0), GYROFUSE_BUFFER_TOO_SMALL);
    EXPECT(WARP8(e, PAIR_FROM, PAIR_FROM + 1, 7, src, 72, 17, dst, 72, 18, 6, 4, 3, 0), GYROFUSE_STRIDE_TOO_SMALL);
    EXPECT(WARP8(e, PAIR_FROM, PAIR_FROM + 1, 7, src, 72, 18, dst, 72, 17, 6, 4, 3, 0), GYROFUSE_STRIDE_TOO_SMALL);
    EXPECT(WARP8(e, PAIR_FROM, PAIR_FROM + 1, 7, src, 72, 18, dst, 72, 18, 6, 4, 0, 0), GYROFUSE_BAD_CHANNELS);
    EXPECT(WARP8(e, PAIR_FROM, PAIR_FROM + 1, 7, src, 72, 18, dst, 72, 18, 6, 4, 5, 0), GYROFUSE_BAD_CHANNELS);
    EXPECT(WARP8(e, PAIR_FROM, PAIR_FROM + 1, 7, src, 72, 18, dst, 72, 18, 6, 4, 3, 2), GYROFUSE_BAD_BORDER);
    EXPECT(WARP8(e, PAIR_FROM, PAIR_FROM + 1, 7, src, 72, 18, dst, 72, 18, 6, 4, 3, -1), GYROFUSE_BAD_BORDER);
    EXPECT(WARP8(e, PAIR_FROM, PAIR_FROM + 1, 13, src, 72, 18, dst, 72, 18, 6, 4, 3, 0), GYROFUSE_BAD_LEVEL);
    EXPECT(WARP8(e, PAIR_FROM, PAIR_FROM + 1, 7, src, 72, 18, dst, 72, 18, 5, 4, 3, 0), GYROFUSE_SIZE_MISMATCH);
    EXPECT(WARP8(e, PAIR_FROM, PAIR_FROM + 1, 6, src, 72, 18, dst, 72, 18, 6, 4, 3, 0), GYROFUSE_SIZE_MISMATCH);
    EXPECT(WARP8(e, NEVER, PAIR_FROM + 1, 7, src, 72, 18, dst, 72, 18, 6, 4, 3, 0), GYROFUSE_UNKNOWN_FRAME);
    EXPECT(WARP8(e, PAIR_FROM, NEVER, 7, src, 72, 18, dst, 72, 18, 6, 4, 3, 0), GYROFUSE_UNKNOWN_FRAME);
#undef WARP8
    for (i = 0; i < sizeof dst; i++) CHECK(dst[i] == 7);
#define WARPF(eng, s, slen, sstride, d, dlen, ch, border)                                                    \
    gyrofuse_engine_warp_f32(eng, PAIR_FROM, PAIR_FROM + 1, 7, s, slen, sstride, d, dlen, 18, 6, 4, ch, border, \
                             0.0f)
    EXPECT(WARPF(NULL, fsrc, 72, 18, fdst, 72, 3, 0), GYROFUSE_NULL_POINTER);
    EXPECT(WARPF(e, NULL, 72, 18, fdst, 72, 3, 0), GYROFUSE_NULL_POINTER);
    EXPECT(WARPF(e, fsrc, 72, 18, NULL, 72, 3, 0), GYROFUSE_NULL_POINTER);
    EXPECT(WARPF(e, fsrc, 54, 18, fdst, 72, 3, 0), GYROFUSE_BUFFER_TOO_SMALL);
    EXPECT(WARPF(e, fsrc, 72, 18, fdst, 0, 3, 0), GYROFUSE_BUFFER_TOO_SMALL);
    EXPECT(WARPF(e, fsrc, 72, 12, fdst, 72, 3, 0), GYROFUSE_STRIDE_TOO_SMALL);
    EXPECT(WARPF(e, fsrc, 72, 18, fdst, 72, 0, 0), GYROFUSE_BAD_CHANNELS);
    EXPECT(WARPF(e, fsrc, 72, 18, fdst, 72, 7, 0), GYROFUSE_BAD_CHANNELS);
    EXPECT(WARPF(e, fsrc, 72, 18, fdst, 72, 3, 9), GYROFUSE_BAD_BORDER);
#undef WARPF
    for (i = 0; i < 72; i++) CHECK(fdst[i] == 7.0f);
    /* The same small warps succeed once the arguments are right. */
    EXPECT(gyrofuse_engine_warp_u8(e, PAIR_FROM, PAIR_FROM + 1, 7, src, 72, 18, dst, 72, 18, 6, 4, 3,
                                   GYROFUSE_BORDER_REPLICATE, 0),
           GYROFUSE_OK);
    for (i = 0; i < sizeof dst; i++) CHECK(dst[i] == 100); /* a flat plane stays flat */
    EXPECT(gyrofuse_engine_warp_f32(e, PAIR_FROM, PAIR_FROM + 1, 7, fsrc, 72, 18, fdst, 72, 18, 6, 4, 3,
                                    GYROFUSE_BORDER_REPLICATE, 0.0f),
           GYROFUSE_OK);
    for (i = 0; i < 72; i++) CHECK(fabsf(fdst[i] - 0.25f) < 1e-6f); /* weights sum to 1 within rounding */
    check_intact(e, &before, 8, 0, __LINE__);

    EXPECT(gyrofuse_engine_stats(NULL, &before.stats), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_stats(e, NULL), GYROFUSE_NULL_POINTER);

    /* A frame beyond every gyro sample: known, but not covered (yet); one more frame held. */
    EXPECT(gyrofuse_engine_push_frame(e, NEVER + 1, last_ns + 10000000000LL, 1000000, -1), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_homographies(e, LAST_FRAME, NEVER + 1, h, 9 * 14, &written), GYROFUSE_NOT_COVERED);
    EXPECT(gyrofuse_engine_field(e, LAST_FRAME, NEVER + 1, 7, 0, field, 48, 6, 4, 12), GYROFUSE_NOT_COVERED);
    EXPECT(gyrofuse_engine_warp_u8(e, LAST_FRAME, NEVER + 1, 7, src, 72, 18, dst, 72, 18, 6, 4, 3, 0, 0),
           GYROFUSE_NOT_COVERED);
    CHECK(written == 12345);
    check_intact(e, &before, 8, 1, __LINE__);

    CHECK(gyrofuse_result_message(GYROFUSE_OK) != NULL);
    CHECK(strcmp(gyrofuse_result_message(99999), "unknown result code") == 0);
    CHECK(strcmp(gyrofuse_result_message(-1), "unknown result code") == 0);
    CHECK(strlen(gyrofuse_result_message(GYROFUSE_GAP)) > 0);
    CHECK(strlen(gyrofuse_result_message(GYROFUSE_BAD_CHANNELS)) > 0);
}

/* The level-`level` field's warps of the plane, one line of hex per row. */
static void write_warps(FILE *out, const gyrofuse_engine *e, unsigned level, const unsigned char *src, size_t w,
                        size_t h, size_t c) {
    const size_t n = w * h * c;
    unsigned char *dst = (unsigned char *)malloc(n);
    float *fsrc = (float *)malloc(w * h * sizeof(float)), *fdst = (float *)malloc(w * h * sizeof(float));
    size_t x, y, changed = 0;
    if (!dst || !fsrc || !fdst) {
        fprintf(stderr, "out of memory\n");
        exit(2);
    }
    EXPECT(gyrofuse_engine_warp_u8(e, PAIR_FROM, PAIR_FROM + 1, level, src, n, w * c, dst, n, w * c, (uint32_t)w,
                                   (uint32_t)h, (uint32_t)c, GYROFUSE_BORDER_CONSTANT, WARP_BORDER_U8),
           GYROFUSE_OK);
    for (x = 0; x < n; x++) changed += dst[x] != src[x];
    CHECK(changed > n / 10); /* the pair moves the image */
    fprintf(out, "warp_u8 %zu %zu %zu\n", w, h, c);
    for (y = 0; y < h; y++) {
        for (x = 0; x < w * c; x++) fprintf(out, "%02x", dst[y * w * c + x]);
        fprintf(out, "\n");
    }
    for (x = 0; x < w * h; x++) fsrc[x] = (float)src[x * c] / 255.0f - 0.5f;
    EXPECT(gyrofuse_engine_warp_f32(e, PAIR_FROM, PAIR_FROM + 1, level, fsrc, w * h, w, fdst, w * h, w, (uint32_t)w,
                                    (uint32_t)h, 1, GYROFUSE_BORDER_REPLICATE, 0.0f),
           GYROFUSE_OK);
    fprintf(out, "warp_f32 %zu %zu 1\n", w, h);
    for (y = 0; y < h; y++) {
        for (x = 0; x < w; x++) fprintf(out, x ? " %08" PRIx32 : "%08" PRIx32, bits32(fdst[y * w + x]));
        fprintf(out, "\n");
    }
    free(dst);
    free(fsrc);
    free(fdst);
}

int main(int argc, char **argv) {
    gyrofuse_config config = gyrofuse_config_default();
    gyrofuse_engine *e = NULL;
    gyrofuse_stats s;
    double h[9 * GYROFUSE_MAX_PATCHES];
    float *field;
    size_t written = 0, i, fw, fh, pw, ph, pc;
    unsigned plane_level;
    unsigned char *plane;
    long long last_ns;
    int n;
    FILE *f, *out;

    if (argc != 5) {
        fprintf(stderr, "usage: replay RECORDING PLANE OUT EXPECTED_VERSION\n");
        return 2;
    }
    CHECK(strcmp(gyrofuse_version(), argv[4]) == 0);
    f = fopen(argv[1], "r");
    plane = read_plane(argv[2], &plane_level, &pw, &ph, &pc);
    out = fopen(argv[3], "w");
    if (!f || !out || !plane) {
        fprintf(stderr, "cannot read %s or %s, or write %s\n", argv[1], argv[2], argv[3]);
        return 2;
    }
    CHECK(config.patches == GYROFUSE_DEFAULT_PATCHES);
    CHECK(config.integrator == GYROFUSE_INTEGRATOR_EXACT_LINEAR);
    if (!read_config(f, &config)) {
        fprintf(stderr, "no stream size or intrinsics in %s\n", argv[1]);
        return 2;
    }
    EXPECT(gyrofuse_engine_new(&config, &e), GYROFUSE_OK);
    if (!e) return 1;

    last_ns = frame_time(f, LAST_FRAME);
    CHECK(last_ns > 0);
    push_gyro_until(f, e, last_ns);
    push_frames(f, e);
    bad_input(e, &config, last_ns);

    EXPECT(gyrofuse_engine_stats(e, &s), GYROFUSE_OK);
    fprintf(out, "accepted %" PRIu64 "\n", s.accepted);
    for (n = PAIR_FROM; n <= PAIR_TO; n++) {
        EXPECT(gyrofuse_engine_homographies(e, n, n + 1, h, sizeof h / sizeof h[0], &written), GYROFUSE_OK);
        CHECK(written == 9 * GYROFUSE_DEFAULT_PATCHES);
        fprintf(out, "pair %d", n);
        for (i = 0; i < written; i++) fprintf(out, " %016" PRIx64, bits64(h[i]));
        fprintf(out, "\n");
    }
    fw = config.stream_width >> 2;
    fh = config.stream_height >> 2;
    field = (float *)calloc(2 * fw * fh, sizeof *field);
    if (!field) return 2;
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, PAIR_FROM + 1, 2, GYROFUSE_DIRECTION_FORWARD, field, 2 * fw * fh,
                                 (uint32_t)fw, (uint32_t)fh, 2 * fw),
           GYROFUSE_OK);
    fprintf(out, "field %zu %zu\n", fw, fh);
    for (i = 0; i < 2 * fw * fh; i++) fprintf(out, "%08" PRIx32 "\n", bits32(field[i]));
    write_warps(out, e, plane_level, plane, pw, ph, pc);

    free(plane);
    free(field);
    gyrofuse_engine_free(e);
    fclose(f);
    fclose(out);
    if (failures) fprintf(stderr, "%d checks failed\n", failures);
    return failures ? 1 : 0;
}
