#!/usr/bin/env bash
# Benchmarks of sadfor uq on the realised 76 mm design (issue 10): the timing of studies/uq_76mm.json
# (4096 runs) on 2 threads (wall and CPU seconds); subset simulation against crude Monte Carlo
# (20000 samples) at the 400-calibre requirement (p about 1e-2), the subset run repeated over 6
# seeds; subset simulation at p about 1e-5 (c.o.v. and run count).
# Usage: scripts/bench_uq.sh [BUILD_DIR] [OUT_DIR]   (defaults: build, build/bench_uq). Slow: about
# 60000 simulations, 10 minutes or more on 2 cores; not part of run.sh.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$root/build}"
out="${2:-$build/bench_uq}"
mkdir -p "$out"
run() {  # run NAME FILE: one uq run into $out/NAME, its wall and CPU time in $out/NAME.time
  rm -rf "${out:?}/$1"
  /usr/bin/time -f "%e s wall, %U s user CPU" -o "$out/$1.time" "$build/sadfor" uq "$2" --out "$out/$1" --threads 2 --quiet
}
for s in uq_76mm bench_uq_subset_400 bench_uq_subset_367 bench_uq_mc_400; do
  run "$s" "$root/studies/$s.json"
done
# The subset estimate at 400 calibres over further seeds (the study file with only the seed changed).
for seed in 21 22 23 24 25; do
  python3 -c 'import json, sys; d = json.load(open(sys.argv[1])); d["method"]["seed"] = int(sys.argv[2]); d["name"] += "_seed" + sys.argv[2]; print(json.dumps(d))' \
    "$root/studies/bench_uq_subset_400.json" "$seed" > "$out/bench_uq_subset_400_seed$seed.json"
  run "bench_uq_subset_400_seed$seed" "$out/bench_uq_subset_400_seed$seed.json"
done
python3 - "$out" <<'PY'
import json, math, sys
out = sys.argv[1]
def p(name):
    return json.load(open(f"{out}/{name}/summary.json"))["cases"][0]["probabilities"]["early"]
def t(name):
    return open(f"{out}/{name}.time").read().strip()
print(f"uq_76mm, 4096 runs on 2 threads: {t('uq_76mm')}")
mc, tail = p("bench_uq_mc_400"), p("bench_uq_subset_367")
print(f"P(s < 400 cal): Monte Carlo {mc['estimate']:.4g} [{mc['lower95']:.4g}, {mc['upper95']:.4g}] ({mc['points']} samples; {t('bench_uq_mc_400')})")
runs = ["bench_uq_subset_400"] + [f"bench_uq_subset_400_seed{s}" for s in (21, 22, 23, 24, 25)]
est = []
for r in runs:
    ss = p(r)
    est.append(ss["estimate"])
    overlap = max(mc["lower95"], ss["lower95"]) <= min(mc["upper95"], ss["upper95"])
    inside = ss["lower95"] <= mc["estimate"] <= ss["upper95"]
    print(f"  subset {r}: {ss['estimate']:.4g} [{ss['lower95']:.4g}, {ss['upper95']:.4g}] c.o.v. {ss['cov']:.3f}, {ss['evaluations']} runs; "
          f"intervals overlap: {overlap}; MC estimate inside the subset interval: {inside}")
m = sum(est) / len(est)
sd = math.sqrt(sum((e - m) ** 2 for e in est) / (len(est) - 1))
print(f"  subset over {len(est)} seeds: mean {m:.4g}, scatter c.o.v. {sd / m:.3f}")
print(f"P(s < 367 cal): subset {tail['estimate']:.3g} [{tail['lower95']:.3g}, {tail['upper95']:.3g}], c.o.v. {tail['cov']:.3f}, "
      f"{tail['evaluations']} runs, reached the failure domain: {tail['reached_failure_domain']} ({t('bench_uq_subset_367')})")
PY
