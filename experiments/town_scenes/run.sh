#!/usr/bin/env bash
# Town streets as training data (experiments/town_scenes/README.md): the long run's best checkpoint fine-tuned on its
# training drives plus four drives of the town scene type (apartment rows behind front gardens, chosen to match the
# real KITTI scans' range and ground shares: docs/design/realism.md), then compared with it and with the shipped
# model on the simulated validation pairs (where models are chosen) and on the real pairs (reported).
# Stages (STAGES, default all): data, train (MAX_HOURS, default 1.25), eval, compare.
#   experiments/town_scenes/run.sh                  # about 2 hours on 2 cores
#   STAGES="eval compare" experiments/town_scenes/run.sh
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
STAGES=${STAGES:-data train eval compare}
DATA=${DATA:-$DATA_ROOT/sim_train}
RUN=${RUN:-runs/town}
BASE=${BASE:-runs/long_b/best.pt}  # step 43200
SHIPPED=${SHIPPED:-models/hdmnet_kitti.pt}
THREADS=${THREADS:-2}
stage() { [[ " $STAGES " == *" $1 "* ]]; }
if stage data; then
  [ -f "$DATA/poses/07.txt" ] || "$HDMNET" simulate --out "$DATA" --sequences 00-07 --frames 250 --seed 101 --threads 2
  [ -f "$DATA/poses/14.txt" ] ||
    "$HDMNET" simulate --out "$DATA" --sequences 11-14 --frames 250 --seed 101 --scene rural --overwrite --threads 2
  # Town drives: 15-18 train, 19 validates.
  [ -f "$DATA/poses/19.txt" ] ||
    "$HDMNET" simulate --out "$DATA" --sequences 15-19 --frames 250 --seed 101 --scene town --overwrite --threads 2
fi
if stage train; then
  need "$BASE" BASE
  DATA=$DATA RUN=$RUN INIT=$BASE LR=0.0000625 MAX_HOURS=${MAX_HOURS:-1.25} PORT=29571 \
    TRAIN_SEQUENCES=00-05,11-13,15-18 VAL_SEQUENCES=06-07,14,19 experiments/long_run/run.sh
fi
# The network alone with 3 fine passes (the shipped model's), no flag, no verification.
raw=(--methods hdmnet --method-option hdmnet.min_confidence=0 --method-option hdmnet.verify=off
     --method-option hdmnet.fine_passes=3 --threads "$THREADS" --no-progress --overwrite)
if stage eval; then
  need "$RUN/best.pt"
  # The release gate's pairs (06-07, 14), and the town validation drive 19 (every 4th pair, every spacing).
  for who in cand base shipped; do
    m=$RUN/best.pt
    [ "$who" = base ] && m=$BASE
    [ "$who" = shipped ] && m=$SHIPPED
    eval_gate_and_town "$DATA" "$m" "$RUN/%s_$who"
  done
  eval_real_kitti "$RUN/best.pt" "$RUN/real_%s_cand" "${raw[@]}"
  eval_real_kitti "$BASE" "$RUN/real_%s_base" "${raw[@]}"
fi
if stage compare; then
  {
    echo "**Simulated validation** (every 4th pair of 06-07 and 14, every spacing; the release gate's pairs)"
    echo
    python3 scripts/gate.py --table --names "hdmnet_kitti.pt,step 43200,town" "$RUN/gate_shipped" "$RUN/gate_base" \
      "$RUN/gate_cand"
    echo
    echo "**Simulated town validation** (every 4th pair of drive 19, every spacing), the network alone, 3 fine passes:"
    echo
    echo "| model | recall | RTE (m) | RRE (°) |"
    echo "|---|---:|---:|---:|"
    summary_row hdmnet_kitti.pt "$RUN/town_shipped/summary.json"
    summary_row "step 43200" "$RUN/town_base/summary.json"
    summary_row town "$RUN/town_cand/summary.json"
    echo
    echo "**Real pairs** (reported only), the network alone, 3 fine passes:"
    echo
    echo "| pairs, model | recall | RTE (m) | RRE (°) |"
    echo "|---|---:|---:|---:|"
    for s in kitti00_50 kitti00; do
      summary_row "$s, step 43200" "$RUN/real_${s}_base/summary.json"
      summary_row "$s, town" "$RUN/real_${s}_cand/summary.json"
    done
  } | tee "$RUN/comparison.md"
fi
