/* The GyroFlow+ network through the C ABI, on a gyrofuse recording.
 *
 *   fused_flow RECORDING MODEL IMAGE_A IMAGE_B FLOW_OUT
 *
 * Feeds an engine with the recording's camera, gyro samples and frames FIRST_FRAME..LAST_FRAME
 * (recording.h), loads MODEL (an ONNX file of gyrofuse's contract) from bytes in memory, and
 * runs gyrofuse_engine_fused_flow on pair PAIR_FROM → PAIR_FROM + 1 with the RGB8 images
 * IMAGE_A and IMAGE_B ("gyrofuse-plane 0 W H 3\n" + bytes: the decoded frames). Writes the
 * fused flow to FLOW_OUT as a Middlebury .flo (little-endian) followed by a line
 * "homography" and the 9 doubles' hex bits. Checks along the way: the model's info, the same
 * flow from gyrofuse_flow_model_run fed gyrofuse_engine_field's level-0 field (bit for bit),
 * and refused input: a missing file and garbage bytes (with the cause in
 * gyrofuse_model_last_error), NULL and too small buffers, overlapping buffers, a frame of the
 * wrong size, an engine of another field mode; outputs untouched on every error.
 * Exit status 0 = every check passed. */
#include "gyrofuse.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "recording.h"

/* A value no output of the network takes: proof that a refused call wrote nothing. */
#define SENTINEL -12345.0f

static unsigned char *read_file(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    unsigned char *data = NULL;
    long n;
    if (!f) return NULL;
    if (fseek(f, 0, SEEK_END) == 0 && (n = ftell(f)) > 0 && fseek(f, 0, SEEK_SET) == 0) {
        data = (unsigned char *)malloc((size_t)n);
        if (data && fread(data, 1, (size_t)n, f) != (size_t)n) {
            free(data);
            data = NULL;
        }
        *len = (size_t)n;
    }
    fclose(f);
    return data;
}

static void fill(float *v, size_t n) {
    size_t i;
    for (i = 0; i < n; i++) v[i] = SENTINEL;
}

static int untouched(const float *v, size_t n) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (v[i] != SENTINEL) return 0;
    }
    return 1;
}

/* Writes `flow` (w × h interleaved) as a little-endian Middlebury .flo. */
static int write_flo(FILE *out, const float *flow, uint32_t w, uint32_t h) {
    const float magic = 202021.25f;
    int32_t dims[2];
    dims[0] = (int32_t)w;
    dims[1] = (int32_t)h;
    return fwrite(&magic, 4, 1, out) == 1 && fwrite(dims, 4, 2, out) == 2 &&
           fwrite(flow, sizeof *flow, 2 * (size_t)w * h, out) == 2 * (size_t)w * h;
}

