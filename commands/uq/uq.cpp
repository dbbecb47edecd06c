#include "commands/uq/uq.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <iostream>
#include <limits>
#include <set>
#include <stdexcept>

#include "cluster/agreement.h"
#include "cluster/distributed_map.h"
#include "cluster/shared_log.h"
#include "commands/common/progress.h"
#include "commands/uq/uq_outputs.h"
#include "core/materials.h"
#include "io/config_json.h"
#include "io/doc_rules.h"
#include "io/key_path.h"
#include "io/plausibility.h"
#include "io/plot.h"
#include "io/safe_output.h"
#include "io/text_format.h"
#include "optimizer/evaluation_log.h"
#include "optimizer/evaluator.h"
#include "uq/corners.h"
#include "uq/distribution.h"
#include "uq/sobol_indices.h"

namespace sadfor::app {

using nlohmann::json;

const char* to_string(UqMethod m) {
  switch (m) {
    case UqMethod::MonteCarlo: return "monte_carlo";
    case UqMethod::Lhs: return "lhs";
    case UqMethod::Sobol: return "sobol";
    case UqMethod::Subset: return "subset";
    case UqMethod::Sensitivity: return "sensitivity";
    case UqMethod::Corners: return "corners";
  }
  return "?";
}

namespace {

const std::set<std::string> kTopKeys = {"name", "title", "note", "base", "base_from", "cases",
                                        "impact_laws", "requirement", "inputs", "correlation", "method"};
const std::set<std::string> kBaseSections = {"design", "model", "train", "materials"};
std::vector<double> number_array(const json& j, const std::string& where) {
  if (!j.is_array() || j.empty()) reject(where, j, "must be a non-empty array of numbers");
  std::vector<double> out;
  for (std::size_t i = 0; i < j.size(); ++i) out.push_back(finite_number(j[i], where + "[" + std::to_string(i) + "]"));
  return out;
}

constexpr std::pair<const char*, const char*> kPalletDeviations[] = {{"design.c_mm", "design.c_deviation_mm"},
                                                                     {"design.alpha_en_deg", "design.alpha_en_deviation_deg"},
                                                                     {"design.alpha_ex_deg", "design.alpha_ex_deviation_deg"}};

std::string deviation_key_of(const std::string& pallet_key) {
  for (const auto& [given, deviation] : kPalletDeviations)
    if (pallet_key == given) return deviation;
  return "";
}

/// The material of each part in a variant of the base document, as "part material" pairs.
std::vector<std::pair<std::string, std::string>> parts_of(const json& base, const std::string& variant) {
  std::string set = variant;
  for (char& c : set) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  std::vector<std::pair<std::string, std::string>> out;
  const json* a = find_key_path(base, "materials." + set);
  for (const char* part : {"rotor", "gear2", "wheel", "pallet"})
    if (a != nullptr && a->contains(part) && a->at(part).is_string()) out.emplace_back(part, a->at(part).get<std::string>());
  return out;
}

/// Why a key of the base cannot change a run in any of the variants (docs/model.md 2.3 and 6), or
/// "" when it can: L' and the deviations only build a constructed pallet, and a density only
/// weighs the parts made of its material.
std::string inert_key_reason(const json& base, const std::string& k, const std::vector<std::string>& variants) {
  const bool given = find_key_path(base, "design.c_mm") != nullptr;
  if (given && k == "design.L_prime_mm")
    return "has no effect: the base gives the pallet (design.c_mm, alpha_en_deg, alpha_ex_deg), and L' is used only to "
           "construct it (docs/model.md 2.3); leave the three out of the base to construct the pallet in every sample";
  for (const auto& [given_key, deviation] : kPalletDeviations)
    if (given && k == deviation)
      return std::string("has no effect: a deviation applies to a constructed pallet and the base gives the pallet; put "
                         "the tolerance on ") + given_key;
  const std::string prefix = "materials.densities.";
  if (k.rfind(prefix, 0) != 0) return "";
  const std::string material = k.substr(prefix.size());
  std::string used;
  for (const std::string& v : variants)
    for (const auto& [part, m] : parts_of(base, v)) {
      if (m == material) return "";
      used += (used.empty() ? "" : ", ") + v + " " + part + " " + m;
    }
  return "has no effect: no part is made of " + material + " in the variants run (" + used + ")";
}

/// The rotor's fixed fraction f weighs the rotor by k1 = f + (1 - f) rho / rho_nominal (docs/model.md
/// 6): when that ratio is 1 and the rotor's density is not an input too, f changes nothing.
void check_rotor_fraction_acts(const json& base, const std::string& W, const std::vector<std::string>& variants,
                               const UqOptions& o) {
  const std::string key = "materials.rotor_fixed_fraction";
  const auto input = std::find_if(o.inputs.begin(), o.inputs.end(), [&](const uq::UncertainInput& in) { return in.key == key; });
  if (input == o.inputs.end()) return;
  const MaterialSet nominal;
  const json* reference = find_key_path(base, "materials.reference.rotor");
  for (const std::string& v : variants)
    for (const auto& [part, m] : parts_of(base, v)) {
      if (part != "rotor") continue;
      const std::string density_key = "materials.densities." + m;
      const bool varied = std::any_of(o.inputs.begin(), o.inputs.end(), [&](const uq::UncertainInput& in) { return in.key == density_key; });
      const json* rho = find_key_path(base, density_key);
      if (varied || rho == nullptr || reference == nullptr || !reference->is_string()) return;
      try {
        if (rho->get<double>() != nominal_density_of(nominal, reference->get<std::string>())) return;
      } catch (const std::invalid_argument&) {
        return;  // an unknown reference material is the base check's to report
      }
    }
  const std::size_t i = static_cast<std::size_t>(input - o.inputs.begin());
  reject(W + ": inputs[" + std::to_string(i) + "].key", key,
         "has no effect: the rotor's density equals the nominal density of its reference material, so k1 = f + (1 - f) = 1 "
         "for every f (docs/model.md 6); vary the rotor material's density too");
}

/// "" when every value the marginal spec can draw is a valid value of key, else why not
/// (check_values_in_range): a bounded support (uniform, triangular, truncated normal, discrete) is
/// checked at its ends, an unbounded one (normal, lognormal) at its 1e-9 and 1 - 1e-9 quantiles,
/// beyond which fewer than one point in a billion falls. Otherwise a sample would run points that
/// are invalid inputs (or infinite) and count them as failures.
std::string reach_outside_range(const std::string& key, const uq::DistributionSpec& spec) {
  constexpr double kTail = 1e-9;
  switch (spec.kind) {
    case uq::DistributionKind::Uniform:
    case uq::DistributionKind::Triangular:
    case uq::DistributionKind::TruncatedNormal:
      return check_values_in_range(key, spec.lower, "its support's lower end", spec.upper, "its support's upper end");
    case uq::DistributionKind::Discrete:
      return check_values_in_range(key, spec.values.front(), "its smallest value", spec.values.back(), "its largest value");
    case uq::DistributionKind::Normal:
    case uq::DistributionKind::Lognormal: {
      const uq::Distribution d(spec);
      return check_values_in_range(key, d.quantile(kTail), "its " + shortest(kTail) + " quantile", d.quantile(1 - kTail),
                                   "its 1 - " + shortest(kTail) + " quantile");
    }
  }
  return "";
}

/// One uncertain input: {key, distribution, and the distribution's parameters}. The centre of a
/// normal, truncated normal or lognormal defaults to the base value; a normal may give its spread
/// as tolerance_3sigma (the tolerance of a drawing, read as three standard deviations).
void parse_input(const json& v, const std::string& w, const json& base, const std::vector<std::string>& variants, UqOptions& o) {
  if (!v.is_object()) reject(w, v, "must be an object {key, distribution, ...}");
  const json& key = required(v, "key", w);
  if (!key.is_string()) reject(w + ".key", key, "must be a dotted key of the simulate document such as design.b_mm");
  const std::string k = key.get<std::string>();
  const std::string section = k.substr(0, k.find('.'));
  if (k.find('.') == std::string::npos || !kBaseSections.count(section))
    reject(w + ".key", key, "must start with design., model., train. or materials. (launch values belong to cases)");
  const json* node = find_key_path(base, k);
  if (node == nullptr) {
    std::string rule = "is not a key of the base simulate document";
    if (k == "design.c_mm" || k == "design.alpha_en_deg" || k == "design.alpha_ex_deg")
      rule += ": the base constructs its pallet from lambda and L' in every sample; put the tolerance on " +
              deviation_key_of(k) + ", a deviation of the constructed pallet (docs/model.md (M9)), or give c_mm, "
              "alpha_en_deg and alpha_ex_deg in base.design, all three";
    reject(w + ".key", key, rule);
  }
  if (const std::string why = inert_key_reason(base, k, variants); !why.empty()) reject(w + ".key", key, why);
  if (!node->is_number() || node->is_boolean())
    reject(w + ".key", key, "must name a numeric key (the base value is " + node->dump() + ")");
  for (const uq::UncertainInput& in : o.inputs)
    if (in.key == k) reject(w + ".key", key, "input declared twice");
  const bool integer = node->is_number_integer();
  const double base_value = node->get<double>();

  const json& dist = required(v, "distribution", w);
  if (!dist.is_string()) reject(w + ".distribution", dist, "must be a string");
  const auto kind = uq::parse_distribution_kind(dist.get<std::string>());
  if (!kind)
    reject(w + ".distribution", dist,
           "unknown distribution (expected uniform, normal, truncated_normal, lognormal, triangular or discrete)");
  uq::DistributionSpec spec;
  spec.kind = *kind;
  std::set<std::string> allowed = {"key", "distribution"};
  switch (*kind) {
    case uq::DistributionKind::Uniform: allowed.insert({"lower", "upper"}); break;
    case uq::DistributionKind::Normal: allowed.insert({"mean", "std", "tolerance_3sigma"}); break;
    case uq::DistributionKind::TruncatedNormal: allowed.insert({"mean", "std", "tolerance_3sigma", "lower", "upper"}); break;
    case uq::DistributionKind::Lognormal: allowed.insert({"mean", "std"}); break;
    case uq::DistributionKind::Triangular: allowed.insert({"lower", "mode", "upper"}); break;
    case uq::DistributionKind::Discrete: allowed.insert({"values", "weights"}); break;
  }
  for (const auto& [name, x] : v.items())
    if (!allowed.count(name)) reject(w + "." + name, x, "not a parameter of a " + dist.get<std::string>() + " distribution");
  auto number = [&](const char* name) { return finite_number(required(v, name, w), w + "." + name); };
  const bool centred = *kind == uq::DistributionKind::Normal || *kind == uq::DistributionKind::TruncatedNormal ||
                       *kind == uq::DistributionKind::Lognormal;
  if (centred) {
    spec.mean = v.contains("mean") ? number("mean") : base_value;
    if (v.contains("std") && v.contains("tolerance_3sigma")) reject(w + ".tolerance_3sigma", v.at("tolerance_3sigma"), "give std or tolerance_3sigma, not both");
    if (v.contains("tolerance_3sigma")) {
      const double t = number("tolerance_3sigma");
      if (!(t > 0)) reject(w + ".tolerance_3sigma", v.at("tolerance_3sigma"), "must be > 0");
      spec.std = t / 3.0;
    } else {
      spec.std = number("std");
    }
  }
  if (allowed.count("lower")) spec.lower = number("lower");
  if (allowed.count("upper")) spec.upper = number("upper");
  if (allowed.count("mode")) spec.mode = number("mode");
  if (*kind == uq::DistributionKind::Discrete) {
    spec.values = number_array(required(v, "values", w), w + ".values");
    spec.weights = v.contains("weights") ? number_array(v.at("weights"), w + ".weights") : std::vector<double>(spec.values.size(), 1.0);
  }
  if (const auto message = spec.validate()) throw InputError(w + "." + *message);
  if (integer) {
    if (*kind != uq::DistributionKind::Discrete)
      reject(w + ".distribution", dist, "the key " + k + " holds an integer: it takes a discrete distribution of integer values");
    // A sampled value is written back as an integer, which the simulate document reads as a
    // 32-bit int (io/config_json) and checks against the key's plausible range: a value outside
    // either would make every point that draws it an invalid input, so it is refused here.
    double lo = std::numeric_limits<int>::min(), hi = std::numeric_limits<int>::max();
    std::string range = "a 32-bit int";
    for (const PlausibleRange& r : plausible_ranges())
      if (k == r.key) {
        lo = std::max(lo, std::ceil(r.min));
        hi = std::min(hi, std::floor(r.max));
        range = "the plausible range of " + k + ", README \"Input document\"";
      }
    for (std::size_t i = 0; i < spec.values.size(); ++i) {
      const double x = spec.values[i];
      if (!(x == std::round(x) && x >= lo && x <= hi))
        reject(w + ".values[" + std::to_string(i) + "]", v.at("values")[i],
               "the key " + k + " holds an integer: each value must be a whole number from " + std::to_string(static_cast<long long>(lo)) + " to " +
                   std::to_string(static_cast<long long>(hi)) + " (" +
                   range + ")");
    }
  }
  if (const std::string why = reach_outside_range(k, spec); !why.empty()) reject(w, v, why);
  o.inputs.push_back({k, spec});
  o.base_values.push_back(base_value);
  o.integer_input.push_back(integer);
}

Eigen::MatrixXd parse_correlation(const json& c, const std::string& w, std::size_t d) {
  if (!c.is_array() || c.size() != d) reject(w, c, "must be a " + std::to_string(d) + " x " + std::to_string(d) + " matrix (one row per input)");
  Eigen::MatrixXd r(d, d);
  for (std::size_t i = 0; i < d; ++i) {
    const std::string wi = w + "[" + std::to_string(i) + "]";
    if (!c[i].is_array() || c[i].size() != d) reject(wi, c[i], "must be a row of " + std::to_string(d) + " numbers");
    for (std::size_t j = 0; j < d; ++j) r(i, j) = finite_number(c[i][j], wi + "[" + std::to_string(j) + "]");
  }
  return r;
}

void parse_method(const json& m, const std::string& w, UqOptions& o) {
  if (!m.is_object()) reject(w, m, "must be an object {name, ...}");
  const json& name = required(m, "name", w);
  const std::string n = name.is_string() ? name.get<std::string>() : "";
  std::set<std::string> allowed = {"name", "seed"};
  if (n == "monte_carlo" || n == "lhs" || n == "sobol") {
    o.method = n == "monte_carlo" ? UqMethod::MonteCarlo : n == "lhs" ? UqMethod::Lhs : UqMethod::Sobol;
    allowed.insert({"samples", "replicates"});
  } else if (n == "subset") {
    o.method = UqMethod::Subset;
    allowed.insert({"samples_per_level", "p0", "max_levels", "proposal_std"});
  } else if (n == "sensitivity") {
    o.method = UqMethod::Sensitivity;
    allowed.insert({"samples", "bootstrap"});
  } else if (n == "corners") {
    o.method = UqMethod::Corners;
    allowed.insert({"mode", "sigmas"});
  } else {
    reject(w + ".name", name, "must be \"monte_carlo\", \"lhs\", \"sobol\", \"subset\", \"sensitivity\" or \"corners\"");
  }
  for (const auto& [k, v] : m.items())
    if (!allowed.count(k)) reject(w + "." + k, v, "not a setting of the method " + n);
  if (m.contains("seed")) o.seed = integer_in(m.at("seed"), w + ".seed", 0, std::numeric_limits<std::uint64_t>::max());
  if (allowed.count("samples")) o.samples = integer_in(required(m, "samples", w), w + ".samples", o.method == UqMethod::Sensitivity ? 2 : 1, 1000000);
  if (m.contains("replicates")) o.replicates = integer_in(m.at("replicates"), w + ".replicates", 1, 1000);
  if (m.contains("bootstrap")) o.bootstrap = integer_in(m.at("bootstrap"), w + ".bootstrap", 100, 100000);
  if (o.method == UqMethod::Subset) {
    if (m.contains("samples_per_level")) o.subset.samples_per_level = integer_in(m.at("samples_per_level"), w + ".samples_per_level", 10, 1000000);
    if (m.contains("p0")) o.subset.p0 = finite_number(m.at("p0"), w + ".p0");
    if (m.contains("max_levels")) o.subset.max_levels = integer_in(m.at("max_levels"), w + ".max_levels", 1, 100);
    if (m.contains("proposal_std")) o.subset.proposal_std = finite_number(m.at("proposal_std"), w + ".proposal_std");
    o.subset.seed = o.seed;
    if (const auto message = o.subset.validate()) throw InputError(w + "." + *message);
  }
  if (o.method == UqMethod::Corners) {
    if (m.contains("mode")) {
      const json& mode = m.at("mode");
      if (mode != "vertices" && mode != "one_at_a_time") reject(w + ".mode", mode, "must be \"vertices\" or \"one_at_a_time\"");
      o.corners_one_at_a_time = mode == "one_at_a_time";
    }
    if (m.contains("sigmas")) {
      o.corners_sigmas = finite_number(m.at("sigmas"), w + ".sigmas");
      if (!(o.corners_sigmas > 0 && o.corners_sigmas <= 10)) reject(w + ".sigmas", m.at("sigmas"), "must be in (0, 10]");
    }
  }
}

}  // namespace

void load_uq_inputs(const json& inputs, const json* correlation, const std::string& W, const json& base, UqOptions& o,
                    const std::vector<std::string>& variants) {
  if (!inputs.is_array() || inputs.empty() || inputs.size() > 64) reject(W + ": inputs", inputs, "must be an array of 1 to 64 uncertain inputs");
  std::vector<std::string> run_in = variants;
  if (const json* v = find_key_path(base, "design.variant"); run_in.empty() && v != nullptr && v->is_string())
    run_in.push_back(v->get<std::string>());
  for (std::size_t i = 0; i < inputs.size(); ++i) parse_input(inputs[i], W + ": inputs[" + std::to_string(i) + "]", base, run_in, o);
  check_rotor_fraction_acts(base, W, run_in, o);
  if (correlation != nullptr) o.correlation = parse_correlation(*correlation, W + ": correlation", o.inputs.size());
  try {
    (void)uq::InputModel(o.inputs, o.correlation);
  } catch (const std::invalid_argument& e) {
    // The model names the correlation entry ("correlation[i][j]: ...") or the input key.
    const std::string what = e.what();
    throw InputError(W + ": " + (what.rfind("correlation", 0) == 0 ? "" : "inputs: ") + what);
  }
}

std::pair<double, double> corner_box(const uq::Distribution& d, double sigmas) {
  double lo = d.support_lower(), hi = d.support_upper();
  if (!std::isfinite(lo)) lo = d.mean() - sigmas * d.stddev();
  if (!std::isfinite(hi)) hi = d.mean() + sigmas * d.stddev();
  return {lo, hi};
}

namespace {

/// The base document: the defaults, then an optimization's best design, then the file's base.
json uq_base(const json& doc, const std::string& W) {
  json base = default_input_json();
  base.erase("launch");
  if (doc.contains("base_from")) {
    const json& from = doc.at("base_from");
    if (!from.is_string()) reject(W + ": base_from", from, "must be the path of an optimization's best.json, relative to the uq file");
    const std::string best_path = (std::filesystem::path(W).parent_path() / from.get<std::string>()).string();
    const json best = read_input_file(best_path);
    const json* bi = find_key_path(best, "input.base_input");
    if (bi == nullptr || !bi->is_object()) throw InputError(best_path + ": input.base_input: value missing: required (a best.json of sadfor optimize)");
    // The design with its construction inputs: lambda and L' keep building the pallet in every
    // sample, and c and the angles take tolerances as its deviations (docs/model.md (M9)).
    for (const auto& [k, v] : bi->items())
      if (kBaseSections.count(k)) base[k] = v;
  }
  if (doc.contains("base")) {
    const json& b = doc.at("base");
    if (!b.is_object()) reject(W + ": base", b, "must be an object of simulate sections");
    for (const auto& [k, v] : b.items()) {
      if (!kBaseSections.count(k)) reject(W + ": base." + k, v, "unknown section (expected one of design, model, train, materials; launch values belong to cases)");
      if (!v.is_object()) reject(W + ": base." + k, v, "must be an object");
      overlay(base[k], v);
    }
  }
  add_pallet_deviation_keys(base);
  return base;
}

/// The launch cases, each checked against the base design at once so that a bad base is reported
/// under the first case it fails in.
void load_uq_cases(const json& doc, const std::string& W, UqOptions& o) {
  const json& cases = required(doc, "cases", W + ":");
  if (!cases.is_array() || cases.empty() || cases.size() > 100) reject(W + ": cases", cases, "must be an array of 1 to 100 launch cases {name, launch}");
  std::set<std::string> names;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const std::string w = W + ": cases[" + std::to_string(i) + "]";
    const json& c = cases[i];
    only_keys(c, w, {"name", "launch"});
    const json& cn = required(c, "name", w);
    if (!cn.is_string() || cn.get<std::string>().empty()) reject(w + ".name", cn, "must be a non-empty string");
    if (!names.insert(cn.get<std::string>()).second) reject(w + ".name", cn, "case name used twice");
    const json& launch = required(c, "launch", w);
    if (!launch.is_object()) reject(w + ".launch", launch, "must be an object");
    const json& cal = required(launch, "caliber_mm", w + ".launch");
    const double caliber = finite_number(cal, w + ".launch.caliber_mm");
    if (!(caliber > 0)) reject(w + ".launch.caliber_mm", cal, "must be > 0 (the requirement is in calibres)");
    json run = o.base;
    run["launch"] = launch;
    try {
      (void)checked_input(run);
    } catch (const InputError& e) {
      throw InputError(W + ": base design in case \"" + cn.get<std::string>() + "\": " + e.what());
    }
    o.cases.push_back({cn.get<std::string>(), launch, caliber});
  }
}

void load_uq_requirement(const json& doc, const std::string& W, UqOptions& o) {
  const std::string wr = W + ": requirement";
  const json& req = required(doc, "requirement", W + ":");
  only_keys(req, wr, {"min_calibers", "margin_fraction", "margin", "max_calibers"});
  o.requirement.min_calibers = number_in(required(req, "min_calibers", wr), wr + ".min_calibers", {0, kMaxCalibers, true});
  // "margin" is the name README.md documents for uq files; margin_fraction says what it is.
  if (req.contains("margin") && req.contains("margin_fraction"))
    reject(wr + ".margin", req.at("margin"), "give margin_fraction or its older name margin, not both");
  if (const char* k = req.contains("margin_fraction") ? "margin_fraction" : req.contains("margin") ? "margin" : nullptr) {
    o.requirement.margin_fraction = finite_number(req.at(k), wr + "." + k);
    if (!(o.requirement.margin_fraction >= 0 && o.requirement.margin_fraction < 1))
      reject(wr + "." + k, req.at(k), "must be in [0, 1) (a fraction of min_calibers)");
  }
  if (req.contains("max_calibers")) {
    o.requirement.max_calibers = number_in(req.at("max_calibers"), wr + ".max_calibers",
                                           {o.requirement.threshold_calibers(), kMaxCalibers, true, false, "above min_calibers (1 + margin_fraction)"});
  }
}

/// The points the method evaluates under each case, at their most; the vertices of more than 16
/// inputs are rejected here, before anything is planned.
std::size_t planned_points(const UqOptions& o, const std::string& W) {
  const std::size_t d = o.inputs.size();
  switch (o.method) {
    case UqMethod::MonteCarlo:
    case UqMethod::Lhs:
    case UqMethod::Sobol: return o.samples * o.replicates;
    case UqMethod::Subset: {
      // Every run (per case, plus the worst case of several, for each event) at its largest.
      const std::size_t runs = (o.requirement.max_calibers ? 2 : 1) * (o.cases.size() > 1 ? 2 : 1);
      return o.subset.samples_per_level * (1 + o.subset.max_levels) * runs;
    }
    case UqMethod::Sensitivity: return o.samples * (d + 2);
    case UqMethod::Corners:
      if (o.corners_one_at_a_time) return 2 * d + 1;
      if (d > 16) reject(W + ": method.mode", "vertices", "2^" + std::to_string(d) + " vertices: at most 16 inputs (65536 vertices); use \"one_at_a_time\"");
      return std::size_t{1} << d;
  }
  return 0;
}

/// The settings a method cannot use, the inputs the Sobol sequence cannot span and a run larger
/// than the work bound (kMaxSimulations, io/doc_rules.h).
void check_method_fit(const json& doc, const std::string& W, const UqOptions& o, std::size_t points) {
  const std::size_t d = o.inputs.size();
  if (o.method == UqMethod::Sensitivity && o.correlation.size() != 0)
    reject(W + ": correlation", doc.at("correlation"), "the Saltelli estimators assume independent inputs: sensitivity takes no correlation");
  // The corners are the box of the marginals, drawn from nothing: a correlation or a seed would
  // change nothing in them.
  if (o.method == UqMethod::Corners && o.correlation.size() != 0)
    reject(W + ": correlation", doc.at("correlation"), "corners span the box of each input's marginal alone: corners takes no correlation");
  if (o.method == UqMethod::Corners && doc.at("method").contains("seed"))
    reject(W + ": method.seed", doc.at("method").at("seed"), "corners draw no random numbers: corners takes no seed");
  if (o.method == UqMethod::Sobol || o.method == UqMethod::Sensitivity) {
    try {
      (void)uq::unit_sample(uq::SamplingMethod::Sobol, 1, o.method == UqMethod::Sobol ? d : 2 * d, 0, 0);
    } catch (const std::invalid_argument& e) {
      reject(W + ": inputs", std::to_string(d) + " inputs", std::string("too many for the Sobol sequence: ") + e.what());
    }
  }
  check_work_bound(W + ": method", doc.at("method"), "uq run", static_cast<double>(points) * static_cast<double>(o.cases.size()),
                   "points x cases");
}

}  // namespace

