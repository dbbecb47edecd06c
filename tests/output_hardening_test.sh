#!/usr/bin/env bash
# Reproducers of issue 22's output problems, one case per run: outputs bound to the directory opened
# at start (item1), no partial plot under a file-size limit (item2), SIGXFSZ and stale temporaries
# (item3), a consistent output set (item4), no output over an input (item8) and an owner claimed
# before the first record (item9). Everything happens in a scratch directory of its own.
# Usage: output_hardening_test.sh SADFOR SOURCE_DIR CASE
set -u
sadfor="$1" src="$2" case="$3"
scratch=$(mktemp -d /tmp/sadfor_hardening_XXXXXX)
trap 'rm -rf "$scratch"' EXIT
cd "$scratch" || exit 1
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
ok() { echo "ok: $*"; }

# A small uq of the realised 76 mm design; $1 samples (16 take about 0.3 s).
uq_doc() {
  cat <<EOF
{"name": "small",
 "base": {"design": {"variant": "V2", "b_mm": 4.25, "L_prime_mm": 2.3, "lambda_deg": 94.57,
                     "alpha_en_deg": 42.71, "alpha_ex_deg": 30.28, "c_mm": 3.33},
          "model": {"restitution": 0.3, "impact_law": "paper", "stop_on_tooth_skip": false}},
 "cases": [{"name": "min", "launch": {"spin_rpm": 7000, "muzzle_velocity_mps": 222, "caliber_mm": 76}}],
 "requirement": {"min_calibers": 400},
 "inputs": [{"key": "design.b_mm", "distribution": "normal", "tolerance_3sigma": 0.01},
            {"key": "model.restitution", "distribution": "uniform", "lower": 0.0, "upper": 0.4}],
 "method": {"name": "monte_carlo", "samples": $1, "seed": ${2:-3}}}
EOF
}

# Exactly one line on stderr (file $1).
one_line() { [ "$(wc -l <"$1")" -eq 1 ] && [ -s "$1" ]; }

# No temporary of sadfor under directory $1.
no_temporaries() { [ -z "$(find "$1" -name '.sadfor-tmp*' -o -name '*.gp' -o -name '*.gp.err')" ]; }

# Every image under $1 complete: a PNG ends with its IEND chunk, an SVG with its closing tag.
images_complete() {
  local f
  for f in $(find "$1" -name '*.png'); do
    [ "$(tail -c 8 "$f" | od -An -tx1 | tr -d ' \n')" = "49454e44ae426082" ] || { echo "incomplete: $f"; return 1; }
  done
  for f in $(find "$1" -name '*.svg'); do
    tail -c 64 "$f" | tr -d ' \n\t' | grep -q '</svg>$' || { echo "incomplete: $f"; return 1; }
  done
}

# Waits (up to 60 s) until file $1 has at least $2 lines.
wait_lines() {
  local i
  for i in $(seq 600); do
    [ -f "$1" ] && [ "$(wc -l <"$1")" -ge "$2" ] && return 0
    sleep 0.1
  done
  return 1
}

# A fake gnuplot in directory $1 that runs $2 (shell code) and exits 1.
fake_gnuplot() {
  mkdir -p "$1"
  printf '#!/bin/sh\n%s\nexit 1\n' "$2" >"$1/gnuplot"
  chmod +x "$1/gnuplot"
}

