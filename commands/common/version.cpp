#include "commands/common/version.h"

#include <Eigen/Core>
#include <boost/version.hpp>
#include <CLI/Version.hpp>
#include <nlopt.hpp>
#include <oneapi/tbb/version.h>
#include <pagmo/config.hpp>

#include "cluster/session.h"
#include "optimizer/evaluation_log.h"

// CMake passes both at configure time (CMakeLists.txt); a build outside CMake says so.
#ifndef SADFOR_VERSION
#define SADFOR_VERSION "unknown"
#endif
#ifndef SADFOR_GIT_REVISION
#define SADFOR_GIT_REVISION "unknown"
#endif

namespace sadfor::app {

namespace {

std::string dotted(int a, int b, int c) { return std::to_string(a) + "." + std::to_string(b) + "." + std::to_string(c); }

}  // namespace

nlohmann::json version_json() {
  int nl_major = 0, nl_minor = 0, nl_bugfix = 0;
  nlopt::version(nl_major, nl_minor, nl_bugfix);
  nlohmann::json deps = {
      {"eigen", dotted(EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION)},
      {"nlopt", dotted(nl_major, nl_minor, nl_bugfix)},
      {"onetbb", TBB_VERSION_STRING},
      {"boost", dotted(BOOST_VERSION / 100000, BOOST_VERSION / 100 % 1000, BOOST_VERSION % 100)},
      {"nlohmann_json", dotted(NLOHMANN_JSON_VERSION_MAJOR, NLOHMANN_JSON_VERSION_MINOR, NLOHMANN_JSON_VERSION_PATCH)},
      {"cli11", CLI11_VERSION},
      {"pagmo", PAGMO_VERSION},
      {"mpi", cluster::mpi_library_version()},
  };
  return {{"version", SADFOR_VERSION},
          {"git_revision", SADFOR_GIT_REVISION},
          {"model", std::string(opt::kModelVersion)},
          {"dependencies", deps}};
}

std::string version_text() {
  const nlohmann::json v = version_json();
  std::string s = "sadfor " + v.at("version").get<std::string>() + "\ngit revision " + v.at("git_revision").get<std::string>() +
                  "\nmodel " + v.at("model").get<std::string>() + "\n";
  for (const auto& [k, d] : v.at("dependencies").items()) s += k + " " + d.get<std::string>() + "\n";
  return s;
}

std::string version_line() {
  const nlohmann::json v = version_json();
  return "sadfor " + v.at("version").get<std::string>() + " (git " + v.at("git_revision").get<std::string>() + ", " +
         v.at("model").get<std::string>() + ")";
}

}  // namespace sadfor::app
