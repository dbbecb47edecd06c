// Reproduction of the paper's Tables 5 and 6 from the study files in studies/ (the paper's values
// are read from the study file for comparison only; they never enter the model).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "commands/study/paper_comparison.h"
#include "commands/study/study.h"
#include "core/simulator.h"

namespace sadfor::app {

/// Runs Table 6 from its plan on the evaluator's threads (results do not depend on their number),
/// with every e_r > 0 cell rerun at 1/100 of the integrator tolerances for the spread column and
/// under the other impact law for the comparison of the two laws.
Table6Report run_table6(const StudyPlan& plan, int threads = 0);

/// Table 5: the printed pallet data against the construction from lambda and L'.
std::string table5_markdown(const nlohmann::json& study);
std::string table5_csv(const nlohmann::json& study);

/// `sadfor reproduce --studies DIR --out DIR`: writes table5/table6 .md and .csv and returns the
/// summary for stdout (Table 6's errors, subsets, trend checks, the files written).
std::string run_reproduce(const std::string& studies_dir, const std::string& out_dir);


}  // namespace sadfor::app
