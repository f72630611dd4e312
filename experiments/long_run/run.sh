#!/usr/bin/env bash
# The long training run (experiments/long_run/README.md); the shipped model, models/hdmnet_kitti.pt, is its step
# 10000. The small preset's widths at the paper's sampling (16384 points, 1024 / 512 / 256 keypoints; chosen by
# experiments/model_sizes), stage full with the detector learning (experiments/detector_training), on simulated
# KITTI-like data (seed 101: sequences 00-05 and the rural 11-13 train, 06-07 and the rural 14 validate, in both
# directions), as two Gloo ranks on one machine with one LibTorch thread each (faster than one process with two
# threads: docs/guide/training.md), 2 pairs per rank and step.
# Training pairs are every spacing from MIN_GAP to 10 frames (--min-gap; MIN_GAP=0 trains on spacing 10 alone), and
# GAP_SHARE of them are 10 frames apart: pairs always 10 frames apart teach the network their motion as a prior, so
# that it misses consecutive frames, while an even mix of spacings leaves too few of the 10-frame pairs the benchmark
# measures. The validation covers spacings VAL_MIN_GAP to 9 as well as 10, and best.pt is chosen on both, weighted
# as the training pairs are. The rural sequences are there because 00-07 hold no rural scene, and the misses on the
# simulated test split were in its rural sequence. When a resumed run validates on other pairs than before, best.pt
# is chosen afresh (EXTRA=--choose-best-afresh forces it).
# Resumable: each invocation continues $RUN/last.pt for MAX_HOURS hours (Ctrl-C or SIGTERM stops it at a checkpoint);
# INIT is read only when $RUN/last.pt is absent.
#   MAX_HOURS=2 experiments/long_run/run.sh
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
DATA=${DATA:-$DATA_ROOT/sim_train}
RUN=${RUN:-runs/long_b}
INIT=${INIT:-runs/detector_ab/learns/last.pt}
MAX_HOURS=${MAX_HOURS:-1}
MIN_GAP=${MIN_GAP:-1}
GAP_SHARE=${GAP_SHARE:-0.5}
VAL_MIN_GAP=${VAL_MIN_GAP:-1}
TRAIN_SEQUENCES=${TRAIN_SEQUENCES:-00-05,11-13}
VAL_SEQUENCES=${VAL_SEQUENCES:-06-07,14}
LR=${LR:-0.0005}  # halved every 10,000 steps from the run's first step
PORT=${PORT:-29541}
EXTRA=${EXTRA:-}  # more flags for this invocation, e.g. EXTRA=--choose-best-afresh
FINE_LAYERS_ONLY=${FINE_LAYERS_ONLY:-0}  # 1: the fine layers alone learn (--fine-layers-only; the detector stays)

[ -f "$DATA/poses/07.txt" ] || "$HDMNET" simulate --out "$DATA" --sequences 00-07 --frames 250 --seed 101 --threads 2
[ -f "$DATA/poses/14.txt" ] ||
  "$HDMNET" simulate --out "$DATA" --sequences 11-14 --frames 250 --seed 101 --scene rural --overwrite --threads 2
args=(train --stage full --root "$DATA" --train-sequences "$TRAIN_SEQUENCES" --val-sequences "$VAL_SEQUENCES"
      --gap 10 --batch-size 2 --lr "$LR" --lr-step-epochs 50 --descriptor-loss nce --full-matching-weight 1
      --augment-yaw-deg 20 --augment-reverse --epochs 1000 --max-steps-per-epoch 200 --max-val-pairs 40 --val-both-directions
      --checkpoint-every 50 --log-every 10 --threads 1 --loader-threads 1 --max-hours "$MAX_HOURS" --out "$RUN")
if [ "$FINE_LAYERS_ONLY" = 1 ]; then args+=(--fine-layers-only); else args+=(--train-detector); fi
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
