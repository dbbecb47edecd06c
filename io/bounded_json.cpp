#include "io/bounded_json.h"

#include <cerrno>
#include <cstring>
#include <vector>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "io/config_json.h"

namespace sadfor::app {

using nlohmann::json;

namespace {

/// A key as it appears inside a message: at most 40 bytes, so a huge key cannot flood the line.
std::string short_text(const std::string& s) {
  constexpr std::size_t kMax = 40;
  return s.size() <= kMax ? s : s.substr(0, kMax) + "...";
}

/// Builds the document from parser events, keeping the path to the current value for messages.
/// Containers are reached through a stack of pointers: a child is pushed only while it is being
/// filled, so a later push_back into its parent (which may move the parent's elements) never
/// leaves a dangling pointer on the stack.
class Builder : public nlohmann::json_sax<json> {
 public:
  Builder(const JsonLimits& limits, const std::atomic<bool>* cancel) : limits_(limits), cancel_(cancel) {}

  bool null() override { return add(json(nullptr)); }
  bool boolean(bool v) override { return add(json(v)); }
  bool number_integer(number_integer_t v) override { return add(json(v)); }
  bool number_unsigned(number_unsigned_t v) override { return add(json(v)); }
  bool number_float(number_float_t v, const string_t&) override { return add(json(v)); }
  bool string(string_t& v) override {
    if (v.size() > limits_.max_string_bytes)
      return limit("(a string of " + std::to_string(v.size()) + " bytes)",
                   "strings are limited to " + std::to_string(limits_.max_string_bytes) + " bytes");
    return add(json(std::move(v)));
  }
  bool binary(binary_t&) override { return limit("(binary)", "binary values are not JSON text"); }

  bool start_object(std::size_t) override { return open(json::object()); }
  bool start_array(std::size_t) override { return open(json::array()); }
  bool end_object() override { return close(); }
  bool end_array() override { return close(); }

  bool key(string_t& k) override {
    json& object = *stack_.back();
    frames_.back().key = k;
    frames_.back().has_key = true;
    if (k.size() > limits_.max_key_bytes)
      return limit("(a key of " + std::to_string(k.size()) + " bytes)",
                   "keys are limited to " + std::to_string(limits_.max_key_bytes) + " bytes");
    if (object.contains(k))
      return limit(value_text(json(k)),
                   "duplicate key (a key may appear only once in an object)");
    return true;
  }

  bool parse_error(std::size_t position, const std::string&, const nlohmann::detail::exception& ex) override {
    result_.byte = position;
    if (ex.id == 406) {  // out_of_range: a number beyond the range of a double (1e999)
      std::string number = ex.what();
      if (const auto open_q = number.find('\''), close_q = number.rfind('\'');
          open_q != std::string::npos && close_q > open_q)
        number = number.substr(open_q + 1, close_q - open_q - 1);
      result_.outcome = JsonOutcome::Limit;
      result_.path = path();
      result_.detail = "value " + short_text(number) + ": must be a finite number (outside the range of a double)";
      return false;
    }
    // Drop nlohmann's "[json.exception.parse_error.101] " prefix.
    std::string detail = ex.what();
    if (const auto pos = detail.find("] "); pos != std::string::npos) detail = detail.substr(pos + 2);
    result_.outcome = JsonOutcome::Syntax;
    result_.detail = detail;
    return false;
  }

  JsonParse take() {
    if (result_.outcome == JsonOutcome::Ok) result_.value = std::move(root_);
    return std::move(result_);
  }
  void set_byte(std::size_t b) { result_.byte = b; }

 private:
  struct Frame {
    bool array = false;
    std::size_t index = 0;
    bool has_key = false;
    std::string key;
  };

  std::string path() const {
    std::string p;
    for (const Frame& f : frames_) {
      if (f.array) {
        p += "[" + std::to_string(f.index) + "]";
      } else if (f.has_key) {
        p += (p.empty() ? "" : ".") + short_text(f.key);
      }
    }
    // A path through dozens of nested arrays says no more than its start.
    constexpr std::size_t kMax = 120;
    return p.size() <= kMax ? p : p.substr(0, kMax) + "...";
  }

  bool limit(const std::string& value, const std::string& rule) {
    result_.outcome = JsonOutcome::Limit;
    result_.path = path();
    result_.detail = "value " + value + ": " + rule;
    return false;
  }

  /// Places v at the current position; returns the placed value.
  json* place(json&& v) {
    if (stack_.empty()) {
      root_ = std::move(v);
      return &root_;
    }
    json& parent = *stack_.back();
    Frame& f = frames_.back();
    if (f.array) {
      parent.push_back(std::move(v));
      return &parent.back();
    }
    return &(parent[f.key] = std::move(v));
  }

