#!/usr/bin/env bash
# Benchmarks of sadfor uq on the realised 76 mm design (issue 10): the timing of studies/uq_76mm.json
# (4096 runs) on 2 threads; subset simulation against crude Monte Carlo (20000 samples) at the
# 400-calibre requirement (p about 1e-2); subset simulation at p about 1e-5 (c.o.v. and run count).
# Usage: scripts/bench_uq.sh [BUILD_DIR] [OUT_DIR]   (defaults: build, build/bench_uq). Slow: about
# 50000 simulations, several minutes on 2 cores; not part of run.sh.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build}"
out="${2:-$build/bench_uq}"
mkdir -p "$out"
for s in uq_76mm bench_uq_subset_400 bench_uq_subset_367 bench_uq_mc_400; do
  rm -rf "${out:?}/$s"
  "$build/sadfor" uq "$root/studies/$s.json" --out "$out/$s" --threads 2 --quiet
done
python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
def p(name):
    return json.load(open(f"{out}/{name}/summary.json"))["cases"][0]["probabilities"]["below_min"]
mc, ss, tail = p("bench_uq_mc_400"), p("bench_uq_subset_400"), p("bench_uq_subset_367")
print(f"P(s < 400 cal): Monte Carlo {mc['estimate']:.4g} [{mc['lower95']:.4g}, {mc['upper95']:.4g}] ({mc['points']} samples); "
      f"subset {ss['estimate']:.4g} [{ss['lower95']:.4g}, {ss['upper95']:.4g}] (c.o.v. {ss['cov']:.3f}, {ss['evaluations']} runs); "
      f"intervals overlap: {max(mc['lower95'], ss['lower95']) <= min(mc['upper95'], ss['upper95'])}")
print(f"P(s < 367 cal): subset {tail['estimate']:.3g} [{tail['lower95']:.3g}, {tail['upper95']:.3g}], c.o.v. {tail['cov']:.3f}, "
      f"{tail['evaluations']} runs, reached the failure domain: {tail['reached_failure_domain']}")
PY
