// Tests of io/key_path: dotted key paths find nested values, never through a non-object, and are
// written creating the objects on the way.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include "io/config_json.h"
#include "io/key_path.h"

using namespace sadfor::app;
using nlohmann::json;

TEST_CASE("find_key_path: nested keys, and nullptr for a missing part, an empty part or a non-object") {
  const json doc = json::parse(R"({"design": {"b_mm": 4.2, "tuple": [1, 2]}, "x": 1})");
  REQUIRE(find_key_path(doc, "design.b_mm") != nullptr);
  CHECK(*find_key_path(doc, "design.b_mm") == 4.2);
  CHECK(find_key_path(doc, "x") != nullptr);
  CHECK(find_key_path(doc, "design.c_mm") == nullptr);
  CHECK(find_key_path(doc, "design..b_mm") == nullptr);
  CHECK(find_key_path(doc, "x.y") == nullptr);
  CHECK(find_key_path(doc, "design.tuple.0") == nullptr);
}

TEST_CASE("set_key_path: writes, creates objects, and rejects a path through a value or with an empty part") {
  json doc = json::parse(R"({"design": {"b_mm": 4.2}, "x": 1})");
  set_key_path(doc, "design.b_mm", 5.0, "here");
  CHECK(doc["design"]["b_mm"] == 5.0);
  set_key_path(doc, "model.mu", 0.1, "here");
  CHECK(*find_key_path(doc, "model.mu") == 0.1);
  CHECK_THROWS_WITH(set_key_path(doc, "x.y", 1, "f.json: variables (x.y)"),
                    "f.json: variables (x.y): value \"x.y\": runs through x, which is not an object");
  CHECK_THROWS_WITH(set_key_path(doc, "design..b", 1, "w"), "w: value \"design..b\": a dotted key with non-empty parts");
}
