#!/usr/bin/env python3
"""Growth rate of a small perturbation along one design's run (docs/model.md 14, sensitivity).

Runs `sadfor simulate` twice, with model.mu and model.mu * (1 + delta), records both impact logs,
and compares the impact times event by event while the two runs strike the same (surface, tooth)
sequence. Prints the separation |dt_k| against t_k and the least-squares growth rate lambda of
log|dt_k| (1/s) over the range where the separation is above round-off (1e-13 s) and below 1e-6 s,
so that the perturbation is still small. A regular design gives lambda near 0 (the separation
stays proportional to delta); a chaotic one a positive lambda: the separation multiplies by
e^(lambda t).

usage: perturbation_growth.py SADFOR DELTA [--set KEY=VALUE ...]
"""
import csv, json, math, os, subprocess, sys, tempfile


def run(sadfor, sets, mu, path):
    cmd = [sadfor, "simulate", "--set", "model.mu=%.17g" % mu, "--history", path]
    for s in sets:
        cmd += ["--set", s]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    res = json.loads(out.stdout)
    imp = list(csv.DictReader(open(path[:-4] + ".impacts.csv")))
    return res, [(float(r["t_s"]), r["surface"], r["tooth"]) for r in imp]


def main():
    sadfor, delta = sys.argv[1], float(sys.argv[2])
    sets = [a.split("=", 1)[1] if a.startswith("--set=") else a for a in sys.argv[3:] if a != "--set"]
    mu = 0.1
    for s in sets:
        if s.startswith("model.mu="):
            mu = float(s.split("=", 1)[1])
    sets = [s for s in sets if not s.startswith("model.mu=")]
    with tempfile.TemporaryDirectory() as d:
        ra, a = run(sadfor, sets, mu, os.path.join(d, "a.csv"))
        rb, b = run(sadfor, sets, mu * (1 + delta), os.path.join(d, "b.csv"))
    pts = []
    for k, (x, y) in enumerate(zip(a, b)):
        if x[1:] != y[1:]:
            print("sequences part at impact %d (t = %.6f s)" % (k, x[0]))
            break
        pts.append((x[0], abs(x[0] - y[0])))
    fit = [(t, math.log(s)) for t, s in pts if 1e-13 < s < 1e-6]
    for t, s in pts[:: max(1, len(pts) // 12)]:
        print("t = %.5f s  |dt| = %.2e s" % (t, s))
    if len(fit) >= 3:
        n = len(fit)
        mt = sum(t for t, _ in fit) / n
        ml = sum(l for _, l in fit) / n
        lam = sum((t - mt) * (l - ml) for t, l in fit) / sum((t - mt) ** 2 for t, _ in fit)
        print("growth rate lambda = %.1f 1/s over %d impacts (t = %.4f ... %.4f s)" % (lam, n, fit[0][0], fit[-1][0]))
    print("arming time %.10f s vs %.10f s: relative change %.2e (delta = %.0e)"
          % (ra["arming_time_s"], rb["arming_time_s"], rb["arming_time_s"] / ra["arming_time_s"] - 1, delta))


if __name__ == "__main__":
    main()
