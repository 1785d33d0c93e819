/* Replays a gyrofuse recording through the C API and checks bad input.
 *
 *   replay RECORDING OUT EXPECTED_VERSION
 *
 * Pushes the camera characteristics into a gyrofuse_config, every gyro sample up to frame
 * LAST_FRAME (in batches, with a compute-side call after each batch to drain the queue, as a
 * camera thread would), then frames FIRST_FRAME..LAST_FRAME; runs the bad-input checks; then
 * writes, for each pair (n, n + 1), n = PAIR_FROM..PAIR_TO, the homographies, and the level-2
 * forward field of the first pair, as the hex bits of each value, to OUT. tests/c_client.rs
 * compares OUT bit for bit with gyrofuse_core. Rates are parsed with strtod (correctly
 * rounded) and converted to float, as Rust's `as f32` does. Exit status 0 = every check passed. */
#include "gyrofuse.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FIRST_FRAME 90
#define LAST_FRAME 120
#define PAIR_FROM 100
#define PAIR_TO 110
#define BATCH 64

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

static uint64_t bits64(double v) {
    uint64_t b;
    memcpy(&b, &v, sizeof b);
    return b;
}

static uint32_t bits32(float v) {
    uint32_t b;
    memcpy(&b, &v, sizeof b);
    return b;
}

/* Value of "key=VALUE" among the tokens of a frame line, or `fallback`. */
static long long frame_field(const char *line, const char *key, long long fallback) {
    const char *p = strstr(line, key);
    return p ? strtoll(p + strlen(key), NULL, 10) : fallback;
}

