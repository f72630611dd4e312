#!/usr/bin/env python3
"""The release gate's comparison (scripts/release_model.sh): the network alone on the same validation pairs,
per sequence and spacing (10 frames, the benchmark's, and 1-9), from the pairs.csv of `hdmnet eval` runs.

  scripts/gate.py --out GATE.md CANDIDATE_DIR SHIPPED_DIR [--names candidate,shipped]   # pass or not (exit 3)
  scripts/gate.py --table DIR... [--names a,b,...]                                      # a table of several runs

The candidate passes when its recall is at least the shipped model's on each sequence at each spacing, and its mean
RTE and RRE over the pairs both register are no higher. Only the pairs every run holds are compared.
"""
import argparse
import csv
import sys


def records(folder):
    with open(f"{folder}/pairs.csv") as f:
        return {r["id"]: r for r in csv.DictReader(f) if r["method"] == "hdmnet"}


def cell(pair_id):  # ("06", "10 frames") from "06/000010-000020"
    seq, frames = pair_id.split("/")
    a, b = frames.split("-")
    return seq, "10 frames" if abs(int(b) - int(a)) == 10 else "1-9 frames"


def compare(folders, names):
    runs = [records(f) for f in folders]
    ids = set(runs[0]).intersection(*runs[1:])
    lines = ["| sequence | spacing | pairs | " + " | ".join(f"recall, {n}" for n in names) + " |",
             "|---|---|---|" + "---|" * len(names)]
    recalls = {}
    for key in sorted({cell(i) for i in ids}):
        sel = [i for i in ids if cell(i) == key]
        recalls[key] = [sum(r[i]["success"] == "1" for i in sel) / len(sel) for r in runs]
        lines.append(f"| {key[0]} | {key[1]} | {len(sel)} | " + " | ".join(f"{x:.2%}" for x in recalls[key]) + " |")
    both = [i for i in ids if all(r[i]["success"] == "1" for r in runs)]
    means = [(sum(float(r[i]["rte_m"]) for i in both) / max(1, len(both)),
              sum(float(r[i]["rre_deg"]) for i in both) / max(1, len(both))) for r in runs]
    every = "both" if len(runs) == 2 else "all"
    lines += ["", f"Over the {len(both)} pairs {every} register: " + "; ".join(
        f"{n} RTE {m[0]:.3f} m, RRE {m[1]:.3f} deg" for n, m in zip(names, means)) + "."]
    return lines, recalls, means, len(both)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folders", nargs="+", help="result folders of hdmnet eval over the same pairs")
    ap.add_argument("--names", default="", help="comma-separated names of the runs (default: the folders)")
    ap.add_argument("--out", default="", help="the gate: write the verdict of FOLDERS[0] against FOLDERS[1] here")
    ap.add_argument("--title", default="", help="the gate's first line")
    ap.add_argument("--pairs", default="every 4th validation pair (seed 101, every spacing 1-10 frames)",
                    help="which pairs the runs hold, for the gate's text")
    ap.add_argument("--table", action="store_true", help="print the comparison of every folder, no verdict")
    args = ap.parse_args()
    names = args.names.split(",") if args.names else args.folders
    if len(names) != len(args.folders):
        sys.exit("--names: one name per folder")
    lines, recalls, means, both = compare(args.folders, names)
    if args.table:
        print("\n".join(lines))
        return 0
    if len(args.folders) != 2 or not args.out:
        sys.exit("the gate compares two folders (CANDIDATE SHIPPED) and needs --out")
    ok = all(r[0] >= r[1] for r in recalls.values()) and means[0][0] <= means[1][0] and means[0][1] <= means[1][1]
    # The release gate's wording, as gate.md files have always held it.
    lines = [ln.replace(f"recall, {names[0]}", "recall, candidate").replace(f"recall, {names[1]}", "recall, shipped")
             for ln in lines[:-1]]
    lines += [f"Over the {both} pairs both register: RTE {means[0][0]:.3f} m against {means[1][0]:.3f} m, "
              f"RRE {means[0][1]:.3f} deg against {means[1][1]:.3f} deg.", "",
              "**The candidate passes.**" if ok else "**The candidate does not pass: the shipped model stays.**"]
    text = [args.title, "", f"The network alone, no flag, on {args.pairs}.", ""] + lines
    open(args.out, "w").write("\n".join(text) + "\n")
    print("\n".join(text))
    return 0 if ok else 3


if __name__ == "__main__":
    sys.exit(main())
