#!/usr/bin/env bash
# The scanner's calibration error as training data (experiments/calibration_error/README.md): the long run's best
# checkpoint fine-tuned on the training drives scanned again with the per-beam errors that match the real KITTI scans'
# offsets between rings (docs/design/realism.md), then compared with it and with the shipped model on the simulated
# validation pairs of both data sets (where models are chosen) and on the real pairs (reported).
# Stages (STAGES, default all): data, train (MAX_HOURS, default 1.2), eval, compare.
#   experiments/calibration_error/run.sh                  # about 2 hours on 2 cores
#   STAGES="eval compare" experiments/calibration_error/run.sh
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
STAGES=${STAGES:-data train eval compare}
EXACT=${EXACT:-$DATA_ROOT/sim_train}
CALIBRATED=${CALIBRATED:-$DATA_ROOT/sim_train_cal}
RUN=${RUN:-runs/calib_err}
BASE=${BASE:-runs/long_b/best.pt}  # step 43200
SHIPPED=${SHIPPED:-models/hdmnet_kitti.pt}
THREADS=${THREADS:-2}
stage() { [[ " $STAGES " == *" $1 "* ]]; }
errors=(--beam-azimuth-error 0.4 --beam-range-error 0.027)
if stage data; then
  [ -f "$CALIBRATED/poses/07.txt" ] ||
    "$HDMNET" simulate --out "$CALIBRATED" --sequences 00-07 --frames 250 --seed 101 --threads 2 "${errors[@]}"
  [ -f "$CALIBRATED/poses/14.txt" ] || "$HDMNET" simulate --out "$CALIBRATED" --sequences 11-14 --frames 250 \
    --seed 101 --scene rural --overwrite --threads 2 "${errors[@]}"
fi
if stage train; then
  need "$BASE" BASE
  DATA=$CALIBRATED RUN=$RUN INIT=$BASE LR=0.0000625 MAX_HOURS=${MAX_HOURS:-1.2} PORT=29561 \
    experiments/long_run/run.sh
fi
# The network alone with 3 fine passes (the shipped model's), no flag, no verification.
passes=(--method-option hdmnet.fine_passes=3 --no-progress)
raw=(--methods hdmnet --method-option hdmnet.min_confidence=0 --method-option hdmnet.verify=off
     --method-option hdmnet.fine_passes=3 --threads "$THREADS" --no-progress --overwrite)
if stage eval; then
  need "$RUN/best.pt"
  eval_validation "$EXACT" 4 "$RUN/best.pt" "$RUN/gate_exact" "${passes[@]}"
  eval_validation "$EXACT" 4 "$SHIPPED" "$RUN/gate_exact_shipped" "${passes[@]}"
  eval_validation "$CALIBRATED" 8 "$RUN/best.pt" "$RUN/gate_cal_cand" "${passes[@]}"
  eval_validation "$CALIBRATED" 8 "$BASE" "$RUN/gate_cal_base" "${passes[@]}"
  eval_real_kitti "$RUN/best.pt" "$RUN/real_%s_cand" "${raw[@]}"
  eval_real_kitti "$BASE" "$RUN/real_%s_base" "${raw[@]}"
fi
if stage compare; then
  {
    echo "**Simulated validation, exact scanner** (every 4th pair of 06-07 and 14, every spacing; the gate's pairs)"
    echo
    python3 scripts/gate.py --table --names "shipped,calibration error" "$RUN/gate_exact_shipped" "$RUN/gate_exact"
    echo
    echo "**Simulated validation, calibration error** (every 8th pair of the same drives, scanned with the errors)"
    echo
    python3 scripts/gate.py --table --names "step 43200,calibration error" "$RUN/gate_cal_base" "$RUN/gate_cal_cand"
    echo
    echo "**Real pairs** (reported only), the network alone, 3 fine passes:"
    echo
    echo "| pairs | model | recall | RTE (m) | RRE (°) |"
    echo "|---|---|---:|---:|---:|"
    for s in kitti00_50 kitti00; do
      for who in base cand; do
        name="step 43200"
        [ "$who" = cand ] && name="calibration error"
        summary_row "$s | $name" "$RUN/real_${s}_$who/summary.json"
      done
    done
  } | tee "$RUN/comparison.md"
fi
