#include "commands/simulate/ensemble.h"

#include <cmath>
#include <random>
#include <set>

#include "io/config_json.h"
#include "io/text_format.h"
#include "optimizer/evaluator.h"

namespace sadfor::app {

namespace {

// The model's numerical settings: how the equations are solved, not what is solved.
const std::set<std::string> kNumericalModelKeys = {"abs_tol", "rel_tol", "rest_gap_nm", "max_revolutions", "rk4_step"};

nlohmann::json& at_path(nlohmann::json& doc, const std::string& key) {
  nlohmann::json* node = &doc;
  std::size_t from = 0;
  for (std::size_t dot = key.find('.'); ; dot = key.find('.', from)) {
    node = &node->at(key.substr(from, dot - from));
    if (dot == std::string::npos) return *node;
    from = dot + 1;
  }
}

std::string number_text(double x) { return shortest(x); }
std::string ratio_text(double x) { return formatted("%.2g", x); }

}  // namespace

void EnsembleOptions::validate() const {
  if (copies < 2 || copies > kMaxEnsembleCopies)
    throw InputError("--ensemble: value " + std::to_string(copies) + ": must be an integer from 2 to " +
                     std::to_string(kMaxEnsembleCopies));
  if (relative_sizes.empty()) throw InputError("ensemble.relative_sizes: value []: must name at least one size");
  for (double s : relative_sizes)
    if (!(s > 0 && s <= 1e-2))
      throw InputError("ensemble.relative_sizes: value " + number_text(s) + ": must be in (0, 0.01]");
  if (!(chaos_relative_sd > 0 && chaos_relative_sd < 1))
    throw InputError("ensemble.chaos_relative_sd: value " + number_text(chaos_relative_sd) + ": must be in (0, 1)");
}

std::vector<std::string> ensemble_keys(const nlohmann::json& doc) {
  std::vector<std::string> keys;
  for (const char* group : {"design", "launch", "model"}) {
    if (!doc.contains(group)) continue;
    for (const auto& [name, value] : doc.at(group).items()) {
      if (!value.is_number_float()) continue;
      if (std::string(group) == "model" && kNumericalModelKeys.count(name)) continue;
      keys.push_back(std::string(group) + "." + name);
    }
  }
  return keys;
}

nlohmann::json perturbed_document(const nlohmann::json& doc, const std::vector<std::string>& keys, double size,
                                  std::uint64_t seed, std::uint64_t stream) {
  // One generator per copy, seeded from (seed, stream) only: a copy is the same whatever thread
  // runs it and however many copies are asked for.
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(stream), static_cast<std::uint32_t>(stream >> 32)};
  std::mt19937_64 rng(seq);
  nlohmann::json out = doc;
  for (const std::string& key : keys) {
    const double u = static_cast<double>(rng() >> 11) * 0x1.0p-52 - 1.0;  // uniform on [-1, 1)
    nlohmann::json& x = at_path(out, key);
    x = x.get<double>() * (1.0 + size * u);
  }
  return out;
}

SampleStats sample_stats(const std::vector<double>& x) {
  SampleStats s;
  s.n = static_cast<int>(x.size());
  if (x.empty()) return s;
  double sum = 0;
  s.min = s.max = x.front();
  for (double v : x) {
    sum += v;
    s.min = std::min(s.min, v);
    s.max = std::max(s.max, v);
  }
  s.mean = sum / s.n;
  double ss = 0;
  for (double v : x) ss += (v - s.mean) * (v - s.mean);
  s.sd = s.n > 1 ? std::sqrt(ss / (s.n - 1)) : 0.0;
  return s;
}