/* Refused calls: each returns its code, names the cause and writes nothing. */
static void bad_input(const gyrofuse_engine *e, const gyrofuse_flow_model *m, const gyrofuse_config *good,
                      const gyrofuse_rgb8_frame *a, const gyrofuse_rgb8_frame *b, float *flow, size_t flow_len) {
    gyrofuse_flow_model *none = NULL;
    gyrofuse_engine *banded = NULL;
    gyrofuse_config other = *good;
    gyrofuse_flow_outputs out;
    gyrofuse_rgb8_frame small = *a;
    gyrofuse_model_info info;
    static const unsigned char garbage[] = "this is not an ONNX model";
    double hom[9];

    EXPECT(gyrofuse_flow_model_load_file("/nonexistent/model.onnx", 1, &none), GYROFUSE_MODEL_UNREADABLE);
    CHECK(strstr(gyrofuse_model_last_error(), "/nonexistent/model.onnx") != NULL);
    EXPECT(gyrofuse_flow_model_load_bytes(garbage, sizeof garbage, 1, &none), GYROFUSE_MODEL_INVALID);
    CHECK(strstr(gyrofuse_model_last_error(), "not an ONNX model") != NULL);
    EXPECT(gyrofuse_flow_model_load_bytes(NULL, 10, 1, &none), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_flow_model_load_file(NULL, 1, &none), GYROFUSE_NULL_POINTER);
    CHECK(none == NULL);
    EXPECT(gyrofuse_flow_model_info(NULL, &info), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_flow_model_info(m, NULL), GYROFUSE_NULL_POINTER);

    fill(flow, flow_len);
    memset(&out, 0, sizeof out);
    out.flow = flow;
    out.flow_len = flow_len - 1; /* one float short */
    EXPECT(gyrofuse_engine_fused_flow(e, m, PAIR_FROM, PAIR_FROM + 1, a, b, &out), GYROFUSE_BUFFER_TOO_SMALL);
    CHECK(strstr(gyrofuse_model_last_error(), "flow buffer") != NULL);
    out.flow_len = flow_len;
    EXPECT(gyrofuse_engine_fused_flow(NULL, m, PAIR_FROM, PAIR_FROM + 1, a, b, &out), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_fused_flow(e, NULL, PAIR_FROM, PAIR_FROM + 1, a, b, &out), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_fused_flow(e, m, PAIR_FROM, PAIR_FROM + 1, NULL, b, &out), GYROFUSE_NULL_POINTER);
    EXPECT(gyrofuse_engine_fused_flow(e, m, PAIR_FROM, PAIR_FROM + 1, a, b, NULL), GYROFUSE_NULL_POINTER);
    out.flow = NULL;
    EXPECT(gyrofuse_engine_fused_flow(e, m, PAIR_FROM, PAIR_FROM + 1, a, b, &out), GYROFUSE_NULL_POINTER);
    out.flow = flow;
    /* The fusion map inside the flow buffer: overlapping outputs. */
    out.fusion_map = flow + 10;
    out.fusion_map_len = 100;
    EXPECT(gyrofuse_engine_fused_flow(e, m, PAIR_FROM, PAIR_FROM + 1, a, b, &out), GYROFUSE_BAD_BUFFER);
    out.fusion_map = NULL;
    out.fusion_map_len = 0;
    out.homography = hom;
    /* Frame numbers never pushed. */
    EXPECT(gyrofuse_engine_fused_flow(e, m, 5000, 5001, a, b, &out), GYROFUSE_UNKNOWN_FRAME);
    CHECK(strstr(gyrofuse_model_last_error(), "5000") != NULL);
    /* A frame of the wrong size, a stride too short, a buffer too short. */
    small.width = a->width / 2;
    small.height = a->height / 2;
    EXPECT(gyrofuse_engine_fused_flow(e, m, PAIR_FROM, PAIR_FROM + 1, &small, b, &out), GYROFUSE_SIZE_MISMATCH);
    small = *a;
    small.stride = 3 * (size_t)a->width - 1;
    EXPECT(gyrofuse_engine_fused_flow(e, m, PAIR_FROM, PAIR_FROM + 1, &small, b, &out), GYROFUSE_STRIDE_TOO_SMALL);
    small = *a;
    small.len = a->len - 1;
    EXPECT(gyrofuse_engine_fused_flow(e, m, PAIR_FROM, PAIR_FROM + 1, &small, b, &out), GYROFUSE_BAD_LENGTH);
    CHECK(untouched(flow, flow_len));

    /* An engine of another field mode than the model was trained with. */
    other.field_mode = GYROFUSE_FIELD_MODE_BANDED;
    EXPECT(gyrofuse_engine_new(&other, &banded), GYROFUSE_OK);
    EXPECT(gyrofuse_engine_fused_flow(banded, m, PAIR_FROM, PAIR_FROM + 1, a, b, &out), GYROFUSE_MODEL_FIELD_MODE);
    CHECK(strstr(gyrofuse_model_last_error(), "Banded") != NULL);
    gyrofuse_engine_free(banded);
    CHECK(untouched(flow, flow_len));
    gyrofuse_flow_model_free(NULL);
}

