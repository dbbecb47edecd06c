// Physical plausibility of an input and the work bound of its run. sadfor::validate (core) checks
// what the model needs to be well defined (positive lengths, ordered radii, closing geometry); this
// adds what keeps a run meaningful and finite on real hardware: every numeric input lies in a
// documented range around the paper's clockwork (README, "Input document"), and the run's worst-case
// work, derived from the inputs before it starts, stays under documented limits. Without them a
// well-defined but absurd input (spin_rpm = 1e200, n_teeth = 2^31 - 1, rk4_step = 1e-300) overflows
// to null outputs or runs for hours.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/parameters.h"

namespace sadfor::app {

/// One numeric input's documented range [min, max] (both ends allowed).
struct PlausibleRange {
  const char* key;  ///< dotted key of the simulate document
  double min, max;
  const char* unit;
};

/// The ranges of every numeric input key (materials.densities.* share one entry per material).
const std::vector<PlausibleRange>& plausible_ranges();

/// The range a value of one key must lie in, its ends open or closed: the plausible range, or for
/// the angles, coefficients, fractions and phases the model's own range (sadfor::validate, docs/input.md).
struct KeyRange {
  double min, max;
  bool min_open = false, max_open = false;
  std::string unit;    ///< "" when dimensionless
  std::string source;  ///< where the range is documented
  bool contains(double v) const { return (min_open ? v > min : v >= min) && (max_open ? v < max : v <= max); }
  /// "[0.5, 50] mm", "(60, 130) deg".
  std::string text() const;
};
/// The range of the numeric key (a dotted path such as "design.b_mm" or "materials.densities.brass"),
/// or no range for a key that has none of its own (a key whose range depends on others, such as
/// design.teeth_between, or a boolean or name).
std::optional<KeyRange> key_range(const std::string& key);

/// "" when values from lowest to highest all lie in the range of key, else the rule a distribution
/// that reaches `where_low`/`where_high` breaks, e.g. "reaches 999.99 at its 1e-09 quantile, outside
/// design.b_mm's range [0.5, 50] mm (the plausible range, README \"Input document\")". A key without
/// a range (key_range) passes.
std::string check_values_in_range(const std::string& key, double lowest, const std::string& where_low, double highest,
                                  const std::string& where_high);

/// Work limits of one run (README, "Work bound").
inline constexpr double kMaxRk4Steps = 2e7;     ///< 2 pi max_revolutions / rk4_step
inline constexpr double kMaxDopriSteps = 2e7;   ///< max_revolutions x dopri_steps_per_revolution(rel_tol)
inline constexpr int kMaxEvents = 2000000;      ///< model.max_events

/// The largest model.restitution accepted with friction (model.mu1 > 0) under the newton impact
/// law: Newton restitution with Coulomb friction can create energy above it (docs/model.md 15;
/// none measured up to 0.75, 6.7 % of the kinetic energy at 0.78, 53 % at 1).
inline constexpr double kMaxRestitutionWithFriction = 0.7;

/// The DOPRI5 steps per projectile revolution a run may take at rel_tol: 2.6e3 at 1e-12, scaling as
/// rel_tol^(-1/5) like the method's step size (a generous multiple of the nominal run's rate).
double dopri_steps_per_revolution(double rel_tol);

/// The worst-case integrator steps of the run: for RK4 2 pi max_revolutions / rk4_step, for DOPRI5
/// max_revolutions x dopri_steps_per_revolution(rel_tol).
double worst_case_steps(const ModelOptions& m);

/// "" when every value is in range and the work bound holds, else one line
/// "key.path: value V: rule". Call after sadfor::validate passed.
std::string check_plausibility(const SimulationInput& in);

}  // namespace sadfor::app
