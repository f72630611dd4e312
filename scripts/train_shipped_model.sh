#!/usr/bin/env bash
# The exact commands that train the shipped model (models/hdmnet_kitti.pt): simulated KITTI-like data, the three
# stages of HDMNET_SPEC.md s5, the reduced `small` preset (the paper preset is trainable by the same command with
# --preset paper, but not in this machine's budget: see docs/training.md).
#
# Idempotent and resumable: a stage that finished is skipped, an interrupted one continues from its last.pt.
# Run it again after an interruption; set MAX_HOURS to bound one invocation.
set -euo pipefail
cd "$(dirname "$0")/.."

HDMNET=${HDMNET:-build/bin/hdmnet}
DATA=${DATA:-../data/sim_train}      # simulated training data (not committed: regenerated from its seed)
RUNS=${RUNS:-runs/shipped}
MAX_HOURS=${MAX_HOURS:-0}
THREADS=${THREADS:-0}

if [ ! -f "$DATA/poses/07.txt" ]; then
  # Seed 101 for training and validation; the simulated test split uses other seeds (docs/training.md).
  "$HDMNET" simulate --out "$DATA" --sequences 00-07 --frames 250 --seed 101 --threads 2
fi

common=(--root "$DATA" --train-sequences 00-05 --val-sequences 06-07 --gap 10 --preset small
        --batch-size 4 --max-val-pairs 100 --checkpoint-every 25 --log-every 5 --threads "$THREADS"
        --loader-threads 2 --seed 1 --max-hours "$MAX_HOURS")

stage() {
  local name=$1; shift
  local out="$RUNS/$name"
  [ -f "$out/FINISHED" ] && return 0
  local resume=()
  [ -f "$out/last.pt" ] && resume=(--resume)
  local rc=0
  "$HDMNET" train --stage "$name" --out "$out" "${common[@]}" "${resume[@]}" "$@" || rc=$?
  if [ "$rc" -eq 0 ]; then touch "$out/FINISHED"; return 0; fi
  if [ "$rc" -eq 75 ]; then echo "stage $name interrupted; run this script again to continue"; exit 75; fi
  exit "$rc"
}

stage detector --epochs 1 --max-steps-per-epoch 150
stage descriptor --init "$RUNS/detector/best.pt" --epochs 1 --max-steps-per-epoch 150
stage full --init "$RUNS/descriptor/best.pt" --epochs 40 --max-steps-per-epoch 150 --lr-step-epochs 10

mkdir -p models
cp "$RUNS/full/best.pt" models/hdmnet_kitti.pt
echo "models/hdmnet_kitti.pt updated from $RUNS/full/best.pt"
