#!/usr/bin/python3
"""The Python module's overhead (docs/python.md "Performance"), measured in one process:

1. sadfor.simulate() (dict in, dict out) against the C++ simulate() it wraps: the median wall time of
   N nominal calls at rel_tol 1e-5 each, alternated in blocks of 10 so that a change of machine load
   hits both alike;
2. sadfor.evaluate of 256 nominal-like designs against the same batch through the C++ evaluator
   (opt::for_each_index, inputs checked beforehand), on 1 thread, then on 2 threads against 1
   (medians of interleaved rounds; both need two free cores to show a speed-up).

Usage: PYTHONPATH=build/python /usr/bin/python3 scripts/python_bench.py [--calls 100] [--designs 256] [--json FILE]
"""
import argparse
import json
import os
import statistics
import sys
import time

import sadfor


def nominal(rel_tol):
    doc = sadfor.default_document()
    doc["model"]["rel_tol"] = rel_tol
    return doc


def designs(n, rel_tol):
    """n designs around the nominal one: b, lambda and the variant varied, all regular runs."""
    out = []
    for i in range(n):
        doc = nominal(rel_tol)
        doc["design"]["b_mm"] = 4.15 + 0.01 * (i % 11)
        doc["design"]["lambda_deg"] = 93.0 + 0.1 * (i % 23)
        doc["design"]["variant"] = ("V1", "V2", "V3")[i % 3]
        out.append(doc)
    return out


def simulate_overhead(calls, rel_tol):
    """Wall and thread CPU times (the run stays on the calling thread, so its CPU time is the call's
    own, which a loaded machine disturbs less than the wall time)."""
    doc = nominal(rel_tol)
    python, cpp = [], []
    for _ in range(max(1, calls // 10)):
        cpp.extend(sadfor._sadfor.time_simulate(doc, 10))
        for _ in range(10):
            t0, c0 = time.perf_counter(), time.thread_time()
            sadfor.simulate(doc)
            python.append((time.perf_counter() - t0, time.thread_time() - c0))
    out = {"calls": len(python)}
    for i, clock in enumerate(("wall", "cpu")):
        p, c = statistics.median(t[i] for t in python), statistics.median(t[i] for t in cpp)
        out[clock] = {"python_median_s": p, "cpp_median_s": c, "overhead_fraction": (p - c) / c}
    return out


def evaluate_times(n, rel_tol, repeats):
    """Medians of `repeats` rounds, each timing the C++ evaluator and sadfor.evaluate on 1 and on 2
    threads in turn (interleaved, so that a change of load hits every variant alike). The results
    must be identical in every round and on both thread counts."""
    docs = designs(n, rel_tol)
    times = {(kind, t): [] for kind in ("python", "cpp") for t in (1, 2)}
    reference = None
    for _ in range(repeats):
        for threads in (1, 2):
            times[("cpp", threads)].append(sadfor._sadfor.time_evaluate(docs, threads))
            t0 = time.perf_counter()
            results = sadfor.evaluate(docs, threads=threads)
            times[("python", threads)].append(time.perf_counter() - t0)
            reference = reference or results
            if results != reference:
                raise AssertionError(f"evaluate on {threads} threads differs from the first round")
    med = {k: statistics.median(v) for k, v in times.items()}
    out = {"designs": n, "repeats": repeats,
           "statuses": {s: [r["status"] for r in reference].count(s) for s in sorted({r["status"] for r in reference})}}
    for threads in (1, 2):
        out[f"threads_{threads}"] = {"python_s": med[("python", threads)], "cpp_s": med[("cpp", threads)],
                                     "python_over_cpp": med[("python", threads)] / med[("cpp", threads)]}
    out["python_2_over_1"] = med[("python", 2)] / med[("python", 1)]
    out["cpp_2_over_1"] = med[("cpp", 2)] / med[("cpp", 1)]
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=100)
    parser.add_argument("--designs", type=int, default=256)
    parser.add_argument("--rel-tol", type=float, default=1e-5)
    parser.add_argument("--repeats", type=int, default=3, help="rounds of the evaluate timings (medians)")
    parser.add_argument("--json")
    args = parser.parse_args()
    report = {"sadfor": sadfor.version_info()["git_revision"], "load_average": os.getloadavg(),
              "simulate": simulate_overhead(args.calls, args.rel_tol), "evaluate": evaluate_times(args.designs, args.rel_tol, args.repeats)}
    report["load_average_after"] = os.getloadavg()
    text = json.dumps(report, indent=2)
    print(text)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            f.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
