// What `sadfor uq` writes: samples.csv (every evaluation), summary.json and summary.md (per launch
// case and over all cases: statuses, statistics of the safety distance, probabilities of the
// requirement window with their intervals, Sobol indices, the worst corner) and the gnuplot figures
// (histogram and empirical CDF of s, sensitivity bars, s against each input).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "commands/uq/uq.h"

namespace sadfor::app {

/// One input's distribution by the uq file's names ({"distribution", and its parameters}), as the
/// summary echoes it.
nlohmann::json distribution_json(const uq::DistributionSpec& s);

/// The files a run may write in the output directory (checked before it starts).
std::vector<std::string> uq_output_names(const UqOptions& o);

/// The summary document (deterministic: no timing, thread count or reuse counts in it).
nlohmann::json uq_summary(const UqOptions& o, const UqRun& run);

/// Writes DIR/samples.csv (path): one row per evaluation in evaluation order, streamed.
void write_uq_samples_csv(const UqOptions& o, const UqRun& run, const std::string& path);

/// Writes every output (summary: uq_summary's document); returns the paths written.
std::vector<std::string> write_uq_outputs(const UqOptions& o, const UqRun& run, const nlohmann::json& summary,
                                          const std::string& out_dir);

/// The stdout line's count: "E evaluations (P points x C cases)". Subset simulation with several
/// cases runs each case on points of its own and the worst case on points under every case, so
/// its points are counted by how many cases each ran under: "E evaluations (P1 points x 1 case +
/// P2 points x C cases)"; the products always add up to E.
std::string uq_evaluation_count(const UqRun& run);

/// A few lines for stdout: the probabilities of each case and of all cases.
std::string uq_console_summary(const nlohmann::json& summary);

}  // namespace sadfor::app
