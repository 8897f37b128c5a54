#!/usr/bin/env bash
# Peak resident memory of `vigil run` on a simulated straight_level flight of 10 minutes and of
# 1 hour (camera, IMU, GPS for the scenario's first 30 s), measured with /usr/bin/time -v.
# Target (issue 11): peak(1 h) <= 1.2 x peak(10 min) and <= 150 MB.
# Usage: bench/memory.sh [path/to/vigil] [seed]   (default build/tools/vigil/vigil, seed 101)
set -euo pipefail
VIGIL=${1:-build/tools/vigil/vigil}
SEED=${2:-101}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
peak_kb() {  # duration_s -> peak RSS in kB
  /usr/bin/time -v "$VIGIL" run --scenario straight_level --seed "$SEED" \
    --set sim.trajectory.duration_s="$1" --out "$OUT/run_$1" >"$OUT/log_$1" 2>"$OUT/time_$1" || {
    echo "vigil run failed for duration $1 s:" >&2; cat "$OUT/time_$1" >&2; exit 1; }
  awk -F': ' '/Maximum resident set size/ {print $2}' "$OUT/time_$1"
}
short=$(peak_kb 600)
long=$(peak_kb 3600)
awk -v s="$short" -v l="$long" -v seed="$SEED" 'BEGIN {
  printf "seed %s\n10 min flight: peak RSS %.1f MB\n1 h flight:    peak RSS %.1f MB\n", seed, s / 1024, l / 1024
  printf "ratio 1 h / 10 min: %.2f (target <= 1.2); 1 h absolute target <= 150 MB: %s\n", l / s,
         (l / 1024 <= 150 && l / s <= 1.2) ? "met" : "MISSED"
}'
grep -h -E '"(drift_pct_final|e2d_final_m|status_final|camera_frames)"' "$OUT/run_3600/metrics.json"
