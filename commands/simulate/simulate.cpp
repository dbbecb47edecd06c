#include "commands/simulate/simulate.h"

#include <filesystem>
#include <optional>

#include "commands/simulate/ensemble.h"
#include "core/simulator.h"
#include "io/config_json.h"
#include "io/output.h"
#include "io/safe_output.h"

namespace sadfor::app {

SimulationInput simulate_input(nlohmann::json doc, const std::string& source, const std::vector<std::string>& sets) {
  if (doc.is_object() && doc.contains("cases") && doc.contains("nlopt_runs"))
    throw InputError(source + ": an optimize result (best.json), not a simulate input: simulate its best.input.json, or the "
                              "\"input\" of one of its cases");
  for (const std::string& s : sets) apply_override(doc, s);
  return checked_input(doc);
}

nlohmann::json run_simulate(const SimulateRequest& request) {
  const SimulationInput in = simulate_input(request.file.empty() ? default_input_json() : read_input_file(request.file),
                                            request.file, request.sets);
  EnsembleOptions ensemble;
  if (request.ensemble) {
    ensemble.copies = *request.ensemble;
    ensemble.seed = request.seed;
    ensemble.validate();
  }

  const bool want_history = !request.history.empty();
  const std::string where = "--history: value " + value_text(nlohmann::json(request.history), 1000) + ": ";
  auto history_error = [&where](const OutputError& e) { return InputError(where + e.what()); };
  // The history's directory is opened once, here: the files land in it whatever its path names later.
  std::optional<OutputDirectory> bound;
  if (want_history) {
    const std::string impacts = impacts_path_for(request.history);
    try {
      const std::filesystem::path dir = std::filesystem::path(request.history).parent_path();
      bound.emplace(dir.empty() ? "." : dir.string(), false);
      remove_stale_temporaries(bound->path(), {std::filesystem::path(request.history).filename().string(),
                                               std::filesystem::path(impacts).filename().string()});
      check_output_target(request.history);
      check_output_target(impacts);
    } catch (const OutputError& e) {
      throw history_error(e);
    }
    for (const std::string& out : {request.history, impacts})
      if (!request.file.empty() && is_same_file(request.file, out))
        throw InputError(where + out + " is the input file " + value_text(nlohmann::json(request.file), 1000) +
                         "; an output may not overwrite the input of its run");
  }

  RunOptions opt;
  opt.record_history = want_history;
  const SimulationResult result = simulate(in, opt);

  if (want_history) {
    try {
      write_history_files(request.history, result);
    } catch (const OutputWriteError& e) {
      throw OutputWriteError(where + e.what());
    } catch (const OutputError& e) {
      throw history_error(e);
    }
  }
  nlohmann::json summary = result_to_json(result, in);
  if (request.ensemble) summary["ensemble"] = ensemble_to_json(run_ensemble(input_to_json(in), ensemble), ensemble);
  return summary;
}

}  // namespace sadfor::app
