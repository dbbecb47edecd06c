#include "io/config_json.h"

#include "io/bounded_json.h"
#include "io/plausibility.h"
#include "io/text_format.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <set>
#include <sstream>
#include <type_traits>
#include <vector>

namespace sadfor::app {

using nlohmann::json;

InputError::InputError(const std::string& message) : std::runtime_error(message_line(message)) {}

namespace {
std::string string_text(const std::string& s);
}  // namespace

std::string value_text(const json& j, std::size_t max_bytes) {
  std::string text;
  if (j.is_number_float() && !std::isfinite(j.get<double>())) {
    const double v = j.get<double>();
    text = std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf");
  } else if (j.is_string()) {
    text = string_text(j.get_ref<const std::string&>());
  } else {
    text = j.dump(-1, ' ', false, json::error_handler_t::replace);
  }
  if (text.size() <= max_bytes) return text;
  std::size_t cut = max_bytes;
  while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xc0) == 0x80) --cut;
  return text.substr(0, cut) + "...";
}

namespace {

/// The single list of JSON leaf keys and the struct members they map to. Every direction (reading,
/// writing, the set of known keys) walks this list, so a key cannot exist in one and not the other.
template <class Visit>
void for_each_field(SimulationInput& in, Visit&& f) {
  EscapementDesign& d = in.design;
  f("design.variant", d.variant);
  f("design.a_mm", d.a_mm);
  f("design.b_mm", d.b_mm);
  f("design.L_prime_mm", d.L_prime_mm);
  f("design.lambda_deg", d.lambda_deg);
  f("design.c_mm", d.c_mm);
  f("design.alpha_en_deg", d.alpha_en_deg);
  f("design.alpha_ex_deg", d.alpha_ex_deg);
  f("design.c_deviation_mm", d.c_deviation_mm);
  f("design.alpha_en_deviation_deg", d.alpha_en_deviation_deg);
  f("design.alpha_ex_deviation_deg", d.alpha_ex_deviation_deg);
  f("design.n_teeth", d.n_teeth);
  f("design.teeth_between", d.teeth_between);
  f("design.face_length_en_mm", d.face_length_en_mm);
  f("design.face_length_ex_mm", d.face_length_ex_mm);
  f("design.phi_start_deg", d.phi_start_deg);

  TrainDesign& t = in.train;
  f("train.rotor_mass_g", t.rotor.mass_g);
  f("train.rotor_inertia_g_mm2", t.rotor.inertia_g_mm2);
  f("train.rotor_com_mm", t.rotor_com_mm);
  f("train.rotor_inertia_about_com", t.rotor_inertia_about_com);
  f("train.phi_C_deg", t.phi_C_deg);
  f("train.working_angle_deg", t.working_angle_deg);
  f("train.rho1_mm", t.rho1_mm);
  f("train.gear2_mass_g", t.gear2.mass_g);
  f("train.gear2_inertia_g_mm2", t.gear2.inertia_g_mm2);
  f("train.rho2_mm", t.rho2_mm);
  f("train.wheel_mass_g", t.wheel.mass_g);
  f("train.wheel_inertia_g_mm2", t.wheel.inertia_g_mm2);
  f("train.rho3_mm", t.rho3_mm);
  f("train.pallet_mass_g", t.pallet.mass_g);
  f("train.pallet_inertia_g_mm2", t.pallet.inertia_g_mm2);
  f("train.pallet_inertia_factor", t.pallet_inertia_factor);
  f("train.pallet_com_mm", t.pallet_com_mm);
  f("train.pallet_com_angle_deg", t.pallet_com_angle_deg);
  f("train.rho_p_mm", t.rho_p_mm);
  f("train.N_G1", t.N_G1);
  f("train.N_P2", t.N_P2);
  f("train.R_P1_mm", t.R_P1_mm);
  f("train.r_p2_mm", t.r_p2_mm);
  f("train.R_b1_mm", t.R_b1_mm);
  f("train.r_b2_mm", t.r_b2_mm);
  f("train.R_o1_mm", t.R_o1_mm);
  f("train.r_o2_mm", t.r_o2_mm);
  f("train.N_G2", t.N_G2);
  f("train.N_P3", t.N_P3);
  f("train.R_P2_mm", t.R_P2_mm);
  f("train.r_p3_mm", t.r_p3_mm);
  f("train.R_b2_mm", t.R_b2_mm);
  f("train.r_b3_mm", t.r_b3_mm);
  f("train.R_o2_mm", t.R_o2_mm);
  f("train.r_o3_mm", t.r_o3_mm);
  f("train.R1_mm", t.R1_mm);
  f("train.R2_mm", t.R2_mm);
  f("train.R3_mm", t.R3_mm);
  f("train.R4_mm", t.R4_mm);
  f("train.mirror_wheel", t.mirror_wheel);
  f("train.mirror_pallet", t.mirror_pallet);
  f("train.rotor_sense", t.rotor_sense);
  f("train.mesh1_phase", t.mesh1_phase);
  f("train.mesh2_phase", t.mesh2_phase);

  MaterialSet& m = in.materials;
  f("materials.rotor_fixed_fraction", m.rotor_fixed_fraction);
  // The table's names are fixed; the document only sets their densities.
  for (Material& entry : m.table) f("materials.densities." + entry.name, entry.density_g_cm3);
  const std::pair<const char*, MaterialAssignment*> assignments[] = {
      {"reference", &m.reference}, {"v1", &m.v1}, {"v2", &m.v2}, {"v3", &m.v3}};
  for (const auto& [name, a] : assignments) {
    const std::string prefix = std::string("materials.") + name + ".";
    f(prefix + "rotor", a->rotor);
    f(prefix + "gear2", a->gear2);
    f(prefix + "wheel", a->wheel);
    f(prefix + "pallet", a->pallet);
  }

  ModelOptions& o = in.model;
  f("model.restitution", o.restitution);
  f("model.impact_law", o.impact_law);
  f("model.mu", o.mu);
  f("model.mu1", o.mu1);
  f("model.mu_static", o.mu_static);
  f("model.mu1_static", o.mu1_static);
  f("model.integrator", o.integrator);
  f("model.rel_tol", o.rel_tol);
  f("model.abs_tol", o.abs_tol);
  f("model.rk4_step", o.rk4_step);
  f("model.rest_gap_nm", o.rest_gap_nm);
  f("model.max_rebounds", o.max_rebounds);
  f("model.max_events", o.max_events);
  f("model.max_revolutions", o.max_revolutions);
  f("model.stop_on_tooth_skip", o.stop_on_tooth_skip);

  LaunchConditions& l = in.launch;
  f("launch.spin_rpm", l.spin_rpm);
  f("launch.muzzle_velocity_mps", l.muzzle_velocity_mps);
  f("launch.caliber_mm", l.caliber_mm);
}

constexpr const char* kRequiredSections[] = {"design", "model", "launch"};
constexpr const char* kPalletAngleKeys[] = {"c_mm", "alpha_en_deg", "alpha_ex_deg"};
constexpr const char* kOptionalModelKeys[] = {"mu_static", "mu1_static"};
constexpr const char* kPalletDeviationKeys[] = {"c_deviation_mm", "alpha_en_deviation_deg", "alpha_ex_deviation_deg"};

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> parts;
  std::string::size_type start = 0;
  for (;;) {
    const auto pos = s.find(sep, start);
    parts.push_back(s.substr(start, pos == std::string::npos ? std::string::npos : pos - start));
    if (pos == std::string::npos) return parts;
    start = pos + 1;
  }
}

