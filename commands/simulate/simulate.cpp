#include "commands/simulate/simulate.h"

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

  const bool want_history = !request.history.empty();
  auto history_error = [&request](const OutputError& e) {
    return InputError("--history: value " + nlohmann::json(request.history).dump() + ": " + e.what());
  };
  if (want_history) {
    try {
      check_output_target(request.history);
      check_output_target(impacts_path_for(request.history));
    } catch (const OutputError& e) {
      throw history_error(e);
    }
  }

  RunOptions opt;
  opt.record_history = want_history;
  const SimulationResult result = simulate(in, opt);

  if (want_history) {
    try {
      write_history_files(request.history, result);
    } catch (const OutputError& e) {
      throw history_error(e);
    }
  }
  return result_to_json(result, in);
}

}  // namespace sadfor::app
