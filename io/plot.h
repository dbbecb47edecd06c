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

/// True when bytes are a whole image of kind "png" (the signature and the closing IEND chunk) or
/// "svg" (ending, after white space, in the closing tag): what a writer cut off by a full disk or a
/// file-size limit does not leave.
bool image_complete(const std::string& kind, const std::string& bytes);

/// Renders BASE.png and BASE.svg from gnuplot commands `body` (everything after the terminal and
/// output lines). Each image is written in a private staging directory and moved onto the target
/// only when gnuplot exited 0 and the image is complete (image_complete), so no partial image
/// exists; the paths written are appended to `written`. Otherwise throws OutputWriteError (one
/// line with gnuplot's first stderr line) and leaves nothing behind: no image, script or log.
/// Once the interrupt flag of BASE's bound directory is set (bind_output_interrupt) it kills a
/// running gnuplot and throws OutputInterrupted instead, leaving nothing behind either.
void render_plot(const std::string& base, const std::string& body, std::vector<std::string>& written);

}  // namespace sadfor::app
