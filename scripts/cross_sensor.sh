#!/usr/bin/env bash
# Each model against each sensor (docs/guide/your_data.md): the network alone (no validity flag: the recall of its
# estimates), at its own sampling, on
#   - the simulated test split of every sensor in SENSORS: seed 7, sequences 08-10 (mixed scenes) and 14 (rural),
#     FRAMES scans each, pairs (i, i+10), in the sensor's own axes: the test split scripts/train_for_sensor.sh makes
#     and never trains on ($DATA_ROOT/sensor_NAME/test);
#   - the real scans of $SHARED_DATA, when there: KITTI 00 frames 0-50 (41 pairs i -> i+10, HDL-64E) and nuScenes
#     LIDAR_TOP (15 pairs k -> k+2, HDL-32E, in its own axes).
# Writes RESULTS/MODEL/SET/ (hdmnet eval folders; MODEL the file name without .pt) and prints one table.
# Usage: [SENSORS="hdl64e hdl32e vlp16 os1-128"] [RESULTS=runs/cross_sensor] scripts/cross_sensor.sh MODEL.pt...
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
source scripts/lib/sensor_splits.sh
[ $# -ge 1 ] || { sed -n '/^# Usage:/p' "$0" >&2; exit 2; }
SENSORS=${SENSORS:-hdl64e hdl32e vlp16 os1-128}
RESULTS=${RESULTS:-runs/cross_sensor}
FRAMES=${FRAMES:-100}
THREADS=${THREADS:-2}
for m in "$@"; do need "$m"; done

# The sets, as "NAME ROOT SEQUENCES PAIRS_DIR AXES" (PAIRS_DIR "-": pairs from the poses).
sets=()
for sensor in $SENSORS; do
  root=$DATA_ROOT/sensor_$sensor/test
  simulate_test_split "$sensor" "$root" "$FRAMES"
  axes=$(python3 -c "import json, sys; print(json.load(open(sys.argv[1]))['sensor']['axes'])" "$root/simulation.json")
  sets+=("sim_$sensor $root 08-10,14 - $axes")
done
if [ -d "$SHARED_DATA/kitti00_50" ]; then
  sets+=("kitti00_50 $SHARED_DATA/kitti00_50 00 $SHARED_DATA/kitti00_50/pairs kitti")
  sets+=("nuscenes_lidar_top $SHARED_DATA/nuscenes_lidar_top 91 $SHARED_DATA/nuscenes_lidar_top/pairs nuscenes")
else
  echo "$HDMNET_SCRIPT: $SHARED_DATA/kitti00_50 not found (set SHARED_DATA): the simulated sets only"
fi

for m in "$@"; do
  for s in "${sets[@]}"; do
    read -r name root sequences pairs axes <<< "$s"
    dir=$RESULTS/$(basename "$m" .pt)/$name
    pair_args=()
    [ "$pairs" != - ] && pair_args=(--pairs-dir "$pairs")
    hdmnet_eval --dataset kitti --root "$root" --sequences "$sequences" \
      ${pair_args[@]+"${pair_args[@]}"} \
      --methods hdmnet --model "$m" --method-option hdmnet.min_confidence=0 --method-option hdmnet.verify=off \
      --method-option hdmnet.sensor_mounting="$axes" --threads "$THREADS" --no-progress --out "$dir" \
      --title "$(basename "$m") on $name" > /dev/null
  done
done
python3 - "$RESULTS" "$@" <<'PY'
import json, pathlib, sys
out, models = pathlib.Path(sys.argv[1]), [pathlib.Path(m).stem for m in sys.argv[2:]]
print(f"{'model':<16} {'scans':<20} {'pairs':>5} {'recall':>7} {'RTE (m)':>8} {'RRE (deg)':>9}")
for model in models:
    for d in sorted((out / model).iterdir()):
        m = json.load(open(d / "summary.json"))["methods"]["hdmnet"]
        rte, rre = m.get("rte_mean_m") or float("nan"), m.get("rre_mean_deg") or float("nan")
        print(f"{model:<16} {d.name:<20} {m['pairs']:>5} {m['recall']:>7.1%} {rte:>8.3f} {rre:>9.3f}")
PY
