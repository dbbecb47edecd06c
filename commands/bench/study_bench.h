// `sadfor bench --study FILE...`: wall time of whole studies on 1 thread and on N threads (the
// evaluation only: no log reuse, outputs in a temporary directory), the speed-up, and whether both
// runs produced byte-identical evaluations.csv.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace sadfor::app {

struct StudyBenchReport {
  std::vector<std::string> studies;
  std::size_t evaluations = 0;
  int threads = 2;
  int repeats = 1;
  double seconds_1 = 0;  ///< median over repeats of the total wall time on 1 thread
  double seconds_n = 0;  ///< the same on `threads` threads
  double speedup = 0;    ///< seconds_1 / seconds_n
  bool identical = false;
};

/// Runs every study `repeats` times on 1 thread and on `threads` threads, interleaved (1, N, 1, N,
/// ...) so that a drift in machine load affects both alike. Throws InputError for a bad study file.
StudyBenchReport run_study_bench(const std::vector<std::string>& files, int threads, int repeats);

nlohmann::json study_bench_to_json(const StudyBenchReport& r);
std::string study_bench_to_text(const StudyBenchReport& r);

}  // namespace sadfor::app
