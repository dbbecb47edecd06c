#!/usr/bin/env bash
# Shared setup for run.sh, test.sh and .ci/run (sourced, not executed): installs the Debian packages
# sadfor needs and configures and builds a CMake build directory.

SADFOR_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SADFOR_PACKAGES=(build-essential cmake libeigen3-dev nlohmann-json3-dev catch2 libboost-dev libcli11-dev libtbb-dev libnlopt-cxx-dev gnuplot-nox)

# Installs whichever of SADFOR_PACKAGES is missing. Needs root; otherwise prints the command to run
# and exits 1, so nothing half-installed is left behind.
sadfor_install_packages() {
  local missing=() p
  for p in "${SADFOR_PACKAGES[@]}"; do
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
# builds it with two jobs.
sadfor_build() {
  local dir="$1" type="$2"
  shift 2
  cmake -S "$SADFOR_ROOT" -B "$SADFOR_ROOT/$dir" -DCMAKE_BUILD_TYPE="$type" "$@"
  cmake --build "$SADFOR_ROOT/$dir" -j2
}
