# The shared preamble of the bash scripts in scripts/ and experiments/. Source it first:
#   source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"            (a script in scripts/)
#   source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"   (experiments/NAME/*.sh)
# It stops the script at the first failing command, moves to the repository root (relative paths in the scripts and
# in their arguments are read from there), and sets the variables every script shares; each one keeps a value set
# by the caller:
#   HDMNET           the hdmnet executable (default build/bin/hdmnet)
#   DATA_ROOT        where the simulated training and test data live or are generated (default ../data)
#   SHARED_DATA      the real validation scans: KITTI 00 frames 0-10 (kitti00/) and 0-50 (kitti00_50/), nuScenes
#                    LIDAR_TOP scans and the HRegNet pair lists (default ../shared/data)
#   OVERWRITE        1: the scripts' evaluations (hdmnet_eval) start afresh (`hdmnet eval --overwrite`) instead of
#                    resuming; needed when the model under a result folder changed (scripts/release_model.sh sets it)
#   OMP_WAIT_POLICY  PASSIVE (exported): spinning OpenMP threads cost a machine dearly when other processes share its
#                    cores, e.g. HDMNet's forward pass took 13x longer beside a training run (docs/reference/benchmarks.md)
set -euo pipefail
HDMNET_SCRIPT=$(realpath "$0")
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
HDMNET_SCRIPT=$(realpath --relative-to=. "$HDMNET_SCRIPT")  # the script's name in messages, e.g. scripts/x.sh
HDMNET=${HDMNET:-build/bin/hdmnet}
DATA_ROOT=${DATA_ROOT:-../data}
SHARED_DATA=${SHARED_DATA:-../shared/data}
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}

# hdmnet_eval ARGS...: `hdmnet eval ARGS`, afresh when OVERWRITE=1, else resuming what its --out folder holds.
hdmnet_eval() {
  if [ "${OVERWRITE:-0}" = 1 ]; then "$HDMNET" eval --overwrite "$@"; else "$HDMNET" eval "$@"; fi
}

# eval_validation DATA SHARD MODEL DIR [ARGS...]: the network alone (no flag, no verification), afresh, on every
# SHARD-th pair of the KITTI model's validation sequences 06-07 and the rural 14 of DATA at every spacing 1-10 frames
# (the release gate's pairs with SHARD 4), on THREADS threads (default 2); ARGS go to `hdmnet eval`.
eval_validation() {
  local data=$1 shard=$2 model=$3 dir=$4
  shift 4
  "$HDMNET" eval --overwrite --dataset kitti --root "$data" --sequences 06-07,14 --gap 10 --min-gap 1 \
    --shard "0/$shard" --methods hdmnet --model "$model" --method-option hdmnet.min_confidence=0 \
    --method-option hdmnet.verify=off --threads "${THREADS:-2}" --out "$dir" "$@" > /dev/null
}

# eval_real_kitti MODEL DIR_PATTERN [ARGS...]: MODEL on the real KITTI pairs of SHARED_DATA, kitti00_50 (its pairs)
# and kitti00 (its ICP-refined pairs), each into DIR_PATTERN with %s replaced by the set's name (reported only, never
# chosen on); ARGS go to `hdmnet eval`.
eval_real_kitti() {
  local model=$1 pattern=$2 set s p dir
  shift 2
  for set in kitti00_50:pairs kitti00:pairs_refined; do
    s=${set%%:*} p=${set##*:}
    printf -v dir "$pattern" "$s"
    "$HDMNET" eval --dataset kitti --root "$SHARED_DATA/$s" --sequences 00 --pairs-dir "$SHARED_DATA/$s/$p" \
      --model "$model" "$@" --out "$dir" > /dev/null
  done
}

# eval_gate_and_town DATA MODEL DIR_PATTERN: MODEL alone (3 fine passes, the shipped model's; no flag, no verification)
# on the release gate's pairs (eval_validation, every 4th) into DIR_PATTERN with %s replaced by "gate", and on every
# 4th pair of the town validation drive 19 of DATA at every spacing 1-10 frames, by "town"; on THREADS threads.
eval_gate_and_town() {
  local data=$1 model=$2 pattern=$3 gate town
  printf -v gate "$pattern" gate
  printf -v town "$pattern" town
  eval_validation "$data" 4 "$model" "$gate" --method-option hdmnet.fine_passes=3 --no-progress
  "$HDMNET" eval --overwrite --dataset kitti --root "$data" --sequences 19 --gap 10 --min-gap 1 --shard 0/4 \
    --model "$model" --methods hdmnet --method-option hdmnet.min_confidence=0 --method-option hdmnet.verify=off \
    --method-option hdmnet.fine_passes=3 --threads "${THREADS:-2}" --no-progress --out "$town" > /dev/null
}

# summary_row LABEL SUMMARY_JSON: a Markdown table row "| LABEL | recall | RTE | RRE |" of the hdmnet method.
summary_row() {
  python3 -c "import json, sys; m = json.load(open(sys.argv[2]))['methods']['hdmnet']
print('| %s | %.1f%% | %.3f | %.3f |' % (sys.argv[1], 100 * m['recall'], m['rte_mean_m'], m['rre_mean_deg']))" "$@"
}

# eval_sensor_test MODEL DATA AXES NAME OUT_DIR: the network alone and + ICP, afresh, on the simulated test split
# that scripts/train_for_sensor.sh made for sensor NAME in DATA (sequences 08-10 and the rural 14), in the sensor's
# axes AXES (kitti or nuscenes), on THREADS threads (default 2).
eval_sensor_test() {
  local model=$1 data=$2 axes=$3 name=$4 dir=$5
  "$HDMNET" eval --dataset kitti --root "$data" --sequences 08-10,14 --methods hdmnet,hdmnet_icp --model "$model" \
    --method-option hdmnet.sensor_mounting="$axes" --method-option hdmnet_icp.sensor_mounting="$axes" \
    --out "$dir" --overwrite --threads "${THREADS:-2}" --title "Simulated $name test split (seed 7), $(basename "$model")"
}

# need PATH [VARIABLE]: stop with a message naming PATH when it does not exist; with VARIABLE, also name the variable
# to set (e.g. `need "$SHARED_DATA/kitti00" SHARED_DATA`).
need() {
  [ -e "$1" ] && return 0
  local msg="$HDMNET_SCRIPT: $1 not found"
  [ $# -ge 2 ] && msg+=" (set $2; it is now '${!2-}')"
  echo "$msg" >&2
  exit 1
}

# model_fine_passes MODEL: the passes of the fine layers stored with MODEL (metadata fine_passes, written by
# `hdmnet calibrate --fine-passes`); empty when it stores none (a training checkpoint).
model_fine_passes() {
  python3 -c "import sys; sys.path.insert(0, 'scripts'); import update_docs as u
print(u.checkpoint_metadata(sys.argv[1]).get('fine_passes', ''))" "$1"
}
