#!/usr/bin/env bash
# The validity flag (README "Knowing when a registration failed"): calibrate the shipped model's confidence threshold
# on its simulated validation pairs (seed 101, sequences 06-07: the shipped model trained on 00-05), store it in the
# model, then score the flag (precision and recall for failures) on data the threshold never saw: the simulated test
# split (seed 7, 08-10) and the real KITTI pairs of ../shared (kitti00 pairs_refined, kitti00_50 pairs).
# Writes $OUT/{calibration,sim0810,kitti00,kitti00_50}/ (summary.json: methods.hdmnet.validity_flag).
set -euo pipefail
cd "$(dirname "$0")/.."
HDMNET=${HDMNET:-build/bin/hdmnet}
MODEL=${MODEL:-models/hdmnet_kitti.pt}
VAL=${VAL:-../data/sim_train}
SIM=${SIM:-../data/sim0810}
OUT=${OUT:-runs/validity}
THREADS=${THREADS:-2}
SHARED=${SHARED:-../shared/data}

[ -f "$VAL/poses/07.txt" ] || "$HDMNET" simulate --out "$VAL" --sequences 00-07 --frames 250 --seed 101 --threads 2
[ -f "$SIM/poses/10.txt" ] || "$HDMNET" simulate --out "$SIM" --sequences 08-10 --frames 180 --threads 2
"$HDMNET" calibrate --model "$MODEL" --root "$VAL" --sequences 06-07 --out "$OUT/calibration" --write-model "$MODEL" \
  --threads "$THREADS"
"$HDMNET" eval --dataset kitti --root "$SIM" --sequences 08-10 --methods hdmnet --model "$MODEL" \
  --out "$OUT/sim0810" --threads "$THREADS" --title "Simulated 08-10, seed 7"
if [ -d "$SHARED/kitti00" ]; then
  "$HDMNET" eval --dataset kitti --root "$SHARED/kitti00" --pairs-dir "$SHARED/kitti00/pairs_refined" --sequences 00 \
    --methods hdmnet --model "$MODEL" --out "$OUT/kitti00" --threads "$THREADS" --title "Real KITTI 00 (pairs_refined)"
  "$HDMNET" eval --dataset kitti --root "$SHARED/kitti00_50" --pairs-dir "$SHARED/kitti00_50/pairs" --sequences 00 \
    --methods hdmnet --model "$MODEL" --out "$OUT/kitti00_50" --threads "$THREADS" --title "Real KITTI 00, frames 0-50"
fi
for d in "$OUT"/sim0810 "$OUT"/kitti00 "$OUT"/kitti00_50; do
  [ -f "$d/summary.json" ] || continue
  python3 -c "
import json, sys
m = json.load(open('$d/summary.json'))['methods']['hdmnet']
f = m['validity_flag']
print(f\"{'$d'}: recall {m['recall']:.3f} of {m['pairs']} pairs; flag: {f['declined']} declined of {f['estimates']} estimates, \"
      f\"{f['declined_failures']} of {f['failures']} failures; precision {f['precision']}, recall {f['recall']}\")"
done
