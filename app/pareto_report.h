// Mode "pareto" of `sadfor optimize`: the front of a sampled design space under the robust
// problem's scenarios, written as pareto.json, pareto.csv, a Markdown table in the paper's layout
// and a plot.
#pragma once

#include <string>
#include <vector>

#include "app/optimize.h"
#include "optimizer/pareto.h"

namespace sadfor::app {

/// Objectives (in this order): safety_margin s_min / (min_calibers * d) (max), max_distance_m, the
/// greatest arming distance s_max (min), peak_force_N (min).
const std::vector<std::string>& pareto_objective_names();
const std::vector<opt::Sense>& pareto_senses();
std::vector<double> pareto_objectives(const opt::RobustSpec& spec, const opt::RobustOutcome& o);

/// Candidates are the sampled designs that meet the whole requirement (every scenario armed inside
/// the window, under the force limit); the front is their non-dominated subset.
int run_pareto(const OptimizeFile& f, const std::string& out_dir, const OptimizeOptions& opt);

}  // namespace sadfor::app
