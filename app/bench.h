// `sadfor bench`: speed and accuracy of the event-driven DOPRI5 core against a fixed-step RK4
// baseline of matched accuracy, on the nominal design and one thread.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "core/parameters.h"

namespace sadfor::app {

struct BenchOptions {
  int repeats = 0;  ///< simulations per timed batch; 0 = chosen so the whole bench takes a few seconds
  int batches = 5;  ///< timed batches per method; the median batch is reported
};

struct BenchReport {
  double reference_arming_time_s = 0;    ///< DOPRI5 at rel_tol 1e-12, abs_tol 1e-15
  double sims_per_second = 0;            ///< event-driven core at its default tolerances
  double arming_time_rel_error = 0;      ///< (t - t_ref) / t_ref of the core at default tolerances
  double rk4_step = 0;                   ///< chosen RK4 step in dimensionless time tau = omega*t
  double dopri_rel_tol = 0;              ///< loosest DOPRI5 rel_tol meeting the 1e-6 accuracy target
  double rk4_sims_per_second = 0;
  double rk4_arming_time_rel_error = 0;  ///< (t - t_ref) / t_ref of RK4 at rk4_step
  double speedup = 0;                    ///< sims_per_second / rk4_sims_per_second
  int repeats = 0;                       ///< simulations per timed batch (both methods)
};

/// Runs the benchmark on `nominal` (its model options are overridden per method). Throws
/// std::runtime_error when the reference run does not arm, since no error can then be measured.
///
/// DOPRI5 tolerance choice: the first of 1e-4, 1e-5, ..., 1e-10 whose arming time is within 1e-6 of
/// the reference, refined towards the next looser decade by four geometric bisections.
/// RK4 step choice: starting at 0.2, the step is halved until |rk4 error| <= max(|DOPRI5 error|, 1e-7)
/// or the step reaches the floor 1e-5 (the floor is tried last), then refined towards the last
/// inaccurate step by four geometric bisections. So the speedup compares the two methods at the
/// coarsest settings (to 4-15 %) that meet the same accuracy.
BenchReport run_bench(const SimulationInput& nominal, const BenchOptions& opt);

/// The report as one JSON object with the BenchReport member names as keys.
nlohmann::json bench_to_json(const BenchReport& r);

/// The report as human-readable lines.
std::string bench_to_text(const BenchReport& r);

}  // namespace sadfor::app
