#!/usr/bin/env python3
"""Converts the B records of an IGC flight log into a TUM pose file for `from_file`.

An IGC log has positions only (WGS-84 latitude/longitude and GNSS altitude, here every 1-4 s),
so this script synthesises what the simulator needs:

* positions in a local NED frame (x north, y east, z down, m) tangent at the first kept record
  (spherical earth of radius 6371 km; the error is far below the log's metre resolution over the
  tens of km of a glider flight);
* a C1 cubic Hermite interpolant (Catmull-Rom tangents) resampled every --dt-s seconds, whose
  analytic velocity and acceleration (averaged over --accel-window-s against the log's
  quantisation) give the attitude of coordinated flight with zero sideslip (math.md eq. 8.1):
  x_B along v_N, z_B opposite to the part of the specific force a_N - g_N normal to x_B.

The output is in the simulator's default convention (sim.trajectory.frame = ned, body FRD):
`t_s x y z qx qy qz qw`, time from the first kept record. Use a knot spacing of about the
resampling interval or more (sim.trajectory.file_smoothing_knot_s), and lift the flight with
sim.trajectory.file_lift_m if the log's altitudes should not be taken as heights above the
simulated ground (z = 0 is the first kept record's altitude).

Usage: igc_to_tum.py IN.igc OUT.txt [--start-s S] [--duration-s D] [--dt-s 0.5]
"""
import argparse
import math
import sys

EARTH_R_M = 6371000.0
G = 9.81


def parse_b_records(path):
    """(t_s, lat_deg, lon_deg, alt_m) of the valid B records, time unwrapped over midnight."""
    out = []
    day = 0.0
    last = None
    with open(path, encoding="latin-1") as f:
        for n, line in enumerate(f, 1):
            if not line.startswith("B") or len(line) < 35:
                continue
            try:
                t = int(line[1:3]) * 3600 + int(line[3:5]) * 60 + int(line[5:7])
                lat = int(line[7:9]) + int(line[9:14]) / 60000.0
                if line[14] == "S":
                    lat = -lat
                lon = int(line[15:18]) + int(line[18:23]) / 60000.0
                if line[23] == "W":
                    lon = -lon
                valid = line[24] == "A"
                alt = float(int(line[30:35]))  # GNSS altitude above the ellipsoid/geoid, m
            except ValueError as e:
                sys.exit(f"{path}:{n}: bad B record ({e})")
            if not valid:
                continue
            if last is not None and t + day < last:
                day += 86400.0
            ts = t + day
            if last is not None and ts <= last:
                continue  # repeated epoch
            last = ts
            out.append((ts, lat, lon, alt))
    return out


def hermite(p0, p1, m0, m1, h, s):
    """Cubic Hermite on one interval of length h at s in [0, 1]: value, d/dt, d²/dt²."""
    s2, s3 = s * s, s * s * s
    h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
    d00, d10, d01, d11 = 6 * s2 - 6 * s, 3 * s2 - 4 * s + 1, -6 * s2 + 6 * s, 3 * s2 - 2 * s
    e00, e10, e01, e11 = 12 * s - 6, 6 * s - 4, -12 * s + 6, 6 * s - 2
    val = [h00 * a + h10 * h * c + h01 * b + h11 * h * d for a, b, c, d in zip(p0, p1, m0, m1)]
    vel = [(d00 * a + d10 * h * c + d01 * b + d11 * h * d) / h for a, b, c, d in zip(p0, p1, m0, m1)]
    acc = [(e00 * a + e10 * h * c + e01 * b + e11 * h * d) / (h * h)
           for a, b, c, d in zip(p0, p1, m0, m1)]
    return val, vel, acc


