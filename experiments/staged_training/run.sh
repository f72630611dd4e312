#!/usr/bin/env bash
# Staged training from scratch: the commands that trained the 4096-point model the shipped model descends from (its
# step 2150 starts the long run's lineage), on simulated KITTI-like data with the reduced `small` preset, in the three
# stages of docs/design/model.md "Training stages", with the changes that made it learn
# (experiments/staged_training/README.md):
#   detector        150 steps, the paper's losses and augmentation (yaw +-45 deg), seed 1
#   descriptor      150 steps, the paper's matching loss, seed 1
#   descriptor_nce  500 steps more, the contrastive descriptor loss, yaw +-5 deg
#   full_a          400 steps of the full network, registration + contrastive loss, lr 2e-3
#   full            the full network from full_a's best, lr 1e-3, pairs reversed half the time
# The paper preset trains by the same commands with --preset paper (about 3x slower per pair).
# Idempotent and resumable: a stage that finished (RUNS/STAGE/FINISHED) is skipped, an interrupted one continues from
# its last.pt. Run it again after an interruption; MAX_HOURS bounds one invocation (0 = no limit). The logs, options
# and curves of the original run are in runs/shipped/.
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
DATA=${DATA:-$DATA_ROOT/sim_train}      # simulated training data (not committed: regenerated from its seed)
RUNS=${RUNS:-runs/staged_training}
MAX_HOURS=${MAX_HOURS:-0}
THREADS=${THREADS:-0}

if [ ! -f "$DATA/poses/07.txt" ]; then
  # Seed 101 for training and validation; the simulated test split is seed 7 (scripts/evaluate_model.sh).
  "$HDMNET" simulate --out "$DATA" --sequences 00-07 --frames 250 --seed 101 --threads 2
fi

common=(--root "$DATA" --train-sequences 00-05 --val-sequences 06-07 --gap 10 --preset small --batch-size 4
        --log-every 10 --threads "$THREADS" --loader-threads 2 --max-hours "$MAX_HOURS")

stage() {
  local name=$1; shift
  local out="$RUNS/$name"
  [ -f "${out}/FINISHED" ] && return 0
  local resume=()
  [ -f "${out}/last.pt" ] && resume=(--resume)
  local rc=0
  "$HDMNET" train --out "${out}" "${common[@]}" "${resume[@]}" "$@" || rc=$?
  if [ "$rc" -eq 0 ]; then touch "${out}/FINISHED"; return 0; fi
  if [ "$rc" -eq 75 ]; then echo "stage $name interrupted; run this script again to continue"; exit 75; fi
  exit "$rc"
}

# The paper's losses, yaw +-45 deg, seed 1; the later stages use the default seed 0.
stage detector --stage detector --seed 1 --log-every 5 --epochs 1 --max-steps-per-epoch 150 --max-val-pairs 100 --checkpoint-every 25
stage descriptor --stage descriptor --seed 1 --log-every 5 --init "$RUNS/detector/best.pt" --epochs 1 --max-steps-per-epoch 150 \
  --max-val-pairs 100 --checkpoint-every 25
# The paper's matching loss had moved the descriptors' validation inlier ratio (nearest descriptor within 1 m of the
# truth) from 3% to 5% in 900 more steps; the contrastive loss learns faster.
stage descriptor_nce --stage descriptor --init "$RUNS/descriptor/best.pt" --descriptor-loss nce --lr 0.003 \
  --augment-yaw-deg 5 --epochs 5 --max-steps-per-epoch 100 --max-val-pairs 40 --checkpoint-every 100
stage full_a --stage full --init "$RUNS/descriptor_nce/last.pt" --descriptor-loss nce --full-matching-weight 1 \
  --lr 0.002 --augment-yaw-deg 5 --epochs 2 --max-steps-per-epoch 200 --max-val-pairs 60 --checkpoint-every 50
# lr 2e-3 oscillated (validation recall 0.78 at step 400, 0 at 600): continue from step 400 at 1e-3, with half the
# pairs reversed so that the list's direction cannot stand in for matching.
# The original run trained 3600 steps (18 epochs); its in-run validation took the first 60 pairs (one highway
# sequence; the validation now spreads its pairs over the list), so its model was chosen afterwards on
# both-direction validation pairs among copies of last.pt by scripts/select_checkpoint.sh: step 2150.
stage full --stage full --init "$RUNS/full_a/best.pt" --descriptor-loss nce --full-matching-weight 1 --lr 0.001 \
  --augment-yaw-deg 5 --augment-reverse --epochs 18 --max-steps-per-epoch 200 --max-val-pairs 60 \
  --checkpoint-every 50

echo "staged_training: done: $RUNS/full/best.pt (lowest validation loss) and $RUNS/full/last.pt"
