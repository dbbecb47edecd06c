#!/usr/bin/env bash
# MPI benchmark (issue 14): the same study on 1 process x 2 threads and on 2 ranks x 1 thread,
# interleaved REPEATS times (default 3) so that both see the same machine load; then the
# scheduler's own cost per evaluation (empty tasks) and rank 0's serial cost per evaluation (log
# records appended). Prints medians. Usage: scripts/bench_mpi.sh [STUDY] [REPEATS]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
study="${1:-$root/studies/bench_parallel.json}"
repeats="${2:-3}"
sadfor="$root/build/sadfor"
selftest="$root/build/mpi_selftest"
[ -x "$sadfor" ] && [ -x "$selftest" ] || { echo "build/ with MPI first (./run.sh)" >&2; exit 1; }
export OMPI_MCA_btl_vader_single_copy_mechanism=none
if [ "$(id -u)" -eq 0 ]; then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
seconds() {  # wall-clock seconds of a command
  local t0 t1
  t0=$(date +%s.%N)
  "$@" >/dev/null
  t1=$(date +%s.%N)
  echo "$t1 - $t0" | bc -l
}
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }
single=() ranks=()
for r in $(seq 1 "$repeats"); do
  rm -rf "$work/a" "$work/b"
  single+=("$(seconds "$sadfor" study "$study" --out "$work/a" --threads 2 --quiet)")
  ranks+=("$(seconds mpirun -n 2 --oversubscribe "$sadfor" study "$study" --out "$work/b" --threads 1 --quiet)")
done
ms=$(printf '%s\n' "${single[@]}" | median)
mr=$(printf '%s\n' "${ranks[@]}" | median)
n=$(grep -c . "$work/a/evaluations.log")
printf '%s: %d evaluations\n' "$(basename "$study")" "$n"
printf '  1 process x 2 threads: %s s (median of %d: %s)\n' "$ms" "$repeats" "${single[*]}"
printf '  2 ranks x 1 thread:    %s s (median of %d: %s)\n' "$mr" "$repeats" "${ranks[*]}"
printf '  ratio (2 ranks / 1 process): %.3f\n' "$(echo "$mr / $ms" | bc -l)"
printf '  time per evaluation on one thread: %.3f ms\n' "$(echo "2000 * $ms / $n" | bc -l)"
mpirun -n 2 --oversubscribe "$selftest" --overhead 20000
mpirun -n 2 --oversubscribe "$selftest" --overhead 20000 "$work/overhead.log"
