#!/usr/bin/env bash
# Installs the dependencies, builds build/ (Release) and reproduces the results into results/.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/scripts/bootstrap.sh"
sadfor_install_packages
sadfor_build build Release
cd "$SADFOR_ROOT"
exec build/sadfor reproduce --out results
