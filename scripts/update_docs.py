#!/usr/bin/env python3
"""The docs' figures and pictures, from the committed result files and the shipped model.

Every table of measured figures in README.md, docs/ and experiments/ sits between two markers:

    <!-- generated {"table": "methods", "runs": ["runs/eval/kitti00"], "methods": ["hdmnet"],
                    "columns": ["rte", "rre", "recall"], "model": "shipped"} -->
    ...filled by this script...
    <!-- end generated -->

and a single figure in prose between `<!-- value {...} -->` and `<!-- end value -->`. The JSON says which result
folders (written by `hdmnet eval`: summary.json, options.json, pairs.csv) the figures come from.

    scripts/update_docs.py                      rewrite the generated parts in place
    scripts/update_docs.py --hdmnet BIN         also redraw the pictures of docs/img from the shipped model
    scripts/update_docs.py --check              fail when a generated part differs from what its result files
                                                give, when a table said to be of the shipped model was measured
                                                with other weights, when a line calls another checkpoint the
                                                shipped one, when a picture was drawn by another model, or when
                                                runs/ tracks files that runs/MANIFEST does not list
    scripts/update_docs.py --check-words        fail when the tree speaks of how the project is developed rather
                                                than of what it is (see WORDS below)

Standard library only (Debian's python3).
"""
import argparse
import csv
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHIPPED_MODEL = "models/hdmnet_kitti.pt"
PICTURES_JSON = "docs/img/pictures.json"
MANIFEST = "runs/MANIFEST"

BLOCK = re.compile(r"(<!-- generated (\{.*?\}) -->\n)(.*?)(<!-- end generated -->)", re.S)
VALUE = re.compile(r"(<!-- value (\{.*?\}) -->)(.*?)(<!-- end value -->)", re.S)


class DocError(Exception):
    pass


# ---------------------------------------------------------------------------------------------------------------
# The shipped model: its id is the training step in its metadata and the FNV-1a 64 hash of its bytes, as
# `hdmnet --version` and the pictures name it (src/model/hdmnet_registration.cpp, model_id).

