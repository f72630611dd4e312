#!/usr/bin/env bash
# Measures a model (by default the shipped one, models/hdmnet_kitti.pt) the way the README's results are measured:
# HDMNet, HDMNet + ICP and the classical baselines on the real KITTI 00 pairs, and on the simulated test split
# (sequences 08-10 of seed 7, never trained on: the training data is seed 101).
#   (a) real KITTI 00 pairs_refined (10 pairs) and kitti00_50 (41 pairs i -> i+10), every method;
#   (b) simulated 08-10, all 510 pairs: HDMNet, HDMNet + ICP, identity;
#   (c) simulated 08-10, every 8th pair (--shard 0/8): every method in one run, for time ratios on one machine state.
# The classical baselines on all 510 simulated pairs: docs/guide/evaluating.md (about an hour of RANSAC on 2 cores).
# Without the real scans (KITTI, default $SHARED_DATA/kitti00 and ${KITTI}_50) it measures the simulated split only.
# Usage: [MODEL=M.pt] [OUT=runs/eval] scripts/evaluate_model.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
OUT=${OUT:-runs/eval}
SIM=${SIM:-$DATA_ROOT/sim0810}
MODEL=${MODEL:-models/hdmnet_kitti.pt}
KITTI=${KITTI:-$SHARED_DATA/kitti00}
all=hdmnet,hdmnet_icp,identity,icp_p2p,icp_p2pl,fgr,ransac

need "$MODEL" MODEL
[ -f "$SIM/poses/10.txt" ] || "$HDMNET" simulate --out "$SIM" --sequences 08-10 --frames 180 --threads 2
if [ -d "$KITTI" ]; then
  hdmnet_eval --dataset kitti --root "$KITTI" --pairs-dir "$KITTI/pairs_refined" --sequences 00 --methods "$all" \
    --model "$MODEL" --out "${OUT}/kitti00" --threads 2 --title "Real KITTI 00 (pairs_refined)"
  hdmnet_eval --dataset kitti --root "${KITTI}_50" --pairs-dir "${KITTI}_50/pairs" --sequences 00 --methods "$all" \
    --model "$MODEL" --out "${OUT}/kitti00_50" --threads 2 --title "Real KITTI 00, frames 0-50 (i -> i+10)"
else
  echo "$HDMNET_SCRIPT: $KITTI not found (set SHARED_DATA or KITTI): skipping the real pairs"
fi
hdmnet_eval --dataset kitti --root "$SIM" --sequences 08-10 --methods hdmnet,hdmnet_icp,identity --model "$MODEL" \
  --out "${OUT}/sim0810" --threads 2 --title "Simulated 08-10, seed 7 (510 pairs)"
hdmnet_eval --dataset kitti --root "$SIM" --sequences 08-10 --methods "$all" --model "$MODEL" --shard 0/8 \
  --out "${OUT}/sim0810_shard0of8" --threads 2 --title "Simulated 08-10, every 8th pair"