namespace {

struct CopyOutcome {
  std::string status;
  std::optional<std::string> invalid;
  double t_s = 0, s_m = 0;
};

CopyOutcome run_copy(const nlohmann::json& doc) {
  CopyOutcome c;
  SimulationInput in;
  try {
    in = checked_input(doc);
  } catch (const InputError& e) {
    c.status = "invalid_input";
    c.invalid = e.what();
    return c;
  }
  const SimulationResult r = simulate(in);
  c.status = to_string(r.status);
  c.t_s = r.arming_time_s;
  c.s_m = r.safety_distance_m;
  return c;
}

EnsembleLevel summarise(double size, const std::vector<CopyOutcome>& copies) {
  EnsembleLevel level;
  level.relative_size = size;
  level.copies = static_cast<int>(copies.size());
  std::vector<double> t, s;
  for (const CopyOutcome& c : copies) {
    ++level.status_counts[c.status];
    if (c.invalid && !level.first_invalid) level.first_invalid = c.invalid;
    if (c.status != to_string(RunStatus::Armed)) continue;  // only a regular arming has an arming time
    t.push_back(c.t_s);
    s.push_back(c.s_m);
  }
  level.arming_time_s = sample_stats(t);
  level.safety_distance_m = sample_stats(s);
  return level;
}

std::string counts_text(const std::map<std::string, int>& counts) {
  std::string text;
  for (const auto& [status, n] : counts) text += (text.empty() ? "" : ", ") + status + " " + std::to_string(n);
  return text;
}

// A copy the input checks refuse (a perturbed value just past a limit) says nothing about the
// dynamics, so it is left out of the judgement and named in the verdict instead.
void judge(EnsembleReport& r, const EnsembleOptions& opt) {
  const EnsembleLevel& first = r.levels.front();
  const std::string size = number_text(first.relative_size);
  std::map<std::string, int> ran = first.status_counts;
  const int refused = ran.count("invalid_input") ? ran["invalid_input"] : 0;
  ran.erase("invalid_input");
  const std::string refused_text =
      refused == 0 ? "" : "; " + std::to_string(refused) + " copies were refused by the input checks";
  if (ran.size() > 1) {
    r.chaotic = true;
    r.verdict = "chaotic: at relative perturbations of " + size + " the copies end differently (" + counts_text(ran) +
                "): the input sits on a cliff or in a chaotic cell, and its single outcome is not an answer" +
                refused_text;
    return;
  }
  const SampleStats& t = first.arming_time_s;
  if (t.n < 2) {
    r.verdict = ran.empty() ? "no copy at relative perturbations of " + size + " passed the input checks"
                            : "every copy at relative perturbations of " + size + " that ran ends " + ran.begin()->first +
                                  ": no arming time to judge" + refused_text;
    return;
  }
  const double rel_sd = t.sd / std::abs(t.mean);
  r.chaotic = rel_sd > opt.chaos_relative_sd;
  r.verdict = r.chaotic ? "chaotic: at relative perturbations of " + size + " the arming time spreads by " +
                              ratio_text(rel_sd) + " (sd/mean) where a regular run moves in proportion to the "
                              "perturbation: the single arming time is one draw of this distribution, not an answer"
                        : "regular: at relative perturbations of " + size + " the arming time spreads by " +
                              ratio_text(rel_sd) + " (sd/mean), at most " + number_text(opt.chaos_relative_sd);
  r.verdict += refused_text;
}

}  // namespace

EnsembleReport run_ensemble(const nlohmann::json& doc, const EnsembleOptions& opt) {
  opt.validate();
  EnsembleReport r;
  r.keys = ensemble_keys(doc);
  if (r.keys.empty()) throw InputError("--ensemble: the input has no continuous design, launch or model value to perturb");
  const std::size_t n = static_cast<std::size_t>(opt.copies);
  std::vector<CopyOutcome> outcomes(n * opt.relative_sizes.size());
  opt::for_each_index(outcomes.size(), {}, [&](std::size_t k) {
    const double size = opt.relative_sizes[k / n];
    outcomes[k] = run_copy(perturbed_document(doc, r.keys, size, opt.seed, k));
  });
  for (std::size_t level = 0; level < opt.relative_sizes.size(); ++level)
    r.levels.push_back(summarise(opt.relative_sizes[level],
                                 {outcomes.begin() + level * n, outcomes.begin() + (level + 1) * n}));
  judge(r, opt);
  return r;
}

namespace {

nlohmann::json stats_json(const SampleStats& s) {
  return {{"n", s.n}, {"mean", s.mean}, {"sd", s.sd}, {"min", s.min}, {"max", s.max}};
}

}  // namespace

nlohmann::json ensemble_to_json(const EnsembleReport& r, const EnsembleOptions& opt) {
  nlohmann::json levels = nlohmann::json::array();
  for (const EnsembleLevel& l : r.levels) {
    nlohmann::json j = {{"relative_size", l.relative_size},
                        {"copies", l.copies},
                        {"status_counts", l.status_counts},
                        {"arming_time_s", stats_json(l.arming_time_s)},
                        {"safety_distance_m", stats_json(l.safety_distance_m)}};
    if (l.first_invalid) j["first_invalid"] = *l.first_invalid;
    levels.push_back(j);
  }
  return {{"copies", opt.copies},
          {"seed", opt.seed},
          {"chaos_relative_sd", opt.chaos_relative_sd},
          {"perturbed_keys", r.keys},
          {"levels", levels},
          {"chaotic", r.chaotic},
          {"verdict", r.verdict}};
}

}  // namespace sadfor::app
