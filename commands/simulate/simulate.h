// The simulate command: one input document (a file or the embedded nominal design, with dotted
// --set overrides applied in order) run once, its summary returned as JSON and, on request, its
// time history and impact log written. Printing and exit codes belong to cli/.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/parameters.h"

namespace sadfor::app {

struct SimulateRequest {
  std::string file;               ///< input document; empty = embedded default
  std::vector<std::string> sets;  ///< KEY=VALUE overrides, applied in order
  std::string history;            ///< FILE.csv for the history (and FILE.impacts.csv); empty = none
  std::optional<int> ensemble;    ///< --ensemble N: also run N perturbed copies per size (ensemble.h)
  std::uint64_t seed = 1;         ///< --seed of the ensemble's perturbations
};

/// Runs the request and returns the result summary (io/output's result_to_json). Throws InputError
/// for a bad document, override or --history target (checked before the run, so nothing is
/// simulated for an unwritable target), with the key path, value and rule in one line. With an
/// ensemble the summary gains "ensemble" (ensemble_to_json): the spread of the perturbed copies and
/// whether the input is chaotic.
nlohmann::json run_simulate(const SimulateRequest& request);

/// The checked input of a document that has been read (run_simulate's first step, for an embedding
/// that holds the document in memory): refuses an optimize result, applies the KEY=VALUE overrides in
/// order and checks the input. source names the document in messages (the file, or "<dict>").
/// Throws InputError.
SimulationInput simulate_input(nlohmann::json doc, const std::string& source, const std::vector<std::string>& sets);

}  // namespace sadfor::app
