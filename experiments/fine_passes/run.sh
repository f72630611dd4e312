#!/usr/bin/env bash
# Test-time passes of the fine layers (experiments/fine_passes/README.md): the network alone (no flag, no
# verification) with layers 2 and 1 run PASSES times, each pass from the last one's estimate, for each model on its
# own simulated validation pairs (the choice), then on the real scans with one pass and with the chosen number
# (reported, never chosen on).
#   kitti   models/hdmnet_kitti.pt on sequences 06-07 and the rural 14 of the training data (seed 101, every 3rd
#           pair i -> i+10); real: kitti00_50 and kitti00
#   hdl32e  models/hdmnet_hdl32e.pt on the HDL-32E validation split of scripts/train_for_sensor.sh (06-07 and the
#           rural 13, pairs i -> i+10, in LIDAR_TOP axes); real: nuscenes_lidar_top
# Writes RESULTS/MODEL/val/pN and RESULTS/MODEL/REAL_SET/pN (hdmnet eval folders).
#   MODELS="kitti hdl32e" PASSES="1 2 3 4" CHOSEN_kitti=3 CHOSEN_hdl32e=2 experiments/fine_passes/run.sh
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
RESULTS=${RESULTS:-runs/fine_passes}
THREADS=${THREADS:-2}
MODELS=${MODELS:-"kitti hdl32e"}
PASSES=${PASSES-"1 2 3 4"}  # empty: none
KITTI_MODEL=${KITTI_MODEL:-models/hdmnet_kitti.pt}
HDL32E_MODEL=${HDL32E_MODEL:-models/hdmnet_hdl32e.pt}
CHOSEN_kitti=${CHOSEN_kitti:-}
CHOSEN_hdl32e=${CHOSEN_hdl32e:-}

# network MODEL PASSES OUT_DIR EVAL_ARGS...: the network alone, with PASSES passes of the fine layers.
network() {
  local model=$1 passes=$2 dir=$3
  shift 3
  hdmnet_eval "$@" --methods hdmnet --model "$model" --method-option hdmnet.fine_passes="$passes" \
    --method-option hdmnet.min_confidence=0 --method-option hdmnet.verify=off --threads "$THREADS" --no-progress \
    --out "$dir" --title "$(basename "$model"), $passes fine passes" > /dev/null
  python3 - "$dir" "$passes" <<'PY'
import json, sys
m = json.load(open(sys.argv[1] + "/summary.json"))["methods"]["hdmnet"]
print(f"{sys.argv[1]:<40} passes {sys.argv[2]}: {m['pairs']} pairs, recall {m['recall']:.1%}, "
      f"RTE {m['rte_mean_m'] or float('nan'):.3f} m, RRE {m['rre_mean_deg'] or float('nan'):.3f} deg, "
      f"median {m['method_time_ms_median']:.0f} ms")
PY
}

for name in $MODELS; do
  case $name in
    kitti)
      model=$KITTI_MODEL
      val=(--dataset kitti --root "$DATA_ROOT/sim_train" --sequences 06-07,14 --gap 10 --shard 0/3)
      need "$DATA_ROOT/sim_train/poses/14.txt" DATA_ROOT  # experiments/long_run/run.sh simulates it
      ;;
    hdl32e)
      model=$HDL32E_MODEL
      val=(--dataset kitti --root "$DATA_ROOT/sensor_hdl32e/val" --sequences 06-07,13 --gap 10)
      need "$DATA_ROOT/sensor_hdl32e/val/poses/13.txt" DATA_ROOT  # scripts/train_for_sensor.sh hdl32e simulates it
      ;;
    *) echo "$HDMNET_SCRIPT: unknown model '$name' (kitti, hdl32e)" >&2; exit 2 ;;
  esac
  need "$model" "${name^^}_MODEL"
  for p in $PASSES; do network "$model" "$p" "$RESULTS/$name/val/p$p" "${val[@]}"; done
  chosen_var=CHOSEN_$name
  chosen=${!chosen_var}
  [ -n "$chosen" ] || continue
  if [ "$name" = kitti ]; then need "$SHARED_DATA/kitti00_50" SHARED_DATA; else
    need "$SHARED_DATA/nuscenes_lidar_top" SHARED_DATA; fi
  for p in 1 "$chosen"; do
    if [ "$name" = kitti ]; then
      network "$model" "$p" "$RESULTS/$name/kitti00_50/p$p" --dataset kitti --root "$SHARED_DATA/kitti00_50" \
        --pairs-dir "$SHARED_DATA/kitti00_50/pairs" --sequences 00
      network "$model" "$p" "$RESULTS/$name/kitti00/p$p" --dataset kitti --root "$SHARED_DATA/kitti00" \
        --pairs-dir "$SHARED_DATA/kitti00/pairs_refined" --sequences 00
    else
      network "$model" "$p" "$RESULTS/$name/nuscenes_lidar_top/p$p" --dataset kitti \
        --root "$SHARED_DATA/nuscenes_lidar_top" --pairs-dir "$SHARED_DATA/nuscenes_lidar_top/pairs" --sequences 91
    fi
  done
done
