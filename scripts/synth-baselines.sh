#!/usr/bin/env bash
# Reproduces the committed baseline report of the synthetic benchmark, docs/synth-baselines.md
# (and its JSON, docs/synth-baselines.json):
#
#   1. the test split with `gyrofuse synth` (release): 500 pairs at 800×600, 100 per category
#      (RE, Dark, Fog, Rain, Snow), seed 20240705;
#   2. the image-only OpenCV baselines of model/python/ (DIS, Farneback, SIFT+RANSAC,
#      ORB+RANSAC) into prediction folders, one OpenCV thread per worker process;
#   3. `gyrofuse eval` of identity, the three gyro fields of the core (and SLERP and per-row with
#      the rolling-shutter landing row solved) and the four baselines.
#
#   ./scripts/synth-baselines.sh
#
# About 10 minutes on 2 cores (the rendering is most of it). Work files go to
# target/synth-baselines/ (kept, so a second run skips the rendering when the index is there;
# delete the folder to render again). Overrides for trying things out, not for the committed
# report: COUNT, SEED, WORK, REPORT (path without extension), JOBS.
set -euo pipefail
cd "$(dirname "$0")/.."

COUNT=${COUNT:-500}
SEED=${SEED:-20240705}
WORK=${WORK:-target/synth-baselines}
REPORT=${REPORT:-docs/synth-baselines}
JOBS=${JOBS:-$(nproc)}
VENV=target/python-venv
DATA="$WORK/data-$COUNT-$SEED"

step() { printf '\n==> %s\n' "$*"; }

step "building gyrofuse (release) and the Python environment"
cargo build --release -q -p gyrofuse-cli --bin gyrofuse --locked
GYROFUSE=target/release/gyrofuse
if [ ! -x "$VENV/bin/python" ] || ! cmp -s model/python/requirements.txt "$VENV/requirements.txt"; then
    # test-python.sh owns the environment's creation (python3-venv install included).
    ./scripts/setup.sh --fast
fi

if [ -f "$DATA/index.json" ]; then
    step "test split already rendered in $DATA"
else
    step "rendering the test split: $COUNT pairs, seed $SEED, into $DATA"
    "$GYROFUSE" synth --out "$DATA" --count "$COUNT" --seed "$SEED" --split test
fi

step "the SLERP gyro fields of the test split (dis-gyro warps frame b by them)"
"$GYROFUSE" gyro-fields --data "$DATA" --split test --mode slerp

declare -A NAMES=([dis]=DIS [dis-gyro]="DIS on gyro-warped b" [farneback]=Farneback [sift]=SIFT+RANSAC [orb]=ORB+RANSAC)
PREDICTIONS=()
for m in dis dis-gyro farneback sift orb; do
    step "baseline ${NAMES[$m]}"
    PYTHONPATH=model/python PYTHONDONTWRITEBYTECODE=1 "$VENV/bin/python" -m gyrofuse_py baselines \
        --data "$DATA" --method "$m" --out "$WORK/pred-$m" --split test --jobs "$JOBS" --threads 1
    PREDICTIONS+=(--predictions "${NAMES[$m]}=$WORK/pred-$m")
done

step "scoring"
mkdir -p "$(dirname "$REPORT")"
"$GYROFUSE" eval --data "$DATA" --split test \
    --method identity --method gyro-banded --method gyro-slerp --method gyro-per-row \
    --method gyro-slerp-solved --method gyro-per-row-solved \
    "${PREDICTIONS[@]}" --out "$REPORT.json" --summary --markdown "$REPORT.md"

step "time per pair, one core (from each method.json)"
for m in dis dis-gyro farneback sift orb; do
    "$VENV/bin/python" - "$WORK/pred-$m/method.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
print(f"{r['name']:12} {1000 * r['seconds_per_pair']:7.1f} ms per pair, {r['failures']} failures of {r['samples']}")
PY
done
