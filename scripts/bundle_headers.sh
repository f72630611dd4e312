#!/usr/bin/env bash
# Copies the header-only dependencies (Eigen, nanoflann, CLI11, nlohmann-json) from this Debian machine into
# third_party_headers/include (git-ignored), for a machine with LibTorch and CMake but no Debian packages (e.g. a
# CUDA machine with PyTorch). There, scripts/build_train_only.sh builds the training tool against them
# (scripts/train_cuda.sh does both). Each library's licence is copied into third_party_headers/licences.
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"
out=third_party_headers/include
rm -rf third_party_headers
mkdir -p "${out}"
cp -r /usr/include/eigen3 "${out}/eigen3"
cp /usr/include/nanoflann.hpp "${out}/"
cp -r /usr/include/CLI "${out}/CLI"
cp -r /usr/include/nlohmann "${out}/nlohmann"
# Their licences travel with them (Debian's copyright files).
mkdir -p third_party_headers/licences
for package in libeigen3-dev libnanoflann-dev libcli11-dev nlohmann-json3-dev; do
  cp "/usr/share/doc/${package}/copyright" "third_party_headers/licences/${package}.copyright"
done
du -sh third_party_headers
