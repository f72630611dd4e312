#!/usr/bin/env bash
# A model for your LiDAR, from its sensor profile alone (docs/guide/your_data.md): simulates training, validation and
# test scans of SENSOR (a built-in profile name, or a profile file FILE.json), fine-tunes INIT (the shipped KITTI
# model) on them for HOURS hours as two Gloo ranks on this machine, takes the checkpoint the run chose on its simulated
# validation pairs (best.pt), chooses how many passes of its fine layers it runs, calibrates its validity flag on
# those pairs (the confidence threshold, and the verification's thresholds, which depend on the sensor's density),
# and measures it and INIT on the simulated test split. No real scans and no poses are needed: the simulator's
# ground truth is exact.
#
# Data (in $DATA_ROOT/sensor_NAME/, NAME the profile's name; generated once):
#   train/  seed 101, sequences 00-05 (mixed scenes) and 11-12 (rural), FRAMES scans each
#   val/    seed 101, sequences 06-07 (mixed) and 13 (rural), VAL_FRAMES scans each   (checkpoint choice, the flag)
#   test/   seed 7, sequences 08-10 (mixed) and 14 (rural), VAL_FRAMES scans each     (the measurement only)
# Training pairs are every spacing from 1 to 10 frames (0 to about 10 m), half of them 10 frames apart, turned by up
# to 20 deg and reversed at random, in the network's axes (KITTI's: the profile's mounting says whether its scans
# need turning, as nuScenes' LIDAR_TOP's do).
#
# Writes OUT/:
#   hdmnet_NAME.pt     the model: calibrated, its metadata naming the sensor and the mounting of the sensor's scans
#   run/               the training run (train_log.jsonl, curves.png; last.pt continues it)
#   recall_hours.png   validation recall and RTE against training hours
#   fine_passes/pN/    the network alone with N passes of its fine layers on the validation pairs (the choice)
#   calibration/       the flag's calibration on the validation pairs (calibration.json: the confidence;
#                      verification.json: the verification's thresholds, from the pairs and turned copies of them)
#   eval/, eval_init/  the model and INIT on the test split (summary.json, report.md)
# Run it again with the same SENSOR and OUT to train HOURS more; the steps after training are redone.
#
# Usage: [HOURS=1.5] [INIT=models/hdmnet_kitti.pt] scripts/train_for_sensor.sh SENSOR OUT
# Other variables: FRAMES (200), VAL_FRAMES (100), NUM_POINTS (default 16384 for 64 beams or more, else 8192),
# LR (0.00025, halved every 2000 steps), PORT (29545), THREADS (2: calibration and evaluation), FINE_PASSES_TRIED
# ("1 2 3": the numbers of passes of the fine layers compared on the validation pairs), EXTRA (more flags for
# `hdmnet train`, e.g. EXTRA="--alpha 9"; a resumed run refuses loss weights other than its own).
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
source scripts/lib/sensor_splits.sh
[ $# -eq 2 ] || { sed -n '/^# Usage:/,/^# Other/p' "$0" >&2; exit 2; }
sensor=$1 dest=$2
HOURS=${HOURS:-1.5}
INIT=${INIT:-models/hdmnet_kitti.pt}
FRAMES=${FRAMES:-200}
VAL_FRAMES=${VAL_FRAMES:-100}
LR=${LR:-0.00025}
PORT=${PORT:-29545}
THREADS=${THREADS:-2}
FINE_PASSES_TRIED=${FINE_PASSES_TRIED:-"1 2 3"}
need "$INIT" INIT

# sensor_field ROOT KEY: a field of the sensor record in ROOT/simulation.json.
sensor_field() {
  python3 -c "import json, sys; print(json.load(open(sys.argv[1] + '/simulation.json'))['sensor'][sys.argv[2]])" "$1" "$2"
}

# The profile's name names the data and the model (a file is read once here, so a bad one stops the script first).
probe=$(mktemp -d)
trap 'rm -rf "$probe"' EXIT
"$HDMNET" simulate --sensor "$sensor" --out "$probe/sim" --frames 1 --threads 1 > /dev/null
name=$(sensor_field "$probe/sim" name)
axes=$(sensor_field "$probe/sim" axes)
beams=$(sensor_field "$probe/sim" beams)
if [ "$axes" = other ]; then
  echo "$HDMNET_SCRIPT: $sensor: the network takes scans in KITTI's axes (x forward) or nuScenes' (x right, y" \
    "forward); this profile's mounting points its x axis elsewhere" >&2
  exit 1
fi
data=$DATA_ROOT/sensor_$name
if [ -z "${NUM_POINTS:-}" ]; then
  if [ "$beams" -ge 64 ]; then NUM_POINTS=16384; else NUM_POINTS=8192; fi
fi
echo "$HDMNET_SCRIPT: $name, $beams beams, scans in $axes axes; data in $data, model in $dest"
# Data simulated before the profile changed (its sensor record or effects differ from the probe's) would train and
# measure another sensor than the one named: refused, not reused.
for split in train val test; do
  [ -f "$data/$split/simulation.json" ] || continue
  python3 - "$probe/sim/simulation.json" "$data/$split/simulation.json" <<'PY' || exit 1
import json, sys
now, was = (json.load(open(p)) for p in sys.argv[1:])
for key in ("sensor", "effects"):
    if now[key] != was.get(key):
        sys.exit(f"train_for_sensor.sh: {sys.argv[2]}: simulated with another {key} than the profile gives now "
                 f"({json.dumps(was.get(key))[:200]} against {json.dumps(now[key])[:200]}): move that data away "
                 "to simulate it afresh")
PY
done

simulate_split "$sensor" "$data/train" 101 "$FRAMES" 00-05 mixed
simulate_split "$sensor" "$data/train" 101 "$FRAMES" 11-12 rural --overwrite
simulate_split "$sensor" "$data/val" 101 "$VAL_FRAMES" 06-07 mixed
simulate_split "$sensor" "$data/val" 101 "$VAL_FRAMES" 13 rural --overwrite
simulate_test_split "$sensor" "$data/test" "$VAL_FRAMES"

run=$dest/run
args=(train --stage full --root "$data/train" --train-sequences 00-05,11-12 --val-root "$data/val"
      --val-sequences 06-07,13 --sensor-mounting "$axes" --gap 10 --min-gap 1 --gap-share 0.5 --val-min-gap 1
      --batch-size 2 --lr "$LR" --lr-step-epochs 10 --descriptor-loss nce --full-matching-weight 1
      --augment-yaw-deg 20 --augment-reverse --train-detector --epochs 1000 --max-steps-per-epoch 200
      --max-val-pairs 40 --val-both-directions --checkpoint-every 50 --log-every 10 --threads 1 --loader-threads 1
      --max-hours "$HOURS" --out "$run")
if [ -f "$run/last.pt" ]; then args+=(--resume); else args+=(--init "$INIT" --num-points "$NUM_POINTS"); fi
read -ra extra <<< "${EXTRA:-}"  # split into flags on purpose
args+=(${extra[@]+"${extra[@]}"})
scripts/two_ranks.sh "$run" "$PORT" "$HDMNET" "${args[@]}"
[ -f "$run/best.pt" ] || {
  echo "$HDMNET_SCRIPT: $run has not validated yet (every 200 steps): run it again, or with more HOURS" >&2
  exit 1
}
"$HDMNET" curves "$run" --out "$dest/recall_hours.png"

# The passes of the fine layers, chosen on the validation pairs i -> i+10: the highest recall of the network alone,
# ties to the lowest mean RRE (what more passes reduce: docs/experiments.md "Test-time passes of the fine layers").
for p in $FINE_PASSES_TRIED; do
  "$HDMNET" eval --dataset kitti --root "$data/val" --sequences 06-07,13 --gap 10 --methods hdmnet \
    --model "$run/best.pt" --method-option hdmnet.fine_passes="$p" --method-option hdmnet.min_confidence=0 \
    --method-option hdmnet.verify=off --method-option hdmnet.sensor_mounting="$axes" \
    --out "$dest/fine_passes/p$p" --overwrite --threads "$THREADS" --no-progress --title "Simulated $name validation pairs, $p fine passes" > /dev/null
done
passes=$(python3 - "$dest/fine_passes" $FINE_PASSES_TRIED <<'PY'
import json, math, sys
folder, tried = sys.argv[1], sys.argv[2:]
def key(p):
    m = json.load(open(f"{folder}/p{p}/summary.json"))["methods"]["hdmnet"]
    rte, rre = m["rte_mean_m"] or math.nan, m["rre_mean_deg"] or math.nan  # null: no pair registered
    print(f"  {p} fine passes: recall {m['recall']:.1%}, RTE {rte:.3f} m, RRE {rre:.3f} deg", file=sys.stderr)
    return (-m["recall"], m["rre_mean_deg"] or math.inf)
print(min(tried, key=key))
PY
)
echo "$HDMNET_SCRIPT: $passes fine passes (chosen on the validation pairs)"

model=$dest/hdmnet_$name.pt
"$HDMNET" calibrate --model "$run/best.pt" --root "$data/val" --sequences 06-07,13 --gap 10 --min-gap 1 --verification \
  --fine-passes "$passes" --out "$dest/calibration" --write-model "$model" --threads "$THREADS"
for m in "$model" "$INIT"; do
  dir=$dest/eval
  [ "$m" = "$INIT" ] && dir=$dest/eval_init
  eval_sensor_test "$m" "$data/test" "$axes" "$name" "$dir"
done
python3 - "$dest" "$model" "$INIT" <<'PY'
import json, sys
dest, model, init = sys.argv[1:]
print(f"{'model':<28} {'method':<11} {'pairs':>5} {'recall':>7} {'no flag':>8} {'RTE (m)':>8} {'RRE (deg)':>9}")
for name, d in ((model, "eval"), (init, "eval_init")):
    for method, m in json.load(open(f"{dest}/{d}/summary.json"))["methods"].items():
        rte = m.get("rte_mean_m") or float("nan")
        rre = m.get("rre_mean_deg") or float("nan")
        f = m["validity_flag"]  # the good estimates the flag declined count as failures in `recall`
        unflagged = m["recall"] + (f["declined"] - f["declined_failures"]) / m["pairs"]
        print(f"{name.split('/')[-1]:<28} {method:<11} {m['pairs']:>5} {m['recall']:>7.1%} {unflagged:>8.1%} "
              f"{rte:>8.3f} {rre:>9.3f}")
PY
echo "$HDMNET_SCRIPT: the model: $model (register its sensor's scans with --model $model; their mounting, $axes," \
  "is the model's own)"
