#!/usr/bin/env bash
# Installs the dependencies, builds build/ (Release) and regenerates every result in results/:
# Tables 5-8, Figures 5, 6 and 9, the two worked optimizations, the 76 mm Pareto front and the
# uncertainty examples (sadfor uq: uq_76mm, uq_76mm_subset, sensitivity_76mm, uq_105mm_optimum).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/scripts/bootstrap.sh"
sadfor_install_packages
# The program and the Python module (build/python; PYTHONPATH=build/python); ./test.sh builds the tests.
SADFOR_TARGETS="sadfor sadfor_python" sadfor_build build Release -DSADFOR_PYTHON=ON
cd "$SADFOR_ROOT"
build/sadfor reproduce --out results
for s in table7 table8 figure5 figure6 figure9 map_76mm; do
  build/sadfor study "studies/$s.json" --out "results/$s" --quiet --restart
done
for s in optimize_76mm optimize_105mm pareto_76mm; do
  build/sadfor optimize "studies/$s.json" --out "results/$s" --quiet --restart
done
for s in uq_76mm uq_76mm_subset sensitivity_76mm uq_105mm_optimum; do
  build/sadfor uq "studies/$s.json" --out "results/$s" --quiet --restart
done
