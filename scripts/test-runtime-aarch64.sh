#!/usr/bin/env bash
# The network runtime (gyrofuse-runtime: tract-onnx 0.23.10) on aarch64.
#
# Builds gyrofuse-runtime's tests and the `gyrofuse` tool for aarch64-unknown-linux-gnu
# (profile `qemu`: release at opt-level 1) and runs them under qemu-user. First the runtime
# tests (model/runtime/tests/runtime.rs) with the real graph: a tiny GyroFlowPlus written by
# model/runtime/tests/fixtures/runtime/make_fixtures.py (the Python venv with torch, from
# scripts/setup.sh). Its outputs on x86-64 are written first and the aarch64 run compares with
# them: flow and homography field within 1e-4 px, fusion map within 1e-5 (different SIMD kernels
# sum in other orders; docs/runtime.md has the measured gaps). Then the shipped f32 and int8 networks (with the HD's
# registration step and the motion search, which the tiny graph leaves out): `gyrofuse flow` on
# the real recording's pair 100 built for aarch64 and run under qemu-user against the x86-64
# build: the homography field (before the search) within 1e-1 px everywhere, and the searched
# flow by the rule of model/python/gyrofuse_py/training/parity.py for ARM (end points within
# 0.1 px on average and 1 px at the 99th percentile).
#
#   ./scripts/test-runtime-aarch64.sh
set -euo pipefail
cd "$(dirname "$0")/.."

for tool in aarch64-linux-gnu-gcc qemu-aarch64-static target/python-venv/bin/python; do
    command -v "$tool" >/dev/null || { echo "$0: $tool is missing: run scripts/setup.sh" >&2; exit 1; }
done
source scripts/release-args.sh
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_RUNNER="qemu-aarch64-static -L /usr/aarch64-linux-gnu"
dir="$PWD/target/runtime-fixtures"
mkdir -p "$dir"
tiny="$dir/tiny-gyroflow.onnx"
(cd model/python && PYTHONPATH=. PYTHONDONTWRITEBYTECODE=1 ../../target/python-venv/bin/python \
    ../runtime/tests/fixtures/runtime/make_fixtures.py --tiny-gyroflow "$tiny" 2>/dev/null)

echo "== x86-64 reference outputs of the tiny GyroFlowPlus"
GYROFUSE_TINY_GYROFLOW="$tiny" GYROFUSE_RUNTIME_DUMP="$dir/x86_64.f32" \
    cargo test --release "${RELEASE_ARGS[@]}" --test runtime -- the_real_graph_runs_when_given --nocapture

echo "== gyrofuse-runtime's tests for aarch64 under qemu-user against the x86-64 outputs"
# One aarch64 set, the tool and the runtime's tests, so that tract is built once for both, in the
# profile `qemu` (the root Cargo.toml: release at opt-level 1, for the build's time). Only the two
# targets run here: every other test binary links tract again, minutes of the stage.
aarch64=(--profile qemu --target aarch64-unknown-linux-gnu --locked -p gyrofuse-cli -p gyrofuse-runtime)
cargo build --bin gyrofuse --test runtime "${aarch64[@]}"
GYROFUSE_TINY_GYROFLOW="$tiny" GYROFUSE_RUNTIME_REFERENCE="$dir/x86_64.f32" \
    cargo test "${aarch64[@]}" --test runtime -- --nocapture

echo "== the shipped networks: gyrofuse flow for aarch64 under qemu-user against x86-64 on a real pair"
# The shipped graphs have the HD's registration step, which the tiny graph leaves out: its
# float32 solve carries last-bit differences of its first step into its fourth larger, and ARM's
# kernels differ from x86's in every convolution before it. The x86-64 side differs between AVX2
# hosts too (docs/runtime.md), so the homography field's bound is ARM's flow-mean bound, 1e-1 px,
# not x86's 5e-2. The motion search after it is a choice among displacements that flips at a few
# pixels for such a difference, so the searched flows are compared by training/parity.py's rule
# for ARM, whose bounds come from validation pairs (docs/network.md, "Parity of the searched
# flow", has the measured gaps).
data="${GYROFUSE_DATA:-../shared/data/xiaomi-cc9-20200109}"
cargo build --release --all-targets -q "${RELEASE_ARGS[@]}"
for precision in f32 int8; do
    args=(flow --model "model/weights/gyroflow-mobile-$precision.onnx" --log "$data/gyro_dump.txt"
          --camera model/cameras/xiaomi-mi-cc9-pro.toml --frames "$data/frames" --pair 100 --threads 1)
    target/release/gyrofuse "${args[@]}" --out "$dir/x86_64-$precision.flo" \
        --homography-field "$dir/x86_64-$precision-homography.flo" >/dev/null
    qemu-aarch64-static -L /usr/aarch64-linux-gnu target/aarch64-unknown-linux-gnu/qemu/gyrofuse \
        "${args[@]}" --out "$dir/aarch64-$precision.flo" --homography-field "$dir/aarch64-$precision-homography.flo" >/dev/null
    (cd model/python && PYTHONPATH=. ../../target/python-venv/bin/python - "$dir" "$precision" <<'PY'
import sys
import numpy as np
from gyrofuse_py.flo import read_flo
from gyrofuse_py.training.parity import ARM_MEAN_PX, ARM_P99_PX, disagreements, searched_gap
folder, precision = sys.argv[1], sys.argv[2]
read = lambda arch, what="": read_flo(f"{folder}/{arch}-{precision}{what}.flo")
field = float(np.abs(read("x86_64", "-homography") - read("aarch64", "-homography")).max())
gap = searched_gap(read("x86_64"), read("aarch64"))
print(f"{precision}: aarch64 vs x86-64: homography field {field:.2e} px at most; flow {gap}")
wrong = disagreements(gap, mean_px=ARM_MEAN_PX, p99_px=ARM_P99_PX)
if not field <= 1e-1:
    wrong.append(f"homography field {field} px apart, over 1e-1")
if wrong:
    print("\n".join(wrong))
sys.exit(1 if wrong else 0)
PY
    )
done
