#!/usr/bin/env bash
# Real against simulated pairs of the same spacing, layer by layer (experiments/sim_to_real/README.md): the layer
# diagnosis (experiments/layer_diagnosis/run.sh, `hdmnet visualize --gt`) of one model on the 41 real kitti00_50
# pairs (10 frames apart) and on every 12th 10-frame pair of the simulated validation sequences 06 (highway), 07
# (residential) and 14 (rural), from an exact scanner (the training data, seed 101) and from the same drives scanned
# with the unit's calibration error (docs/design/realism.md). RESULTS/summary.md: each layer's recall, RTE and RRE per
# set and sequence. Reported only: nothing is chosen on these pairs.
# Usage: MODEL=runs/long_b/best.pt RESULTS=runs/sim_to_real/long_b experiments/sim_to_real/run.sh
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
MODEL=${MODEL:-models/hdmnet_kitti.pt}
RESULTS=${RESULTS:-runs/sim_to_real/shipped}
EXACT=${EXACT:-$DATA_ROOT/sim_train}
CALIBRATED=${CALIBRATED:-$DATA_ROOT/sim_train_cal}
CALIBRATION_ERROR=(--beam-azimuth-error 0.4 --beam-range-error 0.027)
need "$SHARED_DATA/kitti00_50" SHARED_DATA
need "$MODEL" MODEL
[ -f "$EXACT/poses/14.txt" ] || { "$HDMNET" simulate --out "$EXACT" --sequences 00-07 --frames 250 --seed 101 --threads 2 &&
  "$HDMNET" simulate --out "$EXACT" --sequences 11-14 --frames 250 --seed 101 --scene rural --overwrite --threads 2; }
[ -f "$CALIBRATED/poses/14.txt" ] || {
  "$HDMNET" simulate --out "$CALIBRATED" --sequences 00-07 --frames 250 --seed 101 --threads 2 "${CALIBRATION_ERROR[@]}" &&
    "$HDMNET" simulate --out "$CALIBRATED" --sequences 11-14 --frames 250 --seed 101 --scene rural --overwrite \
      --threads 2 "${CALIBRATION_ERROR[@]}"; }
mkdir -p "$RESULTS"
# The simulated pairs: every 12th of each sequence's pairs 10 frames apart (the same drives in both data sets).
for data in "$EXACT" "$CALIBRATED"; do
  lists="$RESULTS/pairs/$(basename "$data")"
  "$HDMNET" pairs --root "$data" --sequences 06,07,14 --gap 10 --out "$lists/all" > /dev/null
  for f in "$lists"/all/*.txt; do awk 'NR % 12 == 1' "$f" > "$lists/$(basename "$f")"; done
  rm -r "$lists/all"
done
MODEL=$MODEL OUT=$RESULTS/real experiments/layer_diagnosis/run.sh "$SHARED_DATA/kitti00_50" "$SHARED_DATA/kitti00_50/pairs"
MODEL=$MODEL OUT=$RESULTS/exact experiments/layer_diagnosis/run.sh "$EXACT" "$RESULTS/pairs/$(basename "$EXACT")"
MODEL=$MODEL OUT=$RESULTS/calibrated experiments/layer_diagnosis/run.sh "$CALIBRATED" "$RESULTS/pairs/$(basename "$CALIBRATED")"
python3 scripts/layer_summary.py --by-sequence --model "$MODEL" "real kitti00_50=$RESULTS/real/layers.csv" \
  "simulated, exact scanner=$RESULTS/exact/layers.csv" "simulated, calibration error=$RESULTS/calibrated/layers.csv" |
  tee "$RESULTS/summary.md"
