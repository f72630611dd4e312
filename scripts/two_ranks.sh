#!/usr/bin/env bash
# Runs one training command as two c10d/Gloo ranks on this machine (docs/guide/training.md: two ranks with one
# LibTorch thread each beat one process with two threads), appending rank r's output to RUN/rank<r>.out.
# Exits 0 when the run stopped early (--max-hours, --max-steps, or Ctrl-C / SIGTERM, which it passes on to the ranks
# as SIGTERM: they checkpoint after the current step; the trainer's exit code 75, run the caller again to continue),
# else with the ranks' status. Relative paths (RUN, HDMNET, and those in ARGS) are read from the repository root.
# Usage: scripts/two_ranks.sh RUN PORT HDMNET ARGS...
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
run=$1 port=$2 hdmnet=$3
shift 3
mkdir -p "$run"
pids=() stopping=0
# Background jobs of a script ignore SIGINT, so Ctrl-C reaches this script only: pass it on, once (the ranks may have
# had a SIGTERM of their own already; they checkpoint at the next step either way).
trap '[ "$stopping" = 1 ] || { stopping=1; echo "$(basename "$run"): stopping: the ranks checkpoint after the current step" >&2; kill -TERM "${pids[@]}" 2>/dev/null || true; }' INT TERM
for rank in 0 1; do
  RANK=$rank WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=$port "$hdmnet" "$@" >> "$run/rank$rank.out" 2>&1 &
  pids+=($!)
done
rc=0
for p in "${pids[@]}"; do
  # A trapped signal ends `wait` early: wait again until the rank has exited.
  while :; do
    st=0
    wait "$p" || st=$?
    kill -0 "$p" 2>/dev/null || break
  done
  # A failed rank wins over one that stopped early (75), so that a crash is not reported as "run it again".
  if [ "$st" -ne 0 ] && { [ "$rc" -eq 0 ] || [ "$rc" -eq 75 ]; }; then rc=$st; fi
done
[ "$rc" -eq 75 ] && { echo "$(basename "$run"): stopped early (--max-hours, --max-steps or a signal); run it again to continue"; exit 0; }
exit "$rc"
