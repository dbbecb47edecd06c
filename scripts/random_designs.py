#!/usr/bin/env python3
"""Runs N random designs through `sadfor simulate` and checks the hardening targets of issue 13:
every run ends with exit status 0 or 2, within the time limit, and a successful run prints only
finite numbers (nlohmann::json writes NaN and infinity as null). Inputs are drawn from the
documented ranges (README, "Input document"): most near the paper's design, so that they run, the
rest over the whole ranges, both impact laws and both integrators. Prints a summary and the slowest
runs; exits 1 when any run breaks a target.

usage: scripts/random_designs.py [--n 10000] [--seed 1] [--binary build/sadfor] [--limit 2.0]
"""
import argparse
import json
import math
import os
import random
import subprocess
import sys
import tempfile
import time


def log_uniform(rng, lo, hi):
    return math.exp(rng.uniform(math.log(lo), math.log(hi)))


def random_document(rng):
    wide = rng.random() < 0.3
    design = {"variant": rng.choice(["V1", "V2", "V3"])}
    model = {
        "restitution": rng.choice([0.0, rng.uniform(0, 1)]),
        "impact_law": rng.choice(["newton", "paper"]),
        "mu": rng.uniform(0, 0.99 if wide else 0.2),
        "mu1": rng.uniform(0, 0.99 if wide else 0.2),
        "integrator": rng.choice(["dopri5", "rk4"]),
        "stop_on_tooth_skip": rng.random() < 0.5,
    }
    launch = {
        "spin_rpm": log_uniform(rng, 100, 100000) if wide else log_uniform(rng, 1000, 30000),
        "muzzle_velocity_mps": rng.uniform(1, 3000),
        "caliber_mm": rng.choice([0, rng.uniform(20, 155)]),
    }
    train = {}
    if wide:
        design.update({"a_mm": rng.uniform(1, 50), "b_mm": log_uniform(rng, 0.5, 50), "L_prime_mm": log_uniform(rng, 0.1, 20),
                       "lambda_deg": rng.uniform(60.5, 129.5), "n_teeth": rng.randint(6, 200),
                       "face_length_en_mm": log_uniform(rng, 0.01, 20), "face_length_ex_mm": log_uniform(rng, 0.01, 20),
                       "phi_start_deg": rng.uniform(90.5, 179.5)})
        for part in ["rotor", "gear2", "wheel", "pallet"]:
            train[part + "_mass_g"] = log_uniform(rng, 1e-3, 1e3)
            train[part + "_inertia_g_mm2"] = log_uniform(rng, 1e-4, 1e5)
        model["rel_tol"] = log_uniform(rng, 1e-12, 1e-2)
        model["abs_tol"] = log_uniform(rng, 1e-15, 1e-2)
        model["rk4_step"] = log_uniform(rng, 1e-3, 0.1)
        model["max_revolutions"] = log_uniform(rng, 1e-3, 10000)
        model["max_rebounds"] = rng.randint(0, 1000)
        model["rest_gap_nm"] = log_uniform(rng, 1e-3, 1e3)
    else:
        design.update({"b_mm": rng.uniform(4.0, 4.4), "L_prime_mm": rng.uniform(2.0, 2.6), "lambda_deg": rng.uniform(85, 105)})
        if rng.random() < 0.5:
            for part in ["rotor", "gear2", "wheel", "pallet"]:
                train[part + "_inertia_g_mm2"] = {"rotor": 0.8487, "gear2": 1.0597, "wheel": 0.5099, "pallet": 2.13088}[part] * \
                    log_uniform(rng, 0.5, 2)
        model["rel_tol"] = log_uniform(rng, 1e-12, 1e-4)
        model["abs_tol"] = model["rel_tol"] * 1e-3
        model["rk4_step"] = log_uniform(rng, 1e-3, 0.1)
    doc = {"design": design, "model": model, "launch": launch}
    if train:
        doc["train"] = train
    return doc


def non_finite(value, path=""):
    """Paths of null numbers in a simulate summary (the message and the input may hold none)."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield from non_finite(v, path + "." + k if path else k)
    elif value is None:
        yield path
    elif isinstance(value, float) and not math.isfinite(value):
        yield path


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=10000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--binary", default="build/sadfor")
    ap.add_argument("--limit", type=float, default=2.0, help="wall-clock seconds a run may take")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    counts = {}
    problems = []
    times = []
    t_start = time.time()
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "in.json")
        for i in range(args.n):
            doc = random_document(rng)
            with open(path, "w") as f:
                json.dump(doc, f)
            t0 = time.time()
            p = subprocess.Popen([args.binary, "simulate", path], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
            try:
                out, err = p.communicate(timeout=60)
            except subprocess.TimeoutExpired:
                p.kill()
                out, err = p.communicate()
            wall = time.time() - t0
            rc = p.returncode
            counts[rc] = counts.get(rc, 0) + 1
            status = ""
            if rc == 0:
                summary = json.loads(out)
                status = summary["status"]
                bad = [k for k in non_finite({k: v for k, v in summary.items() if k not in ("input", "message")})]
                if bad:
                    problems.append((i, "non-finite " + ",".join(bad), doc))
            elif rc == 2:
                if out or err.count(b"\n") != 1:
                    problems.append((i, "exit 2 without exactly one stderr line", doc))
            else:
                problems.append((i, "exit %s: %s" % (rc, err.decode(errors="replace")[:200]), doc))
            times.append((wall, i, rc, status, doc))
            if wall > args.limit:
                problems.append((i, "took %.2f s" % wall, doc))
            if (i + 1) % 1000 == 0:
                print("%d runs, %.0f s" % (i + 1, time.time() - t_start), flush=True)
    times.sort(key=lambda t: -t[0])
    ran = [t for t in times if t[2] == 0]
    statuses = {}
    for t in ran:
        statuses[t[3]] = statuses.get(t[3], 0) + 1
    print("runs: %d, exit codes: %s, statuses of exit-0 runs: %s" % (args.n, counts, statuses))
    print("total %.0f s; median wall time of exit-0 runs %.3f s" % (time.time() - t_start, ran[len(ran) // 2][0] if ran else 0))
    print("slowest runs (wall s, index, exit, status):")
    for wall, i, rc, status, doc in times[:5]:
        print("  %.3f  #%d  exit %d  %s  %s" % (wall, i, rc, status, json.dumps(doc["model"])))
    for i, what, doc in problems[:20]:
        print("PROBLEM #%d: %s: %s" % (i, what, json.dumps(doc)))
    print("%d problems" % len(problems))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