namespace {

/// Model-form uncertainty: every launch case runs under every listed impact law, as the case
/// "NAME [LAW]" (law-major), each checked against the base design under its law. The requirement
/// then has to hold under every law (all_cases is their union).
void expand_impact_laws(const json& laws, const std::string& W, UqOptions& o) {
  const std::string w = W + ": impact_laws";
  const std::vector<std::string> list = impact_law_list(laws, w);
  std::vector<UqCase> expanded;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const std::string wi = w + "[" + std::to_string(i) + "]";
    const std::string& law = list[i];
    for (const UqCase& c : o.cases) {
      UqCase lc = c;
      lc.name = case_under_law(c.name, law);
      lc.model["impact_law"] = law;
      json run = o.base;
      run["launch"] = c.launch;
      run["model"]["impact_law"] = law;
      try {
        (void)checked_input(run);
      } catch (const InputError& e) {
        throw InputError(wi + ": case \"" + c.name + "\": " + e.what());
      }
      expanded.push_back(std::move(lc));
    }
  }
  o.cases = std::move(expanded);
}

}  // namespace

UqOptions load_uq_options(const std::string& path, const std::atomic<bool>* cancel) {
  UqOptions o;
  o.file = path;
  const std::string& W = path;
  json doc = read_input_file(path, cancel);
  if (!doc.is_object()) reject(W, doc, "a uq file must be a JSON object");
  for (const auto& [k, v] : doc.items())
    if (!kTopKeys.count(k)) reject(child_path(W + ":", k), v, "unknown key");
  const DocumentHead head = document_head(doc, W);
  o.name = head.name;
  o.title = head.title;
  o.note = head.note;
  o.base = uq_base(doc, W);
  load_uq_cases(doc, W, o);
  if (doc.contains("impact_laws")) expand_impact_laws(doc.at("impact_laws"), W, o);
  load_uq_requirement(doc, W, o);
  load_uq_inputs(required(doc, "inputs", W + ":"), doc.contains("correlation") ? &doc.at("correlation") : nullptr, W, o.base, o);
  parse_method(required(doc, "method", W + ":"), W + ": method", o);
  check_method_fit(doc, W, o, planned_points(o, W));
  o.doc = std::move(doc);
  return o;
}

