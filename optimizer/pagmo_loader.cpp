#include "optimizer/pagmo_loader.h"

#include <dlfcn.h>
#include <unistd.h>

#include <mutex>
#include <stdexcept>
#include <string>

// CMake passes the module's file name (CMakeLists.txt); the module is built next to the program.
#ifndef SADFOR_PAGMO_MODULE
#define SADFOR_PAGMO_MODULE "libsadfor_pagmo.so"
#endif

namespace sadfor::opt {

namespace {

std::mutex path_mutex;
std::string embedding_path;  ///< use_pagmo_module_path's; empty: next to the program

/// The module's path: the directory of /proc/self/exe, not $PATH, the working directory or
/// LD_LIBRARY_PATH, so a program always loads the module built with it (an embedding names it).
std::string module_path() {
  {
    const std::lock_guard<std::mutex> lock(path_mutex);
    if (!embedding_path.empty()) return embedding_path;
  }
  char buf[4096];
  const ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf);
  if (n <= 0 || static_cast<std::size_t>(n) >= sizeof buf) throw std::runtime_error("pagmo module: cannot read /proc/self/exe");
  std::string exe(buf, static_cast<std::size_t>(n));
  return exe.substr(0, exe.rfind('/') + 1) + SADFOR_PAGMO_MODULE;
}

const PagmoApi* load() {
  const std::string path = module_path();
  const auto fail = [&path](const std::string& why) {
    return std::runtime_error("NSGA-II and the hypervolume need the pagmo module " + path + ": " + why +
                              " (it is built with sadfor: cmake --build build --target sadfor)");
  };
  // RTLD_LOCAL: pagmo's and Boost's symbols stay inside the module.
  void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    const char* e = ::dlerror();
    throw fail(e != nullptr ? e : "cannot be loaded");
  }
  using Entry = const PagmoApi* (*)();
  const auto entry = reinterpret_cast<Entry>(::dlsym(handle, "sadfor_pagmo_api"));
  if (entry == nullptr) throw fail("it has no sadfor_pagmo_api");
  const PagmoApi* api = entry();
  if (api == nullptr || api->api_version != kPagmoApiVersion)
    throw fail("it is of another build (interface " + std::to_string(api != nullptr ? api->api_version : 0) + ", expected " +
               std::to_string(kPagmoApiVersion) + ")");
  // The module is never closed: pagmo's static state lives until the process ends.
  return api;
}

}  // namespace

void use_pagmo_module_path(const std::string& path) {
  const std::lock_guard<std::mutex> lock(path_mutex);
  embedding_path = path;
}

const PagmoApi& pagmo_api() {
  static const PagmoApi* const api = load();  // a throw leaves it unset, so the next call retries
  return *api;
}

}  // namespace sadfor::opt
