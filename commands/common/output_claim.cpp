#include "commands/common/output_claim.h"

#include <filesystem>

#include <nlohmann/json.hpp>

#include "io/config_json.h"
#include "io/text_format.h"

namespace sadfor::app {

namespace {

/// "--out: value DIR: ", the head of every refusal of the output directory.
std::string out_where(const std::string& out_dir) { return "--out: value " + nlohmann::json(out_dir).dump() + ": "; }

}  // namespace

std::string previous_owner(const std::string& dir, std::string& kind) {
  const std::pair<const char*, const char*> markers[] = {
      {"study.resolved.json", "study"}, {"best.json", "optimization"}, {"pareto.json", "Pareto study"},
      {"summary.json", "uq study"}};
  for (const auto& [file, what] : markers) {
    const std::string p = path_in(dir, file);
    std::error_code ec;
    if (!std::filesystem::exists(std::filesystem::symlink_status(p, ec))) continue;
    kind = what;
    try {
      const nlohmann::json j = read_input_file(p);
      const nlohmann::json* name = nullptr;
      if (j.contains("study") && j.at("study").contains("name")) name = &j.at("study").at("name");
      if (j.contains("input") && j.at("input").contains("optimize") && j.at("input").at("optimize").contains("name"))
        name = &j.at("input").at("optimize").at("name");
      if (j.contains("name") && j.at("name").is_string() && std::string(file) == "summary.json") name = &j.at("name");
      if (name != nullptr && name->is_string()) return name->get<std::string>();
    } catch (const InputError&) {
    }
    return "(unreadable " + std::string(file) + ")";
  }
  return "";
}

void claim_output_directory(const std::string& out_dir, const OutputClaim& claim) {
  const std::string where = out_where(out_dir);
  std::string previous_kind;
  const std::string previous = previous_owner(out_dir, previous_kind);
  if (!previous.empty() && (previous != claim.name || previous_kind != claim.kind))
    throw InputError(where + "holds the outputs of the " + previous_kind + " " + nlohmann::json(previous).dump() + "; the " +
                     claim.kind + " " + nlohmann::json(claim.name).dump() + " needs a directory of its own");
  try {
    for (const std::string& f : claim.files) check_output_target(path_in(out_dir, f));
  } catch (const OutputError& e) {
    throw InputError(where + e.what());
  }
}

void refuse_resume_with_restart(bool resume, bool restart) {
  if (resume && restart) throw InputError("--restart: value true: give --resume or --restart, not both");
}

void refuse_to_truncate_log(const std::string& out_dir, bool resume, bool restart) {
  const std::string path = path_in(out_dir, "evaluations.log");
  std::error_code ec;
  refuse_resume_with_restart(resume, restart);
  if (resume || restart || !std::filesystem::is_regular_file(path, ec) || std::filesystem::file_size(path, ec) == 0) {
    if (restart) std::filesystem::remove(path, ec);
    return;
  }
  throw InputError(out_where(out_dir) + path +
                   " holds the evaluations of an earlier run: pass --resume to reuse them or --restart to discard them");
}

void claim_on_writer(const cluster::Session* session, const std::string& out_dir, bool resume, bool restart,
                     std::optional<OutputDirectoryLock>& lock, const OutputClaim& claim) {
  std::string verdict;
  if (session == nullptr || session->root()) {
    try {
      try {
        lock.emplace(out_dir);
      } catch (const OutputError& e) {
        throw InputError(out_where(out_dir) + e.what());
      }
      claim_output_directory(out_dir, claim);
      refuse_to_truncate_log(out_dir, resume, restart);
    } catch (const InputError& e) {
      verdict = e.what();
    }
  }
  if (session != nullptr) session->broadcast(verdict);
  if (!verdict.empty()) throw InputError(verdict);
}

}  // namespace sadfor::app
