# The simulated splits of a sensor (scripts/train_for_sensor.sh, scripts/cross_sensor.sh). Source it after common.sh.
#   simulate_split SENSOR ROOT SEED FRAMES SEQUENCES SCENE [--overwrite]
#       one `hdmnet simulate` call, skipped when ROOT already has the poses of the last of SEQUENCES
#   simulate_test_split SENSOR ROOT FRAMES
#       the test split, never trained on: seed 7, sequences 08-10 (mixed scenes) and 14 (rural)
simulate_split() {
  local sensor=$1 root=$2 seed=$3 frames=$4 sequences=$5 scene=$6 last=${5##*[-,]}
  shift 6
  [ -f "$root/poses/$last.txt" ] && return 0
  "$HDMNET" simulate --sensor "$sensor" --out "$root" --seed "$seed" --frames "$frames" --sequences "$sequences" \
    --scene "$scene" --threads "${THREADS:-2}" "$@"
}
simulate_test_split() {
  simulate_split "$1" "$2" 7 "$3" 08-10 mixed
  simulate_split "$1" "$2" 7 "$3" 14 rural --overwrite
}
