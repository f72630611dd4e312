#!/usr/bin/env bash
# Where HDMNet's error comes from, on real KITTI pairs (experiments/layer_diagnosis/README.md; the paper's Fig. 5):
# for each pair, `hdmnet visualize --gt` gives each layer's RTE / RRE (layer 3 = coarse, 1 = the result), the
# keypoint repeatability per layer (a target keypoint within 1 m of each source keypoint moved by the ground truth)
# and how many of the 5 most confident coarse correspondences lie within 1 m of the truth. Prints the means over the
# pairs (RTE / RRE over the pairs that layer registered within 2 m / 5 deg) and writes per-pair rows to
# OUT/layers.csv.
# Usage: MODEL=models/hdmnet_kitti.pt OUT=runs/diagnose experiments/layer_diagnosis/run.sh [ROOT PAIRS_DIR]...
#   default: $SHARED_DATA/kitti00_50 (pairs) and $SHARED_DATA/kitti00 (pairs_refined)
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
MODEL=${MODEL:-models/hdmnet_kitti.pt}
OUT=${OUT:-runs/diagnose}
THREADS=${THREADS:-2}
if [ $# -eq 0 ]; then
  need "$SHARED_DATA/kitti00_50" SHARED_DATA
  set -- "$SHARED_DATA/kitti00_50" "$SHARED_DATA/kitti00_50/pairs" \
    "$SHARED_DATA/kitti00" "$SHARED_DATA/kitti00/pairs_refined"
fi
mkdir -p "${OUT}/pictures"
csv="${OUT}/layers.csv"
echo "pair,layer,rte_m,rre_deg,repeatability,coarse_top5_inliers" > "$csv"
while [ $# -ge 2 ]; do
  root=$1 pairs=$2
  shift 2
  if [ ! -d "$pairs" ]; then echo "$HDMNET_SCRIPT: $pairs not found: skipped"; continue; fi
  for list in "$pairs"/*.txt; do
    seq=$(basename "$list" .txt)
    while read -r src dst rest; do
      [ -n "$src" ] || continue
      src=$(printf %06d "$((10#$src))") dst=$(printf %06d "$((10#$dst))")
      id="$(basename "$root")/$seq/$src-$dst"
      echo "$rest" > "${OUT}/gt.txt"
      log=$("$HDMNET" visualize "$root/sequences/$seq/velodyne/$src.bin" \
        "$root/sequences/$seq/velodyne/$dst.bin" --gt "${OUT}/gt.txt" --model "$MODEL" \
        --threads "$THREADS" --out "${OUT}/pictures/$(basename "$root")_${seq}_$src-$dst" 2>&1)
      top=$(sed -n 's/^  coarse: \([0-9]*\) of the .*/\1/p' <<< "$log")
      sed -n 's/^  layer \([123]\): RTE \([0-9.]*\) m, RRE \([0-9.]*\) deg, keypoint repeatability (1 m) \([0-9.]*\)%/\1 \2 \3 \4/p' \
        <<< "$log" | while read -r l rte rre rep; do echo "$id,$l,$rte,$rre,$rep,$top" >> "$csv"; done
    done < "$list"
  done
done
rm -f "${OUT}/gt.txt"
python3 scripts/layer_summary.py "$csv"
