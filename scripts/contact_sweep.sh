#!/usr/bin/env bash
# contact_sweep.sh N SEED: runs N random designs through `sadfor simulate --history` and checks each
# history with the independent contact-invariant checker (build/check_penetration), then prints a
# summary: runs by status, inputs rejected (exit 2), timeouts, runs in which a tooth tip went deeper
# than TOL_MM into a pallet solid, the deepest one and the slowest run.
#
# The designs are drawn uniformly from the README's input ranges around the nominal design:
# design.b_mm [4.15, 4.35], design.lambda_deg [92, 97], design.L_prime_mm [2.25, 2.35],
# model.restitution [0, 1], model.impact_law {newton, paper}, model.mu and model.mu1 [0, 0.3],
# launch.spin_rpm [3000, 25000]. One awk srand(SEED) stream draws them all, so the same SEED gives
# the same designs with the same awk (the draws are listed in the per-run table).
#
# Environment: SADFOR_BUILD (default <repo>/build) holds sadfor and check_penetration;
# TOL_MM (default 1e-3, 1 um) is the depth counted as a violation; SWEEP_DIR (default: a new
# temporary directory) receives runs.tsv and every run's JSON, history and checker line.
set -euo pipefail

if [ "$#" -ne 2 ] || ! [[ "$1" =~ ^[0-9]+$ ]] || ! [[ "$2" =~ ^[0-9]+$ ]]; then
  echo "usage: $0 N SEED   (N runs, integer SEED)" >&2
  exit 2
fi
n_runs=$1
seed=$2
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${SADFOR_BUILD:-$root/build}"
tol="${TOL_MM:-1e-3}"
sadfor="$build/sadfor"
checker="$build/check_penetration"
for exe in "$sadfor" "$checker"; do
  if [ ! -x "$exe" ]; then
    echo "$0: $exe not built (cmake --build $build -j2 --target sadfor check_penetration)" >&2
    exit 2
  fi
done
dir="${SWEEP_DIR:-$(mktemp -d "${TMPDIR:-/tmp}/contact_sweep.XXXXXX")}"
mkdir -p "$dir"
table="$dir/runs.tsv"

# One line of --set arguments per run.
draws="$(awk -v n="$n_runs" -v seed="$seed" 'BEGIN {
  srand(seed)
  for (i = 0; i < n; ++i) {
    # One rand() per statement: the order in which awk evaluates function arguments is not fixed.
    law = rand() < 0.5 ? "newton" : "paper"
    b = 4.15 + 0.20 * rand()
    lambda = 92 + 5 * rand()
    lp = 2.25 + 0.10 * rand()
    er = rand()
    mu = 0.3 * rand()
    mu1 = 0.3 * rand()
    spin = 3000 + 22000 * rand()
    printf "--set design.b_mm=%.4f --set design.lambda_deg=%.3f --set design.L_prime_mm=%.4f", b, lambda, lp
    printf " --set model.restitution=%.3f --set model.impact_law=%s", er, law
    printf " --set model.mu=%.3f --set model.mu1=%.3f --set launch.spin_rpm=%.0f\n", mu, mu1, spin
  }
}')"

