#!/usr/bin/env bash
# Chooses among a run's checkpoints on the validation sequences SEQUENCES (06-07 and the rural 14; never the test
# split): the pairs (i, i+10) in both directions (each listed pair and its reverse: registration is used both ways,
# and the real KITTI pair lists run backwards), every 4th of them, registered with each CHECKPOINT; prints recall
# and mean RTE / RRE, the choice first (highest recall, then lowest RTE).
# Usage: scripts/select_checkpoint.sh DATA OUT CHECKPOINT...
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
SEQUENCES=${SEQUENCES:-06-07,14}
data=$1 out=$2
shift 2
mkdir -p "${out}"
"$HDMNET" pairs --root "$data" --sequences "$SEQUENCES" --gap 10 --out "${out}/val_pairs" > /dev/null
python3 - "${out}/val_pairs" <<'PY'
import pathlib, sys
for f in pathlib.Path(sys.argv[1]).glob("*.txt"):
    forward, backward = [], []
    for line in f.read_text().splitlines():
        if not line.strip():
            continue
        src, dst, *v = line.split()
        m = [float(x) for x in v]  # 3x4 row-major [R | t]; the inverse is [R^T | -R^T t]
        R = [m[0:3], m[4:7], m[8:11]]
        t = [m[3], m[7], m[11]]
        Rt = [[R[c][r] for c in range(3)] for r in range(3)]
        ti = [-sum(Rt[r][c] * t[c] for c in range(3)) for r in range(3)]
        forward.append(line.strip())
        backward.append(" ".join([dst, src] + ["%.12g" % x for r in range(3) for x in Rt[r] + [ti[r]]]))
    f.write_text("\n".join(forward + backward) + "\n")  # forward then reversed: --shard 0/4 takes both
PY
rows=()
for ck in "$@"; do
  name=$(basename "$ck" .pt)
  "$HDMNET" eval --dataset kitti --root "$data" --pairs-dir "${out}/val_pairs" --sequences "$SEQUENCES" --methods hdmnet \
    --model "$ck" --shard 0/4 \
    --no-progress --threads 2 --out "${out}/$name" > /dev/null
  rows+=("$(python3 -c "import json,sys; m=json.load(open(sys.argv[1]))['methods']['hdmnet']
print('%.4f %.4f %.4f %s' % (m['recall'], m['rte_mean_m'] or 1e9, m['rre_mean_deg'] or 1e9, sys.argv[2]))" \
    "${out}/$name/summary.json" "$ck")")
done
echo "recall rte_mean_m rre_mean_deg checkpoint"
printf '%s\n' "${rows[@]}" | sort -k1,1gr -k2,2g
