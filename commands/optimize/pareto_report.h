// Mode "pareto" of `sadfor optimize`: the front of a sampled design space under the robust
// problem's scenarios, written as pareto.json, pareto.csv, a Markdown table in the paper's layout
// and a plot.
#pragma once

#include <string>
#include <vector>

#include "commands/optimize/optimize.h"
#include "optimizer/pareto.h"

namespace sadfor::app {

/// Objectives (in this order): safety_margin s_min / (min_calibers * d) (max), max_distance_m, the
/// greatest arming distance s_max (min), peak_force_N (min).
const std::vector<std::string>& pareto_objective_names();
const std::vector<opt::Sense>& pareto_senses();
std::vector<double> pareto_objectives(const opt::RobustSpec& spec, const opt::RobustOutcome& o);

/// The hypervolume's reference point (safety_margin, max_distance_m, peak_force_N): the file's
/// pareto.reference_point, else the requirement: margin 1 (min_calibers exactly), the window's upper
/// end (3 x the required distance without max_calibers) and the force limit.
std::vector<double> pareto_reference(const OptimizeFile& f, const opt::RobustSpec& spec);

/// Candidates are the sampled designs that meet the whole requirement (every scenario armed inside
/// the window, under the force limit); the front is their non-dominated subset.
/// With pareto.nsga2, NSGA-II then runs per variant on the same problem and its front (the
/// non-dominated set of every design it evaluated) is written as pareto_nsga2.*, with both fronts'
/// hypervolumes at one reference point.
CommandResult run_pareto(const OptimizeFile& f, const std::string& out_dir, const LoggedRunOptions& opt);

}  // namespace sadfor::app
