#!/usr/bin/env python3
"""The verification's thresholds (include/hdmnet/methods/verification.h), chosen on evaluations run with
`--method-option METHOD.verify=measure`, and the valid flag they give, scored per result folder.

  scripts/calibrate_verification.py runs/verification/calibration/*/      # choose and score
  scripts/calibrate_verification.py --thresholds 0.5,1.1,1.2,0 DIR...       # score given thresholds
  scripts/calibrate_verification.py --as-recorded --by-yaw runs/verification/real/*/yaw*   # the flag as shipped

A result is reported valid when the method did not decline it (valid = 1 in pairs.csv) and it passes every test:
overlap >= min_overlap, constraint >= min_constraint, slip_ratio < max_slip_ratio, turn_ratio < max_turn_ratio. A
failure is a result outside the success criteria (2 m, 5 deg). The thresholds chosen leave the fewest failures
valid, while the tests decline at most --budget (default 2%) of the successes the method itself kept valid, over
every folder given together.
"""
import argparse
import csv
import glob
import math
import os
import sys

TESTS = ("overlap", "slip_ratio", "turn_ratio", "constraint")


def num(text):
    try:
        return float(text)
    except ValueError:
        return math.nan


def load(folder, methods):
    path = os.path.join(folder, "pairs.csv")
    if not os.path.exists(path):
        sys.exit(f"{path}: no such file (a folder written by hdmnet eval)")
    rows = []
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        if "overlap" not in (reader.fieldnames or []):
            sys.exit(f"{path}: no verification columns (evaluate with --method-option METHOD.verify=measure)")
        for r in reader:
            if methods and r["method"] not in methods:
                continue
            if not r["T_target_source"]:
                continue  # no estimate: nothing to flag
            rows.append({
                "folder": folder, "method": r["method"],
                "failure": not (num(r["rte_m"]) <= 2 and num(r["rre_deg"]) <= 5),
                "method_valid": r["valid"] == "1",
                **{t: num(r[t]) for t in TESTS}})
    return rows


# Each test as VerificationOptions applies it, in the order of the thresholds: whether row r fails it at threshold
# t. A test that was not measured (NaN) does not decline.
FAILS = (
    lambda r, t: r["overlap"] < t,       # min_overlap
    lambda r, t: r["slip_ratio"] >= t,   # max_slip_ratio
    lambda r, t: r["turn_ratio"] >= t,   # max_turn_ratio
    lambda r, t: r["constraint"] < t,    # min_constraint
)


def passes(r, th):
    return r["method_valid"] and not any(fails(r, t) for fails, t in zip(FAILS, th))


def score(rows, th):
    failures = [r for r in rows if r["failure"]]
    successes = [r for r in rows if not r["failure"]]
    valid_failures = sum(passes(r, th) for r in failures)
    declined_successes = sum(not passes(r, th) for r in successes)
    declined = (len(failures) - valid_failures) + declined_successes
    return {"estimates": len(rows), "failures": len(failures), "valid_failures": valid_failures,
            "declined_successes": declined_successes, "successes": len(successes),
            "precision": (len(failures) - valid_failures) / declined if declined else math.nan,
            "recall": (len(failures) - valid_failures) / len(failures) if failures else math.nan}


def candidates(values, low, high, count):
    finite = sorted(v for v in values if math.isfinite(v))
    if not finite:
        return []
    picks = {finite[min(len(finite) - 1, int(q * (len(finite) - 1)))] for q in
             [low + (high - low) * i / (count - 1) for i in range(count)]}
    return sorted(picks)


def choose(rows, budget):
    good = [r for r in rows if not r["failure"]]
    # Candidate cut points among the successes' own values, near the ends where a cut declines few of them.
    overlaps = [0.0] + candidates([r["overlap"] for r in good], 0.0, 0.05, 26)
    slips = candidates([r["slip_ratio"] for r in good], 0.95, 1.0, 26)
    slips = [math.nextafter(s, math.inf) for s in slips] + [math.inf]
    turns = candidates([r["turn_ratio"] for r in good], 0.95, 1.0, 26)
    turns = [math.nextafter(t, math.inf) for t in turns] + [math.inf]
    constraints = [0.0] + candidates([r["constraint"] for r in good], 0.0, 0.03, 7)
    # Bit masks of the rows each threshold declines, so that every combination costs a few integer operations.
    def mask(test):
        m = 0
        for i, r in enumerate(rows):
            if test(r):
                m |= 1 << i
        return m
    method_declined = mask(lambda r: not r["method_valid"])
    failures = mask(lambda r: r["failure"])
    successes = ((1 << len(rows)) - 1) & ~failures
    o_masks, s_masks, t_masks, c_masks = (
        [(v, mask(lambda r, v=v, fails=fails: fails(r, v))) for v in values]
        for fails, values in zip(FAILS, (overlaps, slips, turns, constraints)))
    kept = successes & ~method_declined
    allowed = math.floor(budget * bin(kept).count("1"))
    best = None
    for o, om in o_masks:
        for s, sm in s_masks:
            for t, tm in t_masks:
                base = method_declined | om | sm | tm
                for c, cm in c_masks:
                    declined = base | cm
                    lost = bin(declined & kept).count("1")
                    if lost > allowed:
                        continue
                    missed = bin(failures & ~declined).count("1")
                    key = (missed, lost)
                    if best is None or key < best[0]:
                        best = (key, (o, s, t, c))
    return best[1] if best else (0.0, math.inf, math.inf, 0.0)


