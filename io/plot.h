// Rendering with gnuplot (a separate program, so a missing gnuplot costs the plot, never the data).
#pragma once

#include <string>
#include <vector>

namespace sadfor::app {

/// True when `gnuplot` is on the PATH.
bool have_gnuplot();

/// The notice of a command whose report skipped its plots for want of gnuplot ("" when gnuplot is
/// there): the writers draw nothing without it, and the command's result carries this line.
std::string missing_gnuplot_notice();

/// s as a gnuplot double-quoted string.
std::string gp_quote(const std::string& s);

/// Renders BASE.png and BASE.svg from gnuplot commands `body` (everything after the terminal and
/// output lines). Each image is written to a temporary name and renamed when gnuplot succeeds, so
/// no partial image exists; the paths written are appended to `written`. A gnuplot failure prints
/// one line on stderr and skips that image.
void render_plot(const std::string& base, const std::string& body, std::vector<std::string>& written);

}  // namespace sadfor::app