case "$case" in
item1)
  # A symbolic link as --out is refused before any work.
  uq_doc 16 >u.json
  mkdir real
  ln -s real linked
  "$sadfor" uq u.json --out linked --quiet >/dev/null 2>err.txt
  rc=$?
  [ "$rc" -eq 2 ] && one_line err.txt || fail "symlinked --out: exit $rc, stderr: $(cat err.txt)"
  [ -z "$(ls -A real)" ] || fail "symlinked --out: files written through the link: $(ls -A real)"
  # --out swapped for a link to VICTIM while the run simulates: no output lands in VICTIM.
  uq_doc 400 >big.json
  mkdir victim
  echo VICTIM >victim/summary.md
  "$sadfor" uq big.json --out o --quiet --threads 1 >/dev/null 2>swap.err &
  pid=$!
  wait_lines o/evaluations.log 3 || fail "the run wrote no record"
  [ -e o/summary.json ] && fail "the run finished before the swap (too fast to test)"
  mv o o.old && ln -s victim o
  wait "$pid"
  rc=$?
  [ "$(cat victim/summary.md)" = VICTIM ] || fail "VICTIM/summary.md overwritten"
  [ "$(ls -A victim)" = summary.md ] || fail "files written into VICTIM: $(ls -A victim | tr '\n' ' ')"
  [ -f o.old/summary.json ] || fail "the outputs are not in the directory opened at start (exit $rc: $(cat swap.err))"
  [ "$rc" -eq 0 ] && [ -f o.old/manifest.json ] || fail "swapped run: exit $rc, no whole set in the directory opened at start: $(cat swap.err)"
  no_temporaries . || fail "temporaries left: $(find . -name '.sadfor-tmp*')"
  # A trailing slash would make the kernel follow the link despite O_NOFOLLOW.
  "$sadfor" uq u.json --out linked/ --quiet >/dev/null 2>err.txt
  rc=$?
  [ "$rc" -eq 2 ] && [ -z "$(ls -A real)" ] || fail "--out linked/: exit $rc, written through the link: $(ls -A real | tr '\n' ' ')"
  # --out swapped for another real directory: the outputs, gnuplot's data reads included, stay with
  # the directory opened at start.
  "$sadfor" uq big.json --out p --quiet --threads 1 >/dev/null 2>swap2.err &
  pid=$!
  wait_lines p/evaluations.log 3 || fail "the second run wrote no record"
  mv p p.old && mkdir p
  wait "$pid"
  rc=$?
  [ "$rc" -eq 0 ] && [ -f p.old/manifest.json ] && [ -z "$(ls -A p)" ] ||
    fail "--out swapped for a directory: exit $rc, $(cat swap2.err), new p: $(ls -A p | tr '\n' ' ')"
  ;;
item2)
  # Under a file-size limit with SIGXFSZ ignored gnuplot's writes fail: the run must not report a cut
  # image as written, and none may exist. 4 points: the log (12 KB), the tables and uq_cdf fit in
  # 16 KiB, the histogram's and the scatter plot's images (20-41 KB) do not.
  uq_doc 4 >u.json
  (ulimit -f 16; trap '' XFSZ; exec "$sadfor" uq u.json --out o --quiet >out.txt 2>err.txt)
  rc=$?
  [ "$rc" -eq 4 ] || fail "exit $rc under ulimit -f 16 (expected 4), stderr: $(cat err.txt)"
  [ -s o/summary.json ] || fail "the data files before the plots are not written"
  one_line err.txt || fail "stderr is not one line: $(cat err.txt)"
  images_complete o || fail "a partial image exists"
  no_temporaries o || fail "temporaries left: $(ls -A o | tr '\n' ' ')"
  [ -e o/manifest.json ] && fail "a manifest for an incomplete set"
  ;;
