#!/usr/bin/env bash
# The global back end (issue 14) against the filter, seed by seed: `vigil run --scenario SCENARIO
# --config CONFIG` for each seed, then a table of the written trajectory's RMS error over the GPS
# outages (backend_ate_outage_m) beside the filter's live output's (filter_ate_outage_m), the
# whole run's (backend_ate_m, filter_ate_m), the largest jump of the live output and of the
# filter's own, the resets and the back end's solve time. Evaluation seeds: 101 and above.
# Usage: bench/backend.sh CONFIG [FIRST_SEED] [LAST_SEED] [extra vigil run args...]
#   e.g. bench/backend.sh config/attacks/reacquisition_600s.yaml 101 110
# Env: VIGIL (default build/tools/vigil/vigil), SCENARIO (default straight_level), WORK (a folder
# to keep the runs in; default a temporary one).
set -euo pipefail
CONFIG=${1:?usage: bench/backend.sh CONFIG [FIRST_SEED] [LAST_SEED] [args...]}
FIRST=${2:-101}
LAST=${3:-110}
shift $(($# < 3 ? $# : 3))
VIGIL=${VIGIL:-build/tools/vigil/vigil}
SCENARIO=${SCENARIO:-straight_level}
if [[ -n "${WORK:-}" ]]; then
  mkdir -p "$WORK"
else
  WORK=$(mktemp -d)
  trap 'rm -rf "$WORK"' EXIT
fi
for seed in $(seq "$FIRST" "$LAST"); do
  if ! "$VIGIL" run --scenario "$SCENARIO" --config "$CONFIG" --seed "$seed" \
      --out "$WORK/seed_$seed" "$@" >"$WORK/seed_$seed.log" 2>&1; then
    echo "seed $seed: vigil run failed (see below); its metrics are still tabled" >&2
    tail -3 "$WORK/seed_$seed.log" >&2
  fi
done
python3 - "$WORK" "$FIRST" "$LAST" "$CONFIG" <<'EOF'
import json, math, os, sys
work, first, last, config = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
keys = ["filter_ate_outage_m", "backend_ate_outage_m", "filter_ate_m", "backend_ate_m",
        "filter_step_max_m", "live_step_max_m", "backend_resets", "backend_solve_ms_mean",
        "backend_solve_ms_p99", "backend_ms_per_keyframe", "backend_window_max",
        "realtime_factor"]
def num(v):
    return float("nan") if v is None else float(v)
print(f"config {config}, seeds {first}-{last}")
print("seed | status | outage RMS filter / back end (m) | ratio | run RMS filter / back end (m)"
      " | step max filter / live (m) | resets | solve ms mean / p99 | ms/keyframe | window | RTF")
rows = []
for seed in range(first, last + 1):
    path = os.path.join(work, f"seed_{seed}", "metrics.json")
    if not os.path.exists(path):
        print(f"{seed} | no metrics.json")
        continue
    m = json.load(open(path))
    r = {k: num(m.get(k)) for k in keys}
    r["ratio"] = r["backend_ate_outage_m"] / r["filter_ate_outage_m"]
    rows.append(r)
    print(f"{seed} | {m['status_final']}, {m['backend']} | {r['filter_ate_outage_m']:.2f} / "
          f"{r['backend_ate_outage_m']:.2f} | {r['ratio']:.3f} | {r['filter_ate_m']:.2f} / "
          f"{r['backend_ate_m']:.2f} | {r['filter_step_max_m']:.2f} / {r['live_step_max_m']:.3f} | "
          f"{r['backend_resets']:.0f} | {r['backend_solve_ms_mean']:.2f} / "
          f"{r['backend_solve_ms_p99']:.2f} | {r['backend_ms_per_keyframe']:.2f} | "
          f"{r['backend_window_max']:.0f} | "
          f"{r['realtime_factor']:.0f}")
def mean(k):
    v = [r[k] for r in rows if math.isfinite(r[k])]
    return sum(v) / len(v) if v else float("nan")
if rows:
    print(f"mean | | {mean('filter_ate_outage_m'):.2f} / {mean('backend_ate_outage_m'):.2f} | "
          f"{mean('ratio'):.3f} (ratio of means {mean('backend_ate_outage_m') / mean('filter_ate_outage_m'):.3f}) | "
          f"{mean('filter_ate_m'):.2f} / {mean('backend_ate_m'):.2f} | "
          f"max {max(r['filter_step_max_m'] for r in rows):.2f} / "
          f"{max(r['live_step_max_m'] for r in rows):.3f} | | "
          f"{mean('backend_solve_ms_mean'):.2f} / max {max(r['backend_solve_ms_p99'] for r in rows):.2f} | "
          f"{mean('backend_ms_per_keyframe'):.2f} | | "
          f"{mean('realtime_factor'):.0f}")
EOF
