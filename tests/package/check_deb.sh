#!/usr/bin/env bash
# The Debian package as a user gets it: build it with CPack from this build, check that it holds the tool, the
# libraries, the headers, the CMake package, the Python module and the shipped model (byte-identical to the
# checkout's), then unpack it into a scratch root and use the unpacked files alone:
#   - `hdmnet --version` names the packaged model;
#   - `hdmnet register` on a real KITTI pair of ../shared (skipped, with a message, when ../shared is absent) gives
#     the same T_target_source as this build's `hdmnet register`;
#   - Debian's python3 imports the packaged module and finds the packaged model.
# Usage: check_deb.sh BUILD_DIR SOURCE_DIR HDMNET_CLI PYTHON SHARED_DIR
set -euo pipefail
build=$1 src=$2 cli=$3 python=$4 shared=$5
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
(cd "$work" && cpack -G DEB --config "$build/CPackConfig.cmake" > cpack.log 2>&1) || { cat "$work/cpack.log"; exit 1; }
deb=$(ls "$work"/hdmnet_*.deb)
echo "check_deb: built $(basename "$deb") ($(du -h "$deb" | cut -f1))"
dpkg-deb --info "$deb" > "$work/info.txt"
grep -q "^ Package: hdmnet$" "$work/info.txt" || { cat "$work/info.txt"; echo "not the hdmnet package"; exit 1; }
grep -q "^ Depends: .*libtorch" "$work/info.txt" || { cat "$work/info.txt"; echo "no LibTorch dependency"; exit 1; }
# LibTorch only recommends a BLAS; without OpenBLAS the network runs about 20x slower.
grep -q "^ Depends: .*libopenblas0-openmp" "$work/info.txt" || { cat "$work/info.txt"; echo "no OpenBLAS dependency"; exit 1; }
dpkg-deb --contents "$deb" | awk '{print $NF}' | sed 's|^\./||' > "$work/contents.txt"
missing=0
for f in usr/bin/hdmnet usr/include/hdmnet/version.h usr/include/hdmnet/methods/default_registry.h \
         usr/lib/cmake/hdmnet/hdmnetConfig.cmake usr/lib/cmake/hdmnet/hdmnetTargets.cmake \
         usr/share/hdmnet/models/hdmnet_kitti.pt usr/share/doc/hdmnet/copyright; do
  grep -qx "$f" "$work/contents.txt" || { echo "missing from the package: /$f"; missing=1; }
done
grep -qE '^usr/lib/libhdmnet_core\.(a|so)$' "$work/contents.txt" || { echo "missing: the hdmnet_core library"; missing=1; }
grep -qE '^usr/lib/python3/dist-packages/hdmnet.*\.so$' "$work/contents.txt" ||
  { echo "missing: the Python module in /usr/lib/python3/dist-packages"; missing=1; }
[ "$missing" = 0 ] || exit 1

root="$work/root"
dpkg-deb -x "$deb" "$root"
cmp -s "$root/usr/share/hdmnet/models/hdmnet_kitti.pt" "$src/models/hdmnet_kitti.pt" ||
  { echo "the packaged model differs from models/hdmnet_kitti.pt"; exit 1; }
# The unpacked tool, with no checkout or build folder to fall back on.
version=$(env -u HDMNET_MODEL "$root/usr/bin/hdmnet" --version)
echo "$version"
grep -q "shipped model: $root/usr/share/hdmnet/models/hdmnet_kitti.pt (step " <<< "$version" ||
  { echo "the unpacked hdmnet does not find its packaged model"; exit 1; }
pairs="$shared/data/kitti00/pairs_refined/00.txt"
if [ -f "$pairs" ]; then
  velodyne="$shared/data/kitti00/sequences/00/velodyne"
  env -u HDMNET_MODEL "$root/usr/bin/hdmnet" register "$velodyne/000010.bin" "$velodyne/000000.bin" --json \
    > "$work/packaged.json" 2> "$work/packaged.err" || { cat "$work/packaged.err"; exit 1; }
  env -u HDMNET_MODEL "$cli" register "$velodyne/000010.bin" "$velodyne/000000.bin" --json > "$work/build.json" 2> /dev/null
  "$python" - "$work" <<'PY'
import json, sys
d = sys.argv[1]
a, b = (json.load(open(f"{d}/{n}.json")) for n in ("packaged", "build"))
err = max(abs(x - y) for ra, rb in zip(a["T_target_source"], b["T_target_source"]) for x, y in zip(ra, rb))
assert err < 1e-4, f"the packaged hdmnet gives {a['T_target_source']}, this build {b['T_target_source']}"
print(f"check_deb: the packaged hdmnet registered KITTI 00 10 -> 0 as this build does (valid: {a['valid']})")
PY
else
  echo "check_deb: skipping the registration of a real pair: $pairs is absent (../shared not found)"
fi
# Debian's python3 with the packaged module alone.
PYTHONPATH="$root/usr/lib/python3/dist-packages" HDMNET_MODEL= "$python" - "$root" <<'PY'
import sys, numpy as np
import hdmnet
root = sys.argv[1]
assert hdmnet.__file__.startswith(root), f"imported {hdmnet.__file__}, not the packaged module"
model = hdmnet.shipped_model()
assert model.startswith(root + "/usr/share/hdmnet/models/"), f"the packaged module finds the model at {model!r}"
print(f"check_deb: python3 imports the packaged module, which finds {model}")
PY
