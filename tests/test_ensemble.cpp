#include <catch2/catch.hpp>

#include <cmath>

#include "commands/simulate/ensemble.h"
#include "commands/simulate/simulate.h"
#include "core/simulator.h"
#include "io/config_json.h"

using namespace sadfor;
using namespace sadfor::app;

namespace {

nlohmann::json nominal_with(const std::vector<std::string>& sets) {
  nlohmann::json doc = default_input_json();
  for (const std::string& s : sets) apply_override(doc, s);
  return input_to_json(checked_input(doc));
}

}  // namespace

TEST_CASE("ensemble keys: the continuous physical inputs of design, launch and model, no solver setting", "[ensemble]") {
  const std::vector<std::string> expected = {
      "design.L_prime_mm",      "design.a_mm",          "design.b_mm",   "design.face_length_en_mm",
      "design.face_length_ex_mm", "design.lambda_deg",  "design.phi_start_deg", "launch.caliber_mm",
      "launch.muzzle_velocity_mps", "launch.spin_rpm",  "model.mu",      "model.mu1",
      "model.restitution"};
  CHECK(ensemble_keys(nominal_with({})) == expected);
}

TEST_CASE("perturbed document: bounded relative change, zero stays zero, one stream one copy", "[ensemble]") {
  const nlohmann::json doc = nominal_with({"model.restitution=0"});
  const std::vector<std::string> keys = ensemble_keys(doc);
  const nlohmann::json a = perturbed_document(doc, keys, 1e-6, 7, 3);
  CHECK(a == perturbed_document(doc, keys, 1e-6, 7, 3));
  CHECK(a != perturbed_document(doc, keys, 1e-6, 7, 4));
  CHECK(a != perturbed_document(doc, keys, 1e-6, 8, 3));
  CHECK(a.at("model").at("restitution").get<double>() == 0.0);
  CHECK(a.at("design").at("n_teeth") == doc.at("design").at("n_teeth"));
  CHECK(a.at("model").at("rel_tol") == doc.at("model").at("rel_tol"));
  int moved = 0;
  for (const char* k : {"b_mm", "lambda_deg", "L_prime_mm"}) {
    const double x0 = doc.at("design").at(k).get<double>(), x = a.at("design").at(k).get<double>();
    CHECK(std::abs(x / x0 - 1) <= 1e-6);
    moved += x != x0;
  }
  CHECK(moved == 3);
  CHECK(perturbed_document(doc, keys, 0.0, 7, 3) == doc);
}

TEST_CASE("sample statistics against hand values", "[ensemble]") {
  const SampleStats s = sample_stats({1.0, 2.0, 4.0});
  CHECK(s.n == 3);
  CHECK(s.mean == Approx(7.0 / 3));
  CHECK(s.sd == Approx(std::sqrt(((1 - 7.0 / 3) * (1 - 7.0 / 3) + (2 - 7.0 / 3) * (2 - 7.0 / 3) +
                                  (4 - 7.0 / 3) * (4 - 7.0 / 3)) / 2)));
  CHECK(s.min == 1.0);
  CHECK(s.max == 4.0);
  CHECK(sample_stats({}).n == 0);
}

TEST_CASE("ensemble options are validated with the field, the value and the rule", "[ensemble]") {
  EnsembleOptions opt;
  opt.copies = 1;
  CHECK_THROWS_WITH(opt.validate(), "--ensemble: value 1: must be an integer from 2 to 1000");
  opt.copies = 16;
  opt.relative_sizes = {1e-9, 0.5};
  CHECK_THROWS_WITH(opt.validate(), "ensemble.relative_sizes: value 0.5: must be in (0, 0.01]");
}

TEST_CASE("ensemble: a plastic nominal run is regular, its spread in proportion to the perturbation", "[ensemble]") {
  const EnsembleReport r = run_ensemble(nominal_with({"model.restitution=0"}), {});
  REQUIRE(r.levels.size() == 2);
  CHECK_FALSE(r.chaotic);
  for (const EnsembleLevel& l : r.levels) CHECK(l.status_counts == std::map<std::string, int>{{"armed", 16}});
  const double small = r.levels[0].arming_time_s.sd / r.levels[0].arming_time_s.mean;
  const double large = r.levels[1].arming_time_s.sd / r.levels[1].arming_time_s.mean;
  CHECK(small < 1e-6);
  CHECK(large / small > 100);  // a thousand times the perturbation, about a thousand times the spread
  CHECK(r.verdict.rfind("regular:", 0) == 0);
}

TEST_CASE("ensemble: the nominal design at e_r 0.6 under Newton's law is chaotic and reproducible as a distribution",
          "[ensemble]") {
  const nlohmann::json doc = nominal_with({"model.restitution=0.6"});
  EnsembleOptions opt;
  const EnsembleReport a = run_ensemble(doc, opt);
  CHECK(a.chaotic);
  CHECK(a.verdict.rfind("chaotic:", 0) == 0);
  opt.seed = 2;
  const EnsembleReport b = run_ensemble(doc, opt);
  CHECK(b.chaotic);
  CHECK(std::abs(b.levels[0].arming_time_s.mean / a.levels[0].arming_time_s.mean - 1) < 0.01);
  CHECK(ensemble_to_json(run_ensemble(doc, opt), opt) == ensemble_to_json(b, opt));
}

TEST_CASE("ensemble: a copy perturbed past an input limit is refused, neither a run nor chaos", "[ensemble]") {
  // 0.7 is the largest restitution the checks accept under Newton's law: half of the copies land
  // above it and are refused, which must neither count as a run nor make the input chaotic.
  EnsembleOptions opt;
  opt.relative_sizes = {1e-6};
  const EnsembleReport r = run_ensemble(nominal_with({"model.restitution=0.7"}), opt);
  REQUIRE(r.levels[0].status_counts.count("invalid_input") == 1);
  CHECK(r.levels[0].first_invalid.has_value());
  CHECK(r.verdict.find("copies were refused by the input checks") != std::string::npos);
  CHECK(r.levels[0].arming_time_s.n + r.levels[0].status_counts.at("invalid_input") <= 16);
}

TEST_CASE("simulate --ensemble adds the ensemble to the nominal summary, which stays the same", "[ensemble]") {
  SimulateRequest plain, with;
  with.ensemble = 4;
  const nlohmann::json a = run_simulate(plain), b = run_simulate(with);
  CHECK(b.at("ensemble").at("copies") == 4);
  CHECK(b.at("ensemble").at("levels").size() == 2);
  nlohmann::json stripped = b;
  stripped.erase("ensemble");
  CHECK(stripped == a);
  with.ensemble = 0;
  CHECK_THROWS_WITH(run_simulate(with), "--ensemble: value 0: must be an integer from 2 to 1000");
}

TEST_CASE("ensemble: the 105 mm optimum of issue 20, 0.00004 mm from the runaway cliff, ends differently", "[ensemble]") {
  const nlohmann::json doc =
      nominal_with({"design.variant=\"V3\"", "design.b_mm=4.1789138029415085", "design.lambda_deg=95.05918376074587",
                    "design.L_prime_mm=2.283779015963979", "launch.caliber_mm=105", "launch.muzzle_velocity_mps=472",
                    "launch.spin_rpm=12025", "model.restitution=0.3"});
  EnsembleOptions opt;
  opt.relative_sizes = {1e-4};
  const EnsembleReport r = run_ensemble(doc, opt);
  CHECK(r.chaotic);
  CHECK(r.levels[0].status_counts.size() > 1);
  CHECK(r.verdict.find("the copies end differently") != std::string::npos);
}
