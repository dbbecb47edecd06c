#!/usr/bin/env python3
"""Old core against new core, side by side in one run (issue 12).

usage: scripts/bench_compare.py OLD_SADFOR NEW_SADFOR [--rounds N] [--studies DIR] [--skip-callgrind]

1. Nominal runs per second at the 1e-6 accuracy class: `sadfor bench --json` of each binary, the two
   interleaved (old, new, old, new, ...) N rounds so a drift in the machine's load hits both alike.
   The old bench reports the class as its top-level sims_per_second; the new one as the dopri5 entry
   of its 1e-6 class (run with --max-run-rhs 200000: only DOPRI5 is compared here).
2. Figures 5 + 6 on 2 threads: wall time and CPU time (user + system) of `sadfor study
   figure5.json` plus figure6.json of each binary, interleaved the same way, outputs in a
   temporary directory.
3. Instructions of one nominal run (rel_tol 1e-5, abs_tol 1e-8) under callgrind, simulate() only
   (scripts/profile_nominal.sh), deterministic.
Prints medians, the new/old ratios and the individual samples.
"""
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def bench_rate(binary, new):
    cmd = [binary, "bench", "--json"] + (["--max-run-rhs", "200000"] if new else [])
    out = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
    if "classes" in out:
        for c in out["classes"]:
            if c["accuracy"] == 1e-6:
                m = c["methods"][0]
                return m["sims_per_second"], m["setting"], m["rel_error"]
        raise RuntimeError("no 1e-6 class in the new bench")
    return out["sims_per_second"], out["dopri_rel_tol"], out["arming_time_rel_error"]


def children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def figures_time(binary, studies):
    """Wall time and CPU time (user + system of the child processes) of Figures 5 + 6 on 2 threads."""
    with tempfile.TemporaryDirectory() as tmp:
        start, cpu0 = time.monotonic(), children_cpu()
        for name in ("figure5", "figure6"):
            subprocess.run([binary, "study", os.path.join(studies, name + ".json"), "--out", os.path.join(tmp, name),
                            "--threads", "2", "--quiet"], check=True, capture_output=True)
        return time.monotonic() - start, children_cpu() - cpu0


def callgrind(binary):
    out = subprocess.run([os.path.join(HERE, "profile_nominal.sh"), binary], check=True, capture_output=True,
                         text=True).stdout
    return int(out.split()[-1])


def main():
    args = sys.argv[1:]
    rounds, studies, skip_cg = 3, os.path.join(HERE, "..", "studies"), False
    if "--rounds" in args:
        i = args.index("--rounds"); rounds = int(args[i + 1]); del args[i:i + 2]
    if "--studies" in args:
        i = args.index("--studies"); studies = args[i + 1]; del args[i:i + 2]
    if "--skip-callgrind" in args:
        args.remove("--skip-callgrind"); skip_cg = True
    if len(args) != 2:
        print(__doc__)
        return 2
    old, new = args
    rates = {"old": [], "new": []}
    tols = {}
    figs = {"old": [], "new": []}
    cpus = {"old": [], "new": []}
    for _ in range(rounds):
        for tag, binary in (("old", old), ("new", new)):
            r, tol, err = bench_rate(binary, tag == "new")
            rates[tag].append(r)
            tols[tag] = (tol, err)
        for tag, binary in (("old", old), ("new", new)):
            wall, cpu = figures_time(binary, studies)
            figs[tag].append(wall)
            cpus[tag].append(cpu)
    mo, mn = statistics.median(rates["old"]), statistics.median(rates["new"])
    print(f"nominal runs/s at the 1e-6 class (median of {rounds}, interleaved):")
    print(f"  old {mo:.4g} (rel_tol {tols['old'][0]:.4g}, error {tols['old'][1]:+.3g}) samples {[round(x, 1) for x in rates['old']]}")
    print(f"  new {mn:.4g} (rel_tol {tols['new'][0]:.4g}, error {tols['new'][1]:+.3g}) samples {[round(x, 1) for x in rates['new']]}")
    print(f"  new/old {mn / mo:.3f}")
    fo, fn = statistics.median(figs["old"]), statistics.median(figs["new"])
    print(f"figures 5 + 6 on 2 threads, wall s (median of {rounds}, interleaved):")
    print(f"  old {fo:.3f} samples {[round(x, 2) for x in figs['old']]}")
    print(f"  new {fn:.3f} samples {[round(x, 2) for x in figs['new']]}")
    print(f"  old/new {fo / fn:.3f}")
    co_, cn_ = statistics.median(cpus["old"]), statistics.median(cpus["new"])
    print(f"figures 5 + 6, CPU s (user + system, both threads; less sensitive to other jobs than wall time):")
    print(f"  old {co_:.3f} samples {[round(x, 2) for x in cpus['old']]}")
    print(f"  new {cn_:.3f} samples {[round(x, 2) for x in cpus['new']]}")
    print(f"  old/new {co_ / cn_:.3f}")
    if not skip_cg:
        co, cn = callgrind(old), callgrind(new)
        print("instructions of one nominal run (callgrind, simulate(), rel_tol 1e-5, abs_tol 1e-8):")
        print(f"  old {co / 1e6:.2f} M, new {cn / 1e6:.2f} M, old/new {co / cn:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
