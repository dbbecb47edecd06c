// What a study writes besides evaluations.csv: its table in the paper's layout (Table 5: "designs",
// Tables 6 and 7: "variants", Table 8: "cases") as Markdown and CSV, and its figure (CSV data and a
// gnuplot PNG and SVG).
#pragma once

#include <string>
#include <vector>

#include "commands/study/study.h"

namespace sadfor::app {

/// Checks the layout's needs (variants: a design.variant variable; paper values per variant) and
/// the figure declaration {x, y, curves, case, title, xlabel, ylabel, hlines}. Throws InputError.
void check_study_outputs(const StudyPlan& plan);

/// The names (in the output directory) of every file write_study_outputs may write for this plan,
/// so that a run can check them all before it starts.
std::vector<std::string> study_output_names(const StudyPlan& plan);

/// Writes the layout table and the figure into out_dir; returns the paths written. Plots need
/// gnuplot; without it the figure data is still written and a one-line notice goes to stderr.
std::vector<std::string> write_study_outputs(const StudyPlan& plan, const std::vector<SimulationResult>& results,
                                             const std::string& out_dir);

}  // namespace sadfor::app
