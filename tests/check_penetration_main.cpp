// check_penetration OUT.json HISTORY.csv [TOL_MM]: the contact-invariant check of
// tests/penetration_checker.h on one `sadfor simulate --history` run, for scripts (the sweep in
// scripts/contact_sweep.sh). One line on stdout; exit 0 if no tip is deeper than TOL_MM
// (default 1e-6 mm) inside a pallet solid, 1 if one is, 2 for bad usage or unreadable files.
#include <cstdlib>
#include <exception>
#include <iostream>
#include <string>

#include "tests/penetration_checker.h"

int main(int argc, char** argv) {
  if (argc < 3 || argc > 4) {
    std::cerr << "usage: check_penetration OUT.json HISTORY.csv [TOL_MM]\n";
    return 2;
  }
  try {
    double tol = 1e-6;
    if (argc == 4) {
      std::size_t used = 0;
      tol = std::stod(argv[3], &used);
      if (used != std::string(argv[3]).size() || !(tol >= 0)) throw std::runtime_error("bad TOL_MM " + std::string(argv[3]));
    }
    const sadfor_check::Report r = sadfor_check::check_files(argv[1], argv[2], tol);
    std::cout.precision(6);
    std::cout << "max_depth_mm=" << r.max_depth_mm << " rows_over_tol=" << r.rows_over_tol
              << " worst=" << sadfor_check::describe(r.worst, r.max_depth_mm)
              << " episodes_over_tol=" << r.episodes_over_tol << " max_face_depth_mm=" << r.max_face_depth_mm
              << " rows=" << r.rows << '\n';
    return r.max_depth_mm > tol ? 1 : 0;
  } catch (const std::exception& e) {
    std::cerr << "check_penetration: " << e.what() << '\n';
    return 2;
  }
}
