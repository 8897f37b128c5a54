#!/usr/bin/env bash
# Rewrites the golden regression values (tests/golden/golden.txt) from the current code, on
# purpose: after a behaviour change, run this, read `git diff tests/golden`, commit with a reason.
#   usage: scripts/update-golden.sh    (env: VIGIL_BUILD_DIR, default build)
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${VIGIL_BUILD_DIR:-build}
if [[ ! -f "$build_dir/build.ninja" && ! -f "$build_dir/Makefile" ]]; then
  cmake -S . -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release
fi
cmake --build "$build_dir" -j "$(nproc)" --target vigil_e2e_tests
VIGIL_UPDATE_GOLDEN=1 "$build_dir/tests/vigil_e2e_tests" --gtest_filter='Golden.*'
"$build_dir/tests/vigil_e2e_tests" --gtest_filter='Golden.*'
git --no-pager diff --stat -- tests/golden || true
