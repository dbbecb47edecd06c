#!/usr/bin/env bash
# Runs the reliability-based design example studies/rbdo_76mm.json into results/rbdo_76mm (build/
# must hold a Release build; ./run.sh makes one). THREADS (default 2) sets --threads. The file's
# note says what it does; docs/reliability.md section 6 gives the formulation.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
build/sadfor optimize studies/rbdo_76mm.json --out results/rbdo_76mm --threads "${THREADS:-2}" --quiet --restart
