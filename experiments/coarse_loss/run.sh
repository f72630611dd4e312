#!/usr/bin/env bash
# Do losses on the coarse layer's correspondences help (--coarse-position-weight, --coarse-confidence-weight)? The
# paper trains the coarse layer through the transform alone, and its attention stays nearly uniform
# (experiments/coarse_loss/README.md). Arms from the same checkpoint, the long run's, with the long run's flags (varied
# spacing, half of the pairs 10 frames apart, the detector learning), side by side on one machine (one LibTorch
# thread and one loader thread each; Adam starts afresh, and every arm sees the same pairs in the same order, so arms
# compare at equal steps even when run at different times). Compare the validations' layer_* fields (layer 3 =
# coarse) and coarse_top5_inlier_ratio, not their losses: an arm's loss has its extra terms.
# Usage: INIT=runs/long_b/last.pt HOURS=1 MAX_STEPS=0 experiments/coarse_loss/run.sh [NAME "FLAGS"]...
#   outputs in runs/coarse_ab/NAME; default arms: base "" and both "--coarse-position-weight 1 --coarse-confidence-weight 1"
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
DATA=${DATA:-$DATA_ROOT/sim_train}
RUNS=${RUNS:-runs/coarse_ab}
HOURS=${HOURS:-1}
MAX_STEPS=${MAX_STEPS:-0}
INIT=${INIT:-runs/long_b/last.pt}
common=(train --stage full --init "$INIT" --root "$DATA" --train-sequences 00-05 --val-sequences 06-07 --gap 10
        --min-gap 1 --gap-share 0.5 --val-min-gap 1 --batch-size 4 --lr 0.00025 --lr-step-epochs 50
        --descriptor-loss nce --full-matching-weight 1 --train-detector --augment-yaw-deg 20 --augment-reverse
        --epochs 1000 --max-steps-per-epoch 100 --max-val-pairs 40 --val-both-directions --checkpoint-every 50
        --log-every 10 --threads 1 --loader-threads 1 --max-hours "$HOURS" --max-steps "$MAX_STEPS")
mkdir -p "$RUNS"
run() {
  local name=$1; shift
  "$HDMNET" "${common[@]}" --out "$RUNS/$name" "$@" > "$RUNS/$name.out" 2>&1 || [ $? -eq 75 ]
}
[ $# -gt 0 ] || set -- base "" both "--coarse-position-weight 1 --coarse-confidence-weight 1"
while [ $# -ge 2 ]; do
  # shellcheck disable=SC2086  # the arm's flags, split into words
  run "$1" $2 &
  shift 2
done
wait
echo "$HDMNET_SCRIPT: done; validations in $RUNS/*/train_log.jsonl"
