#!/usr/bin/env bash
# Interrupts `hdmnet eval` and `hdmnet train` the hard way and checks that nothing is lost:
#   1. SIGKILL at a random moment, KILLS times over one output folder, each time resuming it: after every kill the
#      rows (eval) and the checkpoint and log (train) written so far are intact, and the last resume completes with
#      the results of a run that was never interrupted (eval: the same rows; train: the same losses at every step).
#   2. A full disk (a small tmpfs, where this machine lets us mount one) during a results write and a checkpoint:
#      the command fails naming the file, what was written before is intact, and the resume with space completes.
# Everything runs in a temporary folder on a tiny simulated dataset with one thread.
#   scripts/fault_injection.sh              20 kills of each (about 10 minutes on 2 cores)
#   KILLS=3 scripts/fault_injection.sh      as `make test` runs it
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
KILLS=${KILLS:-20}
SEED=${SEED:-$RANDOM}
RANDOM=$SEED
HDMNET=$(realpath "$HDMNET")
work=$(mktemp -d)
cleanup() {
  mountpoint -q "$work/full" 2>/dev/null && umount "$work/full"
  rm -rf "$work"
}
trap cleanup EXIT
[ -n "${KEEP:-}" ] && trap - EXIT
echo "$HDMNET_SCRIPT: $KILLS kills each, seed $SEED, in $work"

fail() {
  echo "$HDMNET_SCRIPT: FAILED: $*" >&2
  exit 1
}

# compare.py MODE A B: eval rows (without their timings), or train losses per step, of B against the reference A.
#   rows-prefix: every complete row of B equals A's row of the same pair and method (B may hold fewer)
#   rows-equal:  the same, and B holds every row of A
#   log-prefix / log-equal: the same for the train records of train_log.jsonl (every line must parse)
cat > "$work/compare.py" <<'EOF'
import csv, json, sys
mode, a_path, b_path = sys.argv[1:4]
def rows(path):
    out = {}
    with open(path, newline="") as f:
        text = f.read()
    lines = text.split("\n")
    complete = "\n".join(lines[:-1]) + "\n" if not text.endswith("\n") else text  # a partial last row is allowed
    for r in csv.DictReader(complete.splitlines()):
        key = (r["id"], r["method"])
        if key in out: sys.exit(f"{path}: row {key} twice")
        out[key] = {k: v for k, v in r.items() if not k.startswith("time_")}
    return out
def log(path):
    out = {}
    with open(path) as f:
        for n, line in enumerate(f, 1):
            if not line.endswith("\n"): sys.exit(f"{path}:{n}: a partial line")
            j = json.loads(line)  # every line parses
            if j.get("type") == "train": out.setdefault(j["step"], j["loss"])
    return out
read = rows if mode.startswith("rows") else log
a, b = read(a_path), read(b_path)
for k, v in b.items():
    if k not in a: sys.exit(f"{b_path}: {k} is not in the reference")
    if v != a[k]: sys.exit(f"{b_path}: {k} differs from the reference: {v} vs {a[k]}")
if mode.endswith("equal") and set(a) != set(b):
    sys.exit(f"{b_path}: {len(set(a) - set(b))} of the reference's entries are missing")
EOF
compare() { python3 "$work/compare.py" "$@" || fail "$2 vs $3 ($1)"; }

# kill_at_random SECONDS CMD...: runs CMD, kills it with SIGKILL after a random moment within SECONDS (it may have
# finished by then), and waits for it.
kill_at_random() {
  local limit=$1 pid ms
  shift
  "$@" > "$work/last.log" 2>&1 &
  pid=$!
  ms=$((RANDOM % (limit * 1000 + 1)))
  sleep "$(printf '%d.%03d' $((ms / 1000)) $((ms % 1000)))"
  kill -KILL "$pid" 2>/dev/null || true
  wait "$pid" 2>/dev/null || true
}

"$HDMNET" simulate --out "$work/data" --sequences 00 --frames 24 --seed 3 --threads 1 > /dev/null

# --- eval ---------------------------------------------------------------------------------------------------------
eval_cmd=("$HDMNET" eval --root "$work/data" --sequences 00 --gap 2 --methods identity,icp_p2pl --threads 1 --no-progress)
start=$(date +%s)
"${eval_cmd[@]}" --out "$work/eval_ref" > /dev/null
eval_s=$(($(date +%s) - start + 1))
for ((k = 1; k <= KILLS; k++)); do
  kill_at_random "$eval_s" "${eval_cmd[@]}" --out "$work/eval"
  [ -f "$work/eval/pairs.csv" ] && compare rows-prefix "$work/eval_ref/pairs.csv" "$work/eval/pairs.csv"
done
"${eval_cmd[@]}" --out "$work/eval" > "$work/last.log" 2>&1 || fail "the last eval resume: $(tail -3 "$work/last.log")"
compare rows-equal "$work/eval_ref/pairs.csv" "$work/eval/pairs.csv"
python3 -c "import json,sys; json.load(open(sys.argv[1]))" "$work/eval/summary.json" || fail "summary.json does not parse"
echo "eval: $KILLS kills, every resume intact, the last one complete"

