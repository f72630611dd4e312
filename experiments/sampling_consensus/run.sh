#!/usr/bin/env bash
# Does registering one pair on several random samplings and combining the estimates lower the network's error?
# (README.md). The network alone (no flag, no verification) on the KITTI model's simulated validation pairs (06-07
# and the rural 14 of the training data, every 3rd pair at 10 frames) with SEEDS sampling seeds, then
# scripts/combine_samplings.py: each seed alone, and 2..K seeds combined by the mean, the confidence-weighted mean,
# the consensus mean (the estimates within 1 m / 2 deg of the medoid) and the most confident estimate.
#   experiments/sampling_consensus/run.sh          # about 10 minutes on 2 cores
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
MODEL=${MODEL:-models/hdmnet_kitti.pt}
RESULTS=${RESULTS:-runs/sampling_consensus}
SEEDS=${SEEDS:-"0 1 2 3"}
THREADS=${THREADS:-2}
DATA=${DATA:-$DATA_ROOT/sim_train}
need "$MODEL" MODEL
need "$DATA/poses/14.txt" DATA  # experiments/long_run/run.sh simulates it
dirs=()
for s in $SEEDS; do
  hdmnet_eval --dataset kitti --root "$DATA" --sequences 06-07,14 --gap 10 --shard 0/3 \
    --methods hdmnet --model "$MODEL" --method-option hdmnet.min_confidence=0 --method-option hdmnet.verify=off \
    --seed "$s" --threads "$THREADS" --no-progress --out "$RESULTS/seed$s" --title "sampling seed $s" > /dev/null
  dirs+=("$RESULTS/seed$s")
done
"$HDMNET" pairs --root "$DATA" --sequences 06-07,14 --gap 10 --out "$RESULTS/pairs" > /dev/null  # the ground truth
python3 scripts/combine_samplings.py "$RESULTS/pairs" "${dirs[@]}" | tee "$RESULTS/combined.md"
