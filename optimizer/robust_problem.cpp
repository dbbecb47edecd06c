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
  if (!(max_calibers >= 0)) bad("requirement.max_calibers", max_calibers, "must be >= 0 (0: no upper limit)");
  if (has_max_distance() && !(allowed_distance_m() > required_distance_m()))
    bad("requirement.max_calibers", max_calibers, "must give a distance max_calibers * caliber above min_calibers * caliber + margin");
  if (!(target_distance_m >= required_distance_m()))
    bad("requirement.target_distance_m", target_distance_m, "must be at least the required distance min_calibers * caliber + margin");
  if (has_max_distance() && !(target_distance_m <= allowed_distance_m()))
    bad("requirement.target_distance_m", target_distance_m, "must be at most max_calibers * caliber");
  if (!(max_force_N > 0)) bad("requirement.max_force_N", max_force_N, "must be > 0");
  if (variables.empty()) throw std::invalid_argument("bounds: value {}: declare at least one of b_mm, lambda_deg, L_prime_mm");
  if (lower.size() != variables.size() || upper.size() != variables.size())
    throw std::invalid_argument("bounds: value size: one [min, max] per varied variable");
  const auto& keys = design_variable_keys();
  for (std::size_t i = 0; i < variables.size(); ++i) {
    if (std::find(keys.begin(), keys.end(), variables[i]) == keys.end())
      throw std::invalid_argument("bounds." + variables[i] + ": unknown design variable (expected b_mm, lambda_deg or L_prime_mm)");
    if (!(upper[i] > lower[i]) || !std::isfinite(lower[i]) || !std::isfinite(upper[i]))
      bad("bounds." + variables[i] + "[1]", upper[i], "must be finite and greater than min");
  }
}

bool RobustOutcome::feasible() const {
  return std::all_of(constraints.begin(), constraints.end(), [](double c) { return c <= 0; });
}

RobustPalletProblem::RobustPalletProblem(RobustSpec spec) : spec_(std::move(spec)) { spec_.validate(); }

std::vector<std::string> RobustPalletProblem::constraint_names() const {
  std::vector<std::string> n{"min_distance"};
  if (spec_.has_max_distance()) n.push_back("max_distance");
  n.push_back("force");
  n.push_back("not_armed");
  return n;
}

std::vector<ConstraintValue> RobustPalletProblem::constraint_values(const RobustOutcome& o) const {
  std::vector<ConstraintValue> cs;
  std::size_t k = 0;
  cs.push_back({"min_distance", ">=", o.s_min_m, spec_.required_distance_m(), o.constraints.at(k++)});
  if (spec_.has_max_distance()) cs.push_back({"max_distance", "<=", o.s_max_m, spec_.allowed_distance_m(), o.constraints.at(k++)});
  cs.push_back({"force", "<=", o.peak_force_N, spec_.max_force_N, o.constraints.at(k++)});
  cs.push_back({"not_armed", "<=", static_cast<double>(o.not_armed), 0.0, o.constraints.at(k++)});
  return cs;
}

std::string RobustPalletProblem::active_constraint(const std::vector<ConstraintValue>& cs) {
  // not_armed is 0 at every design that arms everywhere: it is the active one only when violated.
  std::string name;
  double best = -INFINITY;
  for (const ConstraintValue& c : cs) {
    if (c.name == "not_armed" && c.normalized <= 0) continue;
    if (c.normalized > best) best = c.normalized, name = c.name;
  }
  return name;
}

SimulationInput RobustPalletProblem::input_for(const std::vector<double>& x, std::size_t k) const {
  SimulationInput in = spec_.base;
  for (std::size_t i = 0; i < spec_.variables.size(); ++i) {
    const std::string& v = spec_.variables[i];
    const double xi = x.at(i);
    if (v == "b_mm") in.design.b_mm = xi;
    else if (v == "lambda_deg") in.design.lambda_deg = xi;
    else in.design.L_prime_mm = xi;
  }
  in.design.has_pallet_angles = false;
  in.design.teeth_between = 0;  // NT follows each candidate's own geometry (docs/model.md 2.5)
  const Scenario& sc = spec_.scenarios.at(k);
  in.launch = sc.launch;
  if (sc.model) in.model = *sc.model;
  in.model.restitution = sc.restitution;
  return in;
}

RobustOutcome RobustPalletProblem::evaluate(const std::vector<double>& x) const {
  return evaluate(x, [](const SimulationInput& in) { return simulate(in); });
}

RobustOutcome RobustPalletProblem::evaluate(const std::vector<double>& x, const SimulateFn& sim) const {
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
      const SimulationResult r = sim(in);
      so.status = r.status;
      so.message = r.message;
      so.arming_time_s = r.arming_time_s;
      so.revolutions_to_arm = r.revolutions_to_arm;
      so.safety_distance_m = r.safety_distance_m;
      so.tooth_skips = r.tooth_skips;
      so.max_penetration_mm = r.max_penetration_mm;
      so.engagement_margin_mm = r.engagement_margin_mm;
      so.double_contact_clearance_mm = r.double_contact_clearance_mm;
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
  o.constraints = {(req - o.s_min_m) / req};
  if (spec_.has_max_distance()) {
    // A scenario that does not arm is already infeasible through min_distance and not_armed; the
    // window's upper end reads the armed scenarios' greatest distance.
    const double allowed = spec_.allowed_distance_m();
    o.constraints.push_back((o.s_max_m - allowed) / allowed);
  }
  o.constraints.push_back((o.peak_force_N - spec_.max_force_N) / spec_.max_force_N);
  o.constraints.push_back(share);
  return o;
}

Evaluation RobustPalletProblem::evaluate_for_optimizer(const std::vector<double>& x) const { return to_evaluation(evaluate(x)); }

}  // namespace sadfor::opt
