#!/usr/bin/python3
"""FORM and importance sampling with OpenTURNS on the realised 76 mm design (studies/uq_76mm.json),
compared with `sadfor uq` on the same inputs.

The limit state is sadfor.openturns.limit_state: g = s - s_min in metres at the file's threshold
(400 calibres of 76 mm, 30.4 m), failure g < 0, which is sadfor uq's "early". FORM finds the design
point (AbdoRackwitz on a centred finite-difference gradient, one batch of 2 d runs per gradient);
importance sampling then draws around it in the standard space, one sadfor.evaluate call per block.

    PYTHONPATH=build/python /usr/bin/python3 examples/openturns_form.py [--is-samples N] [--uq-samples N]

Prints both probabilities with their intervals and evaluation counts, and whether the importance
sampling estimate falls inside the interval of sadfor uq; --json FILE writes the same as JSON.
"""
import argparse
import json
import math
import os
import sys
import time

import openturns as ot

import sadfor
import sadfor.openturns as sot

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))


class RunCounter:
    """Counts the simulations sadfor.evaluate runs for the bridge (every point, gradients included)."""

    def __init__(self):
        self.runs, self.calls = 0, 0
        self._evaluate = sadfor.evaluate
        sadfor.evaluate = self

    def __call__(self, docs, **kwargs):
        self.runs += len(docs)
        self.calls += 1
        return self._evaluate(docs, **kwargs)


def form(g, X, max_iterations):
    """FORM on g < 0. The gradient's steps are a tenth of each input's standard deviation: runs at
    rel_tol 1e-6 carry noise of about 1e-5 m in s, which OpenTURNS' default step would differentiate."""
    steps = [0.1 * X.getMarginal(i).getStandardDeviation()[0] for i in range(X.getDimension())]
    g.setGradient(ot.CenteredFiniteDifferenceGradient(steps, g.getEvaluation()))
    event = ot.ThresholdEvent(ot.CompositeRandomVector(g, ot.RandomVector(X)), ot.Less(), 0.0)
    solver = ot.AbdoRackwitz()
    solver.setMaximumIterationNumber(max_iterations)
    solver.setMaximumAbsoluteError(1e-4)
    solver.setMaximumResidualError(1e-4)
    solver.setMaximumConstraintError(1e-4)
    algo = ot.FORM(solver, event, X.getMean())
    algo.run()
    return event, algo.getResult()


def importance_sampling(event, design_point_u, samples, block, seed):
    """Importance sampling in the standard space around the FORM design point (a unit normal)."""
    ot.RandomGenerator.SetSeed(seed)
    d = len(design_point_u)
    instrumental = ot.Normal(design_point_u, [1.0] * d, ot.CorrelationMatrix(d))
    algo = ot.ProbabilitySimulationAlgorithm(ot.StandardEvent(event), ot.ImportanceSamplingExperiment(instrumental))
    algo.setBlockSize(block)
    algo.setMaximumOuterSampling(max(1, samples // block))
    algo.setMaximumCoefficientOfVariation(0.0)
    algo.run()
    return algo.getResult()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--file", default=os.path.join(ROOT, "studies", "uq_76mm.json"))
    parser.add_argument("--is-samples", type=int, default=2048, help="importance-sampling runs (default 2048)")
    parser.add_argument("--block", type=int, default=256, help="runs per evaluate call of the importance sampling")
    parser.add_argument("--form-iterations", type=int, default=20)
    parser.add_argument("--uq-samples", type=int, default=None, help="points per replicate of sadfor uq (default: the file's)")
    parser.add_argument("--uq-replicates", type=int, default=None)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--json", help="also write the comparison to this file")
    args = parser.parse_args(argv)

    with open(args.file, encoding="utf-8") as f:
        uq_doc = json.load(f)
    if args.uq_samples:
        uq_doc["method"]["samples"] = args.uq_samples
    if args.uq_replicates:
        uq_doc["method"]["replicates"] = args.uq_replicates

    X = sot.distribution(args.file)
    g = sot.limit_state(args.file, threads=args.threads)
    counter = RunCounter()
    t0 = time.monotonic()
    event, form_result = form(g, X, args.form_iterations)
    form_runs = counter.runs
    form_seconds = time.monotonic() - t0
    u_star = form_result.getStandardSpaceDesignPoint()
    t0 = time.monotonic()
    is_result = importance_sampling(event, u_star, args.is_samples, args.block, args.seed)
    is_runs = counter.runs - form_runs
    is_seconds = time.monotonic() - t0
    p_is = is_result.getProbabilityEstimate()
    half = is_result.getConfidenceLength(0.95) / 2

    t0 = time.monotonic()
    summary = sadfor.uq(uq_doc, threads=args.threads)
    uq_seconds = time.monotonic() - t0
    early = summary["cases"][0]["probabilities"]["early"]
    inside = early["lower95"] <= p_is <= early["upper95"]

    physical = form_result.getPhysicalSpaceDesignPoint()
    report = {
        "file": os.path.relpath(args.file, ROOT),
        "threshold_m": summary["cases"][0]["threshold_m"],
        "form": {"probability": form_result.getEventProbability(), "beta": form_result.getHasoferReliabilityIndex(),
                 "evaluations": form_runs, "seconds": form_seconds,
                 "design_point": {X.getDescription()[i]: physical[i] for i in range(X.getDimension())},
                 "importance_factors": {X.getDescription()[i]: f for i, f in enumerate(form_result.getImportanceFactors())}},
        "importance_sampling": {"probability": p_is, "ci95": [p_is - half, p_is + half],
                                "coefficient_of_variation": is_result.getCoefficientOfVariation(),
                                "evaluations": is_runs, "seconds": is_seconds},
        "sadfor_uq": {"probability": early["estimate"], "ci95": [early["lower95"], early["upper95"]],
                      "method": summary["method"]["name"], "evaluations": summary["evaluations"], "seconds": uq_seconds},
        "importance_sampling_inside_uq_interval": inside,
    }
    print(f"limit state g = s - {report['threshold_m']:.2f} m on {report['file']} (failure g < 0: early arming)")
    print(f"FORM:                beta {report['form']['beta']:.3f}, P {report['form']['probability']:.4g}"
          f"  ({form_runs} runs, {form_seconds:.1f} s)")
    print(f"importance sampling: P {p_is:.4g}  95 % [{p_is - half:.4g}, {p_is + half:.4g}]"
          f"  ({is_runs} runs, {is_seconds:.1f} s)")
    print(f"sadfor uq ({report['sadfor_uq']['method']}): P(early) {early['estimate']:.4g}  95 % [{early['lower95']:.4g}, "
          f"{early['upper95']:.4g}]  ({summary['evaluations']} runs, {uq_seconds:.1f} s)")
    factors = sorted(report["form"]["importance_factors"].items(), key=lambda kv: -kv[1])[:4]
    print("largest importance factors: " + ", ".join(f"{k} {v:.3f}" for k, v in factors))
    print(f"importance sampling inside the uq interval: {'yes' if inside else 'NO'}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(report, f, indent=2)
    return 0 if math.isfinite(p_is) else 1


if __name__ == "__main__":
    sys.exit(main())
