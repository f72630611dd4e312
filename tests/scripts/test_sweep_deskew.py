"""scripts/sweep_deskew.py against sweeps built by hand: a raw one, whose firings lie on rays through the sensor, and
one deskewed to its end, whose firings are shifted back by the distance driven until then."""
import math
import os
import struct
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(ROOT, "scripts", "sweep_deskew.py")
FIRINGS, BEAMS, DRIVEN_M = 1000, 8, 0.4  # the car drives 0.4 m along +y during the sweep


def sweep(path, deskewed):
    """Clockwise from the left (azimuth 180 deg, decreasing), walls of a 12-sided room 6-30 m away."""
    with open(path, "wb") as f:
        for i in range(FIRINGS):
            az = math.pi - 2 * math.pi * (i + 0.5) / FIRINGS
            back = DRIVEN_M * (1 - (i + 0.5) / FIRINGS) if deskewed else 0.0
            for b in range(BEAMS):
                r = 6.0 + 3.0 * b + 2.0 * math.sin(5 * az)
                f.write(struct.pack("<4f", r * math.cos(az), r * math.sin(az) - back, -1.0 + 0.3 * b, 0.0))


def row(path):
    """The script's row for one scan: (turns, azimuth at start, start (x, y), end (x, y), rms raw, rms fit)."""
    out = subprocess.run([sys.executable, SCRIPT, "--beams", str(BEAMS), path], check=True, capture_output=True,
                         text=True).stdout
    cells = [c.strip() for c in out.splitlines()[2].split("|")[1:-1]]
    pair = lambda c: tuple(float(v) for v in c.split(","))
    raw, fit = (float(v) for v in cells[6].split("/"))
    return cells[2], float(cells[3]), pair(cells[4]), pair(cells[5]), raw, fit


def test_a_raw_sweep_shows_no_shift_and_a_deskewed_one_the_distance_driven_during_it():
    with tempfile.TemporaryDirectory() as d:
        raw, deskewed = os.path.join(d, "raw.bin"), os.path.join(d, "deskewed.bin")
        sweep(raw, False)
        sweep(deskewed, True)
        turns, azimuth, start, end, rms_raw, rms_fit = row(raw)
        assert (turns, azimuth) == ("clockwise", 180)
        assert max(abs(v) for v in start + end) <= 0.001 and rms_raw <= 0.001
        turns, azimuth, start, end, rms_raw, rms_fit = row(deskewed)
        assert (turns, azimuth) == ("clockwise", 180)
        assert abs(start[0]) <= 0.002 and abs(start[1] + DRIVEN_M) <= 0.002  # 0.4 m back at the start
        assert max(abs(v) for v in end) <= 0.002  # none at the end, the instant it was deskewed to
        assert rms_raw > 0.1 and rms_fit <= 0.002


def test_a_file_that_is_not_points_is_refused_by_name():
    with tempfile.TemporaryDirectory() as d:
        bad = os.path.join(d, "bad.bin")
        with open(bad, "wb") as f:
            f.write(b"\0" * 17)
        r = subprocess.run([sys.executable, SCRIPT, bad], capture_output=True, text=True)
        assert r.returncode != 0 and "bad.bin" in r.stderr
