// libFuzzer target over the optimize parser: an optimize document read from a file (as `sadfor
// optimize` does), in every mode: its cases, restitution list, bounds, requirement, optimizer, Pareto
// settings and tolerance check, and with requirement.probability the reliability options, all
// checked against the work bound. Every input must end in a plan or an InputError; nothing is run.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>

#include <unistd.h>

#include "commands/optimize/optimize.h"
#include "commands/optimize/rbdo.h"
#include "io/config_json.h"

using namespace sadfor::app;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string dir = [] {
    const auto d = std::filesystem::temp_directory_path() / ("sadfor_fuzz_optimize_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d.string();
  }();
  const std::string path = dir + "/optimize.json";
  if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  try {
    const OptimizeFile f = load_optimize_file(path);
    (void)load_rbdo_options(f);
  } catch (const InputError&) {
  }
  return 0;
}
