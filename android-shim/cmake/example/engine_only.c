/* Consumer of gyrofuse::gyrofuse alone: the C API's version and an engine made and freed. */
#include <stdio.h>

#include "gyrofuse.h"

int main(void) {
    gyrofuse_config config = gyrofuse_config_default();
    gyrofuse_engine *e = NULL;
    gyrofuse_result r;
    config.stream_width = 640;
    config.stream_height = 480;
    config.intrinsics_at_stream_size = 1;
    config.stream_intrinsics[0] = config.stream_intrinsics[1] = 500.0;
    config.stream_intrinsics[2] = 319.5;
    config.stream_intrinsics[3] = 239.5;
    config.readout_ns = 20000000;
    r = gyrofuse_engine_new(&config, &e);
    printf("gyrofuse %s engine: %s\n", gyrofuse_version(), gyrofuse_result_message(r));
    gyrofuse_engine_free(e);
    return r == GYROFUSE_OK ? 0 : 1;
}
