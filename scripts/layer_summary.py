#!/usr/bin/env python3
"""Per-layer summaries of `layers.csv` files written by experiments/layer_diagnosis/run.sh (layer 3 = coarse, 1 = the
result): each layer's recall (within 2 m / 5 deg), its mean RTE and RRE over the pairs it registered, and more.

  scripts/layer_summary.py LAYERS.csv                                  # one table over every pair
  scripts/layer_summary.py --by-sequence --model M NAME=LAYERS.csv...  # a row per set and sequence
"""
import argparse
import csv
import os
import sys

KINDS = {"00": "residential", "06": "highway", "07": "residential", "14": "rural"}


def layer_stats(rows, layer):
    """The rows of `layer`: (count, registered, mean RTE, mean RRE, median RRE, mean repeatability)."""
    rs = [r for r in rows if r["layer"] == layer]
    ok = [r for r in rs if float(r["rte_m"]) < 2 and float(r["rre_deg"]) < 5]
    mean = lambda xs: sum(xs) / len(xs) if xs else float("nan")
    rre = sorted(float(r["rre_deg"]) for r in ok)
    return (len(rs), len(ok), mean([float(r["rte_m"]) for r in ok]), mean([float(r["rre_deg"]) for r in ok]),
            rre[len(rre) // 2] if rre else float("nan"), mean([float(r["repeatability"]) for r in rs]))


def overall(path):
    rows = list(csv.DictReader(open(path)))
    print(f"{len({r['pair'] for r in rows})} pairs ({path})")
    print("| layer | recall | RTE (m) | RRE (deg) | keypoint repeatability (1 m) |")
    print("|---|---|---|---|---|")
    for layer in "321":
        n, ok, rte, rre, _, rep = layer_stats(rows, layer)
        print("| %s | %.1f%% | %.3f | %.3f | %.1f%% |" % (
            {"3": "3 (coarse)", "2": "2", "1": "1 (result)"}[layer], 100 * ok / max(1, n), rte, rre, rep))
    top = [int(r["coarse_top5_inliers"]) for r in rows if r["layer"] == "3"]
    print("coarse: %.2f of the 5 most confident correspondences within 1 m of the truth, on average"
          % (sum(top) / max(1, len(top))))


def by_sequence(named, model):
    print(f"{model}: each layer's recall, mean RTE (m) / mean RRE (deg) over the pairs it registered (2 m, 5 deg),"
          " and the median RRE, on pairs 10 frames apart.\n")
    print("| pairs | sequence | pairs | layer 3 (coarse) | layer 2 | layer 1 (result) | layer 1: median RRE |")
    print("|---|---|---:|---|---|---|---:|")
    for name, path in named:
        rows = list(csv.DictReader(open(path)))
        seqs = sorted({r["pair"].split("/")[1] for r in rows})
        for seq in seqs + (["all"] if len(seqs) > 1 else []):
            sel = [r for r in rows if seq == "all" or r["pair"].split("/")[1] == seq]
            stats = [layer_stats(sel, layer) for layer in "321"]
            cells = [f"{100 * ok / max(1, n):.0f}%, {rte:.3f} / {rre:.3f}" for n, ok, rte, rre, _, _ in stats]
            label = seq if seq == "all" else f"{seq} ({KINDS.get(seq, '')})"
            print(f"| {name} | {label} | {stats[0][0]} | " + " | ".join(cells) + f" | {stats[2][4]:.3f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("files", nargs="+", help="LAYERS.csv, or NAME=LAYERS.csv with --by-sequence")
    ap.add_argument("--by-sequence", action="store_true")
    ap.add_argument("--model", default="", help="the model's name in the --by-sequence heading")
    args = ap.parse_args()
    if not args.by_sequence:
        for f in args.files:
            overall(f)
        return 0
    named = [f.split("=", 1) for f in args.files]
    if any(len(n) != 2 for n in named):
        sys.exit("--by-sequence takes NAME=LAYERS.csv")
    by_sequence(named, args.model or "the model")
    return 0


if __name__ == "__main__":
    sys.exit(main())
