#!/usr/bin/env bash
# Runs the reliability-based design examples of issue 20 (studies/reliable_105mm.json and
# studies/reliable_76mm.json) into results/reliable_105mm and results/reliable_76mm. They verify on
# 37000 fresh points per (law, case), which takes far longer than ./run.sh should (about 10 to 40
# minutes each on 2 cores), so ./run.sh does not run them. build/ must hold a Release build (./run.sh
# makes one); THREADS (default 2) sets --threads; arguments name the examples to run (default both).
# Exit status 3 is a completed run whose design its own verification does not confirm (reported
# infeasible, every output written): the script says so and goes on; any other failure stops it.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
examples=("$@")
[ ${#examples[@]} -gt 0 ] || examples=(reliable_105mm reliable_76mm)
for name in "${examples[@]}"; do
  status=0
  build/sadfor optimize "studies/$name.json" --out "results/$name" --threads "${THREADS:-2}" --quiet --restart || status=$?
  if [ "$status" -eq 3 ]; then
    echo "run_reliable: the design of results/$name is NOT VERIFIED by its own verification sample (exit 3); best.json gives the numbers and the reasons" >&2
  elif [ "$status" -ne 0 ]; then
    exit "$status"
  fi
done
