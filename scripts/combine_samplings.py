#!/usr/bin/env python3
"""Combine a method's estimates of the same pairs made on different random samplings (hdmnet eval --seed S).

    scripts/combine_samplings.py PAIRS_DIR RESULTS_DIR [RESULTS_DIR ...]

PAIRS_DIR holds the pairs' ground truth as `hdmnet pairs --out PAIRS_DIR` writes it from the dataset the results were
made on (NN.txt per sequence); each RESULTS_DIR holds one evaluation's pairs.csv, of one method. Prints a
markdown table: each sampling alone, then the first 2..K samplings combined by
- the mean (quaternions sign-aligned, averaged and normalised; translations averaged),
- the confidence-weighted mean,
- the consensus mean: the mean of the estimates within 1 m and 2 deg of the medoid, and
- the most confident estimate,
with the recall (RTE < 2 m and RRE < 5 deg) and the RTE / RRE over the pairs each registers. Pure Python: no numpy.
"""
import csv
import glob
import math
import os
import sys


def matrix_3x4(text):
    v = [float(x) for x in text.split()]
    return [v[0:4], v[4:8], v[8:12]]


def compose(A, B):
    return [[sum(A[i][k] * B[k][j] for k in range(3)) + (A[i][3] if j == 3 else 0.0) for j in range(4)]
            for i in range(3)]


def inverse(A):
    R = [[A[j][i] for j in range(3)] for i in range(3)]
    return [R[i] + [-sum(R[i][k] * A[k][3] for k in range(3))] for i in range(3)]


def errors(T, T_gt):
    """RTE (m) and RRE (deg), as hdmnet eval computes them."""
    E = compose(inverse(T_gt), T)
    cos = max(-1.0, min(1.0, (E[0][0] + E[1][1] + E[2][2] - 1) / 2))
    return math.dist([T[i][3] for i in range(3)], [T_gt[i][3] for i in range(3)]), math.degrees(math.acos(cos))


def quaternion(R):
    w = math.sqrt(max(0.0, 1 + R[0][0] + R[1][1] + R[2][2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + R[0][0] - R[1][1] - R[2][2])) / 2, R[2][1] - R[1][2])
    y = math.copysign(math.sqrt(max(0.0, 1 - R[0][0] + R[1][1] - R[2][2])) / 2, R[0][2] - R[2][0])
    z = math.copysign(math.sqrt(max(0.0, 1 - R[0][0] - R[1][1] + R[2][2])) / 2, R[1][0] - R[0][1])
    return [w, x, y, z]


def rotation(q):
    w, x, y, z = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


def mean(transforms, weights=None):
    if not weights or sum(weights) <= 0:
        weights = [1.0] * len(transforms)
    q0 = quaternion(transforms[0])
    q_sum, t_sum = [0.0] * 4, [0.0] * 3
    for T, w in zip(transforms, weights):
        q = quaternion(T)
        if sum(a * b for a, b in zip(q, q0)) < 0:
            q = [-a for a in q]
        q_sum = [a + w * b for a, b in zip(q_sum, q)]
        t_sum = [a + w * T[i][3] for i, a in enumerate(t_sum)]
    norm = math.sqrt(sum(a * a for a in q_sum))
    R = rotation([a / norm for a in q_sum])
    return [R[i] + [t_sum[i] / sum(weights)] for i in range(3)]


def consensus(transforms):
    def distance(A, B):
        rte, rre = errors(A, B)
        return rte + rre / 2
    medoid = min(transforms, key=lambda A: sum(distance(A, B) for B in transforms))
    near = [T for T in transforms if errors(T, medoid)[0] < 1.0 and errors(T, medoid)[1] < 2.0]
    return mean(near)


def read_ground_truth(pairs_dir):
    """T_target_source of every pair SEQ/SRC-DST of the HRegNet-format lists PAIRS_DIR/SEQ.txt."""
    truth = {}
    for path in sorted(glob.glob(f"{pairs_dir}/*.txt")):
        seq = os.path.splitext(os.path.basename(path))[0]
        with open(path) as f:
            for line in f:
                fields = line.split()
                if fields:
                    truth[f"{seq}/{fields[0]}-{fields[1]}"] = matrix_3x4(" ".join(fields[2:14]))
    return truth


def read_estimates(folder):
    with open(f"{folder}/pairs.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["T_target_source"]]
    if len({r["method"] for r in rows}) > 1:
        sys.exit(f"{folder}/pairs.csv: holds more than one method; give one evaluation of one method per folder")
    return {r["id"]: (matrix_3x4(r["T_target_source"]), float(r["confidence"] or 0), float(r["rte_m"]),
                      float(r["rre_deg"])) for r in rows}


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    truth = read_ground_truth(sys.argv[1])
    runs = [read_estimates(d) for d in sys.argv[2:]]
    ids = sorted(set.intersection(set(truth), *(set(r) for r in runs)))
    if not ids:
        sys.exit(f"no pair is in every folder and in {sys.argv[1]}")
    for p in ids[:20]:  # the ground truth must give the errors the evaluation recorded
        rte, rre = errors(runs[0][p][0], truth[p])
        if abs(rte - runs[0][p][2]) > 1e-3 or abs(rre - runs[0][p][3]) > 1e-2:
            sys.exit(f"{p}: the ground truth of {sys.argv[1]} does not give the errors {sys.argv[2]} recorded")

    print(f"{len(ids)} pairs in all {len(runs)} folders; success: RTE < 2 m and RRE < 5 deg; RTE / RRE over the "
          "pairs each registers")
    print()
    print("| estimate | recall | RTE (m) | RRE (°) |")
    print("|---|---:|---:|---:|")

    def row(name, estimate):
        errs = [errors(estimate(p), truth[p]) for p in ids]
        ok = [(a, b) for a, b in errs if a < 2 and b < 5]
        rte = sum(a for a, _ in ok) / len(ok) if ok else math.nan
        rre = sum(b for _, b in ok) / len(ok) if ok else math.nan
        print(f"| {name} | {len(ok) / len(ids):.1%} | {rte:.4f} | {rre:.4f} |")

    for k, folder in enumerate(sys.argv[2:]):
        row(f"{folder} alone", lambda p, k=k: runs[k][p][0])
    # How far apart two samplings' estimates of one pair are, against how far each is from the truth: if the
    # error were sampling noise, the two would be alike, and a mean of K would divide the error by up to sqrt(K).
    apart = [errors(runs[0][p][0], runs[1][p][0]) for p in ids]
    own = [errors(runs[0][p][0], truth[p]) for p in ids]
    print(f"| {sys.argv[2]} against {sys.argv[3]}: median distance apart | | "
          f"{sorted(a for a, _ in apart)[len(ids) // 2]:.4f} | {sorted(b for _, b in apart)[len(ids) // 2]:.4f} |")
    print(f"| {sys.argv[2]} against the truth: median error | | "
          f"{sorted(a for a, _ in own)[len(ids) // 2]:.4f} | {sorted(b for _, b in own)[len(ids) // 2]:.4f} |")
    for K in range(2, len(runs) + 1):
        picks = lambda p, K=K: [r[p] for r in runs[:K]]
        row(f"mean of {K}", lambda p: mean([e[0] for e in picks(p)]))
        row(f"confidence-weighted mean of {K}", lambda p: mean([e[0] for e in picks(p)], [e[1] for e in picks(p)]))
        row(f"consensus mean of {K}", lambda p: consensus([e[0] for e in picks(p)]))
        row(f"most confident of {K}", lambda p: max(picks(p), key=lambda e: e[1])[0])


if __name__ == "__main__":
    main()
