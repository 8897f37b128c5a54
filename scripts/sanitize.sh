#!/usr/bin/env bash
# Builds vigil with AddressSanitizer + UndefinedBehaviorSanitizer (its own build folder) and runs
# the unit tests (vigil_core_tests, vigil_io_tests, vigil_vision_tests). Every sanitizer report is
# fatal, so the script exits 0 only when all tests pass with 0 reports. Assertions (Eigen's, the
# C++ library's) and the covariance check after every EKF update are on in this build.
#   usage: scripts/sanitize.sh [gtest filter]    (env: VIGIL_SANITIZE_DIR, JOBS, CXX)
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${VIGIL_SANITIZE_DIR:-build-sanitize}
jobs=${JOBS:-$(nproc)}
launcher=()
if command -v ccache > /dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
# -O1 -g without NDEBUG: fast enough for the statistical tests, with Eigen's and libstdc++'s
# assertions, the covariance check after every EKF update and readable stack traces.
cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g -D_GLIBCXX_ASSERTIONS" \
  -DVIGIL_SANITIZE=ON -DVIGIL_CHECK_COVARIANCE=ON -DVIGIL_BUILD_BENCH=OFF "${launcher[@]}" \
  > "$build_dir.configure.log" 2>&1 || { cat "$build_dir.configure.log"; exit 1; }
targets=(vigil_core_tests vigil_io_tests)
if grep -q '^vigil_vision_tests' <(ninja -C "$build_dir" -t targets all 2> /dev/null | cut -d: -f1); then
  targets+=(vigil_vision_tests)
fi
cmake --build "$build_dir" -j "$jobs" --target "${targets[@]}"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0:halt_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
status=0
# Each test binary runs in `jobs` gtest shards at once (GTEST_TOTAL_SHARDS): under ASan, with the
# covariance check after every update, the core tests alone take about 50 CPU minutes.
for t in "${targets[@]}"; do
  bin=$(find "$build_dir" -name "$t" -type f -perm -u+x | head -n 1)
  echo "sanitize: $t ($jobs shards)"
  filter=()
  if [[ $# -gt 0 ]]; then filter=(--gtest_filter="$1"); fi
  pids=()
  for ((i = 0; i < jobs; ++i)); do
    GTEST_TOTAL_SHARDS=$jobs GTEST_SHARD_INDEX=$i "$bin" --gtest_brief=1 "${filter[@]}" \
      > "$build_dir/$t.shard$i.log" 2>&1 &
    pids+=($!)
  done
  rc=0
  for pid in "${pids[@]}"; do wait "$pid" || rc=1; done
  cat "$build_dir/$t".shard*.log > "$build_dir/$t.log"
  grep -E '^\[  (PASSED|FAILED|SKIPPED) |ERROR: AddressSanitizer|runtime error:|LeakSanitizer' \
    "$build_dir/$t.log" || true
  reports=$(grep -cE 'ERROR: AddressSanitizer|runtime error:|ERROR: LeakSanitizer' \
    "$build_dir/$t.log" || true)
  echo "sanitize: $t exit $rc, $reports sanitizer reports (log: $build_dir/$t.log)"
  if [[ $rc -ne 0 || $reports -ne 0 ]]; then status=1; fi
done
exit $status
