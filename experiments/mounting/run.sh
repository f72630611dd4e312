#!/usr/bin/env bash
# Sensor mounting (docs/guide/your_data.md, experiments/mounting/README.md): the same simulated worlds (seed 7,
# sequences 08-10) seen by the 32-beam HDL-32E in the nuScenes layout (LIDAR_TOP axes: x right, y forward; 40 key
# frames, pairs (k, k+2)) and in the KITTI layout (x forward; 200 scans, every 5th pair (i, i+10)), registered by
# the shipped model (trained in KITTI's axes on HDL-64E scans): nuScenes layout with the mounting (what `eval
# --dataset nuscenes` does), with the mounting ignored (sensor_mounting=kitti), and the KITTI layout. Writes
# OUT/<case>/.
source "$(dirname "${BASH_SOURCE[0]}")/../../scripts/lib/common.sh"
OUT=${OUT:-runs/mounting}
NUS=${NUS:-$DATA_ROOT/sim_nus32}
K32=${K32:-$DATA_ROOT/sim_k32}
[ -d "$NUS/v1.0-sim" ] || "$HDMNET" simulate --out "$NUS" --layout nuscenes --sequences 08-10 --frames 40 --seed 7
[ -f "$K32/poses/10.txt" ] || "$HDMNET" simulate --out "$K32" --layout kitti --sensor hdl32e --sequences 08-10 \
  --frames 200 --seed 7
hdmnet_eval --dataset nuscenes --root "$NUS" --nuscenes-version v1.0-sim --methods hdmnet,hdmnet_robust \
  --out "${OUT}/nuscenes_layout" --threads 2 --title "Simulated HDL-32E, nuScenes layout (LIDAR_TOP axes)"
hdmnet_eval --dataset nuscenes --root "$NUS" --nuscenes-version v1.0-sim --methods hdmnet \
  --method-option hdmnet.sensor_mounting=kitti --out "${OUT}/nuscenes_layout_as_kitti" --threads 2 \
  --title "Simulated HDL-32E, nuScenes layout, mounting ignored"
hdmnet_eval --dataset kitti --root "$K32" --sequences 08-10 --num-points 8192 --shard 0/5 --methods hdmnet \
  --out "${OUT}/kitti_layout" --threads 2 --title "Simulated HDL-32E, KITTI layout, every 5th pair"
