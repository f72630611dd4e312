#!/usr/bin/env bash
# Builds the training-only `hdmnet` (info, convert, register, train) against the LibTorch at hand: PyTorch's when
# python3 has torch (e.g. a CUDA machine), else Debian's. For a machine with LibTorch and CMake but no Debian
# packages: the header-only dependencies come from third_party_headers (scripts/bundle_headers.sh) when they are not
# installed. Usage: scripts/build_train_only.sh [BUILD_DIR]
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
build=${1:-build-train}
prefix=()
if python3 -c 'import torch' 2>/dev/null; then
  prefix=(-DCMAKE_PREFIX_PATH="$(python3 -c 'import torch; print(torch.utils.cmake_prefix_path)')")
fi
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DHDMNET_TRAIN_ONLY=ON \
  -DHDMNET_THIRD_PARTY_DIR="$PWD/third_party_headers" "${prefix[@]}"
cmake --build "$build" -j "$(nproc)" --target hdmnet
"$build/bin/hdmnet" --version