namespace {

/// Thrown out of a batch when the interrupt flag stopped it; run_uq turns it into interrupted.
struct Interrupted {};

/// A batch task's string for a run abandoned by the interrupt (besides 'I', 'L' and 'N').
constexpr char kCancelled = 'C';

/// Runs batches of points under chosen cases through the one evaluator (cluster::distributed_map:
/// the ranks of a distributed run share each batch) and the crash-safe log, which rank 0 writes.
class BatchRunner {
 public:
  BatchRunner(const UqOptions& o, const cluster::Session& session, cluster::SharedLog& log, const LoggedRunOptions& ro, UqRun& run,
              std::size_t planned)
      : o_(o), session_(session), log_(log), run_(run), messages_(run), progress_("uq " + o.name, planned, ro.progress && session.root()) {
    mo_.evaluator.threads = ro.threads;
    mo_.evaluator.cancel = ro.cancel;
    // Subset simulation picks its next level's seeds from this one's results, on every rank; the
    // other methods need the results on rank 0 only.
    mo_.results_on_every_rank = o.method == UqMethod::Subset;
    run_.threads = opt::resolved_threads(mo_.evaluator) * session.size();
    // In one process the interrupt also abandons the runs in flight (RunOptions::cancel). Across
    // ranks a run abandoned on one rank would break the exchange of results: there they finish.
    if (!session.distributed()) run_options_.cancel = ro.cancel;
  }

