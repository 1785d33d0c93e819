#!/usr/bin/env bash
# Builds gyrofuse's C library for Android and stages it for Soong (android-shim/Android.bp) and
# CMake (android-shim/cmake), in android-shim/prebuilt/ (git-ignored by its own .gitignore):
#
#   android-shim/prebuilt/include/gyrofuse.h
#   android-shim/prebuilt/<abi>/libgyrofuse.a     every ABI, no NDK needed
#   android-shim/prebuilt/<abi>/libgyrofuse.so    only where an NDK is found (cargo-ndk)
#
# 1. libgyrofuse.a for each ABI of GYROFUSE_ANDROID_ABIS (default "arm64-v8a"; also
#    armeabi-v7a, x86_64, x86) with cargo alone: `cargo rustc --crate-type staticlib` builds only
#    the static library, which is an archive and needs no linker, so no NDK (the crate's cdylib
#    would need the NDK's linker, crt objects and libraries). No dependency compiles C; one that
#    did would need CC_<triple>=clang --target=<triple><api>.
# 2. Checks the archive: every member is an ELF for the ABI's machine, and every function of
#    ffi/include/gyrofuse.h is a defined global text symbol (llvm-nm, <gnu triple>-nm or nm).
# 3. Compiles the HAL glue (android-shim/hal) for aarch64 with aarch64-linux-gnu-gcc, C11,
#    -Wall -Wextra -Werror, against the compat ASensorEvent (a compile check: bionic is not
#    there to link against). Skipped with a note when that compiler is missing.
# 4. With an NDK (ANDROID_NDK_HOME, or ANDROID_NDK_ROOT), libgyrofuse.so per ABI with cargo-ndk
#    (installed with `cargo install cargo-ndk --locked` if missing), API level
#    GYROFUSE_ANDROID_API (default 24).
#
# Cargo's output goes to target/android/<triple>/release (its own target folder, so that the
# host build's cache is left alone).
set -euo pipefail
cd "$(dirname "$0")/.."

abis="${GYROFUSE_ANDROID_ABIS:-arm64-v8a}"
api="${GYROFUSE_ANDROID_API:-24}"
ndk="${ANDROID_NDK_HOME:-${ANDROID_NDK_ROOT:-}}"
stage=android-shim/prebuilt
target_dir=target/android

step() { printf '\n==> %s\n' "$*"; }
seconds() { echo $(($(date +%s) - $1)); }

triple_of() {
    case "$1" in
        arm64-v8a) echo aarch64-linux-android ;;
        armeabi-v7a) echo armv7-linux-androideabi ;;
        x86_64) echo x86_64-linux-android ;;
        x86) echo i686-linux-android ;;
        *) echo "unknown ABI '$1' (arm64-v8a, armeabi-v7a, x86_64, x86)" >&2; return 1 ;;
    esac
}

machine_of() { # as readelf -h names it
    case "$1" in
        arm64-v8a) echo AArch64 ;;
        armeabi-v7a) echo ARM ;;
        x86_64) echo "Advanced Micro Devices X86-64" ;;
        x86) echo "Intel 80386" ;;
    esac
}

nm_for() {
    # GNU nm first: an llvm-nm older than rustc's LLVM fails on the bitcode that std's objects
    # carry (Debian bookworm's llvm-nm 14 does) and exits non-zero.
    local gnu
    case "$1" in
        arm64-v8a) gnu=aarch64-linux-gnu-nm ;;
        armeabi-v7a) gnu=arm-linux-gnueabihf-nm ;;
        *) gnu=nm ;;
    esac
    for tool in "$gnu" nm llvm-nm; do
        if command -v "$tool" >/dev/null && "$tool" -g --defined-only "$2" >/dev/null 2>&1; then
            echo "$tool"
            return
        fi
    done
    echo "no nm reads $2 (apt-get install binutils-aarch64-linux-gnu)" >&2
    return 1
}

