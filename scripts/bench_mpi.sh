#!/usr/bin/env bash
# MPI benchmark (issue 14): the same study on 1 process x 2 threads and on 2 ranks x 1 thread
# (Open MPI's default binding, one core per rank; unbound, --bind-to none; unbound with
# mpi_yield_when_idle=1), interleaved REPEATS times (default 5) so that every configuration sees
# the same machine load. For each: the median wall time and the median evaluation phase (the
# "X s on N thread(s)" the study prints: planning, start-up and writing excluded), and mpirun's own
# start-up (2 ranks of `sadfor-mpi --version`), and 1 rank x 2 threads under mpirun (the same start-up as
# the 2-rank runs, so their ratio to it is the distribution's cost alone). Then the scheduler's own cost per evaluation (empty
# tasks) and rank 0's serial cost per evaluation (log records appended).
# Usage: scripts/bench_mpi.sh [STUDY] [REPEATS]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
study="${1:-$root/studies/bench_parallel.json}"
repeats="${2:-5}"
sadfor="$root/build/sadfor"
selftest="$root/build/mpi_selftest"
sadfor_mpi="$root/build/sadfor-mpi"
[ -x "$sadfor" ] && [ -x "$sadfor_mpi" ] && [ -x "$selftest" ] || { echo "build/ with MPI first (./run.sh)" >&2; exit 1; }
export OMPI_MCA_btl_vader_single_copy_mechanism=none
if [ "$(id -u)" -eq 0 ]; then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
median() { sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }

names=("1 process x 2 threads" "2 ranks x 1 thread, bound" "2 ranks x 1 thread, --bind-to none" "  the same, mpi_yield_when_idle=1" "mpirun start-up (sadfor-mpi --version)" "1 rank x 2 threads (mpirun -n 1)")
run_config() {  # run_config K OUT: prints "WALL EVAL" of configuration K
  local k="$1" out="$2" t0 t1 text
  rm -rf "$out"
  t0=$(date +%s.%N)
  case "$k" in
    0) text=$("$sadfor" study "$study" --out "$out" --threads 2 --quiet) ;;
    1) text=$(mpirun -n 2 --oversubscribe "$sadfor_mpi" study "$study" --out "$out" --threads 1 --quiet) ;;
    2) text=$(mpirun -n 2 --oversubscribe --bind-to none "$sadfor_mpi" study "$study" --out "$out" --threads 1 --quiet) ;;
    3) text=$(OMPI_MCA_mpi_yield_when_idle=1 mpirun -n 2 --oversubscribe --bind-to none "$sadfor_mpi" study "$study" --out "$out" --threads 1 --quiet) ;;
    4) text=$(mpirun -n 2 --oversubscribe --bind-to none "$sadfor_mpi" --version) ;;
    5) text=$(mpirun -n 1 --oversubscribe --bind-to none "$sadfor_mpi" study "$study" --out "$out" --threads 2 --quiet) ;;
  esac
  t1=$(date +%s.%N)
  local eval
  eval=$(printf '%s\n' "$text" | sed -n 's/.*; \([0-9.]*\) s on [0-9]* thread(s).*/\1/p' | head -1)
  echo "$(echo "$t1 - $t0" | bc -l) ${eval:-0}"
}
declare -A wall evalt rounds
uptime
for r in $(seq 1 "$repeats"); do
  for k in 0 1 2 3 4 5; do
    read -r w e < <(run_config "$k" "$work/out$k")
    wall[$k]+="$w "
    evalt[$k]+="$e "
    [ "$k" -eq 0 ] && { w0=$w; e0=$e; }
    # The ratio within one round, whose runs follow each other closely: robust to a load that
    # changes over the whole benchmark.
    rounds[$k]+="$(echo "$w / $w0" | bc -l) $(echo "$e / $e0" | bc -l);"
  done
done
uptime
n=$(grep -c . "$work/out0/evaluations.log")
printf '%s: %d evaluations, medians of %d interleaved runs (wall | evaluation phase)\n' "$(basename "$study")" "$n" "$repeats"
base=$(printf '%s\n' ${wall[0]} | median)
base_e=$(printf '%s\n' ${evalt[0]} | median)
for k in 0 1 2 3 4 5; do
  mw=$(printf '%s\n' ${wall[$k]} | median)
  me=$(printf '%s\n' ${evalt[$k]} | median)
  if [ "$k" -eq 4 ]; then
    printf '  %-38s %6.2f s               (%s)\n' "${names[$k]}" "$mw" "${wall[$k]}"
  else
    rw=$(printf '%s' "${rounds[$k]}" | tr ';' '\n' | awk 'NF {print $1}' | median)
    re=$(printf '%s' "${rounds[$k]}" | tr ';' '\n' | awk 'NF {print $2}' | median)
    printf '  %-38s %6.2f s | %5.2f s   ratio of medians %.3f | %.3f, median ratio per round %.3f | %.3f   (%s| %s)\n' "${names[$k]}" \
      "$mw" "$me" "$(echo "$mw / $base" | bc -l)" "$(echo "$me / $base_e" | bc -l)" "$rw" "$re" "${wall[$k]}" "${evalt[$k]}"
  fi
done
printf '  time per evaluation on one thread: %.3f ms\n' "$(echo "2000 * $base_e / $n" | bc -l)"
mpirun -n 2 --oversubscribe --bind-to none "$selftest" --overhead 20000
mpirun -n 2 --oversubscribe --bind-to none "$selftest" --overhead 20000 "$work/overhead.log"