def by_yaw_tables(rows, th):
    """Per set and method: a cell per yaw, 'failures valid of failures; successes declined of successes', then the
    flag's precision and recall for failures over every yaw."""
    def set_and_yaw(folder):
        head, tail = os.path.split(folder)
        if not tail.startswith("yaw"):
            return tail, 0
        return os.path.basename(head), int(tail[3:])
    for r in rows:
        r["set"], r["yaw"] = set_and_yaw(r["folder"])
    yaws = sorted({r["yaw"] for r in rows})
    groups = sorted({(r["set"], r["method"]) for r in rows})
    print("Each cell: wrong results reported valid / failures; correct results declined / successes.")
    print()
    print("| set | mode | " + " | ".join(f"{y}°" for y in yaws) + " |")
    print("|---|---|" + "---:|" * len(yaws))
    for st, method in groups:
        cells = []
        for y in yaws:
            g = [r for r in rows if r["set"] == st and r["method"] == method and r["yaw"] == y]
            if not g:
                cells.append("")
                continue
            s = score(g, th)
            cells.append(f"{s['valid_failures']}/{s['failures']}; {s['declined_successes']}/{s['successes']}")
        print(f"| {st} | {method} | " + " | ".join(cells) + " |")
    print()
    print("| set | mode | estimates | failures | wrong and valid | precision | recall | correct declined, yaw 0 | "
          "correct declined, all yaws |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    def share(a, b):
        return f"{a} of {b}" + (f" ({100 * a / b:.1f}%)" if b else "")
    for st, method in groups + [("all", "")]:
        g = [r for r in rows if (st == "all" or (r["set"] == st and r["method"] == method))]
        s, s0 = score(g, th), score([r for r in g if r["yaw"] == 0], th)
        pct = lambda x: "-" if math.isnan(x) else f"{100 * x:.1f}%"
        print(f"| {st} | {method} | {s['estimates']} | {s['failures']} | {s['valid_failures']} | "
              f"{pct(s['precision'])} | {pct(s['recall'])} | {share(s0['declined_successes'], s0['successes'])} | "
              f"{share(s['declined_successes'], s['successes'])} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folders", nargs="+", help="result folders of hdmnet eval (globs allowed)")
    ap.add_argument("--methods", default="", help="comma-separated methods to use (default: every method)")
    ap.add_argument("--budget", type=float, default=0.02, help="share of successes the thresholds may decline")
    ap.add_argument("--thresholds", default="",
                    help="min_overlap,max_slip_ratio,max_turn_ratio,min_constraint to score instead of choosing")
    ap.add_argument("--as-recorded", action="store_true",
                    help="score the valid column as the evaluation recorded it (a run with the verification on)")
    ap.add_argument("--by-yaw", action="store_true",
                    help="folders named SET/yawDEG: one row per set and method, one column per yaw")
    args = ap.parse_args()
    methods = set(filter(None, args.methods.split(",")))
    folders = sorted({os.path.normpath(f) for pattern in args.folders for f in (glob.glob(pattern) or [pattern])})
    rows = [r for f in folders for r in load(f, methods)]
    if not rows:
        sys.exit("no estimates in the folders given")
    if args.as_recorded:
        th = (0.0, math.inf, math.inf, 0.0)
    elif args.thresholds:
        th = tuple(float(x) for x in args.thresholds.split(","))
        if len(th) != 4:
            sys.exit("--thresholds takes four numbers: min_overlap,max_slip_ratio,max_turn_ratio,min_constraint")
    else:
        th = choose(rows, args.budget)
        print(f"chosen on {len(rows)} estimates of {len(folders)} folders (the tests decline at most "
              f"{args.budget:.0%} of the successes the method kept valid):")
    if args.as_recorded:
        print("the valid flag as recorded")
    else:
        print(f"  min_overlap {th[0]:.4f}  max_slip_ratio {th[1]:.4f}  max_turn_ratio {th[2]:.4f}  "
              f"min_constraint {th[3]:.4f}")
    print()
    if args.by_yaw:
        by_yaw_tables(rows, th)
        return
    print("| results | method | estimates | failures | failures valid | successes declined | precision | recall |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    def fmt(x):
        return "-" if math.isnan(x) else f"{100 * x:.1f}%"
    groups = sorted({(r["folder"], r["method"]) for r in rows})
    for folder, method in groups:
        s = score([r for r in rows if r["folder"] == folder and r["method"] == method], th)
        print(f"| {folder} | {method} | {s['estimates']} | {s['failures']} | {s['valid_failures']} | "
              f"{s['declined_successes']} of {s['successes']} | {fmt(s['precision'])} | {fmt(s['recall'])} |")
    s = score(rows, th)
    print(f"| all | | {s['estimates']} | {s['failures']} | {s['valid_failures']} | "
          f"{s['declined_successes']} of {s['successes']} | {fmt(s['precision'])} | {fmt(s['recall'])} |")


if __name__ == "__main__":
    main()
