# A tiny consumer of the gyrofuse CMake package: what a HAL or app project writes. Built and run
# by android-shim/cmake/test-consumer.sh from a copy in a temporary folder; the same lines work
# with the NDK's toolchain file (-DCMAKE_TOOLCHAIN_FILE=$NDK/build/cmake/android.toolchain.cmake
# -DANDROID_ABI=arm64-v8a -DANDROID_PLATFORM=24).
cmake_minimum_required(VERSION 3.13)
project(gyrofuse_consumer C CXX)

set(GYROFUSE_WANT_VERSION 0.1 CACHE STRING "gyrofuse version to ask find_package for")
find_package(gyrofuse ${GYROFUSE_WANT_VERSION} CONFIG REQUIRED)

add_executable(gyrofuse_consumer main.c session.cpp)
target_link_libraries(gyrofuse_consumer PRIVATE gyrofuse::hal)

# The C API alone, without the glue.
add_executable(gyrofuse_engine_only engine_only.c)
target_link_libraries(gyrofuse_engine_only PRIVATE gyrofuse::gyrofuse)
