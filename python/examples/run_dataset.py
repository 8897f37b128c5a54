#!/usr/bin/env python3
"""Runs vigil on a dataset folder (or a simulated scenario), prints the metrics and, when
matplotlib is installed, plots the horizontal track against the truth and the horizontal error
with its 3σ bound.

    PYTHONPATH=build/python python3 python/examples/run_dataset.py ../shared/data/euroc_v101_micro
    PYTHONPATH=build/python python3 python/examples/run_dataset.py --scenario zigzag_level \\
        --seed 3 --set run.duration_s=60 --plot zigzag.png

Without --plot the figure goes to run_dataset.png. Debian: apt-get install python3-matplotlib.
"""
import argparse
import math
import sys

import vigil


def map_axes(g_N):
    """(index, label) of N's axes to draw across and up a map: east and north in NED (gravity
    along +z), x and y in a z-up world such as EuRoC's."""
    if g_N[2] > 0:
        return (1, "east [m]"), (0, "north [m]")
    return (0, "x [m]"), (1, "y [m]")


def print_metrics(result):
    m = result.metrics
    rows = [("flight", m["flight_s"], "s"), ("distance", m["distance_m"], "m"),
            ("drift (final)", m["drift_pct_final"], "%"),
            ("e2d final", m["e2d_final_m"], "m"), ("e2d max", m["e2d_max_m"], "m"),
            ("ATE", m["ate_m"], "m"), ("NEES pos (3 dof)", m["nees_pos_mean"], ""),
            ("real-time factor", m["realtime_factor"], "x")]
    print("%s (seed %d): started from %s, ended %s" % (result.name, result.seed,
                                                       m["init_source"], m["status_final"]))
    for label, value, unit in rows:
        text = "n/a" if not math.isfinite(value) else "%.3f %s" % (value, unit)
        print("  %-20s %s" % (label, text))
    print("  %-20s %d / %d" % ("GPS fixes used/rej.", m["gps_fixes_accepted"],
                               m["gps_fixes_rejected"]))
    print("  %-20s %d" % ("camera frames", m["camera_frames"]))


def plot(result, path):
    try:
        import matplotlib
        matplotlib.use("Agg")  # a file, also without a display
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not found (apt-get install python3-matplotlib): no plot")
        return
    (i, label_i), (j, label_j) = map_axes(result.g_N)
    est, truth, err = result.estimate, result.truth, result.errors
    fig, (ax_track, ax_err) = plt.subplots(1, 2, figsize=(12, 5))
    ax_track.plot([p[i] for p in est["p_NB"]], [p[j] for p in est["p_NB"]], label="estimate")
    if truth["t_ns"]:
        ax_track.plot([p[i] for p in truth["p_NB"]], [p[j] for p in truth["p_NB"]], "--",
                      label="truth")
    ax_track.set_xlabel(label_i)
    ax_track.set_ylabel(label_j)
    ax_track.set_aspect("equal", adjustable="datalim")
    ax_track.legend()
    ax_track.set_title(result.name)
    if err["t_ns"]:
        t0 = err["t_ns"][0]
        t_s = [(t - t0) * 1e-9 for t in err["t_ns"]]
        ax_err.plot(t_s, err["e2d_m"], label="horizontal error")
        ax_err.plot(t_s, [3.0 * math.hypot(s[i], s[j]) for s in err["sigma_p_N"]], ":",
                    label="3σ (horizontal)")
        ax_err.set_xlabel("time [s]")
        ax_err.set_ylabel("[m]")
        ax_err.legend()
    else:
        ax_err.text(0.5, 0.5, "no ground truth", ha="center", transform=ax_err.transAxes)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    print("plot: %s" % path)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("dataset", nargs="?", help="EuRoC/ASL dataset folder")
    parser.add_argument("--scenario", help="simulate this scenario or preset instead")
    parser.add_argument("--seed", type=int, help="simulator seed (default: run.seed)")
    parser.add_argument("--config", action="append", default=[], help="YAML config file")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override one config key, e.g. run.duration_s=60")
    parser.add_argument("--plot", default="run_dataset.png", help="figure file")
    args = parser.parse_args()
    if bool(args.dataset) == bool(args.scenario):
        parser.error("give a dataset folder or --scenario NAME")
    try:
        if args.scenario:
            config = vigil.Config.for_scenario(args.scenario, seed=args.seed, files=args.config,
                                               sets=args.set)
            result = vigil.run_scenario(config)
        else:
            config = vigil.Config(files=args.config, sets=args.set)
            result = vigil.run_dataset(args.dataset, config)
    except vigil.InputError as e:
        print("run_dataset: %s" % e, file=sys.stderr)
        return 2
    print_metrics(result)
    plot(result, args.plot)
    return 0


if __name__ == "__main__":
    sys.exit(main())
