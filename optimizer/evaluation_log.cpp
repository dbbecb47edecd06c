#include "optimizer/evaluation_log.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <algorithm>
#include <optional>
#include <random>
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
/// still parseable) is run again rather than reused. Corruption only: it is no defence against a
/// forger, who can recompute it (the audit is).
std::string record_check(const std::string& key, const std::string& input, const std::string& result) {
  return key_hex(fnv1a64(std::string(kModelVersion) + '\n' + key + '\n' + input + '\n' + result));
}

/// The checksum of a log-4 record (the patch in place of the input) and of the header.
std::string patch_check(const std::string& key, const std::string& patch, const std::string& result) {
  return key_hex(fnv1a64(std::string(kLogFormat) + '\n' + std::string(kModelVersion) + '\n' + key + '\n' + patch + '\n' + result));
}
std::string header_check(const std::string& base) { return key_hex(fnv1a64(std::string(kLogFormat) + '\n' + base)); }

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

/// The key as a number: 16 lower-case hex digits, or nothing.
std::optional<std::uint64_t> parse_key(const std::string& k) {
  if (k.size() != 16) return std::nullopt;
  std::uint64_t v = 0;
  for (const char c : k) {
    const int d = c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
    if (d < 0) return std::nullopt;
    v = (v << 4) | static_cast<std::uint64_t>(d);
  }
  return v;
}

std::uint64_t key_of(const std::string& input_document) {
  std::string bytes(kModelVersion);
  bytes += '\n';
  bytes += input_document;
  return fnv1a64(bytes);
}

/// A JSON Pointer token (RFC 6901): '~' as "~0", '/' as "~1".
std::string pointer_token(const std::string& k) {
  std::string out;
  for (const char c : k) {
    if (c == '~') out.append("~0");
    else if (c == '/') out.append("~1");
    else out.push_back(c);
  }
  return out;
}

/// The RFC 6902 patch that turns base into target, objects compared key by key and every other
/// value by its compact text (json's own diff takes 1 for 1.0 and 0.0 for -0.0, which would not
/// restore the input byte for byte).
void exact_diff(const nlohmann::json& base, const nlohmann::json& target, const std::string& path, nlohmann::json& ops) {
  if (base.is_object() && target.is_object()) {
    for (const auto& [k, v] : target.items()) {
      const std::string p = path + "/" + pointer_token(k);
      if (!base.contains(k)) ops.push_back({{"op", "add"}, {"path", p}, {"value", v}});
      else exact_diff(base.at(k), v, p, ops);
    }
    for (const auto& [k, v] : base.items())
      if (!target.contains(k)) ops.push_back({{"op", "remove"}, {"path", path + "/" + pointer_token(k)}});
    return;
  }
  if (base.dump() != target.dump()) ops.push_back({{"op", "replace"}, {"path", path}, {"value", target}});
}

/// The first field in which two result summaries differ, as "F is X in the log, Y when re-run".
std::string first_difference(const nlohmann::json& logged, const nlohmann::json& again) {
  for (const auto& [k, v] : again.items()) {
    const std::string a = logged.contains(k) ? logged.at(k).dump() : std::string("absent");
    if (a != v.dump()) return k + " is " + a + " in the log, " + v.dump() + " when re-run";
  }
  return "the result has fields the re-run does not";
}

}  // namespace

EvaluationLog::EvaluationLog(const std::string& path, bool resume, const std::string& base_document)
    : EvaluationLog(AT_FDCWD, path, path, resume, base_document) {}

EvaluationLog::EvaluationLog(int dir_fd, const std::string& name, const std::string& path, bool resume,
                             const std::string& base_document)
    : path_(path) {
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
    try {
      needs_newline = read_existing();
    } catch (...) {
      ::close(fd_);
      fd_ = -1;
      throw;
    }
  } else if (::ftruncate(fd_, 0) != 0) {
    const int err = errno;
    ::close(fd_);
    fd_ = -1;
    throw LogError(path + ": cannot truncate the evaluation log: " + std::strerror(err));
  } else {
    patched_ = header_due_ = true;
  }
  use_ = std::vector<std::atomic<unsigned char>>(index_.size());
  if (needs_newline && ::write(fd_, "\n", 1) != 1) {
    ::close(fd_);
    throw LogError(path + ": cannot write the evaluation log: " + std::strerror(errno));
  }
  if (header_due_) {
    try {
      base_ = nlohmann::json::parse(base_document);
    } catch (const nlohmann::json::exception&) {
      ::close(fd_);
      fd_ = -1;
      throw LogError(path + ": the base document of the evaluation log is not JSON");
    }
  }
}

