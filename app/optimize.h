// `sadfor optimize FILE --out DIR`: robust optimization of the pallet geometry (b, lambda, L') for a
// calibre with NLopt (mode "optimize"), or the Pareto front of a sampled design space (mode
// "pareto"). The optimize-file schema is documented in README.md ("sadfor optimize"); this is the one
// place where it maps to the optimizer's value types.
#pragma once

#include <atomic>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "optimizer/multistart.h"
#include "optimizer/robust_problem.h"

namespace sadfor::app {

struct OptimizeFile {
  std::string file, name, title, mode;  ///< mode "optimize" | "pareto"
  nlohmann::json doc;
  std::vector<std::string> variants;    ///< enumerated outside NLopt, one problem each
  std::vector<opt::RobustSpec> specs;   ///< one per variant
  opt::MultistartSettings settings;     ///< optimize mode
  std::string pareto_method = "sobol";  ///< pareto mode: "sobol" | "lhs"
  std::size_t pareto_samples = 0;
  std::uint64_t pareto_seed = 1;
};

/// Reads and checks an optimize file. Throws InputError ("FILE: key.path: value V: rule").
OptimizeFile load_optimize_file(const std::string& path);

struct OptimizeOptions {
  int threads = 0;
  bool progress = true;
  const std::atomic<bool>* cancel = nullptr;
};

/// Runs the file and writes DIR/best.json and DIR/history.csv (optimize), or DIR/pareto.json, .csv,
/// .md and the front's plot (pareto); best.json and pareto.json echo the resolved input. Returns 0,
/// or 130 when interrupted (nothing but a notice is written then).
int run_optimize_command(const std::string& file, const std::string& out_dir, const OptimizeOptions& opt);

}  // namespace sadfor::app
