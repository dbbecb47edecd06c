// The extension sadfor._sadfor: the project's C++ libraries in-process, wrapped as thinly as the
// Python package (python/sadfor/__init__.py) needs. Documents go in as dicts or files, results come
// out as the command line's JSON (io/output's result_to_json), errors as sadfor.InputError with the
// command line's exit-2 message. Long calls release the GIL (python/interruptible.h).
#include <time.h>

#include <chrono>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "commands/common/logged_run.h"
#include "commands/common/version.h"
#include "commands/optimize/optimize.h"
#include "commands/simulate/simulate.h"
#include "commands/study/study.h"
#include "commands/uq/uq.h"
#include "commands/uq/uq_outputs.h"
#include "core/simulator.h"
#include "io/config_json.h"
#include "io/output.h"
#include "optimizer/evaluator.h"
#include "optimizer/pagmo_loader.h"
#include "uq/distribution.h"
#include "python/interruptible.h"
#include "python/json_convert.h"

namespace py = pybind11;
using namespace sadfor;

namespace {

/// Where messages name a document given as a dict (the command line names its file there).
constexpr const char* kDictSource = "<dict>";

/// --set's KEY=VALUE for a Python value: the value as JSON, which apply_override parses back to the
/// same number, string or object, so an override fails and succeeds exactly as on the command line.
using Overrides = std::vector<std::pair<std::string, py::object>>;

std::vector<std::string> override_sets(const Overrides& overrides) {
  std::vector<std::string> sets;
  for (const auto& [key, value] : overrides) sets.push_back(key + "=" + python::to_json(value, key).dump());
  return sets;
}

/// The checked input of a simulate document: None (the nominal design), a file name or a dict.
SimulationInput document_input(const py::object& source, const Overrides& overrides) {
  const std::vector<std::string> sets = override_sets(overrides);
  if (source.is_none()) return app::simulate_input(app::default_input_json(), "", sets);
  if (py::isinstance<py::str>(source)) {
    const std::string file = source.cast<std::string>();
    return app::simulate_input(app::read_input_file(file), file, sets);
  }
  return app::simulate_input(python::to_json(source), kDictSource, sets);
}

py::object simulate_py(const py::object& source, const Overrides& overrides) {
  const SimulationInput in = document_input(source, overrides);
  const SimulationResult result = python::simulate_interruptibly(in, RunOptions{});
  return python::from_json(app::result_to_json(result, in));
}

py::tuple history_py(const py::object& source, const Overrides& overrides) {
  const SimulationInput in = document_input(source, overrides);
  RunOptions opt;
  opt.record_history = true;
  const SimulationResult r = python::simulate_interruptibly(in, opt);
  return py::make_tuple(app::history_csv(r), app::impacts_csv(r), python::from_json(app::result_to_json(r, in)));
}

/// Raises sadfor.InputError(message) with .index = i, the document of the batch it is about.
[[noreturn]] void raise_indexed(const py::object& error_type, const std::string& message, std::size_t i) {
  py::object error = error_type(message);
  error.attr("index") = i;
  PyErr_SetObject(error_type.ptr(), error.ptr());
  throw py::error_already_set();
}

/// Every document checked first (nothing runs for a bad batch), then all through the evaluator.
py::list evaluate_py(const py::list& docs, const std::vector<Overrides>& overrides, int threads, bool invalid_as_status,
                     const py::object& error_type) {
  const std::size_t n = docs.size();
  if (overrides.size() != n) throw std::invalid_argument("evaluate: one list of overrides per document");
  std::vector<std::optional<SimulationInput>> inputs(n);
  std::vector<std::string> refusals(n);
  for (std::size_t i = 0; i < n; ++i) {
    try {
      inputs[i] = app::simulate_input(python::to_json(docs[i]), kDictSource, override_sets(overrides[i]));
    } catch (const app::InputError& e) {
      if (!invalid_as_status) raise_indexed(error_type, e.what(), i);
      refusals[i] = e.what();
    }
  }
  std::vector<SimulationResult> results(n);
  python::run_interruptibly([&](const std::atomic<bool>& cancel) {
    opt::EvaluatorOptions eo;
    eo.threads = threads;
    eo.cancel = &cancel;
    RunOptions ro;
    ro.cancel = &cancel;  // runs in flight are abandoned too (SimulationCancelled, then KeyboardInterrupt)
    opt::for_each_index(n, eo, [&](std::size_t i) {
      if (inputs[i]) results[i] = simulate(*inputs[i], ro);
    });
  });
  py::list out;
  for (std::size_t i = 0; i < n; ++i) {
    if (inputs[i]) out.append(python::from_json(app::result_to_json(results[i], *inputs[i])));
    else out.append(python::from_json({{"status", app::kInvalidInput}, {"message", refusals[i]}}));
  }
  return out;
}

using CommandFn = app::CommandResult (*)(const std::string&, const std::string&, const app::LoggedRunOptions&);

CommandFn command_named(const std::string& name) {
  if (name == "study") return &app::run_study_command;
  if (name == "optimize") return &app::run_optimize_command;
  if (name == "uq") return &app::run_uq_command;
  throw std::invalid_argument("unknown command " + name);
}

const char* status_name(app::CommandStatus s) {
  switch (s) {
    case app::CommandStatus::Done: return "done";
    case app::CommandStatus::NotVerified: return "not_verified";
    case app::CommandStatus::Interrupted: return "interrupted";
    case app::CommandStatus::BadInput: return "bad_input";
    case app::CommandStatus::WriteFailed: return "write_failed";
  }
  return "bad_input";
}

/// A logged command (study, optimize, uq) on file into out_dir, as the command line runs it but
/// without its signal handler and stop watchdog: a Ctrl-C sets the command's cancel flag.
py::tuple command_py(const std::string& name, const std::string& file, const std::string& out_dir, int threads, bool resume,
                     bool restart, bool progress) {
  const CommandFn run = command_named(name);
  app::CommandResult result;
  python::run_interruptibly([&](const std::atomic<bool>& cancel) {
    app::LoggedRunOptions opt;
    opt.threads = threads;
    opt.resume = resume;
    opt.restart = restart;
    opt.progress = progress;
    opt.cancel = &cancel;
    result = run(file, out_dir, opt);
  });
  return py::make_tuple(status_name(result.status), result.summary, result.notice);
}


/// What a uq file resolves to (load_uq_options, the command's own reader): the base document, the
/// cases as they are run, the requirement and the input model.
py::object uq_model_py(const std::string& file) {
  const app::UqOptions o = app::load_uq_options(file);
  nlohmann::json cases = nlohmann::json::array(), inputs = nlohmann::json::array(), correlation = nullptr;
  for (const app::UqCase& c : o.cases)
    cases.push_back({{"name", c.name}, {"launch", c.launch}, {"caliber_mm", c.caliber_mm}, {"model", c.model},
                     {"threshold_m", o.requirement.threshold_calibers() * c.caliber_mm / 1000.0}});
  for (std::size_t i = 0; i < o.inputs.size(); ++i) {
    nlohmann::json in = app::distribution_json(o.inputs[i].distribution);
    in["key"] = o.inputs[i].key;
    in["integer"] = static_cast<bool>(o.integer_input[i]);
    in["base_value"] = o.base_values[i];
    inputs.push_back(in);
  }
  if (o.correlation.size() > 0) {
    correlation = nlohmann::json::array();
    for (Eigen::Index r = 0; r < o.correlation.rows(); ++r) {
      nlohmann::json row = nlohmann::json::array();
      for (Eigen::Index c = 0; c < o.correlation.cols(); ++c) row.push_back(o.correlation(r, c));
      correlation.push_back(row);
    }
  }
  return python::from_json({{"name", o.name}, {"base", o.base}, {"cases", cases}, {"inputs", inputs}, {"correlation", correlation},
                            {"min_calibers", o.requirement.min_calibers}, {"threshold_calibers", o.requirement.threshold_calibers()},
                            {"max_calibers", o.requirement.max_calibers ? nlohmann::json(*o.requirement.max_calibers) : nlohmann::json()}});
}

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

/// The wall and thread CPU times of each of `repeats` C++ simulate() calls of one document, s: the
/// reference the module's overhead is measured against (scripts/python_bench.py). With
/// command_line_steps, each call also checks the document and renders the result JSON, as
/// `sadfor simulate` does around simulate() (without the Python conversions).
std::vector<std::pair<double, double>> time_simulate_py(const py::object& doc, int repeats, bool command_line_steps) {
  const nlohmann::json document = python::to_json(doc);
  const SimulationInput in = app::simulate_input(document, kDictSource, {});
  std::vector<std::pair<double, double>> seconds;
  py::gil_scoped_release release;
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = thread_cpu_seconds();
    std::size_t size = 0;
    if (command_line_steps) {
      const SimulationInput checked = app::simulate_input(document, kDictSource, {});
      size = app::result_to_json(simulate(checked), checked).size();
    } else {
      size = static_cast<std::size_t>(simulate(in).steps);
    }
    const double cpu = thread_cpu_seconds() - c0;
    seconds.emplace_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), cpu);
    if (size == 0) seconds.back().first = -1;  // keeps the work from being optimised away
  }
  return seconds;
}

