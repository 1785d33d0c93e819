#!/usr/bin/env bash
# Runs every test of gyrofuse, installing what it needs first. This is the README's test
# command and what CI (.ci/run) calls.
#
#   1. formatting and lints (rustfmt, clippy with warnings as errors, also with the JNI and
#      model features)
#   2. the whole workspace's tests on the host (unit, property, real-recording, CLI, doc tests;
#      criterion benches run once each as tests; the C clients of the C ABI under ASan+UBSan,
#      the HAL glue, the JVM test of the JNI binding under -Xcheck:jni; the shipped int8
#      network through the command line, C and the JVM giving the same flow); gyrofuse-ffi's
#      unit tests with the feature `model`; the sensor queue's loom model (one and two
#      producers, `--cfg loom`); Miri on gyrofuse-ffi's unit tests (nightly)
#   3. gyrofuse-core built for thumbv7em-none-eabihf: proof that it is no_std without alloc
#   4. gyrofuse-core's tests, and the C clients of the C ABI, for aarch64-unknown-linux-gnu under
#      qemu-user (phones are ARM); the network runtime on aarch64 against x86-64's outputs
#      (scripts/test-runtime-aarch64.sh)
#   5. the C two-thread stress client under ThreadSanitizer, library and std instrumented
#      (scripts/test-c-tsan.sh, nightly)
#   6. android-shim: the Java side compile-checked against android.jar API 23 and its host
#      tests (scripts/test-android-java.sh); libgyrofuse.a for aarch64-linux-android and the HAL
#      glue for aarch64 (scripts/build-android.sh); the CMake package used by a consumer
#   7. model/python: the OpenCV baselines, the GHOF converter, the GyroFlow+ network, its ONNX and int8
#      exports, the shipped weights and the tract runtime parity (scripts/test-python.sh, venv)
#   8. the fuzz targets of fuzz/: each entry on its seeds (stable), then 20 s of libFuzzer each
#
# The real recording is read from ../shared/data/xiaomi-cc9-20200109 beside the checkout, or
# from $GYROFUSE_DATA.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

as_root() {
    if [ "$(id -u)" = 0 ]; then "$@"; else sudo "$@"; fi
}

step "installing what the tests need"
rustup target add thumbv7em-none-eabihf aarch64-unknown-linux-gnu aarch64-linux-android
rustup component add rustfmt clippy >/dev/null 2>&1 || true
# Debian packages: the C and C++ compilers with their sanitizer runtimes, the aarch64 cross
# compiler and qemu-user, a JDK (javac, java: the JVM test and the android.jar compile check),
# Python 3 with venv (the OpenCV baselines). Each is installed only where its command is missing.
need=()
command -v gcc >/dev/null || need+=(gcc)
command -v g++ >/dev/null || need+=(g++)
command -v aarch64-linux-gnu-gcc >/dev/null || need+=(gcc-aarch64-linux-gnu libc6-dev-arm64-cross)
command -v qemu-aarch64-static >/dev/null || need+=(qemu-user-static)
{ command -v javac >/dev/null && command -v java >/dev/null; } || need+=(openjdk-17-jdk-headless)
command -v python3 >/dev/null || need+=(python3 python3-venv)
if [ ${#need[@]} -gt 0 ]; then
    as_root apt-get update -qq
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
fi

step "formatting and lints"
cargo fmt --all -- --check
cargo clippy --workspace --all-targets --locked -- -D warnings
cargo clippy -p gyrofuse-ffi --features jni-test-hooks --all-targets --locked -- -D warnings
cargo clippy -p gyrofuse-ffi --features jni-test-hooks,model --all-targets --locked -- -D warnings

step "workspace tests (host)"
cargo test --workspace --all-targets --locked
cargo test --workspace --doc --locked
cargo test -p gyrofuse-ffi --features model --lib --locked

step "the sensor queue's loom model: every interleaving of one and of two producers"
# Its own target folder: --cfg loom rebuilds every crate. About 2 min to build here, 0.1 s to run.
RUSTFLAGS="--cfg loom" CARGO_TARGET_DIR=target/loom \
    cargo test -p gyrofuse-ffi --lib --release --locked queue::loom_model

step "Miri on gyrofuse-ffi's unit tests (nightly; tests that need minutes under Miri say why they are ignored)"
rustup run nightly rustc --version >/dev/null 2>&1 || rustup toolchain install nightly --profile minimal --no-self-update
rustup component add --toolchain nightly miri rust-src >/dev/null
# About 35 s here once the sysroot is built, 1-2 min from nothing (20 tests, 9 ignored).
CARGO_TARGET_DIR=target/miri cargo +nightly miri test -p gyrofuse-ffi --lib --locked
rm -rf target/loom target/miri # their own builds of every crate: the disk is needed below

# The end-to-end test's own build of the library and tool with tract (about 5 GB): not needed
# by the steps below, whose release and aarch64 builds and Python venv need the disk.
rm -rf target/tmp/model_e2e/target

step "gyrofuse-core is no_std without alloc: build for thumbv7em-none-eabihf"
cargo build -p gyrofuse-core --target thumbv7em-none-eabihf --locked

step "gyrofuse-core tests on aarch64 under qemu-user"
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUNNER="qemu-aarch64-static -L /usr/aarch64-linux-gnu"
cargo test -p gyrofuse-core --target aarch64-unknown-linux-gnu --lib --tests --locked

step "the C clients (replay, stress) cross-built for aarch64 and run under qemu-user"
cargo test -p gyrofuse-ffi --test c_aarch64 --locked -- --ignored

step "the network runtime (tract) on aarch64 under qemu-user, against the x86-64 outputs"
./scripts/test-runtime-aarch64.sh

step "the C stress client under ThreadSanitizer (library and std instrumented)"
./scripts/test-c-tsan.sh

step "Python: the baselines, the GHOF converter, the GyroFlow+ network and the runtime parity (model/python)"
./scripts/test-python.sh

step "android-shim Java: compile check against android.jar API 23, host tests"
./scripts/test-android-java.sh

step "Android: libgyrofuse.a for aarch64-linux-android, its symbols, the HAL glue for aarch64"
./scripts/build-android.sh

step "the gyrofuse CMake package, built and run by a consumer"
./android-shim/cmake/test-consumer.sh

step "fuzz entries on every seed (stable)"
cargo test --manifest-path fuzz/Cargo.toml --locked

step "fuzz smoke run (20 s per target)"
./scripts/fuzz.sh 20

step "all tests passed"
