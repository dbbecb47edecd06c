// sadfor's version, the git revision it was configured from and the versions of the libraries it
// was built with: printed by `sadfor --version` and echoed in every JSON and Markdown output, so a
// result names the build that produced it.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace sadfor::app {

/// {"version", "git_revision", "model", "dependencies": {name: version}}.
nlohmann::json version_json();

/// The same as a few lines of text (the --version output).
std::string version_text();

/// One line: "sadfor VERSION (git REVISION, MODEL)" for the head of Markdown outputs.
std::string version_line();

}  // namespace sadfor::app