printf 'run\texit\tstatus\tseconds\tmax_depth_mm\trows_over_tol\tepisodes_over_tol\tworst\tmax_face_depth_mm\tsets\n' >"$table"
i=0
while IFS= read -r sets; do
  [ -n "$sets" ] || continue
  json="$dir/run$i.json"
  csv="$dir/run$i.csv"
  start=$(date +%s.%N)
  read -r -a set_args <<<"$sets"
  set +e
  timeout 20 "$sadfor" simulate "${set_args[@]}" --history "$csv" >"$json" 2>"$dir/run$i.err" </dev/null
  rc=$?
  set -e
  secs=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.3f", b - a }')
  status=-
  depth=-
  rows=-
  episodes=-
  worst=-
  face_depth=-
  if [ "$rc" -eq 0 ]; then
    # The JSON is indented by 2, so the top-level status is the one line with exactly that indent.
    status=$(sed -n 's/^  "status": "\([a-z_]*\)",\{0,1\}$/\1/p' "$json")
    set +e
    line=$("$checker" "$json" "$csv" "$tol" 2>&1 </dev/null)
    crc=$?
    set -e
    echo "$line" >"$dir/run$i.check"
    if [ "$crc" -eq 2 ]; then
      status="$status(checker_error)"
    else
      depth=$(sed -n 's/.*max_depth_mm=\([^ ]*\).*/\1/p' <<<"$line")
      rows=$(sed -n 's/.*rows_over_tol=\([^ ]*\).*/\1/p' <<<"$line")
      episodes=$(sed -n 's/.*episodes_over_tol=\([^ ]*\).*/\1/p' <<<"$line")
      worst=$(sed -n 's/.*worst=\([^ ]*\).*/\1/p' <<<"$line")
      face_depth=$(sed -n 's/.*max_face_depth_mm=\([^ ]*\).*/\1/p' <<<"$line")
    fi
  elif [ "$rc" -eq 2 ]; then
    status=rejected
  elif [ "$rc" -eq 124 ]; then
    status=timeout
  else
    status="exit$rc"
  fi
  printf '%d\t%d\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$i" "$rc" "$status" "$secs" "$depth" "$rows" "$episodes" \
    "$worst" "$face_depth" "$sets" >>"$table"
  i=$((i + 1))
done <<<"$draws"

awk -F'\t' -v tol="$tol" -v table="$table" '
# The known outcomes in a fixed order (the order of awk "for in" is unspecified), then any others.
function print_counts(title, counts,    known, done, k, n, s, line) {
  n = split("armed stalled tooth_skip jam event_limit time_limit rejected timeout", known, " ")
  line = title
  for (k = 1; k <= n; ++k)
    if (known[k] in counts) { line = line " " known[k] "=" counts[known[k]]; done[known[k]] = 1 }
  for (s in counts)
    if (!(s in done)) line = line " " s "=" counts[s]
  print line
}
NR > 1 {
  ++runs
  ++by_status[$3]
  if ($5 != "-") {
    ++checked
    law = $10
    sub(/.*impact_law=/, "", law)
    sub(/ .*/, "", law)
    ++checked_by_law[law]
    if ($5 + 0 > tol + 0) {
      ++violations; viol_rows += $6; viol_episodes += $7; ++viol_by_status[$3]; ++viol_by_law[law]
    }
    if (checked == 1 || $5 + 0 > max_depth) { max_depth = $5 + 0; max_run = $1; max_worst = $8; max_sets = $10 }
    if (checked == 1 || $9 + 0 > max_face) { max_face = $9 + 0; face_run = $1 }
  }
  if (runs == 1 || $4 + 0 > slowest) { slowest = $4 + 0; slow_run = $1; slow_status = $3; slow_sets = $10 }
} END {
  printf "runs: %d (table %s)\n", runs, table
  print_counts("status:", by_status)
  printf "rejected inputs (exit 2): %d; timeouts (20 s): %d\n", by_status["rejected"], by_status["timeout"]
  printf "checked: %d; violations (max depth > %s mm): %d runs, %d rows, %d episodes\n", \
         checked, tol, violations, viol_rows, viol_episodes
  if (violations > 0) {
    print_counts("violations by status:", viol_by_status)
    printf "violations by impact law: newton=%d of %d, paper=%d of %d\n", \
           viol_by_law["newton"], checked_by_law["newton"], viol_by_law["paper"], checked_by_law["paper"]
  }
  if (checked > 0) {
    printf "max depth: %.6g mm in run %d (worst %s) %s\n", max_depth, max_run, max_worst, max_sets
    printf "max depth below a face line alone (-gap, tip over the face): %.6g mm in run %d\n", max_face, face_run
  }
  printf "slowest: %.3f s, run %d (%s) %s\n", slowest, slow_run, slow_status, slow_sets
}' "$table"
