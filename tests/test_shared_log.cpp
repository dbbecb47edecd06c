#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>

#include "cluster/shared_log.h"

using namespace sadfor;

namespace {

std::filesystem::path scratch(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("sadfor_test_shared_log_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

SimulationResult result_with(double s) {
  SimulationResult r;
  r.status = RunStatus::Armed;
  r.safety_distance_m = s;
  r.message = "armed";
  return r;
}

}  // namespace

TEST_CASE("one process: the shared log is the evaluation log (fresh, appended, resumed)", "[shared_log]") {
  const cluster::Session session;
  const std::string path = (scratch("one") / "evaluations.log").string();
  const std::string a = R"({"design":{"b_mm":4.2}})", b = R"({"design":{"b_mm":4.3}})";
  {
    cluster::SharedLog log(session, path, false);
    CHECK(log.writer());
    CHECK(log.size() == 0);
    CHECK(!log.find(a));
    log.append_line(opt::EvaluationLog::record_line(a, result_with(12.5)));
    CHECK(!log.find(a));  // what was there at open time only, as EvaluationLog::find
  }
  cluster::SharedLog again(session, path, true);
  CHECK(again.size() == 1);
  REQUIRE(again.find(a));
  CHECK(again.find(a)->safety_distance_m == 12.5);
  CHECK(!again.find(b));
}

TEST_CASE("the records rank 0 sends: each valid record once, rebuilt from the log's own parse - torn and foreign lines dropped",
          "[shared_log]") {
  const std::string path = (scratch("canonical") / "evaluations.log").string();
  const std::string a = R"({"design":{"b_mm":4.2}})", b = R"({"design":{"b_mm":4.3}})";
  const std::string la = opt::EvaluationLog::record_line(a, result_with(1.25));
  const std::string lb = opt::EvaluationLog::record_line(b, result_with(2.5));
  std::string tampered = lb;
  tampered.replace(tampered.find("2.5"), 3, "9.5");  // its checksum no longer matches
  {
    std::ofstream out(path, std::ios::binary);
    out << la << "not json\n" << la << tampered << lb << R"({"key":"x","input":{"design":{}}})" << "\n" << lb.substr(0, 20);
  }
  const opt::EvaluationLog log(path, true);
  CHECK(log.size() == 2);
  CHECK(cluster::canonical_records(log) == la + lb);
}

TEST_CASE("a shared log that cannot be opened throws LogError naming the path", "[shared_log]") {
  const cluster::Session session;
  const auto dir = scratch("bad");
  std::filesystem::create_directories(dir / "evaluations.log");  // a directory, not a file
  CHECK_THROWS_AS(cluster::SharedLog(session, (dir / "evaluations.log").string(), true), opt::LogError);
}
