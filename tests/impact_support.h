// Impact inputs for the impact-law tests (test_impact, test_impact_energetic): the nominal model's
// inertias and the contact arms of a tooth at tip angle phi_deg on the constraint of surface s.
#pragma once

#include <cmath>

#include "core/dynamics.h"
#include "core/escapement.h"
#include "core/impact.h"
#include "core/parameters.h"

namespace sadfor_test {

inline sadfor::ImpactInput make_impact_input(sadfor::Surface s, double phi_deg, double phidot, double psidot, double e, double mu1) {
  using namespace sadfor;
  static const Model m = make_model(SimulationInput{});
  const double deg = std::acos(-1.0) / 180.0;
  const Constraint c = solve_constraint(m.esc, s, phi_deg * deg);
  const SurfaceContact k = surface_contact(m.esc, s, phi_deg * deg, c.psi);
  ImpactInput in;
  in.J = m.J_train;
  in.Ip = m.mass.Ip;
  in.A = k.A;
  in.D = k.D;
  in.Bw = k.Bw;
  in.Cp = k.Cp;
  in.kappa = EscapementGeometry::kappa(s);
  in.phidot = phidot;
  in.psidot = psidot;
  in.e = e;
  in.mu1 = mu1;
  return in;
}

}  // namespace sadfor_test