  /// Evaluates every x under each of cases; returns the index of the first new evaluation. The
  /// evaluations of point j under cases[c] are at first + j * cases.size() + c.
  std::size_t evaluate(const std::vector<std::vector<double>>& xs, const std::vector<std::size_t>& cases, std::size_t group,
                       std::size_t run_id) {
    const std::size_t first = run_.evaluations.size();
    for (const auto& x : xs) {
      const std::size_t point = run_.points++;
      for (std::size_t c : cases) {
        run_.xs.insert(run_.xs.end(), x.begin(), x.end());
        UqEvaluation e;
        e.point = static_cast<std::uint32_t>(point);
        e.case_index = static_cast<std::uint32_t>(c);
        e.group = static_cast<std::uint32_t>(group);
        e.run = static_cast<std::uint32_t>(run_id);
        run_.evaluations.push_back(std::move(e));
      }
    }
    const std::size_t n = run_.evaluations.size() - first;
    // An evaluation travels as a tag: 'I' (invalid input), 'L' (replayed from the log) or 'N'
    // (simulated now; its log record is emitted at once and rank 0 appends it). The rank that ran
    // it fills its UqEvaluation at once; only where another rank needs the evaluation (rank 0, or
    // every rank for subset simulation) does the tag carry it: the message after 'I', else
    // {"key", "result"}, whose decoding restores the result bit for bit (as --resume does). A tag
    // alone is a short string: a batch of 2e6 keeps no record text.
    const bool ship = session_.distributed() && (!session_.root() || mo_.results_on_every_rank);
    std::vector<char> here(n, 0);
    const cluster::MapResult m = cluster::distributed_map(
        session_, n,
        [&](std::size_t j, cluster::TaskContext& ctx) {
          UqEvaluation& e = run_.evaluations[first + j];
          here[j] = 1;
          json doc = o_.base;
          overlay(doc["model"], o_.cases[e.case_index].model);
          const std::span<const double> x = run_.x(e);
          for (std::size_t i = 0; i < o_.inputs.size(); ++i) {
            const json value = o_.integer_input[i] ? json(static_cast<long long>(std::llround(x[i]))) : json(x[i]);
            set_key_path(doc, o_.inputs[i].key, value, o_.inputs[i].key);
          }
          doc["launch"] = o_.cases[e.case_index].launch;
          SimulationInput in;
          try {
            in = checked_input(doc);
          } catch (const InputError& err) {
            e.invalid_input = true;
            e.message = messages_.id(err.what());
            return ship ? "I" + std::string(err.what()) : std::string("I");
          }
          const std::string input_doc = input_to_json(in).dump();
          const std::string key = opt::evaluation_key(input_doc);
          std::optional<SimulationResult> found = log_.find(input_doc);
          const bool logged = found.has_value();
          SimulationResult result;
          try {
            result = logged ? std::move(*found) : simulate(in, run_options_);
          } catch (const SimulationCancelled&) {
            return std::string(1, kCancelled);  // no result: neither logged nor counted
          }
          e.key = evaluation_key_number(key);
          e.result = UqOutcome::of(result);
          e.message = messages_.id(result.message);
          if (!logged) ctx.emit(opt::EvaluationLog::record_line(input_doc, result));
          const char tag = logged ? 'L' : 'N';
          if (!ship) return std::string(1, tag);
          return tag + json{{"key", key}, {"result", opt::summary_to_json(result)}}.dump();
        },
        mo_, [&](std::size_t, const std::string&) { progress_.tick(); },
        [&](const std::string& record) { log_.append_line(record); });
    std::vector<char> decode(n, 0);
    bool cancelled = false;
    for (std::size_t j = 0; j < n; ++j) {
      decode[j] = m.present[j] && !here[j] && !m.results[j].empty();
      cancelled = cancelled || (m.present[j] && m.results[j] == std::string(1, kCancelled));
    }
    // The keys of the records other ranks reused: rank 0 notes them for the audit below (its own
    // lookups are noted by the log itself).
    std::vector<std::string> shipped_reused(n);
    opt::EvaluatorOptions eo;
    eo.threads = mo_.evaluator.threads;
    opt::for_each_index(n, eo, [&](std::size_t j) {
      if (!decode[j]) return;
      UqEvaluation& e = run_.evaluations[first + j];
      const std::string& r = m.results[j];
      if (r[0] == 'I') {
        e.invalid_input = true;
        e.message = messages_.id(r.substr(1));
        return;
      }
      const json record = json::parse(r.begin() + 1, r.end());
      const std::string& key = record.at("key").get_ref<const std::string&>();
      e.key = evaluation_key_number(key);
      if (r[0] == 'L') shipped_reused[j] = key;
      const SimulationResult result = opt::summary_from_json(record.at("result"));
      e.result = UqOutcome::of(result);
      e.message = messages_.id(result.message);
    });
    if (session_.root()) {
      for (std::size_t j = 0; j < n; ++j) {
        if (!m.present[j] || m.results[j][0] == 'I' || m.results[j][0] == kCancelled) continue;
        const bool reused = m.results[j][0] == 'L';
        ++(reused ? run_.reused : run_.ran);
        // A record another rank replayed counts for the audit as one rank 0 found.
        if (reused && !shipped_reused[j].empty()) log_.note_reused(shipped_reused[j]);
      }
    }
    if (cancelled || m.cancelled || m.ran < n) throw Interrupted{};
    return first;
  }

