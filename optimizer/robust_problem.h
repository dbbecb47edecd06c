// The robust pallet-geometry problem for one calibre: choose x, the declared subset of
// (b, lambda, L'), so that the mechanism arms inside the required window in every launch case and at
// every restitution coefficient (beyond min_calibers plus a margin, and before max_calibers when
// that is set), as close as possible to a target distance, with the peak contact forces under a
// limit. A value type: evaluate(x) is a pure function of x (it runs one simulation per scenario),
// so any number of threads may evaluate one problem object.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/simulator.h"
#include "optimizer/nlopt_driver.h"

namespace sadfor::opt {

/// One launch case at one restitution coefficient, optionally with model options of its own.
struct Scenario {
  std::string name;          ///< case name, e.g. "min acceleration"
  LaunchConditions launch;   ///< spin, muzzle velocity, calibre
  double restitution = 0;
  /// The case's model options (friction, impact law, ...) instead of the spec's base.model; the
  /// restitution above replaces theirs. Empty: base.model.
  std::optional<ModelOptions> model;
};

/// Which peak force the limit and the Pareto objective use: the pallet-wheel contact normal force
/// Pn (the one the pallet geometry shapes), a gear mesh force, or the largest of the three.
enum class ForceMeasure { Pn, F12, F23, Largest };
const char* to_string(ForceMeasure m);
bool parse_force_measure(const std::string& s, ForceMeasure& out);

/// The design keys the optimizer may vary, in their canonical order.
inline const std::vector<std::string>& design_variable_keys() {
  static const std::vector<std::string> keys{"b_mm", "lambda_deg", "L_prime_mm"};
  return keys;
}

struct RobustSpec {
  SimulationInput base;          ///< everything the optimizer does not vary (variant, materials, model options, fixed design values)
  std::vector<Scenario> scenarios;
  double caliber_mm = 76;
  double min_calibers = 400;     ///< the safety requirement s >= min_calibers * d + margin
  double margin_m = 0;           ///< extra distance required on top of it
  double max_calibers = 0;       ///< upper end of the arming window s <= max_calibers * d; 0 = no upper limit
  double target_distance_m = 0;  ///< wanted arming distance (worst case), inside the window
  double max_force_N = 0;        ///< limit on the peak contact force (force_measure) over every scenario
  ForceMeasure force_measure = ForceMeasure::Pn;
  /// The varied design keys (a subset of design_variable_keys(), canonical order) and their bounds;
  /// x[i] is the value of design.<variables[i]>. Keys not listed keep base's value.
  std::vector<std::string> variables{"b_mm", "lambda_deg", "L_prime_mm"};
  std::vector<double> lower{4.15, 92.0, 2.25}, upper{4.30, 96.0, 2.30};

  /// Throws std::invalid_argument naming the field, its value and the rule.
  void validate() const;
  double required_distance_m() const { return min_calibers * caliber_mm * 1e-3 + margin_m; }
  bool has_max_distance() const { return max_calibers > 0; }
  double allowed_distance_m() const { return max_calibers * caliber_mm * 1e-3; }  ///< meaningful when has_max_distance()
};

/// One constraint of the requirement at one design, in physical units: value relation limit
/// (">=" or "<="), its normalised form as handed to the optimizer (<= 0 when satisfied) and whether
/// it holds.
struct ConstraintValue {
  std::string name;      ///< "min_distance", "max_distance", "force", "not_armed"
  std::string relation;  ///< ">=" or "<="
  double value = 0, limit = 0, normalized = 0;
  bool satisfied() const { return normalized <= 0; }
};

struct ScenarioOutcome {
  bool valid = true;        ///< false: the geometry failed validation (message says why); not simulated
  RunStatus status = RunStatus::TimeLimit;
  std::string message;
  double arming_time_s = 0, revolutions_to_arm = 0, safety_distance_m = 0, peak_force_N = 0;
  double max_F12_N = 0, max_F23_N = 0, max_Pn_N = 0;
  int tooth_skips = 0;  ///< teeth that passed the pallet untouched (counted when model.stop_on_tooth_skip is false)
  double max_penetration_mm = 0;  ///< the contact invariant of the run (docs/model.md 9.6)
  /// The run's regulation margin and clearance to a double contact, mm (docs/model.md 9.7;
  /// SimulationResult); unset when the run has none.
  std::optional<double> engagement_margin_mm, double_contact_clearance_mm;
  bool armed() const { return valid && status == RunStatus::Armed; }
};

struct RobustOutcome {
  std::vector<ScenarioOutcome> scenarios;
  int not_armed = 0;              ///< scenarios that did not arm (invalid or any failure status)
  double s_min_m = 0, s_max_m = 0;  ///< least and greatest arming distance of the armed scenarios (min_distance_m, max_distance_m)
  double peak_force_N = 0;        ///< largest contact force (spec.force_measure) over the scenarios
  /// Objective: max over scenarios of |s - target| / target; a scenario that does not arm counts 1 + its share.
  double objective = 0;
  /// In the order of RobustPalletProblem::constraint_names(): min_distance
  /// (s_required - s_min) / s_required (a scenario that does not arm has s = 0); max_distance
  /// (s_max - s_allowed) / s_allowed, only when the spec has max_calibers; force
  /// (peak_force - limit) / limit; not_armed = not_armed / scenarios. Feasible when all <= 0.
  std::vector<double> constraints;
  bool feasible() const;
};

class RobustPalletProblem {
 public:
  explicit RobustPalletProblem(RobustSpec spec);  ///< validates the spec
  const RobustSpec& spec() const { return spec_; }
  std::pair<std::vector<double>, std::vector<double>> bounds() const { return {spec_.lower, spec_.upper}; }
  std::size_t dimension() const { return spec_.variables.size(); }
  std::size_t constraint_count() const { return constraint_names().size(); }
  /// Names of the constraints in RobustOutcome::constraints order.
  std::vector<std::string> constraint_names() const;
  /// Each constraint of o in physical units (see ConstraintValue).
  std::vector<ConstraintValue> constraint_values(const RobustOutcome& o) const;
  /// The constraint nearest to its limit or most violated: the largest normalised value (not_armed
  /// only when violated).
  static std::string active_constraint(const std::vector<ConstraintValue>& cs);

  /// The simulation input of scenario k at x: base design with the varied keys from x and the pallet
  /// constructed from lambda and L' (docs/model.md, pallet construction).
  SimulationInput input_for(const std::vector<double>& x, std::size_t k) const;

  /// Runs one simulation; evaluate() calls it once per valid scenario input. The default is
  /// sadfor::simulate; the command line passes one that consults the evaluation log first.
  using SimulateFn = std::function<SimulationResult(const SimulationInput&)>;

  /// Simulates every scenario at x. Pure; never throws for a design that fails.
  RobustOutcome evaluate(const std::vector<double>& x) const;
  RobustOutcome evaluate(const std::vector<double>& x, const SimulateFn& sim) const;
  Evaluation evaluate_for_optimizer(const std::vector<double>& x) const;
  static Evaluation to_evaluation(const RobustOutcome& o) { return {o.objective, o.constraints}; }

 private:
  RobustSpec spec_;
};

}  // namespace sadfor::opt
