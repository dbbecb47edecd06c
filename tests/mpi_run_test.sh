#!/usr/bin/env bash
# A distributed command (study, optimize or uq) over 2 MPI ranks writes outputs byte-identical to
# the single-process run; with "kill", a run whose worker rank is killed resumes with --resume to the
# same outputs, no finished evaluation lost or repeated (the log equals the single run's as a
# multiset of records). With "threads", the ranks also run 2 threads each (the emitted records then
# leave a rank from its arena threads). Usage: mpi_run_test.sh COMMAND SADFOR MPIEXEC FILE WORK_DIR
# [kill] [threads]
set -euo pipefail
command="$1" sadfor="$2" mpiexec="$3" file="$4" work="$5"
kill=no thread_counts=1
for option in "${@:6}"; do
  case "$option" in
    kill) kill=kill ;;
    threads) thread_counts="1 2" ;;
    *) echo "unknown option $option" >&2; exit 2 ;;
  esac
done
rm -rf "$work"
mkdir -p "$work"
# Not bound to a core each (Open MPI's default for 2 ranks), so that a rank's 2 threads are 2.
mpi=("$mpiexec" -n 2 --oversubscribe --bind-to none)

fail() { echo "FAILED: $*" >&2; exit 1; }
same_outputs() {  # every output file equal; the log equal as a multiset of records (its order is arrival order)
  diff -r -x evaluations.log -x .lock -x '*.lock' "$1" "$2" >/dev/null || fail "outputs of $1 and $2 differ: $(diff -rq -x evaluations.log -x .lock "$1" "$2" | head -3)"
  cmp -s <(sort "$1/evaluations.log") <(sort "$2/evaluations.log") || fail "logs of $1 and $2 differ"
}

same_resumed_outputs() {  # as same_outputs, but a JSON summary's log_audit says what the resume's audit checked
  diff -r -x evaluations.log -x .lock -x '*.lock' -x '*.json' "$1" "$2" >/dev/null || fail "outputs of $1 and $2 differ: $(diff -rq -x evaluations.log -x .lock -x '*.json' "$1" "$2" | head -3)"
  cmp -s <(sort "$1/evaluations.log") <(sort "$2/evaluations.log") || fail "logs of $1 and $2 differ"
  (cd "$1" && find . -name '*.json') | while read -r f; do
    /usr/bin/python3 - "$1/$f" "$2/$f" <<'PY' || fail "$f differs beyond its log_audit, or that audit did not finish"
import json, sys
a, b = (json.load(open(p, encoding="utf-8")) for p in sys.argv[1:3])
audit = b.pop("log_audit", None) if isinstance(b, dict) else None
if isinstance(a, dict): a.pop("log_audit", None)
if sys.argv[1].endswith("/manifest.json"):  # a JSON file's checksum covers its log_audit; the files are compared here
    for m in (a, b):
        for e in m["files"]:
            if e["name"].endswith(".json"): e.pop("bytes"), e.pop("fnv1a64")
ok = a == b and (audit is None or (audit["status"] in ("bit-identical", "nothing reused") and audit["audited"] == audit["sample"]))
sys.exit(0 if ok else 1)
PY
  done
  # The resume reused the killed run's records, and rank 0's audit re-ran some of them.
  local main=""
  case "$command" in uq) main=summary.json ;; optimize) main=best.json ;; esac
  [ -z "$main" ] || /usr/bin/python3 -c 'import json, sys; a = json.load(open(sys.argv[1]))["log_audit"]; sys.exit(0 if a["reused"] > 0 and a["audited"] > 0 else 1)' "$2/$main" ||
    fail "$main: the resume's log_audit reports no audited reuse"
}

# Every run writes to the same $work/out (figures name their data file by path) and is then moved.
"$sadfor" "$command" "$file" --out "$work/out" --threads 2 --quiet >/dev/null
mv "$work/out" "$work/single"
for threads in $thread_counts; do
  "${mpi[@]}" "$sadfor" "$command" "$file" --out "$work/out" --threads "$threads" --quiet >/dev/null
  same_outputs "$work/single" "$work/out"
  mv "$work/out" "$work/ranks_x$threads"
done
total=$(grep -c . "$work/single/evaluations.log")
echo "$command: 2 ranks x {$thread_counts} thread(s): byte-identical to 1 process x 2 threads ($total evaluations)"
[ "$kill" = kill ] || exit 0

# Kill rank 1 once rank 0 has logged a few evaluations; the job dies; --resume finishes it.
"${mpi[@]}" "$sadfor" "$command" "$file" --out "$work/out" --threads 1 --quiet >/dev/null 2>&1 &
launcher=$!
for _ in $(seq 1 6000); do
  [ -f "$work/out/evaluations.log" ] && [ "$(wc -l <"$work/out/evaluations.log")" -ge 10 ] && break
  sleep 0.01
done
victim=""
for pid in $(pgrep -P "$launcher" || true); do
  if tr '\0' '\n' <"/proc/$pid/environ" 2>/dev/null | grep -qx 'OMPI_COMM_WORLD_RANK=1'; then victim=$pid; fi
done
[ -n "$victim" ] || fail "no rank-1 process found under mpirun $launcher (did the run finish before the kill?)"
kill -KILL "$victim"
if wait "$launcher"; then fail "the job whose rank 1 was killed exited 0"; fi
before=$(grep -c '"key"' "$work/out/evaluations.log" || true)
[ "$before" -lt "$total" ] || fail "all $total evaluations finished before the kill"
"${mpi[@]}" "$sadfor" "$command" "$file" --out "$work/out" --threads 1 --quiet --resume >/dev/null
same_resumed_outputs "$work/single" "$work/out"
keys=$(grep -o '"key":"[0-9a-f]*"' "$work/out/evaluations.log" | sort -u | wc -l)
distinct=$(grep -o '"key":"[0-9a-f]*"' "$work/single/evaluations.log" | sort -u | wc -l)
[ "$keys" -eq "$distinct" ] || fail "$keys distinct evaluations in the log, expected $distinct"
echo "$command: killed rank 1 after $before of $total evaluations; resumed to the same outputs and log"
