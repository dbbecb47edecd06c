// `sadfor bench`: speed and accuracy of the event-driven DOPRI5 core on the nominal design and one
// thread, in accuracy classes of the arming time, against three fixed-step RK4 baselines of matched
// accuracy: the project's (events root-found on the RK4 step), events at the zero of the guard's
// chord between step ends, and events taken at the step end after the crossing (the paper's own
// program).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/parameters.h"
#include "core/simulator.h"

namespace sadfor::app {

struct BenchOptions {
  int repeats = 0;  ///< simulations per timed batch; 0 = chosen from a time budget per method
  int batches = 5;  ///< timed batches per method (fewer for runs slower than the budget); the median is reported
  /// Accuracy classes: required |relative error| of the arming time against the reference.
  std::vector<double> classes{1e-6, 1e-4};
  /// A baseline's step search stops halving once one run takes more right-hand sides than half
  /// this (the next halving would double them): the finest step tried is then reported with the
  /// accuracy it reached (matched = false when it misses). A count, not a time, so that the
  /// bench's choices are the same on every machine.
  long max_run_rhs = 4000000;
};

/// One method timed at its coarsest setting found to meet an accuracy class.
struct BenchMethod {
  std::string name;          ///< "dopri5", "rk4_root", "rk4_linear", "rk4_step_end"
  double setting = 0;        ///< dopri5: rel_tol (abs_tol = 1e-3 rel_tol); RK4: step in tau = omega t
  double rel_error = 0;      ///< (t - t_ref) / t_ref at that setting
  bool matched = false;      ///< |rel_error| <= the class (else: the most accurate setting tried)
  double sims_per_second = 0;
  long rhs_evals = 0;        ///< right-hand sides of one run at that setting
  int repeats = 0, batches = 0;  ///< runs per timed batch and timed batches (median reported)
  double speedup = 0;        ///< DOPRI5's sims/s over this method's (1 for dopri5)
};

struct BenchClass {
  double accuracy = 0;
  std::vector<BenchMethod> methods;  ///< dopri5 first, then the three RK4 baselines
};

struct BenchReport {
  double reference_arming_time_s = 0;  ///< DOPRI5 at rel_tol 1e-12, abs_tol 1e-15
  std::vector<BenchClass> classes;
};

/// Runs the benchmark on `nominal` (its model options are overridden per method). Throws
/// std::runtime_error when the reference run does not arm, since no error can then be measured.
///
/// Per class: DOPRI5 at the first of rel_tol 1e-2, 1e-3, ..., 1e-10 whose arming time is within the
/// class, refined towards the next looser decade by four geometric bisections. Each RK4 baseline
/// starts at step 0.2 and is halved until it is within the class, the step reaches the floor 1e-6
/// or a run takes more than max_run_rhs / 2 right-hand sides, then refined towards the last inaccurate step by
/// four geometric bisections (when it matched). Only runs with status armed count as accurate.
BenchReport run_bench(const SimulationInput& nominal, const BenchOptions& opt);

/// The report as one JSON object: reference_arming_time_s and classes, each with accuracy and
/// methods (the BenchMethod member names as keys).
nlohmann::json bench_to_json(const BenchReport& r);

/// The report as human-readable lines.
std::string bench_to_text(const BenchReport& r);

}  // namespace sadfor::app
