#!/usr/bin/env bash
# Trains HDMNet on a CUDA machine for MINUTES minutes (docs/guide/training.md): resumes a run (RUN, by default the
# long run runs/long_b) with the long run's flags as one process on the GPU, on a compact copy of the training data,
# and writes the continued run to OUT/<run name>, to be copied back and resumed where the run lives.
#
# The CUDA machine needs CUDA, CMake, python3 and PyTorch (whose LibTorch the build uses), but no Debian packages and
# no Embree (there is no simulator there): the header-only libraries and the data are packed where they are and
# copied over with the source tree. Two machines, four steps:
#   scripts/train_cuda.sh pack    on the machine with the data and the Debian packages: third_party_headers/ (the
#                                 header-only libraries, 8 MB) and gpu_data/ (FRAMES consecutive scans of each of
#                                 SEQUENCES, voxelised as the loader would and xz-compressed: 66 scans, about 20 MB);
#                                 prints the size of the tree with both (MAX_MIB=N refuses more than N MiB)
#   (copy the source tree with third_party_headers/ and gpu_data/ to the CUDA machine)
#   scripts/train_cuda.sh build   on the CUDA machine: unpacks the scans and builds the training-only hdmnet against
#                                 PyTorch's LibTorch (scripts/build_train_only.sh), both in WORK
#   scripts/train_cuda.sh train   on the CUDA machine: MINUTES of training from RUN/last.pt, written to OUT/<run name>
#   scripts/train_cuda.sh run     build, then train; DEVICE=cpu runs both on the CPU (a check of the whole script)
# Afterwards, where the run lives: copy OUT/<run name>/{last.pt,train_log.jsonl} into RUN and resume it there (the long
# run: MAX_HOURS=h experiments/long_run/run.sh).
#
# The build took 19 min on a 2-core machine busy training (expect a few minutes on a many-core one). The packed data
# is a small set: 11 consecutive scans (every spacing 1-10 once) of 6 training sequences (residential, urban, highway,
# urban and the rural 11-12). It suits minutes of training, not hours, and it validates nothing (--val-sequences
# none): the run's next resume on the full data chooses best.pt afresh.
#   MINUTES=8 scripts/train_cuda.sh run
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
mode=${1:-}
DATA=${DATA:-$DATA_ROOT/sim_train}
PACKED=${PACKED:-gpu_data}
SEQUENCES=${SEQUENCES:-"00 01 03 05 11 12"}
FRAMES=${FRAMES:-11}
RUN=${RUN:-runs/long_b}
DEVICE=${DEVICE:-cuda}
MINUTES=${MINUTES:-8}
OUT=${OUT:-/tmp/hdmnet_train_cuda/out}
WORK=${WORK:-/tmp/hdmnet_train_cuda/work}
MAX_MIB=${MAX_MIB:-0}  # pack: refuse a tree with both folders larger than this (0: no limit)
name=$(basename "$RUN")

case "$mode" in
  pack)
    need "$DATA/poses" DATA
    bash scripts/bundle_headers.sh
    rm -rf third_party_headers/include/eigen3/unsupported  # not used by hdmnet: 3 MB less to copy
    rm -rf "$PACKED"
    for s in $SEQUENCES; do
      mkdir -p "$PACKED/sequences/$s/velodyne" "$PACKED/poses"
      cp "$DATA/sequences/$s/calib.txt" "$PACKED/sequences/$s/"
      head -n "$FRAMES" "$DATA/sequences/$s/times.txt" > "$PACKED/sequences/$s/times.txt"
      head -n "$FRAMES" "$DATA/poses/$s.txt" > "$PACKED/poses/$s.txt"
      for ((i = 0; i < FRAMES; ++i)); do
        f=$(printf %06d.bin "$i")
        # Voxelised as the loader voxelises (0.3 m, one original point per voxel): the same input, a sixth the size.
        "$HDMNET" convert "$DATA/sequences/$s/velodyne/$f" "$PACKED/sequences/$s/velodyne/$f" --voxel 0.3 > /dev/null
        xz -9 "$PACKED/sequences/$s/velodyne/$f"
      done
    done
    du -sh third_party_headers "$PACKED"
    tree=$(git ls-files -z | xargs -0 du -cb | tail -1 | cut -f1)
    packed=$(du -sb third_party_headers "$PACKED" | awk '{ s += $1 } END { print s }')
    total=$((tree + packed))
    echo "$HDMNET_SCRIPT: the tree and both folders: $((total / 1048576)) MiB"
    if [ "$MAX_MIB" -gt 0 ] && [ "$total" -ge $((MAX_MIB * 1048576)) ]; then
      echo "$HDMNET_SCRIPT: more than MAX_MIB=$MAX_MIB MiB: pack fewer SEQUENCES or FRAMES" >&2
      exit 1
    fi
    ;;
  build)
    if [ ! -d "$PACKED/poses" ]; then
      echo "$HDMNET_SCRIPT: $PACKED/ not found: run '$HDMNET_SCRIPT pack' where the data is" >&2
      exit 1
    fi
    t0=$(date +%s)
    rm -rf "$WORK"
    mkdir -p "$WORK"
    cp -r "$PACKED" "$WORK/data"
    # xz when the machine has it, else Python's lzma (PyTorch's machines have Python).
    if command -v xz > /dev/null; then
      find "$WORK/data" -name '*.xz' -exec xz -d {} +
    else
      python3 - "$WORK/data" <<'PY'
