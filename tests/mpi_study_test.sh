#!/usr/bin/env bash
# A study over 2 MPI ranks gives outputs byte-identical to the single-process run, and a run whose
# worker rank is killed resumes with --resume to the same outputs, no finished evaluation lost or
# repeated. Usage: mpi_study_test.sh SADFOR_BINARY MPIEXEC STUDY_FILE WORK_DIR
set -euo pipefail
sadfor="$1" mpiexec="$2" study="$3" work="$4"
rm -rf "$work"
mkdir -p "$work"
mpi=("$mpiexec" -n 2 --oversubscribe)

fail() { echo "FAILED: $*" >&2; exit 1; }
same_outputs() {  # every output file equal; the log equal as a set of records (its order is arrival order)
  diff -r -x evaluations.log -x .lock -x '*.lock' "$1" "$2" >/dev/null || fail "outputs of $1 and $2 differ"
  cmp -s <(sort "$1/evaluations.log") <(sort "$2/evaluations.log") || fail "logs of $1 and $2 differ"
}

"$sadfor" study "$study" --out "$work/single" --threads 2 --quiet >/dev/null
"${mpi[@]}" "$sadfor" study "$study" --out "$work/ranks" --threads 1 --quiet >/dev/null
same_outputs "$work/single" "$work/ranks"
echo "2 ranks x 1 thread: byte-identical to 1 process x 2 threads"

# Kill rank 1 once rank 0 has logged a few evaluations; the job dies; --resume finishes it.
"${mpi[@]}" "$sadfor" study "$study" --out "$work/killed" --threads 1 --quiet >/dev/null 2>&1 &
launcher=$!
for _ in $(seq 1 3000); do
  [ -f "$work/killed/evaluations.log" ] && [ "$(wc -l <"$work/killed/evaluations.log")" -ge 10 ] && break
  sleep 0.01
done
victim=""
for pid in $(pgrep -P "$launcher" || true); do
  if tr '\0' '\n' <"/proc/$pid/environ" 2>/dev/null | grep -qx 'OMPI_COMM_WORLD_RANK=1'; then victim=$pid; fi
done
[ -n "$victim" ] || fail "no rank-1 process found under mpirun $launcher (did the study finish before the kill?)"
kill -KILL "$victim"
if wait "$launcher"; then fail "the job whose rank 1 was killed exited 0"; fi
before=$(grep -c '"key"' "$work/killed/evaluations.log" || true)
total=$(grep -c . "$work/single/evaluations.log")
[ "$before" -lt "$total" ] || fail "all $total evaluations finished before the kill"
summary=$("${mpi[@]}" "$sadfor" study "$study" --out "$work/killed" --threads 1 --quiet --resume)
same_outputs "$work/single" "$work/killed"
keys=$(grep -o '"key":"[0-9a-f]*"' "$work/killed/evaluations.log" | sort -u | wc -l)
[ "$keys" -eq "$total" ] || fail "$keys distinct evaluations in the log, expected $total"
echo "killed rank 1 after $before of $total evaluations; resumed: $summary"
