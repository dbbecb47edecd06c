// libFuzzer target over simulate's input layer: the bounded JSON reader, the document mapping with
// its structural checks, validate, the plausibility ranges and the --set parser. Every input must
// end in a value or in an InputError; anything else (a crash, a sanitizer report, another exception
// escaping, a hang) is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "io/bounded_json.h"
#include "io/config_json.h"

using namespace sadfor::app;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const nlohmann::json doc = parse_document(text, "fuzz.json");
    const sadfor::SimulationInput in = checked_input(doc);
    (void)input_to_json(in).dump();
  } catch (const InputError&) {
  }
  // The same bytes as one --set KEY=VALUE on the default document.
  try {
    nlohmann::json doc = default_input_json();
    apply_override(doc, text);
    (void)checked_input(doc);
  } catch (const InputError&) {
  }
  return 0;
}