item3)
  # SIGXFSZ at its default action would kill sadfor without a word: one line, exit 4, no temporary.
  (ulimit -f 20; exec "$sadfor" simulate --history h.csv >out.txt 2>err.txt)
  rc=$?
  [ "$rc" -eq 4 ] || fail "simulate --history under ulimit -f 20: exit $rc (expected 4)"
  one_line err.txt && grep -q 'h.csv' err.txt || fail "stderr is not one line naming h.csv: $(cat err.txt)"
  ls h.csv* >/dev/null 2>&1 && fail "left behind: $(ls h.csv*)"
  uq_doc 16 >u.json
  (ulimit -f 20; exec "$sadfor" uq u.json --out q --quiet >out.txt 2>err.txt)
  rc=$?
  [ "$rc" -eq 4 ] && one_line err.txt || fail "uq under ulimit -f 20: exit $rc, stderr: $(cat err.txt)"
  no_temporaries q || fail "uq left temporaries: $(ls -A q | tr '\n' ' ')"
  # Temporaries of a process that is gone are removed at start; one still held open and locked by
  # its writer (a running job) is not.
  mkdir d
  echo stale >d/.sadfor-tmp.h.csv.Ab3dE9
  echo stale >d/.sadfor-tmp.h.impacts.csv.Zz9yY8
  echo held >d/.sadfor-tmp.h.csv.He1dXx
  echo mine >d/h.csv.tmpAb3dE9
  # This shell holds it locked on descriptor 9, as a running writer holds its temporary.
  exec 9<d/.sadfor-tmp.h.csv.He1dXx
  flock -x 9
  (cd d && "$sadfor" simulate --history h.csv >/dev/null 2>err.txt) || fail "simulate --history: $(cat d/err.txt)"
  [ -e d/.sadfor-tmp.h.csv.Ab3dE9 ] || [ -e d/.sadfor-tmp.h.impacts.csv.Zz9yY8 ] && fail "stale temporaries of h.csv kept"
  [ -e d/.sadfor-tmp.h.csv.He1dXx ] || fail "a temporary still held by its writer was removed"
  [ "$(cat d/h.csv.tmpAb3dE9)" = mine ] || fail "the stale sweep removed a user's file named like a temporary"
  exec 9<&-
  mkdir -p s/.sadfor-tmpQw3rTy
  echo stale >s/.sadfor-tmp.summary.json.Ab3dE9
  echo stale >s/.sadfor-tmpQw3rTy/uq_cdf.png
  echo notes >s/notes.tmpAB12cd
  "$sadfor" uq u.json --out s --quiet >/dev/null 2>err.txt || fail "uq: $(cat err.txt)"
  no_temporaries s || fail "stale temporaries of an earlier run kept in --out: $(ls -A s | tr '\n' ' ')"
  [ "$(cat s/notes.tmpAB12cd)" = notes ] || fail "the stale sweep removed the user's notes.tmpAB12cd"
  ;;
item4)
  # A complete run: a manifest, written last, names every output with its size and checksum.
  uq_doc 16 >u.json
  "$sadfor" uq u.json --out o --quiet >/dev/null 2>err.txt || fail "uq: $(cat err.txt)"
  [ -f o/manifest.json ] || fail "no manifest.json"
  if [ -f o/manifest.json ]; then
    /usr/bin/python3 - o <<'EOF' || fail "the manifest does not match the files"
