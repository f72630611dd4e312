#!/usr/bin/env python3
"""Which of a layer's correspondence errors make its rotation error: residuals against the ground truth, and the
estimate recomputed with parts of them removed.

    scripts/match_residuals.py [--layer 1] [--label TEXT] [--header] PAIRS_DIR VISUALIZE_DIR [VISUALIZE_DIR ...]

Each VISUALIZE_DIR is what `hdmnet visualize --out` wrote for one pair, named SEQ_SRC-DST (matches.csv: every
layer's source keypoints, virtual correspondences and confidences); PAIRS_DIR holds the pairs' ground truth
(`hdmnet pairs` layout: NN.txt per sequence). For the layer's correspondences q_i of source keypoints x_i, the
residual is r_i = q_i - T_gt x_i (target frame). A keypoint is ground when it lies below z = -1.3 m in the source
frame (the sensor 1.73 m above the road). Over the pairs whose estimate is within 5 deg, it prints Markdown rows:
- `residuals`: the confidence-weighted mean vertical residual (m) of the ground keypoints, and of the others ahead of
  the source sensor (forward > 4 m; apart, those the target sensor sees within 1 deg of its top beam, --top-deg, or above)
  and behind it; the weighted lateral spread of the keypoints about the forward axis,
  sqrt(mean (y^2 + z^2)) (m; the lever a vertical residual turns into roll with);
- then the weighted Kabsch estimate's rotation error (mean RRE, and mean / RMS of each axis of its rotation vector,
  degrees: x roll, y pitch, z yaw) from the correspondences as the layer made them, and with parts of their
  residuals set to 0: the vertical ones of non-ground keypoints, those of ground keypoints, the horizontal ones.
The Kabsch here is Horn's quaternion method (the largest eigenvector of his 4x4 matrix, by power iteration), so that
it needs no numpy.
"""
import argparse
import csv
import math
import os
import sys

from error_axes import read_truth, rotation_vector_deg  # the pair lists and the rotation vector, one way


def apply(T, p):
    return [sum(T[i][k] * p[k] for k in range(3)) + T[i][3] for i in range(3)]


