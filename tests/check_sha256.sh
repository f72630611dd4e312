#!/usr/bin/env bash
# Verifies ../shared/data/kitti00 against its SHA256SUMS; exit 77 (ctest: skipped) when the data is absent.
dir="${HDMNET_SHARED_DIR:-$1}/data/kitti00"
if [ ! -f "$dir/SHA256SUMS" ]; then
  echo "../shared is absent (set HDMNET_SHARED_DIR): skipping the checksum test"
  exit 77
fi
cd "$dir" && sha256sum --check --strict SHA256SUMS
