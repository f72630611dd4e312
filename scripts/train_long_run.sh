#!/usr/bin/env bash
# The long training run (docs/training.md "The long run"): the small preset's widths at the paper's sampling
# (16384 points, 1024 / 512 / 256 keypoints; chosen by scripts/compare_model_sizes.sh), stage full, on simulated
# KITTI-like data (seed 101, sequences 00-05 and the rural 11-13; validation 06-07 and 14 in both directions), as
# two Gloo ranks on this
# machine with one LibTorch thread each (faster than one process with two threads: docs/training.md
# "Training throughput"), 2 pairs per rank and step.
# Resumable across working days: each invocation continues $RUN/last.pt for MAX_HOURS; the first one starts from
# $INIT. Commit $RUN/last.pt, train_log.jsonl and curves.png before a session ends.
# The run so far (docs/training.md "The long run"): runs/long (session 3, 1100 steps, detector frozen as in the spec),
# then scripts/compare_detector_training.sh (0.55 h; the arm whose detector learns won), then runs/long_b from that
# arm's checkpoint with --train-detector: the live run (session 4: to step 3044; its step 2000 is the shipped model).
# INIT is read only when $RUN/last.pt is absent (the detector arm's checkpoint is no longer in the repository).
# From session 9 the training pairs are every spacing from MIN_GAP to 10 frames (--min-gap; validation stays at 10):
# pairs always 10 frames apart taught the network their motion as a prior, and it missed consecutive real frames.
# MIN_GAP=0 trains on spacing 10 alone, as sessions 3-8 did.
# From session 10 half of the training pairs are 10 frames apart (GAP_SHARE; session 9's uniform mix gave spacing 10
# a tenth of the pairs, and the 10-frame validation pairs got worse), and the validation covers spacings 1-9 too
# (VAL_MIN_GAP; best.pt is chosen on both validations, weighted as the training pairs are).
# From session 12 the data has rural scenes too (sequences 11-14, seed 101, --scene rural; 11-13 train, 14 validates):
# 00-07 drew no rural scene, and all 26 misses of the shipped model on the simulated test split were in its rural
# sequence 10 (docs/training.md, session 12). A changed validation set chooses best.pt afresh.
set -euo pipefail
cd "$(dirname "$0")/.."
HDMNET=${HDMNET:-build/bin/hdmnet}
DATA=${DATA:-../data/sim_train}
RUN=${RUN:-runs/long_b}
INIT=${INIT:-runs/detector_ab/learns/last.pt}
MAX_HOURS=${MAX_HOURS:-1}
MIN_GAP=${MIN_GAP:-1}
GAP_SHARE=${GAP_SHARE:-0.5}
VAL_MIN_GAP=${VAL_MIN_GAP:-1}
TRAIN_SEQUENCES=${TRAIN_SEQUENCES:-00-05,11-13}
VAL_SEQUENCES=${VAL_SEQUENCES:-06-07,14}
PORT=${PORT:-29541}
EXTRA=${EXTRA:-}  # more flags for this invocation, e.g. EXTRA=--choose-best-afresh
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}

[ -f "$DATA/poses/07.txt" ] || "$HDMNET" simulate --out "$DATA" --sequences 00-07 --frames 250 --seed 101 --threads 2
[ -f "$DATA/poses/14.txt" ] ||
  "$HDMNET" simulate --out "$DATA" --sequences 11-14 --frames 250 --seed 101 --scene rural --overwrite --threads 2
args=(train --stage full --root "$DATA" --train-sequences "$TRAIN_SEQUENCES" --val-sequences "$VAL_SEQUENCES"
      --gap 10 --batch-size 2 --lr 0.0005 --lr-step-epochs 50 --descriptor-loss nce --full-matching-weight 1
      --augment-yaw-deg 20 --augment-reverse --train-detector --epochs 1000 --max-steps-per-epoch 200 --max-val-pairs 40 --val-both-directions
      --checkpoint-every 50 --log-every 10 --threads 1 --loader-threads 1 --max-hours "$MAX_HOURS" --out "$RUN")
[ "$MIN_GAP" -gt 0 ] && args+=(--min-gap "$MIN_GAP" --gap-share "$GAP_SHARE")
[ "$VAL_MIN_GAP" -gt 0 ] && args+=(--val-min-gap "$VAL_MIN_GAP")
if [ -f "$RUN/last.pt" ]; then
  args+=(--resume)
else
  args+=(--init "$INIT" --num-points 16384 --keypoints 1024,512,256)
fi
read -ra extra <<< "$EXTRA"  # split into flags on purpose (--choose-best-afresh needs a run to resume)
args+=("${extra[@]}")
exec scripts/two_ranks.sh "$RUN" "$PORT" "$HDMNET" "${args[@]}"
