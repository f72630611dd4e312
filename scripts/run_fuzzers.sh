#!/usr/bin/env bash
# The readers' libFuzzer targets (fuzz/): configure and build them with clang into build-fuzz/ (ASan + UBSan), then
# run each for SECONDS_EACH seconds (default 600) from its seeds (fuzz/seeds/<name>/, grown into
# build-fuzz/corpus/<name>/). Crashes, hangs (-timeout TIMEOUT s, default 10), leaks and out-of-memory (-rss_limit_mb)
# stop a target and are left as build-fuzz/findings/<name>/crash-* etc.; copy each into
# tests/fixtures/fuzz_regressions/ so that it becomes a regression test. BUILD_ONLY=1 builds without running (CI).
# TARGETS limits the set.
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
SECONDS_EACH=${SECONDS_EACH:-600}
JOBS=${JOBS:-2}
TARGETS=${TARGETS:-"kitti_bin nuscenes_bin pcd ply pair_list poses calib transform checkpoint checkpoint_pickle"}
mkdir -p build-fuzz
CC=${CC:-clang-14} CXX=${CXX:-clang++-14} cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DHDMNET_BUILD_FUZZERS=ON > build-fuzz/build.log || { tail -20 build-fuzz/build.log; exit 1; }
cmake --build build-fuzz -j "$JOBS" >> build-fuzz/build.log || { grep -A10 "error" build-fuzz/build.log | head -40; exit 1; }
echo "run_fuzzers: built $(ls build-fuzz/bin/fuzz_* | wc -l) targets in build-fuzz/bin"
[ "${BUILD_ONLY:-0}" = 1 ] && exit 0
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
status=0
for t in $TARGETS; do
  corpus=build-fuzz/corpus/$t findings=build-fuzz/findings/$t
  mkdir -p "$corpus" "$findings"
  [ -d "fuzz/seeds/$t" ] && cp -n fuzz/seeds/"$t"/* "$corpus"/ 2>/dev/null || true
  case $t in checkpoint*) export HDMNET_FUZZ_SEED_DIR=$corpus ;; esac
  echo "run_fuzzers: $t for ${SECONDS_EACH} s"
  if ! build-fuzz/bin/fuzz_"$t" "$corpus" -max_total_time="$SECONDS_EACH" -timeout="${TIMEOUT:-10}" -rss_limit_mb=4096 \
       -artifact_prefix="$findings/" -print_final_stats=1 > "build-fuzz/$t.log" 2>&1; then
    echo "run_fuzzers: $t FOUND SOMETHING: see build-fuzz/$t.log and $findings/"
    status=1
  fi
  unset HDMNET_FUZZ_SEED_DIR
  grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb" "build-fuzz/$t.log" | tr '\n' ' '; echo
done
exit $status
