// Tests of io/doc_rules: the schema helpers every study, optimize and uq file goes through name the
// key path in one form ("FILE: key" at the top level, "WHERE.key" below), and the shared head, seed
// and integer checks give one rule each.
#include <catch2/catch.hpp>

#include <atomic>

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

TEST_CASE("doc_rules: distinct_values names the first repeat of the file and the entry it repeats") {
  CHECK_NOTHROW(distinct_values(json::parse(R"([1, 2, "1", true, 1.5, "a", false, null, [1], {"k": 1}])"), "F: v"));
  // 1 and 1.0 are one value; the first repeat by index is [3] (of [0]), not [4] (of [1]).
  CHECK_THROWS_WITH(distinct_values(json::parse(R"([1, "x", 2, 1.0, "x", 1])"), "F: v"),
                    "F: v[3]: value 1.0: repeats v[0]: each value is listed once (a repeat would run the same designs twice)");
  CHECK_THROWS_WITH(distinct_values(json::parse(R"([true, [1, 2], false, [1, 2]])"), "F: w"), Catch::StartsWith("F: w[3]: value [1,2]: repeats w[1]"));
  CHECK_THROWS_WITH(distinct_values(json::parse(R"(["V1", "V2", "V2", "V1"])"), "F: variants"), Catch::StartsWith("F: variants[2]: value \"V2\": repeats variants[1]"));
  // Three equal entries: the second is the first repeat, of the first.
  CHECK_THROWS_WITH(distinct_values(json::parse(R"([5, 7, 5, 5])"), "F: v"), Catch::StartsWith("F: v[2]: value 5: repeats v[0]"));
  // Many values in O(n log n): 200 000 distinct, then one repeat at the end.
  json many = json::array();
  for (int i = 0; i < 200000; ++i) many.push_back(i * 0.5);
  CHECK_NOTHROW(distinct_values(many, "F: v"));
  many.push_back(4.5);
  CHECK_THROWS_WITH(distinct_values(many, "F: v"), Catch::StartsWith("F: v[200000]: value 4.5: repeats v[9]"));
}

TEST_CASE("doc_rules: a number in a range and the work bound, each in one wording") {
  CHECK(number_in(json(5), "w.x", {0, 10}) == 5);
  CHECK_THROWS_WITH(number_in(json(0), "w.x", {0, 1e8, true}), "w.x: value 0: must be in (0, 1e+08]");
  CHECK_THROWS_WITH(number_in(json(1e308), "w.x", {0, 1e8, true}), "w.x: value 1e+308: must be in (0, 1e+08]");
  CHECK_THROWS_WITH(number_in(json(1), "w.x", {0, 1, false, true, "a fraction"}), "w.x: value 1: must be in [0, 1) (a fraction)");
  CHECK_THROWS_WITH(number_in(json("1"), "w.x", {0, 1}), "w.x: value \"1\": must be a finite number");
  CHECK_NOTHROW(check_work_bound("F: n", json(1), "study", 2e6, "a x b"));
  CHECK_THROWS_WITH(check_work_bound("F: n", json(7), "study", 2e6 + 1, "a x b"),
                    "F: n: value 7: the study would plan 2000001 simulations (a x b): at most 2000000 simulations are allowed in one run "
                    "(docs/input.md, \"Work bound\")");
  CHECK_THROWS_WITH(check_work_bound("F: n", json(7), "uq run", 1e300, "a x b"), Catch::Contains("would plan 1e+300 simulations"));
}

TEST_CASE("doc_rules: distinct_values stops its sort with PlanningInterrupted once the interrupt flag is set") {
  json many = json::array();
  for (int i = 0; i < 100000; ++i) many.push_back(i * 0.5);
  std::atomic<bool> flag{false};
  CHECK_NOTHROW(distinct_values(many, "F: v", &flag));
  many.push_back(4.5);
  CHECK_THROWS_WITH(distinct_values(many, "F: v", &flag), Catch::StartsWith("F: v[100000]: value 4.5: repeats v[9]"));
  flag = true;
  CHECK_THROWS_AS(distinct_values(many, "F: v", &flag), PlanningInterrupted);
  // A list too short to reach the first look at the flag is compared as usual.
  CHECK_NOTHROW(distinct_values(json::parse("[1, 2, 3]"), "F: v", &flag));
}
