#!/usr/bin/env bash
# Builds the libFuzzer targets of every reader with clang (ASan + UBSan, own build folder, not
# part of CI's build) and runs each for SECONDS of
# wall time from its seed corpus in fuzz/corpus/<target>. Exits non-zero when a target crashes (abort, sanitizer report, uncaught
# exception other than InputError, hang over 10 s, > 2 GB memory); the reproducer is left in
# build-fuzz/artifacts/. Prints, per target, CPU time, executions and crashes.
#   usage: scripts/fuzz.sh SECONDS [target ...]    (env: VIGIL_FUZZ_DIR, JOBS, CXX)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:?usage: scripts/fuzz.sh SECONDS [target ...]}
shift
build_dir=${VIGIL_FUZZ_DIR:-build-fuzz}
jobs=${JOBS:-$(nproc)}
cxx=${CXX:-clang++}
command -v "$cxx" > /dev/null || { echo "fuzz: $cxx not found (apt-get install clang)"; exit 1; }
all_targets=(csv_fuzz tum_fuzz euroc_fuzz config_fuzz camera_yaml_fuzz geodetic_gps_fuzz
  run_folder_fuzz image_fuzz mavlink_fuzz)
targets=("$@")
if ((${#targets[@]} == 0)); then targets=("${all_targets[@]}"); fi
launcher=()
if command -v ccache > /dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
# The readers (vigil_io, vigil_vision) and the targets get coverage + ASan + UBSan; the core is
# compiled plainly (scripts/sanitize.sh covers it). -O1 -g without NDEBUG keeps assertions.
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER="$cxx" \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DVIGIL_BUILD_FUZZ=ON -DVIGIL_BUILD_TESTS=OFF \
  -DVIGIL_BUILD_BENCH=OFF "${launcher[@]}" \
  > "$build_dir.configure.log" 2>&1 || { cat "$build_dir.configure.log"; exit 1; }
cmake --build "$build_dir" -j "$jobs" --target "${targets[@]}"
mkdir -p "$build_dir/artifacts"
status=0
printf '%-18s %10s %12s %10s %8s\n' target cpu_s executions exec_per_s crashes
for t in "${targets[@]}"; do
  corpus="$build_dir/corpus/$t"  # grows during the run; the repo's seeds stay untouched
  mkdir -p "$corpus"
  log="$build_dir/$t.log"
  rm -f "$build_dir/artifacts/$t-"*
  set +e
  /usr/bin/time -f '%U %S' -o "$build_dir/$t.time" "$build_dir/fuzz/$t" \
    -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
    -artifact_prefix="$build_dir/artifacts/$t-" -print_final_stats=1 \
    "$corpus" "fuzz/corpus/$t" > "$log" 2>&1
  rc=$?
  set -e
  cpu=$(awk '{printf "%.1f", $1 + $2}' "$build_dir/$t.time" 2> /dev/null || echo "?")
  execs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' || echo 0)
  crashes=$(ls "$build_dir/artifacts" | grep -c "^$t-" || true)
  rate=$(awk -v e="$execs" -v c="$cpu" 'BEGIN { if (c > 0) printf "%.0f", e / c; else print "?" }')
  printf '%-18s %10s %12s %10s %8s\n' "$t" "$cpu" "$execs" "$rate" "$crashes"
  if [[ $rc -ne 0 || $crashes -ne 0 ]]; then
    status=1
    echo "fuzz: $t failed (exit $rc); see $log and $build_dir/artifacts/$t-*"
  fi
done
exit $status
