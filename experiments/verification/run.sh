#!/usr/bin/env bash
# The valid flag's figures (experiments/verification/README.md):
#   measure    the verification's quantities (verify=measure: nothing declined by them) of hdmnet and hdmnet_icp_fast
#              on simulated validation pairs: sequences 06-07 and the rural 14 of the training data (seed 101),
#              32-beam 06-07 (seed 103, simulated here), and every 8th pair of 06-07 and 14 turned by 30 to 180 deg
#   calibrate  `hdmnet verification` on them: the thresholds (VerificationOptions::calibrated)
#   real       the flag as shipped (verify=on) in every mode (hdmnet, hdmnet_icp, hdmnet_icp_fast, hdmnet_robust) on
#              the real sets of SHARED_DATA, with the source turned by every 30 deg, each with its sensor's model (the
#              KITTI model on KITTI, the HDL-32E model on nuScenes in its own axes: what --sensor nuscenes picks),
#              and the nuScenes scans with the KITTI model too (another sensor's model, in the nuScenes mounting)
#   test       the same on the simulated test split (sequences 08-10, seed 7), unturned
#   table      the flag's precision and recall for failures per set, mode and yaw: OUT/flag.md
#   STAGES="measure calibrate" experiments/verification/run.sh      (default: every stage)
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
MODEL=${MODEL:-models/hdmnet_kitti.pt}
HDL32E_MODEL=${HDL32E_MODEL:-models/hdmnet_hdl32e.pt}
OUT=${OUT:-runs/verification}
THREADS=${THREADS:-2}
STAGES=${STAGES:-"measure calibrate real test table"}
YAWS=${YAWS:-"0 30 60 90 120 150 180 210 240 270 300 330"}
SETS=${SETS:-"kitti00 kitti00_50 nuscenes_lidar_top nuscenes_lidar_top_kitti_model"}  # of the real stage
TRAIN_DATA=${TRAIN_DATA:-$DATA_ROOT/sim_train}
VAL32=${VAL32:-$DATA_ROOT/sim_val32}
TEST_DATA=${TEST_DATA:-$DATA_ROOT/sim0810}
need "$MODEL" MODEL
stage() { [[ " $STAGES " == *" $1 "* ]]; }
measured=(--model "$MODEL" --methods hdmnet,hdmnet_icp_fast --method-option hdmnet.verify=measure
          --method-option hdmnet_icp_fast.verify=measure --threads "$THREADS" --no-progress)
modes=hdmnet,hdmnet_icp,hdmnet_icp_fast,hdmnet_robust

if stage measure; then
  need "$TRAIN_DATA/poses/14.txt" TRAIN_DATA  # experiments/long_run/run.sh simulates it
  [ -f "$VAL32/poses/07.txt" ] ||
    "$HDMNET" simulate --out "$VAL32" --sequences 06-07 --frames 120 --seed 103 --sensor hdl32e --threads 2
  hdmnet_eval --root "$TRAIN_DATA" --sequences 06-07 --gap 10 "${measured[@]}" --out "${OUT}/calibration/val0607"
  hdmnet_eval --root "$TRAIN_DATA" --sequences 14 --gap 10 "${measured[@]}" --out "${OUT}/calibration/rural14"
  hdmnet_eval --root "$VAL32" --sequences 06-07 --gap 10 "${measured[@]}" --out "${OUT}/calibration/beams32"
  for yaw in 30 60 90 120 150 180; do
    hdmnet_eval --root "$TRAIN_DATA" --sequences 06-07,14 --gap 10 --shard 0/8 --source-yaw-deg "$yaw" \
      "${measured[@]}" --out "${OUT}/calibration/yaw$yaw"
  done
fi
if stage calibrate; then
  "$HDMNET" verification "${OUT}"/calibration/*/ | tee "${OUT}/calibration/thresholds.md"
fi

# real SET YAW: every mode on one real set with the source turned by YAW degrees.
real() {
  local set=$1 yaw=$2 model=$MODEL args=()
  local nus=(--root "$SHARED_DATA/nuscenes_lidar_top" --pairs-dir "$SHARED_DATA/nuscenes_lidar_top/pairs" --sequences 91)
  case $set in
    kitti00) args=(--root "$SHARED_DATA/kitti00" --pairs-dir "$SHARED_DATA/kitti00/pairs_refined" --sequences 00) ;;
    kitti00_50) args=(--root "$SHARED_DATA/kitti00_50" --pairs-dir "$SHARED_DATA/kitti00_50/pairs" --sequences 00) ;;
    nuscenes_lidar_top) model=$HDL32E_MODEL args=("${nus[@]}") ;;  # its metadata holds the nuScenes mounting
    nuscenes_lidar_top_kitti_model)
      args=("${nus[@]}" --num-points 8192)
      for m in ${modes//,/ }; do args+=(--method-option "$m.sensor_mounting=nuscenes"); done ;;
  esac
  hdmnet_eval "${args[@]}" --methods "$modes" --model "$model" --source-yaw-deg "$yaw" \
    --threads "$THREADS" --no-progress --out "${OUT}/real/$set/yaw$yaw" --title "$set, source turned by $yaw deg"
}
if stage real; then
  need "$SHARED_DATA/kitti00" SHARED_DATA
  need "$HDL32E_MODEL" HDL32E_MODEL
  for yaw in $YAWS; do
    for set in $SETS; do real "$set" "$yaw"; done
  done
fi
if stage test; then
  [ -f "$TEST_DATA/poses/10.txt" ] ||
    "$HDMNET" simulate --out "$TEST_DATA" --sequences 08-10 --frames 180 --seed 7 --threads 2
  hdmnet_eval --root "$TEST_DATA" --sequences 08-10 --methods "$modes" --model "$MODEL" --threads "$THREADS" \
    --no-progress --out "${OUT}/test/sim0810"
fi
if stage table; then
  {
    echo "**Real scans, each with its sensor's model** (KITTI: the KITTI model; nuScenes: the HDL-32E model)"
    echo
    "$HDMNET" verification --as-recorded --by-yaw "${OUT}"/real/{kitti00,kitti00_50,nuscenes_lidar_top}/yaw*/
    echo
    echo "**Real nuScenes scans with the KITTI model** (another sensor's model, in the nuScenes mounting)"
    echo
    "$HDMNET" verification --as-recorded --by-yaw "${OUT}"/real/nuscenes_lidar_top_kitti_model/yaw*/
    echo
    echo "**Simulated test split** (sequences 08-10, seed 7, unturned)"
    echo
    "$HDMNET" verification --as-recorded "${OUT}"/test/*/
  } | tee "${OUT}/flag.md"
fi
