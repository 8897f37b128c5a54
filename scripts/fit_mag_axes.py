#!/usr/bin/env python3
"""Which axes does a dataset's magnetometer have? Fits m_S' = R_BN m_N + b by least squares over
a time window, for every signed permutation of the sensor's axes, against a recorded attitude
(the dataset's onboard_ekf0, roll/pitch/yaw 3-2-1 of the body x forward, y right, z down in
north/east/down), and prints the best few with their RMS residual, the field m_N and the hard
iron b. The best one is the value for `dataset.mag_axes` (sensors/dataset_options.h).

    python3 scripts/fit_mag_axes.py ../shared/data/flight_logs/umn_thor_flight75 [T0_S T1_S]

T0_S, T1_S: the window, s after the first magnetometer sample (default: the whole log). Pure
Python, no dependencies; every 10th sample is used.
"""
import bisect
import csv
import itertools
import math
import sys


def rows(path):
    with open(path) as f:
        return [r for r in csv.reader(f) if r and not r[0].startswith("#")]


def r_nb(roll, pitch, yaw):
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return [[cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy],
            [cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy],
            [-sp, sr * cp, cr * cp]]


def solve(a, b):
    n = len(b)
    m = [a[i][:] + [b[i]] for i in range(n)]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(m[r][c]))
        m[c], m[p] = m[p], m[c]
        for r in range(n):
            if r != c:
                f = m[r][c] / m[c][c]
                m[r] = [m[r][k] - f * m[c][k] for k in range(n + 1)]
    return [m[i][n] / m[i][i] for i in range(n)]


def fit(pairs, signs, perm):
    ata = [[0.0] * 6 for _ in range(6)]
    atb = [0.0] * 6
    data = []
    for r_bn, m in pairs:
        mb = [signs[k] * m[perm[k]] for k in range(3)]
        for i in range(3):
            a = r_bn[i] + [1.0 if k == i else 0.0 for k in range(3)]
            for u in range(6):
                atb[u] += a[u] * mb[i]
                for v in range(6):
                    ata[u][v] += a[u] * a[v]
        data.append((r_bn, mb))
    x = solve(ata, atb)
    res = sum((mb[i] - sum(r_bn[i][k] * x[k] for k in range(3)) - x[3 + i]) ** 2
              for r_bn, mb in data for i in range(3))
    return math.sqrt(res / (3 * len(data))), x


def main():
    if len(sys.argv) not in (2, 4):
        sys.exit(__doc__)
    mav0 = sys.argv[1].rstrip("/") + "/mav0"
    mag = [(int(r[0]), [float(x) for x in r[1:4]]) for r in rows(mav0 + "/mag0/data.csv")]
    ekf = [(int(r[0]), [float(x) for x in r[7:10]]) for r in rows(mav0 + "/onboard_ekf0/data.csv")]
    if not mag or not ekf:
        sys.exit(f"{mav0}: no mag0 or onboard_ekf0 samples")
    t_first = mag[0][0]
    t0, t1 = (float(sys.argv[2]), float(sys.argv[3])) if len(sys.argv) == 4 else (-1e18, 1e18)
    t_ekf = [e[0] for e in ekf]
    pairs = []
    for t, m in mag[::10]:
        if not t0 <= (t - t_first) * 1e-9 <= t1:
            continue
        i = bisect.bisect_left(t_ekf, t)
        if i < len(ekf):
            r = r_nb(*ekf[i][1])
            pairs.append(([[r[j][i2] for j in range(3)] for i2 in range(3)], m))
    if len(pairs) < 10:
        sys.exit("fewer than 10 samples in the window")
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product([1, -1], repeat=3):
            res, x = fit(pairs, signs, perm)
            axes = ",".join(("-" if s < 0 else "") + "xyz"[p] for s, p in zip(signs, perm))
            # A signed permutation and its negation fit equally (m and m_N change sign together):
            # the rotation (det +1) is listed first, the reflection after it.
            inversions = sum(1 for i in range(3) for j in range(i + 1, 3) if perm[i] > perm[j])
            det = (-1) ** inversions * signs[0] * signs[1] * signs[2]
            out.append((round(res, 6), det < 0, axes, x))
    out.sort(key=lambda o: (o[0], o[1]))
    out = [(o[0], o[2] + ("" if not o[1] else " (reflection)"), o[3]) for o in out]
    print(f"{len(pairs)} samples; RMS residual, mag_axes, field m_N (north, east, down), hard iron b")
    for res, axes, x in out[:4]:
        print(f"{res:.4f}  {axes:>22}  m_N = ({x[0]:.3f}, {x[1]:.3f}, {x[2]:.3f})  "
              f"b = ({x[3]:.3f}, {x[4]:.3f}, {x[5]:.3f})")
    print(f"as read (x,y,z): {next(o[0] for o in out if o[1] == 'x,y,z'):.4f}")
    print("(the field points down in the northern hemisphere, up in the southern)")


if __name__ == "__main__":
    main()
