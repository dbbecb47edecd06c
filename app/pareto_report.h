// Mode "pareto" of `sadfor optimize`: the front of a sampled design space under the robust
// problem's scenarios, written as pareto.json, pareto.csv, a Markdown table in the paper's layout
// and a plot.
#pragma once

#include <string>

#include "app/optimize.h"

namespace sadfor::app {

/// Objectives (in this order): worst-case safety margin s_min / (min_calibers * d) (max), worst-case
/// arming distance s_max (min), peak contact force (min). Candidates are the sampled designs that
/// arm in every scenario beyond the required distance; the front is their non-dominated subset.
int run_pareto(const OptimizeFile& f, const std::string& out_dir, const OptimizeOptions& opt);

}  // namespace sadfor::app
