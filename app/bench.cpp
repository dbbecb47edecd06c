#include "app/bench.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include "core/simulator.h"

namespace sadfor::app {

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kRk4StartStep = 0.2;  // coarse enough that the search, not the start, sets the step
constexpr double kRk4FloorStep = 1e-5;
constexpr double kAccuracy = 1e-6;    ///< required |relative error| of the arming time
constexpr double kErrorFloor = 1e-7;  ///< below this the comparison is limited by the reference itself
/// Geometric bisections of a bracket [accurate setting, inaccurate one twice or ten times coarser]:
/// four locate the coarsest accurate setting to 4 % (RK4 step) or 15 % (DOPRI5 tolerance), so that
/// neither method is timed at a setting finer than the accuracy needs.
constexpr int kRefineSteps = 4;
// Target wall time of all timed batches of one method; together with the step search and the
// reference this keeps the default bench in the 2-5 s range.
constexpr double kDopriBudget_s = 1.0;
constexpr double kRk4Budget_s = 1.5;

SimulationInput with_dopri(SimulationInput in, double rel_tol, double abs_tol) {
  in.model.integrator = "dopri5";
  in.model.rel_tol = rel_tol;
  in.model.abs_tol = abs_tol;
  return in;
}

SimulationInput with_rk4(SimulationInput in, double step) {
  in.model.integrator = "rk4";
  in.model.rk4_step = step;
  return in;
}

struct TimedRun {
  SimulationResult result;
  double seconds = 0;
};

TimedRun timed_run(const SimulationInput& in) {
  const auto start = Clock::now();
  SimulationResult r = simulate(in);
  return {std::move(r), std::chrono::duration<double>(Clock::now() - start).count()};
}

double rel_error(const SimulationResult& r, double reference_s) { return (r.arming_time_s - reference_s) / reference_s; }

/// Coarsest setting found between `ok` (accurate) and `bad` (not) by kRefineSteps geometric
/// bisections. The error is not monotone in the setting (events shift), so this is a boundary, not
/// necessarily the coarsest accurate setting of all; every setting it returns was run and is accurate.
template <class Accurate>
double refine(double ok, double bad, Accurate&& accurate) {
  for (int i = 0; i < kRefineSteps; ++i) {
    const double mid = std::sqrt(ok * bad);
    if (accurate(mid))
      ok = mid;
    else
      bad = mid;
  }
  return ok;
}

/// Median over batches of the wall time of `repeats` runs, as runs per second. The arming times are
/// summed and checked so the runs cannot be optimised away.
double sims_per_second(const SimulationInput& in, int repeats, int batches) {
  std::vector<double> seconds;
  double checksum = 0;
  for (int b = 0; b < batches; ++b) {
    const auto start = Clock::now();
    for (int i = 0; i < repeats; ++i) checksum += simulate(in).arming_time_s;
    seconds.push_back(std::chrono::duration<double>(Clock::now() - start).count());
  }
  if (!std::isfinite(checksum)) throw std::runtime_error("bench: a timed run returned a non-finite arming time");
  std::sort(seconds.begin(), seconds.end());
  const double median = seconds[seconds.size() / 2];
  return median > 0 ? repeats / median : 0.0;
}

int auto_repeats(double seconds_per_run, double budget_s, int batches) {
  const double per_batch = budget_s / batches;
  const double n = seconds_per_run > 0 ? per_batch / seconds_per_run : 1e6;
  return static_cast<int>(std::clamp(std::floor(n), 1.0, 1e6));
}

}  // namespace

