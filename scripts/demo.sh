#!/usr/bin/env bash
# The main job: installs what is missing, builds vigil, and flies the paper's three flights in
# simulation (GPS for 30 s, then denied) over many seeds with every estimator mode. Prints the
# result table and writes it, with one report.html per flight and mode, under results/paper/.
# The seeds are evaluation seeds (101..100+SEEDS): no default was chosen on them (the tuning
# seeds are 1..100, docs/benchmarks.md).
#   SEEDS=20 SEED_START=101 JOBS=2 bash scripts/demo.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
build_dir=${VIGIL_BUILD_DIR:-build}
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release > "$build_dir.configure.log" 2>&1 \
  || { cat "$build_dir.configure.log"; exit 1; }
cmake --build "$build_dir" -j "$(nproc)" --target vigil
"$build_dir/tools/vigil/vigil" bench paper --seeds "${SEEDS:-20}" \
  --seed-start "${SEED_START:-101}" --jobs "${JOBS:-$(nproc)}" \
  --out "${OUT:-results/paper}"
