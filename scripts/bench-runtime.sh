#!/usr/bin/env bash
# The speed and memory of the network runtime in one run, on this machine (docs/runtime.md#speed):
#
#   1. tract (criterion, model/runtime/benches/runtime.rs): the whole pipeline per 800×600 pair — the
#      core's gyro field, resizes, the network, outputs and the homography fit — for the shipped
#      f32 and int8 models on 1 and 2 threads; each configuration also prints one run's stages
#   2. the same with tract's AMX int8 kernels turned off (TRACT_CPU_ISA=-amx-int8; see
#      docs/runtime.md: they read past a buffer), on CPUs that have them
#   3. onnxruntime (Python) on the same two ONNX files at the model's input size, 1 and 2 threads
#   4. peak memory (maximum resident set size) of `gyrofuse flow` on the real recording's pair
#      100 → 101 with each model, the whole process: tool, recording, frames, tract; and its
#      wall time against the pipeline it reports (gyro field, resizes, network, outputs): the
#      rest is process start, reading the recording and frames, and the model's load
#
# The Python side needs the venv of scripts/test-python.sh (made here if missing). Run on an
# idle machine: anything else running shows up in the figures.
#
#   ./scripts/bench-runtime.sh
set -euo pipefail
cd "$(dirname "$0")/.."
data="${GYROFUSE_DATA:-../shared/data/xiaomi-cc9-20200109}"
source scripts/release-args.sh

echo "== machine"
lscpu | grep -E 'Model name|^CPU\(s\)|Flags' | sed 's/\(Flags:\).*\(amx[a-z_0-9 ]*\).*/\1 ... \2 .../'
nproc

echo "== 1. tract, default kernels"
cargo bench "${RELEASE_ARGS[@]}" --bench runtime -- --noplot 2>&1 | grep -E 'thread\(s\)|time:|^runtime'

if grep -q amx_int8 /proc/cpuinfo; then
    echo "== 2. tract, AMX int8 kernels off (TRACT_CPU_ISA=-amx-int8)"
    TRACT_CPU_ISA=-amx-int8 cargo bench "${RELEASE_ARGS[@]}" --bench runtime -- --noplot int8 2>&1 |
        grep -E 'thread\(s\)|time:|^runtime'
fi

echo "== 3. onnxruntime"
./scripts/setup.sh --fast >/dev/null
(cd model/python && PYTHONPATH=. ../../target/python-venv/bin/python -m gyrofuse_py sizes --runs 20 --onnx \
    ../weights/gyroflow-mobile-f32.onnx ../weights/gyroflow-mobile-int8.onnx)

echo "== 4. peak memory and start-up of gyrofuse flow (one pair, 800×600)"
cargo build --release --all-targets -q "${RELEASE_ARGS[@]}"
for precision in f32 int8; do
    for threads in 1 2; do
        python3 - "$precision" "$threads" "$data" <<'PY'
import re, resource, subprocess, sys, time
precision, threads, data = sys.argv[1:]
cmd = ["target/release/gyrofuse", "flow", "--model", f"model/weights/gyroflow-mobile-{precision}.onnx",
       "--log", f"{data}/gyro_dump.txt", "--camera", "model/cameras/xiaomi-mi-cc9-pro.toml",
       "--frames", f"{data}/frames", "--pair", "100", "--threads", threads, "--out", "/tmp/gyrofuse-bench.flo"]
started = time.monotonic()
done = subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
wall = (time.monotonic() - started) * 1e3
peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
stages = dict(re.findall(r"(model load|gyro field|preprocess|network|postprocess) ([0-9.]+) ms", done.stderr))
pipeline = sum(float(stages[k]) for k in ("gyro field", "preprocess", "network", "postprocess"))
print(f"{precision}, {threads} thread(s): peak resident {peak:.0f} MiB; process {wall:.0f} ms = pipeline {pipeline:.0f} ms "
      f"+ {wall - pipeline:.0f} ms, of which the model's load {float(stages['model load']):.0f} ms")
PY
    done
done
