#!/usr/bin/env python3
"""Is a LiDAR sweep deskewed, and which way does it turn? For scans stored firing by firing (nuScenes' LIDAR_TOP
.bin order: BEAMS consecutive points per firing, in firing order), each firing's returns leave the sensor along one
azimuth. In a raw sweep they lie on a vertical half-plane through the sensor; in a sweep deskewed to one instant
(each point moved into the sensor frame of that instant) every firing is shifted by the distance the car drives
between the firing and that instant, so its returns lie on a half-plane off the origin, the nearer the more
(azimuth = a + s / horizontal range, s the shift across the firing's direction). Fitting s per firing, then a
shift that changes linearly over the sweep, shows a raw sweep (no shift), a deskewed one (a shift that shrinks to
zero at the instant it was deskewed to: at the sweep's end, the shift at its start is the distance driven during
it) and the turning direction (the firings' azimuths over the file).

    scripts/sweep_deskew.py [--beams 32] SCAN.bin [SCAN.bin ...]

Prints a markdown table, one row per scan: its firings, turning direction, first firing's azimuth (degrees;
atan2(y, x) in the file's axes), the fitted shift at the sweep's start and end (metres, the file's axes), and how
far the firings lie off the sensor without a shift (raw) and about the fit."""
import argparse
import math
import os
import struct
import sys


def read_bin(path):
    """x, y, z of a float32 x y z w file."""
    with open(path, "rb") as f:
        data = f.read()
    if len(data) % 16:
        sys.exit(f"sweep_deskew.py: {path}: {len(data)} bytes is not a whole number of 16-byte points")
    return [struct.unpack_from("<3f", data, 16 * i) for i in range(len(data) // 16)]


def fit_firing(points, min_range_m):
    """(azimuth of the firing, its shift across that direction) or None: az = a + s / r by least squares over its
    returns beyond min_range_m (nearer ones are the car and the rays without a return)."""
    rows = []
    for x, y, _ in points:
        r = math.hypot(x, y)
        if r > min_range_m:
            rows.append((math.atan2(y, x), r))
    if len(rows) < 4:
        return None
    ref = max(rows, key=lambda row: row[1])[0]  # unwrap the azimuths around the farthest return's
    az = [ref + math.remainder(a - ref, 2 * math.pi) for a, _ in rows]
    inv = [1.0 / r for _, r in rows]
    n = len(rows)
    mi, ma = sum(inv) / n, sum(az) / n
    sxx = sum((v - mi) ** 2 for v in inv)
    if sxx < 1e-6:
        return None
    s = sum((v - mi) * (a - ma) for v, a in zip(inv, az)) / sxx
    return ma - s * mi, s


def solve(A, b):
    """Least squares by the normal equations (Gaussian elimination with partial pivoting)."""
    n = len(A[0])
    M = [[sum(r[i] * r[j] for r in A) for j in range(n)] + [sum(r[i] * v for r, v in zip(A, b))] for i in range(n)]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(M[r][c]))
        M[c], M[p] = M[p], M[c]
        for r in range(n):
            if r != c:
                f = M[r][c] / M[c][c]
                M[r] = [a - f * v for a, v in zip(M[r], M[c])]
    return [M[i][n] / M[i][i] for i in range(n)]


def sweep_shift(fits):
    """The shift of firing i as a straight line over the sweep, shift(tau) = start + (end - start) tau with tau the
    firing's place in the file (0 .. 1), fitted to every firing's s = -shift_x sin(a) + shift_y cos(a): a shift
    along a firing's own direction moves its returns along it, so each firing sees the component across it, and the
    whole sweep, turning through every direction, sees both. Returns start, end and the RMS of s about the fit."""
    n = len(fits)
    A, b = [], []
    for i, (tau, a, s) in enumerate(fits):
        u, v = -math.sin(a), math.cos(a)
        A.append([u * (1 - tau), v * (1 - tau), u * tau, v * tau])
        b.append(s)
    x0, y0, x1, y1 = solve(A, b)
    rms = math.sqrt(sum((sum(c * w for c, w in zip(row, (x0, y0, x1, y1))) - v) ** 2 for row, v in zip(A, b)) / n)
    return (x0, y0), (x1, y1), rms


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scans", nargs="+")
    ap.add_argument("--beams", type=int, default=32, help="points per firing (32: the HDL-32E)")
    ap.add_argument("--min-range", type=float, default=2.5, help="returns nearer than this (m) are left out")
    args = ap.parse_args()
    print("| scan | firings | turns | azimuth at start (deg) | shift at start x, y (m) | shift at end x, y (m) "
          "| RMS across firings: raw / fit (m) |")
    print("|---|---:|---|---:|---|---|---|")
    for path in args.scans:
        points = read_bin(path)
        firings = len(points) // args.beams
        fits = []
        for i in range(firings):
            f = fit_firing(points[args.beams * i:args.beams * (i + 1)], args.min_range)
            if f:
                fits.append(((i + 0.5) / firings, f[0], f[1]))
        if len(fits) < 8:
            sys.exit(f"sweep_deskew.py: {path}: {len(fits)} firings of {args.beams} points with returns, too few")
        turned = sum(math.remainder(b[1] - a[1], 2 * math.pi) for a, b in zip(fits, fits[1:]))
        start, end, rms = sweep_shift(fits)
        raw = math.sqrt(sum(s * s for _, _, s in fits) / len(fits))
        print(f"| {os.path.basename(path)} | {firings} | {'counter-clockwise' if turned > 0 else 'clockwise'} "
              f"| {math.degrees(math.remainder(fits[0][1], 2 * math.pi)):+.0f} | {start[0]:+.3f}, {start[1]:+.3f} "
              f"| {end[0]:+.3f}, {end[1]:+.3f} | {raw:.3f} / {rms:.3f} |")


if __name__ == "__main__":
    main()
