#!/usr/bin/env bash
# Shared setup for run.sh, test.sh and .ci/run (sourced, not executed): installs the Debian packages
# sadfor needs and configures and builds a CMake build directory.

SADFOR_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SADFOR_PACKAGES=(build-essential cmake python3 libeigen3-dev nlohmann-json3-dev catch2 libboost-dev libcli11-dev libtbb-dev libnlopt-cxx-dev libpagmo-dev gnuplot-nox libopenmpi-dev openmpi-bin
  python3-pybind11 pybind11-dev python3-numpy python3-pandas python3-matplotlib python3-openturns python3-pytest
  jupyter-nbconvert python3-ipykernel)
# The Python module (-DSADFOR_PYTHON=ON, python/), built by ./run.sh and ./test.sh: pybind11 from Debian
# against Debian's /usr/bin/python3, the interpreter its numpy, pandas, matplotlib and OpenTURNS belong to;
# pytest and nbconvert with ipykernel run its tests and notebooks. Never in the sanitizer tree.
# Only the sanitizer tree of .ci/run needs these (clang and its runtime with libFuzzer).
SADFOR_SANITIZER_PACKAGES=(clang libclang-rt-14-dev)

# Installs whichever of SADFOR_PACKAGES (or of the packages given) is missing. Needs root; otherwise
# prints the command to run and exits 1, so nothing half-installed is left behind.
sadfor_install_packages() {
  local missing=() p wanted=("$@")
  [ "${#wanted[@]}" -gt 0 ] || wanted=("${SADFOR_PACKAGES[@]}")
  for p in "${wanted[@]}"; do
    dpkg -s "$p" 2>/dev/null | grep -q '^Status: install ok installed' || missing+=("$p")
  done
  if [ "${#missing[@]}" -eq 0 ]; then
    return 0
  fi
  if [ "$(id -u)" -ne 0 ]; then
    echo "sadfor: missing Debian packages; install them with:" >&2
    echo "sudo apt-get install -y ${missing[*]}" >&2
    exit 1
  fi
  echo "sadfor: installing ${missing[*]}"
  DEBIAN_FRONTEND=noninteractive apt-get update </dev/null
  DEBIAN_FRONTEND=noninteractive apt-get install -y "${missing[@]}" </dev/null
}

# sadfor_build DIR BUILD_TYPE [CMAKE_ARGS...]: configures DIR (relative to the repository root) and
# builds it with two jobs: every target, or only those named in SADFOR_TARGETS (space-separated).
sadfor_build() {
  local dir="$1" type="$2" targets=()
  shift 2
  cmake -S "$SADFOR_ROOT" -B "$SADFOR_ROOT/$dir" -DCMAKE_BUILD_TYPE="$type" "$@"
  [ -z "${SADFOR_TARGETS:-}" ] || targets=(--target ${SADFOR_TARGETS})
  cmake --build "$SADFOR_ROOT/$dir" -j2 "${targets[@]}"
}

# sadfor_sanitizer_build DIR: configures and builds DIR with clang under AddressSanitizer and
# UndefinedBehaviorSanitizer, with the libFuzzer harnesses (fuzz/) and coverage instrumentation, so
# the sanitized test suite and the fuzzers share one build; never with the Python module. Line tables
# only: enough for symbolised sanitizer reports at a fraction of the compile time of full debug
# information.
sadfor_sanitizer_build() {
  sadfor_install_packages "${SADFOR_SANITIZER_PACKAGES[@]}"
  sadfor_build "$1" RelWithDebInfo -DCMAKE_CXX_COMPILER=clang++ -DSADFOR_SANITIZE=ON -DSADFOR_FUZZ=ON -DSADFOR_PYTHON=OFF \
    "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -gline-tables-only -DNDEBUG"
}

# sadfor_fuzz DIR SECONDS: runs each libFuzzer harness of the sanitizer tree DIR for SECONDS, seeded
# from fuzz/seeds_simulate/ and studies/. A crash, a sanitizer report, a leak or an input that runs
# longer than 10 s makes libFuzzer exit non-zero, and so the caller fail.
sadfor_fuzz() {
  local dir="$SADFOR_ROOT/$1" seconds="$2" target
  for target in fuzz_simulate_input fuzz_study fuzz_uq fuzz_optimize; do
    mkdir -p "$dir/corpus_$target"
    "$dir/$target" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
      -print_final_stats=1 -artifact_prefix="$dir/$target-" \
      "$dir/corpus_$target" "$SADFOR_ROOT/fuzz/seeds_simulate" "$SADFOR_ROOT/studies" </dev/null
  done
}
