/* Replays a gyrofuse recording through the HAL glue as a camera HAL would see it, recording
 * the session as it goes.
 *
 *   replay_hal RECORDING OUT_RECORDING OUT_RESULTS
 *
 * Gyro samples up to frame LAST_FRAME are turned into ASensorEvent arrays delivered in batches
 * of varying sizes, as an event queue delivers them, with other sensors' events mixed in
 * (an accelerometer event before every 5th gyro event, a magnetometer event before every 11th)
 * and an uncalibrated-gyro twin after every 7th (index % 7 == 3; raw = rate + BIAS, in float).
 * Capture results 1..LAST_FRAME are pushed once the gyro stream has passed the end of their
 * readout; even frames carry a frame duration of FRAME_DURATION ns, frames divisible by 3 an
 * explicit skew equal to the readout. A flusher thread writes the recording every 2 ms while
 * the sensor and capture-result calls run. Then OUT_RESULTS gets what was fed, the counters,
 * and the homographies of pairs PAIR_FROM..PAIR_TO from the session's engine as hex bits.
 * tests/hal_glue.rs reads OUT_RECORDING with gyrofuse_core's RecordingParser and compares. */
#define _POSIX_C_SOURCE 200809L /* nanosleep, open, write under -std=c11 */
#include "check.h"

#include <fcntl.h>
#include <inttypes.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#define LAST_FRAME 130
#define PAIR_FROM 100
#define PAIR_TO 110
#define FRAME_DURATION 33333333
#define MAX_SAMPLES 100000
#define MAX_BATCH 64

static const float BIAS[3] = {1e-3f, -2e-3f, 5e-4f};
static const size_t BATCHES[] = {1, 7, 3, 16, 2, 33, 5, 12, 64, 4};


typedef struct {
    int64_t t;
    float rate[3];
} sample;

typedef struct {
    long long number, ts, exposure;
} frame;

static sample samples[MAX_SAMPLES];
static frame frames[LAST_FRAME + 1];
static size_t n_samples = 0;

static uint64_t bits64(double v) {
    uint64_t b;
    memcpy(&b, &v, sizeof b);
    return b;
}

static long long frame_field(const char *line, const char *key, long long fallback) {
    const char *p = strstr(line, key);
    return p ? strtoll(p + strlen(key), NULL, 10) : fallback;
}

/* The camera of the recording (stream intrinsics form, as the Mi CC9 profile), frames
 * 1..LAST_FRAME, and the gyro samples up to LAST_FRAME's timestamp, rates rounded to float. */
static int load(const char *path, gyrofuse_config *c) {
    char line[512];
    int have_size = 0, have_k = 0;
    long long until;
    FILE *f = fopen(path, "r");
    if (!f) return 0;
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
            CHECK(strcmp(word, "top-to-bottom") == 0);
        } else if (sscanf(line, "camera row_instant %63s", word) == 1) {
            CHECK(strcmp(word, "exposure-start") == 0);
        } else if (strncmp(line, "frame ", 6) == 0) {
            long long n = frame_field(line, "number=", -1);
            if (n >= 1 && n <= LAST_FRAME) {
                frames[n].number = n;
                frames[n].ts = strtoll(line + 6, NULL, 10);
                frames[n].exposure = frame_field(line, "exposure_ns=", 0);
            }
        }
    }
    until = frames[LAST_FRAME].ts;
    rewind(f);
    while (fgets(line, sizeof line, f)) {
        char *p;
        int i;
        sample s;
        if (strncmp(line, "gyro ", 5) != 0) continue;
        s.t = strtoll(line + 5, &p, 10);
        if (s.t > until) continue;
        for (i = 0; i < 3; i++) s.rate[i] = (float)strtod(p, &p);
        if (n_samples == MAX_SAMPLES) break;
        samples[n_samples++] = s;
    }
    fclose(f);
    return have_size && have_k && until > 0 && n_samples > 0;
}

static ASensorEvent event(int32_t type, int32_t handle, int64_t t, const float *data, size_t n) {
    ASensorEvent e;
    memset(&e, 0, sizeof e);
    e.version = (int32_t)sizeof(ASensorEvent);
    e.sensor = handle;
    e.type = type;
    e.timestamp = t;
    memcpy(e.data, data, n * sizeof(float));
    return e;
}

static atomic_int done;

static void *flusher(void *arg) {
    gyrofuse_hal_session *s = (gyrofuse_hal_session *)arg;
    struct timespec pause = {0, 2000000};
    while (!atomic_load(&done)) {
        EXPECT(gyrofuse_hal_flush(s), GYROFUSE_OK);
        nanosleep(&pause, NULL);
    }
    return NULL;
}

