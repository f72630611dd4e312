#!/usr/bin/env bash
# Which model size learns most in a fixed wall-clock budget (experiments/model_sizes/README.md): candidate
# configurations trained for the same time side by side on one machine (one LibTorch thread and one loader thread
# each, started together, so that each gets one core of the same machine state), from the same start (a 4096-point
# small-preset model, by default the staged recipe's: its weights do not depend on the number of points or
# keypoints, model::with_sampling), with the same data, losses and augmentation.
#   small4096:  the small preset (4096 points, 512 / 256 / 128 keypoints)
#   small16384: the small preset's widths at the paper's sampling (16384 points, 1024 / 512 / 256 keypoints)
# The paper preset (wider MLPs) cannot start from these weights; its speed is measured by `hdmnet train --benchmark`
# (docs/guide/training.md) instead of a run from scratch that the budget could not bring anywhere near.
# Usage: HOURS=0.8 experiments/model_sizes/run.sh   (outputs in runs/sizes/<candidate>/)
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
DATA=${DATA:-$DATA_ROOT/sim_train}
RUNS=${RUNS:-runs/sizes}
HOURS=${HOURS:-0.8}
INIT=${INIT:-runs/staged_training/full/best.pt}  # experiments/staged_training/run.sh
need "$INIT" INIT

[ -f "$DATA/poses/07.txt" ] || "$HDMNET" simulate --out "$DATA" --sequences 00-07 --frames 250 --seed 101 --threads 2

# Yaw +-20 deg: real KITTI pairs 10 frames apart turn by up to ~15 deg (the staged recipe trained at +-5 deg).
common=(train --stage full --init "$INIT" --root "$DATA" --train-sequences 00-05 --val-sequences 06-07 --gap 10
        --batch-size 4 --lr 0.0005 --lr-step-epochs 20 --descriptor-loss nce --full-matching-weight 1
        --augment-yaw-deg 20 --augment-reverse --epochs 100 --max-steps-per-epoch 100 --max-val-pairs 60
        --checkpoint-every 50 --log-every 10 --threads 1 --loader-threads 1 --max-hours "$HOURS")
run() {
  local name=$1; shift
  local resume=()
  [ -f "$RUNS/$name/last.pt" ] && resume=(--resume)
  "$HDMNET" "${common[@]}" --out "$RUNS/$name" "${resume[@]}" "$@" > "$RUNS/$name.out" 2>&1 || [ $? -eq 75 ]
}
mkdir -p "$RUNS"
run small4096 &
run small16384 --num-points 16384 --keypoints 1024,512,256 &
wait
echo "$HDMNET_SCRIPT: done; validation curves in $RUNS/*/train_log.jsonl"
