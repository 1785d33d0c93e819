/* Consumer of gyrofuse::hal: a session with a recorder fed one second of a constant rotation
 * about the device's z axis (1 kHz, with accelerometer events mixed in) and two capture
 * results; the pair's homographies must be finite and rotate the image, and the recording must
 * be written. Usage: gyrofuse_consumer RECORDING. Exit status 0 = all checks passed. */
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "gyrofuse_hal.h"

/* session.cpp: the same headers from C++. */
int cxx_result_is_ok(int code);

int main(int argc, char **argv) {
    gyrofuse_config config = gyrofuse_config_default();
    gyrofuse_recorder_options rec = gyrofuse_recorder_options_default();
    gyrofuse_recorder_stats_t st;
    gyrofuse_hal_session *s = NULL;
    ASensorEvent ev[2];
    double h[9 * GYROFUSE_DEFAULT_PATCHES];
    size_t written = 0, i;
    char head[21] = {0};
    int fd, code, ok = 1;
    FILE *f;

    if (argc != 2) return 2;
    config.stream_width = 640;
    config.stream_height = 480;
    config.intrinsics_at_stream_size = 1;
    config.stream_intrinsics[0] = 500.0;
    config.stream_intrinsics[1] = 500.0;
    config.stream_intrinsics[2] = 319.5;
    config.stream_intrinsics[3] = 239.5;
    config.readout_ns = 20000000;
    fd = open(argv[1], O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd < 0) return 2;
    rec.fd = fd;
    code = gyrofuse_hal_session_new(&config, &rec, &s);
    if (code != GYROFUSE_OK || !cxx_result_is_ok(code)) {
        fprintf(stderr, "session: %s\n", gyrofuse_hal_result_message(code));
        return 1;
    }
    for (i = 0; i <= 1000; i++) {
        memset(ev, 0, sizeof ev);
        ev[0].version = ev[1].version = (int32_t)sizeof(ASensorEvent);
        ev[0].type = 1; /* accelerometer: skipped */
        ev[0].timestamp = (int64_t)i * 1000000;
        ev[0].data[1] = 9.81f;
        ev[1].type = GYROFUSE_SENSOR_TYPE_GYROSCOPE;
        ev[1].timestamp = (int64_t)i * 1000000 + 1000;
        ev[1].data[2] = 0.5f; /* rad/s about z */
        code = gyrofuse_hal_on_sensor_events(s, ev, 2);
        if (code != GYROFUSE_OK) ok = 0;
    }
    ok &= gyrofuse_hal_on_capture_result(s, 1, 300000000, 10000000, -1, 33333333) == GYROFUSE_OK;
    ok &= gyrofuse_hal_on_capture_result(s, 2, 333333333, 10000000, -1, 33333333) == GYROFUSE_OK;
    code = gyrofuse_engine_homographies(gyrofuse_hal_session_engine(s), 1, 2, h, 9 * GYROFUSE_DEFAULT_PATCHES, &written);
    if (code != GYROFUSE_OK || written != 9 * GYROFUSE_DEFAULT_PATCHES) {
        fprintf(stderr, "homographies: %s\n", gyrofuse_hal_result_message(code));
        ok = 0;
    }
    for (i = 0; i < written; i++) ok &= isfinite(h[i]) != 0;
    /* 0.5 rad/s for 33 ms turns the image by about 0.017 rad: H[0][1] is well away from 0. */
    ok &= written > 1 && fabs(h[1]) > 1e-3;
    ok &= gyrofuse_hal_flush(s) == GYROFUSE_OK;
    ok &= gyrofuse_recorder_stats(gyrofuse_hal_session_recorder(s), &st) == GYROFUSE_OK;
    ok &= st.events_queued == 1001 && st.events_skipped == 1001 && st.frames_queued == 2;
    ok &= st.lines_written == 1003 && st.events_dropped == 0;
    gyrofuse_hal_session_free(s);
    close(fd);
    f = fopen(argv[1], "r");
    ok &= f && fread(head, 1, 20, f) == 20 && strcmp(head, "gyrofuse-recording 1") == 0;
    if (f) fclose(f);
    printf("gyrofuse %s: H[0][1] of pair 1->2 = %.6f, %llu lines recorded: %s\n", gyrofuse_version(), h[1],
           (unsigned long long)st.lines_written, ok ? "ok" : "FAILED");
    return ok ? 0 : 1;
}
