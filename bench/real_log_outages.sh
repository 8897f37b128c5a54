#!/usr/bin/env bash
# The real fixed-wing log (UMN Thor flight 75, ../shared/data/flight_logs): a cold start from GPS
# and the IMU (no truth in the log), GPS-aided, then the GPS masked for 30, 60 and 120 s at
# several start times in the airborne part (212-577 s from the first IMU sample). Prints a
# Markdown table: the largest and the final horizontal error against the masked fixes, and the
# RMS horizontal/vertical difference to the aircraft's own EKF over the GPS-aided samples.
#   bash bench/real_log_outages.sh [BUILD_DIR] [OUT_DIR]
# Each run takes ~1.5 s; the whole table ~20 runs. Extra `vigil run` options: VIGIL_SET="--set k=v".
# As a user runs it, plain: the navigator finds the magnetometer's axes in flight
# (navigator.mag_orientation). CONFIG=config/datasets/umn_thor_flight75.yaml states them instead.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
out=${2:-$root/results/real_log_outages}
log=${LOG:-$root/../shared/data/flight_logs/umn_thor_flight75}
vigil=$build/tools/vigil/vigil
[[ -x $vigil ]] || { echo "no $vigil: build the vigil target first" >&2; exit 2; }
[[ -d $log/mav0 ]] || { echo "skipped: $log is absent" >&2; exit 0; }
mkdir -p "$out"
starts=(${STARTS:-250 320 390 450})
lengths=(${LENGTHS:-30 60 120})
extra=(${VIGIL_SET:-})
config=${CONFIG:-}
[[ -n $config ]] && extra=(--config "$config" "${extra[@]}")

field() {  # field FILE KEY [INDEX]
  python3 - "$@" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
v = m.get(sys.argv[2])
if len(sys.argv) > 3 and v is not None: v = v[int(sys.argv[3])]
print("n/a" if v is None else (f"{v:.1f}" if isinstance(v, float) else v))
PY
}

"$vigil" run --dataset "$log" --out "$out/aided" "${extra[@]}" >/dev/null 2>"$out/aided.log"
m=$out/aided/metrics.json
echo "GPS-aided, whole flight: init_source $(field "$m" init_source), fixes used $(field "$m" gps_fixes_accepted) / rejected $(field "$m" gps_fixes_rejected), RMS difference to the onboard EKF: horizontal $(python3 -c "import json;print('%.2f'%json.load(open('$m'))['onboard_rms_diff_h_m'])") m, vertical $(python3 -c "import json;print('%.2f'%json.load(open('$m'))['onboard_rms_diff_v_m'])") m ($(field "$m" onboard_diff_samples) samples)"
echo
echo "| outage start (s) | length (s) | masked fixes | e2d max during outage (m) | e2d at end of outage (m) | fixes rejected after the outage | status at the end |"
echo "|---|---|---|---|---|---|---|"
for s in "${starts[@]}"; do
  for l in "${lengths[@]}"; do
    dir=$out/o${s}_${l}
    # A run that ends diverged exits 1 and is a row of the table, not the end of it.
    "$vigil" run --dataset "$log" --out "$dir" --set run.gps_outages="$s:$l" "${extra[@]}" \
      >/dev/null 2>"$dir.log" || true
    m=$dir/metrics.json
    [[ -f $m ]] || { echo "| $s | $l | run failed: $(tail -n 1 "$dir.log") | | | |"; continue; }
    echo "| $s | $l | $(field "$m" outage_fixes_masked 0) | $(field "$m" e2d_max_during_outage_m 0) | $(field "$m" e2d_end_of_outage_m 0) | $(field "$m" gps_fixes_rejected) | $(field "$m" status_final) |"
  done
done
