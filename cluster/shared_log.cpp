#include "cluster/shared_log.h"

#include <sstream>
#include <stdexcept>

#include <fcntl.h>

#include <nlohmann/json.hpp>

namespace sadfor::cluster {

std::string canonical_records(const opt::EvaluationLog& log) {
  // Only what the log itself accepted is sent, rebuilt from its parsed result: a torn, foreign or
  // tampered line never reaches another rank, and every rank replays the very numbers rank 0 does.
  std::string out;
  log.for_each_record([&out](const std::string& input, const SimulationResult& r) { out += opt::EvaluationLog::record_line(input, r); });
  return out;
}

SharedLog::SharedLog(const Session& session, const std::string& path, bool resume, const std::string& base_document)
    : SharedLog(session, AT_FDCWD, path, path, resume, base_document) {}

SharedLog::SharedLog(const Session& session, int dir_fd, const std::string& name, const std::string& path, bool resume,
                     const std::string& base_document) {
  std::string message;  // rank 0: 'R' and the records, or 'E' and why the log cannot be opened
  if (session.root()) {
    try {
      log_.emplace(dir_fd, name, path, resume, base_document);
      size_ = log_->size();
      message.assign(1, 'R');  // not = "R": GCC 12 warns falsely (-Wrestrict) on that assignment here
      if (session.distributed() && size_ > 0) message += canonical_records(*log_);
    } catch (const std::exception& e) {
      message = std::string("E") + e.what();
    }
  }
  session.broadcast(message);
  if (message.empty() || message[0] != 'R') throw opt::LogError(message.empty() ? "no log status from rank 0" : message.substr(1));
  if (session.root()) return;
  std::istringstream in(message.substr(1));
  std::string line;
  while (std::getline(in, line)) {
    replay_.emplace(nlohmann::json::parse(line).at("input").dump(), opt::EvaluationLog::result_of_line(line));
  }
  size_ = replay_.size();
}

std::optional<SimulationResult> SharedLog::find(const std::string& input_document) const {
  if (log_) return log_->size() > 0 ? log_->find(input_document) : std::nullopt;
  const auto it = replay_.find(input_document);
  if (it == replay_.end()) return std::nullopt;
  return it->second;
}

void SharedLog::note_reused(const std::string& key) const {
  if (log_) log_->mark_reused(key);
}

void SharedLog::append_line(const std::string& line) {
  if (!log_) throw std::logic_error("SharedLog::append_line: only rank 0 writes the log");
  log_->append_line(line);
}

}  // namespace sadfor::cluster
