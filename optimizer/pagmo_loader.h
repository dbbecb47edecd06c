// Loads the pagmo module (optimizer/pagmo_api.h) from the directory of the running program, once,
// when NSGA-II or the hypervolume is first needed. An embedding whose program is not sadfor's (the
// Python module, run by the interpreter) names the module's path instead.
#pragma once

#include <string>

#include "optimizer/pagmo_api.h"

namespace sadfor::opt {

/// The module's interface. Thread-safe; the first call loads it. Throws std::runtime_error naming
/// the module's path and the reason when it is missing, cannot be loaded or is of another build.
const PagmoApi& pagmo_api();

/// Loads the module from path instead of the program's directory. For an embedding only, called
/// before the first pagmo_api() (a later call changes nothing: the loaded module stays). Thread-safe.
void use_pagmo_module_path(const std::string& path);

}  // namespace sadfor::opt
