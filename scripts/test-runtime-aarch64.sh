#!/usr/bin/env bash
# The network runtime (gyrofuse-model, feature `runtime`: tract-onnx 0.23.10) on aarch64.
#
# Builds gyrofuse-model for aarch64-unknown-linux-gnu (release) and runs its runtime tests
# (model/tests/runtime.rs) under qemu-user, with the real graph: a tiny GyroFlowPlus written by
# model/tests/fixtures/runtime/make_fixtures.py (needs the Python venv with torch, made by
# scripts/test-python.sh --setup-only). Its outputs on x86-64 are written first and the aarch64
# run compares with them: flow and homography field within 1e-4 px, fusion map within 1e-5
# (different SIMD kernels sum in other orders; measured 9.5e-6 px, 9.1e-6 px, 1.8e-7). The command-line tests are skipped under qemu
# (they spawn the aarch64 `gyrofuse`, which needs binfmt_misc); they run on the host. Then the
# shipped f32 and int8 networks (with the HD's registration step and the motion search, which the
# tiny graph leaves out): `gyrofuse flow` on the real recording's pair 100 built for aarch64 and
# run under qemu-user against the x86-64 build, within 3e-2 px on average, 0.3 px at the 99th
# percentile and 2 px at most (measured before the search: 3.1e-2 and 3.5e-2 px at most).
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

echo "== the shipped networks: gyrofuse flow for aarch64 under qemu-user against x86-64 on a real pair"
# The shipped graphs have the HD's registration step, which the tiny graph leaves out: its
# float32 solve carries last-bit differences of its first step into its fourth larger (the
# parity tests allow 5e-2 px between runtimes on x86-64, model/python/tests/
# test_runtime_parity.py). ARM's kernels differ from x86's in every convolution before it:
# measured 3.1e-2 px (f32) and 3.5e-2 px (int8) on this pair, 2026-12-14, before the motion
# search (net/motion_search.py), whose posterior is steep where two displacements nearly tie: the
# flows must agree within 3e-2 px on average, 0.3 px at the 99th percentile and 2 px at most (the
# command line against C on x86-64, whose gyro fields differ in their last bits only: 9.7e-3, 0.11
# and 0.25 px, ffi/tests/model_e2e.rs; ARM's convolutions differ more before the search).
data="${GYROFUSE_DATA:-../shared/data/xiaomi-cc9-20200109}"
cargo build --release -p gyrofuse-model --bin gyrofuse --locked -q
for precision in f32 int8; do
    args=(flow --model "model/weights/gyroflow-mobile-$precision.onnx" --log "$data/gyro_dump.txt"
          --camera model/cameras/xiaomi-mi-cc9-pro.toml --frames "$data/frames" --pair 100 --threads 1)
    target/release/gyrofuse "${args[@]}" --out "$dir/x86_64-$precision.flo" >/dev/null
    qemu-aarch64-static -L /usr/aarch64-linux-gnu target/aarch64-unknown-linux-gnu/release/gyrofuse \
        "${args[@]}" --out "$dir/aarch64-$precision.flo" >/dev/null
    (cd model/python && PYTHONPATH=. ../../target/python-venv/bin/python - "$dir/x86_64-$precision.flo" \
        "$dir/aarch64-$precision.flo" "$precision" <<'PY'
import sys
import numpy as np
from gyrofuse_py.flo import read_flo
x86, arm = read_flo(sys.argv[1]), read_flo(sys.argv[2])
gap = np.abs(x86 - arm)
mean, p99, top = float(gap.mean()), float(np.percentile(gap, 99)), float(gap.max())
print(f"{sys.argv[3]}: aarch64 vs x86-64 flow over {x86.size} values: mean {mean:.2e}, p99 {p99:.2e}, max {top:.2e} px")
sys.exit(0 if np.isfinite(top) and mean < 3e-2 and p99 < 0.3 and top < 2.0 else 1)
PY
    )
done
