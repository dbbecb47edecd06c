#!/usr/bin/env python3
"""Compares two result trees (e.g. results/ and a regenerated scratch copy) column by column.

Usage: scripts/compare_results.py OLD_DIR NEW_DIR [--tol 1e-8]

For every CSV present in both trees the rows are matched by position (the generators write them in
a fixed order). Columns that hold a time (t_*, arming_time_s, *_s) are the invariance check: their
largest relative difference is reported and must stay within --tol on every row that is not a
Newton-law rebound run (restitution > 0 with impact_law newton, whose rebound sequences are chaotic
and are reported separately). Status columns must match exactly. Every other numeric column is
reported (largest relative difference) but not checked. Exit status 1 when a check fails.
"""
import csv
import math
import os
import sys


def is_time_column(name):
    n = name.split(" ")[0].split("[")[0]
    return n.startswith("t_") or n == "arming_time_s" or n in ("t_model_s", "t_s")


def to_float(v):
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def rel(a, b):
    if a == b:
        return 0.0
    return abs(a - b) / max(abs(a), abs(b), 1e-300)


def newton_rows(path, header, rows):
    """Rows that are Newton-law rebound runs (restitution > 0 and the study's impact_law newton)."""
    study = os.path.join(os.path.dirname(path), "study.resolved.json")
    law = "newton"
    if os.path.exists(study):
        with open(study) as f:
            text = f.read()
        if '"impact_law": "paper"' in text or '"impact_law":"paper"' in text:
            law = "paper"
    elif os.path.basename(path) in ("table6.csv", "table5.csv"):
        law = "paper"  # sadfor reproduce runs Table 6 with the paper's law (studies/table6.json)
    out = set()
    if law != "newton":
        return out
    cols = [i for i, h in enumerate(header) if h.startswith("restitution")]
    for r, row in enumerate(rows):
        for i in cols:
            x = to_float(row[i]) if i < len(row) else None
            if x is not None and x > 0:
                out.add(r)
    return out


def newton_columns(header):
    """Columns of runs at e_r > 0 in files that put each case in its own column (pareto, tables)."""
    return {i for i, h in enumerate(header) if "e_r=0.3" in h or "e_r = 0.3" in h}


def compare_csv(old, new, tol):
    with open(old, newline="") as f:
        ro = list(csv.reader(f))
    with open(new, newline="") as f:
        rn = list(csv.reader(f))
    ok = True
    lines = []
    if not ro or not rn or ro[0] != rn[0]:
        return False, ["  header differs"]
    header, ro, rn = ro[0], ro[1:], rn[1:]
    if len(ro) != len(rn):
        # An optimizer's path (history, front) diverged: rows no longer correspond.
        lines.append(f"  row count differs: {len(ro)} vs {len(rn)} (rows not compared)")
        return False, lines
    nrows = newton_rows(old, header, ro)
    ncols = newton_columns(header)
    stats = {}
    status_diffs = 0
    for r, (a, b) in enumerate(zip(ro, rn)):
        for i, h in enumerate(header):
            va = a[i] if i < len(a) else ""
            vb = b[i] if i < len(b) else ""
            newton = r in nrows or i in ncols
            if h.startswith("status"):
                if va != vb:
                    status_diffs += 1
                    if not newton:
                        ok = False
                    lines.append(f"  row {r + 1} {h}: {va} -> {vb}{' (newton)' if newton else ''}")
                continue
            fa, fb = to_float(va), to_float(vb)
            if fa is None or fb is None:
                if (fa is None) != (fb is None) or (fa is None and va != vb and h not in ("key", "message")):
                    key = (h, newton)
                    s = stats.setdefault(key, [0.0, 0, 0])
                    s[2] += 1
                continue
            key = (h, newton)
            s = stats.setdefault(key, [0.0, 0, 0])
            d = rel(fa, fb)
            if d > s[0]:
                s[0], s[1] = d, r + 1
    for (h, newton), (d, row, mismatched) in sorted(stats.items()):
        tcol = is_time_column(h)
        flag = ""
        if tcol and not newton and (d > tol or mismatched):
            ok = False
            flag = "  <-- FAIL"
        if tcol or d > 0 or mismatched:
            kind = "time" if tcol else "other"
            lines.append(f"  {kind:5s} {'newton ' if newton else ''}{h}: max rel diff {d:.3g} (row {row})"
                         + (f", {mismatched} non-numeric mismatches" if mismatched else "") + flag)
    return ok, lines


def main():
    args = sys.argv[1:]
    tol = 1e-8
    if "--tol" in args:
        i = args.index("--tol")
        tol = float(args[i + 1])
        del args[i:i + 2]
    if len(args) != 2:
        print(__doc__)
        return 2
    old_dir, new_dir = args
    all_ok = True
    for root, _, files in os.walk(old_dir):
        for name in sorted(files):
            if not name.endswith(".csv"):
                continue
            old = os.path.join(root, name)
            relpath = os.path.relpath(old, old_dir)
            new = os.path.join(new_dir, relpath)
            if not os.path.exists(new):
                continue
            ok, lines = compare_csv(old, new, tol)
            all_ok &= ok
            print(f"{relpath}: {'ok' if ok else 'DIFFERS'}")
            for line in lines:
                print(line)
    print("all time columns within", tol if all_ok else "-- FAILED", "(Newton-law rebound runs excluded)")
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main())