/// s as a JSON string whose bytes outside well-formed UTF-8 read \xNN (as escaped_text writes them).
std::string string_text(const std::string& s) {
  std::string out = "\"", run;
  const auto flush = [&] {
    const std::string quoted = json(run).dump();
    out += quoted.substr(1, quoted.size() - 2);
    run.clear();
  };
  for (std::size_t i = 0; i < s.size();) {
    const std::size_t n = utf8_sequence_length(s, i);
    if (n > 0) {
      run.append(s, i, n);
      i += n;
      continue;
    }
    flush();
    char buf[8];
    std::snprintf(buf, sizeof buf, "\\x%02x", static_cast<unsigned char>(s[i++]));
    out += buf;
  }
  flush();
  return out + "\"";
}

/// s as a JSON string for messages, its text cut to 60 bytes (at a character boundary) inside the quotes.
std::string quote(const std::string& s) {
  constexpr std::size_t kMax = 60;
  if (s.size() <= kMax) return value_text(json(s), std::string::npos);
  std::size_t cut = kMax;
  while (cut > 0 && (static_cast<unsigned char>(s[cut]) & 0xc0) == 0x80) --cut;
  return value_text(json(s.substr(0, cut) + "..."), std::string::npos);
}

/// A --set KEY: the document's keys nest at most 3 deep, far below the parser's depth limit.
constexpr std::size_t kMaxKeyParts = 16;
constexpr std::size_t kMaxKeyPathBytes = 1024;

[[noreturn]] void fail(const std::string& path, const std::string& value, const std::string& rule) {
  throw InputError(path + ": value " + value + ": " + rule);
}

/// Dotted leaf paths and the dotted paths of the objects containing them ("" is the document).
struct KnownKeys {
  std::set<std::string> leaves;
  std::set<std::string> objects;
};