import lzma, pathlib, sys
for p in pathlib.Path(sys.argv[1]).rglob("*.xz"):
    p.with_suffix("").write_bytes(lzma.decompress(p.read_bytes()))
    p.unlink()
PY
    fi
    scripts/build_train_only.sh "$WORK/build" > "$WORK/build.log" 2>&1 || { tail -30 "$WORK/build.log"; exit 1; }
    echo "$HDMNET_SCRIPT: unpacked and built in $(($(date +%s) - t0)) s"
    ;;
  train)
    if [ ! -x "$WORK/build/bin/hdmnet" ]; then
      echo "$HDMNET_SCRIPT: no build in $WORK: run '$HDMNET_SCRIPT build' first" >&2
      exit 1
    fi
    need "$RUN/last.pt" RUN
    t0=$(date +%s)
    mkdir -p "${OUT}/$name"
    # A copy of the run folder (the checkpoint, its options and its log) continues in OUT, so that RUN stays as it was.
    cp "$RUN/last.pt" "$RUN/options.json" "$RUN/train_log.jsonl" "${OUT}/$name/"
    train_sequences=$(echo "$SEQUENCES" | tr ' ' ',')
    threads=$(nproc)
    # The long run's flags (experiments/long_run/run.sh) as one process: 4 pairs a step, as its 2 ranks x 2.
    status=0
    "$WORK/build/bin/hdmnet" train --device "$DEVICE" --stage full --root "$WORK/data" \
      --train-sequences "$train_sequences" --val-sequences none --gap 10 --min-gap 1 --gap-share 0.5 --batch-size 4 \
      --lr 0.0005 --lr-step-epochs 50 --descriptor-loss nce --full-matching-weight 1 --augment-yaw-deg 20 \
      --augment-reverse --train-detector --epochs 1000 --max-steps-per-epoch 200 --checkpoint-every 50 \
      --log-every 10 --threads "$threads" --loader-threads 4 --max-hours "$(awk "BEGIN { print $MINUTES / 60 }")" \
      --resume --out "${OUT}/$name" > "${OUT}/train.out" 2>&1 || status=$?
    tail -5 "${OUT}/train.out"
    # Stopping at --max-hours is the planned end (exit 75: "stopped before the last epoch").
    [ "$status" -eq 0 ] || [ "$status" -eq 75 ] || { echo "$HDMNET_SCRIPT: train exited $status" >&2; exit "$status"; }
    grep '"type":"train"' "${OUT}/$name/train_log.jsonl" | tail -1
    echo "$HDMNET_SCRIPT: trained in $(($(date +%s) - t0)) s; copy ${OUT}/$name/{last.pt,train_log.jsonl} into $RUN"
    ;;
  run)
    bash scripts/train_cuda.sh build
    bash scripts/train_cuda.sh train
    ;;
  *)
    echo "usage: $HDMNET_SCRIPT pack | build | train | run   (see the header)" >&2
    exit 2
    ;;
esac
