#!/usr/bin/env bash
# The autopilot link end to end (issue 16): for each seed, a simulated 3 km flight with rendered
# images is run by `vigil run` (the batch reference) and played by `vigil replay` into
# `vigil live` over 127.0.0.1, camera included. Prints, per seed, the final drift of the batch run
# and of the ODOMETRY the autopilot decoded, the latency from an IMU message received to the
# ODOMETRY that includes it (p50, p99, max), and what was lost on the way.
#
# With SIM_ARGS (e.g. "--config config/attacks/jump.yaml") the flight is simulated with them;
# a flight with an attack also prints the batch run's detection delay and the delay of the
# rejected verdict that reached the replay (the fix's time, and its arrival).
#
# usage: bench/live_loopback.sh [SPEED] [SEEDS...]     (default: 1, seeds 101-105)
#   VIGIL=path/to/vigil  WORK=folder (default: a temporary one)  SCENARIO=straight_level
#   SIM_ARGS="extra simulate arguments"
#   CAMERA_CLOCK=autopilot: the images named by the flight's time (exact), not the companion's
#   clock mapped through TIMESYNC; REUSE=1: keep a work folder's simulated data and batch runs
# Run it from the project root: the renderer's default texture folder is ../shared/data/textures
# relative to the working directory (elsewhere it falls back to the procedural texture).
set -euo pipefail
speed=${1:-1}
shift || true
seeds=("$@")
if ((${#seeds[@]} == 0)); then seeds=(101 102 103 104 105); fi
vigil=${VIGIL:-build/tools/vigil/vigil}
vigil=$(realpath "$vigil")
scenario=${SCENARIO:-straight_level}
read -r -a sim_args <<< "${SIM_ARGS:-}"
work=${WORK:-$(mktemp -d)}
mkdir -p "$work"
echo "# $scenario, speed ${speed}x, work folder $work"
printf "%-5s %10s %10s %8s %8s %8s %7s %7s %7s %6s\n" seed batch_%% live_%% p50_ms p99_ms max_ms \
  lost late imgs_ok clock
port=$((15000 + $$ % 5000))
for seed in "${seeds[@]}"; do
  d="$work/s$seed"
  if [[ -z "${REUSE:-}" || ! -f "$d/batch/metrics.json" ]]; then
    rm -rf "$d" && mkdir -p "$d"
    "$vigil" simulate --scenario "$scenario" --seed "$seed" --set images.source=render \
      "${sim_args[@]}" --out "$d/data" > "$d/simulate.log" 2>&1
    "$vigil" run --dataset "$d/data" --out "$d/batch" > "$d/batch.log" 2>&1
  fi
  rm -rf "$d/cam" "$d/live" "$d/replay" "$d/aircraft.yaml" && mkdir -p "$d/cam"
  clock=${CAMERA_CLOCK:-companion}
  flight_s=$(python3 -c "import json; print(json.load(open('$d/batch/metrics.json'))['flight_s'])")
  duration=$(python3 -c "print(int($flight_s / $speed + 8))")
  "$vigil" replay --dataset "$d/data" --mavlink "udp:127.0.0.1:$port" --camera-out "$d/cam" \
    --out "$d/replay" --aircraft-config "$d/aircraft.yaml" --speed "$speed" --lead 3 \
    --camera-clock "$clock" \
    > "$d/replay.log" 2>&1 &
  replay=$!
  while [[ ! -f "$d/aircraft.yaml" ]]; do sleep 0.1; done
  "$vigil" live --mavlink "udp:127.0.0.1:$port" --camera "$d/cam" \
    --camera-calib "$d/data/mav0/cam0/sensor.yaml" --gravity 9.81 \
    --config "$d/aircraft.yaml" --out "$d/live" \
    --camera-clock "$clock" \
    --duration "$duration" > "$d/live.log" 2>&1
  wait "$replay"
  "$vigil" eval --groundtruth "$d/replay/truth.csv" --estimate "$d/replay/odometry.tum" \
    --out "$d/eval" > /dev/null
  python3 - "$d" "$seed" <<'PY'
import json, sys
d, seed = sys.argv[1], sys.argv[2]
b = json.load(open(f"{d}/batch/metrics.json"))
e = json.load(open(f"{d}/eval/metrics.json"))
l = json.load(open(f"{d}/live/live.json"))
r = json.load(open(f"{d}/replay/replay.json"))
lost = (l["stream"]["dropped_queue_full"] + l["parser"]["bad_crc"] + l["parser"]["bad_length"]
        + r["sent"]["HIGHRES_IMU"] - l["received"].get("HIGHRES_IMU", 0)
        + r["sent"]["GPS_RAW_INT"] - l["received"].get("GPS_RAW_INT", 0))
imgs = f'{l["camera"]["tracked"]}/{r["frames_written"]}'
lat = l["latency_ms"]
attack = ""
if "attack_start_s" in r:
    f = lambda v: "n/a" if v is None else f"{v:.2f}"
    attack = (f' detect batch {f(b.get("gps_detect_delay_s"))} s, live {f(r["detection_delay_s"])} s'
              f' (arrived {f(r["alarm_arrival_delay_s"])} s)')
print(f'{seed:<5} {b["drift_pct_final"]:10.4f} {e["drift_pct_final"]:10.4f} {lat["p50"]:8.2f} '
      f'{lat["p99"]:8.2f} {lat["max"]:8.2f} {lost:7d} {r["late_sends"]:7d} {imgs:>7} '
      f'{l["clock"]["source"]:>6}{attack}')
PY
done
