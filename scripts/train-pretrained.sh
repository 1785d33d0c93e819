#!/usr/bin/env bash
# The candidate training recipe of issue 22 (docs/network.md, "A recipe that learns"): matching
# pretrained where it is easy, then the benchmark's ground truth, then the paper's unsupervised
# loss. Not yet the shipped weights' recipe: scripts/train-mobile.sh reproduces those.
#
#   1. the splits with `gyrofuse synth`: 200 training pairs with their ground truth (seed
#      20261213, split train: the first 200 of scripts/train-mobile.sh's 1500) and the 50
#      validation pairs that training validates on (seed 20261214: the first 50 of its 100);
#   2. pretraining on value noise (`python -m gyrofuse_py brakes --task offset+mover --rung
#      "preset (motion search off)" --steps 2400 --save`: 128×96 crops that are texture
#      everywhere, whole-frame offsets and a mover, Adam 3·10⁻⁴, seed 0);
#   3. `train --init` from it: SUPERVISED steps on the ground truth (stage 0), then UNSUPERVISED
#      steps of stage 2 (photometric + census, occlusion-masked; none by default: on validation
#      they undo what the supervised steps gained, docs/network.md); the learned layers only (no
#      registration step, no motion search: they have no weights), the finest fusion floor at 0
#      (the paper's 0.75 pins the fusion map: docs/network.md), batch 4, crops 320×224, Adam
#      2·10⁻⁴ → 2·10⁻⁵, validated every VAL_EVERY steps on the 50 validation pairs;
#   4. the ablation of the run's weights on the validation split through tract
#      (scripts/ablate-network.sh with CHECKPOINT): learned only, + registration, + registration
#      + motion search, and the untrained network with both stages.
#
#   ./scripts/train-pretrained.sh     # about 50 min of one core when nothing else runs: rendering
#                                     # 15 min, training 900 steps 25 min, ablation 5 min
#                                     # (the pretraining, 25 min more, is taken from
#                                     # model/weights/recipe/pretrained.pt; PRETRAIN=1 redoes it)
#
# Work files go to target/recipe/ (kept: a second run skips the rendering and the pretraining and,
# with RESUME=1, continues the training from its checkpoint). Overrides: SUPERVISED (900),
# UNSUPERVISED (0), HD_WEIGHT (train --supervised-hd-weight, 0), INIT (the weights training
# starts from: the pretraining by default, or a segment of model/weights/recipe/ to go on from),
# SEED (training seed, 20241213), THREADS (1), RUN (target/recipe/run), VAL_EVERY (150). The run's
# validations are in $RUN/log.jsonl, the weights at each in $RUN/validated/, its ablation in
# target/ablation/<run>/ablation-val.{md,json}. model/weights/recipe/README.md records what it gave.
set -euo pipefail
cd "$(dirname "$0")/.."

SUPERVISED=${SUPERVISED:-900}
UNSUPERVISED=${UNSUPERVISED:-0}
HD_WEIGHT=${HD_WEIGHT:-0}
SEED=${SEED:-20241213}
THREADS=${THREADS:-1}
VAL_EVERY=${VAL_EVERY:-150}
WORK=target/recipe
RUN=${RUN:-$WORK/run}
export OMP_WAIT_POLICY=ACTIVE
source scripts/network-env.sh

if [ ! -f "$WORK/train/index.json" ]; then
    step "rendering the training split (200 pairs, with their ground truth)"
    "$GYROFUSE_BIN" synth --out "$WORK/train" --count 200 --seed 20261213 --split train --threads "$THREADS"
fi
if [ ! -f "$WORK/val/index.json" ]; then
    step "rendering the validation split (50 pairs)"
    "$GYROFUSE_BIN" synth --out "$WORK/val" --count 50 --seed 20261214 --split val --threads "$THREADS"
fi

if [ -z "${INIT:-}" ]; then
    [ "${PRETRAIN:-0}" = 1 ] && rm -f "$WORK/pretrained.pt"
    if [ ! -f "$WORK/pretrained.pt" ] && [ "${PRETRAIN:-0}" != 1 ] && [ -f model/weights/recipe/pretrained.pt ]; then
        step "the pretraining: model/weights/recipe/pretrained.pt"
        cp model/weights/recipe/pretrained.pt "$WORK/pretrained.pt"
    fi
    if [ ! -f "$WORK/pretrained.pt" ]; then
        step "pretraining on value noise (2400 steps)"
        PY brakes --task offset+mover --rung "preset (motion search off)" --set hd_solver=false --steps 2400 \
            --threads "$THREADS" --json "$WORK/pretrained.jsonl" --save "$WORK/pretrained.tmp.pt"
        mv "$WORK/pretrained.tmp.pt" "$WORK/pretrained.pt"
    fi
fi

step "training: $SUPERVISED supervised steps, then $UNSUPERVISED unsupervised (stage 2)"
start=(--init "${INIT:-$WORK/pretrained.pt}")
[ "${RESUME:-0}" = 1 ] && [ -f "$RUN/checkpoint.pt" ] && start=(--resume)
PY train --data "$WORK/train" --val "$WORK/val" --val-limit 50 --out "$RUN" --size mobile \
    --supervised-steps "$SUPERVISED" --supervised-hd-weight "$HD_WEIGHT" --stage1-steps 0 --stage2-steps "$UNSUPERVISED" --stage3-steps 0 \
    --crop 320x224 --seed "$SEED" --threads "$THREADS" --val-every "$VAL_EVERY" --checkpoint-every 50 \
    --set motion_search=false --set hd_solver=false --set fused_floor=0,0,0,0 --quiet "${start[@]}"

step "the ablation of the run's weights on the validation split"
CHECKPOINT="$RUN/checkpoint.pt" DATA="$WORK/val" THREADS="$THREADS" ./scripts/ablate-network.sh
