// The glue's headers from C++: they must compile and link there too (a HAL is often C++).
#include "gyrofuse_hal.h"

static_assert(sizeof(ASensorEvent) == GYROFUSE_SENSOR_EVENT_SIZE, "ASensorEvent is 104 bytes");

extern "C" int cxx_result_is_ok(int code) {
    return code == GYROFUSE_OK && gyrofuse_hal_result_message(code) != nullptr;
}
