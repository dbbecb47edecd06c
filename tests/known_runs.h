// Inputs of runs whose outcome the tests know from the paper's tables.
#pragma once

#include "core/simulator.h"

namespace sadfor_test {

/// Table 6, V2 row 10 under the minimum acceleration (3200 rev/min, 207 m/s), paper law, e_r = 0:
/// the escapement runs away (teeth skip the pallet).
inline sadfor::SimulationInput table6_v2_row10() {
  sadfor::SimulationInput in;
  in.design.variant = "V2";
  in.design.b_mm = 4.175;
  in.design.L_prime_mm = 2.25;
  in.design.lambda_deg = 95.49;
  in.design.has_pallet_angles = true;
  in.design.alpha_en_deg = 42.25;
  in.design.alpha_ex_deg = 30.43;
  in.design.c_mm = 3.25;
  in.launch.spin_rpm = 3200;
  in.launch.muzzle_velocity_mps = 207;
  in.model.restitution = 0;
  in.model.impact_law = "paper";
  return in;
}

}  // namespace sadfor_test
