#!/usr/bin/env bash
# Runs the README's ten-minute tour as written: every fenced ```sh block under the heading
# "## Ten-minute tour" (up to the next "## " heading), in order, in a scratch directory.
#
# usage: tests/readme_tour_test.sh SOURCE_DIR SADFOR_BINARY
#
# The tour's commands are written for a user at the repository root: `build/sadfor ...`,
# `studies/...`, outputs under /tmp/sadfor-tour/. Here the scratch directory stands in for the
# root (build/sadfor and studies/ are links to the binary under test and the source's studies),
# and /tmp/sadfor-tour is replaced by a directory inside the scratch one, so that runs of the
# test never share outputs. Fails when a block is missing, when any command exits non-zero, and
# when an expected output file is absent.
set -euo pipefail

if [[ $# -ne 2 ]]; then
  echo "usage: $0 SOURCE_DIR SADFOR_BINARY" >&2
  exit 2
fi
src=$(cd "$1" && pwd)
bin=$2
[[ -x $bin ]] || { echo "FAIL: $bin is not an executable" >&2; exit 1; }
bin=$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")

scratch=$(mktemp -d "${TMPDIR:-/tmp}/sadfor-readme-tour.XXXXXX")
trap 'rm -rf "$scratch"' EXIT
# No out/ yet: the tour must make its own output directory, as it must on a user's machine.
mkdir -p "$scratch/build"
ln -s "$bin" "$scratch/build/sadfor"
ln -s "$src/studies" "$scratch/studies"

# Extract the sh blocks of the tour section.
awk '
  /^## / { in_tour = ($0 ~ /^## Ten-minute tour/) ; next }
  in_tour && /^```sh[[:space:]]*$/ { in_block = 1; blocks++; next }
  in_tour && in_block && /^```[[:space:]]*$/ { in_block = 0; next }
  in_tour && in_block { print }
  END { if (blocks == 0) exit 3 }
' "$src/README.md" > "$scratch/tour.sh" || { echo "FAIL: no \`\`\`sh block under '## Ten-minute tour' in README.md" >&2; exit 1; }

grep -q '/tmp/sadfor-tour' "$scratch/tour.sh" || { echo "FAIL: the tour writes nothing under /tmp/sadfor-tour" >&2; exit 1; }
sed -i "s|/tmp/sadfor-tour|$scratch/out|g" "$scratch/tour.sh"

echo "--- the tour's commands:"
cat "$scratch/tour.sh"
echo "---"

# Each command line runs on its own, so that a failure names its line.
n=0
cmds=()
while IFS= read -r line; do
  [[ -z ${line//[[:space:]]/} || $line =~ ^[[:space:]]*# ]] && continue
  n=$((n + 1))
  cmds+=("$line")
  echo "+ $line"
  if ! (cd "$scratch" && bash -euo pipefail -c "$line" < /dev/null > "$scratch/cmd$n.stdout" 2> "$scratch/cmd$n.stderr"); then
    echo "FAIL: tour command $n exited non-zero: $line" >&2
    tail -n 5 "$scratch/cmd$n.stderr" >&2
    exit 1
  fi
done < "$scratch/tour.sh"
[[ $n -ge 4 ]] || { echo "FAIL: only $n tour commands found" >&2; exit 1; }

# The outputs the README's tour says it writes.
expected=(
  nominal.csv nominal.impacts.csv
  study/evaluations.csv study/study.resolved.json study/tour_study.csv
  optimize/best.json optimize/best.input.json optimize/history.csv
  uq/samples.csv uq/summary.json uq/summary.md
)
if command -v gnuplot > /dev/null; then
  expected+=(study/tour_study.png uq/uq_histogram.png)
fi
status=0
for f in "${expected[@]}"; do
  if [[ ! -s $scratch/out/$f ]]; then
    echo "FAIL: expected output /tmp/sadfor-tour/$f is missing or empty" >&2
    status=1
  fi
done
# A simulate command prints one JSON result.
for i in "${!cmds[@]}"; do
  if [[ ${cmds[$i]} =~ ^[[:space:]]*build/sadfor[[:space:]]+simulate ]]; then
    grep -q '"status"' "$scratch/cmd$((i + 1)).stdout" || { echo "FAIL: '${cmds[$i]}' printed no result" >&2; status=1; }
  fi
done
[[ $status -eq 0 ]] && echo "PASS: $n tour commands ran and wrote ${#expected[@]} expected files"
exit $status
