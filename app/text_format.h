// Number and path formatting shared by the table, CSV and report writers.
#pragma once

#include <string>

namespace sadfor::app {

/// v with `prec` digits after the point ("%.*f"), for tables.
std::string fixed(double v, int prec);
/// v with 10 significant digits ("%.10g"), for CSV files.
std::string num(double v);
/// dir/name as a string.
std::string path_in(const std::string& dir, const std::string& name);

}  // namespace sadfor::app
