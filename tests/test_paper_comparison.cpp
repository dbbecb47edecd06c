// Tests of commands/study/paper_comparison: the relative errors of Table 6's cells against the
// paper's values, their mean and maximum over the compared cells only (a cell without a paper
// value or a run that did not arm is never compared), and the CSV carrying one row per cell.
#include <catch2/catch.hpp>

#include <string>
#include <vector>

#include "commands/study/paper_comparison.h"

using namespace sadfor;
using namespace sadfor::app;

namespace {

Table6Cell cell(const std::string& variant, int row, bool paper, double t_model, double t_paper, RunStatus st) {
  Table6Cell c;
  c.variant = variant;
  c.row = row;
  c.has_paper = paper;
  c.paper_t_s = t_paper;
  c.paper_Np = 20.0;
  c.paper_s_m = 100.0;
  c.result.status = st;
  c.result.arming_time_s = t_model;
  c.result.revolutions_to_arm = 22.0;
  c.result.safety_distance_m = 110.0;
  return c;
}

}  // namespace

TEST_CASE("paper comparison: errors over the compared cells only") {
  std::vector<Table6Cell> cells = {
      cell("V1", 1, true, 0.55, 0.50, RunStatus::Armed),     // +10 %
      cell("V1", 2, true, 0.57, 0.60, RunStatus::Armed),     // -5 %
      cell("V2", 1, true, 0.90, 0.50, RunStatus::Stalled),   // a dud: not compared
      cell("V2", 2, false, 0.90, 0.00, RunStatus::Armed),    // no paper value: not compared
  };
  const Table6Report r = table6_report("t", cells, {"V1", "V2"});
  CHECK(r.paper_cells == 3);
  CHECK(r.compared == 2);
  CHECK(r.cells[0].err_t == Approx(0.10).margin(1e-12));
  CHECK(r.cells[1].err_t == Approx(-0.05).margin(1e-12));
  CHECK(r.mean_abs_err_t == Approx(0.075).margin(1e-12));
  CHECK(r.max_abs_err_t == Approx(0.10).margin(1e-12));
  CHECK(r.mean_abs_err_Np == Approx(0.10).margin(1e-12));
  CHECK(r.max_abs_err_s == Approx(0.10).margin(1e-12));
  CHECK(r.cells[2].err_t == 0.0);
}

TEST_CASE("paper comparison: the CSV has a header and one row per cell") {
  std::vector<Table6Cell> cells = {cell("V1", 1, true, 0.55, 0.50, RunStatus::Armed),
                                   cell("V2", 1, true, 0.90, 0.50, RunStatus::Stalled)};
  const std::string csv = table6_csv(table6_report("t", cells, {"V1", "V2"}));
  std::size_t lines = 0;
  for (char ch : csv) lines += ch == '\n';
  CHECK(lines == 3);
  CHECK(csv.find("stalled") != std::string::npos);
}
