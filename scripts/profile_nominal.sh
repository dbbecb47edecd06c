#!/usr/bin/env bash
# Instruction count of one nominal run (callgrind), the metric of docs/model.md 11.1: only the
# instructions inside sadfor::simulate are counted (--toggle-collect), so JSON parsing, start-up
# and output are excluded. Usage: scripts/profile_nominal.sh [SADFOR_BINARY] [REL_TOL] [ABS_TOL]
# Prints "simulate_instructions N"; the full callgrind profile is left in $PROFILE_OUT
# (default /tmp/sadfor_profile_nominal.out) for callgrind_annotate.
set -euo pipefail
bin="${1:-$(dirname "${BASH_SOURCE[0]}")/../build/sadfor}"
rel="${2:-1e-5}"
abs="${3:-1e-8}"
out="${PROFILE_OUT:-/tmp/sadfor_profile_nominal.out}"
valgrind --tool=callgrind --callgrind-out-file="$out" \
  '--toggle-collect=sadfor::simulate(*' \
  "$bin" simulate --set model.rel_tol="$rel" --set model.abs_tol="$abs" >/dev/null 2>"$out.log"
total=$(awk '/Collected :/ {print $NF}' "$out.log")
echo "simulate_instructions $total"
