#include "optimizer/robust_problem.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace sadfor::opt {

namespace {

[[noreturn]] void bad(const std::string& field, double v, const std::string& rule) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  throw std::invalid_argument(field + ": value " + buf + ": " + rule);
}

}  // namespace

const char* to_string(ForceMeasure m) {
  switch (m) {
    case ForceMeasure::Pn: return "Pn";
    case ForceMeasure::F12: return "F12";
    case ForceMeasure::F23: return "F23";
    case ForceMeasure::Largest: return "largest";
  }
  return "?";
}

bool parse_force_measure(const std::string& s, ForceMeasure& out) {
  for (ForceMeasure m : {ForceMeasure::Pn, ForceMeasure::F12, ForceMeasure::F23, ForceMeasure::Largest})
    if (s == to_string(m)) {
      out = m;
      return true;
    }
  return false;
}

void RobustSpec::validate() const {
  if (scenarios.empty()) throw std::invalid_argument("scenarios: value []: at least one launch case x restitution is required");
  if (!(caliber_mm > 0)) bad("caliber_mm", caliber_mm, "must be > 0");
  if (!(min_calibers > 0)) bad("requirement.min_calibers", min_calibers, "must be > 0");
  if (!(margin_m >= 0)) bad("requirement.margin_m", margin_m, "must be >= 0");
  if (!(target_distance_m >= required_distance_m()))
    bad("requirement.target_distance_m", target_distance_m, "must be at least the required distance min_calibers * caliber + margin");
  if (!(max_force_N > 0)) bad("requirement.max_force_N", max_force_N, "must be > 0");
  if (lower.size() != 3 || upper.size() != 3) throw std::invalid_argument("bounds: value size: three bounds (b, lambda, L') each");
  const char* names[3] = {"b_mm", "lambda_deg", "L_prime_mm"};
  for (int i = 0; i < 3; ++i)
    if (!(upper[i] > lower[i]) || !std::isfinite(lower[i]) || !std::isfinite(upper[i]))
      bad(std::string("bounds.") + names[i] + ".max", upper[i], "must be finite and greater than min");
}

bool RobustOutcome::feasible() const {
  return std::all_of(constraints.begin(), constraints.end(), [](double c) { return c <= 0; });
}

RobustPalletProblem::RobustPalletProblem(RobustSpec spec) : spec_(std::move(spec)) { spec_.validate(); }

SimulationInput RobustPalletProblem::input_for(const std::vector<double>& x, std::size_t k) const {
  SimulationInput in = spec_.base;
  in.design.b_mm = x.at(0);
  in.design.lambda_deg = x.at(1);
  in.design.L_prime_mm = x.at(2);
  in.design.has_pallet_angles = false;
  in.design.teeth_between = 0;  // NT follows each candidate's own geometry (docs/model.md 2.5)
  in.launch = spec_.scenarios.at(k).launch;
  in.model.restitution = spec_.scenarios.at(k).restitution;
  return in;
}

RobustOutcome RobustPalletProblem::evaluate(const std::vector<double>& x) const {
  RobustOutcome o;
  const std::size_t n = spec_.scenarios.size();
  o.scenarios.resize(n);
  double s_min = INFINITY, s_max = 0, worst_dev = 0;
  for (std::size_t k = 0; k < n; ++k) {
    ScenarioOutcome& so = o.scenarios[k];
    const SimulationInput in = input_for(x, k);
    const std::string why = validate(in);
    if (!why.empty()) {
      so.valid = false;
      so.message = why;
    } else {
      const SimulationResult r = simulate(in);
      so.status = r.status;
      so.message = r.message;
      so.arming_time_s = r.arming_time_s;
      so.revolutions_to_arm = r.revolutions_to_arm;
      so.safety_distance_m = r.safety_distance_m;
      so.tooth_skips = r.tooth_skips;
      so.max_penetration_mm = r.max_penetration_mm;
      so.max_F12_N = r.max_F12_N;
      so.max_F23_N = r.max_F23_N;
      so.max_Pn_N = r.max_Pn_N;
      switch (spec_.force_measure) {
        case ForceMeasure::Pn: so.peak_force_N = r.max_Pn_N; break;
        case ForceMeasure::F12: so.peak_force_N = r.max_F12_N; break;
        case ForceMeasure::F23: so.peak_force_N = r.max_F23_N; break;
        case ForceMeasure::Largest: so.peak_force_N = std::max({r.max_F12_N, r.max_F23_N, r.max_Pn_N}); break;
      }
      o.peak_force_N = std::max(o.peak_force_N, so.peak_force_N);
    }
    if (so.armed()) {
      s_min = std::min(s_min, so.safety_distance_m);
      s_max = std::max(s_max, so.safety_distance_m);
      worst_dev = std::max(worst_dev, std::abs(so.safety_distance_m - spec_.target_distance_m) / spec_.target_distance_m);
    } else {
      ++o.not_armed;
      s_min = 0;  // a scenario that does not arm gives no safety distance at all
    }
  }
  o.s_min_m = std::isfinite(s_min) ? s_min : 0;
  o.s_max_m = s_max;
  const double share = static_cast<double>(o.not_armed) / static_cast<double>(n);
  o.objective = o.not_armed > 0 ? 1.0 + share : worst_dev;
  const double req = spec_.required_distance_m();
  o.constraints = {(req - o.s_min_m) / req, (o.peak_force_N - spec_.max_force_N) / spec_.max_force_N, share};
  return o;
}

Evaluation RobustPalletProblem::evaluate_for_optimizer(const std::vector<double>& x) const { return to_evaluation(evaluate(x)); }

}  // namespace sadfor::opt
