#!/usr/bin/env bash
# Table 2 (docs/paper_tables.md, experiments/ablations/README.md): evaluates each run of experiments/ablations/train.sh
# (its best.pt: the lowest loss on the simulated validation pairs) as `hdmnet` on the simulated test split (seed 7,
# sequences 08-10, never trained on) and on the real KITTI pairs of SHARED_DATA, at the runs' 4096 points, declining
# nothing (the variants are not calibrated); then puts the variants side by side with `hdmnet eval-compare`
# (table.md, recall curves), one folder per data set under $RUNS/table2. Without SHARED_DATA's KITTI scans it
# evaluates the simulated split only. Resumable (hdmnet eval resumes its own runs).
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
RUNS=${RUNS:-runs/ablations}
SIM=${SIM:-$DATA_ROOT/sim0810}
THREADS=${THREADS:-2}
VARIANTS=${VARIANTS:-"full_seed0 full_seed1 no_std no_fs no_dm_std_fs no_mask single_matching hregnet"}
declare -A label=([full_seed0]="HDMNet (full), seed 0" [full_seed1]="HDMNet (full), seed 1" [no_std]="w/o STD"
                  [no_fs]="w/o f_s" [no_dm_std_fs]="w/o {DM, STD, f_s}" [no_mask]="w/o mask"
                  [single_matching]="HDMNet* (single soft matching)" [hregnet]="HRegNet (coarse layer)")

[ -f "$SIM/poses/10.txt" ] || "$HDMNET" simulate --out "$SIM" --sequences 08-10 --frames 180 --threads 2
sets=(sim0810)
if [ -d "$SHARED_DATA/kitti00_50" ]; then
  sets+=(kitti00_50 kitti00)
else
  echo "$HDMNET_SCRIPT: $SHARED_DATA/kitti00_50 not found (set SHARED_DATA): simulated split only"
fi
for set in "${sets[@]}"; do
  case $set in
    sim0810) data=(--root "$SIM" --sequences 08-10); title="Simulated 08-10, seed 7" ;;
    kitti00_50) data=(--root "$SHARED_DATA/kitti00_50" --pairs-dir "$SHARED_DATA/kitti00_50/pairs" --sequences 00)
                title="Real KITTI 00, frames 0-50 (i -> i+10)" ;;
    kitti00) data=(--root "$SHARED_DATA/kitti00" --pairs-dir "$SHARED_DATA/kitti00/pairs_refined" --sequences 00)
             title="Real KITTI 00 (pairs_refined)" ;;
  esac
  compared=()
  for v in $VARIANTS; do
    "$HDMNET" eval --dataset kitti "${data[@]}" --methods hdmnet --model "$RUNS/$v/best.pt" --num-points 4096 \
      --method-option hdmnet.min_confidence=0 --out "$RUNS/eval/$set/$v" --threads "$THREADS" --no-progress \
      --title "$title" > /dev/null
    compared+=("$RUNS/eval/$set/$v=${label[$v]}")
  done
  "$HDMNET" eval-compare --out "$RUNS/table2/$set" --title "Table 2 variants, $title" "${compared[@]}"
done
