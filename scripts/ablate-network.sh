#!/usr/bin/env bash
# The ablation of the shipped GyroFlow+ graph (docs/network.md, "Ablation: what each stage
# carries"): each row is one graph of the shipped weights, run in-process through tract by
# `gyrofuse eval --model` (one tract thread per worker) on a benchmark split:
#
#   gyro-slerp                     the gyro field the network is given;
#   stages-only flow               an untrained network of the shipped config (last layers at zero:
#                                  exactly the gyro field) + the registration step + the motion
#                                  search: the weightless stages alone;
#   learned-only flow              the shipped weights, no weightless stage;
#   gyroflow-mobile-f32 network flow   the shipped weights + the registration step (the shipped
#                                  graph's flow before its motion search);
#   gyroflow-mobile-f32 flow       the shipped graph.
#
# and each graph's homography field: the HD's, without (learned-only) and with the registration
# step (gyroflow-mobile-f32).
#
#   ./scripts/ablate-network.sh                        # the validation split: what choices are made on
#   SPLIT=val-ideal-gyro ./scripts/ablate-network.sh   # the same pairs with a perfect gyroscope
#                                                      # (`synth --ideal-gyro`): a good fusion keeps it
#   SPLIT=test ./scripts/ablate-network.sh             # the test split: once per shipped model, logged
#                                                      # in docs/network.md
#   CHECKPOINT=target/recipe/run/checkpoint.pt ./scripts/ablate-network.sh
#                                                      # a training run's weights instead of the shipped
#                                                      # ones: its learned-only graph, + registration
#                                                      # ("<name>-registration network flow") and
#                                                      # + registration + search ("<name>-full flow")
#
# About 3 minutes for the 50 validation pairs on 1 core once they are rendered (7 minutes). Work
# files go to target/ablation/ (a run's to target/ablation/<name>/); the validation pairs are the first 50 of scripts/train-mobile.sh's
# validation split (a sample's seed does not depend on --count), the ones its training validates
# on; the test split is that of scripts/synth-baselines.sh (rendered if missing). The report goes to docs/network-ablation-<split>.{md,json}.
# Overrides: THREADS, DATA (another benchmark folder; REPORT then names the report, without
# extension), CHECKPOINT (<name> is its file's stem, or its folder's name for a checkpoint.pt; REPORT
# then defaults to target/ablation/<name>/ablation-<split>).
set -euo pipefail
cd "$(dirname "$0")/.."

SPLIT=${SPLIT:-val}
THREADS=${THREADS:-$(nproc)}
WORK=target/ablation
WEIGHTS=model/weights
case "$SPLIT" in
    val) DEFAULT_DATA=$WORK/val; RENDER=(--count 50 --seed 20261214 --split val) ;;
    val-ideal-gyro) DEFAULT_DATA=$WORK/val-ideal-gyro; RENDER=(--count 50 --seed 20261214 --split val --ideal-gyro) ;;
    test) DEFAULT_DATA=target/synth-baselines/data-500-20240705; RENDER=(--count 500 --seed 20240705 --split test) ;;
    *) echo "SPLIT must be val, val-ideal-gyro or test, not $SPLIT" >&2; exit 2 ;;
esac
DATA=${DATA:-$DEFAULT_DATA}
CHECKPOINT=${CHECKPOINT:-}
if [ -n "$CHECKPOINT" ]; then
    name=$(basename "$CHECKPOINT" .pt)
    [ "$name" = checkpoint ] && name=$(basename "$(dirname "$CHECKPOINT")")
    WORK=target/ablation/$name
    REPORT=${REPORT:-$WORK/ablation-$SPLIT}
else
    REPORT=${REPORT:-docs/network-ablation-$SPLIT}
fi
export OMP_WAIT_POLICY=PASSIVE
source scripts/network-env.sh

if [ ! -f "$DATA/index.json" ]; then
    step "rendering the $SPLIT split into $DATA"
    "$GYROFUSE_BIN" synth --out "$DATA" "${RENDER[@]}"
fi

mkdir -p "$WORK"
if [ -n "$CHECKPOINT" ]; then
    step "the ablation graphs of $CHECKPOINT"
    graphs=("$WORK/stages-only.onnx" "$WORK/learned-only.onnx" "$WORK/$name-registration.onnx" "$WORK/$name-full.onnx")
    PY export --checkpoint "$CHECKPOINT" --out "${graphs[0]}" --untrained --set head_gain=0 \
        --set hd_solver=true --set motion_search=true
    PY export --checkpoint "$CHECKPOINT" --out "${graphs[1]}" --set hd_solver=false --set motion_search=false
    PY export --checkpoint "$CHECKPOINT" --out "${graphs[2]}" --set hd_solver=true --set motion_search=false
    PY export --checkpoint "$CHECKPOINT" --out "${graphs[3]}" --set hd_solver=true --set motion_search=true
else
    step "the ablation graphs of the shipped weights"
    graphs=("$WORK/stages-only.onnx" "$WORK/learned-only.onnx" "$WEIGHTS/gyroflow-mobile-f32.onnx")
    PY export --checkpoint "$WEIGHTS/gyroflow-mobile.pt" --out "${graphs[0]}" --untrained
    PY export --checkpoint "$WEIGHTS/gyroflow-mobile.pt" --out "${graphs[1]}" \
        --set hd_solver=false --set motion_search=false
fi

step "scoring on the $SPLIT split of $DATA"
models=()
for g in "${graphs[@]}"; do models+=(--model "$g"); done
"$GYROFUSE_BIN" eval --data "$DATA" --split "${SPLIT%-ideal-gyro}" --threads "$THREADS" --method gyro-slerp \
    "${models[@]}" --out "$REPORT.json" --summary --markdown "$REPORT.md"
