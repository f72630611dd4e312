#!/usr/bin/env bash
# Table 2 (docs/paper_tables.md): evaluates each run of scripts/train_ablations.sh (its best.pt: the lowest loss on
# the simulated validation pairs) as `hdmnet` on the simulated test split (seed 7, sequences 08-10, never trained
# on) and on the real KITTI pairs in ../shared, at the runs' 4096 points, declining nothing (the variants are not
# calibrated); then puts the variants side by side with `hdmnet eval-compare` (table.md, recall curves), one folder
# per data set under $RUNS/table2. Resumable (hdmnet eval resumes its own runs).
set -euo pipefail
cd "$(dirname "$0")/.."
HDMNET=${HDMNET:-build/bin/hdmnet}
RUNS=${RUNS:-runs/ablations}
SIM=${SIM:-../data/sim0810}
SHARED=${SHARED:-../shared/data}
THREADS=${THREADS:-2}
VARIANTS=${VARIANTS:-"full_seed0 full_seed1 no_std no_fs no_dm_std_fs no_mask single_matching hregnet"}
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}
declare -A label=([full_seed0]="HDMNet (full), seed 0" [full_seed1]="HDMNet (full), seed 1" [no_std]="w/o STD"
                  [no_fs]="w/o f_s" [no_dm_std_fs]="w/o {DM, STD, f_s}" [no_mask]="w/o mask"
                  [single_matching]="HDMNet* (single soft matching)" [hregnet]="HRegNet (coarse layer)")

[ -f "$SIM/poses/10.txt" ] || "$HDMNET" simulate --out "$SIM" --sequences 08-10 --frames 180 --threads 2
sets=(sim0810)
[ -d "$SHARED/kitti00_50" ] && sets+=(kitti00_50 kitti00) || echo "eval_ablations: $SHARED not found: simulated split only"
for set in "${sets[@]}"; do
  case $set in
    sim0810) data=(--root "$SIM" --sequences 08-10); title="Simulated 08-10, seed 7" ;;
    kitti00_50) data=(--root "$SHARED/kitti00_50" --pairs-dir "$SHARED/kitti00_50/pairs" --sequences 00)
                title="Real KITTI 00, frames 0-50 (i -> i+10)" ;;
    kitti00) data=(--root "$SHARED/kitti00" --pairs-dir "$SHARED/kitti00/pairs_refined" --sequences 00)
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
