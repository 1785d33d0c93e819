#!/usr/bin/env bash
# The network runtime (gyrofuse-model, feature `runtime`: tract-onnx 0.23.10) on aarch64.
#
# Builds gyrofuse-model for aarch64-unknown-linux-gnu (release) and runs its runtime tests
# (model/tests/runtime.rs) under qemu-user, with the real graph: a tiny GyroFlowPlus written by
# model/tests/fixtures/runtime/make_fixtures.py (needs the Python venv with torch, made by
# scripts/test-python.sh --setup-only). Its outputs on x86-64 are written first and the aarch64
# run compares with them: flow and homography field within 1e-4 px, fusion map within 1e-5
# (different SIMD kernels sum in other orders; measured 9.5e-6 px, 9.1e-6 px, 1.8e-7). The command-line tests are skipped under qemu
# (they spawn the aarch64 `gyrofuse`, which needs binfmt_misc); they run on the host.
#
#   ./scripts/test-runtime-aarch64.sh
set -euo pipefail
cd "$(dirname "$0")/.."

as_root() {
    if [ "$(id -u)" = 0 ]; then "$@"; else sudo "$@"; fi
}

rustup target add aarch64-unknown-linux-gnu >/dev/null
need=()
command -v aarch64-linux-gnu-gcc >/dev/null || need+=(gcc-aarch64-linux-gnu libc6-dev-arm64-cross)
command -v qemu-aarch64-static >/dev/null || need+=(qemu-user-static)
if [ ${#need[@]} -gt 0 ]; then
    as_root apt-get update -qq
    as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
fi

./scripts/test-python.sh --setup-only
dir="$PWD/target/runtime-fixtures"
mkdir -p "$dir"
tiny="$dir/tiny-gyroflow.onnx"
(cd model/python && PYTHONPATH=. PYTHONDONTWRITEBYTECODE=1 ../../target/python-venv/bin/python \
    ../tests/fixtures/runtime/make_fixtures.py --tiny-gyroflow "$tiny" 2>/dev/null)

echo "== x86-64 reference outputs of the tiny GyroFlowPlus"
GYROFUSE_TINY_GYROFLOW="$tiny" GYROFUSE_RUNTIME_DUMP="$dir/x86_64.f32" \
    cargo test --release -p gyrofuse-model --test runtime --locked -- the_real_graph_runs_when_given --nocapture

echo "== gyrofuse-model for aarch64, its runtime tests under qemu-user against the x86-64 outputs"
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUNNER="qemu-aarch64-static -L /usr/aarch64-linux-gnu"
cargo build --release --target aarch64-unknown-linux-gnu -p gyrofuse-model --locked
GYROFUSE_TINY_GYROFLOW="$tiny" GYROFUSE_RUNTIME_REFERENCE="$dir/x86_64.f32" \
    cargo test --release --target aarch64-unknown-linux-gnu -p gyrofuse-model --test runtime --locked -- \
    --nocapture --skip flow_with_a_gyro --skip align_by_gyro --skip bad_models_and_arguments --skip bench_network \
    --skip the_shipped_network_aligns
