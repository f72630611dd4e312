#!/usr/bin/env python3
"""Split a method's registration errors by axis: is the error a bias (the same sign on every pair) or a spread?

    scripts/error_axes.py [--label TEXT] [--sequences 06,07] [--gap N] [--method NAME] RESULTS_DIR PAIRS_DIR [PAIRS_DIR ...]

RESULTS_DIR holds one evaluation's pairs.csv (`hdmnet eval`; --method picks one of its methods); each PAIRS_DIR holds ground truth as
`hdmnet pairs --out PAIRS_DIR` writes it (NN.txt per sequence: source, target, 3x4 T_target_source), for as many
spacings as the results have. Over the pairs the method registered (RTE < 2 m and RRE < 5 deg, computed here from
T_target_source) it prints one Markdown table row: the count, the mean RTE and RRE, then per axis of the source scan's frame (x forward, y left, z up) the mean and the RMS of
the rotation error's rotation vector (log of R_gt^T R, degrees: x roll, y pitch, z yaw; in nuScenes' axes, --axes
nuscenes, x right is pitch and y forward roll) and of the translation error (t - t_gt, metres). A mean near the RMS is a bias the pairs share; a mean near 0 is noise. --header prints the
table's header first. Pure Python: no numpy.
"""
import argparse
import csv
import math
import os
import sys


def matrix_3x4(values):
    v = [float(x) for x in values]
    return [v[0:4], v[4:8], v[8:12]]


def rotation_vector_deg(R):
    """log(R) as a rotation vector in degrees (R a 3x3 rotation; angles here are far below 180 deg)."""
    cos = max(-1.0, min(1.0, (R[0][0] + R[1][1] + R[2][2] - 1) / 2))
    angle = math.acos(cos)
    w = [R[2][1] - R[1][2], R[0][2] - R[2][0], R[1][0] - R[0][1]]
    s = math.sin(angle)
    k = 0.5 if s < 1e-9 else angle / (2 * s)  # first order near the identity
    return [math.degrees(k * x) for x in w]


def read_truth(dirs):
    truth = {}
    for d in dirs:
        for name in sorted(os.listdir(d)):
            if not name.endswith(".txt"):
                continue
            seq = name[:-4]
            with open(os.path.join(d, name)) as f:
                for line in f:
                    p = line.split()
                    if len(p) >= 14:
                        truth["%s/%06d-%06d" % (seq, int(p[0]), int(p[1]))] = matrix_3x4(p[2:14])
    return truth


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("results")
    ap.add_argument("pairs", nargs="+")
    ap.add_argument("--label", default=None)
    ap.add_argument("--sequences", default="", help="only these sequences (comma-separated)")
    ap.add_argument("--gap", type=int, default=0, help="only pairs this many frames apart (0: all)")
    ap.add_argument("--method", default="", help="only this method's rows (default: every row)")
    ap.add_argument("--axes", choices=["kitti", "nuscenes"], default="kitti",
                    help="the scans' axes, for the header: kitti (x forward, y left) or nuscenes (x right, y forward)")
    ap.add_argument("--header", action="store_true")
    a = ap.parse_args()
    truth = read_truth(a.pairs)
    keep = set(a.sequences.split(",")) if a.sequences else None
    rot, tra = [], []
    with open(os.path.join(a.results, "pairs.csv")) as f:
        for row in csv.DictReader(f):
            seq, frames = row["id"].split("/")
            src, dst = (int(x) for x in frames.split("-"))
            if a.method and row["method"] != a.method:
                continue
            if keep is not None and seq not in keep:
                continue
            if a.gap and abs(dst - src) != a.gap:
                continue
            if not row["T_target_source"]:
                continue
            if row["id"] not in truth:
                sys.exit("error_axes.py: no ground truth for pair %s in %s" % (row["id"], " ".join(a.pairs)))
            G = truth[row["id"]]
            T = matrix_3x4(row["T_target_source"].split())
            # E = R_gt^T R: the error in the source's frame; t - t_gt in the target's.
            E = [[sum(G[k][i] * T[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
            w = rotation_vector_deg(E)
            d = [T[i][3] - G[i][3] for i in range(3)]
            if math.sqrt(sum(x * x for x in d)) >= 2.0 or math.sqrt(sum(x * x for x in w)) >= 5.0:
                continue
            rot.append(w)
            tra.append(d)
    if not rot:
        sys.exit("error_axes.py: no registered pairs in %s with these filters" % a.results)

    def stats(rows, i):
        n = len(rows)
        mean = sum(r[i] for r in rows) / n
        rms = math.sqrt(sum(r[i] ** 2 for r in rows) / n)
        return "%+.3f / %.3f" % (mean, rms)

    if a.header:
        names = (["roll x (°)", "pitch y (°)", "x forward (m)", "y left (m)"] if a.axes == "kitti" else
                 ["pitch x (°)", "roll y (°)", "x right (m)", "y forward (m)"])
        print("| pairs | n | RTE (m) | RRE (°) | %s | %s | yaw z (°) | %s | %s | z up (m) |" % tuple(names))
        print("|---|---:|---:|---:|---|---|---|---|---|---|")
    norm = lambda v: math.sqrt(sum(x * x for x in v))
    cells = ["%.3f" % (sum(norm(v) for v in tra) / len(tra)), "%.3f" % (sum(norm(v) for v in rot) / len(rot))]
    cells += [stats(rot, i) for i in range(3)] + [stats(tra, i) for i in range(3)]
    print("| %s | %d | %s |" % (a.label or a.results, len(rot), " | ".join(cells)))


if __name__ == "__main__":
    main()
