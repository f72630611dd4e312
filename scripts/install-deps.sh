#!/usr/bin/env bash
# Installs every build and run dependency of hdmnet from Debian 12's own packages.
# Idempotent: packages already present are skipped, and apt is not touched when nothing is missing.
source "$(dirname "${BASH_SOURCE[0]}")/lib/common.sh"

packages=(
  # build-essential brings dpkg-dev, whose dpkg-shlibdeps `make deb` uses for the package's dependencies.
  build-essential cmake pkg-config ninja-build git clang-format
  libeigen3-dev libnanoflann-dev libcli11-dev nlohmann-json3-dev
  libspdlog-dev libfmt-dev libgtest-dev libgmock-dev libbenchmark-dev
  libtorch-dev libgloo-dev libopen3d-dev libcairo2-dev libembree-dev liblzf-dev
  # Checkpoints are read whole, CRC-checked, before LibTorch reads them (src/model/pickle_check.h).
  libzip-dev
  # The Python module (import hdmnet) and its tests.
  python3-dev pybind11-dev python3-numpy python3-pytest
  # The readers' libFuzzer targets (scripts/run_fuzzers.sh): clang with libFuzzer, the sanitizers and its OpenMP.
  clang-14 libclang-rt-14-dev libomp-14-dev
  # libtorch-dev only *recommends* a BLAS; without OpenBLAS its matrix products run ~20x slower.
  libopenblas0-openmp libopenblas-openmp-dev
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
