#include "optimizer/nlopt_driver.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <stdexcept>

#include <atomic>

#include <nlopt.hpp>

namespace sadfor::opt {

double Evaluation::violation() const {
  double v = 0;
  for (double c : constraints) v = std::max(v, std::isnan(c) ? INFINITY : c);
  return v;
}

bool better(const Evaluation& a, const Evaluation& b) {
  const double va = a.violation(), vb = b.violation();
  if ((va == 0) != (vb == 0)) return va == 0;
  if (va == 0) return a.objective < b.objective;
  return va < vb;
}

namespace {

bool derivative_free(nlopt_algorithm a) {
  const std::string n = nlopt_algorithm_to_string(a);
  return n.rfind("LN_", 0) == 0 || n.rfind("GN_", 0) == 0;
}

bool handles_inequalities(nlopt_algorithm a) {
  return a == NLOPT_LN_COBYLA || a == NLOPT_GN_ISRES || a == NLOPT_AUGLAG || a == NLOPT_LN_AUGLAG;
}

std::string g10(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

[[noreturn]] void bad(const std::string& key, const std::string& value, const std::string& rule) {
  throw std::invalid_argument(key + ": value " + value + ": " + rule);
}

// A search over NLopt's own names rather than nlopt_algorithm_from_string: that returns -1 for an
// unknown name, which is outside the enum's range (undefined behaviour once loaded as one).
nlopt_algorithm parse_algorithm(const std::string& key, const std::string& name) {
  for (int i = 0; i < NLOPT_NUM_ALGORITHMS; ++i) {
    const auto a = static_cast<nlopt_algorithm>(i);
    const char* known = nlopt_algorithm_to_string(a);
    if (known != nullptr && name == known) return a;
  }
  bad(key, "\"" + name + "\"", "not an NLopt algorithm name (e.g. LN_COBYLA, AUGLAG)");
}

struct Context {
  const EvaluateFn* f;
  std::size_t m;
  NloptRun* run;
  nlopt::opt* o;
  const std::atomic<bool>* cancel;
  std::vector<double> last_x;
  Evaluation last;
  bool have_last = false;
  /// The first exception of an evaluation (a log that cannot be written, an interrupted run):
  /// NLopt is stopped and minimize rethrows it, so that it is never taken for an NLopt failure.
  std::exception_ptr error;

  /// NLopt asks for the objective and the constraints of one x through two callbacks; the problem
  /// is evaluated once per x and the second callback reuses it.
  const Evaluation& at(const double* x, std::size_t n) {
    if (have_last && std::equal(x, x + n, last_x.begin())) return last;
    // An interrupt ends the run at its next evaluation (NLopt returns FORCED_STOP).
    if (cancel != nullptr && cancel->load(std::memory_order_relaxed)) o->force_stop();
    last_x.assign(x, x + n);
    last = (*f)(last_x);
    if (last.constraints.size() != m) throw std::logic_error("problem returned the wrong number of constraints");
    have_last = true;
    run->history.push_back({last_x, last});
    if (run->best_x.empty() || better(last, run->best)) {
      run->best_x = last_x;
      run->best = last;
    }
    return last;
  }
};

/// ctx.at(x), or nullptr after storing the evaluation's exception and stopping NLopt.
const Evaluation* evaluated(Context& ctx, const double* x, std::size_t n) {
  if (ctx.error) return nullptr;
  try {
    return &ctx.at(x, n);
  } catch (...) {
    ctx.error = std::current_exception();
    ctx.o->force_stop();
    return nullptr;
  }
}

double objective_cb(unsigned n, const double* x, double* grad, void* data) {
  (void)grad;  // derivative-free algorithms only (check_settings)
  const Evaluation* e = evaluated(*static_cast<Context*>(data), x, n);
  return e != nullptr && std::isfinite(e->objective) ? e->objective : HUGE_VAL;
}

void constraints_cb(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  (void)grad;
  const Evaluation* e = evaluated(*static_cast<Context*>(data), x, n);
  for (unsigned i = 0; i < m; ++i) result[i] = e != nullptr && std::isfinite(e->constraints[i]) ? e->constraints[i] : HUGE_VAL;
}

}  // namespace

void check_settings(const NloptSettings& s, std::size_t n_constraints) {
  const nlopt_algorithm a = parse_algorithm("optimizer.algorithm", s.algorithm);
  if (!derivative_free(a) && a != NLOPT_AUGLAG)
    bad("optimizer.algorithm", "\"" + s.algorithm + "\"",
        "needs gradients; the arming distance is event-driven and not differentiable (use LN_COBYLA or AUGLAG)");
  if (n_constraints > 0 && !handles_inequalities(a))
    bad("optimizer.algorithm", "\"" + s.algorithm + "\"",
        "does not handle inequality constraints (use LN_COBYLA, GN_ISRES, or AUGLAG with local_algorithm \"" + s.algorithm + "\")");
  const bool auglag = a == NLOPT_AUGLAG || a == NLOPT_LN_AUGLAG;
  if (auglag) {
    if (s.local_algorithm.empty()) bad("optimizer.local_algorithm", "\"\"", "required with AUGLAG (e.g. LN_BOBYQA, LN_SBPLX)");
    const nlopt_algorithm l = parse_algorithm("optimizer.local_algorithm", s.local_algorithm);
    if (!derivative_free(l) || std::string(nlopt_algorithm_to_string(l)).rfind("LN_", 0) != 0)
      bad("optimizer.local_algorithm", "\"" + s.local_algorithm + "\"", "must be a derivative-free local algorithm (LN_*)");
  } else if (!s.local_algorithm.empty()) {
    bad("optimizer.local_algorithm", "\"" + s.local_algorithm + "\"", "only used with AUGLAG; remove it");
  }
  if (a == NLOPT_GN_ISRES && s.max_evaluations < 100)
    bad("optimizer.max_evaluations", std::to_string(s.max_evaluations), "GN_ISRES is a population method; give at least 100");
  if (s.max_evaluations < 1) bad("optimizer.max_evaluations", std::to_string(s.max_evaluations), "must be >= 1");
  if (!(s.max_seconds > 0 && s.max_seconds <= 86400))
    bad("optimizer.max_seconds", g10(s.max_seconds), "must be in (0, 86400] (a wall-clock limit per run)");
  if (!(s.xtol_rel > 0)) bad("optimizer.xtol_rel", g10(s.xtol_rel), "must be > 0");
  if (!(s.ftol_rel >= 0)) bad("optimizer.ftol_rel", g10(s.ftol_rel), "must be >= 0");
  if (!(s.constraint_tol >= 0)) bad("optimizer.constraint_tol", g10(s.constraint_tol), "must be >= 0");
  if (!(s.initial_step_fraction > 0 && s.initial_step_fraction <= 1))
    bad("optimizer.initial_step_fraction", g10(s.initial_step_fraction), "must be in (0, 1]");
}

std::string result_name(int code) { return nlopt_result_to_string(static_cast<nlopt_result>(code)); }

bool result_is_success(int code) { return code > 0 || code == NLOPT_ROUNDOFF_LIMITED; }

NloptRun minimize(const EvaluateFn& f, std::size_t n_constraints, const std::vector<double>& lower,
                  const std::vector<double>& upper, const std::vector<double>& x0, const NloptSettings& s) {
  const std::size_t n = lower.size();
  NloptRun run;
  for (std::size_t i = 0; i < n; ++i) {
    if (!(std::isfinite(lower[i]) && std::isfinite(upper[i]) && lower[i] < upper[i] && i < upper.size())) {
      run.code = NLOPT_INVALID_ARGS;
      run.code_name = result_name(run.code);
      run.message = "bound " + std::to_string(i) + " is [" + g10(lower[i]) + ", " + g10(upper[i]) +
                    "]; the bounds must be finite with lower < upper";
      return run;
    }
  }
  nlopt::opt o(static_cast<nlopt::algorithm>(nlopt_algorithm_from_string(s.algorithm.c_str())), static_cast<unsigned>(n));
  Context ctx{&f, n_constraints, &run, &o, s.cancel, {}, {}, false};
  if (!s.local_algorithm.empty()) {
    nlopt::opt local(static_cast<nlopt::algorithm>(nlopt_algorithm_from_string(s.local_algorithm.c_str())), static_cast<unsigned>(n));
    local.set_xtol_rel(s.xtol_rel);
    local.set_ftol_rel(s.ftol_rel);
    o.set_local_optimizer(local);
  }
  o.set_lower_bounds(lower);
  o.set_upper_bounds(upper);
  std::vector<double> step(n);
  for (std::size_t i = 0; i < n; ++i) step[i] = s.initial_step_fraction * (upper[i] - lower[i]);
  o.set_initial_step(step);
  o.set_min_objective(objective_cb, &ctx);
  if (n_constraints > 0)
    o.add_inequality_mconstraint(constraints_cb, &ctx, std::vector<double>(n_constraints, s.constraint_tol));
  o.set_maxeval(s.max_evaluations);
  o.set_maxtime(s.max_seconds);
  o.set_xtol_rel(s.xtol_rel);
  o.set_ftol_rel(s.ftol_rel);
  std::vector<double> x = x0;
  for (std::size_t i = 0; i < n; ++i) x[i] = std::clamp(x[i], lower[i], upper[i]);
  double fx = 0;
  // The stochastic algorithms (GN_ISRES, and AUGLAG's random parts) draw from NLopt's generator,
  // which is per thread; seeding it here, on the thread that runs, makes every run reproducible.
  nlopt::srand(s.random_seed);
  try {
    o.optimize(x, fx);
  } catch (const nlopt::roundoff_limited&) {
    // Reported through the return code below; the best point is valid.
  } catch (const std::exception& e) {
    run.message = e.what();
  }
  if (ctx.error) std::rethrow_exception(ctx.error);
  run.code = static_cast<int>(o.last_optimize_result());
  run.code_name = result_name(run.code);
  run.success = result_is_success(run.code);
  return run;
}

}  // namespace sadfor::opt
