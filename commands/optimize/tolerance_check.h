// The tolerance check of a deterministic optimize: the chosen design is sampled under build
// tolerances, friction, restitution and material spread (the file's tolerance_check.inputs in the
// uq schema, or the documented default set around the design), and P(early), P(dud) with their
// intervals are reported beside it. A deterministic optimum can sit on the runaway cliff, where a
// quarter of ordinary builds arm a few metres from the muzzle; this check says so.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "commands/common/logged_run.h"
#include "commands/uq/uq.h"
#include "optimizer/robust_problem.h"

namespace sadfor::app {

/// The optimize file's tolerance_check section, resolved.
struct ToleranceCheckOptions {
  std::size_t samples = 4096;  ///< randomised Sobol points (each under every case)
  std::uint64_t seed = 1;
  nlohmann::json inputs;       ///< uq-schema inputs; null: the default set
  nlohmann::json correlation;  ///< null: independent
  /// P(early) upper95 above this, or a point that arms early, puts a warning beside the design.
  double early_warning = 1e-3;
};

/// Reads tolerance_check (optional) of an optimize document; W prefixes every message.
ToleranceCheckOptions load_tolerance_check(const nlohmann::json& doc, const std::string& W);

/// The default set (docs/commands/optimize.md): b, L', a and the constructed pallet's c deviation
/// normal with 0.01 mm at 3 sigma, lambda and the angle deviations 0.1 deg at 3 sigma, mu and mu1
/// uniform 0.05-0.15, e_r uniform 0-0.4, the densities of the variant's materials uniform +-3 %,
/// each centred on the base document's value.
nlohmann::json default_tolerance_inputs(const nlohmann::json& base);

/// The uq options of the check of design x of problem p: one case per launch case of the
/// problem's scenarios (their model options laid over the base), the window [min_calibers,
/// max_calibers] without the design margin.
UqOptions tolerance_check_options(const ToleranceCheckOptions& t, const opt::RobustPalletProblem& p, const std::vector<double>& x,
                                  const std::string& W);

/// The check's launch cases: one per case of the problem's scenarios, with their model options laid
/// over the base; one per restitution scenario as well when the inputs do not sample model.restitution.
std::vector<UqCase> check_cases(const opt::RobustPalletProblem& p, const std::vector<double>& x, const nlohmann::json& inputs);

/// The model options a case of the problem sets for itself that a sampled input replaces in the
/// check, as notes ("case NAME sets model.KEY = V; the check samples it instead").
std::vector<std::string> overridden_case_options(const opt::RobustPalletProblem& p, const nlohmann::json& inputs);

/// Before the search: DIR/tolerance_check may not be a link or a file, its output names must be
/// writable, and a log there from an earlier run needs --resume or --restart (the check's run then
/// starts it afresh).
/// Throws InputError naming --out.
void check_tolerance_directory(const std::string& dir, bool resume, bool restart);

struct ToleranceCheckResult {
  nlohmann::json report;  ///< best.json's tolerance_check
  std::string summary;    ///< stdout lines
  std::string warning;    ///< stderr warning line, "" when none
  bool interrupted = false;
};

/// Runs the check into DIR (its own evaluations.log, samples.csv, summary.json and plots, as
/// `sadfor uq` writes them) in this process.
ToleranceCheckResult run_tolerance_check(const UqOptions& o, const ToleranceCheckOptions& t, const std::string& dir,
                                         const LoggedRunOptions& opt);

}  // namespace sadfor::app