  void finish() { progress_.finish(); }

 private:
  const UqOptions& o_;
  const cluster::Session& session_;
  cluster::SharedLog& log_;
  UqRun& run_;
  MessageTable messages_;
  Progress progress_;
  cluster::MapOptions mo_;
  RunOptions run_options_;  ///< the simulations' options: the cancel flag in one process
};

std::vector<std::size_t> all_cases(const UqOptions& o) {
  std::vector<std::size_t> c(o.cases.size());
  for (std::size_t i = 0; i < c.size(); ++i) c[i] = i;
  return c;
}

/// Limit state of one evaluation for an event (docs/uq.md): early g = s/d - min (1 + margin_fraction)
/// for a regular arming, -inf for a run whose escapement failed (runaway, tooth skip: certain early
/// failure), the largest finite double for a dud or an invalid run (not early: counted apart); late
/// g = max - s/d for a regular arming and the largest finite double for every other run (subset
/// simulation takes -inf as certain failure but no +inf).
double limit_state(const UqEvaluation& e, const UqOptions& o, const std::string& event) {
  constexpr double kNever = std::numeric_limits<double>::max();
  if (!e.armed()) {
    const bool early = event == "early" && failure_mode_of(o, e) == uq::FailureMode::Early;
    return early ? -std::numeric_limits<double>::infinity() : kNever;
  }
  const double s_cal = e.result.safety_distance_m * 1000.0 / o.cases[e.case_index].caliber_mm;
  return event == "early" ? s_cal - o.requirement.threshold_calibers() : *o.requirement.max_calibers - s_cal;
}

/// Evaluates n points, point(i) for i in [0, n), under cases in group as batches of at most
/// kChunkPoints points: the same evaluations in the same order as one batch, but a batch's
/// points and result strings are held for one chunk only.
void evaluate_in_chunks(BatchRunner& runner, std::size_t n, const std::function<std::vector<double>(std::size_t)>& point,
                        const std::vector<std::size_t>& cases, std::size_t group) {
  constexpr std::size_t kChunkPoints = std::size_t{1} << 16;
  for (std::size_t begin = 0; begin < n; begin += kChunkPoints) {
    std::vector<std::vector<double>> xs;
    for (std::size_t i = begin; i < std::min(n, begin + kChunkPoints); ++i) xs.push_back(point(i));
    runner.evaluate(xs, cases, group, 0);
  }
}

}  // namespace

