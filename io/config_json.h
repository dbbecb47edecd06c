// The one mapping between the input JSON document and sadfor::SimulationInput.
//
// Document layout (all keys optional unless noted; an absent key keeps the struct default, i.e. the
// paper's nominal design):
//   design    (required) EscapementDesign; c_mm, alpha_en_deg, alpha_ex_deg are given all three
//             (has_pallet_angles = true) or none (the core constructs them from lambda_deg, L_prime_mm
//             and adds c_deviation_mm, alpha_en_deviation_deg, alpha_ex_deviation_deg, default 0)
//   model     (required) ModelOptions
//   launch    (required) LaunchConditions
//   train     TrainDesign; each PartMass member p is flattened to p_mass_g and p_inertia_g_mm2
//   materials rotor_fixed_fraction, densities {material name: g/cm^3}, and the assignments
//             reference, v1, v2, v3 as {rotor, gear2, wheel, pallet: material name}
// Unknown keys, wrong JSON types, null and non-finite numbers are rejected with InputError.
#pragma once

#include <atomic>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "core/parameters.h"

namespace sadfor::app {

/// Bad user input. what() is exactly one line: "key.path: value V: rule" (the key path may be an
/// option name such as --set or a file name when the problem is not inside the document).
/// The text is passed through message_line, so no byte of user input can break or flood the line.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message);
};

/// A value as messages show it (the V of "key.path: value V: rule"): its JSON text with the bytes
/// of a string that are not well-formed UTF-8 as \xNN escapes, nan and inf spelled out, cut to
/// max_bytes (at a character boundary) with "..." so that no value is echoed whole.
std::string value_text(const nlohmann::json& j, std::size_t max_bytes = 60);

/// Thrown when the interrupt flag (cli/interrupt.h) is seen while an input is read or its work
/// planned: nothing has been written; the command reports itself interrupted (exit status 130).
class PlanningInterrupted : public std::runtime_error {
 public:
  PlanningInterrupted() : std::runtime_error("sadfor: interrupted while the input was read and planned; nothing was written") {}
};

/// Maps a document to the input. Checks structure and types only, not physical sense (see
/// sadfor::validate). Throws InputError.
SimulationInput input_from_json(const nlohmann::json& doc);

/// The resolved input as a document that input_from_json maps back to the same input. The pallet
/// angles are written only when has_pallet_angles is true, the pallet deviations (c_deviation_mm,
/// alpha_en_deviation_deg, alpha_ex_deviation_deg) only when nonzero.
nlohmann::json input_to_json(const SimulationInput& in);

/// Writes the pallet deviations as 0 where absent when doc's design constructs its pallet (gives
/// no c_mm), so that a uq or RBDO input can name them (docs/model.md (M9)); a given pallet is
/// left alone.
void add_pallet_deviation_keys(nlohmann::json& doc);

/// The document used when no input file is given: the struct defaults, pallet constructed from
/// lambda_deg and L_prime_mm.
nlohmann::json default_input_json();

/// Applies one --set KEY=VALUE: KEY is a dotted path (design.b_mm), created as needed; VALUE is taken
/// as JSON when it parses as JSON, else as a string. Throws InputError on bad syntax (no '=', empty
/// key or path component) or when the path runs through a non-object.
void apply_override(nlohmann::json& doc, const std::string& key_eq_value);

/// Reads and parses an input file under the input limits (bounded_json.h). Throws InputError when
/// the file cannot be read, is empty or too large, and "FILE: malformed JSON at byte N: ..." or
/// "FILE: key.path: value V: rule" when it does not parse or breaks a limit; PlanningInterrupted
/// when cancel is set while it is parsed.
nlohmann::json read_input_file(const std::string& path, const std::atomic<bool>* cancel = nullptr);

/// input_from_json, sadfor::validate and check_plausibility (plausibility.h); throws InputError
/// with the first message.
SimulationInput checked_input(const nlohmann::json& doc);

}  // namespace sadfor::app
