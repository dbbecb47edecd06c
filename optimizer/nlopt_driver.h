// Translation of a constrained minimisation problem into NLopt: the problem is any value type with
// `Evaluation evaluate(const std::vector<double>& x) const` and `bounds()`; the driver only maps it to
// one nlopt::opt (objective + one vector inequality constraint), checks that the algorithm suits the
// problem, records every evaluation and reports NLopt's return code. One driver call owns its
// nlopt::opt, so calls on different threads never share optimizer state.
#pragma once

#include <atomic>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace sadfor::opt {

/// What a problem returns for one x: the objective (minimised) and constraints c_i(x) <= 0.
struct Evaluation {
  double objective = 0;
  std::vector<double> constraints;
  /// Largest constraint value clipped at 0 (0 = feasible).
  double violation() const;
};

/// The order used to pick a best point: feasible beats infeasible, then the smaller objective
/// (feasible) or the smaller violation (infeasible). Ties return false, so the earlier point stays.
bool better(const Evaluation& a, const Evaluation& b);

struct NloptSettings {
  std::string algorithm = "LN_COBYLA";  ///< NLopt name without the NLOPT_ prefix
  std::string local_algorithm;          ///< for AUGLAG / LN_AUGLAG: the subsidiary derivative-free method
  int max_evaluations = 100;            ///< per run (objective evaluations)
  /// Wall-clock limit of one run (NLopt's maxtime; the run then ends with MAXTIME_REACHED).
  double max_seconds = 3600;
  double xtol_rel = 1e-4;
  double ftol_rel = 1e-8;
  double constraint_tol = 1e-6;         ///< tolerance of each inequality constraint
  double initial_step_fraction = 0.1;   ///< initial step as a fraction of each bound range
  unsigned long random_seed = 1;        ///< seed of NLopt's generator for this run (stochastic algorithms)
  const std::atomic<bool>* cancel = nullptr;  ///< when set and true, the run stops at its next evaluation
};

/// Throws std::invalid_argument (one line: the setting, its value, the rule) unless the algorithm is
/// a known derivative-free NLopt algorithm that handles inequality constraints (LN_COBYLA, GN_ISRES,
/// or AUGLAG / LN_AUGLAG around a derivative-free local algorithm), and the numbers are sensible.
void check_settings(const NloptSettings& s, std::size_t n_constraints);

/// NLopt's name of a return code, e.g. "XTOL_REACHED", "ROUNDOFF_LIMITED".
std::string result_name(int code);

/// True for the codes that end a run normally: the positive ones and ROUNDOFF_LIMITED (a run that
/// reached the floating-point limit of its progress still holds a valid best point).
bool result_is_success(int code);

struct EvaluationRecord {
  std::vector<double> x;
  Evaluation eval;
};

struct NloptRun {
  std::vector<double> best_x;  ///< best point seen: feasible with least objective, else least violation
  Evaluation best;
  int code = 0;                ///< NLopt return code of the run
  std::string code_name;
  bool success = false;        ///< result_is_success(code)
  std::string message;         ///< exception text when NLopt failed, else empty
  std::vector<EvaluationRecord> history;  ///< every evaluation in call order
};

using EvaluateFn = std::function<Evaluation(const std::vector<double>&)>;

/// Minimises f from x0 inside [lower, upper] with n_constraints inequality constraints.
/// check_settings must have passed. Never throws for NLopt failures: they are reported in the run.
/// An exception thrown by f (a log that cannot be written) stops NLopt and is rethrown as it was.
/// Bounds that are not finite with lower < upper are refused before NLopt starts (some algorithms
/// loop without end on a huge or infinite box): the run then reports INVALID_ARGS and a message.
NloptRun minimize(const EvaluateFn& f, std::size_t n_constraints, const std::vector<double>& lower,
                  const std::vector<double>& upper, const std::vector<double>& x0, const NloptSettings& s);

/// Convenience for a problem value type P (evaluate(x) const, bounds(), constraint_count()).
template <class P>
NloptRun minimize_problem(const P& p, const std::vector<double>& x0, const NloptSettings& s) {
  const auto [lo, hi] = p.bounds();
  return minimize([&p](const std::vector<double>& x) { return p.evaluate_for_optimizer(x); }, p.constraint_count(), lo, hi,
                  x0, s);
}

}  // namespace sadfor::opt
