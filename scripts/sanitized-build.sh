# Sourced by scripts/sanitize.sh and scripts/fuzz.sh: configures the one sanitized build folder
# they share (ASan + UBSan, -O1 -g without NDEBUG so that Eigen's and libstdc++'s assertions and
# the covariance check after every EKF update are on; with clang also the libFuzzer targets), so
# the libraries are compiled once for both. It is separate from CI's build folder.
#   env: VIGIL_SANITIZE_DIR (default build-sanitize), CXX (default clang++ when installed)
sanitized_build_dir=${VIGIL_SANITIZE_DIR:-build-sanitize}

configure_sanitized_build() {
  local cxx=${CXX:-}
  if [[ -z $cxx ]]; then
    if command -v clang++ > /dev/null; then cxx=clang++; else cxx=g++; fi
  fi
  local fuzz=OFF
  if "$cxx" --version | grep -q clang; then fuzz=ON; fi
  local launcher=()
  if command -v ccache > /dev/null; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
  cmake -S . -B "$sanitized_build_dir" -G Ninja -DCMAKE_CXX_COMPILER="$cxx" \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g -D_GLIBCXX_ASSERTIONS" \
    -DVIGIL_SANITIZE=ON -DVIGIL_BUILD_FUZZ="$fuzz" -DVIGIL_CHECK_COVARIANCE=ON \
    -DVIGIL_BUILD_TESTS=ON -DVIGIL_BUILD_BENCH=OFF "${launcher[@]}" \
    > "$sanitized_build_dir.configure.log" 2>&1 \
    || { cat "$sanitized_build_dir.configure.log"; return 1; }
  sanitized_build_fuzz=$fuzz
}
