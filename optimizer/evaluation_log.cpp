#include "optimizer/evaluation_log.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <optional>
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

std::string evaluation_key(const std::string& input_document) {
  std::string bytes(kModelVersion);
  bytes += '\n';
  bytes += input_document;
  return key_hex(fnv1a64(bytes));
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

namespace {

/// A regulation-margin part (docs/model.md 9.7) as its four keys name_mm, name_tooth, name_time_s,
/// name_arm: all null when the run has none.
void margin_to_json(nlohmann::json& j, const std::string& name, const std::optional<double>& mm, int tooth, double t_s,
                    const std::string& arm) {
  j[name + "_mm"] = mm ? nlohmann::json(*mm) : nlohmann::json(nullptr);
  j[name + "_tooth"] = mm ? nlohmann::json(tooth) : nlohmann::json(nullptr);
  j[name + "_time_s"] = mm ? nlohmann::json(t_s) : nlohmann::json(nullptr);
  j[name + "_arm"] = mm ? nlohmann::json(arm) : nlohmann::json(nullptr);
}

}  // namespace

nlohmann::json summary_to_json(const SimulationResult& r) {
  nlohmann::json j = {{"status", to_string(r.status)},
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
  margin_to_json(j, "engagement_margin", r.engagement_margin_mm, r.engagement_margin_tooth, r.engagement_margin_time_s,
                 r.engagement_margin_arm);
  margin_to_json(j, "double_contact_clearance", r.double_contact_clearance_mm, r.double_contact_clearance_tooth,
                 r.double_contact_clearance_time_s, r.double_contact_clearance_arm);
  return j;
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

/// The four keys of a regulation-margin part, which every record of this version carries (a record
/// without them is malformed, never read as a run without a margin): all null, or a finite value, a
/// tooth index, a time >= 0 and an arm.
void margin_from_json(const nlohmann::json& j, const std::string& name, std::optional<double>& mm, int& tooth,
                      double& t_s, std::string& arm) {
  const std::string k_mm = name + "_mm", k_tooth = name + "_tooth", k_t = name + "_time_s", k_arm = name + "_arm";
  if (j.at(k_mm).is_null()) {
    if (!j.at(k_tooth).is_null() || !j.at(k_t).is_null() || !j.at(k_arm).is_null())
      throw std::invalid_argument("malformed evaluation record: " + name + " is partly null");
    mm.reset();
    return;
  }
  mm = real_field(j, k_mm.c_str(), true);
  const nlohmann::json& jt = j.at(k_tooth);
  if (!jt.is_number_integer() || jt.get<long long>() < -2147483647LL || jt.get<long long>() > 2147483647LL)
    throw std::invalid_argument("malformed evaluation record: " + k_tooth + " is not a tooth index");
  tooth = jt.get<int>();
  t_s = real_field(j, k_t.c_str());
  arm = j.at(k_arm).get<std::string>();
  if (arm != "entrance" && arm != "exit") throw std::invalid_argument("malformed evaluation record: " + k_arm);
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
    margin_from_json(j, "engagement_margin", r.engagement_margin_mm, r.engagement_margin_tooth,
                     r.engagement_margin_time_s, r.engagement_margin_arm);
    margin_from_json(j, "double_contact_clearance", r.double_contact_clearance_mm, r.double_contact_clearance_tooth,
                     r.double_contact_clearance_time_s, r.double_contact_clearance_arm);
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

namespace {

/// A checksum over everything a record says, so a record edited by hand or by a broken tool (but
/// still parseable) is run again rather than reused.
std::string record_check(const std::string& key, const std::string& input, const std::string& result) {
  return key_hex(fnv1a64(std::string(kModelVersion) + '\n' + key + '\n' + input + '\n' + result));
}

/// True when brackets in line nest deeper than max_depth. nlohmann::json dumps and compares
/// recursively, so a deep (tampered) record must be skipped before it is parsed into a value.
bool nests_deeper_than(const std::string& line, int max_depth) {
  int depth = 0;
  bool in_string = false, escaped = false;
  for (const char c : line) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth) return true;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return false;
}

/// The whole file behind fd, read from its start.
std::string read_all(int fd, const std::string& path) {
  std::string text;
  char buf[65536];
  for (off_t at = 0;;) {
    const ssize_t n = ::pread(fd, buf, sizeof buf, at);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw LogError(path + ": cannot read the evaluation log: " + std::strerror(errno));
    if (n == 0) return text;
    text.append(buf, static_cast<std::size_t>(n));
    at += n;
  }
}

}  // namespace

EvaluationLog::EvaluationLog(const std::string& path, bool resume) : EvaluationLog(AT_FDCWD, path, path, resume) {}

EvaluationLog::EvaluationLog(int dir_fd, const std::string& name, const std::string& path, bool resume) : path_(path) {
  // No O_TRUNC here: the file is truncated only once it is known to be the log's own regular file.
  fd_ = ::openat(dir_fd, name.c_str(), O_RDWR | O_CREAT | O_APPEND | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    const int err = errno;
    throw LogError(path + ": cannot open the evaluation log: " +
                   (err == ELOOP ? std::string("it is a symbolic link; sadfor does not write through links")
                                 : std::string(std::strerror(err))));
  }
  struct stat st {};
  std::string refusal;
  if (::fstat(fd_, &st) != 0) refusal = std::strerror(errno);
  else if (!S_ISREG(st.st_mode)) refusal = "it is not a regular file";
  else if (st.st_nlink != 1) refusal = "it has other hard links; sadfor writes only a file of its own";
  if (!refusal.empty()) {
    ::close(fd_);
    fd_ = -1;
    throw LogError(path + ": cannot open the evaluation log: " + refusal);
  }
  bool needs_newline = false;
  if (resume) {
    const std::string text = read_all(fd_, path);
    needs_newline = !text.empty() && text.back() != '\n';  // the last line had no newline: torn write
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
      if (nests_deeper_than(line, 32)) continue;
      try {
        const nlohmann::json j = nlohmann::json::parse(line);
        if (j.at("version").get<std::string>() != kModelVersion) continue;
        const std::string key = j.at("key").get<std::string>();
        const std::string input = j.at("input").dump();
        const nlohmann::json& result = j.at("result");
        if (evaluation_key(input) != key || j.at("check").get<std::string>() != record_check(key, input, result.dump()))
          continue;
        finished_[key] = {input, summary_from_json(result)};
      } catch (const std::exception&) {
        // A torn or foreign line carries no finished evaluation; it is simply run again.
      }
    }
  } else if (::ftruncate(fd_, 0) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw LogError(path + ": cannot truncate the evaluation log: " + std::strerror(err));
  }
  if (needs_newline && ::write(fd_, "\n", 1) != 1) {
    ::close(fd_);
    throw LogError(path + ": cannot write the evaluation log: " + std::strerror(errno));
  }
}

EvaluationLog::~EvaluationLog() {
  if (fd_ >= 0) ::close(fd_);
}

const SimulationResult* EvaluationLog::find(const std::string& input_document) const {
  const auto it = finished_.find(evaluation_key(input_document));
  if (it == finished_.end() || it->second.input != input_document) return nullptr;
  return &it->second.result;
}

std::string EvaluationLog::record_line(const std::string& input_document, const SimulationResult& r) {
  const std::string key = evaluation_key(input_document);
  const nlohmann::json summary = summary_to_json(r);
  nlohmann::json record = {{"key", key},
                           {"version", kModelVersion},
                           {"input", nlohmann::json::parse(input_document)},
                           {"result", summary}};
  record["check"] = record_check(key, record.at("input").dump(), summary.dump());
  return record.dump() + "\n";
}

SimulationResult EvaluationLog::result_of_line(const std::string& line) {
  return summary_from_json(nlohmann::json::parse(line).at("result"));
}

void EvaluationLog::append(const std::string& input_document, const SimulationResult& r) {
  append_line(record_line(input_document, r));
}

void EvaluationLog::append_line(const std::string& line) {
  if (line.empty() || line.back() != '\n' || line.find('\n') != line.size() - 1)
    throw LogError(path_ + ": a log record must be one line ending in a newline");
  std::lock_guard<std::mutex> lock(mutex_);
  std::size_t done = 0;
  while (done < line.size()) {
    const ssize_t w = ::write(fd_, line.data() + done, line.size() - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      throw LogWriteError(path_ + ": cannot append to the evaluation log: " + std::strerror(errno));
    }
    done += static_cast<std::size_t>(w);
  }
}

}  // namespace sadfor::opt