BenchReport run_bench(const SimulationInput& nominal, const BenchOptions& opt) {
  if (opt.batches < 1) throw std::runtime_error("bench: batches must be >= 1");
  BenchReport rep;

  const TimedRun reference = timed_run(with_dopri(nominal, 1e-12, 1e-15));
  if (reference.result.status != RunStatus::Armed || !(reference.result.arming_time_s > 0))
    throw std::runtime_error(std::string("bench: the reference run did not arm (status ") +
                             to_string(reference.result.status) + ": " + reference.result.message + ")");
  rep.reference_arming_time_s = reference.result.arming_time_s;

  // Loosest DOPRI5 tolerance whose arming time is within kAccuracy of the reference (the target of
  // the benchmark: arming time within 1e-6 of its converged value): decades first, then refined.
  auto dopri_at = [&](double tol) { return with_dopri(nominal, tol, 1e-3 * tol); };
  auto dopri_accurate = [&](double tol) {
    const SimulationResult r = simulate(dopri_at(tol));
    return r.status == RunStatus::Armed && std::abs(rel_error(r, rep.reference_arming_time_s)) <= kAccuracy;
  };
  double tol = 0, looser = 0;
  bool found = false;
  for (double t : {1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10}) {
    tol = t;
    if ((found = dopri_accurate(t))) break;
    looser = t;
  }
  if (found && looser > 0) tol = refine(tol, looser, dopri_accurate);
  const SimulationInput dopri = dopri_at(tol);
  const TimedRun dopri_run = timed_run(dopri);
  rep.dopri_rel_tol = tol;
  rep.arming_time_rel_error = rel_error(dopri_run.result, rep.reference_arming_time_s);

  // Coarsest step whose accuracy matches the event-driven core (or the floor, if none does):
  // halvings first, then refined between the accurate step and the inaccurate one before it.
  const double target = std::max(std::abs(rep.arming_time_rel_error), kErrorFloor);
  auto rk4_accurate = [&](double h) {
    const SimulationResult r = simulate(with_rk4(nominal, h));
    return r.status == RunStatus::Armed && std::abs(rel_error(r, rep.reference_arming_time_s)) <= target;
  };
  double step = kRk4StartStep, coarser = 0;
  for (;;) {
    if ((found = rk4_accurate(step)) || step <= kRk4FloorStep) break;
    coarser = step;
    step = std::max(step / 2, kRk4FloorStep);
  }
  if (found && coarser > 0) step = refine(step, coarser, rk4_accurate);
  const TimedRun rk4_run = timed_run(with_rk4(nominal, step));
  rep.rk4_arming_time_rel_error = rel_error(rk4_run.result, rep.reference_arming_time_s);
  rep.rk4_step = step;

  rep.repeats = opt.repeats > 0 ? opt.repeats
                                : std::min(auto_repeats(dopri_run.seconds, kDopriBudget_s, opt.batches),
                                           auto_repeats(rk4_run.seconds, kRk4Budget_s, opt.batches));
  rep.sims_per_second = sims_per_second(dopri, rep.repeats, opt.batches);
  rep.rk4_sims_per_second = sims_per_second(with_rk4(nominal, step), rep.repeats, opt.batches);
  rep.speedup = rep.rk4_sims_per_second > 0 ? rep.sims_per_second / rep.rk4_sims_per_second : 0.0;
  return rep;
}

nlohmann::json bench_to_json(const BenchReport& r) {
  return {{"sims_per_second", r.sims_per_second},
          {"rk4_sims_per_second", r.rk4_sims_per_second},
          {"arming_time_rel_error", r.arming_time_rel_error},
          {"rk4_arming_time_rel_error", r.rk4_arming_time_rel_error},
          {"speedup", r.speedup},
          {"rk4_step", r.rk4_step},
          {"dopri_rel_tol", r.dopri_rel_tol},
          {"reference_arming_time_s", r.reference_arming_time_s},
          {"repeats", r.repeats}};
}

std::string bench_to_text(const BenchReport& r) {
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "reference arming time   %.12g s (DOPRI5, rel_tol 1e-12, abs_tol 1e-15)\n"
                "event-driven DOPRI5     %.4g sims/s, arming-time rel. error %.3g (rel_tol %.3g)\n"
                "RK4 baseline            %.4g sims/s, arming-time rel. error %.3g, step %.6g (tau)\n"
                "speedup                 %.3g x\n"
                "repeats per batch       %d (median of batches)\n",
                r.reference_arming_time_s, r.sims_per_second, r.arming_time_rel_error, r.dopri_rel_tol, r.rk4_sims_per_second,
                r.rk4_arming_time_rel_error, r.rk4_step, r.speedup, r.repeats);
  return buf;
}

}  // namespace sadfor::app