# --- train --------------------------------------------------------------------------------------------------------
train_cmd=("$HDMNET" train --root "$work/data" --train-sequences 00 --val-sequences 00 --gap 2 --num-points 1024
           --keypoints 128,64,32 --batch-size 1 --epochs 2 --max-steps-per-epoch 6 --max-val-pairs 2
           --checkpoint-every 1 --log-every 1 --threads 1 --loader-threads 1 --seed 5)
start=$(date +%s)
"${train_cmd[@]}" --out "$work/train_ref" > /dev/null 2>&1 || fail "the reference training run"
train_s=$(($(date +%s) - start + 1))
for ((k = 1; k <= KILLS; k++)); do
  resume=()
  [ -f "$work/train/last.pt" ] && resume=(--resume)
  kill_at_random "$train_s" "${train_cmd[@]}" "${resume[@]}" --out "$work/train"
  if [ -f "$work/train/last.pt" ]; then
    "$HDMNET" train "${train_cmd[@]:2}" --resume --validate-only --out "$work/train" > /dev/null 2>&1 ||
      fail "after kill $k, last.pt does not load: $(tail -2 "$work/last.log")"
  fi
  [ -f "$work/train/train_log.jsonl" ] && compare log-prefix "$work/train_ref/train_log.jsonl" "$work/train/train_log.jsonl"
done
resume=()
[ -f "$work/train/last.pt" ] && resume=(--resume)
"${train_cmd[@]}" "${resume[@]}" --out "$work/train" > "$work/last.log" 2>&1 ||
  fail "the last train resume: $(tail -3 "$work/last.log")"
compare log-equal "$work/train_ref/train_log.jsonl" "$work/train/train_log.jsonl"
echo "train: $KILLS kills, every resume intact, the last one complete with the reference's losses"

# --- a full disk ----------------------------------------------------------------------------------------------------
mkdir -p "$work/full"
if ! mount -t tmpfs -o size=64m tmpfs "$work/full" 2>/dev/null; then
  echo "full disk: skipped (cannot mount a tmpfs here: needs root)"
  exit 0
fi
# fill PATH: leaves about KB kilobytes free on the tmpfs.
fill() {
  rm -f "$work/full/filler"
  local free_kb
  free_kb=$(df --output=avail -k "$work/full" | tail -1)
  [ "$free_kb" -gt "$1" ] && fallocate -l $(((free_kb - $1) * 1024)) "$work/full/filler"
  return 0
}
# Some rows first (the run killed once it has written 4), then a disk with no room for more.
"${eval_cmd[@]}" --out "$work/full/eval" > /dev/null 2>&1 &
pid=$!
while [ "$( (wc -l < "$work/full/eval/pairs.csv") 2>/dev/null || echo 0)" -lt 5 ] && kill -0 "$pid" 2>/dev/null; do sleep 0.05; done
kill -KILL "$pid" 2>/dev/null || true
wait "$pid" 2>/dev/null || true
fill 1
if "${eval_cmd[@]}" --out "$work/full/eval" > "$work/last.log" 2>&1; then fail "eval succeeded on a full disk"; fi
grep -q "$work/full/eval" "$work/last.log" || fail "eval on a full disk does not name the file: $(tail -2 "$work/last.log")"
compare rows-prefix "$work/eval_ref/pairs.csv" "$work/full/eval/pairs.csv"
rm -f "$work/full/filler"
"${eval_cmd[@]}" --out "$work/full/eval" > "$work/last.log" 2>&1 || fail "eval resume after the disk was freed: $(tail -3 "$work/last.log")"
compare rows-equal "$work/eval_ref/pairs.csv" "$work/full/eval/pairs.csv"
echo "eval: a full disk fails naming the file, the rows before it intact, the resume complete"

rc=0
"${train_cmd[@]}" --max-steps 2 --out "$work/full/train" > "$work/last.log" 2>&1 || rc=$?
[ "$rc" -eq 75 ] || fail "train on the tmpfs, stopped after 2 steps, exits $rc, not 75: $(tail -3 "$work/last.log")"
cp "$work/full/train/last.pt" "$work/last_before.pt"
fill 64
if "${train_cmd[@]}" --resume --out "$work/full/train" > "$work/last.log" 2>&1; then
  fail "train succeeded on a full disk"
fi
grep -q "$work/full/train" "$work/last.log" || fail "train on a full disk does not name the file: $(tail -2 "$work/last.log")"
cmp -s "$work/last_before.pt" "$work/full/train/last.pt" || fail "the checkpoint before the full disk was changed"
compare log-prefix "$work/train_ref/train_log.jsonl" "$work/full/train/train_log.jsonl"
rm -f "$work/full/filler"
"${train_cmd[@]}" --resume --out "$work/full/train" > "$work/last.log" 2>&1 || fail "train resume after the disk was freed: $(tail -3 "$work/last.log")"
compare log-equal "$work/train_ref/train_log.jsonl" "$work/full/train/train_log.jsonl"
echo "train: a full disk fails naming the file, the checkpoint before it intact, the resume complete"
