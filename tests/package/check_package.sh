#!/usr/bin/env bash
# The CMake package as a user meets it: install this build into an empty prefix, build tests/package/consumer
# against it with find_package(hdmnet), and register a pair with it:
#   - with hdmnet (the installed shipped model): the same T_target_source as `hdmnet register --json` of this build;
#   - with icp_p2pl: the known transform the target was made with.
# Usage: check_package.sh BUILD_DIR SOURCE_DIR HDMNET_CLI PYTHON
set -euo pipefail
build=$1 src=$2 cli=$3 python=$4
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build" --prefix "$work/prefix" > "$work/install.log"
[ -f "$work/prefix/share/hdmnet/models/hdmnet_kitti.pt" ] || { echo "the shipped model was not installed"; exit 1; }
gen=()
command -v ninja > /dev/null && gen=(-G Ninja)
cmake -S "$src/tests/package/consumer" -B "$work/build" "${gen[@]}" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" > "$work/configure.log" || { cat "$work/configure.log"; exit 1; }
cmake --build "$work/build" > "$work/build.log" || { cat "$work/build.log"; exit 1; }
# Two scans of a street-like scene, the target moved by a known transform (yaw 2 deg, 0.6 m).
"$python" - "$work" <<'PY'
import sys, numpy as np
rng = np.random.default_rng(7)
k = 15000
g = np.c_[rng.uniform(-40, 40, k), rng.uniform(-40, 40, k), np.full(k, -1.7)]
w1 = np.c_[rng.uniform(-40, 40, k), np.full(k, 9.0), rng.uniform(-1.7, 6, k)]
w2 = np.c_[rng.uniform(-40, 40, k), -12.0 + 0.15 * rng.uniform(-40, 40, k), rng.uniform(-1.7, 6, k)]
p = np.vstack([g, w1, w2])
c, s = np.cos(np.radians(2.0)), np.sin(np.radians(2.0))
T = np.array([[c, -s, 0, 0.6], [s, c, 0, -0.2], [0, 0, 1, 0.0], [0, 0, 0, 1]])
q = p @ T[:3, :3].T + T[:3, 3]
for name, xyz in [("s.bin", p), ("t.bin", q)]:
    np.c_[xyz, np.zeros(len(xyz))].astype(np.float32).tofile(f"{sys.argv[1]}/{name}")
np.savetxt(f"{sys.argv[1]}/T.txt", T)
PY
"$work/build/consumer" hdmnet "$work/s.bin" "$work/t.bin" > "$work/hdmnet.txt"
"$cli" register "$work/s.bin" "$work/t.bin" --json > "$work/cli.json" 2> /dev/null
"$work/build/consumer" icp_p2pl "$work/s.bin" "$work/t.bin" > "$work/icp.txt"
"$python" - "$work" <<'PY'
import json, sys, numpy as np
d = sys.argv[1]
mine, cli = np.loadtxt(f"{d}/hdmnet.txt"), np.array(json.load(open(f"{d}/cli.json"))["T_target_source"])
assert np.abs(mine - cli).max() < 1e-4, f"consumer (hdmnet) {mine} != hdmnet register {cli}"
icp, T = np.loadtxt(f"{d}/icp.txt"), np.loadtxt(f"{d}/T.txt")
err = np.linalg.norm(icp[:3, 3] - T[:3, 3])
assert err < 0.05, f"consumer (icp_p2pl) is {err:.3f} m from the known transform"
print(f"check_package: consumer built with find_package(hdmnet); hdmnet = the CLI's, icp_p2pl {err:.4f} m off")
PY
