#!/usr/bin/env bash
# Installs the dependencies, builds build/ (Release, with the Python module) and runs the whole test
# suite, the Python tests and notebooks included.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/scripts/bootstrap.sh"
sadfor_install_packages
sadfor_build build Release -DSADFOR_PYTHON=ON
ctest --test-dir "$SADFOR_ROOT/build" --output-on-failure -j2
