#!/usr/bin/env bash
# Copies the header-only dependencies (Eigen, nanoflann, CLI11, nlohmann-json) from this Debian machine into
# third_party_headers/include (git-ignored), for a machine that has LibTorch and CMake but no Debian packages (a lent
# GPU box). There, scripts/build_train_only.sh builds the training tool against them.
set -euo pipefail
cd "$(dirname "$0")/.."
out=third_party_headers/include
rm -rf third_party_headers
mkdir -p "$out"
cp -r /usr/include/eigen3 "$out/eigen3"
cp /usr/include/nanoflann.hpp "$out/"
cp -r /usr/include/CLI "$out/CLI"
cp -r /usr/include/nlohmann "$out/nlohmann"
du -sh third_party_headers
