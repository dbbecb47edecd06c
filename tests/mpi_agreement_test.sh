#!/usr/bin/env bash
# The start agreement of the distributed commands (cluster/agreement): ranks whose command lines or
# inputs differ, or whose input cannot be read, all stop with exit status 2 before any work, rank 0
# printing one line that names the offending rank, instead of wrong results, an MPI abort or a hang.
# Each case runs rank 0 and rank 1 with different command lines (mpirun's A : B form) under a
# timeout. Usage: mpi_agreement_test.sh SADFOR MPIEXEC STUDY_FILE UQ_FILE WORK_DIR CASE (one of the
# names below: each takes a few seconds, mostly mpirun's start and its ending of a failed job).
set -euo pipefail
sadfor="$1" mpiexec="$2" study="$3" uq="$4" work="$5" case="$6"
rm -rf "$work"
mkdir -p "$work"
fail() { echo "FAILED: $*" >&2; exit 1; }

# A copy of the study that differs in one value (151 lambdas instead of 150).
sed 's/"count": 150/"count": 151/' "$study" >"$work/other.json"
cmp -s "$study" "$work/other.json" && fail "the copy of $study does not differ"

# expect NAME PATTERN RANK0_ARGS... -- RANK1_ARGS...: exit 2 within the timeout, exactly one line of
# sadfor's on stderr (mpirun's own notice about the exit status is boxed in dashes and skipped),
# matching PATTERN, and no output directory.
expect() {
  local name="$1" pattern="$2"
  shift 2
  local rank0=() rank1=()
  while [ "$1" != "--" ]; do rank0+=("$1"); shift; done
  shift
  rank1=("$@")
  local rc=0
  timeout 60 "$mpiexec" --oversubscribe --bind-to none -n 1 "$sadfor" "${rank0[@]}" : -n 1 "$sadfor" "${rank1[@]}" \
    >"$work/$name.out" 2>"$work/$name.err" || rc=$?
  [ "$rc" -ne 124 ] || fail "$name: still running after 60 s (a hang)"
  [ "$rc" -eq 2 ] || fail "$name: exit status $rc, expected 2; stderr: $(head -5 "$work/$name.err")"
  local lines
  lines=$(awk '/^-----/ { boxed = !boxed; next } !boxed' "$work/$name.err")
  [ "$(printf '%s\n' "$lines" | grep -c .)" -eq 1 ] || fail "$name: expected one line on stderr, got: $lines"
  printf '%s\n' "$lines" | grep -qE "$pattern" || fail "$name: the line does not match /$pattern/: $lines"
  [ ! -e "$work/out" ] || fail "$name: $work/out was created"
  [ -n "${ANSWERS_ON_STDOUT:-}" ] || [ ! -s "$work/$name.out" ] || fail "$name: wrote to stdout: $(head -3 "$work/$name.out")"
  echo "$name: exit 2: $lines"
}

out="$work/out"
case "$case" in
  differing_file)
    expect differing_file '^sadfor: rank 1: input file ".*": differs from rank 0.s \(fingerprint [0-9a-f]{16}, rank 0.s [0-9a-f]{16}\): every rank must read identical inputs$' \
      study "$study" --out "$out" --quiet -- study "$work/other.json" --out "$out" --quiet ;;
  missing_file)
    expect missing_file "^sadfor: rank 1: $work/missing.json: " \
      study "$study" --out "$out" --quiet -- study "$work/missing.json" --out "$out" --quiet ;;
  missing_on_rank_0)  # rank 0's own failure reads as in one process
    expect missing_on_rank_0 "^$work/missing.json: " \
      study "$work/missing.json" --out "$out" --quiet -- study "$study" --out "$out" --quiet ;;
  other_command)
    expect other_command '^sadfor: rank 1: command "uq": differs from rank 0.s "study": every rank must run the same command line$' \
      study "$study" --out "$out" --quiet -- uq "$uq" --out "$out" --quiet ;;
  other_options)
    expect other_options '^sadfor: rank 1: --out, --resume, --restart: differ from rank 0.s: every rank must run the same command line$' \
      study "$study" --out "$out" --quiet -- study "$study" --out "$out" --quiet --restart ;;
  bad_command_line)
    expect bad_command_line '^sadfor: rank 1: --out is required$' \
      study "$study" --out "$out" --quiet -- study "$study" --quiet ;;
  version_on_rank_1)  # rank 1 answers --version (on stdout) and still takes part
    ANSWERS_ON_STDOUT=1 expect version_on_rank_1 '^sadfor: rank 1: command "--version": differs from rank 0.s "study": every rank must run the same command line$' \
      study "$study" --out "$out" --quiet -- --version ;;
  *) fail "unknown case $case" ;;
esac
