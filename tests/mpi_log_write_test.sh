#!/usr/bin/env bash
# A distributed study whose evaluation log cannot be written (a file-size limit on the ranks,
# SIGXFSZ ignored, so that rank 0's append fails with EFBIG) ends on every rank with exit status 4
# and one line naming the log, never a hang or exit 2. The limit is set inside the ranks, not on
# the launcher. Usage: mpi_log_write_test.sh SADFOR MPIEXEC FILE WORK_DIR
set -u
sadfor="$1" mpiexec="$2" file="$3" work="$4"
rm -rf "$work"
mkdir -p "$work"
cd "$work" || exit 1
# The hang guard (120 s) is far above the run (a few seconds); it turns a hang into a failure.
timeout -s KILL 120 "$mpiexec" -n 2 --oversubscribe --bind-to none \
  sh -c 'ulimit -f 30; trap "" XFSZ; exec "$0" study "$1" --out o --quiet' "$sadfor" "$file" >out.txt 2>err.txt
rc=$?
if [ "$rc" -ne 4 ]; then
  echo "FAILED: exit $rc (expected 4); stderr: $(cat err.txt)"
  exit 1
fi
# Open MPI adds its own warnings (its shared memory under the same limit); sadfor's is one line.
if [ "$(grep -c '^--out: .*evaluations.log' err.txt)" -ne 1 ]; then
  echo "FAILED: not one line naming the log: $(cat err.txt)"
  exit 1
fi
echo "ok: a log that cannot be written ends the distributed run with exit 4 on every rank"
