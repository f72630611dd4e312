#!/usr/bin/env bash
# The robust mode's figures (docs/guide/registering.md, experiments/robust_mode/README.md), on the real KITTI pairs
# of SHARED_DATA (kitti00 pairs_refined, 10 pairs; kitti00_50, 41 pairs):
#   (a) hdmnet, hdmnet_robust and RANSAC in one run per set: recall, and the time ratio robust / RANSAC measured on
#       one machine state;
#   (b) the table of hdmnet and hdmnet_robust with every source turned by 30, 60, ..., 330 deg about its sensor, from
#       the runs of experiments/verification/run.sh (VERIFICATION/real/<set>/yaw<deg>/, every mode at every yaw).
# Writes OUT/{kitti00,kitti00_50}/ and OUT/yaw_sweep.md (the table), and prints the table.
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
MODEL=${MODEL:-models/hdmnet_kitti.pt}
OUT=${OUT:-runs/robust}
THREADS=${THREADS:-2}
YAWS=${YAWS:-"30 60 90 120 150 180 210 240 270 300 330"}
VERIFICATION=${VERIFICATION:-runs/verification}

need "$SHARED_DATA/kitti00" SHARED_DATA
need "$SHARED_DATA/kitti00_50" SHARED_DATA
declare -A root=([kitti00]="$SHARED_DATA/kitti00" [kitti00_50]="$SHARED_DATA/kitti00_50")
declare -A pairs=([kitti00]="$SHARED_DATA/kitti00/pairs_refined" [kitti00_50]="$SHARED_DATA/kitti00_50/pairs")
for set in kitti00 kitti00_50; do
  hdmnet_eval --dataset kitti --root "${root[$set]}" --pairs-dir "${pairs[$set]}" --sequences 00 \
    --methods hdmnet,hdmnet_robust,ransac --model "$MODEL" --out "${OUT}/$set" --threads "$THREADS" \
    --title "Real KITTI 00 ($set)"
done
for yaw in $YAWS; do
  for set in kitti00 kitti00_50; do need "$VERIFICATION/real/$set/yaw$yaw/pairs.csv" VERIFICATION; done
done

python3 - "${OUT}" "$VERIFICATION" $YAWS <<'EOF'
import csv, json, os, sys
out, verification, yaws = sys.argv[1], sys.argv[2], [0] + [int(y) for y in sys.argv[3:]]
def rows(d):
    return list(csv.DictReader(open(os.path.join(d, "pairs.csv"))))
def stats(records, method):
    r = [x for x in records if x["method"] == method]
    ok = sum(x["success"] == "1" for x in r)
    ms = [float(x["time_end_to_end_ms"]) for x in r]
    fallback = sum("fallback" in x.get("note", "") + x.get("error", "") for x in r)
    yaw = sum("yaw" in x.get("note", "") for x in r)
    return len(r), ok, sum(ms) / len(ms), fallback, yaw
lines = ["| source yaw (deg) | pairs | HDMNet recall | robust recall | robust mean time (ms) | yaw hypothesis kept | RANSAC fallback |",
         "|---|---|---|---|---|---|---|"]
total = {}
for yaw in yaws:
    recs = []
    for s in ("kitti00", "kitti00_50"):
        recs += rows(os.path.join(out, s) if yaw == 0 else os.path.join(verification, "real", s, f"yaw{yaw}"))
    n, ok_h, _, _, _ = stats(recs, "hdmnet")
    n_r, ok_r, ms_r, fb, yk = stats(recs, "hdmnet_robust")
    lines.append(f"| {yaw} | {n} | {100 * ok_h / n:.1f}% | {100 * ok_r / n_r:.1f}% | {ms_r:.0f} | {yk} | {fb} |")
    for k, v in (("n", n_r), ("ok", ok_r)):
        total[k] = total.get(k, 0) + v
lines.append(f"| all | {total['n']} | | {100 * total['ok'] / total['n']:.1f}% | | | |")
recs = rows(os.path.join(out, "kitti00")) + rows(os.path.join(out, "kitti00_50"))
n, ok_r, ms_r, fb, _ = stats(recs, "hdmnet_robust")
_, ok_s, ms_s, _, _ = stats(recs, "ransac")
_, ok_h, ms_h, _, _ = stats(recs, "hdmnet")
head = [f"Unturned, one run ({n} pairs): HDMNet {100 * ok_h / n:.1f}% in {ms_h:.0f} ms, robust {100 * ok_r / n:.1f}% in "
        f"{ms_r:.0f} ms, RANSAC {100 * ok_s / n:.1f}% in {ms_s:.0f} ms: robust / RANSAC time = {ms_r / ms_s:.2f}",
        ""]
text = "\n".join(head + lines) + "\n"
open(os.path.join(out, "yaw_sweep.md"), "w").write(text)
print(text)
EOF
