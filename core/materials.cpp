#include "core/materials.h"

#include <stdexcept>

#include "core/units.h"

namespace sadfor {

double density_of(const MaterialSet& set, const std::string& name) {
  for (const Material& m : set.table)
    if (m.name == name) return m.density_g_cm3;
  throw std::invalid_argument("unknown material '" + name + "'");
}

double nominal_density_of(const MaterialSet& set, const std::string& name) {
  for (const Material& m : set.table)
    if (m.name == name) return m.nominal_density_g_cm3;
  throw std::invalid_argument("unknown material '" + name + "'");
}

const MaterialAssignment& assignment_of(const MaterialSet& set, const std::string& variant) {
  if (variant == "V1") return set.v1;
  if (variant == "V2") return set.v2;
  if (variant == "V3") return set.v3;
  throw std::invalid_argument("unknown variant '" + variant + "'");
}

BodyMasses resolve_masses(const TrainDesign& t, const MaterialSet& set, const std::string& variant) {
  const MaterialAssignment& as = assignment_of(set, variant);
  const MaterialAssignment& ref = set.reference;
  // docs/model.md (K1): k = rho_assigned / rho_nominal(reference); the nominal density is fixed,
  // so the reference variant's parts follow their density inputs too.
  auto ratio = [&](const std::string& part, const std::string& reference) {
    return density_of(set, part) / nominal_density_of(set, reference);
  };
  const double f = set.rotor_fixed_fraction;
  const double k1 = f + (1.0 - f) * ratio(as.rotor, ref.rotor);
  const double k2 = ratio(as.gear2, ref.gear2);
  const double k3 = ratio(as.wheel, ref.wheel);
  const double kp = ratio(as.pallet, ref.pallet);

  BodyMasses b{};
  b.rcr = t.rotor_com_mm * units::mm;
  b.m1 = k1 * t.rotor.mass_g * units::g;
  // Table 2's I1 is smaller than m1*r_cr^2, so it cannot be the inertia about the pivot; read as the
  // inertia about the centre of mass and moved to the pivot (parallel axes), docs/model.md 6.
  const double I1 = k1 * t.rotor.inertia_g_mm2 * units::g_mm2;
  b.I1 = t.rotor_inertia_about_com ? I1 + b.m1 * b.rcr * b.rcr : I1;
  b.m2 = k2 * t.gear2.mass_g * units::g;
  b.I2 = k2 * t.gear2.inertia_g_mm2 * units::g_mm2;
  b.m3 = k3 * t.wheel.mass_g * units::g;
  b.I3 = k3 * t.wheel.inertia_g_mm2 * units::g_mm2;
  b.mp = kp * t.pallet.mass_g * units::g;
  b.Ip = kp * t.pallet_inertia_factor * t.pallet.inertia_g_mm2 * units::g_mm2;
  b.rcp = t.pallet_com_mm * units::mm;
  return b;
}

}  // namespace sadfor
