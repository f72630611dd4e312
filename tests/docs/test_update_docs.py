"""scripts/update_docs.py on a small tree of its own: the tables it writes against figures computed here by hand,
and each check failing on the fault it is there to catch."""
import json
import os
import subprocess
import sys
import zipfile

import pytest

SCRIPT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts", "update_docs.py")


def fnv1a64(data):
    h = 14695981039346656037
    for byte in data:
        h = ((h ^ byte) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return "fnv1a64:%016x:%d" % (h, len(data))


def write_checkpoint(path, step):
    """A zip laid out as a torch archive whose pickle holds the metadata string as the trainer writes it."""
    meta = json.dumps({"step": step, "trained": True}).encode()
    pickle = b"\x80\x02}q\x00(X\x08\x00\x00\x00metadataq\x01X" + len(meta).to_bytes(4, "little") + meta + b"q\x02u."
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("archive/data.pkl", pickle)
    with open(path, "rb") as f:
        return fnv1a64(f.read())


def method(pairs, successes, rte, rre, time_ms, failures, declined, declined_failures):
    return {"label": "HDMNet", "pairs": pairs, "successes": successes, "recall": successes / pairs,
            "rte_mean_m": rte[0], "rte_std_m": rte[1], "rre_mean_deg": rre[0], "rre_std_deg": rre[1],
            "time_ms_mean": time_ms, "time_ms_median": time_ms, "method_time_ms_mean": time_ms - 10,
            "validity_flag": {"estimates": pairs, "failures": failures, "declined": declined,
                              "declined_failures": declined_failures}}


def write_run(root, name, m, fingerprint):
    d = os.path.join(root, "runs", name)
    os.makedirs(d)
    with open(os.path.join(d, "summary.json"), "w") as f:
        json.dump({"complete": True, "methods": {"hdmnet": m}}, f)
    with open(os.path.join(d, "options.json"), "w") as f:
        json.dump({"method_options": {"hdmnet": {"model": "models/hdmnet_kitti.pt",
                                                 "model_fingerprint": fingerprint}}}, f)


@pytest.fixture
def tree(tmp_path):
    root = str(tmp_path)
    os.makedirs(os.path.join(root, "models"))
    os.makedirs(os.path.join(root, "docs", "img"))
    fp = write_checkpoint(os.path.join(root, "models", "hdmnet_kitti.pt"), 10000)
    # 8 of 10 pairs succeed; 3 estimates are wrong, 2 of them declined, and 1 right one declined too.
    write_run(root, "a", method(10, 7, (0.1, 0.02), (0.3, 0.1), 200.4, 3, 3, 2), fp)
    write_run(root, "b", method(30, 30, (0.2, 0.04), (0.5, 0.2), 300.0, 0, 0, 0), fp)
    with open(os.path.join(root, "docs", "img", "pictures.json"), "w") as f:
        json.dump({"model": "step 10000", "model_fingerprint": fp, "pictures": {}}, f)
    with open(os.path.join(root, "runs", "MANIFEST"), "w") as f:
        f.write("# results\n" + "".join(f"runs/{r}/{n}\n" for r in "ab" for n in ("summary.json", "options.json")))
    return root, fp


BLOCK = ('<!-- generated {"table": "runs", "method": "hdmnet", "rows": [["A", "runs/a"], ["A+B", ["runs/a", "runs/b"]]], '
         '"columns": ["pairs", "recall", "recall_without_flag", "rte", "time", "flag_recall", "flag_precision", '
         '"declined_good"], "model": "shipped"} -->\n<!-- end generated -->\n')


def run(root, *args):
    return subprocess.run([sys.executable, SCRIPT, "--root", root, *args], capture_output=True, text=True)


def readme(root, text):
    with open(os.path.join(root, "README.md"), "w") as f:
        f.write(text)


def test_tables_hold_the_figures_of_their_result_files(tree):
    root, _ = tree
    readme(root, "# x\n" + BLOCK + 'It registers <!-- value {"run": "runs/a", "method": "hdmnet", "column": '
                 '"successes", "model": "shipped"} --><!-- end value --> pairs.\n')
    r = run(root)
    assert r.returncode == 0, r.stderr
    text = open(os.path.join(root, "README.md")).read()
    # By hand: A alone: 7/10; without the flag 7/10 right estimates; RTE 0.100 +- 0.020; 2 of 3 failures declined,
    # 2 of the 3 declined were failures, 1 of the 7 right estimates declined.
    assert "| A | 10 | 70% | 70% | 0.100 ± 0.020 | 200 | 2 of 3 (66.7%) | 66.7% | 1 of 7 (14.3%) |" in text
    # A+B pooled: 37/40; RTE mean (7*0.1 + 30*0.2)/37 = 0.181, std from the pooled second moments:
    # E[x^2] = (7*(0.02^2+0.1^2) + 30*(0.04^2+0.2^2))/37, std = sqrt(E[x^2] - mean^2) = 0.0539; time (10*200.4+30*300)/40.
    assert "| A+B | 40 | 92.5% | 92.5% | 0.181 ± 0.054 | 275 | 2 of 3 (66.7%) | 66.7% | 1 of 37 (2.7%) |" in text
    assert "registers <!-- value" in text and "-->7<!-- end value -->" in text
    assert run(root, "--check").returncode == 0


def test_a_figure_edited_by_hand_fails_the_check(tree):
    root, _ = tree
    readme(root, BLOCK)
    assert run(root).returncode == 0
    path = os.path.join(root, "README.md")
    text = open(path).read()
    readme(root, text.replace("| A | 10 | 70%", "| A | 10 | 75%"))
    r = run(root, "--check")
    assert r.returncode == 1 and "differs from its result files" in r.stderr


def test_a_table_of_other_weights_cannot_say_shipped(tree):
    root, _ = tree
    with open(os.path.join(root, "runs", "b", "options.json"), "w") as f:
        json.dump({"method_options": {"hdmnet": {"model": "x.pt", "model_fingerprint": "fnv1a64:0:1"}}}, f)
    readme(root, BLOCK)
    r = run(root, "--check")
    assert r.returncode == 1 and "says the shipped model, but runs/b ran hdmnet with x.pt" in r.stderr


def test_another_step_called_shipped_fails_and_a_denial_passes(tree):
    root, _ = tree
    readme(root, "The shipped model is step 5600.\n")
    r = run(root, "--check")
    assert r.returncode == 1 and "calls step 5600 shipped" in r.stderr
    readme(root, "Step 25800 is not shipped; the shipped model is step 10000.\n")
    assert run(root, "--check").returncode == 0


def test_pictures_of_another_model_and_untracked_results_fail(tree):
    root, _ = tree
    readme(root, "# x\n")
    with open(os.path.join(root, "docs", "img", "pictures.json"), "w") as f:
        json.dump({"model": "step 2000", "model_fingerprint": "fnv1a64:1:2", "pictures": {}}, f)
    r = run(root, "--check")
    assert r.returncode == 1 and "drawn by step 2000" in r.stderr
    with open(os.path.join(root, "runs", "MANIFEST"), "a") as f:
        f.write("runs/c/summary.json\n")
    assert "lists runs/c/summary.json, which does not exist" in run(root, "--check").stderr


def test_the_words_check_finds_how_the_project_was_made(tree):
    root, _ = tree
    # The words are assembled here so that this file does not hold them itself.
    period, borrowed, tracker, out = "ses" + "sion", "le" + "nt", "iss" + "ue 27", "$" + "OUT"
    readme(root, f"Trained in {period} 12 on a {borrowed} machine ({tracker}).\n")
    os.makedirs(os.path.join(root, "src"))
    with open(os.path.join(root, "src", "a.cpp"), "w") as f:
        f.write(f"// the sum of two numbers\nint total = 0;  // written to {out}\n")
    r = run(root, "--check-words")
    assert r.returncode == 1
    for found in (period, borrowed, tracker):
        assert f"README.md:1: '{found}' speaks of how the project is made" in r.stderr
    assert f"src/a.cpp:2: '{out}' speaks of how the project is made" in r.stderr
    assert "src/a.cpp:1:" not in r.stderr


def test_a_table_naming_a_model_file_is_stale_once_the_file_changes(tree):
    root, _ = tree
    old = write_checkpoint(os.path.join(root, "models", "other.pt"), 1)
    write_run(root, "c", method(10, 10, (0.1, 0.0), (0.2, 0.0), 100.0, 0, 0, 0), old)
    with open(os.path.join(root, "runs", "c", "options.json"), "w") as f:
        json.dump({"method_options": {"hdmnet": {"model": "models/other.pt", "model_fingerprint": old}}}, f)
    with open(os.path.join(root, "runs", "MANIFEST"), "a") as f:
        f.write("runs/c/summary.json\nruns/c/options.json\n")
    block = ('<!-- generated {"table": "runs", "method": "hdmnet", "rows": [["C", "runs/c"]], "columns": ["recall"], '
             '"model": "models/other.pt"} -->\n<!-- end generated -->\n')
    readme(root, "# x\n" + block)
    assert run(root).returncode == 0
    assert run(root, "--check").returncode == 0
    write_checkpoint(os.path.join(root, "models", "other.pt"), 2)  # released again: other bytes
    r = run(root, "--check")
    assert r.returncode != 0
    assert "runs/c ran hdmnet with an earlier models/other.pt" in r.stderr and "measure it again" in r.stderr
