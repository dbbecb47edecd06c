#include "io/key_path.h"

#include "io/doc_rules.h"

namespace sadfor::app {

namespace {

/// The part of key that starts at start and ends before the next dot (or at the end).
std::string part_at(const std::string& key, std::size_t start, std::size_t dot) {
  return key.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
}

}  // namespace

const nlohmann::json* find_key_path(const nlohmann::json& doc, const std::string& key) {
  const nlohmann::json* node = &doc;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = key.find('.', start);
    const std::string part = part_at(key, start, dot);
    if (part.empty() || !node->is_object()) return nullptr;
    const auto it = node->find(part);
    if (it == node->end()) return nullptr;
    node = &*it;
    if (dot == std::string::npos) return node;
    start = dot + 1;
  }
}

void set_key_path(nlohmann::json& doc, const std::string& key, const nlohmann::json& value, const std::string& where) {
  nlohmann::json* node = &doc;
  std::size_t start = 0;
  while (true) {
    const std::size_t dot = key.find('.', start);
    const std::string part = part_at(key, start, dot);
    if (part.empty()) reject(where, key, "a dotted key with non-empty parts");
    if (!node->is_object() && !node->is_null())
      reject(where, key, "runs through " + key.substr(0, start - 1) + ", which is not an object");
    if (dot == std::string::npos) {
      (*node)[part] = value;
      return;
    }
    node = &(*node)[part];
    start = dot + 1;
  }
}

}  // namespace sadfor::app