/// The wall time of one batch through the C++ evaluator alone (inputs checked beforehand), s.
double time_evaluate_py(const py::list& docs, int threads) {
  std::vector<SimulationInput> inputs;
  for (const auto& d : docs) inputs.push_back(app::simulate_input(python::to_json(d), kDictSource, {}));
  std::vector<SimulationResult> results(inputs.size());
  py::gil_scoped_release release;
  const auto t0 = std::chrono::steady_clock::now();
  opt::EvaluatorOptions eo;
  eo.threads = threads;
  opt::for_each_index(inputs.size(), eo, [&](std::size_t i) { results[i] = simulate(inputs[i]); });
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

PYBIND11_MODULE(_sadfor, m) {
  m.doc() = "sadfor's C++ libraries (use the package sadfor, not this module)";
  static py::exception<app::InputError> input_error(m, "InputError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const app::InputError& e) {
      input_error(e.what());
    }
  });
  m.attr("PAGMO_MODULE") = SADFOR_PAGMO_MODULE;
  m.def("use_pagmo_module_path", &opt::use_pagmo_module_path);
  m.def("simulate", &simulate_py, py::arg("source"), py::arg("overrides"));
  m.def("history", &history_py, py::arg("source"), py::arg("overrides"));
  m.def("evaluate", [](const py::list& docs, const std::vector<Overrides>& overrides, int threads, bool invalid_as_status) {
    return evaluate_py(docs, overrides, threads, invalid_as_status, input_error);
  }, py::arg("docs"), py::arg("overrides"), py::arg("threads"), py::arg("invalid_as_status"));
  // A dict as the JSON text a file would hold, written by the same library that reads it back.
  m.def("dump_json", [](const py::object& doc) { return python::to_json(doc).dump(2); });
  m.def("command", &command_py, py::arg("name"), py::arg("file"), py::arg("out_dir"), py::arg("threads"), py::arg("resume"),
        py::arg("restart"), py::arg("progress"));
  m.def("uq_model", &uq_model_py, py::arg("file"));
  m.def("time_simulate", &time_simulate_py, py::arg("doc"), py::arg("repeats"), py::arg("command_line_steps") = false);
  m.def("time_evaluate", &time_evaluate_py, py::arg("docs"), py::arg("threads"));
  // A file as the command line reads it (bounded reader, its messages naming the file).
  m.def("read_document", [](const std::string& file) { return python::from_json(app::read_input_file(file)); }, py::arg("file"));
  m.def("default_document", [] { return python::from_json(app::default_input_json()); });
  m.def("version_json", [] { return python::from_json(app::version_json()); });
  m.def("version_text", &app::version_text);
}
