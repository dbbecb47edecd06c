#!/usr/bin/env bash
# Runs the reliability-based design example studies/rbdo_76mm.json into results/rbdo_76mm (build/
# must hold a Release build; ./run.sh makes one). THREADS (default 2) sets --threads. The file's
# note says what it does; docs/reliability.md section 6 gives the formulation. Exit status 3 is a
# completed run whose design its own verification does not confirm (reported infeasible, every
# output written): the script says so and succeeds; any other failure ends it with that status.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
status=0
build/sadfor optimize studies/rbdo_76mm.json --out results/rbdo_76mm --threads "${THREADS:-2}" --quiet --restart || status=$?
if [ "$status" -eq 3 ]; then
  echo "run_rbdo: the design of results/rbdo_76mm is NOT VERIFIED by its own verification sample (exit 3); best.json gives the numbers and the reasons" >&2
  exit 0
fi
exit "$status"
