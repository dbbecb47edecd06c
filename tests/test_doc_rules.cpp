// Tests of io/doc_rules: the schema helpers every study, optimize and uq file goes through name the
// key path in one form ("FILE: key" at the top level, "WHERE.key" below), and the shared head, seed
// and integer checks give one rule each.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include "io/config_json.h"
#include "io/doc_rules.h"

using namespace sadfor::app;
using nlohmann::json;

TEST_CASE("doc_rules: a missing key is named at the top level as FILE: key, below as WHERE.key") {
  const json doc = json::parse(R"({"requirement": {}})");
  CHECK_THROWS_WITH(required(doc, "cases", "f.json:"), "f.json: cases: value missing: required");
  CHECK_THROWS_WITH(required(doc.at("requirement"), "min_calibers", "f.json: requirement"),
                    "f.json: requirement.min_calibers: value missing: required");
  CHECK(child_path("f.json:", "name") == "f.json: name");
  CHECK(child_path("f.json: a", "b") == "f.json: a.b");
}

TEST_CASE("doc_rules: document_head reads name, title and note with their defaults") {
  const DocumentHead h = document_head(json::parse(R"({"name": "n"})"), "f.json");
  CHECK(h.name == "n");
  CHECK(h.title == "n");
  CHECK(h.note.empty());
  const DocumentHead full = document_head(json::parse(R"({"name": "n", "title": "T", "note": "x"})"), "f.json");
  CHECK(full.title == "T");
  CHECK(full.note == "x");
  CHECK_THROWS_WITH(document_head(json::parse(R"({"name": "n", "note": 3})"), "f.json"), "f.json: note: value 3: must be a string");
  CHECK_THROWS_WITH(document_head(json::parse(R"({})"), "f.json"), "f.json: name: value missing: required");
}

TEST_CASE("doc_rules: seeds and bounded integers") {
  CHECK(seed_value(json::parse("7"), "w.seed") == 7);
  CHECK_THROWS_WITH(seed_value(json(-1), "w.seed"), "w.seed: value -1: must be a non-negative integer");
  CHECK_THROWS_WITH(seed_value(json(1.5), "w.seed"), "w.seed: value 1.5: must be a non-negative integer");
  CHECK(integer_in(json::parse("5"), "w.n", 2, 10) == 5);
  CHECK_THROWS_WITH(integer_in(json::parse("1"), "w.n", 2, 10), "w.n: value 1: must be an integer from 2 to 10");
  CHECK_THROWS_WITH(integer_in(json(2.0), "w.n", 2, 10), "w.n: value 2.0: must be an integer from 2 to 10");
}
