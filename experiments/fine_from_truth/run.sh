#!/usr/bin/env bash
# Where the fine layers settle by themselves (experiments/fine_from_truth/README.md): each pair registered twice with
# `hdmnet visualize --gt`, once as usual and once with the fine layers started at the ground truth
# (--fine-from-gt), on the 41 real kitti00_50 pairs and on every 6th 10-frame pair of the simulated residential
# drive 07 and town drive 19 (the training data's validation drives). Each layer's estimate (layers.txt) goes into
# RESULTS/<set>_<start>/pairs.csv and its correspondences into RESULTS/<set>_<start>/<pair>/matches.csv; then
# scripts/error_axes.py splits every layer's error by axis (RESULTS/axes.md) and scripts/match_residuals.py finds
# which residuals of layer 1's correspondences make its rotation error (RESULTS/residuals.md). Reported only: nothing
# is chosen here. Stages (STAGES, default all): visualize (about 20 minutes on 2 cores), checks (`hdmnet eval`: the
# pitch against the spacing, other keypoint counts; about 5 minutes), report (the tables).
#   MODEL=runs/town/best.pt RESULTS=runs/fine_from_truth/town experiments/fine_from_truth/run.sh
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
MODEL=${MODEL:-models/hdmnet_kitti.pt}
RESULTS=${RESULTS:-runs/fine_from_truth/shipped}
DATA=${DATA:-$DATA_ROOT/sim_train}
PASSES=${PASSES:-1}  # fine passes: 1 as trained
THREADS=${THREADS:-2}
STAGES=${STAGES:-visualize checks report}
stage() { [[ " $STAGES " == *" $1 "* ]]; }
need "$SHARED_DATA/kitti00_50" SHARED_DATA
need "$MODEL" MODEL
need "$DATA/poses/19.txt" DATA
mkdir -p "$RESULTS/pairs/sim"
"$HDMNET" pairs --root "$DATA" --sequences 07,19 --gap 10 --out "$RESULTS/pairs/all" > /dev/null
for f in "$RESULTS"/pairs/all/*.txt; do awk 'NR % 6 == 1' "$f" > "$RESULTS/pairs/sim/$(basename "$f")"; done
rm -r "$RESULTS/pairs/all"

# run SET ROOT PAIRS_DIR: both starts of every pair of PAIRS_DIR into RESULTS/SET_{coarse,truth}.
run() {
  local set=$1 root=$2 pairs=$3 start list seq src dst rest id dir flag
  for start in coarse truth; do
    dir=$RESULTS/${set}_$start
    mkdir -p "$dir"
    echo "id,method,T_target_source" > "$dir/pairs.csv"
    flag=()
    [ "$start" = truth ] && flag=(--fine-from-gt)
    for list in "$pairs"/*.txt; do
      seq=$(basename "$list" .txt)
      while read -r src dst rest; do
        [ -n "$src" ] || continue
        src=$(printf %06d "$((10#$src))") dst=$(printf %06d "$((10#$dst))")
        id=$seq/$src-$dst
        echo "$rest" > "$dir/gt.txt"
        "$HDMNET" visualize "$root/sequences/$seq/velodyne/$src.bin" "$root/sequences/$seq/velodyne/$dst.bin" \
          --gt "$dir/gt.txt" --model "$MODEL" --fine-passes "$PASSES" --threads "$THREADS" "${flag[@]}" \
          --out "$dir/${seq}_$src-$dst" > /dev/null
        awk -v id="$id" '{ printf "%s,layer%d,", id, NR; for (i = 1; i <= 12; ++i) printf "%s%s", $i, (i < 12 ? " " : "\n") }' \
          "$dir/${seq}_$src-$dst/layers.txt" >> "$dir/pairs.csv"
      done < "$list"
    done
    rm -f "$dir/gt.txt"
  done
}
if stage visualize; then
  run real "$SHARED_DATA/kitti00_50" "$SHARED_DATA/kitti00_50/pairs"
  run sim "$DATA" "$RESULTS/pairs/sim"
fi

{
  echo "$MODEL, $PASSES fine pass(es): each layer's error over the pairs it registered (2 m, 5°), split by axis of the"
  echo "source frame: mean / RMS. Real: kitti00_50 (SemanticKITTI poses); simulated: drives 07 (residential) and 19"
  echo "(town), every 6th pair 10 frames apart. Started at: the coarse estimate (as the network runs) or the truth."
  echo
  first=--header
  for set in real sim; do
    truth=$SHARED_DATA/kitti00_50/pairs
    [ "$set" = sim ] && truth=$RESULTS/pairs/sim
    for start in coarse truth; do
      for layer in 3 2 1; do
        [ "$start" = truth ] && [ "$layer" = 3 ] && continue  # the coarse layer is the same in both
        python3 scripts/error_axes.py $first --method layer$layer --label "$set, from the $start, layer $layer" \
          "$RESULTS/${set}_$start" "$truth"
        first=
      done
    done
  done
  for seq in 07 19; do
    for start in coarse truth; do
      python3 scripts/error_axes.py --method layer1 --sequences $seq --label "sim $seq, from the $start, layer 1" \
        "$RESULTS/sim_$start" "$RESULTS/pairs/sim"
    done
  done
} | tee "$RESULTS/axes.md"
# Two checks by `hdmnet eval` (the network alone, one pass, every 4th pair of 07 and 19): the pitch bias against the
# spacing (1-10 frames), and layer 1 with more keypoints than it was trained with (the same weights).
raw=(--dataset kitti --root "$DATA" --sequences 07,19 --gap 10 --shard 0/4 --model "$MODEL" --methods hdmnet
     --method-option hdmnet.min_confidence=0 --method-option hdmnet.verify=off --method-option hdmnet.fine_passes="$PASSES"
     --threads "$THREADS" --no-progress)
if stage checks; then
  "$HDMNET" eval "${raw[@]}" --min-gap 1 --out "$RESULTS/spacings" > /dev/null
  for kp in 1024/512/256 2048/512/256 4096/1024/256; do
    "$HDMNET" eval "${raw[@]}" --method-option hdmnet.keypoints=$kp --out "$RESULTS/keypoints_${kp//\//_}" > /dev/null
  done
fi
[ -f "$RESULTS/spacings/pairs.csv" ] && for gap in 1 2 3 4 5 6 7 8 9 10; do
  [ -f "$RESULTS/pairs/gap$gap/19.txt" ] ||
    "$HDMNET" pairs --root "$DATA" --sequences 07,19 --gap $gap --out "$RESULTS/pairs/gap$gap" > /dev/null
done
[ -f "$RESULTS/spacings/pairs.csv" ] && {
  echo "$MODEL, $PASSES fine pass(es), the network alone: every 4th pair of 07 and 19, by spacing (frames) and, at 10"
  echo "frames, with other keypoint counts (layers 1/2/3) than the 1024/512/256 it was trained with."
  echo
  first=--header
  for gap in 1 2 4 6 8 10; do
    python3 scripts/error_axes.py $first --gap $gap --label "$gap frames apart" "$RESULTS/spacings" "$RESULTS"/pairs/gap*
    first=
  done
  for kp in 1024/512/256 2048/512/256 4096/1024/256; do
    python3 scripts/error_axes.py --label "10 frames apart, keypoints $kp" "$RESULTS/keypoints_${kp//\//_}" \
      "$RESULTS/pairs/gap10"
  done
} | tee "$RESULTS/checks.md"
# What the layer-1 correspondences' residuals make of the estimate, with the fine layers started at the truth.
{
  echo "$MODEL, $PASSES fine pass(es), fine layers started at the truth: layer 1's weighted Kabsch from its"
  echo "correspondences as made and with parts of their residuals against the truth removed (scripts/match_residuals.py)."
  echo
  python3 scripts/match_residuals.py --header --label "real kitti00_50" "$SHARED_DATA/kitti00_50/pairs" \
    "$RESULTS"/real_truth/*_*/
  python3 scripts/match_residuals.py --label "simulated 07 (residential)" "$RESULTS/pairs/sim" "$RESULTS"/sim_truth/07_*/
  python3 scripts/match_residuals.py --label "simulated 19 (town)" "$RESULTS/pairs/sim" "$RESULTS"/sim_truth/19_*/
} | tee "$RESULTS/residuals.md"
