#!/usr/bin/env bash
# Training throughput (pairs per second) of `hdmnet train --benchmark`, stage full, batch 4 pairs per step, on
# simulated KITTI-like data, for the configurations of docs/training.md "Training throughput", one after the other
# in one invocation so that the ratios come from one machine state. Run it on an otherwise idle machine.
#   BASE=path/to/older/hdmnet  also times an older build by its training log (it has no --benchmark).
# Usage: bench/train_throughput.sh [DATA]   (DATA: a `hdmnet simulate` folder with sequences 00-05)
set -euo pipefail
cd "$(dirname "$0")/.."
HDMNET=${HDMNET:-build/bin/hdmnet}
DATA=${1:-../data/sim_train}
INIT=${INIT:-models/hdmnet_kitti.pt}
STEPS=${STEPS:-30}
export OMP_WAIT_POLICY=PASSIVE
common=(train --stage full --root "$DATA" --train-sequences 00-05 --val-sequences none --gap 10
        --descriptor-loss nce --full-matching-weight 1 --augment-yaw-deg 20 --augment-reverse --benchmark-warmup 3)
rate() { grep -o '"pairs_per_s":[0-9.]*' | cut -d: -f2; }
one_process() {  # label, then hdmnet arguments; one process, 2 LibTorch threads, 2 loader threads
  local label=$1; shift
  printf '%-44s %6.2f pairs/s\n' "$label" "$("$HDMNET" "${common[@]}" --batch-size 4 --threads 2 --loader-threads 2 "$@" | rate)"
}
two_ranks() {  # label, then hdmnet arguments; 2 Gloo ranks on this machine, 1 thread each, 2 pairs per rank
  local label=$1; shift
  local dir
  dir=$(mktemp -d)
  for r in 0 1; do
    RANK=$r WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=29531 "$HDMNET" "${common[@]}" --batch-size 2 --threads 1 \
      --loader-threads 1 "$@" > "$dir/$r.log" 2>&1 &
  done
  wait
  printf '%-44s %6.2f pairs/s\n' "$label" "$(rate < "$dir/0.log")"
  rm -rf "$dir"
}
if [ -n "${BASE:-}" ]; then
  out=$(mktemp -d)
  "$BASE" train --stage full --init "$INIT" --root "$DATA" --train-sequences 00-05 --val-sequences none --gap 10 \
    --batch-size 4 --descriptor-loss nce --full-matching-weight 1 --augment-yaw-deg 20 --augment-reverse --threads 2 \
    --loader-threads 2 --log-every 10 --max-steps $((STEPS + 10)) --out "$out/run" > /dev/null 2>&1 || true
  # Steps 11.. (the first window holds the start-up), as the benchmarks below skip their warm-up.
  printf '%-44s %6.2f pairs/s\n' "older build (BASE), small 4096" "$(python3 -c "
import json, sys
r = [json.loads(l)['pairs_per_s'] for l in open(sys.argv[1]) if '\"train\"' in l][1:]
print(sum(r) / len(r))" "$out/run/train_log.jsonl")"
  rm -rf "$out"
fi
one_process "small 4096, 1 process x 2 threads" --init "$INIT" --benchmark "$STEPS"
two_ranks "small 4096, 2 ranks x 1 thread" --init "$INIT" --benchmark "$STEPS"
one_process "small 16384 (1024/512/256), 1 x 2" --init "$INIT" --num-points 16384 --keypoints 1024,512,256 \
  --benchmark $((STEPS / 2))
two_ranks "small 16384 (1024/512/256), 2 x 1" --init "$INIT" --num-points 16384 --keypoints 1024,512,256 \
  --benchmark $((STEPS / 2))
one_process "paper 16384, 1 x 2" --preset paper --benchmark $((STEPS / 6))
