#!/usr/bin/env bash
# Issue 17's rows: the integrity monitor against no monitor on the same flights. Each flight is
# run twice, with the default configuration and with integrity.mode=none, and a Markdown table
# gives per seed the final drift of both, the monitor's false alarms and the seconds of genuine
# GPS it refused, then the means and their ratio.
#   bash bench/monitor_rows.sh SHAPE FIRST_SEED LAST_SEED [BUILD_DIR] [OUT_DIR]
# SHAPE: drone (the real drone path lifted 150 m), drone_x2 (the same at twice the speed),
# drone_slow (half the speed), glider (the real glider's thermal, from GLIDER_FILE: make it with
# scripts/igc_to_tum.py, docs/trajectories.md). Report on seeds 101 and above.
# A drone flight takes ~0.5 s a run, the 600 s glider ~7 s. Extra options: VIGIL_SET="--set k=v".
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
shape=${1:?shape: drone | drone_x2 | drone_slow | glider}
first=${2:?first seed}
last=${3:?last seed}
build=${4:-$root/build}
out=${5:-$root/results/monitor_rows_$shape}
vigil=$build/tools/vigil/vigil
[[ -x $vigil ]] || { echo "no $vigil: build the vigil target first" >&2; exit 2; }
drone=${DRONE_FILE:-$root/../shared/data/trajectories/uzhfpv_outdoor_forward_1.txt}
glider=${GLIDER_FILE:-/tmp/glider_thermal.txt}
case $shape in
  drone | drone_x2 | drone_slow)
    [[ -f $drone ]] || { echo "skipped: $drone is absent" >&2; exit 0; }
    scale=1
    [[ $shape == drone_x2 ]] && scale=2
    [[ $shape == drone_slow ]] && scale=0.5
    flight=(--set "sim.trajectory.file=$drone" --set sim.trajectory.file_lift_m=150
            --set "sim.trajectory.file_speed_scale=$scale")
    ;;
  glider)
    [[ -f $glider ]] || { echo "skipped: $glider is absent (scripts/igc_to_tum.py)" >&2; exit 0; }
    flight=(--set "sim.trajectory.file=$glider" --set sim.trajectory.file_lift_m=200
            --set sim.trajectory.file_smoothing_knot_s=1)
    ;;
  *) echo "unknown shape $shape" >&2; exit 2 ;;
esac
extra=(${VIGIL_SET:-})
mkdir -p "$out"

metrics() {  # metrics FILE: drift false_alarms refused_s
  python3 - "$1" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
print(m["drift_pct_final"], m["gps_false_alarms"], m["gps_refused_s"])
PY
}

echo "| seed | drift, monitor % | drift, none % | false alarms | GPS refused s |"
echo "|---|---|---|---|---|"
sum_on=0 sum_off=0 alarms=0 refused=0 n=0
for seed in $(seq "$first" "$last"); do
  for mode in default none; do
    set_mode=()
    [[ $mode == none ]] && set_mode=(--set integrity.mode=none)
    "$vigil" run --scenario from_file "${flight[@]}" --set sim.gps.available_until_s=-1 \
      --seed "$seed" "${set_mode[@]}" "${extra[@]}" --out "$out/$mode/$seed" >/dev/null
  done
  read -r d_on fa ref < <(metrics "$out/default/$seed/metrics.json")
  read -r d_off _ _ < <(metrics "$out/none/$seed/metrics.json")
  printf '| %s | %.5f | %.5f | %s | %.1f |\n' "$seed" "$d_on" "$d_off" "$fa" "$ref"
  read -r sum_on sum_off alarms refused n < <(python3 -c "print($sum_on + $d_on, $sum_off + $d_off, \
    $alarms + $fa, $refused + $ref, $n + 1)")
done
python3 -c "
on, off = $sum_on / $n, $sum_off / $n
ratio = on / off if off > 0 else float('nan')
print('| **mean** | %.5f | %.5f | %d | %.1f |' % (on, off, $alarms, $refused))
print()
print('monitor / none: %.2fx over %d seeds' % (ratio, $n))"
