#!/usr/bin/env bash
# Nominal-run measurement of one prototype variant (README.md in this directory).
# Usage: prof.sh LABEL K MAX_STEP REL_TOL ABS_TOL [VAR=VALUE ...]
# K: interior guard samples allowed per step (step bound (K+1) x the quarter-face travel time);
# MAX_STEP: the cap in tau (0 = none). Prints callgrind's instruction count of simulate(), steps,
# rejected trials, right-hand sides, full guard evaluations and the arming time's error against the
# bench's reference (rel_tol 1e-12, abs_tol 1e-15, default behaviour).
set -euo pipefail
label=$1; K=$2; M=$3; r=$4; a=$5; shift 5
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
bin="${SADFOR_BIN:-$root/build/sadfor}"
tmp="${TMPDIR:-/tmp}"
arm() { python3 -c "import json,sys; print(repr(json.load(sys.stdin)['arming_time_s']))"; }
ref=$("$bin" simulate --set model.rel_tol=1e-12 --set model.abs_tol=1e-15 | arm)
ins=$(env "$@" PROTO_K="$K" PROTO_MAXSTEP="$M" PROFILE_OUT="$tmp/proto_$label.out" \
  "$root/scripts/profile_nominal.sh" "$bin" "$r" "$a" | awk '{print $2}')
st=$(env "$@" PROTO_STATS=1 PROTO_K="$K" PROTO_MAXSTEP="$M" "$bin" simulate --set model.rel_tol="$r" \
  --set model.abs_tol="$a" 2>&1 >"$tmp/proto_$label.json" | grep PROTO | cut -d' ' -f2-)
t=$(python3 -c "import json; d=json.load(open('$tmp/proto_$label.json')); t=d['arming_time_s']; \
print(d['status'], repr(t), 'err_vs_ref %.3e' % ((t - $ref) / $ref))")
echo "$label K=$K M=$M rel=$r instr=$ins $st $t"
