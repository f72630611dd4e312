#!/usr/bin/env bash
# The validity flag (docs/guide/registering.md): calibrates a model's confidence threshold (by default the shipped
# model's) on its simulated validation pairs (seed 101, sequences VAL_SEQUENCES: 06-07 and the rural 14; the long run
# trains on 00-05 and 11-13), at every spacing from MIN_GAP to 10 frames (default 0: the 720 pairs at 10 frames
# alone; 1 gives about 7,300), stores it in the model, then scores the threshold alone (verify=off) for failures
# (precision and recall) on data it never saw: the simulated test split (seed 7, 08-10) and, when SHARED_DATA holds
# them, the real KITTI pairs (kitti00 pairs_refined, kitti00_50 pairs).
# Why 10 frames alone: the confidence falls with the spacing, so a threshold calibrated on every spacing spends its
# budget of declined successes (5%) where the confidence is lowest. For step 10000 with 3 fine passes it declined
# 4.8% of the successes over every spacing, but 62 of the 474 (13%) of 06-07 at 10 frames, 26% on the highway 06.
# Calibrated at the widest spacing, the threshold declines fewer at the shorter ones.
# Writes OUT/{calibration,sim0810,kitti00,kitti00_50}/ (summary.json: methods.hdmnet.validity_flag).
# FINE_PASSES=N calibrates with N passes of the fine layers and stores them with the model (default: the model's own).
# Usage: [MODEL=M.pt] [OUT=runs/validity] [FINE_PASSES=N] scripts/calibrate_validity.sh
#   (MODEL is rewritten with its threshold)
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
MODEL=${MODEL:-models/hdmnet_kitti.pt}
VAL=${VAL:-$DATA_ROOT/sim_train}
SIM=${SIM:-$DATA_ROOT/sim0810}
OUT=${OUT:-runs/validity}
THREADS=${THREADS:-2}
VAL_SEQUENCES=${VAL_SEQUENCES:-06-07,14}
MIN_GAP=${MIN_GAP:-0}

need "$MODEL" MODEL
[ -f "$VAL/poses/07.txt" ] || "$HDMNET" simulate --out "$VAL" --sequences 00-07 --frames 250 --seed 101 --threads 2
[ -f "$VAL/poses/14.txt" ] ||
  "$HDMNET" simulate --out "$VAL" --sequences 11-14 --frames 250 --seed 101 --scene rural --overwrite --threads 2
flags=()
[ "$MIN_GAP" -gt 0 ] && flags=(--min-gap "$MIN_GAP")
[ -n "${FINE_PASSES:-}" ] && flags+=(--fine-passes "$FINE_PASSES")
[ -f "$SIM/poses/10.txt" ] || "$HDMNET" simulate --out "$SIM" --sequences 08-10 --frames 180 --threads 2
"$HDMNET" calibrate --model "$MODEL" --root "$VAL" --sequences "$VAL_SEQUENCES" ${flags[@]+"${flags[@]}"} --out "${OUT}/calibration" \
  --write-model "$MODEL" --threads "$THREADS"
hdmnet_eval --dataset kitti --root "$SIM" --sequences 08-10 --methods hdmnet --model "$MODEL" --method-option hdmnet.verify=off \
  --out "${OUT}/sim0810" --threads "$THREADS" --title "Simulated 08-10, seed 7"
if [ -d "$SHARED_DATA/kitti00" ]; then
  hdmnet_eval --dataset kitti --root "$SHARED_DATA/kitti00" --pairs-dir "$SHARED_DATA/kitti00/pairs_refined" \
    --sequences 00 --methods hdmnet --model "$MODEL" --method-option hdmnet.verify=off --out "${OUT}/kitti00" --threads "$THREADS" \
    --title "Real KITTI 00 (pairs_refined)"
  hdmnet_eval --dataset kitti --root "$SHARED_DATA/kitti00_50" --pairs-dir "$SHARED_DATA/kitti00_50/pairs" \
    --sequences 00 --methods hdmnet --model "$MODEL" --method-option hdmnet.verify=off --out "${OUT}/kitti00_50" --threads "$THREADS" \
    --title "Real KITTI 00, frames 0-50"
fi
for d in "${OUT}"/sim0810 "${OUT}"/kitti00 "${OUT}"/kitti00_50; do
  [ -f "$d/summary.json" ] || continue
  python3 -c "
import json, sys
m = json.load(open('$d/summary.json'))['methods']['hdmnet']
f = m['validity_flag']
print(f\"{'$d'}: recall {m['recall']:.3f} of {m['pairs']} pairs; flag: {f['declined']} declined of {f['estimates']} estimates, \"
      f\"{f['declined_failures']} of {f['failures']} failures; precision {f['precision']}, recall {f['recall']}\")"
done