KnownKeys known_keys() {
  KnownKeys k;
  SimulationInput scratch;
  for_each_field(scratch, [&k](const std::string& path, auto&) {
    k.leaves.insert(path);
    for (auto dot = path.find('.'); dot != std::string::npos; dot = path.find('.', dot + 1))
      k.objects.insert(path.substr(0, dot));
  });
  k.objects.insert("");
  return k;
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

/// " (did you mean X?)" for the closest known sibling key within two edits, else "".
std::string suggestion(const KnownKeys& known, const std::string& parent, const std::string& key) {
  const std::string prefix = parent.empty() ? "" : parent + ".";
  std::string best;
  std::size_t best_distance = 3;
  auto consider = [&](const std::string& candidate) {
    if (candidate.compare(0, prefix.size(), prefix) != 0) return;
    const std::string rest = candidate.substr(prefix.size());
    if (rest.find('.') != std::string::npos) return;
    const std::size_t d = edit_distance(key, rest);
    if (d < best_distance) {
      best_distance = d;
      best = candidate;
    }
  };
  for (const auto& leaf : known.leaves) consider(leaf);
  for (const auto& object : known.objects) consider(object);
  return best.empty() ? "" : " (did you mean " + best + "?)";
}

void check_structure(const json& node, const std::string& path, const KnownKeys& known) {
  for (const auto& [key, child] : node.items()) {
    const std::string child_path = path.empty() ? key : path + "." + key;
    if (known.objects.count(child_path)) {
      if (!child.is_object()) fail(child_path, value_text(child), "must be an object");
      check_structure(child, child_path, known);
    } else if (!known.leaves.count(child_path)) {
      fail(child_path, value_text(child), "unknown key" + suggestion(known, path, key));
    }
  }
}

const json* find(const json& doc, const std::string& path) {
  const json* node = &doc;
  for (const std::string& part : split(path, '.')) {
    if (!node->is_object()) return nullptr;
    const auto it = node->find(part);
    if (it == node->end()) return nullptr;
    node = &*it;
  }
  return node;
}

void read_value(const std::string& path, const json& j, double& out) {
  if (!j.is_number()) fail(path, value_text(j), "must be a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(path, value_text(j), "must be a finite number");
  out = v;
}

void read_value(const std::string& path, const json& j, std::optional<double>& out) {
  double v = 0;
  read_value(path, j, v);
  out = v;
}

void read_value(const std::string& path, const json& j, int& out) {
  if (!j.is_number_integer()) fail(path, value_text(j), "must be an integer");
  // Range-check in 64 bits before narrowing: an out-of-range conversion would be wrong, not an error.
  const bool fits = j.is_number_unsigned()
                        ? j.get<std::uint64_t>() <= static_cast<std::uint64_t>(std::numeric_limits<int>::max())
                        : (j.get<std::int64_t>() >= std::numeric_limits<int>::min() &&
                           j.get<std::int64_t>() <= std::numeric_limits<int>::max());
  if (!fits) fail(path, value_text(j), "must be a 32-bit integer");
  out = static_cast<int>(j.get<std::int64_t>());
}

void read_value(const std::string& path, const json& j, bool& out) {
  if (!j.is_boolean()) fail(path, value_text(j), "must be true or false");
  out = j.get<bool>();
}

void read_value(const std::string& path, const json& j, std::string& out) {
  if (!j.is_string()) fail(path, value_text(j), "must be a string");
  out = j.get<std::string>();
}

/// The value at a dotted path of doc, created (with its parent objects) when absent. A direct
/// walk: parsing a JSON pointer for each of the hundred fields cost ~2 % of a nominal simulate.
json& slot_of(json& doc, const std::string& dotted) {
  json* node = &doc;
  for (std::size_t from = 0;;) {
    const std::size_t dot = dotted.find('.', from);
    node = &(*node)[dotted.substr(from, dot == std::string::npos ? std::string::npos : dot - from)];
    if (dot == std::string::npos) return *node;
    from = dot + 1;
  }
}

}  // namespace

SimulationInput input_from_json(const json& doc) {
  if (!doc.is_object()) fail("(input)", value_text(doc), "must be a JSON object");
  // The key table is a function of the input struct alone: built once (thread-safe), never changed.
  static const KnownKeys known = known_keys();
  check_structure(doc, "", known);
  for (const char* section : kRequiredSections)
    if (!doc.contains(section)) fail(section, "(absent)", "required top-level object");

  SimulationInput in;
  for_each_field(in, [&doc](const std::string& path, auto& field) {
    if (const json* j = find(doc, path)) read_value(path, *j, field);
  });

  // The pallet angles come as a set: a partial set would silently mix given and constructed values.
  const json& design = doc.at("design");
  const char* given = nullptr;
  const char* missing = nullptr;
  for (const char* key : kPalletAngleKeys) {
    if (design.contains(key)) {
      if (!given) given = key;
    } else if (!missing) {
      missing = key;
    }
  }
  if (given && missing)
    fail(std::string("design.") + missing, "(absent)",
         std::string("required because design.") + given +
             " is given (c_mm, alpha_en_deg and alpha_ex_deg are given together or not at all)");
  in.design.has_pallet_angles = given != nullptr;
  return in;
}

json input_to_json(const SimulationInput& in) {
  SimulationInput copy = in;  // for_each_field binds mutable references; the caller's input stays untouched
  json doc = json::object();
  for_each_field(copy, [&doc](const std::string& path, auto& field) {
    if constexpr (std::is_same_v<std::decay_t<decltype(field)>, std::optional<double>>)
      slot_of(doc, path) = field ? json(*field) : json(nullptr);
    else
      slot_of(doc, path) = field;
  });
  if (!in.design.has_pallet_angles)
    for (const char* key : kPalletAngleKeys) doc["design"].erase(key);
  // A zero deviation is the absent one: documents of untoleranced designs stay as they were.
  for (const char* key : kPalletDeviationKeys)
    if (doc["design"][key] == 0.0) doc["design"].erase(key);
  // An absent static coefficient is the kinetic one; writing it would pin it when the kinetic one is varied.
  for (const char* key : kOptionalModelKeys)
    if (doc["model"][key].is_null()) doc["model"].erase(key);
  return doc;
}

void add_pallet_deviation_keys(json& doc) {
  json& design = doc["design"];
  if (design.contains(kPalletAngleKeys[0])) return;
  for (const char* key : kPalletDeviationKeys)
    if (!design.contains(key)) design[key] = 0.0;
}

json default_input_json() {
  SimulationInput in;
  in.design.has_pallet_angles = false;
  return input_to_json(in);
}

void apply_override(json& doc, const std::string& key_eq_value) {
  const auto eq = key_eq_value.find('=');
  if (eq == std::string::npos) fail("--set", quote(key_eq_value), "expected KEY=VALUE (e.g. design.b_mm=4.2)");
  const std::string key = key_eq_value.substr(0, eq);
  const std::string text = key_eq_value.substr(eq + 1);
  if (key.empty()) fail("--set", quote(key_eq_value), "KEY must not be empty (expected KEY=VALUE)");
  if (key.size() > kMaxKeyPathBytes)
    fail("--set", quote(key.substr(0, 40) + "..."), "KEY is limited to " + std::to_string(kMaxKeyPathBytes) + " bytes");
  const std::vector<std::string> parts = split(key, '.');
  if (parts.size() > kMaxKeyParts)
    fail("--set", quote(key.substr(0, 40) + "..."), "KEY has " + std::to_string(parts.size()) + " parts; at most " +
                                                      std::to_string(kMaxKeyParts) + " are allowed");
  if (std::any_of(parts.begin(), parts.end(), [](const std::string& p) { return p.empty(); }))
    fail("--set", quote(key_eq_value), "KEY " + key + " has an empty path component");
  if (!doc.is_object()) fail("--set", quote(key_eq_value), "the input document is not a JSON object");

  json* node = &doc;
  std::string walked;
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    walked += (i ? "." : "") + parts[i];
    auto it = node->find(parts[i]);
    if (it == node->end()) it = node->emplace(parts[i], json::object()).first;
    if (!it->is_object()) fail("--set", quote(key_eq_value), walked + " is " + value_text(*it) + ", not an object");
    node = &*it;
  }
  // Numbers, booleans, null and objects are given as JSON; anything that is not JSON (V3, rk4) is a
  // string, so users need not quote strings through the shell.
  JsonParse parsed = parse_bounded_json(text);
  if (parsed.outcome == JsonOutcome::Limit)
    fail("--set", quote(key + "=" + text), "VALUE " + (parsed.path.empty() ? "" : parsed.path + ": ") + parsed.detail);
  if (parsed.outcome == JsonOutcome::Syntax) {
    if (text.size() > kInputLimits.max_string_bytes)
      fail("--set", quote(key + "=" + text), "VALUE is limited to " + std::to_string(kInputLimits.max_string_bytes) + " bytes");
    parsed.value = text;
  }
  (*node)[parts.back()] = std::move(parsed.value);
}

json read_input_file(const std::string& path, const std::atomic<bool>* cancel) { return read_document_file(path, kInputLimits, cancel); }

SimulationInput checked_input(const json& doc) {
  SimulationInput in = input_from_json(doc);
  if (std::string message = validate(in); !message.empty()) throw InputError(message);
  if (std::string message = check_plausibility(in); !message.empty()) throw InputError(message);
  return in;
}

}  // namespace sadfor::app