def normalize(v):
    n = math.sqrt(sum(x * x for x in v))
    return [x / n for x in v]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def quaternion_from_columns(x, y, z):
    """q (x, y, z, w) of the rotation whose columns are x, y, z (R_NB)."""
    r = [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]]
    tr = r[0][0] + r[1][1] + r[2][2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        return ((r[2][1] - r[1][2]) / s, (r[0][2] - r[2][0]) / s, (r[1][0] - r[0][1]) / s, s / 4)
    if r[0][0] > r[1][1] and r[0][0] > r[2][2]:
        s = math.sqrt(1.0 + r[0][0] - r[1][1] - r[2][2]) * 2
        return (s / 4, (r[0][1] + r[1][0]) / s, (r[0][2] + r[2][0]) / s, (r[2][1] - r[1][2]) / s)
    if r[1][1] > r[2][2]:
        s = math.sqrt(1.0 + r[1][1] - r[0][0] - r[2][2]) * 2
        return ((r[0][1] + r[1][0]) / s, s / 4, (r[1][2] + r[2][1]) / s, (r[0][2] - r[2][0]) / s)
    s = math.sqrt(1.0 + r[2][2] - r[0][0] - r[1][1]) * 2
    return ((r[0][2] + r[2][0]) / s, (r[1][2] + r[2][1]) / s, s / 4, (r[1][0] - r[0][1]) / s)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("igc")
    ap.add_argument("out")
    ap.add_argument("--start-s", type=float, default=0.0, help="skip this long after the first fix")
    ap.add_argument("--duration-s", type=float, default=0.0, help="keep this long (0: all)")
    ap.add_argument("--dt-s", type=float, default=0.5, help="output sample interval, s")
    ap.add_argument("--accel-window-s", type=float, default=8.0,
                    help="acceleration averaging window for the attitude, s")
    ap.add_argument("--min-speed-mps", type=float, default=5.0,
                    help="refuse a kept span slower than this (on the ground: no attitude)")
    a = ap.parse_args()

    recs = parse_b_records(a.igc)
    if len(recs) < 4:
        sys.exit(f"{a.igc}: fewer than 4 valid B records")
    t0 = recs[0][0] + a.start_s
    t1 = t0 + a.duration_s if a.duration_s > 0 else recs[-1][0]
    # Keep one record either side for the tangents.
    kept = [r for r in recs if t0 - 8 <= r[0] <= t1 + 8]
    if len(kept) < 4:
        sys.exit(f"{a.igc}: fewer than 4 records in [{a.start_s}, {a.start_s + a.duration_s}] s")
    lat0, lon0, alt0 = kept[0][1], kept[0][2], kept[0][3]
    coslat = math.cos(math.radians(lat0))
    ts = [r[0] for r in kept]
    ps = [[math.radians(r[1] - lat0) * EARTH_R_M, math.radians(r[2] - lon0) * EARTH_R_M * coslat,
           -(r[3] - alt0)] for r in kept]
    n = len(ps)
    ms = []
    for i in range(n):
        j0, j1 = max(0, i - 1), min(n - 1, i + 1)
        ms.append([(ps[j1][k] - ps[j0][k]) / (ts[j1] - ts[j0]) for k in range(3)])

    samples = []  # (t, p, v, a)
    t = max(t0, ts[0])
    i = 0
    while t <= min(t1, ts[-1]):
        while i + 1 < n - 1 and ts[i + 1] <= t:
            i += 1
        h = ts[i + 1] - ts[i]
        p, v, acc = hermite(ps[i], ps[i + 1], ms[i], ms[i + 1], h, (t - ts[i]) / h)
        samples.append((t, p, v, acc))
        t += a.dt_s
    half = max(0, int(round(a.accel_window_s / a.dt_s / 2)))
    with open(a.out, "w") as f:
        f.write("# t_s x_N y_N z_N qx qy qz qw  (NED, body FRD; coordinated flight from "
                f"{a.igc.split('/')[-1]}, start {a.start_s} s)\n")
        for k, (t, p, v, _) in enumerate(samples):
            lo, hi = max(0, k - half), min(len(samples) - 1, k + half)
            acc = [sum(samples[j][3][c] for j in range(lo, hi + 1)) / (hi - lo + 1) for c in range(3)]
            speed = math.sqrt(sum(x * x for x in v))
            if speed < a.min_speed_mps:
                sys.exit(f"{a.igc}: speed {speed:.1f} m/s at {t - recs[0][0]:.0f} s is below "
                         f"--min-speed-mps (on the ground?); choose another --start-s")
            x = normalize(v)
            f_n = [acc[0], acc[1], acc[2] - G]  # specific force a - g, g = (0, 0, G) in NED
            dot = sum(fx * xx for fx, xx in zip(f_n, x))
            z = normalize([-(fc - dot * xc) for fc, xc in zip(f_n, x)])
            y = cross(z, x)
            q = quaternion_from_columns(x, y, z)
            f.write(f"{t - t0:.3f} {p[0]:.3f} {p[1]:.3f} {p[2]:.3f} "
                    f"{q[0]:.9f} {q[1]:.9f} {q[2]:.9f} {q[3]:.9f}\n")


if __name__ == "__main__":
    main()
