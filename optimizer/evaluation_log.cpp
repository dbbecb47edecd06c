#include "optimizer/evaluation_log.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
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
  for (RunStatus st : kAllRunStatuses) {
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
          {"first_skip_time_s", r.first_skip_time_s},
          {"first_skip_cycle", r.first_skip_cycle},
          {"end_face_impacts", r.end_face_impacts},
          {"max_penetration_mm", r.max_penetration_mm},
          {"penetration_tol_mm", r.penetration_tol_mm},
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

namespace {

/// A count: an integer within int's range (a float or huge value is a corrupted record).
int count_field(const nlohmann::json& j, const char* key) {
  const nlohmann::json& v = j.at(key);
  if (!v.is_number_integer() || v.get<long long>() < 0 || v.get<long long>() > 2147483647LL)
    throw std::invalid_argument(std::string("malformed evaluation record: ") + key + " is not a count");
  return v.get<int>();
}

/// A finite number, non-negative unless `signed_ok`.
double real_field(const nlohmann::json& j, const char* key, bool signed_ok = false) {
  const nlohmann::json& v = j.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>()) || (!signed_ok && v.get<double>() < 0))
    throw std::invalid_argument(std::string("malformed evaluation record: ") + key + " is not a valid number");
  return v.get<double>();
}

}  // namespace

SimulationResult summary_from_json(const nlohmann::json& j) {
  try {
    SimulationResult r;
    if (!parse_status(j.at("status").get<std::string>(), r.status)) throw std::invalid_argument("unknown status");
    r.message = j.at("message").get<std::string>();
    r.arming_time_s = real_field(j, "arming_time_s");
    r.revolutions_to_arm = real_field(j, "revolutions_to_arm");
    r.safety_distance_m = real_field(j, "safety_distance_m");
    r.safety_distance_calibers = real_field(j, "safety_distance_calibers");
    r.cycles = count_field(j, "cycles");
    r.impacts = count_field(j, "impacts");
    r.tooth_skips = count_field(j, "tooth_skips");
    r.first_skip_time_s = real_field(j, "first_skip_time_s", true);
    r.first_skip_cycle = j.at("first_skip_cycle").is_number_integer() ? j.at("first_skip_cycle").get<int>() : -2;
    if (r.first_skip_cycle < -1) throw std::invalid_argument("malformed evaluation record: first_skip_cycle");
    r.end_face_impacts = count_field(j, "end_face_impacts");
    r.max_penetration_mm = real_field(j, "max_penetration_mm");
    r.penetration_tol_mm = real_field(j, "penetration_tol_mm");
    r.events = count_field(j, "events");
    r.steps = count_field(j, "steps");
    r.max_F12_N = real_field(j, "max_F12_N");
    r.max_F23_N = real_field(j, "max_F23_N");
    r.max_Pn_N = real_field(j, "max_Pn_N");
    r.final_phi_cum_deg = real_field(j, "final_phi_cum_deg", true);
    const nlohmann::json& e = j.at("energy");
    r.energy.drive_work_J = real_field(e, "drive_work_J", true);
    r.energy.kinetic_J = real_field(e, "kinetic_J", true);
    r.energy.friction_loss_J = real_field(e, "friction_loss_J", true);
    r.energy.impact_loss_J = real_field(e, "impact_loss_J", true);
    r.energy.balance_rel_error = real_field(e, "balance_rel_error", true);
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
  if (fd_ < 0) throw LogError(path + ": cannot open the evaluation log: " + std::strerror(errno));
  if (needs_newline && ::write(fd_, "\n", 1) != 1) {
    ::close(fd_);
    throw LogError(path + ": cannot write the evaluation log: " + std::strerror(errno));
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
      throw LogError(path_ + ": cannot append to the evaluation log: " + std::strerror(errno));
    }
    done += static_cast<std::size_t>(w);
  }
}

}  // namespace sadfor::opt
