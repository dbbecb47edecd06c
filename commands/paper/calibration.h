// Calibration of the model's two free physical parameters against Table 6 (docs/model.md,
// Calibration).
#pragma once

#include <string>

namespace sadfor::app {

/// `sadfor calibrate --studies DIR --out DIR`, deterministic, in two independent steps:
///  1. train.pallet_inertia_factor, bounded to [0.30, 1.18] (a radius of gyration of 1.5 to 3.0 mm
///     for the pallet's 0.2797 g), by golden-section search on the mean squared log error of t over
///     the variant-2, e_r = 0 rows of studies/table6.json;
///  2. materials.rotor_fixed_fraction (the share of the rotor's mass that is not Noryl in variant 3),
///     bounded to [0, 0.95], on the ratios t(V3)/t(V2) of the e_r = 0 rows (variant 2 does not
///     depend on it). A run with tooth skips counts as a miss (log error 1).
/// Variant 1 and every e_r = 0.3 cell stay out of the fit. Writes DIR/calibration.json and returns
/// the two fitted values with their bounds and errors, for stdout.
std::string run_calibrate(const std::string& studies_dir, const std::string& out_dir);

}  // namespace sadfor::app
