// Tests of io/plot: an image counts as written only when it is whole (a PNG's closing IEND chunk,
// an SVG's closing tag), which is what a writer cut off by a full disk or a file-size limit lacks.
#include <catch2/catch.hpp>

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
