#!/usr/bin/env bash
# The one-process `sadfor` (built without MPI) started on 2 ranks by mpirun must refuse, naming
# sadfor-mpi, instead of running the whole command twice over one output.
# Usage: mpi_serial_refusal_test.sh SADFOR MPIEXEC
set -u
sadfor="$1" mpiexec="$2"
out=$(timeout 60 "$mpiexec" -n 2 --oversubscribe "$sadfor" simulate 2>&1 </dev/null)
rc=$?
echo "$out"
if [ "$rc" -eq 0 ]; then echo "FAIL: exit 0 under mpirun -n 2"; exit 1; fi
grep -q 'this sadfor has no MPI (2 processes were started): run sadfor-mpi under mpirun' <<<"$out" ||
  { echo "FAIL: no refusal naming sadfor-mpi"; exit 1; }
if grep -q '"arming_time_s"' <<<"$out"; then echo "FAIL: a rank ran the simulation"; exit 1; fi
echo "ok: refused with exit $rc"