  /// False, the parse stopped as Interrupted, when the cancel flag is set (read every 1024 events).
  bool go_on() {
    if (cancel_ == nullptr || (++events_ & 1023u) != 0 || !cancel_->load(std::memory_order_relaxed)) return true;
    result_.outcome = JsonOutcome::Interrupted;
    return false;
  }

  bool add(json&& v) {
    if (!go_on()) return false;
    place(std::move(v));
    if (!frames_.empty()) {
      if (frames_.back().array) ++frames_.back().index;
      else frames_.back().has_key = false;
    }
    return true;
  }

  bool open(json&& container) {
    if (!go_on()) return false;
    if (stack_.size() >= limits_.max_depth)
      return limit("(nested deeper than " + std::to_string(limits_.max_depth) + " levels)",
                   "arrays and objects may nest at most " + std::to_string(limits_.max_depth) + " levels deep");
    const bool array = container.is_array();
    json* placed = place(std::move(container));
    stack_.push_back(placed);
    frames_.push_back({array, 0, false, {}});
    return true;
  }

  bool close() {
    stack_.pop_back();
    frames_.pop_back();
    if (!frames_.empty()) {
      if (frames_.back().array) ++frames_.back().index;
      else frames_.back().has_key = false;
    }
    return true;
  }

  const JsonLimits& limits_;
  const std::atomic<bool>* cancel_;
  std::size_t events_ = 0;
  json root_;
  std::vector<json*> stack_;
  std::vector<Frame> frames_;
  JsonParse result_;
};

[[noreturn]] void fail_parse(const JsonParse& p, const std::string& where) {
  if (p.outcome == JsonOutcome::Interrupted) throw PlanningInterrupted();
  if (p.outcome == JsonOutcome::Syntax)
    throw InputError(where + ": malformed JSON at byte " + std::to_string(p.byte) + ": " + p.detail);
  throw InputError(where + (p.path.empty() ? "" : ": " + p.path) + ": " + p.detail);
}

}  // namespace

JsonParse parse_bounded_json(std::string_view text, const JsonLimits& limits, const std::atomic<bool>* cancel) {
  if (text.size() > limits.max_bytes) {
    JsonParse p;
    p.outcome = JsonOutcome::Limit;
    p.detail = "value (" + std::to_string(text.size()) + " bytes): a JSON document is limited to " +
               std::to_string(limits.max_bytes) + " bytes";
    return p;
  }
  // nlohmann's lexer takes a NUL byte for the end of the input, so a document followed by a NUL
  // and anything at all would parse; JSON text holds no raw NUL (RFC 8259: "\u0000" in a string).
  if (const std::size_t nul = text.find('\0'); nul != std::string_view::npos) {
    JsonParse p;
    p.outcome = JsonOutcome::Syntax;
    p.byte = nul + 1;
    p.detail = "a NUL byte: JSON text holds none";
    return p;
  }
  Builder b(limits, cancel);
  json::sax_parse(text.begin(), text.end(), &b, nlohmann::detail::input_format_t::json, true);
  return b.take();
}

json parse_document(std::string_view text, const std::string& where, const JsonLimits& limits, const std::atomic<bool>* cancel) {
  JsonParse p = parse_bounded_json(text, limits, cancel);
  if (p.outcome != JsonOutcome::Ok) fail_parse(p, where);
  return std::move(p.value);
}

json read_document_file(const std::string& path, const JsonLimits& limits, const std::atomic<bool>* cancel) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    const int err = errno;
    throw InputError(path + ": value (input file): " + (err == ENOENT ? std::string("does not exist") : "cannot be opened (" + std::string(std::strerror(err)) + ")"));
  }
  struct stat st {};
  std::string text;
  std::string problem;
  if (::fstat(fd, &st) != 0) {
    problem = std::string("cannot be read (") + std::strerror(errno) + ")";
  } else if (!S_ISREG(st.st_mode)) {
    problem = "is not a regular file";
  } else if (static_cast<std::uintmax_t>(st.st_size) > limits.max_bytes) {
    problem = "is " + std::to_string(st.st_size) + " bytes; an input document is limited to " + std::to_string(limits.max_bytes) + " bytes";
  } else {
    // Read at most one byte beyond the limit, in case the file grows while it is read.
    char buf[65536];
    for (;;) {
      const ssize_t n = ::read(fd, buf, sizeof buf);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) {
        problem = std::string("cannot be read (") + std::strerror(errno) + ")";
        break;
      }
      if (n == 0) break;
      text.append(buf, static_cast<std::size_t>(n));
      if (text.size() > limits.max_bytes) {
        problem = "is larger than " + std::to_string(limits.max_bytes) + " bytes, the limit of an input document";
        break;
      }
    }
    if (problem.empty() && text.empty()) problem = "is empty (a JSON document is expected)";
  }
  ::close(fd);
  if (!problem.empty()) throw InputError(path + ": value (input file): " + problem);
  return parse_document(text, path, limits, cancel);
}

}  // namespace sadfor::app
