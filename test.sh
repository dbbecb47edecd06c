#!/usr/bin/env bash
# Installs the dependencies, builds build/ (Release) and runs the whole test suite.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/scripts/bootstrap.sh"
sadfor_install_packages
sadfor_build build Release
ctest --test-dir "$SADFOR_ROOT/build" --output-on-failure -j2
