// The interface between the program and its pagmo module (libsadfor_pagmo.so, optimizer/pagmo/).
// pagmo2 and, through it, Boost.Serialization cost about 19 M instructions and 33 MiB at every
// start (their static initialisers and relocations) although only `sadfor optimize` in Pareto mode
// runs pagmo code. So nsga2() and hypervolume() (optimizer/nsga2.h, optimizer/hypervolume.h) check
// their arguments in the program and hand the pagmo part to the module, which is loaded on first
// use (optimizer/pagmo_loader.h). Both sides are built from this header by the same build.
#pragma once

#include <cstddef>
#include <vector>

#include "optimizer/nsga2.h"

namespace sadfor::opt {

/// Raised whenever a member or its meaning changes, so that a module of another build is refused
/// instead of being called with the wrong layout.
inline constexpr int kPagmoApiVersion = 1;

struct PagmoApi {
  int api_version;
  /// nsga2() after its checks: the arguments are valid.
  std::size_t (*nsga2)(const std::vector<double>& lower, const std::vector<double>& upper, std::size_t n_objectives,
                       const std::vector<double>& penalty, const MooBatchFn& batch, const Nsga2Settings& s);
  /// pagmo's exact hypervolume of two or more objectives; every point strictly dominates reference.
  double (*hypervolume)(const std::vector<std::vector<double>>& points, const std::vector<double>& reference);
};

}  // namespace sadfor::opt

/// The module's one exported symbol.
extern "C" const sadfor::opt::PagmoApi* sadfor_pagmo_api();
