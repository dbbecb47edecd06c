// libFuzzer target over the study parser: a study document read from a file (as `sadfor study`
// does), checked and expanded into its evaluations. Every input must end in a plan or an
// InputError. The plan is capped at 200 evaluations here, so the fuzzer spends its time on the
// parser rather than on validating the designs of one huge study (the planning of a large study is
// bounded and reported separately, README "sadfor study").
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

#include <unistd.h>

#include "commands/study/study.h"
#include "io/config_json.h"

using namespace sadfor::app;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string dir = [] {
    const auto d = std::filesystem::temp_directory_path() / ("sadfor_fuzz_study_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d.string();
  }();
  const std::string path = dir + "/study.json";
  if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  try {
    const StudyPlan plan = load_study_plan(path, false, 200);
    (void)plan.evaluations.size();
  } catch (const InputError&) {
  }
  return 0;
}
