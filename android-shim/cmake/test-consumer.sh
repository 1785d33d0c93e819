#!/usr/bin/env bash
# Tests the gyrofuse CMake package for real: builds libgyrofuse.a for the host, copies the tiny
# consumer project of android-shim/cmake/example into a temporary folder, configures it with
# find_package(gyrofuse 0.1 CONFIG) against android-shim/cmake, builds it (-Wall -Wextra -Werror)
# and runs both programs (gyrofuse::hal with a recorder, gyrofuse::gyrofuse alone). Then checks
# that find_package refuses what it must: an incompatible version, a missing library.
# Installs Debian's cmake first if it is missing.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"

as_root() {
    if [ "$(id -u)" = 0 ]; then "$@"; else sudo "$@"; fi
}

if ! command -v cmake >/dev/null; then
    as_root apt-get update -qq
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq cmake >/dev/null
fi

cargo build --release -p gyrofuse-ffi --lib --locked

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cp -r android-shim/cmake/example "$tmp/src"
config=(-Dgyrofuse_DIR="$root/android-shim/cmake" -DCMAKE_BUILD_TYPE=Release)

cmake -S "$tmp/src" -B "$tmp/build" "${config[@]}" \
    -DCMAKE_C_FLAGS="-Wall -Wextra -Werror" -DCMAKE_CXX_FLAGS="-Wall -Wextra -Werror" >/dev/null
cmake --build "$tmp/build" -j 2 >/dev/null
"$tmp/build/gyrofuse_consumer" "$tmp/consumer.gfrec"
"$tmp/build/gyrofuse_engine_only"
head -1 "$tmp/consumer.gfrec" | grep -qx 'gyrofuse-recording 1'

refuse() { # refuse <what> <pattern the error must show> <cmake args...>
    local what="$1" pattern="$2"
    shift 2
    if cmake -S "$tmp/src" -B "$tmp/refused" "${config[@]}" "$@" >"$tmp/refused.log" 2>&1; then
        echo "find_package accepted $what" >&2
        exit 1
    fi
    grep -q "$pattern" "$tmp/refused.log" || { cat "$tmp/refused.log" >&2; exit 1; }
    rm -rf "$tmp/refused"
}
refuse "version 1.0" "compatible with requested version" -DGYROFUSE_WANT_VERSION=1.0
refuse "version 0.2" "compatible with requested version" -DGYROFUSE_WANT_VERSION=0.2
refuse "a missing library" "no libgyrofuse.a" -DGYROFUSE_LIBRARY=/nonexistent/libgyrofuse.a

# The Android branch picks the ABI's staged library (configure only: no NDK to build with here;
# ANDROID and ANDROID_ABI are what the NDK's toolchain file sets).
if [ -f android-shim/prebuilt/arm64-v8a/libgyrofuse.a ]; then
    cmake -S "$tmp/src" -B "$tmp/android" "${config[@]}" -DANDROID=ON -DANDROID_ABI=arm64-v8a >/dev/null
    grep -qx "GYROFUSE_LIBRARY:FILEPATH=$root/android-shim/prebuilt/arm64-v8a/libgyrofuse.a" "$tmp/android/CMakeCache.txt"
    echo "ANDROID_ABI=arm64-v8a selects android-shim/prebuilt/arm64-v8a/libgyrofuse.a"
else
    echo "no android-shim/prebuilt/arm64-v8a/libgyrofuse.a (run scripts/build-android.sh first): ABI selection not checked"
fi
echo "gyrofuse CMake package: consumer built and ran; bad versions and a missing library refused"
