#include "optimizer/nsga2.h"

#include <charconv>
#include <cmath>
#include <stdexcept>
#include <string>

#include "optimizer/pagmo_loader.h"

namespace sadfor::opt {

void check_nsga2_settings(const Nsga2Settings& s) {
  // The value as the file gave it: an integer setting as an integer, a real one in the shortest
  // form that reads back to the same double (as io/text_format's shortest; "%f" would show 10 as
  // "10.000000" and 1e-7 as "0.000000").
  auto bad = [](const std::string& k, const std::string& value, const std::string& rule) {
    throw std::invalid_argument("nsga2." + k + ": value " + value + ": " + rule);
  };
  auto real = [](double v) {
    char buf[32];
    const auto res = std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, res.ptr);
  };
  if (s.population < 8 || s.population % 4 != 0 || s.population > 10000)
    bad("population", std::to_string(s.population), "must be a multiple of 4 from 8 to 10000");
  if (s.generations < 1 || s.generations > 10000) bad("generations", std::to_string(s.generations), "must be an integer from 1 to 10000");
  if (!(s.crossover >= 0 && s.crossover < 1)) bad("crossover", real(s.crossover), "must be in [0, 1)");
  if (!(s.eta_c >= 1 && s.eta_c < 100)) bad("eta_c", real(s.eta_c), "must be in [1, 100)");
  if (!(s.mutation >= 0 && s.mutation <= 1)) bad("mutation", real(s.mutation), "must be in [0, 1] (0: 1 / dimension)");
  if (!(s.eta_m >= 1 && s.eta_m < 100)) bad("eta_m", real(s.eta_m), "must be in [1, 100)");
}

std::size_t nsga2(const std::vector<double>& lower, const std::vector<double>& upper, std::size_t n_objectives,
                  const std::vector<double>& penalty, const MooBatchFn& batch, const Nsga2Settings& s) {
  check_nsga2_settings(s);
  if (lower.empty() || lower.size() != upper.size()) throw std::invalid_argument("nsga2: bounds of unequal or zero size");
  for (std::size_t i = 0; i < lower.size(); ++i)
    if (!(upper[i] > lower[i]) || !std::isfinite(lower[i]) || !std::isfinite(upper[i]))
      throw std::invalid_argument("nsga2: bounds must be finite with lower < upper");
  if (n_objectives < 2 || penalty.size() != n_objectives) throw std::invalid_argument("nsga2: two or more objectives, one penalty each");
  return pagmo_api().nsga2(lower, upper, n_objectives, penalty, batch, s);
}

}  // namespace sadfor::opt
