#!/usr/bin/env bash
# Ships a candidate checkpoint as the KITTI model, models/hdmnet_kitti.pt, only when it is at least as good as the
# shipped one on the simulated validation pairs, and then re-measures everything the docs say of the shipped model.
#
#   1. The gate (about 10 minutes on 2 cores). The candidate and the shipped model, the network alone (no validity
#      flag, no verification), on every 4th validation pair: seed 101, sequences 06-07 (mixed scenes) and 14
#      (rural), at every spacing from 1 to 10 frames (what the long run validates on; the test split and the real
#      scans play no part). The candidate passes when its recall is at least the shipped model's on each of the three
#      sequences, both at the benchmark's spacing (10 frames) and at the shorter ones, and its mean RTE and RRE over
#      the pairs both register are no higher. Otherwise the script stops
#      (exit code 3) and nothing is changed. Each model runs its fine layers as it would ship: the shipped model
#      with its own passes, the candidate with FINE_PASSES (default: its own, else the shipped model's; a training
#      checkpoint stores none, and one pass would put it at a disadvantage it would not ship with).
#   2. The candidate becomes models/hdmnet_kitti.pt; the shipped model is kept as models/hdmnet_kitti.previous.pt
#      until the script ends (restore it with `mv models/hdmnet_kitti.previous.pt models/hdmnet_kitti.pt`).
#   3. Its validity threshold is calibrated with those passes, which are stored with it (scripts/calibrate_validity.sh), and the verification's thresholds are
#      measured for it (experiments/verification/run.sh, stages measure and calibrate). They are code
#      (src/methods/verification.cpp, VerificationOptions::calibrated): when they change, the script stops (exit
#      code 4) for them to be written there and built; `FROM=4 scripts/release_model.sh CANDIDATE.pt` then runs
#      steps 4 and 5 (the candidate is the shipped model by then, so the gate is not run again).
#   4. Every result the docs cite as the shipped model's is measured again: scripts/evaluate_model.sh (runs/eval),
#      experiments/verification/run.sh (runs/verification), experiments/robust_mode/run.sh (runs/robust),
#      experiments/mounting/run.sh (runs/mounting), the real nuScenes scans (runs/eval/nuscenes_lidar_top) and the
#      simulated nuScenes split (runs/paper_tables/nuscenes_sim), and the tables that name the model's file: its rows
#      of scripts/cross_sensor.sh (runs/cross_sensor), experiments/fine_passes/run.sh (runs/fine_passes/kitti) and the
#      KITTI model on the HDL-32E test split (runs/hdl32e/eval_init). About an hour on 2 cores, most of it the
#      verification's turned scans and RANSAC; steps 1-3 take about 25 minutes.
#   5. scripts/update_docs.py --hdmnet rewrites the docs' tables, the model's id and the pictures from the new
#      results; `scripts/update_docs.py --check` must then pass.
# The comparison of step 1 is in RESULTS/gate.md (default runs/release).
#
# Usage: [RESULTS=runs/release] [GATE_ONLY=1] [FROM=4] [FINE_PASSES=N] scripts/release_model.sh CANDIDATE.pt
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
[ $# -eq 1 ] || { sed -n '/^# Usage:/p' "$0" >&2; exit 2; }
candidate=$1
shipped=models/hdmnet_kitti.pt
RESULTS=${RESULTS:-runs/release}
VAL=${VAL:-$DATA_ROOT/sim_train}
GATE_ONLY=${GATE_ONLY:-0}
FROM=${FROM:-1}
THREADS=${THREADS:-2}
export OVERWRITE=1  # every result below is measured afresh: the result folders hold the previous model's
need "$candidate"
need "$shipped"
FINE_PASSES=${FINE_PASSES:-$(model_fine_passes "$candidate")}
FINE_PASSES=${FINE_PASSES:-$(model_fine_passes "$shipped")}
FINE_PASSES=${FINE_PASSES:-1}
[ -f "$VAL/poses/07.txt" ] || "$HDMNET" simulate --out "$VAL" --sequences 00-07 --frames 250 --seed 101 --threads 2
[ -f "$VAL/poses/14.txt" ] ||
  "$HDMNET" simulate --out "$VAL" --sequences 11-14 --frames 250 --seed 101 --scene rural --overwrite --threads 2

if [ "$FROM" -le 3 ]; then  # steps 1-3; FROM=4 goes on after an exit 4
# 1. The gate.
for who in candidate shipped; do
  m=$candidate passes=(--method-option hdmnet.fine_passes="$FINE_PASSES")
  [ "$who" = shipped ] && m=$shipped passes=()  # its own
  eval_validation "$VAL" 4 "$m" "$RESULTS/gate_$who" ${passes[@]+"${passes[@]}"} \
    --title "Validation 06-07 and 14, every spacing, every 4th pair: $(basename "$m")"
done
passed=0
python3 scripts/gate.py --out "$RESULTS/gate.md" --title "# The gate: $candidate against $shipped" \
  "$RESULTS/gate_candidate" "$RESULTS/gate_shipped" || passed=$?
[ "$passed" -eq 0 ] || exit "$passed"
[ "$GATE_ONLY" = 1 ] && exit 0

# 2. The candidate becomes the shipped model. 3. Its validity threshold (calibrate_validity.sh writes it into the
# model, keeping the weights, options and metadata and leaving out a training run's optimizer state), then the
# verification's thresholds.
cp "$shipped" models/hdmnet_kitti.previous.pt
cp "$candidate" "$shipped"
export HDMNET_MODEL=$shipped MODEL=$shipped
FINE_PASSES=$FINE_PASSES scripts/calibrate_validity.sh
thresholds=runs/verification/calibration/thresholds.md
before=$(sed -n 2p "$thresholds")
STAGES="measure calibrate" experiments/verification/run.sh
if [ "$(sed -n 2p "$thresholds")" != "$before" ]; then
  echo "$HDMNET_SCRIPT: the verification's thresholds changed (runs/verification/calibration/thresholds.md):" \
    "write them into src/methods/verification.cpp (VerificationOptions::calibrated), rebuild, and run" \
    "FROM=4 $HDMNET_SCRIPT $candidate" >&2
  exit 4
fi
fi  # steps 1-3
export HDMNET_MODEL=$shipped MODEL=$shipped

# 4. Every result the docs cite as the shipped model's.
scripts/evaluate_model.sh
STAGES="real test table" experiments/verification/run.sh
experiments/robust_mode/run.sh
experiments/mounting/run.sh
nus=$SHARED_DATA/nuscenes_lidar_top
if [ -d "$nus" ]; then
  "$HDMNET" eval --dataset kitti --root "$nus" --sequences 91 --pairs-dir "$nus/pairs" --num-points 8192 \
    --method-option hdmnet.sensor_mounting=nuscenes --method-option hdmnet_icp.sensor_mounting=nuscenes \
    --method-option hdmnet_robust.sensor_mounting=nuscenes \
    --methods hdmnet,hdmnet_icp,hdmnet_robust,icp_p2p,icp_p2pl,fgr,ransac --threads "$THREADS" --overwrite \
    --out runs/eval/nuscenes_lidar_top --title "Real nuScenes LIDAR_TOP, 15 pairs k -> k+2"
fi
[ -d "$DATA_ROOT/sim_nus32/v1.0-sim" ] || "$HDMNET" simulate --layout nuscenes --out "$DATA_ROOT/sim_nus32" \
  --sequences 08-10 --frames 40 --seed 7 --threads 2
"$HDMNET" eval --dataset nuscenes --root "$DATA_ROOT/sim_nus32" --nuscenes-version v1.0-sim \
  --methods hdmnet,hdmnet_icp,icp_p2p,icp_p2pl,fgr,ransac --threads "$THREADS" --overwrite \
  --out runs/paper_tables/nuscenes_sim
scripts/cross_sensor.sh "$shipped"
passes=$(model_fine_passes "$shipped")
MODELS=kitti CHOSEN_kitti=${passes:-1} experiments/fine_passes/run.sh
eval_sensor_test "$shipped" "$DATA_ROOT/sensor_hdl32e/test" nuscenes hdl32e runs/hdl32e/eval_init

# 5. The docs.
python3 scripts/update_docs.py --hdmnet "$HDMNET"
python3 scripts/update_docs.py --check
rm -f models/hdmnet_kitti.previous.pt
echo "$HDMNET_SCRIPT: $candidate is the shipped model; review and commit models/, runs/ and docs/"