import json, os, sys
d = sys.argv[1]
m = json.load(open(os.path.join(d, "manifest.json")))
def fnv(b):
    h = 0xcbf29ce484222325
    for x in b:
        h = ((h ^ x) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return "%016x" % h
names = set()
for f in m["files"]:
    data = open(os.path.join(d, f["name"]), "rb").read()
    assert len(data) == f["bytes"], f
    assert fnv(data) == f["fnv1a64"], f
    names.add(f["name"])
assert "summary.json" in names and "samples.csv" in names, names
expected = set(x for x in os.listdir(d) if x not in ("manifest.json", "owner.json", "evaluations.log"))
assert names == expected, (names, expected)
EOF
  fi
  # A --restart terminated in its output phase (SIGTERM from the plotter): no plot of the old run
  # beside the new data, no manifest, no temporaries.
  comm=$(basename "$sadfor" | cut -c1-15)
  fake_gnuplot term 'p=$PPID; while [ "$p" -gt 1 ]; do [ "$(cat /proc/$p/comm)" = '"$comm"' ] && { kill -TERM $p; sleep 5; }; p=$(cut -d" " -f4 /proc/$p/stat); done'
  uq_doc 16 7 >u7.json
  PATH="$scratch/term:$PATH" "$sadfor" uq u7.json --out o --restart --quiet >/dev/null 2>err.txt
  rc=$?
  [ "$rc" -eq 143 ] || fail "terminated restart: exit $rc (expected 143)"
  # Killed at the first image (the histogram's): its data file is new, no image and neither of the
  # later plots' data files (all of which the old run had written) may be there.
  ls o/*.png o/*.svg o/uq_cdf.dat o/uq_scatter.dat >/dev/null 2>&1 &&
    fail "the old run's plots beside the new data: $(ls o/uq_* | tr '\n' ' ')"
  [ -e o/manifest.json ] && fail "a manifest after an interrupted output phase"
  no_temporaries o || fail "leftovers: $(ls -A o | tr '\n' ' ')"
  # gnuplot failing: exit 4 (outputs were written, not bad input), no .gp/.gp.err, no manifest.
  "$sadfor" uq u.json --out f --quiet >/dev/null 2>&1 || fail "uq into f"
  fake_gnuplot bad 'echo "gnuplot broken" >&2'
  PATH="$scratch/bad:$PATH" "$sadfor" uq u7.json --out f --restart --quiet >/dev/null 2>err.txt
  rc=$?
  [ "$rc" -eq 4 ] || fail "failing gnuplot: exit $rc (expected 4)"
  one_line err.txt || fail "failing gnuplot: stderr not one line: $(cat err.txt)"
  ls f/*.png f/*.svg f/uq_cdf.dat f/uq_scatter.dat >/dev/null 2>&1 && fail "failing gnuplot: old plots left: $(ls f/uq_* | tr '\n' ' ')"
  [ -e f/manifest.json ] && fail "failing gnuplot: a manifest for an incomplete set"
  no_temporaries f || fail "failing gnuplot: leftovers $(ls -A f | tr '\n' ' ')"
  ;;
sigint_output)
  # SIGINT in the output phase, while gnuplot draws the first plot: the run stops with 130 and the
  # files it had written are removed (no set that looks whole, no temporaries), the log keeps every
  # evaluation, and --resume writes the whole set. Once with the signal to sadfor alone (kill), once
  # to its whole process group, as Ctrl-C in a terminal sends it (gnuplot then dies of it too).
  uq_doc 16 >u.json
  real=$(command -v gnuplot)
  mkdir -p one group
  printf '#!/bin/sh\nkill -INT $PPID\nfor i in $(seq 200); do [ -e %s/release ] && break; sleep 0.05; done\ntouch %s/went_on\n[ -n "%s" ] && exec %s "$@"\nexit 1\n' \
    "$scratch" "$scratch" "$real" "$real" >one/gnuplot
  printf '#!/bin/sh\nkill -INT 0\nexit 1\n' >group/gnuplot
  chmod +x one/gnuplot group/gnuplot
  for how in one group; do
    rm -f "$scratch/release" "$scratch/went_on"
    PATH="$scratch/$how:$PATH" setsid -w "$sadfor" uq u.json --out "o_$how" --quiet >out.txt 2>err.txt
    rc=$?
    touch "$scratch/release"
    sleep 0.2
    [ "$rc" -eq 130 ] || fail "$how: SIGINT in the output phase: exit $rc (expected 130), stderr: $(cat err.txt)"
    one_line err.txt && grep -q -- '--resume' err.txt || fail "$how: stderr is not one line naming --resume: $(cat err.txt)"
    [ -e "$scratch/went_on" ] && fail "$how: gnuplot was left running after the interrupt"
    [ -e "o_$how/manifest.json" ] && fail "$how: a manifest after an interrupted output phase"
    left=$(ls -A "o_$how" | grep -v -x -e evaluations.log -e owner.json | tr '\n' ' ')
    [ -z "$left" ] || fail "$how: outputs of the interrupted output phase left: $left"
    [ "$(grep -c '"key":' "o_$how/evaluations.log")" -eq 16 ] || fail "$how: the log does not hold the 16 evaluations"
    "$sadfor" uq u.json --out "o_$how" --resume --quiet >out.txt 2>err.txt
    rc=$?
    [ "$rc" -eq 0 ] && [ -f "o_$how/manifest.json" ] && [ -f "o_$how/samples.csv" ] && grep -q '16 reused' out.txt ||
      fail "$how: --resume after the interrupt: exit $rc, $(cat out.txt err.txt)"
  done
  ;;
item8)
  uq_doc 16 >u.json
  for name in summary.json samples.csv summary.md; do
    mkdir "o_$name"
    cp u.json "o_$name/$name"
    "$sadfor" uq "o_$name/$name" --out "o_$name" --quiet >/dev/null 2>err.txt
    rc=$?
    [ "$rc" -eq 2 ] && one_line err.txt || fail "uq DIR/$name --out DIR: exit $rc, stderr: $(cat err.txt)"
    cmp -s u.json "o_$name/$name" || fail "uq overwrote its input DIR/$name"
  done
  mkdir hl
  ln u.json hl/summary.json
  "$sadfor" uq u.json --out hl --quiet >/dev/null 2>err.txt
  rc=$?
  [ "$rc" -eq 2 ] || fail "uq with its input hard-linked as an output: exit $rc"
  mkdir p
  cp "$src/studies/pareto_57mm.json" p/pareto.csv
  cp p/pareto.csv pareto.orig
  timeout 120 "$sadfor" optimize p/pareto.csv --out p --quiet >/dev/null 2>err.txt
  rc=$?
  [ "$rc" -eq 2 ] && one_line err.txt || fail "optimize DIR/pareto.csv --out DIR: exit $rc, stderr: $(cat err.txt)"
  cmp -s pareto.orig p/pareto.csv || fail "optimize overwrote its input DIR/pareto.csv"
  # A valid simulate input: the resolved input of the nominal run.
  "$sadfor" simulate | /usr/bin/python3 -c 'import json, sys; print(json.dumps(json.load(sys.stdin)["input"]))' >in.json
  cp in.json in.orig
  "$sadfor" simulate in.json --history in.json >/dev/null 2>err.txt
  rc=$?
  [ "$rc" -eq 2 ] && one_line err.txt || fail "simulate in.json --history in.json: exit $rc"
  cmp -s in.json in.orig || fail "simulate overwrote its input"
  cp in.orig h.impacts.csv
  "$sadfor" simulate h.impacts.csv --history h.csv >/dev/null 2>err.txt
  rc=$?
  [ "$rc" -eq 2 ] || fail "simulate h.impacts.csv --history h.csv: exit $rc"
  cmp -s h.impacts.csv in.orig || fail "simulate overwrote its input through the impact log"
  "$sadfor" simulate in.json --history h2.csv >/dev/null 2>err.txt || fail "simulate with a history beside its input: $(cat err.txt)"
  ;;
item9)
  # A uq interrupted by SIGINT still owns its directory: another command may neither append to its
  # log (--resume) nor wipe it (--restart).
  uq_doc 400 >big.json
  "$sadfor" uq big.json --out o --quiet --threads 1 >/dev/null 2>int.err &
  pid=$!
  wait_lines o/evaluations.log 3 || fail "the run wrote no record"
  kill -INT "$pid"
  wait "$pid"
  rc=$?
  [ "$rc" -eq 130 ] || fail "interrupted uq: exit $rc"
  before=$(md5sum <o/evaluations.log)
  "$sadfor" study "$src/studies/tour_study.json" --out o --resume --quiet >/dev/null 2>err.txt
  rc=$?
  [ "$rc" -eq 2 ] && one_line err.txt && grep -q 'uq' err.txt || fail "study --resume on a uq's directory: exit $rc, $(cat err.txt)"
  "$sadfor" optimize "$src/studies/optimize_76mm.json" --out o --restart --quiet >/dev/null 2>err.txt
  rc=$?
  [ "$rc" -eq 2 ] && one_line err.txt && grep -q 'uq' err.txt || fail "optimize --restart on a uq's directory: exit $rc, $(cat err.txt)"
  "$sadfor" study "$src/studies/tour_study.json" --out o --restart --quiet >/dev/null 2>err.txt
  rc=$?
  [ "$rc" -eq 2 ] || fail "study --restart on a uq's directory: exit $rc"
  [ "$(md5sum <o/evaluations.log)" = "$before" ] || fail "the uq's log was changed"
  # Its own --resume still finishes it.
  "$sadfor" uq big.json --out o --quiet --resume >/dev/null 2>err.txt || fail "uq --resume: $(cat err.txt)"
  ;;
adversarial)
  # What an adversarial pass on these items tried, kept as regressions.
  uq_doc 4 >u.json
  # A manifest forged to list files outside --out: --restart removes none of them.
  "$sadfor" uq u.json --out m --quiet >/dev/null 2>&1 || fail "uq into m"
  echo V >victim
  /usr/bin/python3 - m "$scratch/victim" <<'PY'
import json, sys
p = sys.argv[1] + "/manifest.json"
m = json.load(open(p))
m["files"] += [{"name": "../victim", "bytes": 2, "fnv1a64": "0"}, {"name": sys.argv[2], "bytes": 2, "fnv1a64": "0"}]
json.dump(m, open(p, "w"))
PY
  "$sadfor" uq u.json --out m --quiet --restart >/dev/null 2>err.txt || fail "restart with a forged manifest: $(cat err.txt)"
  [ -f victim ] || fail "a forged manifest made --restart remove a file outside --out"
  # Links named like temporaries are not followed or removed by the stale sweep.
  mkdir t r
  echo V >r/f
  ln -s ../victim t/.sadfor-tmp.summary.json.AAAAAA
  ln -s ../r t/.sadfor-tmpBBBBBB
  "$sadfor" uq u.json --out t --quiet >/dev/null 2>err.txt || fail "uq into t: $(cat err.txt)"
  [ -f victim ] && [ -f r/f ] || fail "the stale sweep followed a link"
  # The input as a link to an output, as the log, as the owner file: refused, unchanged.
  for name in summary.json evaluations.log owner.json; do
    rm -rf i
    mkdir i
    cp u.json "i/$name"
    ln -sf "i/$name" link.json
    "$sadfor" uq link.json --out i --quiet --restart >/dev/null 2>err.txt
    rc=$?
    [ "$rc" -eq 2 ] && cmp -s u.json "i/$name" || fail "input as i/$name through a link: exit $rc"
  done
  # A gnuplot that exits 0 with a cut PNG: not published, exit 4.
  mkdir cut
  cat >cut/gnuplot <<'GP'
#!/bin/sh
out=$(sed -n 's/^set output "\(.*\)"$/\1/p' "$1" | head -1)
printf '\211PNG\r\n\032\nhalf' >"$out"
exit 0
GP
  chmod +x cut/gnuplot
  PATH="$scratch/cut:$PATH" "$sadfor" uq u.json --out c --quiet >/dev/null 2>err.txt
  rc=$?
  [ "$rc" -eq 4 ] && one_line err.txt || fail "a cut PNG with exit 0: exit $rc, $(cat err.txt)"
  ls c/*.png >/dev/null 2>&1 && fail "a cut PNG was published"
  # stdout that cannot be written is an I/O failure, not bad input.
  "$sadfor" simulate >/dev/full 2>err.txt
  rc=$?
  [ "$rc" -eq 4 ] && one_line err.txt || fail "stdout /dev/full: exit $rc"
  ;;
*)
  echo "unknown case $case"
  exit 2
  ;;
esac
if [ "$failures" -gt 0 ]; then exit 1; fi
ok "$case"