uq::ArmingWindow UqRequirement::window(double caliber_mm) const {
  uq::ArmingWindow w;
  w.min_m = threshold_calibers() * caliber_mm / 1000.0;
  if (max_calibers) w.max_m = *max_calibers * caliber_mm / 1000.0;
  return w;
}

UqOutcome UqOutcome::of(const SimulationResult& r) {
  UqOutcome u;
  u.status = r.status;
  u.tooth_skips = r.tooth_skips;
  u.cycles = r.cycles;
  u.arming_time_s = r.arming_time_s;
  u.revolutions_to_arm = r.revolutions_to_arm;
  u.safety_distance_m = r.safety_distance_m;
  u.engagement_margin_mm = r.engagement_margin_mm;
  u.double_contact_clearance_mm = r.double_contact_clearance_mm;
  return u;
}

MessageTable::MessageTable(UqRun& run) : messages_(run.messages) {
  for (std::size_t i = 0; i < messages_.size(); ++i) ids_.emplace(messages_[i], static_cast<std::uint32_t>(i));
}

std::uint32_t MessageTable::id(const std::string& m) {
  const std::lock_guard<std::mutex> lock(mutex_);
  const auto [it, added] = ids_.emplace(m, static_cast<std::uint32_t>(messages_.size()));
  if (added) messages_.push_back(m);
  return it->second;
}

