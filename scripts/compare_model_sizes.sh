#!/usr/bin/env bash
# Issue "the network itself beats RANSAC", item 2: candidate configurations trained for the same wall-clock budget,
# side by side on one machine (one LibTorch thread and one loader thread each, started together, so that each gets
# one core of the same machine state), from the same start (the shipped model's weights: they do not depend on the
# number of points or keypoints, model::with_sampling), with the same data, losses and augmentation.
#   small4096:  the shipped configuration (small preset: 4096 points, 512 / 256 / 128 keypoints)
#   small16384: the small preset's widths at the paper's sampling (16384 points, 1024 / 512 / 256 keypoints)
# The paper preset (wider MLPs) cannot start from the shipped weights; its speed is measured by `hdmnet train
# --benchmark` (docs/training.md) instead of a run from scratch that the budget could not bring anywhere near.
# Usage: HOURS=0.8 scripts/compare_model_sizes.sh   (outputs in runs/sizes/<candidate>/)
set -euo pipefail
cd "$(dirname "$0")/.."
HDMNET=${HDMNET:-build/bin/hdmnet}
DATA=${DATA:-../data/sim_train}
RUNS=${RUNS:-runs/sizes}
HOURS=${HOURS:-0.8}
INIT=${INIT:-models/hdmnet_kitti.pt}
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}

[ -f "$DATA/poses/07.txt" ] || "$HDMNET" simulate --out "$DATA" --sequences 00-07 --frames 250 --seed 101 --threads 2

# Yaw +-20 deg: real KITTI pairs 10 frames apart turn by up to ~15 deg (the shipped model saw +-5 deg).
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
echo "compare_model_sizes: done; validation curves in $RUNS/*/train_log.jsonl"
