#include "app/plot.h"

#include <cstdlib>
#include <filesystem>
#include <iostream>

#include "app/output.h"

namespace sadfor::app {

bool have_gnuplot() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

std::string gp_quote(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    if (ch == '"' || ch == '\\') out += '\\';
    out += ch;
  }
  return out + "\"";
}

void render_plot(const std::string& base, const std::string& body, std::vector<std::string>& written) {
  for (const std::string kind : {"png", "svg"}) {
    const std::string img = base + "." + kind, tmp = img + ".tmp", script = img + ".gp";
    const std::string terminal =
        kind == "png" ? "set terminal pngcairo size 1000,700 font ',11'\n" : "set terminal svg size 1000,700 dynamic font 'sans,11'\n";
    write_file_atomically(script, terminal + "set output " + gp_quote(tmp) + "\n" + body + "\nset output\n");
    const int rc = std::system(("gnuplot " + gp_quote(script) + " 2>" + gp_quote(script + ".err")).c_str());
    std::error_code ec;
    if (rc != 0) {
      std::filesystem::remove(tmp, ec);
      std::cerr << "sadfor: gnuplot failed on " << script << " (see " << script << ".err); the data files are written\n";
      continue;
    }
    std::filesystem::rename(tmp, img);
    std::filesystem::remove(script, ec);
    std::filesystem::remove(script + ".err", ec);
    written.push_back(img);
  }
}

}  // namespace sadfor::app
