#!/usr/bin/env bash
# The exact commands that trained the shipped model (models/hdmnet_kitti.pt): simulated KITTI-like data, the
# reduced `small` preset, the three stages of docs/model.md "Training stages" with this machine's changes
# (docs/training.md):
#   detector      150 steps, spec losses and augmentation                                      (session 1)
#   descriptor    150 steps, spec matching loss                                                 (session 1)
#   descriptor_nce 500 steps more, contrastive descriptor loss, yaw +-5 deg                     (session 2)
#   full_a        400 steps of the full network, registration + contrastive loss, lr 2e-3       (session 2)
#   full          the full network from full_a's best, lr 1e-3, pairs reversed half the time    (session 2)
# The paper preset trains by the same commands with --preset paper (not in this machine's budget).
#
# Idempotent and resumable: a stage that finished is skipped, an interrupted one continues from its last.pt.
# Run it again after an interruption; MAX_HOURS bounds one invocation (0 = no limit).
set -euo pipefail
cd "$(dirname "$0")/.."

HDMNET=${HDMNET:-build/bin/hdmnet}
DATA=${DATA:-../data/sim_train}      # simulated training data (not committed: regenerated from its seed)
RUNS=${RUNS:-runs/shipped}
MAX_HOURS=${MAX_HOURS:-0}
THREADS=${THREADS:-0}
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}  # spinning OpenMP threads cost a loaded machine dearly

if [ ! -f "$DATA/poses/07.txt" ]; then
  # Seed 101 for training and validation; the simulated test split is seed 7 (scripts/eval_shipped_model.sh).
  "$HDMNET" simulate --out "$DATA" --sequences 00-07 --frames 250 --seed 101 --threads 2
fi

common=(--root "$DATA" --train-sequences 00-05 --val-sequences 06-07 --gap 10 --preset small --batch-size 4
        --log-every 10 --threads "$THREADS" --loader-threads 2 --max-hours "$MAX_HOURS")

stage() {
  local name=$1; shift
  local out="$RUNS/$name"
  [ -f "$out/FINISHED" ] && return 0
  local resume=()
  [ -f "$out/last.pt" ] && resume=(--resume)
  local rc=0
  "$HDMNET" train --out "$out" "${common[@]}" "${resume[@]}" "$@" || rc=$?
  if [ "$rc" -eq 0 ]; then touch "$out/FINISHED"; return 0; fi
  if [ "$rc" -eq 75 ]; then echo "stage $name interrupted; run this script again to continue"; exit 75; fi
  exit "$rc"
}

# Session 1 (spec losses, yaw +-45 deg, seed 1). Session 2 uses the default seed 0.
stage detector --stage detector --seed 1 --log-every 5 --epochs 1 --max-steps-per-epoch 150 --max-val-pairs 100 --checkpoint-every 25
stage descriptor --stage descriptor --seed 1 --log-every 5 --init "$RUNS/detector/best.pt" --epochs 1 --max-steps-per-epoch 150 \
  --max-val-pairs 100 --checkpoint-every 25
# Session 2: the spec's matching loss had moved the descriptors' validation inlier ratio (nearest descriptor within
# 1 m of the truth) from 3% to 5% in 900 more steps; the contrastive loss learns faster.
stage descriptor_nce --stage descriptor --init "$RUNS/descriptor/best.pt" --descriptor-loss nce --lr 0.003 \
  --augment-yaw-deg 5 --epochs 5 --max-steps-per-epoch 100 --max-val-pairs 40 --checkpoint-every 100
stage full_a --stage full --init "$RUNS/descriptor_nce/last.pt" --descriptor-loss nce --full-matching-weight 1 \
  --lr 0.002 --augment-yaw-deg 5 --epochs 2 --max-steps-per-epoch 200 --max-val-pairs 60 --checkpoint-every 50
# lr 2e-3 oscillated (validation recall 0.78 at step 400, 0 at 600): continue from step 400 at 1e-3, with half the
# pairs reversed so that the list's direction cannot stand in for matching.
# It ran 3600 steps (18 epochs); its in-run validation took the first 60 pairs (one highway sequence, a bug fixed
# since), so the shipped checkpoint was chosen afterwards on both-direction validation pairs among copies of
# last.pt (scripts/select_checkpoint.sh; docs/training.md): step 2150, kept as $RUNS/full/step2150.pt.
stage full --stage full --init "$RUNS/full_a/best.pt" --descriptor-loss nce --full-matching-weight 1 --lr 0.001 \
  --augment-yaw-deg 5 --augment-reverse --epochs 18 --max-steps-per-epoch 200 --max-val-pairs 60 \
  --checkpoint-every 50

# The stages' checkpoints are not kept in git (models/hdmnet_kitti.pt is step 2150 of the last stage; the logs,
# options and curves of every stage stay in runs/shipped/). Rerunning this script retrains them from scratch.
if [ -f "$RUNS/full/step2150.pt" ]; then
  mkdir -p models
  cp "$RUNS/full/step2150.pt" models/hdmnet_kitti.pt
  echo "models/hdmnet_kitti.pt updated from $RUNS/full/step2150.pt"
fi
