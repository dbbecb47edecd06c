// An ensemble of one input: the same run repeated under tiny random relative perturbations of
// every continuous design, launch and model input, at two sizes. A regular run's arming time moves
// in proportion to the perturbation (about 1e-8 of t at 1e-9); a chaotic one (docs/model.md §14)
// spreads by orders of magnitude more, and then its single arming time is one draw of a
// distribution, not an answer. The ensemble reports that distribution and says which case it is.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/simulator.h"

namespace sadfor::app {

struct EnsembleOptions {
  int copies = 16;                                          ///< runs per perturbation size, 2..kMaxEnsembleCopies
  std::uint64_t seed = 1;                                   ///< of the perturbations; same seed, same copies
  std::vector<double> relative_sizes = {1e-9, 1e-6};       ///< half-widths of the uniform relative perturbation
  double chaos_relative_sd = 1e-6;                          ///< at the smallest size: above this sd/mean of t, chaotic
  /// Throws InputError naming the field, the value and the rule.
  void validate() const;
};
inline constexpr int kMaxEnsembleCopies = 1000;

/// The dotted paths of doc's continuous physical inputs: every floating-point number under design,
/// launch and model, except the model's numerical settings (tolerances, limits, step sizes).
std::vector<std::string> ensemble_keys(const nlohmann::json& doc);

/// doc with each key x multiplied by (1 + size * u), u uniform on [-1, 1) drawn from the stream
/// (seed, stream) in the order of keys; a key equal to 0 stays 0.
nlohmann::json perturbed_document(const nlohmann::json& doc, const std::vector<std::string>& keys, double size,
                                  std::uint64_t seed, std::uint64_t stream);

struct SampleStats {
  int n = 0;
  double mean = 0, sd = 0, min = 0, max = 0;  ///< sd with n - 1; all 0 when n is 0
};
SampleStats sample_stats(const std::vector<double>& x);

struct EnsembleLevel {
  double relative_size = 0;
  int copies = 0;
  std::map<std::string, int> status_counts;  ///< RunStatus names, and invalid_input for a copy the checks refuse
  SampleStats arming_time_s, safety_distance_m;  ///< over the regularly armed copies only
  std::optional<std::string> first_invalid;      ///< the checks' message for the first refused copy
};

struct EnsembleReport {
  std::vector<std::string> keys;
  std::vector<EnsembleLevel> levels;  ///< one per relative size, in the order given
  bool chaotic = false;
  std::string verdict;  ///< one sentence for the user
};

/// Runs opt.copies perturbed copies of doc (a resolved input document) at each size, on all
/// hardware threads; the result does not depend on the thread count. Throws InputError when opt
/// is invalid or doc has no continuous input.
EnsembleReport run_ensemble(const nlohmann::json& doc, const EnsembleOptions& opt);

nlohmann::json ensemble_to_json(const EnsembleReport& r, const EnsembleOptions& opt);

}  // namespace sadfor::app