int main(int argc, char **argv) {
    gyrofuse_config config = gyrofuse_config_default();
    gyrofuse_engine *e = NULL;
    gyrofuse_flow_model *m = NULL;
    gyrofuse_model_info info;
    gyrofuse_rgb8_frame a, b;
    gyrofuse_flow_outputs out;
    unsigned char *onnx, *image_a, *image_b;
    size_t onnx_len = 0, w, h, c, wb, hb, cb, n, i;
    unsigned level, level_b;
    float *flow, *flow_again, *gyro, *fusion;
    double hom[9], hom_again[9];
    long long last_ns;
    FILE *f, *fout;

    if (argc != 6) {
        fprintf(stderr, "usage: fused_flow RECORDING MODEL IMAGE_A IMAGE_B FLOW_OUT\n");
        return 2;
    }
    f = fopen(argv[1], "r");
    onnx = read_file(argv[2], &onnx_len);
    image_a = read_plane(argv[3], &level, &w, &h, &c);
    image_b = read_plane(argv[4], &level_b, &wb, &hb, &cb);
    if (!f || !onnx || !image_a || !image_b || c != 3 || cb != 3 || w != wb || h != hb || level != 0) {
        fprintf(stderr, "cannot read %s, %s, or the RGB8 images %s and %s\n", argv[1], argv[2], argv[3], argv[4]);
        return 2;
    }
    if (!read_config(f, &config) || config.stream_width != w || config.stream_height != h) {
        fprintf(stderr, "%s: no camera of the images' size %zux%zu\n", argv[1], w, h);
        return 2;
    }
    EXPECT(gyrofuse_engine_new(&config, &e), GYROFUSE_OK);
    if (!e) return 1;
    last_ns = frame_time(f, LAST_FRAME);
    CHECK(last_ns > 0);
    push_gyro_until(f, e, last_ns);
    push_frames(f, e);

    /* The model from bytes in memory, as an app ships it; the bytes are freed at once. */
    EXPECT(gyrofuse_flow_model_load_bytes(onnx, onnx_len, 1, &m), GYROFUSE_OK);
    free(onnx);
    if (!m) {
        fprintf(stderr, "load: %s\n", gyrofuse_model_last_error());
        return 1;
    }
    EXPECT(gyrofuse_flow_model_info(m, &info), GYROFUSE_OK);
    CHECK(info.input_width > 0 && info.input_height > 0);
    CHECK(info.field_mode == config.field_mode);
    CHECK(info.threads == 1);
    printf("model %ux%u precision %u field_mode %u\n", info.input_width, info.input_height, info.precision,
           info.field_mode);

    a.data = image_a;
    a.len = w * h * 3;
    a.width = (uint32_t)w;
    a.height = (uint32_t)h;
    a.stride = 3 * w;
    b = a;
    b.data = image_b;
    n = 2 * w * h;
    flow = (float *)malloc(n * sizeof *flow);
    flow_again = (float *)malloc(n * sizeof *flow);
    gyro = (float *)malloc(n * sizeof *gyro);
    fusion = (float *)malloc(w * h * sizeof *fusion);
    if (!flow || !flow_again || !gyro || !fusion) return 2;

    bad_input(e, m, &config, &a, &b, flow, n);

    memset(&out, 0, sizeof out);
    out.flow = flow;
    out.flow_len = n;
    out.fusion_map = fusion;
    out.fusion_map_len = w * h;
    out.homography = hom;
    EXPECT(gyrofuse_engine_fused_flow(e, m, PAIR_FROM, PAIR_FROM + 1, &a, &b, &out), GYROFUSE_OK);
    for (i = 0; i < w * h; i++) {
        if (!(fusion[i] >= 0.0f && fusion[i] <= 1.0f)) break;
    }
    CHECK(i == w * h); /* the fusion map is a weight */
    CHECK(fabs(hom[8] - 1.0) < 1e-12);

    /* The same network fed the engine's level-0 forward field by hand: the same bits. */
    EXPECT(gyrofuse_engine_field(e, PAIR_FROM, PAIR_FROM + 1, 0, GYROFUSE_DIRECTION_FORWARD, gyro, n, (uint32_t)w,
                                 (uint32_t)h, 2 * w),
           GYROFUSE_OK);
    out.flow = flow_again;
    out.fusion_map = NULL;
    out.fusion_map_len = 0;
    out.homography = hom_again;
    EXPECT(gyrofuse_flow_model_run(m, &a, &b, gyro, n, &out), GYROFUSE_OK);
    CHECK(memcmp(flow, flow_again, n * sizeof *flow) == 0);
    CHECK(memcmp(hom, hom_again, sizeof hom) == 0);
    /* A gyro field one float short is refused. */
    EXPECT(gyrofuse_flow_model_run(m, &a, &b, gyro, n - 1, &out), GYROFUSE_BAD_LENGTH);
    /* An output overlapping the gyro field (an input) is refused. */
    out.flow = gyro;
    EXPECT(gyrofuse_flow_model_run(m, &a, &b, gyro, n, &out), GYROFUSE_BAD_BUFFER);

    fout = fopen(argv[5], "wb");
    CHECK(fout != NULL);
    if (fout) {
        CHECK(write_flo(fout, flow, (uint32_t)w, (uint32_t)h));
        fprintf(fout, "homography");
        for (i = 0; i < 9; i++) fprintf(fout, " %016" PRIx64, bits64(hom[i]));
        fprintf(fout, "\n");
        fclose(fout);
    }

    gyrofuse_flow_model_free(m);
    gyrofuse_engine_free(e);
    free(flow);
    free(flow_again);
    free(gyro);
    free(fusion);
    free(image_a);
    free(image_b);
    fclose(f);
    if (failures) fprintf(stderr, "%d checks failed\n", failures);
    return failures ? 1 : 0;
}