std::uint64_t evaluation_key_number(const std::string& hex) { return std::stoull(hex, nullptr, 16); }

std::string UqEvaluation::status() const { return invalid_input ? kInvalidInput : sadfor::to_string(result.status); }

uq::FailureMode failure_mode_of(const UqOptions& o, const UqEvaluation& e) {
  if (e.invalid_input) return uq::FailureMode::Invalid;
  return uq::failure_mode(e.result.status, e.result.safety_distance_m, o.requirement.window(o.cases[e.case_index].caliber_mm));
}

UqRun run_uq(const UqOptions& o, const std::string& out_dir, const LoggedRunOptions& opt) {
  UqRun run;
  const auto t0 = std::chrono::steady_clock::now();
  const cluster::Session one_process;
  const cluster::Session& session = opt.session != nullptr ? *opt.session : one_process;
  if (session.root()) make_output_directories(out_dir);
  const LogLocation log_at(path_in(out_dir, "evaluations.log"), session.root());
  cluster::SharedLog log(session, log_at.dir_fd(), log_at.name(), log_at.path(), opt.resume, log_base_document());
  const uq::InputModel model(o.inputs, o.correlation);
  const std::size_t d = model.dim();
  const std::vector<std::size_t> every_case = all_cases(o);
  std::size_t planned = 0;
  switch (o.method) {
    case UqMethod::MonteCarlo:
    case UqMethod::Lhs:
    case UqMethod::Sobol: planned = o.samples * o.replicates * o.cases.size(); break;
    case UqMethod::Sensitivity: planned = o.samples * (d + 2) * o.cases.size(); break;
    case UqMethod::Corners: planned = (o.corners_one_at_a_time ? 2 * d + 1 : std::size_t{1} << d) * o.cases.size(); break;
    case UqMethod::Subset: planned = 0; break;  // unknown in advance: levels end when the failure domain is reached
  }
  run.dim = d;
  run.evaluations.reserve(planned);
  run.xs.reserve(planned * d);
  BatchRunner runner(o, session, log, opt, run, planned);
  try {
    switch (o.method) {
      case UqMethod::MonteCarlo:
      case UqMethod::Lhs:
      case UqMethod::Sobol: {
        const uq::SamplingMethod sm = o.method == UqMethod::MonteCarlo ? uq::SamplingMethod::MonteCarlo
                                      : o.method == UqMethod::Lhs      ? uq::SamplingMethod::LatinHypercube
                                                                       : uq::SamplingMethod::Sobol;
        for (std::size_t r = 0; r < o.replicates; ++r) {
          const std::vector<std::vector<double>> units = uq::unit_sample(sm, o.samples, d, o.seed, r);
          evaluate_in_chunks(runner, units.size(), [&](std::size_t i) { return model.from_unit(units[i]); }, every_case, r);
        }
        break;
      }
      case UqMethod::Sensitivity: {
        const uq::SaltelliDesign design = uq::saltelli_design(o.samples, d, o.seed);
        for (std::size_t b = 0; b < d + 2; ++b)
          evaluate_in_chunks(runner, o.samples, [&](std::size_t i) { return model.from_unit(design.points[b * o.samples + i]); },
                             every_case, b);
        break;
      }
      case UqMethod::Corners: {
        std::vector<double> lo, hi, centre;
        for (std::size_t i = 0; i < d; ++i) {
          const auto [a, b] = corner_box(model.marginal(i), o.corners_sigmas);
          lo.push_back(a);
          hi.push_back(b);
          centre.push_back(o.base_values[i]);
        }
        run.corner_points = o.corners_one_at_a_time ? uq::one_at_a_time(centre, lo, hi) : uq::box_vertices(lo, hi);
        runner.evaluate(run.corner_points, every_case, 0, 0);
        break;
      }
      case UqMethod::Subset: {
        // One run per case and, with several cases, one on the worst case (g the minimum over
        // cases); each for early and, when a maximum is set, for late.
        std::vector<std::optional<std::size_t>> targets;
        for (std::size_t c = 0; c < o.cases.size(); ++c) targets.emplace_back(c);
        if (o.cases.size() > 1) targets.emplace_back(std::nullopt);
        std::vector<std::string> events = {"early"};
        if (o.requirement.max_calibers) events.push_back("late");
        for (const std::string& event : events) {
          for (const auto& target : targets) {
            const std::size_t run_id = run.subset_runs.size();
            const std::vector<std::size_t> cases = target ? std::vector<std::size_t>{*target} : every_case;
            const uq::BatchLimitState g = [&](const std::vector<std::vector<double>>& z) {
              std::vector<std::vector<double>> xs;
              for (const auto& zi : z) xs.push_back(model.from_standard_normal(zi));
              const std::size_t first = runner.evaluate(xs, cases, 0, run_id);
              std::vector<double> out(z.size());
              for (std::size_t j = 0; j < z.size(); ++j) {
                double worst = std::numeric_limits<double>::infinity();
                for (std::size_t c = 0; c < cases.size(); ++c)
                  worst = std::min(worst, limit_state(run.evaluations[first + j * cases.size() + c], o, event));
                out[j] = worst;
              }
              return out;
            };
            uq::SubsetResult res = uq::subset_simulation(d, g, o.subset);
            // The library records each point's level, in evaluation order (the order of the batches).
            std::size_t k = 0;
            for (std::size_t i = 0; i < run.evaluations.size(); ++i) {
              UqEvaluation& e = run.evaluations[i];
              if (e.run != run_id) continue;
              const std::size_t point_in_run = k / cases.size();
              if (point_in_run < res.level_of.size()) e.group = static_cast<std::uint32_t>(res.level_of[point_in_run]);
              ++k;
            }
            run.subset_runs.push_back({event, target, std::move(res)});
          }
        }
        break;
      }
    }
  } catch (const Interrupted&) {
    run.interrupted = true;
  }
  runner.finish();
  // Which records the run reuses is known only now (subset simulation chooses its next points from
  // the results); rank 0 audits them before any output.
  if (!run.interrupted && log.local() != nullptr) {
    const LogAudit audit = audit_log(*log.local(), opt);
    run.audit = audit.line;
    run.audit_report = audit.report;
    run.interrupted = audit.interrupted;
  }
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return run;
}