def fnv1a64(path):
    h = 14695981039346656037
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            for byte in chunk:
                h = ((h ^ byte) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return "fnv1a64:%016x:%d" % (h, os.path.getsize(path))


def checkpoint_metadata(path):
    with zipfile.ZipFile(path) as z:
        name = next(n for n in z.namelist() if n.endswith("/data.pkl"))
        pickle = z.read(name)
    # The metadata is one JSON string in the pickle, right after its key (model/checkpoint.cpp).
    m = re.search(rb"metadataq.X(....)", pickle, re.S)
    if not m:
        raise DocError(f"{path}: no metadata in the checkpoint")
    length = int.from_bytes(m.group(1), "little")
    start = m.end()
    return json.loads(pickle[start:start + length].decode())


def shipped_model():
    path = os.path.join(ROOT, SHIPPED_MODEL)
    fingerprint = current_fingerprint(SHIPPED_MODEL)
    meta = checkpoint_metadata(path)
    return {"path": SHIPPED_MODEL, "fingerprint": fingerprint, "step": meta.get("step"),
            "id": "step %s, %s" % (meta.get("step"), fingerprint.rsplit(":", 1)[0])}


# ---------------------------------------------------------------------------------------------------------------
# Result folders.

_cache = {}


def load_run(run):
    if run in _cache:
        return _cache[run]
    folder = os.path.join(ROOT, run)
    try:
        with open(os.path.join(folder, "summary.json")) as f:
            summary = json.load(f)
        with open(os.path.join(folder, "options.json")) as f:
            options = json.load(f)
    except (OSError, ValueError) as e:
        raise DocError(f"{run}: cannot read its summary.json / options.json: {e}")
    notes = {}
    pairs_csv = os.path.join(folder, "pairs.csv")
    if os.path.exists(pairs_csv):
        with open(pairs_csv, newline="") as f:
            for row in csv.DictReader(f):
                notes.setdefault(row["method"], []).append(row.get("note", ""))
    _cache[run] = (summary, options, notes)
    return _cache[run]


def method_stats(runs, method):
    """One method's figures over one or several result folders (pairs pooled)."""
    acc = {"pairs": 0, "successes": 0, "estimates": 0, "failures": 0, "declined": 0, "declined_failures": 0,
           "rte_sum": 0.0, "rte_sq": 0.0, "rre_sum": 0.0, "rre_sq": 0.0, "time_sum": 0.0, "method_time_sum": 0.0,
           "medians": [], "yaw_kept": 0, "fallback": 0, "label": None, "notes": 0}
    for run in runs:
        summary, _, notes = load_run(run)
        if method not in summary["methods"]:
            raise DocError(f"{run}: has no method '{method}' (it has {', '.join(summary['methods'])})")
        if not summary.get("complete", True):
            raise DocError(f"{run}: the evaluation is not complete")
        m = summary["methods"][method]
        acc["label"] = acc["label"] or m["label"]
        n, s = m["pairs"], m["successes"]
        acc["pairs"] += n
        acc["successes"] += s
        flag = m.get("validity_flag") or {}
        for k in ("estimates", "failures", "declined", "declined_failures"):
            acc[k] += flag.get(k, 0)
        if s:
            for key, mean, std in (("rte", "rte_mean_m", "rte_std_m"), ("rre", "rre_mean_deg", "rre_std_deg")):
                acc[key + "_sum"] += m[mean] * s
                acc[key + "_sq"] += (m[std] ** 2 + m[mean] ** 2) * s
        acc["time_sum"] += m["time_ms_mean"] * n
        acc["method_time_sum"] += m["method_time_ms_mean"] * n
        acc["medians"].append(m["time_ms_median"])
        for note in notes.get(method, []):
            # The robust mode's note: "no hypothesis was valid (... kept ...): ransac fallback" (results before the
            # verification: "... was confident ...").
            if re.match(r"no hypothesis was (valid|confident)", note):
                acc["fallback"] += 1
            if re.match(r"(no hypothesis was (valid|confident) \()?yaw [+-]?[1-9]\d* deg kept", note):
                acc["yaw_kept"] += 1
    return acc


def pct(x):
    v = 100.0 * x
    return "%.0f%%" % v if abs(v - round(v)) < 0.05 else "%.1f%%" % v


def ratio(num, den):
    return pct(num / den) if den else "–"


def mean_std(acc, key):
    s = acc["successes"]
    if not s:
        return None, None
    mean = acc[key + "_sum"] / s
    var = max(acc[key + "_sq"] / s - mean * mean, 0.0)
    return mean, math.sqrt(var)


COLUMNS = {
    "pairs": "pairs", "successes": "successes", "recall": "Recall", "rte": "RTE (m)", "rre": "RRE (°)",
    "rte_mean": "RTE (m)", "rre_mean": "RRE (°)", "time": "Time (ms)", "time_median": "Median time (ms)",
    "method_time": "Method time (ms)", "flag_recall": "failures declined", "flag_precision": "declined that were failures",
    "declined_good": "good results declined", "recall_with_flag": "Recall (declined = failed)",
    "recall_without_flag": "Recall without the flag", "failures": "failures", "declined": "declined",
    "yaw_kept": "yaw hypothesis kept", "fallback": "RANSAC fallback",
}


def cell(acc, column):
    if column == "pairs":
        return str(acc["pairs"])
    if column == "successes":
        return str(acc["successes"])
    if column in ("recall", "recall_with_flag"):
        return ratio(acc["successes"], acc["pairs"])
    if column == "recall_without_flag":
        if not acc["estimates"]:
            return "–"
        return ratio(acc["estimates"] - acc["failures"], acc["pairs"])
    if column in ("rte", "rre", "rte_mean", "rre_mean"):
        mean, std = mean_std(acc, column[:3])
        if mean is None:
            return "–"
        return "%.3f" % mean if column.endswith("_mean") else "%.3f ± %.3f" % (mean, std)
    if column == "time":
        return "%.0f" % (acc["time_sum"] / acc["pairs"])
    if column == "method_time":
        return "%.0f" % (acc["method_time_sum"] / acc["pairs"])
    if column == "time_median":
        if len(acc["medians"]) != 1:
            raise DocError("time_median: a median of pooled runs is not their medians' mean; use one run")
        return "%.0f" % acc["medians"][0]
    if column == "flag_recall":
        return "%d of %d (%s)" % (acc["declined_failures"], acc["failures"], ratio(acc["declined_failures"],
                                                                                   acc["failures"]))
    if column == "flag_precision":
        return ratio(acc["declined_failures"], acc["declined"])
    if column == "declined_good":
        good = acc["estimates"] - acc["failures"]
        bad = acc["declined"] - acc["declined_failures"]
        return "%d of %d (%s)" % (bad, good, ratio(bad, good))
    if column in ("failures", "declined", "yaw_kept", "fallback"):
        return str(acc[column])
    raise DocError(f"unknown column '{column}' (known: {', '.join(COLUMNS)})")


def as_list(runs):
    return runs if isinstance(runs, list) else [runs]


def render_table(spec):
    kind = spec.get("table")
    columns = spec.get("columns", ["rte", "rre", "recall", "time"])
    if kind == "methods":
        runs = spec["runs"]
        names = spec.get("names") or ([None] if len(runs) == 1 else None)
        if names is None or len(names) != len(runs):
            raise DocError("a 'methods' table over several runs needs one name per run ('names')")
        header = ["Method"]
        for name in names:
            header += [COLUMNS[c] if name is None else f"{name}: {COLUMNS[c]}" for c in columns]
        rows = []
        for method in spec["methods"]:
            row = [None]
            for run in runs:
                acc = method_stats(as_list(run), method)
                row[0] = row[0] or acc["label"]
                row += [cell(acc, c) for c in columns]
            rows.append(row)
    elif kind == "runs":
        # rows: [label, run(s)] for the block's "method", or [label, run(s), method]; a label may be a list of cells.
        rows = []
        for row in spec["rows"]:
            label, run = row[0], row[1]
            acc = method_stats(as_list(run), row[2] if len(row) > 2 else spec["method"])
            rows.append(as_list(label) + [cell(acc, c) for c in columns])
        labels = len(rows[0]) - len(columns)
        header = as_list(spec.get("label_header", [""] * labels)) + [COLUMNS[c] for c in columns]
    elif kind == "file":
        with open(os.path.join(ROOT, spec["path"])) as f:
            return f.read().rstrip("\n") + "\n"
    else:
        raise DocError(f"unknown table kind '{kind}' (methods, runs, file)")
    header = spec.get("header", header)
    if len(header) != len(rows[0]):
        raise DocError(f"'header' has {len(header)} cells, the rows {len(rows[0])}")
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    for extra in spec.get("extra_rows", []):
        lines.append("| " + " | ".join(extra) + " |")
    return "\n".join(lines) + "\n"


def render_value(spec):
    acc = method_stats(as_list(spec["run"]), spec["method"])
    return cell(acc, spec["column"])


def runs_of(spec):
    out = []
    for r in spec.get("runs", []):
        out += as_list(r)
    for row in spec.get("rows", []):
        out += as_list(row[1])
    if "run" in spec:
        out += as_list(spec["run"])
    return out


_fingerprints = {}


def models_file(model_path):
    """`model_path` as models/NAME when it is a file of the tree's models/ folder, else None."""
    path = os.path.normpath(model_path if os.path.isabs(model_path) else os.path.join(ROOT, model_path))
    if os.path.dirname(path) != os.path.join(ROOT, "models") or not os.path.isfile(path):
        return None
    return "models/" + os.path.basename(path)


def current_fingerprint(rel_path):
    if rel_path not in _fingerprints:
        _fingerprints[rel_path] = fnv1a64(os.path.join(ROOT, rel_path))
    return _fingerprints[rel_path]


def check_model(spec, where, shipped):
    """A table of the shipped model must come from runs made with the shipped model's bytes, and a table that names
    a file of models/ from runs made with the bytes that file has now (a model released since makes them stale)."""
    model = spec.get("model")
    if model is None:
        raise DocError(f"{where}: the block names no model (\"model\": \"shipped\", a checkpoint path, or \"none\")")
    for run in runs_of(spec):
        _, options, _ = load_run(run)
        for name, opts in options.get("method_options", {}).items():
            if "model_fingerprint" not in opts:
                continue
            if model == "shipped" and opts["model_fingerprint"] != shipped["fingerprint"]:
                raise DocError(f"{where}: says the shipped model, but {run} ran {name} with {opts.get('model')} "
                               f"({opts['model_fingerprint']}, the shipped model is {shipped['fingerprint']})")
            named = models_file(opts.get("model", ""))
            if named and named in model and opts["model_fingerprint"] != current_fingerprint(named):
                raise DocError(f"{where}: {run} ran {name} with an earlier {named} ({opts['model_fingerprint']}; "
                               f"the file is now {current_fingerprint(named)}): measure it again")
    return model


def parse_spec(text, where):
    try:
        return json.loads(text)
    except ValueError as e:
        raise DocError(f"{where}: the marker's JSON does not parse: {e}")


def line_of(text, pos):
    return text.count("\n", 0, pos) + 1


def regenerate(path, text, shipped, errors):
    def filled_by(render):
        def fill(m):
            where = f"{path}:{line_of(text, m.start())}"
            try:
                spec = parse_spec(m.group(2), where)
                check_model(spec, where, shipped)
                return m.group(1) + render(spec) + m.group(4)
            except (DocError, KeyError) as e:
                errors.append(f"{where}: {e}")
                return m.group(0)
        return fill

    return VALUE.sub(filled_by(render_value), BLOCK.sub(filled_by(render_table), text))


# ---------------------------------------------------------------------------------------------------------------
# The files: README, docs and the experiments' READMEs.

def doc_files():
    out = [os.path.join(ROOT, "README.md")]
    for top in ("docs", "experiments"):
        for dirpath, _, files in os.walk(os.path.join(ROOT, top)):
            out += [os.path.join(dirpath, f) for f in sorted(files) if f.endswith(".md")]
    return sorted(out)


def rel(path):
    return os.path.relpath(path, ROOT)


SHIPPED_OK = re.compile(r"(not|never|no longer|was|were|previously|formerly|before it was|un)( the)?[ -]?shipped|"
                        r"shipped (before|earlier|until)", re.I)
# Names that contain the word without claiming anything: a folder (runs/shipped/), a script.
SHIPPED_NAMES = re.compile(r"[\w./-]*shipped[\w./-]*/[\w./-]*|\w+_shipped_\w*|shipped_model\(\)")


def check_shipped_claims(path, text, shipped, errors):
    """No line may call a checkpoint other than the shipped one 'shipped'."""
    for number, line in enumerate(text.splitlines(), 1):
        line = SHIPPED_NAMES.sub("", line)
        if "shipped" not in line.lower() or SHIPPED_OK.search(line):
            continue
        for m in re.finditer(r"\bsteps? (\d[\d,]*)", line):
            step = int(m.group(1).replace(",", ""))
            if step != shipped["step"]:
                errors.append(f"{rel(path)}:{number}: calls step {step} shipped; the shipped model is step "
                              f"{shipped['step']} ({shipped['id']}): {line.strip()[:160]}")


# ---------------------------------------------------------------------------------------------------------------
# Pictures: drawn by `hdmnet demo` with the shipped model, whose id their titles name; pictures.json records it.

def redraw_pictures(hdmnet, shipped):
    with tempfile.TemporaryDirectory() as out:
        env = dict(os.environ, OMP_WAIT_POLICY=os.environ.get("OMP_WAIT_POLICY", "PASSIVE"))
        cmd = [hdmnet, "demo", "--model", os.path.join(ROOT, SHIPPED_MODEL), "--out", out]
        print("drawing:", " ".join(cmd), flush=True)
        subprocess.run(cmd, check=True, env=env, cwd=ROOT)
        record = {"model": shipped["id"], "model_fingerprint": shipped["fingerprint"],
                  "command": "hdmnet demo --model models/hdmnet_kitti.pt", "pictures": {}}
        for name, target in (("registration.png", "demo_registration.png"), ("keypoints.png", "demo_keypoints.png"),
                             ("table.md", "demo_table.md")):
            dest = os.path.join(ROOT, "docs", "img", target)
            shutil.copyfile(os.path.join(out, name), dest + ".tmp")
            os.replace(dest + ".tmp", dest)
            record["pictures"][target] = "hdmnet demo: " + name
    write_atomically(os.path.join(ROOT, PICTURES_JSON), json.dumps(record, indent=2) + "\n")


def check_pictures(shipped, errors):
    path = os.path.join(ROOT, PICTURES_JSON)
    try:
        with open(path) as f:
            record = json.load(f)
    except (OSError, ValueError) as e:
        errors.append(f"{PICTURES_JSON}: cannot read it ({e}); run scripts/update_docs.py --hdmnet build/bin/hdmnet")
        return
    if record.get("model_fingerprint") != shipped["fingerprint"]:
        errors.append(f"{PICTURES_JSON}: the pictures were drawn by {record.get('model')}, not by the shipped "
                      f"model ({shipped['id']}); run scripts/update_docs.py --hdmnet build/bin/hdmnet")
    for name in record.get("pictures", {}):
        if not os.path.exists(os.path.join(ROOT, "docs", "img", name)):
            errors.append(f"{PICTURES_JSON}: lists docs/img/{name}, which is missing")


# ---------------------------------------------------------------------------------------------------------------
# runs/: only what the docs cite and the live run's resume files are tracked, all listed in runs/MANIFEST.

def manifest():
    with open(os.path.join(ROOT, MANIFEST)) as f:
        return {line.split("#")[0].strip() for line in f if line.split("#")[0].strip()}


LINK = re.compile(r"\]\(([^)#\s]+)")


def linked_run_files(path, text):
    """Files under runs/ that a document links to (relative links, resolved from the document's folder)."""
    out = set()
    for m in LINK.finditer(text):
        target = os.path.normpath(os.path.join(os.path.dirname(path), m.group(1)))
        name = rel(target)
        if name.startswith("runs/") and os.path.splitext(name)[1]:
            out.add(name)
    return out


def check_manifest(cited_runs, errors, linked=()):
    try:
        listed = manifest()
    except OSError as e:
        errors.append(f"{MANIFEST}: {e}")
        return
    for run in sorted(cited_runs):
        for name in ("summary.json", "options.json"):
            f = f"{run}/{name}"
            if f not in listed:
                errors.append(f"{MANIFEST}: the docs cite {run}, but {f} is not listed")
    for f in sorted(linked):
        if f not in listed:
            errors.append(f"{MANIFEST}: the docs link to {f}, which is not listed")
    for f in sorted(listed):
        if not os.path.exists(os.path.join(ROOT, f)):
            errors.append(f"{MANIFEST}: lists {f}, which does not exist")
    if os.path.isdir(os.path.join(ROOT, ".git")) and shutil.which("git"):
        tracked = subprocess.run(["git", "-C", ROOT, "ls-files", "runs"], capture_output=True, text=True,
                                 check=True).stdout.split()
        for f in sorted(set(tracked) - listed - {MANIFEST}):
            errors.append(f"{MANIFEST}: git tracks {f}, which the manifest does not list")


# ---------------------------------------------------------------------------------------------------------------
# The words check: the project speaks of what it is, not of how it was developed.

# Each pattern is written so that it does not match itself (a character class inside the word), and the message
# names what was found rather than repeating it.
WORDS = [
    r"\bs[e]ssions?\b(?! *=)",
    r"\bi[s]sues? *#?\d+",
    r"(?<![\w&])#\d{1,3}\b(?![\w.-])",
    r"\b(l[e]nt|l[e]nds?|l[e]nding)\b",
    r"\$O[U]T\b",
    r"\bc[a]rry\b",
    r"\bw[o]rk(ing)? (days?|periods?)\b",
    r"\bc[l]osing note\b",
    r"\bd[u]plicates --change\b",
]
WORDS_MESSAGE = "speaks of how the project is made rather than what it is"
WORDS_SKIP_DIRS = {".git", "runs", "third_party_headers", "gpu_data", "data"}
WORDS_SUFFIXES = (".md", ".cpp", ".h", ".hpp", ".in", ".txt", ".cmake", ".sh", ".py", ".json", "Makefile", "run")


def words_files():
    out = []
    if os.path.isdir(os.path.join(ROOT, ".git")) and shutil.which("git"):
        files = subprocess.run(["git", "-C", ROOT, "ls-files", "--cached", "--others", "--exclude-standard"],
                               capture_output=True, text=True, check=True).stdout.split("\n")
    else:
        files = []
        for dirpath, dirnames, names in os.walk(ROOT):
            dirnames[:] = [d for d in dirnames if d not in WORDS_SKIP_DIRS and not d.startswith("build")]
            files += [rel(os.path.join(dirpath, n)) for n in names]
    for f in files:
        if not f or f.split("/")[0] in WORDS_SKIP_DIRS or f.startswith("build"):
            continue
        if not f.endswith(WORDS_SUFFIXES):
            continue
        if f.startswith("tests/fixtures/") and not f.endswith(".md"):
            continue
        out.append(f)
    return sorted(out)


def check_words(errors):
    patterns = [re.compile(p, re.I) for p in WORDS]
    for f in words_files():
        path = os.path.join(ROOT, f)
        if not os.path.isfile(path):
            continue
        with open(path, errors="replace") as fh:
            for number, line in enumerate(fh, 1):
                for pattern in patterns:
                    m = pattern.search(line)
                    if m:
                        errors.append(f"{f}:{number}: '{m.group(0)}' {WORDS_MESSAGE}: {line.strip()[:160]}")


# ---------------------------------------------------------------------------------------------------------------

def write_atomically(path, text):
    tmp = path + ".tmp-update-docs"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="verify only; exit 1 on any difference")
    parser.add_argument("--check-words", action="store_true", help="verify the words of the tree only")
    parser.add_argument("--hdmnet", help="the hdmnet tool, to redraw docs/img from the shipped model")
    parser.add_argument("--root", help="the source tree (default: the one this script is in)")
    args = parser.parse_args()
    if args.root:
        global ROOT
        ROOT = os.path.abspath(args.root)

    errors = []
    if args.check_words:
        check_words(errors)
        for e in errors:
            print(e, file=sys.stderr)
        print(f"update_docs: words: {len(words_files())} files, {len(errors)} problems")
        return 1 if errors else 0

    shipped = shipped_model()
    if args.hdmnet and not args.check:
        redraw_pictures(args.hdmnet, shipped)
    changed, cited, linked, blocks = [], set(), set(), 0
    for path in doc_files():
        with open(path) as f:
            text = f.read()
        for m in list(BLOCK.finditer(text)) + list(VALUE.finditer(text)):
            blocks += 1
            try:
                cited.update(runs_of(json.loads(m.group(2))))
            except ValueError:
                pass
        linked |= linked_run_files(path, text)
        new = regenerate(rel(path), text, shipped, errors)
        check_shipped_claims(path, new, shipped, errors)
        if new != text:
            changed.append(rel(path))
            if not args.check:
                write_atomically(path, new)
    check_pictures(shipped, errors)
    check_manifest(cited, errors, linked)
    if args.check:
        for f in changed:
            errors.append(f"{f}: a generated figure differs from its result files; run scripts/update_docs.py")
    for e in errors:
        print(e, file=sys.stderr)
    verb = "differ" if args.check else "rewritten"
    print(f"update_docs: shipped model {shipped['id']}; {blocks} generated parts from {len(cited)} result folders; "
          f"{len(changed)} files {verb}; {len(errors)} problems")
    return 1 if errors else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except DocError as e:
        print(f"update_docs: {e}", file=sys.stderr)
        sys.exit(1)
