// A study's results against the paper's printed values: Table 6's cells (a design row under one
// variant), their relative errors, the paper's trend checks, and the table as markdown and CSV.
// Used by a study whose file carries paper values (layout "variants") and by `sadfor reproduce`.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "commands/study/study.h"
#include "core/simulator.h"

namespace sadfor::app {

/// One cell of Table 6: a design row under one variant.
struct Table6Cell {
  int row = 0;
  std::string variant;
  bool has_paper = false;
  double paper_t_s = 0, paper_Np = 0, paper_s_m = 0;
  SimulationResult result;
  double err_t = 0, err_Np = 0, err_s = 0;  ///< relative errors model/paper - 1 (when has_paper and armed)
  /// e_r > 0 only: the same run at 1/100 of the integrator tolerances, as a measure of how far its
  /// irregular rebound sequence is determined (relative change of t, and its tooth skips); -1 if not run.
  double spread_t = -1;
  int spread_skips = 0;
  double restitution = 0;  ///< e_r of the cell's run
  std::string impact_law;  ///< model.impact_law of the cell's run
  /// e_r > 0 only: the same run under the other impact law (newton <-> paper), when run.
  bool has_other_law = false;
  SimulationResult other_law;
};

struct Table6Report {
  std::string title;
  std::vector<Table6Cell> cells;
  int compared = 0;            ///< cells with a paper value and an armed model run
  int paper_cells = 0;         ///< cells with a paper value
  double mean_abs_err_t = 0, max_abs_err_t = 0;
  double mean_abs_err_Np = 0, max_abs_err_Np = 0;
  double mean_abs_err_s = 0, max_abs_err_s = 0;
  std::vector<std::pair<std::string, bool>> trends;  ///< named trend checks and whether the model obeys them
  /// Error of t over subsets of the compared cells: name, count, mean |err|, max |err|.
  struct Subset {
    std::string name;
    int n = 0;
    double mean = 0, max = 0;
  };
  std::vector<Subset> subsets;
  double seconds = 0;          ///< wall time of the runs
};

/// The variant names of a plan's design.variant variable, in their listed order.
std::vector<std::string> plan_variants(const StudyPlan& plan);

/// The input of Table 6's cell (variant, row index i, 0-based) of a variants-layout plan whose only
/// variable is design.variant (designs are variant-major: design = variant index * rows + i).
const SimulationInput& table6_input(const StudyPlan& plan, const std::string& variant, std::size_t i);

/// Table 6's cells of a variants-layout plan with paper values, in design order, from the plan's
/// results (one per evaluation): result, restitution and paper values filled in.
std::vector<Table6Cell> table6_cells(const StudyPlan& plan, const std::vector<SimulationResult>& results);

/// The report of finished cells (result, paper values and restitution filled in; errors, summary,
/// subsets and the paper's trend checks computed here). `variants` gives the variant order.
Table6Report table6_report(std::string title, std::vector<Table6Cell> cells, const std::vector<std::string>& variants);

/// Table 6 as markdown (summary, subsets, trend checks, one row per design) and as CSV.
std::string table6_markdown(const Table6Report& r);
std::string table6_csv(const Table6Report& r);

}  // namespace sadfor::app
