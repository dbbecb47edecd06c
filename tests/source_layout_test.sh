#!/usr/bin/env bash
# The source layout's rules (scripts/check_layout.py) hold for the repository, and the checker
# itself fails on trees that break each rule: an upward include, an include cycle between files,
# and a folder with more than 12 concepts.
# Usage: source_layout_test.sh PYTHON3 SOURCE_DIR
set -u
py="$1" src="$2"
"$py" "$src/scripts/check_layout.py" "$src" || { echo "FAIL: the repository breaks its layout rules"; exit 1; }
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
expect_violation() {  # expect_violation NAME: the tree in $scratch/NAME must fail the check
  if "$py" "$src/scripts/check_layout.py" "$scratch/$1" > "$scratch/$1.out"; then
    echo "FAIL: the checker passed a tree with $1"; cat "$scratch/$1.out"; exit 1
  fi
  grep VIOLATION "$scratch/$1.out"
}
mkdir -p "$scratch/upward/io" "$scratch/upward/commands/x"
echo '#include "commands/x/y.h"' > "$scratch/upward/io/a.h"
touch "$scratch/upward/commands/x/y.h"
expect_violation upward
mkdir -p "$scratch/cycle/core"
echo '#include "core/b.h"' > "$scratch/cycle/core/a.h"
echo '#include "core/a.h"' > "$scratch/cycle/core/b.h"
expect_violation cycle
mkdir -p "$scratch/crowded/uq"
for i in $(seq 1 13); do touch "$scratch/crowded/uq/c$i.h" "$scratch/crowded/uq/c$i.cpp"; done
expect_violation crowded
echo "ok: the layout rules hold and the checker catches each kind of violation"
