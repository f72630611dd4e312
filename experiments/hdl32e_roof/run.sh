#!/usr/bin/env bash
# The HDL-32E model trained again on scans with the car's roof measured on the real nuScenes sweeps
# (experiments/hdl32e_roof/README.md): scripts/train_for_sensor.sh from the shipped HDL-32E model, then both models,
# the network alone without the flag, on the real nuScenes pairs (reported only).
# Stages (STAGES, default all): train (HOURS, default 1.0), eval, compare. EXTRA: more flags for the training (the
# rotation loss's: EXTRA="--alpha 9" RESULTS=runs/hdl32e_rot); SEEDS: the sampling seeds of the real pairs' evaluation
# (default 0; 15 pairs resolve about 0.03 deg, so several seeds tell two models apart better).
#   experiments/hdl32e_roof/run.sh                  # about 1.7 hours on 2 cores
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
STAGES=${STAGES:-train eval compare}
RESULTS=${RESULTS:-runs/hdl32e_roof}
SHIPPED=${SHIPPED:-models/hdmnet_hdl32e.pt}  # the start, and the model compared with
START_NAME=${START_NAME:-shipped HDL-32E model} CAND_NAME=${CAND_NAME:-retrained}  # their names in the comparison
SPLIT_NAME=${SPLIT_NAME:-measured roof}  # what the simulated test split's scans have
stage() { [[ " $STAGES " == *" $1 "* ]]; }
# A fine-tune of the shipped HDL-32E model at a quarter of the recipe's rate (its data now differs near the car only).
if stage train; then
  HOURS=${HOURS:-1.0} INIT=$SHIPPED LR=0.0000625 PORT=29581 EXTRA=${EXTRA:-} scripts/train_for_sensor.sh hdl32e "$RESULTS"
fi
nus=$SHARED_DATA/nuscenes_lidar_top
if stage eval; then
  need "$nus" SHARED_DATA
  need "$DATA_ROOT/sensor_hdl32e/val/poses/13.txt" DATA_ROOT
  # The shipped model on the validation pairs its fine passes were chosen on (RESULTS/fine_passes/pN: the candidate).
  "$HDMNET" eval --dataset kitti --root "$DATA_ROOT/sensor_hdl32e/val" --sequences 06-07,13 --gap 10 --methods hdmnet \
    --model "$SHIPPED" --method-option hdmnet.min_confidence=0 --method-option hdmnet.verify=off \
    --method-option hdmnet.sensor_mounting=nuscenes --out "$RESULTS/fine_passes/shipped" --overwrite \
    --threads "${THREADS:-2}" --no-progress \
    --title "Simulated hdl32e validation pairs, the shipped HDL-32E model (its own fine passes)" > /dev/null
  for who in cand shipped; do
    m=$RESULTS/hdmnet_hdl32e.pt
    [ "$who" = shipped ] && m=$SHIPPED
    for seed in ${SEEDS:-0}; do
      dir=$RESULTS/real_nuscenes_raw_$who
      [ "$seed" = 0 ] || dir=${dir}_seed$seed
      "$HDMNET" eval --dataset kitti --root "$nus" --sequences 91 --pairs-dir "$nus/pairs" --methods hdmnet \
        --model "$m" --seed "$seed" --method-option hdmnet.min_confidence=0 --method-option hdmnet.verify=off \
        --threads "${THREADS:-2}" --no-progress --overwrite --out "$dir" > /dev/null
    done
  done
fi
if stage compare; then
  python3 - "$RESULTS" "$START_NAME" "$CAND_NAME" "$SPLIT_NAME" ${SEEDS:-0} <<'PY' | tee "$RESULTS/comparison.md"
import json, sys
out, start, cand, split, seeds = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4], sys.argv[5:]
def row(name, folder):
    m = json.load(open(f"{folder}/summary.json"))["methods"]["hdmnet"]
    f = m["validity_flag"]  # the flag's declined good estimates count as failures in `recall`
    unflagged = m["recall"] + (f["declined"] - f["declined_failures"]) / m["pairs"]
    print(f"| {name} | {m['pairs']} | {unflagged:.1%} | {m['rte_mean_m']:.3f} | {m['rre_mean_deg']:.3f} |")
print("The network alone, without the flag (each model with its own fine passes).")
print()
print("| scans, model | pairs | recall | RTE (m) | RRE (°) |")
print("|---|---:|---:|---:|---:|")
row(f"simulated HDL-32E test split ({split}), {start}", f"{out}/eval_init")
row(f"simulated HDL-32E test split ({split}), {cand}", f"{out}/eval")
for who, name in (("shipped", start), ("cand", cand)):
    for seed in seeds:  # the folders of the seeds asked for (seed 0 without a suffix)
        suffix, label = ("", "") if seed == "0" else (f"_seed{seed}", f", seed {seed}")
        row(f"real nuScenes, {name}{label}", f"{out}/real_nuscenes_raw_{who}{suffix}")
PY
fi
