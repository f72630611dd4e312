#!/usr/bin/env bash
# The nuScenes model of Table 1 (docs/paper_tables.md, experiments/nuscenes_model/README.md): HDMNet for 32-beam
# scans, trained on simulated HDL-32E scans in the nuScenes layout (seed 101, scenes 00-05; validation: scenes 06-07
# of their own root, in both directions) with the paper's nuScenes settings: 8192 points, alpha = 2.1, pairs
# (k, k+2) of key frames. It starts from the shipped KITTI model (same widths; the paper trains each dataset from
# scratch, which 2 CPU cores cannot afford) and trains in KITTI's axes (--sensor-mounting nuscenes turns LIDAR_TOP's
# x-right / y-forward scans), so it registers nuScenes scans with the mounting `hdmnet eval --dataset nuscenes` sets.
# Two Gloo ranks with one LibTorch thread each, as the long run. Resumable: each invocation continues $RUN/last.pt for
# MAX_HOURS.
# HREGNET=1 trains Table 1's HRegNet row the same way (same start, data and budget, HRegNet's coarse layer, which
# starts fresh: `train --hregnet` on top of --init keeps every other weight), in runs/nuscenes_hregnet.
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
DATA=${DATA:-$DATA_ROOT/sim_nus_train}
VAL=${VAL:-$DATA_ROOT/sim_nus_val}
HREGNET=${HREGNET:-0}
if [ "$HREGNET" = 1 ]; then RUN=${RUN:-runs/nuscenes_hregnet}; else RUN=${RUN:-runs/nuscenes}; fi
INIT=${INIT:-models/hdmnet_kitti.pt}
MAX_HOURS=${MAX_HOURS:-0.4}
MAX_STEPS=${MAX_STEPS:-0}  # 0 = no limit; Table 1's HRegNet row: 424, the steps runs/nuscenes trained
PORT=${PORT:-29543}

[ -f "$DATA/v1.0-sim/sample.json" ] ||
  "$HDMNET" simulate --layout nuscenes --out "$DATA" --sequences 00-05 --frames 200 --seed 101 --threads 2
[ -f "$VAL/v1.0-sim/sample.json" ] ||
  "$HDMNET" simulate --layout nuscenes --out "$VAL" --sequences 06-07 --frames 40 --seed 101 --threads 2
args=(train --dataset nuscenes --nuscenes-version v1.0-sim --root "$DATA" --val-root "$VAL" --sensor-mounting nuscenes
      --stage full --gap 2 --alpha 2.1 --batch-size 2 --lr 0.0005 --descriptor-loss nce --full-matching-weight 1
      --augment-yaw-deg 20 --augment-reverse --train-detector --epochs 1000 --max-steps-per-epoch 100
      --max-val-pairs 40 --val-both-directions --checkpoint-every 50 --log-every 10 --threads 1 --loader-threads 1
      --max-hours "$MAX_HOURS" --max-steps "$MAX_STEPS" --out "$RUN")
[ "$HREGNET" = 1 ] && args+=(--hregnet)
if [ -f "$RUN/last.pt" ]; then args+=(--resume); else args+=(--init "$INIT" --num-points 8192); fi
exec scripts/two_ranks.sh "$RUN" "$PORT" "$HDMNET" "${args[@]}"
