// libFuzzer target over the uq parser: a uq document read from a file (as `sadfor uq` does), its
// base, cases, requirement, uncertain inputs (each marginal checked over its range), correlation
// and method checked against the work bound. Every input must end in options or an InputError;
// nothing is sampled or run.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

#include <unistd.h>

#include "commands/uq/uq.h"
#include "io/config_json.h"

using namespace sadfor::app;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string dir = [] {
    const auto d = std::filesystem::temp_directory_path() / ("sadfor_fuzz_uq_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d.string();
  }();
  const std::string path = dir + "/uq.json";
  if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  try {
    const UqOptions o = load_uq_options(path);
    (void)o.inputs.size();
  } catch (const InputError&) {
  }
  return 0;
}