mkdir -p "$stage/include"
printf '*\n' >"$stage/.gitignore"
cp ffi/include/gyrofuse.h "$stage/include/"
# The functions the C API declares: each must be exported by every build.
mapfile -t symbols < <(grep -oE '\bgyrofuse_[a-z0-9_]+\(' ffi/include/gyrofuse.h | tr -d '(' | sort -u)

for abi in $abis; do
    triple="$(triple_of "$abi")"
    step "libgyrofuse.a for $abi ($triple)"
    t0=$(date +%s)
    rustup target add "$triple" >/dev/null
    cargo rustc -p gyrofuse-ffi --lib --release --locked --target "$triple" --target-dir "$target_dir" \
        --crate-type staticlib
    lib="$target_dir/$triple/release/libgyrofuse.a"
    mkdir -p "$stage/$abi"
    cp "$lib" "$stage/$abi/libgyrofuse.a"
    echo "built $lib ($(du -h "$lib" | cut -f1)) in $(seconds "$t0") s, staged in $stage/$abi/"

    step "checking the symbols of $abi's libgyrofuse.a"
    machine="$(machine_of "$abi")"
    if readelf -h "$lib" | grep 'Machine:' | grep -qv "$machine"; then
        echo "$lib holds objects that are not $machine" >&2
        exit 1
    fi
    nm_tool="$(nm_for "$abi" "$lib")"
    defined="$("$nm_tool" -g --defined-only "$lib" 2>/dev/null | awk '$2 == "T" { print $3 }' | sort -u)"
    for s in "${symbols[@]}"; do
        grep -qx "$s" <<<"$defined" || { echo "$lib does not export $s" >&2; exit 1; }
    done
    echo "all ${#symbols[@]} functions of gyrofuse.h are exported ($nm_tool): ${symbols[*]}"
done

step "HAL glue compile check for aarch64 (compat ASensorEvent)"
if command -v aarch64-linux-gnu-gcc >/dev/null; then
    out="$(mktemp -d)"
    for src in gyrofuse_hal.c gyrofuse_recorder.c; do
        aarch64-linux-gnu-gcc -std=c11 -Wall -Wextra -Werror -pedantic -O2 -I ffi/include -I android-shim/hal \
            -c "android-shim/hal/$src" -o "$out/${src%.c}.o"
    done
    readelf -h "$out/gyrofuse_hal.o" | grep -q 'Machine:.*AArch64'
    rm -rf "$out"
    echo "gyrofuse_hal.c and gyrofuse_recorder.c compile for aarch64"
else
    echo "aarch64-linux-gnu-gcc not found: skipped (apt-get install gcc-aarch64-linux-gnu)"
fi

step "the JNI binding compiles for Android (cargo check, no NDK needed)"
for abi in $abis; do
    cargo check -q -p gyrofuse-ffi --lib --features jni --target "$(triple_of "$abi")" --locked \
        --target-dir "$target_dir"
done

step "libgyrofuse.so (cargo-ndk)"
if [ -n "$ndk" ] && [ -d "$ndk" ]; then
    export ANDROID_NDK_HOME="$ndk"
    command -v cargo-ndk >/dev/null || cargo install cargo-ndk --locked
    targets=()
    for abi in $abis; do
        targets+=(-t "$abi")
        rustup target add "$(triple_of "$abi")" >/dev/null
    done
    # cargo-ndk sets the NDK's clang as linker and copies each ABI's .so into <dir>/<abi>/.
    # With the JNI natives: the same .so serves a Camera2 app (dev.gyrofuse.GyroFuse) and C.
    cargo ndk "${targets[@]}" --platform "$api" -o "$stage" build -p gyrofuse-ffi --lib --release --locked \
        --features jni --target-dir "$target_dir"
    ls -l "$stage"/*/libgyrofuse.so
else
    echo "no NDK (set ANDROID_NDK_HOME): the .so is not built; the static libraries above are"
fi
