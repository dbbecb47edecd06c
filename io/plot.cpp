#include "io/plot.h"

#include <cstdlib>
#include <filesystem>
#include <iostream>

#include "io/safe_output.h"

namespace sadfor::app {

bool have_gnuplot() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

std::string missing_gnuplot_notice() {
  return have_gnuplot() ? "" : "sadfor: gnuplot not found; the plots were skipped (the tables, CSV and JSON files are written)\n";
}

std::string gp_quote(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') out += '\\';
    out += ch;
  }
  return out + "\"";
}

void render_plot(const std::string& base, const std::string& body, std::vector<std::string>& written) {
  const std::filesystem::path parent = std::filesystem::path(base).parent_path();
  const std::string stem = std::filesystem::path(base).filename().string();
  for (const std::string kind : {"png", "svg"}) {
    // gnuplot opens its output by name and would follow a link planted there, so it writes only
    // inside a fresh private directory; the finished image is then moved onto the target.
    StagingDirectory staging(parent.empty() ? "." : parent.string());
    const std::string img = base + "." + kind, name = stem + "." + kind;
    const std::string tmp = staging.path() + "/" + name, script = staging.path() + "/" + name + ".gp";
    const std::string terminal =
        kind == "png" ? "set terminal pngcairo size 1000,700 font ',11'\n" : "set terminal svg size 1000,700 dynamic font 'sans,11'\n";
    write_file_atomically(script, terminal + "set output " + gp_quote(tmp) + "\n" + body + "\nset output\n");
    const int rc = std::system(("gnuplot " + gp_quote(script) + " 2>" + gp_quote(script + ".err")).c_str());
    if (rc != 0) {
      staging.publish(name + ".gp", img + ".gp");
      staging.publish(name + ".gp.err", img + ".gp.err");
      std::cerr << "sadfor: gnuplot failed on " << img << ".gp (see " << img << ".gp.err); the data files are written\n";
      continue;
    }
    staging.publish(name, img);
    written.push_back(img);
  }
}

}  // namespace sadfor::app
