#include "optimizer/evaluation_log.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace sadfor::opt {

std::uint64_t fnv1a64(std::string_view bytes) {
  std::uint64_t h = 14695981039346656037ull;  // FNV-1a 64-bit offset basis
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;  // FNV-1a 64-bit prime
  }
  return h;
}

std::string key_hex(std::uint64_t h) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string s(16, '0');
  for (int i = 15; i >= 0; --i, h >>= 4) s[static_cast<std::size_t>(i)] = kDigits[h & 0xf];
  return s;
}

bool parse_status(const std::string& s, RunStatus& out) {
  for (RunStatus st : {RunStatus::Armed, RunStatus::Stalled, RunStatus::ToothSkip, RunStatus::Jam, RunStatus::EventLimit,
                       RunStatus::TimeLimit}) {
    if (s == to_string(st)) {
      out = st;
      return true;
    }
  }
  return false;
}

nlohmann::json summary_to_json(const SimulationResult& r) {
  return {{"status", to_string(r.status)},
          {"message", r.message},
          {"arming_time_s", r.arming_time_s},
          {"revolutions_to_arm", r.revolutions_to_arm},
          {"safety_distance_m", r.safety_distance_m},
          {"safety_distance_calibers", r.safety_distance_calibers},
          {"cycles", r.cycles},
          {"impacts", r.impacts},
          {"tooth_skips", r.tooth_skips},
          {"events", r.events},
          {"steps", r.steps},
          {"max_F12_N", r.max_F12_N},
          {"max_F23_N", r.max_F23_N},
          {"max_Pn_N", r.max_Pn_N},
          {"final_phi_cum_deg", r.final_phi_cum_deg},
          {"energy",
           {{"drive_work_J", r.energy.drive_work_J},
            {"kinetic_J", r.energy.kinetic_J},
            {"friction_loss_J", r.energy.friction_loss_J},
            {"impact_loss_J", r.energy.impact_loss_J},
            {"balance_rel_error", r.energy.balance_rel_error}}}};
}

SimulationResult summary_from_json(const nlohmann::json& j) {
  try {
    SimulationResult r;
    if (!parse_status(j.at("status").get<std::string>(), r.status)) throw std::invalid_argument("unknown status");
    r.message = j.at("message").get<std::string>();
    r.arming_time_s = j.at("arming_time_s").get<double>();
    r.revolutions_to_arm = j.at("revolutions_to_arm").get<double>();
    r.safety_distance_m = j.at("safety_distance_m").get<double>();
    r.safety_distance_calibers = j.at("safety_distance_calibers").get<double>();
    r.cycles = j.at("cycles").get<int>();
    r.impacts = j.at("impacts").get<int>();
    r.tooth_skips = j.at("tooth_skips").get<int>();
    r.events = j.at("events").get<int>();
    r.steps = j.at("steps").get<int>();
    r.max_F12_N = j.at("max_F12_N").get<double>();
    r.max_F23_N = j.at("max_F23_N").get<double>();
    r.max_Pn_N = j.at("max_Pn_N").get<double>();
    r.final_phi_cum_deg = j.at("final_phi_cum_deg").get<double>();
    const nlohmann::json& e = j.at("energy");
    r.energy.drive_work_J = e.at("drive_work_J").get<double>();
    r.energy.kinetic_J = e.at("kinetic_J").get<double>();
    r.energy.friction_loss_J = e.at("friction_loss_J").get<double>();
    r.energy.impact_loss_J = e.at("impact_loss_J").get<double>();
    r.energy.balance_rel_error = e.at("balance_rel_error").get<double>();
    return r;
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("malformed evaluation record: ") + e.what());
  }
}

EvaluationLog::EvaluationLog(const std::string& path, bool resume) : path_(path) {
  bool needs_newline = false;
  if (resume) {
    std::ifstream in(path, std::ios::binary);
    std::string line;
    while (std::getline(in, line)) {
      if (in.eof()) needs_newline = !line.empty();  // the last line had no newline: torn write
      try {
        const nlohmann::json j = nlohmann::json::parse(line);
        finished_[j.at("key").get<std::string>()] = summary_from_json(j.at("result"));
      } catch (const std::exception&) {
        // A torn or foreign line carries no finished evaluation; it is simply run again.
      }
    }
  }
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | (resume ? 0 : O_TRUNC) | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::runtime_error(path + ": cannot open the evaluation log: " + std::strerror(errno));
  if (needs_newline && ::write(fd_, "\n", 1) != 1) {
    ::close(fd_);
    throw std::runtime_error(path + ": cannot write the evaluation log: " + std::strerror(errno));
  }
}

EvaluationLog::~EvaluationLog() {
  if (fd_ >= 0) ::close(fd_);
}

void EvaluationLog::append(const std::string& key, const SimulationResult& r) {
  const std::string line = nlohmann::json{{"key", key}, {"result", summary_to_json(r)}}.dump() + "\n";
  std::lock_guard<std::mutex> lock(mutex_);
  std::size_t done = 0;
  while (done < line.size()) {
    const ssize_t w = ::write(fd_, line.data() + done, line.size() - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(path_ + ": cannot append to the evaluation log: " + std::strerror(errno));
    }
    done += static_cast<std::size_t>(w);
  }
}

}  // namespace sadfor::opt
