#!/usr/bin/env bash
# Reproduces the shipped GyroFlow+ weights (model/weights/) and their model card's figures:
#
#   1. the training and validation splits with `gyrofuse synth` (1500 + 100 pairs at 800×600,
#      every category, seeds 20261213 / 20261214; the ground-truth flows of the training split
#      are deleted right away: training never reads them, and they are 7.7 MB a pair);
#   2. `python -m gyrofuse_py train` of the mobile size on the SLERP gyro field of gyrofuse-core
#      (stage 1: 1000 steps, stage 2: 100 steps, stage 3: 400 steps of which the first 200 are run —
#      the shipped weights are step 1300 of that schedule, stopped for time on 2 cores — batch 4 pairs run both ways, 2 CPU threads;
#      PyTorch's default initialisation, which the shipped weights were trained from: `train`'s default is He's now;
#      the frames as the encoder's input, no registration step and no motion search, one flow
#      estimator shared by every level, a fusion map drawn at random and last layers that start
#      at zero, as then: the mobile preset has changed each of these since);
#   3. export to ONNX (f32) with the homography decoder's registration step and the motion search
#      switched on (neither has weights: `--set hd_solver=true --set motion_search=true`,
#      net/registration.py, net/motion_search.py) and int8 quantization calibrated
#      on 40 synthetic pairs and 5 pairs of the real recording;
#   4. predictions of both ONNX files (onnxruntime) on the benchmark's test split (the 500 pairs
#      of scripts/synth-baselines.sh) and on the real recording, scored by `gyrofuse eval`.
#
#   ./scripts/train-mobile.sh            # about 1 h on 2 cores when nothing else runs (training ~35 min)
#
# Work files go to target/gyroflow/ (kept: a second run skips rendering and, with RESUME=1,
# continues the training from its checkpoint; SKIP_TRAIN=1 reuses it). Overrides: STAGE1, STAGE2, STAGE3, STOP_AFTER,
# GYRO_MODE, RUN, THREADS.
# The report goes to docs/network-results.{md,json}; the weights to model/weights/.
set -euo pipefail
cd "$(dirname "$0")/.."

STAGE1=${STAGE1:-1000}
STAGE2=${STAGE2:-100}
STAGE3=${STAGE3:-400}
STOP_AFTER=${STOP_AFTER:-1300}
GYRO_MODE=${GYRO_MODE:-slerp}
THREADS=${THREADS:-$(nproc)}
WORK=target/gyroflow
RUN=${RUN:-$WORK/mobile-$GYRO_MODE}
TEST=target/synth-baselines/data-500-20240705
DATA=${GYROFUSE_DATA:-../shared/data/xiaomi-cc9-20200109}
export OMP_WAIT_POLICY=ACTIVE
source scripts/network-env.sh

if [ ! -f "$WORK/train/index.json" ]; then
    step "rendering the training split (1500 pairs)"
    "$GYROFUSE_BIN" synth --out "$WORK/train" --count 1500 --seed 20261213 --split train
    rm -f "$WORK"/train/sample_*/flow.flo "$WORK"/train/sample_*/camera_flow.flo
fi
if [ ! -f "$WORK/val/index.json" ]; then
    step "rendering the validation split (100 pairs)"
    "$GYROFUSE_BIN" synth --out "$WORK/val" --count 100 --seed 20261214 --split val
fi
if [ ! -f "$TEST/index.json" ]; then
    step "rendering the test split (500 pairs, as scripts/synth-baselines.sh)"
    "$GYROFUSE_BIN" synth --out "$TEST" --count 500 --seed 20240705 --split test
fi

if [ "${SKIP_TRAIN:-0}" = 1 ] && [ -f "$RUN/checkpoint.pt" ]; then
    step "training skipped (SKIP_TRAIN=1): $RUN/checkpoint.pt"
else
    step "training ($STAGE1 + $STAGE2 + $STAGE3 steps, gyro field: $GYRO_MODE)"
    resume=()
    [ "${RESUME:-0}" = 1 ] && [ -f "$RUN/checkpoint.pt" ] && resume=(--resume)
    PY train --data "$WORK/train" --val "$WORK/val" --val-limit 50 --out "$RUN" --size mobile \
        --gyro-mode "$GYRO_MODE" --stage1-steps "$STAGE1" --stage2-steps "$STAGE2" \
        --stage3-steps "$STAGE3" --stop-after "$STOP_AFTER" --threads "$THREADS" \
        --val-every 250 --checkpoint-every 100 --weight-init pytorch --set input_normalisation=none \
        --set hd_solver=false --set motion_search=false --set shared_estimator=true --set map_gain=1 \
        --set head_gain=0 "${resume[@]}"
fi

step "export and int8 quantization"
mkdir -p model/weights
PY export --checkpoint "$RUN/checkpoint.pt" --out model/weights/gyroflow-mobile-f32.onnx \
    --save-weights model/weights/gyroflow-mobile.pt --set hd_solver=true --set motion_search=true
PY quantize --model model/weights/gyroflow-mobile-f32.onnx --out model/weights/gyroflow-mobile-int8.onnx \
    --calibrate "$WORK/train" --count 40 --real-frames "$DATA/frames" --real-log "$DATA/gyro_dump.txt" \
    --real-camera model/cameras/xiaomi-mi-cc9-pro.toml --real-pairs 100,110,120,130,140 \
    --weights "${INT8_WEIGHTS:-per-tensor}"

for p in f32 int8; do
    step "predictions of the $p model on the test split and the real recording"
    PY predict --model "model/weights/gyroflow-mobile-$p.onnx" --name "GyroFlow+ mobile $p" --data "$TEST" \
        --split test --out "$WORK/pred-$p" --threads "$THREADS"
    PY predict --model "model/weights/gyroflow-mobile-$p.onnx" --name "GyroFlow+ mobile $p" \
        --real-frames "$DATA/frames" --real-log "$DATA/gyro_dump.txt" --real-camera model/cameras/xiaomi-mi-cc9-pro.toml \
        --real-pairs 99..149 --out "$WORK/real-$p" --threads "$THREADS"
done

step "scoring"
"$GYROFUSE_BIN" eval --data "$TEST" --split test --method identity --method gyro-slerp --method gyro-banded \
    --predictions "GyroFlow+ f32 flow=$WORK/pred-f32/flow" \
    --predictions "GyroFlow+ f32 HD field=$WORK/pred-f32/homography-field" \
    --predictions "GyroFlow+ f32 HD 3x3=$WORK/pred-f32/homography" \
    --predictions "GyroFlow+ int8 flow=$WORK/pred-int8/flow" \
    --predictions "GyroFlow+ int8 HD field=$WORK/pred-int8/homography-field" \
    --out docs/network-results.json --summary --markdown docs/network-results.md
"$GYROFUSE_BIN" eval --real --log "$DATA/gyro_dump.txt" --camera model/cameras/xiaomi-mi-cc9-pro.toml \
    --frames "$DATA/frames" --pairs 99..149 --method identity --method gyro-slerp \
    --predictions "GyroFlow+ f32 flow=$WORK/real-f32/flow" --predictions "GyroFlow+ int8 flow=$WORK/real-int8/flow" \
    --predictions "GyroFlow+ f32 HD field=$WORK/real-f32/homography-field" \
    --out docs/network-real.json --summary --markdown docs/network-real.md