namespace {

/// summary.json, summary.md, samples.csv and the plots of a finished run; returns the summary lines.
std::string write_uq_run(const UqOptions& o, const UqRun& run, const std::string& out_dir, int threads) {
  const json summary = uq_summary(o, run);
  const std::vector<std::string> written = write_uq_outputs(o, run, summary, out_dir);
  // One directory holds one run's outputs: a figure that an earlier run of this study wrote and this
  // run did not (no armed run to draw, another method) is removed, not left beside the new summary.
  for (const char* plot : {"uq_histogram", "uq_cdf", "uq_scatter", "uq_sensitivity"}) {
    const std::string png = path_in(out_dir, std::string(plot) + ".png");
    if (std::find(written.begin(), written.end(), png) != written.end()) continue;
    for (const char* ext : {".png", ".svg", ".dat"}) remove_output_file(path_in(out_dir, std::string(plot) + ext));
  }
  std::string text = formatted("uq %s (%s): %s; %zu run, %zu reused from the log; %.2f s on %d thread(s)\n", o.name.c_str(),
                               to_string(o.method), uq_evaluation_count(run).c_str(), run.ran, run.reused, run.seconds, threads);
  text += run.audit;
  text += uq_console_summary(summary);
  text += "wrote";
  for (const std::string& w : written) text += " " + w;
  return text + "\n";
}

}  // namespace

CommandResult run_uq_command(const std::string& file, const std::string& out_dir, const LoggedRunOptions& opt) {
  UqOptions o;
  UqRun run;
  LoggedCommand command;
  command.name = "uq";
  command.parse = [&] { o = load_uq_options(file, opt.cancel); };
  command.plan_fingerprint = [&] {
    // The uq document and its resolved base simulate document (which may come from another file).
    return cluster::fingerprint(o.base.dump(), cluster::fingerprint(o.doc.dump() + "\n"));
  };
  command.outputs = [&] { return OutputClaim{"uq study", o.name, uq_output_names(o), ""}; };
  command.evaluate = [&](int) {
    run = run_uq(o, out_dir, opt);
    if (!run.interrupted) return CommandResult{};
    return CommandResult{CommandStatus::Interrupted, "",
                         "sadfor: interrupted: " + std::to_string(run.reused + run.ran) + " evaluations are kept in " +
                             path_in(out_dir, "evaluations.log") + "; rerun with --resume to finish\n"};
  };
  command.report = [&](int threads, CommandResult& result) {
    result.summary = write_uq_run(o, run, out_dir, threads);
    result.notice += missing_gnuplot_notice();
  };
  return run_logged(command, file, out_dir, opt);
}

}  // namespace sadfor::app