def horn(xs, ys, ws):
    """Rigid T (3x4) minimising sum w |T x - y|^2 (Horn 1987, unit quaternions)."""
    W = sum(ws)
    cx = [sum(w * x[i] for x, w in zip(xs, ws)) / W for i in range(3)]
    cy = [sum(w * y[i] for y, w in zip(ys, ws)) / W for i in range(3)]
    S = [[0.0] * 3 for _ in range(3)]
    for x, y, w in zip(xs, ys, ws):
        a = [x[i] - cx[i] for i in range(3)]
        b = [y[i] - cy[i] for i in range(3)]
        for i in range(3):
            for j in range(3):
                S[i][j] += w * a[i] * b[j]
    (sxx, sxy, sxz), (syx, syy, syz), (szx, szy, szz) = S
    N = [[sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
         [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
         [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
         [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz]]
    shift = sum(abs(v) for row in N for v in row)  # makes N + shift I positive definite
    q = [1.0, 0.0, 0.0, 0.0]
    for _ in range(500):
        n = [sum((N[i][j] + (shift if i == j else 0.0)) * q[j] for j in range(4)) for i in range(4)]
        norm = math.sqrt(sum(v * v for v in n))
        q = [v / norm for v in n]
    w, x, y, z = q
    R = [[w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
         [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
         [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z]]
    t = [cy[i] - sum(R[i][k] * cx[k] for k in range(3)) for i in range(3)]
    return [R[i] + [t[i]] for i in range(3)]


def rotation_error_deg(T, G):
    """The rotation vector of R_gt^T R in degrees (x roll, y pitch, z yaw), as error_axes.py splits it."""
    E = [[sum(G[k][i] * T[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    return rotation_vector_deg(E)


VARIANTS = [
    ("as made", lambda q, p, ground: q),
    ("non-ground vertical residuals removed", lambda q, p, ground: q if ground else [q[0], q[1], p[2]]),
    ("ground vertical residuals removed", lambda q, p, ground: [q[0], q[1], p[2]] if ground else q),
    ("horizontal residuals removed", lambda q, p, ground: [p[0], p[1], q[2]]),
]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("pairs")
    ap.add_argument("dirs", nargs="+")
    ap.add_argument("--layer", type=int, default=1)
    ap.add_argument("--label", default="")
    ap.add_argument("--top-deg", type=float, default=2.0,
                    help="the sensor's highest beam (deg; HDL-64E +2): keypoints seen by the target within 1 deg of "
                         "it or above are reported apart")
    ap.add_argument("--axes", choices=["kitti", "nuscenes"], default="kitti",
                    help="the scans' axes: kitti (x forward, y left) or nuscenes (x right, y forward)")
    ap.add_argument("--header", action="store_true")
    a = ap.parse_args()
    truth = read_truth([a.pairs])
    sums = {k: [0.0, 0.0] for k in ("ground", "ahead", "behind", "spread", "top", "below top")}
    errors = [[] for _ in VARIANTS]
    for d in a.dirs:
        name = os.path.basename(os.path.normpath(d))  # SEQ_SRC-DST, as fine_from_truth names the folders
        key = name.replace("_", "/", 1)
        if key not in truth:
            sys.exit("match_residuals.py: no ground truth for %s in %s" % (name, a.pairs))
        G = truth[key]
        xs, qs, ws = [], [], []
        with open(os.path.join(d, "matches.csv")) as f:
            for row in csv.DictReader(f):
                if int(row["layer"]) != a.layer:
                    continue
                xs.append([float(row["source_" + c]) for c in "xyz"])
                qs.append([float(row["target_" + c]) for c in "xyz"])
                ws.append(float(row["confidence"]))
        if not xs:
            sys.exit("match_residuals.py: %s/matches.csv has no layer-%d matches" % (d, a.layer))
        if math.sqrt(sum(v * v for v in rotation_error_deg(horn(xs, qs, ws), G))) > 5:
            continue  # a failed registration: its residuals are not this analysis's subject
        true = [apply(G, x) for x in xs]
        ground = [x[2] < -1.3 for x in xs]
        forward, lateral = (0, 1) if a.axes == "kitti" else (1, 0)
        for x, q, p, w, g in zip(xs, qs, true, ws, ground):
            group = "ground" if g else ("ahead" if x[forward] > 4 else "behind")
            sums[group][0] += w * (q[2] - p[2])
            sums[group][1] += w
            if group == "ahead":
                # Near the top of the target's view its keypoints lie only below: the combination of them, lower.
                top = math.degrees(math.atan2(p[2], math.hypot(p[0], p[1]))) > a.top_deg - 1
                sums["top" if top else "below top"][0] += w * (q[2] - p[2])
                sums["top" if top else "below top"][1] += w
            sums["spread"][0] += w * (x[lateral] ** 2 + x[2] ** 2)
            sums["spread"][1] += w
        for i, (_, change) in enumerate(VARIANTS):
            ys = [change(q, p, g) for q, p, g in zip(qs, true, ground)]
            errors[i].append(rotation_error_deg(horn(xs, ys, ws), G))
    if not errors[0]:
        sys.exit("match_residuals.py: no pair of %d registered within 5 deg" % len(a.dirs))
    label = a.label or "layer %d" % a.layer
    n = len(errors[0])
    if a.header:
        rp = ("roll x (°) | pitch y (°)" if a.axes == "kitti" else "pitch x (°) | roll y (°)")
        print("| pairs | n | correspondences | RRE (°) | %s | yaw z (°) |" % rp)
        print("|---|---:|---|---:|---|---|---|")
    for (name, _), e in zip(VARIANTS, errors):
        rre = sum(math.sqrt(sum(c * c for c in v)) for v in e) / n
        axes = ["%+.3f / %.3f" % (sum(v[i] for v in e) / n, math.sqrt(sum(v[i] ** 2 for v in e) / n)) for i in range(3)]
        print("| %s | %d | %s | %.3f | %s |" % (label, n, name, rre, " | ".join(axes)))
    mean = {k: (s / w if w > 0 else float("nan")) for k, (s, w) in sums.items()}
    print("| %s | %d | residuals: mean vertical (m) of ground %+.3f, of the rest ahead %+.3f (within 1° of the top "
          "beam as the target sees them %+.3f, lower %+.3f) and behind %+.3f; lateral spread %.1f m | | | | |"
          % (label, n, mean["ground"], mean["ahead"], mean["top"], mean["below top"], mean["behind"],
             math.sqrt(mean["spread"])))


if __name__ == "__main__":
    main()
