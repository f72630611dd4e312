#!/usr/bin/env bash
# The fine layers' view limit (experiments/view_limit/README.md): the network alone with the source keypoints the
# target would see above the top of its view left out of the fine layers' Kabsch steps (hdmnet.view_margin_deg),
# against the network as trained, for the shipped model and the rotation-loss candidate (runs/rot_loss/best.pt):
# every 4th simulated validation pair 10 frames apart of 06-07 and 14 (where the choice is made), then the real
# kitti00_50 pairs (reported). 3 fine passes, no flag, no verification. About 5 minutes on 2 cores.
#   experiments/view_limit/run.sh            # MARGINS="0 1 1.5 2" by default
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
DATA=${DATA:-$DATA_ROOT/sim_train}
RESULTS=${RESULTS:-runs/view_limit}
MARGINS=${MARGINS:-0 1 1.5 2}
MODELS=${MODELS:-models/hdmnet_kitti.pt runs/rot_loss/best.pt}
THREADS=${THREADS:-2}
need "$DATA/poses/14.txt" DATA
need "$SHARED_DATA/kitti00_50" SHARED_DATA
mkdir -p "$RESULTS"
[ -f "$RESULTS/pairs/14.txt" ] ||
  "$HDMNET" pairs --root "$DATA" --sequences 06,07,14 --gap 10 --out "$RESULTS/pairs" > /dev/null
raw=(--methods hdmnet --method-option hdmnet.min_confidence=0 --method-option hdmnet.verify=off
     --method-option hdmnet.fine_passes=3 --threads "$THREADS" --no-progress --overwrite)
{
  echo "The network alone (3 fine passes, no flag), with the fine layers' view limit at each margin below the top of"
  echo "the target's view (0: none, as trained); error by axis (scripts/error_axes.py: mean / RMS over the pairs"
  echo "each registers)."
  echo
  first=--header
  for set in validation real; do
    for model in $MODELS; do
      name=$(basename "$model" .pt)
      [ "$name" = best ] && name=$(basename "$(dirname "$model")")
      for m in $MARGINS; do
        dir=$RESULTS/${set}_${name}_m$m
        if [ "$set" = validation ]; then
          "$HDMNET" eval --dataset kitti --root "$DATA" --sequences 06-07,14 --gap 10 --shard 0/4 --model "$model" \
            "${raw[@]}" --method-option hdmnet.view_margin_deg="$m" --out "$dir" > /dev/null
          truth=$RESULTS/pairs
          label="simulated validation at 10 frames"
        else
          # kitti00_50 is the set reported; eval_real_kitti registers kitti00's pairs too.
          eval_real_kitti "$model" "$RESULTS/real_%s_${name}_m$m" "${raw[@]}" --method-option hdmnet.view_margin_deg="$m"
          dir=$RESULTS/real_kitti00_50_${name}_m$m
          truth=$SHARED_DATA/kitti00_50/pairs
          label="real kitti00_50"
        fi
        python3 scripts/error_axes.py $first --label "$label, $name, margin $m deg" "$dir" "$truth"
        first=
      done
    done
  done
} | tee "$RESULTS/comparison.md"