static int read_config(FILE *f, gyrofuse_config *c) {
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
        } else if (sscanf(line, "camera stream_intrinsics %lf %lf %lf %lf %lf", &k[0], &k[1], &k[2], &k[3], &k[4]) == 5) {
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
static long long frame_time(FILE *f, long long number) {
    char line[512];
    rewind(f);
    while (fgets(line, sizeof line, f)) {
        if (strncmp(line, "frame ", 6) == 0 && frame_field(line, "number=", -1) == number) {
            return strtoll(line + 6, NULL, 10);
        }
    }
    return -1;
}

static void push_gyro_until(FILE *f, const gyrofuse_engine *e, long long until_ns) {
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

static void push_frames(FILE *f, const gyrofuse_engine *e) {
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

/* Bad input: documented codes, nothing crashes, outputs untouched, nothing pushed is lost. */
static void bad_input(const gyrofuse_engine *e, const gyrofuse_config *good) {
    gyrofuse_stats before, after;
    gyrofuse_engine *other = (gyrofuse_engine *)&before; /* a sentinel: must stay unchanged */
    gyrofuse_config bad = *good;
    int64_t t[2] = {0, 0};
    float r[6] = {0, 0, 0, 0, 0, 0};
    double h[9 * GYROFUSE_MAX_PATCHES];
    float field[2 * 4 * 4];
    unsigned char events[2 * 104];
    size_t written = 12345, i;

    EXPECT(gyrofuse_engine_stats(e, &before), GYROFUSE_OK);
    t[0] = t[1] = (int64_t)before.longest_spacing_ns; /* any time: these samples are refused */

    EXPECT(gyrofuse_engine_new(NULL, &other), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_new(good, NULL), GYROFUSE_NULL_POINTER);
    bad.patches = 0;
    EXPECT(gyrofuse_engine_new(&bad, &other), GYROFUSE_BAD_CONFIG);
    bad = *good;
    bad.stream_width = 0;
    EXPECT(gyrofuse_engine_new(&bad, &other), GYROFUSE_BAD_CONFIG);
    bad = *good;
    bad.sensor_orientation = 45;
    EXPECT(gyrofuse_engine_new(&bad, &other), GYROFUSE_BAD_CONFIG);
    CHECK(other == (gyrofuse_engine *)&before);
    gyrofuse_engine_free(NULL);

    EXPECT(gyrofuse_engine_push_gyro(NULL, t, r, 1), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_push_gyro(e, NULL, r, 1), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_push_gyro(e, t, NULL, 1), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_push_gyro(e, t, r, 0), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_push_gyro(e, t, r, SIZE_MAX), GYROFUSE_BAD_LENGTH);
    r[1] = NAN;
    EXPECT(gyrofuse_engine_push_gyro(e, t, r, 1), GYROFUSE_GYRO_NON_FINITE_RATE);
    r[1] = 0;
    r[3] = 1000.0f;
    EXPECT(gyrofuse_engine_push_gyro(e, &t[1], &r[3], 1), GYROFUSE_GYRO_ABSURD_RATE);
    t[0] = -1;
    EXPECT(gyrofuse_engine_push_gyro(e, t, r, 1), GYROFUSE_GYRO_NEGATIVE_TIMESTAMP);

    memset(events, 0, sizeof events);
    EXPECT(gyrofuse_engine_push_sensor_events(NULL, events, 104), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_push_sensor_events(e, NULL, 104), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_push_sensor_events(e, events, 103), GYROFUSE_BAD_LENGTH);
    EXPECT(gyrofuse_engine_push_sensor_events(e, events, 0), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_push_sensor_events(e, events, 104), GYROFUSE_GYRO_BAD_EVENT); /* version 0 */

    EXPECT(gyrofuse_engine_push_frame(NULL, 1, 0, 0, -1), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_push_frame(e, 100000, -5, 0, -1), GYROFUSE_BAD_FRAME);

    for (i = 0; i < sizeof h / sizeof h[0]; i++) h[i] = 7.0;
    EXPECT(gyrofuse_engine_homographies(NULL, PAIR_FROM, PAIR_FROM + 1, h, 9 * 14, &written), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_homographies(e, PAIR_FROM, PAIR_FROM + 1, NULL, 9 * 14, &written), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_homographies(e, PAIR_FROM, PAIR_FROM + 1, h, 9 * 14, NULL), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_homographies(e, PAIR_FROM, PAIR_FROM + 1, h, 9 * 14 - 1, &written), GYROFUSE_BUFFER_TOO_SMALL);
    EXPECT(gyrofuse_engine_homographies(e, PAIR_FROM, PAIR_FROM + 1, h, 0, &written), GYROFUSE_BUFFER_TOO_SMALL);
    EXPECT(gyrofuse_engine_homographies(e, 5000, 5001, h, 9 * 14, &written), GYROFUSE_UNKNOWN_FRAME);
    EXPECT(gyrofuse_engine_homographies(e, -1, PAIR_FROM, h, 9 * 14, &written), GYROFUSE_UNKNOWN_FRAME);
    EXPECT(gyrofuse_engine_homographies(e, 1, 2, h, 9 * 14, &written), GYROFUSE_UNKNOWN_FRAME); /* long gone */
    for (i = 0; i < sizeof h / sizeof h[0]; i++) CHECK(h[i] == 7.0);
    CHECK(written == 12345);

    for (i = 0; i < sizeof field / sizeof field[0]; i++) field[i] = 7.0f;
    EXPECT(gyrofuse_engine_field(NULL, PAIR_FROM, PAIR_FROM + 1, 0, 0, field, 32, 4, 4, 8), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, PAIR_FROM + 1, 0, 0, NULL, 32, 4, 4, 8), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, PAIR_FROM + 1, 0, 0, field, 32, 4, 4, 8), GYROFUSE_SIZE_MISMATCH);
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, PAIR_FROM + 1, 13, 0, field, 32, 4, 4, 8), GYROFUSE_BAD_LEVEL);
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, PAIR_FROM + 1, 7, 3, field, 32, 6, 4, 12), GYROFUSE_BAD_DIRECTION);
    /* Level 7 of 800x600 is 6x4: 48 floats needed, 32 given. */
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, PAIR_FROM + 1, 7, 0, field, 32, 6, 4, 12), GYROFUSE_BUFFER_TOO_SMALL);
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, PAIR_FROM + 1, 7, 0, field, 32, 6, 4, 11), GYROFUSE_STRIDE_TOO_SMALL);
    EXPECT(gyrofuse_engine_field(e, 5000, PAIR_FROM, 7, 0, field, 32, 6, 4, 12), GYROFUSE_UNKNOWN_FRAME);
    for (i = 0; i < sizeof field / sizeof field[0]; i++) CHECK(field[i] == 7.0f);

    EXPECT(gyrofuse_engine_stats(NULL, &after), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_stats(e, NULL), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_stats(e, &after), GYROFUSE_OK);
    CHECK(after.accepted == before.accepted);
    CHECK(after.held == before.held);
    CHECK(after.rejected == before.rejected + 4); /* NaN, absurd, negative time, bad event */
    CHECK(after.queue_dropped == before.queue_dropped);

    CHECK(gyrofuse_result_message(GYROFUSE_OK) != NULL);
    CHECK(strcmp(gyrofuse_result_message(99999), "unknown result code") == 0);
    CHECK(strlen(gyrofuse_result_message(GYROFUSE_GAP)) > 0);
}

int main(int argc, char **argv) {
    gyrofuse_config config = gyrofuse_config_default();
    gyrofuse_engine *e = NULL;
    gyrofuse_stats s;
    double h[9 * GYROFUSE_MAX_PATCHES];
    float *field;
    size_t written = 0, i, fw, fh;
    long long last_ns;
    int n;
    FILE *f, *out;

    if (argc != 4) {
        fprintf(stderr, "usage: replay RECORDING OUT EXPECTED_VERSION\n");
        return 2;
    }
    CHECK(strcmp(gyrofuse_version(), argv[3]) == 0);
    f = fopen(argv[1], "r");
    out = fopen(argv[2], "w");
    if (!f || !out) {
        perror("open");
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
    bad_input(e, &config);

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

    free(field);
    gyrofuse_engine_free(e);
    fclose(f);
    fclose(out);
    if (failures) fprintf(stderr, "%d checks failed\n", failures);
    return failures ? 1 : 0;
}
