#!/usr/bin/env bash
# Does letting the detector learn in stage full help (--train-detector; experiments/detector_training/README.md)?
# The paper freezes the detector after stage 1, and frozen, its layer-3 keypoints repeat within 1 m for only ~15% of
# the validation keypoints. Two arms from the same checkpoint, with the long run's flags, side by side on one machine
# for the same wall-clock time (one LibTorch thread and one loader thread each).
# Usage: INIT=runs/long/last.pt HOURS=0.55 experiments/detector_training/run.sh   (outputs in runs/detector_ab/)
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
DATA=${DATA:-$DATA_ROOT/sim_train}
RUNS=${RUNS:-runs/detector_ab}
HOURS=${HOURS:-0.55}
INIT=${INIT:-runs/long/last.pt}
common=(train --stage full --init "$INIT" --root "$DATA" --train-sequences 00-05 --val-sequences 06-07 --gap 10
        --batch-size 4 --lr 0.0005 --lr-step-epochs 50 --descriptor-loss nce --full-matching-weight 1
        --augment-yaw-deg 20 --augment-reverse --epochs 1000 --max-steps-per-epoch 100 --max-val-pairs 40
        --val-both-directions --checkpoint-every 50 --log-every 10 --threads 1 --loader-threads 1 --max-hours "$HOURS")
mkdir -p "$RUNS"
run() {
  local name=$1; shift
  "$HDMNET" "${common[@]}" --out "$RUNS/$name" "$@" > "$RUNS/$name.out" 2>&1 || [ $? -eq 75 ]
}
run frozen &
run learns --train-detector &
wait
echo "$HDMNET_SCRIPT: done; validation curves in $RUNS/*/train_log.jsonl"
