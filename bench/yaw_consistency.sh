#!/usr/bin/env bash
# Whether the filter's yaw and z-gyro bias stay inside their σ on a straight leg, where GPS does
# not observe them (docs/benchmarks.md, session 2026-12-25 (e), tables 2-4). The paper's straight
# flight, 120 s, GPS throughout, camera off, one case per run:
#   sensors   the start from the sensors (the default), magnetometer and airspeed fused
#   truth     the same from the truth
#   gps_imu   GPS + IMU (+ baro) only, from the truth, true biases zero: the plainest case
# Prints per seed the mean attitude NEES (3 dof; the 95 % band of a consistent filter is about
# [0.2, 9] per sample and near 3 on average), the final yaw error and σ, and the final z-gyro
# bias error and σ. Report on seeds 101 and above.
#   bash bench/yaw_consistency.sh CASE FIRST_SEED LAST_SEED [BUILD_DIR]
# A run takes about a second. Extra options: VIGIL_SET="--set k=v ...".
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
case_name=${1:?case: sensors | truth | gps_imu}
first=${2:?first seed}
last=${3:?last seed}
build=${4:-$root/build}
vigil=$build/tools/vigil/vigil
[[ -x $vigil ]] || { echo "no $vigil: build the vigil target first" >&2; exit 2; }
flight=(--scenario straight_level --config "$root/config/gps_whole_flight.yaml"
        --set sim.camera_sim.enabled=false)
case $case_name in
  sensors) ;;
  truth) flight+=(--set run.init_source=truth) ;;
  gps_imu)
    flight+=(--set run.init_source=truth --set "sim.imu.initial_beta_a=[0,0,0]"
             --set "sim.imu.initial_beta_w=[0,0,0]" --set estimator.mag.enabled=false
             --set estimator.airspeed.enabled=false)
    ;;
  *) echo "unknown case $case_name" >&2; exit 2 ;;
esac
extra=(${VIGIL_SET:-})
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "| seed | attitude NEES mean | final yaw error deg | yaw σ deg | z-gyro bias error rad/s | its σ |"
echo "|---|---|---|---|---|---|"
for seed in $(seq "$first" "$last"); do
  out=$work/$seed
  "$vigil" run "${flight[@]}" "${extra[@]}" --seed "$seed" --out "$out" >/dev/null 2>"$work/err" ||
    { echo "| $seed | run failed: $(tail -1 "$work/err") | | | | |"; continue; }
  python3 - "$out" "$seed" <<'PY'
import csv, json, math, sys
out, seed = sys.argv[1], sys.argv[2]
def rows(name):
    with open(f"{out}/{name}") as f:
        head = f.readline().lstrip("#").strip().split(",")
        return head, [r for r in csv.reader(f) if r]
m = json.load(open(f"{out}/metrics.json"))
eh, er = rows("errors.csv")
last = dict(zip(eh, er[-1]))
sh, sr = rows("estimate.csv")
th, tr = rows("truth.csv")
est = dict(zip(sh, sr[-1]))
# The truth row at the estimate's last time (both at the estimate rate or finer).
t_end = int(est["t_ns"])
truth = dict(zip(th, min(tr, key=lambda r: abs(int(r[0]) - t_end))))
deg = 180.0 / math.pi
bz_err = float(est["beta_w_z_rps"]) - float(truth["beta_w_z_rps"])
print(f"| {seed} | {m['nees_att_mean']:.1f} | {float(last['err_theta_B_z_rad']) * deg:.1f} | "
      f"{float(last['sigma_theta_B_z_rad']) * deg:.1f} | {bz_err:.4f} | "
      f"{float(est['sigma_beta_w_z_rps']):.4f} |")
PY
done
