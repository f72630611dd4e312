"""scripts/error_axes.py and scripts/match_residuals.py against known transforms: errors built by hand, with the axis
and the size each script must find."""
import math
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPTS = os.path.join(ROOT, "scripts")


def rotation(axis, deg):
    """Rotation by deg about axis 0 (x), 1 (y) or 2 (z)."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = [[1.0 if a == b else 0.0 for b in range(3)] for a in range(3)]
    R[i][i], R[i][j], R[j][i], R[j][j] = c, -s, s, c
    return R


def compose(R, t, A):
    """(R, t) after the 3x4 A."""
    return [[sum(R[i][k] * A[k][j] for k in range(3)) + (t[i] if j == 3 else 0.0) for j in range(4)]
            for i in range(3)]


def text(T):
    return " ".join("%.12g" % T[i][j] for i in range(3) for j in range(4))


def gt(k):
    """A pair's ground truth: 7-8 m forward, a small yaw."""
    return compose(rotation(2, 1.0 + k), [7.0 + 0.1 * k, 0.2, -0.05], [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]])


def run(*args):
    return subprocess.run([sys.executable] + list(args), check=True, capture_output=True, text=True).stdout


def write_pairs(tmp, keys):
    pairs = tmp / "pairs"
    pairs.mkdir()
    with open(pairs / "00.txt", "w") as f:
        for k, (src, dst) in enumerate(keys):
            f.write("%d %d %s\n" % (src, dst, text(gt(k))))
    return pairs


def test_error_axes_finds_a_pitch_bias_and_a_slip(tmp_path):
    keys = [(0, 10), (1, 11), (2, 12), (3, 13)]
    pairs = write_pairs(tmp_path, keys)
    results = tmp_path / "results"
    results.mkdir()
    rows = ["id,method,T_target_source"]
    for k, (src, dst) in enumerate(keys):
        # The estimate: the truth after a pitch of +0.2 deg in the source frame (R = R_gt E), and 0.1 m along x.
        G = gt(k)
        E = rotation(1, 0.2)
        R = [[sum(G[i][m] * E[m][j] for m in range(3)) for j in range(3)] for i in range(3)]
        T = [R[i] + [G[i][3] + (0.1 if i == 0 else 0.0)] for i in range(3)]
        rows.append("00/%06d-%06d,hdmnet,%s" % (src, dst, text(T)))
        rows.append("00/%06d-%06d,other,%s" % (src, dst, text(G)))
    (results / "pairs.csv").write_text("\n".join(rows) + "\n")
    out = run(os.path.join(SCRIPTS, "error_axes.py"), "--method", "hdmnet", "--label", "x", str(results), str(pairs))
    cells = [c.strip() for c in out.strip().strip("|").split("|")]
    assert cells[:4] == ["x", "4", "0.100", "0.200"]
    assert cells[4] == "+0.000 / 0.000"  # roll
    assert cells[5] == "+0.200 / 0.200"  # pitch: a bias, mean = RMS
    assert cells[6] == "+0.000 / 0.000"  # yaw
    assert cells[7] == "+0.100 / 0.100"  # along x
    exact = run(os.path.join(SCRIPTS, "error_axes.py"), "--method", "other", str(results), str(pairs))
    assert exact.split("|")[4].strip() == "0.000"


def test_match_residuals_finds_the_tilt_made_by_vertical_residuals(tmp_path):
    keys = [(0, 10), (1, 11)]
    pairs = write_pairs(tmp_path, keys)
    dirs = []
    for k, (src, dst) in enumerate(keys):
        d = tmp_path / ("00_%06d-%06d" % (src, dst))
        d.mkdir()
        lines = ["layer,source_x,source_y,source_z,target_x,target_y,target_z,confidence"]
        G = gt(k)
        for i in range(-20, 21, 2):
            for j in range(-10, 11, 4):
                for z in (-1.7, 0.5, 3.0):  # the ground and two heights of walls
                    x = [float(i), float(j), z]
                    q = [sum(G[a][m] * x[m] for m in range(3)) + G[a][3] for a in range(3)]
                    if z > -1.3:
                        q[2] -= 0.004 * x[0]  # non-ground matches lower ahead, higher behind: a tilt about y
                    lines.append("1,%g,%g,%g,%.9g,%.9g,%.9g,1" % tuple(x + q))
        (d / "matches.csv").write_text("\n".join(lines) + "\n")
        dirs.append(str(d))
    out = run(os.path.join(SCRIPTS, "match_residuals.py"), "--label", "x", str(pairs), *dirs).strip().split("\n")
    rows = {r.split("|")[3].strip(): [c.strip() for c in r.strip().strip("|").split("|")] for r in out}
    made = rows["as made"]
    pitch = float(made[5].split("/")[0])
    assert pitch > 0.05  # dz = -theta x: a positive pitch
    assert float(made[4].split("/")[1]) < 1e-3 and float(made[6].split("/")[1]) < 1e-3  # no roll, no yaw
    assert float(rows["non-ground vertical residuals removed"][3]) < 1e-3
    assert abs(float(rows["ground vertical residuals removed"][5].split("/")[0]) - pitch) < 1e-3
    summary = [r for r in out if "residuals: mean vertical" in r][0]
    assert "of ground +0.000" in summary
