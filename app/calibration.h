// Calibration of the model's free physical parameter against Table 6 (docs/model.md, Calibration).
#pragma once

#include <string>

namespace sadfor::app {

/// `sadfor calibrate --studies DIR --out DIR`: fits materials.rotor_fixed_fraction, the share of the
/// rotor's mass that is not Noryl in variant 3 (detonator, pins), bounded to [0, 0.95], by golden-
/// section search on the mean squared log error of the ratio t(V3)/t(V2) over the rows of
/// studies/table6.json where the paper and both model runs have a value. Deterministic. Writes
/// DIR/calibration.json and prints the fitted value.
int run_calibrate(const std::string& studies_dir, const std::string& out_dir);

}  // namespace sadfor::app
