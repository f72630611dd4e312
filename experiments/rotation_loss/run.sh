#!/usr/bin/env bash
# A heavier rotation term in the loss (experiments/rotation_loss/README.md): the town run's best checkpoint fine-tuned
# with the registration loss's rotation weight alpha at ALPHA (9) instead of 1.8, on the town run's data. The fine
# layers turn every pair 10 frames apart by a pitch of +0.14 deg, real and simulated alike
# (experiments/fine_from_truth), which a loss of alpha = 1.8 weighs at a tenth of the translation error; this asks
# whether the training removes it when the loss weighs it. Compared with its start and the shipped model on the
# simulated validation pairs (where models are chosen), then on the real pairs (reported).
# Stages (STAGES, default all): train (MAX_HOURS, default 1.55), eval, compare.
#   experiments/rotation_loss/run.sh                  # about 2 hours on 2 cores
#   STAGES="eval compare" experiments/rotation_loss/run.sh
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
STAGES=${STAGES:-train eval compare}
DATA=${DATA:-$DATA_ROOT/sim_train}  # with the town drives 15-19 (experiments/town_scenes, stage data)
RUN=${RUN:-runs/rot_loss}
BASE=${BASE:-runs/town/best.pt}
SHIPPED=${SHIPPED:-models/hdmnet_kitti.pt}
ALPHA=${ALPHA:-9}
BASE_NAME=${BASE_NAME:-town (alpha 1.8)}  # the start's name in the comparison
CAND_NAME=${CAND_NAME:-alpha $ALPHA}         # the fine-tune's (FINE_LAYERS_ONLY=1: the fine layers alone learn)
THREADS=${THREADS:-2}
stage() { [[ " $STAGES " == *" $1 "* ]]; }
# The models compared, in the tables' order, and their names; a start that is the shipped model is compared once.
whos=(shipped base cand) names=("$(basename "$SHIPPED")" "$BASE_NAME" "$CAND_NAME")
[ "$BASE" -ef "$SHIPPED" ] && whos=(shipped cand) names=("${names[0]}" "${names[2]}")
need "$DATA/poses/19.txt" DATA
if stage train; then
  need "$BASE" BASE
  DATA=$DATA RUN=$RUN INIT=$BASE LR=0.0000625 MAX_HOURS=${MAX_HOURS:-1.55} PORT=29575 EXTRA="--alpha $ALPHA" \
    TRAIN_SEQUENCES=00-05,11-13,15-18 VAL_SEQUENCES=06-07,14,19 experiments/long_run/run.sh
fi
# The network alone with 3 fine passes (the shipped model's), no flag, no verification.
raw=(--methods hdmnet --method-option hdmnet.min_confidence=0 --method-option hdmnet.verify=off
     --method-option hdmnet.fine_passes=3 --threads "$THREADS" --no-progress --overwrite)
if stage eval; then
  need "$RUN/best.pt"
  for who in "${whos[@]}"; do
    m=$RUN/best.pt
    [ "$who" = base ] && m=$BASE
    [ "$who" = shipped ] && m=$SHIPPED
    # The start's and the shipped model's evaluations are kept when present (EVAL_AFRESH=1 redoes them).
    kept() { [ "$who" != cand ] && [ "${EVAL_AFRESH:-0}" != 1 ] && [ -f "$1/summary.json" ]; }
    kept "$RUN/gate_$who" && kept "$RUN/town_$who" || eval_gate_and_town "$DATA" "$m" "$RUN/%s_$who"
    kept "$RUN/real_kitti00_$who" || eval_real_kitti "$m" "$RUN/real_%s_$who" "${raw[@]}"
  done
fi
if stage compare; then
  for gap in 1 2 3 4 5 6 7 8 9 10; do
    [ -f "$RUN/pairs/gap$gap/19.txt" ] ||
      "$HDMNET" pairs --root "$DATA" --sequences 06,07,14,19 --gap $gap --out "$RUN/pairs/gap$gap" > /dev/null
  done
  {
    echo "**Simulated validation** (every 4th pair of 06-07 and 14, every spacing; the release gate's pairs)"
    echo
    python3 scripts/gate.py --table --names "$(IFS=,; echo "${names[*]}")" "${whos[@]/#/$RUN/gate_}"
    echo
    echo "**By axis** (scripts/error_axes.py: mean / RMS over the pairs each registers), the same pairs at 10 frames,"
    echo "the town drive 19 (every 4th pair, every spacing) and the real kitti00_50 pairs, the network alone, 3 passes:"
    echo
    # rows LABEL PREFIX TRUTH...: one row per model of RUN/PREFIX_WHO.
    rows() {
      local label=$1 prefix=$2 i=0 who
      shift 2
      for who in "${whos[@]}"; do
        python3 scripts/error_axes.py $first "${extra[@]}" --label "$label, ${names[$i]}" "$RUN/${prefix}_$who" "$@"
        first=
        i=$((i + 1))
      done
    }
    first=--header
    extra=(--gap 10)
    rows "validation at 10 frames" gate "$RUN"/pairs/gap*
    extra=()
    rows "town 19" town "$RUN"/pairs/gap*
    rows "real kitti00_50" real_kitti00_50 "$SHARED_DATA/kitti00_50/pairs"
    rows "real kitti00 (refined)" real_kitti00 "$SHARED_DATA/kitti00/pairs_refined"
  } | tee "$RUN/comparison.md"
fi
