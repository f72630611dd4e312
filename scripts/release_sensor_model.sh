#!/usr/bin/env bash
# Ships a model made by scripts/train_for_sensor.sh as the sensor's model, models/hdmnet_NAME.pt, only when it is at
# least as good as the shipped one on the sensor's simulated validation pairs, then measures again what the docs say
# of it.
#
#   1. The gate (about 10 minutes on 2 cores). The candidate (DIR/hdmnet_NAME.pt) and the shipped model, the network
#      alone (no flag, no verification), each with the fine passes stored with it, on every 2nd validation pair of
#      $DATA_ROOT/sensor_NAME/val (sequences 06-07 and the rural 13, every spacing from 1 to 10 frames: where
#      train_for_sensor.sh chose its checkpoint; the test split and the real scans play no part). scripts/gate.py
#      decides as for the KITTI model (scripts/release_model.sh): recall at least the shipped model's on each sequence
#      at 10 frames and at the shorter spacings, mean RTE and RRE over the pairs both register no higher. Otherwise
#      the script stops (exit code 3) and nothing is changed.
#   2. The candidate becomes models/hdmnet_NAME.pt, as train_for_sensor.sh calibrated it (its confidence threshold
#      and verification thresholds are in its metadata); its training curve becomes docs/img/NAME_recall_hours.png.
#   3. What the docs cite of the model is measured again: the model and the KITTI model on the sensor's test split
#      (runs/NAME/eval, runs/NAME/eval_init), both models in scripts/cross_sensor.sh (the sensor's test split is
#      theirs too), and for the HDL-32E the real nuScenes pairs: Table 1's column (runs/paper_tables/
#      nuscenes_real_hdl32e), the fine passes (experiments/fine_passes/run.sh) and the verification on turned copies
#      (experiments/verification/run.sh, stage real). About 40 minutes on 2 cores.
#   4. scripts/update_docs.py rewrites the generated tables; `scripts/update_docs.py --check` must then pass. The
#      model card, docs/model_card_NAME.md, is prose: review it.
# The comparison of step 1 is in RESULTS/gate.md (default runs/release_NAME).
#
# Usage: [RESULTS=runs/release_NAME] [GATE_ONLY=1] scripts/release_sensor_model.sh NAME DIR
#   NAME  the sensor profile's name (hdl32e)
#   DIR   the OUT folder of `scripts/train_for_sensor.sh NAME DIR`
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
[ $# -eq 2 ] || { sed -n '/^# Usage:/,/^#   DIR/p' "$0" >&2; exit 2; }
name=$1 dir=$2
candidate=$dir/hdmnet_$name.pt shipped=models/hdmnet_$name.pt
RESULTS=${RESULTS:-runs/release_$name}
GATE_ONLY=${GATE_ONLY:-0}
THREADS=${THREADS:-2}
val=$DATA_ROOT/sensor_$name/val test=$DATA_ROOT/sensor_$name/test
need "$candidate"
need "$shipped"
need "$val/poses/13.txt" DATA_ROOT
need "$test/poses/14.txt" DATA_ROOT
passes=$(model_fine_passes "$candidate")
if [ -z "$passes" ]; then
  echo "$HDMNET_SCRIPT: $candidate stores no fine passes: a training checkpoint, not a model train_for_sensor.sh" \
    "calibrated" >&2
  exit 1
fi
axes=$(python3 -c "import json, sys; print(json.load(open(sys.argv[1]))['sensor']['axes'])" "$val/simulation.json")
export OVERWRITE=1  # every result below is measured afresh: the result folders hold the previous model's

# 1. The gate.
for who in candidate shipped; do
  m=$candidate
  [ "$who" = shipped ] && m=$shipped
  "$HDMNET" eval --overwrite --dataset kitti --root "$val" --sequences 06-07,13 --gap 10 --min-gap 1 --shard 0/2 \
    --methods hdmnet --model "$m" --method-option hdmnet.min_confidence=0 --method-option hdmnet.verify=off \
    --method-option hdmnet.sensor_mounting="$axes" --threads "$THREADS" --no-progress --out "$RESULTS/gate_$who" \
    --title "Simulated $name validation 06-07 and 13, every spacing, every 2nd pair: $(basename "$(dirname "$m")")/$(basename "$m")" \
    > /dev/null
done
passed=0
python3 scripts/gate.py --out "$RESULTS/gate.md" --title "# The gate: $candidate against $shipped" \
  --pairs "every 2nd $name validation pair (seed 101, sequences 06-07 and 13, every spacing 1-10 frames)" \
  "$RESULTS/gate_candidate" "$RESULTS/gate_shipped" || passed=$?
[ "$passed" -eq 0 ] || exit "$passed"
[ "$GATE_ONLY" = 1 ] && exit 0

# 2. The candidate becomes the shipped model.
cp "$shipped" "models/hdmnet_$name.previous.pt"
cp "$candidate" "$shipped"
[ -f "$dir/recall_hours.png" ] && cp "$dir/recall_hours.png" "docs/img/${name}_recall_hours.png"

# 3. What the docs cite of it.
eval_sensor_test "$shipped" "$test" "$axes" "$name" "runs/$name/eval"
eval_sensor_test models/hdmnet_kitti.pt "$test" "$axes" "$name" "runs/$name/eval_init"
scripts/cross_sensor.sh models/hdmnet_kitti.pt "$shipped"
nus=$SHARED_DATA/nuscenes_lidar_top
if [ "$name" = hdl32e ] && [ -d "$nus" ]; then
  "$HDMNET" eval --dataset kitti --root "$nus" --sequences 91 --pairs-dir "$nus/pairs" \
    --methods hdmnet,hdmnet_icp,hdmnet_robust --model "$shipped" --threads "$THREADS" --overwrite \
    --out runs/paper_tables/nuscenes_real_hdl32e
  # The real pairs with 1, 2 and 3 passes, whichever the model ships with: the docs list each.
  for p in 2 3; do MODELS=hdl32e PASSES= CHOSEN_hdl32e=$p experiments/fine_passes/run.sh; done
  STAGES="real table" SETS=nuscenes_lidar_top experiments/verification/run.sh
fi

# 4. The docs.
python3 scripts/update_docs.py
python3 scripts/update_docs.py --check
rm -f "models/hdmnet_$name.previous.pt"
echo "$HDMNET_SCRIPT: $candidate is the shipped $name model ($passes fine passes); review docs/model_card_$name.md," \
  "then commit models/, runs/ and docs/"