/// Streams the file from its start in chunks, one line at a time (at most kMaxLogLineBytes held),
/// indexing each valid record; an empty file becomes a new log of kLogFormat. Returns true when the
/// last line has no newline (a torn write).
bool EvaluationLog::read_existing() {
  std::vector<char> buf(std::size_t{1} << 16);
  std::string line;
  bool overlong = false, any = false;
  std::uint64_t at = 0, line_start = 0;
  std::uint32_t number = 0;
  patched_ = false;  // until a header says otherwise: a log-3 file is continued as such
  for (;;) {
    const ssize_t n = ::pread(fd_, buf.data(), buf.size(), static_cast<off_t>(at));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw LogError(path_ + ": cannot read the evaluation log: " + std::strerror(errno));
    if (n == 0) break;
    any = true;
    for (std::size_t i = 0; i < static_cast<std::size_t>(n);) {
      const char* begin = buf.data() + i;
      const void* nl = std::memchr(begin, '\n', static_cast<std::size_t>(n) - i);
      const std::size_t len = nl ? static_cast<std::size_t>(static_cast<const char*>(nl) - begin) : static_cast<std::size_t>(n) - i;
      if (!overlong && line.size() + len <= kMaxLogLineBytes) line.append(begin, len);
      else {
        overlong = true;
        line.clear();
      }
      i += len;
      if (nl == nullptr) break;
      ++i;
      if (!overlong) index_line(line, line_start, number);
      line.clear();
      overlong = false;
      line_start = at + i;
      ++number;
    }
    at += static_cast<std::uint64_t>(n);
  }
  const bool torn = at > line_start;
  if (torn && !overlong) index_line(line, line_start, number);
  if (!any) patched_ = header_due_ = true;
  // One entry per key, the last valid record of it (a stable sort keeps file order among equals).
  std::stable_sort(index_.begin(), index_.end(), [](const Entry& a, const Entry& b) { return a.key < b.key; });
  std::size_t kept = 0;
  for (std::size_t i = 0; i < index_.size(); ++i) {
    if (i + 1 < index_.size() && index_[i + 1].key == index_[i].key) continue;
    index_[kept++] = index_[i];
  }
  index_.resize(kept);
  index_.shrink_to_fit();
  return torn;
}

/// Indexes one line: the header (line 0), a log-4 record (a patch) or a log-3 record (the whole
/// input). Anything that does not parse or check is left out.
void EvaluationLog::index_line(const std::string& line, std::uint64_t offset, std::uint32_t number) {
  if (line.size() > 0xffffffffu || nests_deeper_than(line, 32)) return;
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(line);
  } catch (const nlohmann::json::exception&) {
    return;  // a torn or foreign line carries no finished evaluation; it is simply run again
  }
  if (number == 0 && j.is_object() && j.contains("format")) {
    const nlohmann::json& f = j.at("format");
    if (!f.is_string() || f.get<std::string>() != kLogFormat)
      throw LogError(path_ + ": the evaluation log is of format " + f.dump() + ", which this build does not read; pass --restart to discard it");
    try {
      const std::string base = j.at("base").dump();
      if (j.at("check").get<std::string>() != header_check(base)) throw std::invalid_argument("check");
      base_ = j.at("base");
    } catch (const std::exception&) {
      throw LogError(path_ + ": the header of the evaluation log is damaged; pass --restart to discard the log");
    }
    patched_ = true;
    return;
  }
  try {
    const std::string key = j.at("key").get<std::string>();
    const std::optional<std::uint64_t> k = parse_key(key);
    const nlohmann::json& result = j.at("result");
    if (!k) return;
    if (j.contains("patch")) {
      if (!patched_ || j.at("check").get<std::string>() != patch_check(key, j.at("patch").dump(), result.dump())) return;
    } else {
      if (j.at("version").get<std::string>() != kModelVersion) return;
      const std::string input = j.at("input").dump();
      if (evaluation_key(input) != key || j.at("check").get<std::string>() != record_check(key, input, result.dump())) return;
    }
    (void)summary_from_json(result);
    index_.push_back({*k, offset, static_cast<std::uint32_t>(line.size()), number});
  } catch (const std::exception&) {
    // A malformed record carries no finished evaluation; it is simply run again.
  }
}

