// Loads the pagmo module (optimizer/pagmo_api.h) from the directory of the running program, once,
// when NSGA-II or the hypervolume is first needed.
#pragma once

#include "optimizer/pagmo_api.h"

namespace sadfor::opt {

/// The module's interface. Thread-safe; the first call loads it. Throws std::runtime_error naming
/// the module's path and the reason when it is missing, cannot be loaded or is of another build.
const PagmoApi& pagmo_api();

}  // namespace sadfor::opt
