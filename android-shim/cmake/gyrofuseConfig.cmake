# gyrofuse CMake package, used straight from a checkout (no install step):
#
#   find_package(gyrofuse 0.1 CONFIG REQUIRED)   # with -Dgyrofuse_DIR=<checkout>/android-shim/cmake
#   target_link_libraries(my_hal PRIVATE gyrofuse::hal)   # or gyrofuse::gyrofuse alone
#
# Targets:
#   gyrofuse::gyrofuse  IMPORTED GLOBAL static library: libgyrofuse.a (the Rust engine) with
#                       ffi/include (gyrofuse.h) and the system libraries Rust's std needs.
#   gyrofuse::hal       the HAL glue of android-shim/hal (gyrofuse_hal.h, gyrofuse_recorder.h,
#                       asensor_event_compat.h), a static library compiled from its C sources by
#                       the consumer's own toolchain (host compiler or the NDK's), C11, linking
#                       gyrofuse::gyrofuse. Needs the C language enabled in the project.
#
# Which libgyrofuse.a: GYROFUSE_LIBRARY if set (cache variable), else the first that exists of
#   Android (ANDROID_ABI from the NDK's toolchain file, or CMAKE_ANDROID_ARCH_ABI):
#     android-shim/prebuilt/<abi>/libgyrofuse.a   (staged by scripts/build-android.sh)
#     target/android/<rust triple>/release/libgyrofuse.a
#   host:
#     target/release/libgyrofuse.a, target/debug/libgyrofuse.a   (cargo build -p gyrofuse-ffi)
# Not found: find_package fails with a message saying how to build it.

get_filename_component(_gyrofuse_root "${CMAKE_CURRENT_LIST_DIR}/../.." ABSOLUTE)
set(_gyrofuse_hal_dir "${_gyrofuse_root}/android-shim/hal")

if(NOT TARGET gyrofuse::gyrofuse)
    set(_gyrofuse_candidates "")
    if(ANDROID OR CMAKE_SYSTEM_NAME STREQUAL "Android")
        set(_gyrofuse_abi "${ANDROID_ABI}")
        if(NOT _gyrofuse_abi)
            set(_gyrofuse_abi "${CMAKE_ANDROID_ARCH_ABI}")
        endif()
        if(_gyrofuse_abi STREQUAL "arm64-v8a")
            set(_gyrofuse_triple "aarch64-linux-android")
        elseif(_gyrofuse_abi STREQUAL "armeabi-v7a")
            set(_gyrofuse_triple "armv7-linux-androideabi")
        elseif(_gyrofuse_abi STREQUAL "x86_64")
            set(_gyrofuse_triple "x86_64-linux-android")
        elseif(_gyrofuse_abi STREQUAL "x86")
            set(_gyrofuse_triple "i686-linux-android")
        else()
            set(gyrofuse_FOUND FALSE)
            set(gyrofuse_NOT_FOUND_MESSAGE "gyrofuse: unknown Android ABI '${_gyrofuse_abi}' (set ANDROID_ABI)")
            return()
        endif()
        list(APPEND _gyrofuse_candidates
            "${_gyrofuse_root}/android-shim/prebuilt/${_gyrofuse_abi}/libgyrofuse.a"
            "${_gyrofuse_root}/target/android/${_gyrofuse_triple}/release/libgyrofuse.a")
        # What rustc reports for aarch64-linux-android (--print native-static-libs), less libc
        # and libunwind, which the NDK's clang driver links by itself.
        set(_gyrofuse_system_libs log dl m)
        set(_gyrofuse_how "scripts/build-android.sh (ABIs: GYROFUSE_ANDROID_ABIS=\"${_gyrofuse_abi}\")")
    else()
        list(APPEND _gyrofuse_candidates
            "${_gyrofuse_root}/target/release/libgyrofuse.a"
            "${_gyrofuse_root}/target/debug/libgyrofuse.a")
        set(THREADS_PREFER_PTHREAD_FLAG ON)
        find_package(Threads REQUIRED)
        set(_gyrofuse_system_libs Threads::Threads ${CMAKE_DL_LIBS} m)
        if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
            list(APPEND _gyrofuse_system_libs rt util)
        endif()
        set(_gyrofuse_how "cargo build --release -p gyrofuse-ffi --lib")
    endif()

    if(NOT GYROFUSE_LIBRARY)
        foreach(_gyrofuse_candidate IN LISTS _gyrofuse_candidates)
            if(EXISTS "${_gyrofuse_candidate}")
                set(GYROFUSE_LIBRARY "${_gyrofuse_candidate}" CACHE FILEPATH "libgyrofuse.a to link")
                break()
            endif()
        endforeach()
    endif()
    if(NOT GYROFUSE_LIBRARY OR NOT EXISTS "${GYROFUSE_LIBRARY}")
        set(gyrofuse_FOUND FALSE)
        set(gyrofuse_NOT_FOUND_MESSAGE
            "gyrofuse: no libgyrofuse.a (looked for ${_gyrofuse_candidates}); build it with ${_gyrofuse_how} or set GYROFUSE_LIBRARY")
        return()
    endif()

    add_library(gyrofuse::gyrofuse STATIC IMPORTED GLOBAL)
    set_target_properties(gyrofuse::gyrofuse PROPERTIES
        IMPORTED_LOCATION "${GYROFUSE_LIBRARY}"
        IMPORTED_LINK_INTERFACE_LANGUAGES "C"
        INTERFACE_INCLUDE_DIRECTORIES "${_gyrofuse_root}/ffi/include"
        INTERFACE_LINK_LIBRARIES "${_gyrofuse_system_libs}")
endif()

if(NOT TARGET gyrofuse_hal)
    get_property(_gyrofuse_languages GLOBAL PROPERTY ENABLED_LANGUAGES)
    list(FIND _gyrofuse_languages "C" _gyrofuse_c) # not IN_LIST: that needs the caller's CMP0057
    if(_gyrofuse_c EQUAL -1)
        set(gyrofuse_FOUND FALSE)
        set(gyrofuse_NOT_FOUND_MESSAGE "gyrofuse: gyrofuse::hal is built from C sources: enable C in project()")
        return()
    endif()
    add_library(gyrofuse_hal STATIC
        "${_gyrofuse_hal_dir}/gyrofuse_hal.c"
        "${_gyrofuse_hal_dir}/gyrofuse_recorder.c")
    target_include_directories(gyrofuse_hal PUBLIC "${_gyrofuse_hal_dir}")
    target_link_libraries(gyrofuse_hal PUBLIC gyrofuse::gyrofuse)
    set_target_properties(gyrofuse_hal PROPERTIES
        C_STANDARD 11
        C_STANDARD_REQUIRED ON
        C_EXTENSIONS OFF
        POSITION_INDEPENDENT_CODE ON)
    add_library(gyrofuse::hal ALIAS gyrofuse_hal)
endif()

set(gyrofuse_FOUND TRUE)