EvaluationLog::~EvaluationLog() {
  if (fd_ >= 0) ::close(fd_);
}

std::optional<EvaluationLog::Stored> EvaluationLog::read_record(const Entry& e) const {
  std::string line(e.length, '\0');
  std::size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::pread(fd_, line.data() + done, line.size() - done, static_cast<off_t>(e.offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return std::nullopt;  // the file changed under the run: run it again
    done += static_cast<std::size_t>(n);
  }
  try {
    nlohmann::json j = nlohmann::json::parse(line);
    Stored s;
    s.input = j.contains("patch") ? base_.patch(j.at("patch")).dump() : j.at("input").dump();
    s.result = std::move(j.at("result"));
    return s;
  } catch (const nlohmann::json::exception&) {
    return std::nullopt;
  }
}

namespace {

// The states of a record in EvaluationLog::use_.
constexpr unsigned char kUnused = 0, kReused = 1, kConsidered = 2;

}  // namespace

const EvaluationLog::Entry* EvaluationLog::entry_of(std::uint64_t key) const {
  const auto it = std::lower_bound(index_.begin(), index_.end(), key, [](const Entry& e, std::uint64_t k) { return e.key < k; });
  return it == index_.end() || it->key != key ? nullptr : &*it;
}

void EvaluationLog::mark(const Entry& e) const {
  unsigned char expected = kUnused;
  use_[static_cast<std::size_t>(&e - index_.data())].compare_exchange_strong(expected, kReused, std::memory_order_relaxed);
}

std::optional<SimulationResult> EvaluationLog::find(const std::string& input_document) const {
  const Entry* e = entry_of(key_of(input_document));
  if (e == nullptr) return std::nullopt;
  const std::optional<Stored> s = read_record(*e);
  if (!s || s->input != input_document) return std::nullopt;
  try {
    SimulationResult r = summary_from_json(s->result);
    mark(*e);
    return r;
  } catch (const std::invalid_argument&) {
    return std::nullopt;
  }
}

bool EvaluationLog::mark_reused(const std::string& key) const {
  const std::optional<std::uint64_t> k = parse_key(key);
  const Entry* e = k ? entry_of(*k) : nullptr;
  if (e == nullptr) return false;
  mark(*e);
  return true;
}

void EvaluationLog::for_each_record(const std::function<void(const std::string&, const SimulationResult&)>& visit) const {
  std::vector<const Entry*> order;
  order.reserve(index_.size());
  for (const Entry& e : index_) order.push_back(&e);
  std::sort(order.begin(), order.end(), [](const Entry* a, const Entry* b) { return a->offset < b->offset; });
  for (const Entry* e : order) {
    const std::optional<Stored> s = read_record(*e);
    // A record whose input is not the one its key names is never found here; sent to another rank,
    // it would be reused there under a key that marks no record for the audit.
    if (s && key_of(s->input) == e->key) visit(s->input, summary_from_json(s->result));
  }
}

AuditReport EvaluationLog::audit(const Rerun& rerun, const AuditOptions& options) {
  AuditReport& total = audit_total_;
  total.enabled = options.enabled;
  if (audit_rounds_ == 0) total.seed = options.seed;
  total.records = index_.size();
  // This round's pool: the records reused since the last round, in key order.
  std::vector<const Entry*> pool;
  for (std::size_t i = 0; i < index_.size(); ++i) {
    unsigned char expected = kReused;
    if (use_[i].compare_exchange_strong(expected, kConsidered, std::memory_order_relaxed)) pool.push_back(&index_[i]);
  }
  total.reused += pool.size();
  if (!options.enabled || pool.empty()) return total;
  const std::size_t n = pool.size();
  const std::size_t sample = std::min(n, std::max<std::size_t>(8, (n + 99) / 100));
  total.sample += sample;
  // Selection sampling (Knuth's Algorithm S) on the raw outputs of mt19937_64, which the standard
  // fixes: the seed and the round alone choose the sample, on any platform.
  std::mt19937_64 rng(total.seed ^ (0x9e3779b97f4a7c15ull * audit_rounds_++));
  std::vector<const Entry*> chosen;
  for (std::size_t i = 0; i < n && chosen.size() < sample; ++i) {
    const double u = static_cast<double>(rng() >> 11) * 0x1.0p-53;
    if (u * static_cast<double>(n - i) < static_cast<double>(sample - chosen.size())) chosen.push_back(pool[i]);
  }
  std::sort(chosen.begin(), chosen.end(), [](const Entry* a, const Entry* b) { return a->offset < b->offset; });
  std::vector<std::string> verdict(chosen.size());
  std::vector<char> done(chosen.size(), 0);
  for_each_index(chosen.size(), options.evaluator, [&](std::size_t j) {
    const std::optional<Stored> s = read_record(*chosen[j]);
    if (!s) {
      verdict[j] = "it cannot be read again";
    } else {
      try {
        const nlohmann::json again = summary_to_json(rerun(s->input));
        if (again.dump() != s->result.dump()) verdict[j] = first_difference(s->result, again);
      } catch (const std::exception& e) {
        verdict[j] = std::string("its input cannot be re-run: ") + e.what();
      }
    }
    done[j] = 1;
  });
  for (std::size_t j = 0; j < chosen.size(); ++j) {
    if (!done[j]) continue;
    if (!verdict[j].empty())
      throw LogError(path_ + ": the record on line " + std::to_string(chosen[j]->line + 1) + " (key " + key_hex(chosen[j]->key) +
                     ") does not reproduce: " + verdict[j] + "; the log was altered or written by another build, pass --restart to discard it");
    ++total.audited;
  }
  return total;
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

/// A record made by record_line as this log stores it: unchanged in a log-3 file, else with the
/// input replaced by its patch against the base.
std::string EvaluationLog::disk_line(const std::string& record) const {
  if (!patched_) return record;
  try {
    const nlohmann::json j = nlohmann::json::parse(record);
    const std::string key = j.at("key").get<std::string>();
    nlohmann::json patch = nlohmann::json::array();
    exact_diff(base_, j.at("input"), "", patch);
    // The patch must give back the very input (key and reuse rest on its bytes); else the whole
    // input is kept, as a log-3 record, which a log of either format reads.
    if (base_.patch(patch).dump() != j.at("input").dump()) return record;
    const nlohmann::json& result = j.at("result");
    nlohmann::json out = {{"key", key}, {"patch", patch}, {"result", result}};
    out["check"] = patch_check(key, patch.dump(), result.dump());
    return out.dump() + "\n";
  } catch (const nlohmann::json::exception&) {
    throw LogError(path_ + ": a log record must be a record made by record_line");
  }
}

void EvaluationLog::append_line(const std::string& line) {
  if (line.empty() || line.back() != '\n' || line.find('\n') != line.size() - 1)
    throw LogError(path_ + ": a log record must be one line ending in a newline");
  std::string bytes = disk_line(line);
  std::lock_guard<std::mutex> lock(mutex_);
  if (header_due_) {
    const std::string base = base_.dump();
    bytes = nlohmann::json{{"format", kLogFormat}, {"base", base_}, {"check", header_check(base)}}.dump() + "\n" + bytes;
  }
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t w = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      throw LogWriteError(path_ + ": cannot append to the evaluation log: " + std::strerror(errno));
    }
    done += static_cast<std::size_t>(w);
  }
  header_due_ = false;
}

}  // namespace sadfor::opt
