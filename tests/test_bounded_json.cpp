// Tests of io/bounded_json: the limits are enforced while parsing (depth, size, key and string
// length, duplicate keys, doubles out of range) with the key path of the offending value, a
// document far larger than any study parses in work proportional to its size, and files that are
// empty, too large or not regular are refused before they are read.
#include <catch2/catch.hpp>

#include <atomic>
#include <string>

#include <sys/stat.h>

#include "io/bounded_json.h"
#include "io/config_json.h"
#include "tests/cli_support.h"

using namespace sadfor::app;
using namespace sadfor_test;

namespace {

std::string nested(std::size_t depth) { return std::string(depth, '[') + std::string(depth, ']'); }

}  // namespace

TEST_CASE("bounded json: ordinary documents parse as nlohmann would parse them") {
  const std::string text = R"({"a": [1, 2.5, "x", true, null, {"b": {}}], "c": -3, "d": 18446744073709551615})";
  const JsonParse p = parse_bounded_json(text);
  REQUIRE(p.outcome == JsonOutcome::Ok);
  CHECK(p.value == nlohmann::json::parse(text));
  CHECK(parse_bounded_json("4.25").value == 4.25);
}

TEST_CASE("bounded json: a NUL byte is refused wherever it stands, never taken for the end") {
  const std::string doc = R"({"a": 1})";
  for (const std::string& text : {doc + std::string(1, '\0') + " garbage {{{", std::string(1, '\0') + doc,
                                  std::string(R"({"a": "x)") + std::string(1, '\0') + R"("})"}) {
    const JsonParse p = parse_bounded_json(text);
    CHECK(p.outcome == JsonOutcome::Syntax);
    CHECK(p.byte == text.find('\0') + 1);
    CHECK(p.detail.find("NUL") != std::string::npos);
  }
  CHECK_THROWS_WITH(parse_document(doc + std::string(1, '\0'), "f.json"), "f.json: malformed JSON at byte 9: a NUL byte: JSON text holds none");
  CHECK(parse_bounded_json(R"({"a": "x\u0000y"})").outcome == JsonOutcome::Ok);  // an escaped NUL is a character
}

TEST_CASE("bounded json: nesting is limited, with the path of the value that goes too deep") {
  CHECK(parse_bounded_json(nested(64)).outcome == JsonOutcome::Ok);
  const JsonParse deep = parse_bounded_json(nested(65));
  CHECK(deep.outcome == JsonOutcome::Limit);
  const JsonParse huge = parse_bounded_json(R"({"design": {"b_mm": )" + std::string(100000, '[') + "}}");
  REQUIRE(huge.outcome == JsonOutcome::Limit);
  CHECK(huge.path.rfind("design.b_mm[0][0]", 0) == 0);
  CHECK(huge.path.size() < 200);
  CHECK(huge.detail.find("64 levels") != std::string::npos);
}

TEST_CASE("bounded json: duplicate keys are rejected, not resolved to the last one") {
  const JsonParse p = parse_bounded_json(R"({"design": {"b_mm": 4.2, "b_mm": 4.3}})");
  REQUIRE(p.outcome == JsonOutcome::Limit);
  CHECK(p.path == "design.b_mm");
  CHECK(p.detail.find("duplicate key") != std::string::npos);
  CHECK(parse_bounded_json(R"({"a": {"x": 1}, "b": {"x": 1}})").outcome == JsonOutcome::Ok);
}

TEST_CASE("bounded json: key, string and document sizes are limited") {
  JsonLimits small;
  small.max_bytes = 100;
  small.max_key_bytes = 8;
  small.max_string_bytes = 10;
  CHECK(parse_bounded_json(R"({"12345678": "0123456789"})", small).outcome == JsonOutcome::Ok);
  CHECK(parse_bounded_json(R"({"123456789": 1})", small).outcome == JsonOutcome::Limit);
  const JsonParse s = parse_bounded_json(R"({"k": "01234567890"})", small);
  CHECK(s.outcome == JsonOutcome::Limit);
  CHECK(s.path == "k");
  CHECK(parse_bounded_json("[" + std::string(200, ' ') + "]", small).outcome == JsonOutcome::Limit);
}

TEST_CASE("bounded json: a number beyond double range is named at its key path") {
  const JsonParse p = parse_bounded_json(R"({"model": {"rel_tol": 1e999}})");
  REQUIRE(p.outcome == JsonOutcome::Limit);
  CHECK(p.path == "model.rel_tol");
  CHECK(p.detail.find("1e999") != std::string::npos);
  CHECK(parse_bounded_json("{\"a\": 1,, }").outcome == JsonOutcome::Syntax);
  CHECK(parse_bounded_json("").outcome == JsonOutcome::Syntax);
}

TEST_CASE("bounded json: many small objects under one key parse in one pass") {
  // nlohmann's callback parser rescans the parent at each object's end: 400000 objects took 42 s.
  std::string text = R"({"junk": [)";
  for (int i = 0; i < 400000; ++i) text += i ? R"(,{"a":1})" : R"({"a":1})";
  text += "]}";
  const JsonParse p = parse_bounded_json(text);
  REQUIRE(p.outcome == JsonOutcome::Ok);
  CHECK(p.value.at("junk").size() == 400000);
}

TEST_CASE("bounded json: files that are empty, too large or not regular are refused by name") {
  Scratch s("bounded_files");
  auto message = [](const std::string& path, const JsonLimits& limits = kInputLimits) {
    try {
      read_document_file(path, limits);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK(message(s.write("empty.json", "")).find("is empty") != std::string::npos);
  JsonLimits small;
  small.max_bytes = 10;
  CHECK(message(s.write("big.json", "[1,2,3,4,5,6,7,8]"), small).find("limited to 10 bytes") != std::string::npos);
  REQUIRE(::mkfifo(s.path("fifo.json").c_str(), 0644) == 0);
  CHECK(message(s.path("fifo.json").string()).find("not a regular file") != std::string::npos);
  CHECK(message(s.path("missing.json").string()).find("does not exist") != std::string::npos);
  CHECK(message(s.write("ok.json", R"({"a": 1})")).empty());
}

TEST_CASE("bounded json: a set interrupt flag stops the parse as Interrupted and the readers with PlanningInterrupted") {
  std::string text = "[";
  for (int i = 0; i < 100000; ++i) text += std::to_string(i) + ",";
  text += "0]";
  std::atomic<bool> flag{false};
  CHECK(parse_bounded_json(text, kInputLimits, &flag).outcome == JsonOutcome::Ok);
  flag = true;
  const JsonParse p = parse_bounded_json(text, kInputLimits, &flag);
  CHECK(p.outcome == JsonOutcome::Interrupted);
  CHECK(p.byte < text.size());
  CHECK_THROWS_AS(parse_document(text, "F", kInputLimits, &flag), PlanningInterrupted);
  Scratch s("bounded_json_interrupted");
  CHECK_THROWS_AS(read_input_file(s.write("big.json", text), &flag), PlanningInterrupted);
  CHECK(read_input_file(s.write("small.json", "[1, 2]"), &flag) == nlohmann::json::parse("[1, 2]"));
}