int main(int argc, char **argv) {
    gyrofuse_config config = gyrofuse_config_default();
    gyrofuse_recorder_options rec = gyrofuse_recorder_options_default();
    gyrofuse_hal_session *s = NULL;
    gyrofuse_recorder_stats_t rs;
    gyrofuse_stats es;
    ASensorEvent batch[4 * MAX_BATCH];
    double h[9 * GYROFUSE_MAX_PATCHES];
    size_t i = 0, b = 0, written = 0, k;
    unsigned long fed_gyro = 0, fed_uncal = 0, fed_other = 0, fed_frames = 0;
    long long next_frame = 1;
    pthread_t thread;
    FILE *out;
    int fd, n;

    if (argc != 4) {
        fprintf(stderr, "usage: replay_hal RECORDING OUT_RECORDING OUT_RESULTS\n");
        return 2;
    }
    if (!load(argv[1], &config)) {
        fprintf(stderr, "%s: no camera, frames or gyro\n", argv[1]);
        return 2;
    }
    fd = open(argv[2], O_WRONLY | O_CREAT | O_TRUNC, 0644);
    out = fopen(argv[3], "w");
    if (fd < 0 || !out) {
        perror("open");
        return 2;
    }
    /* Room for every event fed, so that no drop can depend on how the threads interleave. */
    rec.event_capacity = 1u << 16;
    rec.frame_capacity = 256;
    rec.fd = fd;
    rec.comment = "replay_hal: the Mi CC9 Pro recording through the HAL glue";
    CHECK(2 * n_samples < rec.event_capacity);
    EXPECT(gyrofuse_hal_session_new(&config, &rec, &s), GYROFUSE_OK);
    if (!s) return 1;
    atomic_store(&done, 0);
    if (pthread_create(&thread, NULL, flusher, s) != 0) return 2;

    while (i < n_samples) {
        size_t want = BATCHES[b++ % (sizeof BATCHES / sizeof BATCHES[0])], got = 0, taken = 0;
        static const float accel[3] = {0.1f, 9.8f, 0.3f}, magnet[3] = {20.0f, -5.0f, 40.0f};
        while (taken < want && i < n_samples) {
            const sample *g = &samples[i];
            if (i % 5 == 0) {
                batch[got++] = event(1, 2, g->t - 100, accel, 3);
                fed_other++;
            }
            if (i % 11 == 0) {
                batch[got++] = event(2, 3, g->t - 50, magnet, 3);
                fed_other++;
            }
            batch[got++] = event(GYROFUSE_SENSOR_TYPE_GYROSCOPE, 1, g->t, g->rate, 3);
            fed_gyro++;
            if (i % 7 == 3) {
                float raw[6];
                for (k = 0; k < 3; k++) {
                    raw[k] = g->rate[k] + BIAS[k];
                    raw[3 + k] = BIAS[k];
                }
                batch[got++] = event(GYROFUSE_SENSOR_TYPE_GYROSCOPE_UNCALIBRATED, 4, g->t, raw, 6);
                fed_uncal++;
            }
            taken++;
            i++;
        }
        EXPECT(gyrofuse_hal_on_sensor_events(s, batch, got), GYROFUSE_OK);
        /* Capture results arrive once their readout is over. */
        while (next_frame <= LAST_FRAME &&
               (i == n_samples || frames[next_frame].ts + frames[next_frame].exposure + config.readout_ns <= samples[i - 1].t)) {
            const frame *f = &frames[next_frame];
            if (f->number == next_frame) {
                EXPECT(gyrofuse_hal_on_capture_result(s, f->number, f->ts, f->exposure,
                                                      f->number % 3 == 0 ? config.readout_ns : -1,
                                                      f->number % 2 == 0 ? FRAME_DURATION : -1),
                       GYROFUSE_OK);
                fed_frames++;
            }
            next_frame++;
        }
    }
    atomic_store(&done, 1);
    pthread_join(thread, NULL);
    EXPECT(gyrofuse_hal_flush(s), GYROFUSE_OK);

    EXPECT(gyrofuse_recorder_stats(gyrofuse_hal_session_recorder(s), &rs), GYROFUSE_OK);
    CHECK(rs.events_queued == fed_gyro + fed_uncal);
    CHECK(rs.events_dropped == 0);
    CHECK(rs.events_skipped == fed_other);
    CHECK(rs.frames_queued == fed_frames);
    CHECK(rs.frames_dropped == 0);
    CHECK(rs.lines_written == fed_gyro + fed_uncal + fed_frames);
    CHECK(rs.lines_lost == 0);
    CHECK(rs.sink_failed == 0);
    EXPECT(gyrofuse_engine_stats(gyrofuse_hal_session_engine(s), &es), GYROFUSE_OK);

    fprintf(out, "fed gyro %lu uncal %lu other %lu frames %lu\n", fed_gyro, fed_uncal, fed_other, fed_frames);
    fprintf(out, "accepted %" PRIu64 "\n", es.accepted);
    for (n = PAIR_FROM; n <= PAIR_TO; n++) {
        EXPECT(gyrofuse_engine_homographies(gyrofuse_hal_session_engine(s), n, n + 1, h, sizeof h / sizeof h[0],
                                            &written),
               GYROFUSE_OK);
        CHECK(written == 9 * GYROFUSE_DEFAULT_PATCHES);
        fprintf(out, "pair %d", n);
        for (k = 0; k < written; k++) fprintf(out, " %016" PRIx64, bits64(h[k]));
        fprintf(out, "\n");
    }
    gyrofuse_hal_session_free(s);
    close(fd);
    fclose(out);
    if (failures) fprintf(stderr, "%d checks failed\n", (int)failures);
    return failures ? 1 : 0;
}
