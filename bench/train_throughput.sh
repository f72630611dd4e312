#!/usr/bin/env bash
# Training throughput (pairs per second), stage full with the contrastive descriptor loss, on simulated KITTI-like
# data, for the configurations of docs/guide/training.md ("Training throughput"), each build one after another per
# configuration so that the ratios come from one machine state. Run it on an otherwise idle machine (pause a training
# run with `pkill -STOP -f "hdmnet train"`, resume it with -CONT).
# Every build is timed by its own training log (steps 11..STEPS, the first window holds the start-up), so older builds
# without `train --benchmark` compare on the same footing:
#   BASE="path/to/old/hdmnet ..."  older builds to time beside build/bin/hdmnet (e.g. a release to compare against)
#   CONFIGS="..."                  a subset of: small4096_1x2 small4096_2x1 long16384_2x1 long16384_1x2
# The configurations: the small preset at 4096 points (from scratch), and the long run's network (small widths at 16384
# points, 1024 / 512 / 256 keypoints: models/hdmnet_kitti.pt's options, which --init carries) without --train-detector
# (older builds lack it); as one process with 2 LibTorch threads (batch 4) or 2 Gloo ranks with 1 thread each (2 pairs
# per rank).
# Usage: bench/train_throughput.sh [DATA]   (DATA: a `hdmnet simulate` folder with sequences 00-05)
set -euo pipefail
cd "$(dirname "$0")/.."
HDMNET=${HDMNET:-build/bin/hdmnet}
DATA=${1:-../data/sim_train}
INIT=${INIT:-models/hdmnet_kitti.pt}
STEPS=${STEPS:-40}
CONFIGS=${CONFIGS:-small4096_1x2 small4096_2x1 long16384_2x1 long16384_1x2}
export OMP_WAIT_POLICY=PASSIVE
common=(train --stage full --root "$DATA" --train-sequences 00-05 --val-sequences none --gap 10 --descriptor-loss nce
        --full-matching-weight 1 --augment-yaw-deg 20 --augment-reverse --log-every 10 --checkpoint-every 100000
        --max-steps "$STEPS")
rate() {  # mean pairs/s of a training log's windows after the first
  python3 -c "
import json, sys
r = [json.loads(l)['pairs_per_s'] for l in open(sys.argv[1]) if '\"train\"' in l][1:]
print('%.2f' % (sum(r) / len(r)) if r else 'failed')" "$1" 2>/dev/null || echo failed
}
one_process() {  # build, then hdmnet arguments; one process, 2 LibTorch threads, 2 loader threads
  local bin=$1 dir
  shift
  dir=$(mktemp -d)
  "$bin" "${common[@]}" --batch-size 4 --threads 2 --loader-threads 2 --out "$dir/run" "$@" > "$dir/log" 2>&1 || true
  rate "$dir/run/train_log.jsonl"
  rm -rf "$dir"
}
two_ranks() {  # build, then hdmnet arguments; 2 Gloo ranks on this machine, 1 thread each, 2 pairs per rank
  local bin=$1 dir
  shift
  dir=$(mktemp -d)
  for r in 0 1; do
    RANK=$r WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=29531 "$bin" "${common[@]}" --batch-size 2 --threads 1 \
      --loader-threads 1 --out "$dir/run" "$@" > "$dir/$r.log" 2>&1 &
  done
  wait || true
  rate "$dir/run/train_log.jsonl"
  rm -rf "$dir"
}
read -r -a builds <<< "${BASE:-}"
builds+=("$HDMNET")
printf '%-16s %-44s %s\n' configuration build pairs/s
for cfg in $CONFIGS; do
  for bin in "${builds[@]}"; do
    case $cfg in
      small4096_1x2) r=$(one_process "$bin" --preset small) ;;
      small4096_2x1) r=$(two_ranks "$bin" --preset small) ;;
      long16384_2x1) r=$(two_ranks "$bin" --init "$INIT") ;;
      long16384_1x2) r=$(one_process "$bin" --init "$INIT") ;;
      *) echo "unknown configuration $cfg" >&2; exit 2 ;;
    esac
    printf '%-16s %-44s %s\n' "$cfg" "$bin" "$r"
  done
done
