// Tests of io/plot: an image counts as written only when it is whole (a PNG's closing IEND chunk,
// an SVG's closing tag), which is what a writer cut off by a full disk or a file-size limit lacks.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "io/plot.h"

using namespace sadfor::app;

TEST_CASE("image_complete: a PNG needs its signature and IEND chunk, an SVG its closing tag") {
  const std::string sig("\x89PNG\r\n\x1a\n", 8);
  const std::string iend("\x00\x00\x00\x00IEND\xae\x42\x60\x82", 12);
  const std::string body(100, 'x');
  CHECK(image_complete("png", sig + body + iend));
  CHECK_FALSE(image_complete("png", sig + body));
  CHECK_FALSE(image_complete("png", (sig + body + iend).substr(0, 100)));
  CHECK_FALSE(image_complete("png", "not a png" + body + iend));
  CHECK_FALSE(image_complete("png", ""));
  CHECK(image_complete("svg", "<svg>\n<g></g>\n</svg>\n\n"));
  CHECK_FALSE(image_complete("svg", "<svg>\n<g></g>\n</g"));
  CHECK_FALSE(image_complete("svg", ""));
}

// have_gnuplot searches PATH itself (no shell, so a Ctrl-C cannot kill the probe and turn its
// answer into "no gnuplot"): an executable regular file named gnuplot counts, a file without the
// execute bit or a directory of that name does not.
TEST_CASE("have_gnuplot: an executable gnuplot on PATH, searched without a shell") {
  namespace fs = std::filesystem;
  const fs::path root = fs::temp_directory_path() / ("sadfor_test_plot_" + std::to_string(::getpid()));
  fs::remove_all(root);
  for (const char* d : {"exec", "plain", "dir/gnuplot"}) fs::create_directories(root / d);
  for (const char* d : {"exec", "plain"}) std::ofstream(root / d / "gnuplot") << "#!/bin/sh\n";
  fs::permissions(root / "exec" / "gnuplot", fs::perms::owner_all);
  fs::permissions(root / "plain" / "gnuplot", fs::perms::owner_read | fs::perms::owner_write);
  const char* old = std::getenv("PATH");
  const std::string saved = old != nullptr ? old : "";
  const auto with_path = [&](const std::string& p) {
    ::setenv("PATH", p.c_str(), 1);
    const bool found = have_gnuplot();
    ::setenv("PATH", saved.c_str(), 1);
    return found;
  };
  CHECK(with_path((root / "exec").string()));
  CHECK(with_path((root / "plain").string() + ":" + (root / "exec").string()));
  CHECK_FALSE(with_path((root / "dir").string()));
  CHECK_FALSE(with_path((root / "dir").string() + "::" + (root / "nowhere").string()));
  // Running as root, access(X_OK) is true for any file with an execute bit; a file with none is not
  // executable for root either.
  CHECK_FALSE(with_path((root / "plain").string()));
  fs::remove_all(root);
}
