// Tests of core/materials.{h,cpp}: the variant-2 mass properties of paper Table 2 in SI units, the
// density scaling of variants 1 and 3, every density acting in every variant, and the errors for
// unknown names.  Expected values are the
// Table 2 numbers written out here.
#include <catch2/catch.hpp>

#include <stdexcept>

#include "core/dynamics.h"
#include "core/materials.h"
#include "core/parameters.h"

using namespace sadfor;

namespace {

// Paper Table 2 (variant 2) in SI: kg and kg*m^2; Table 3 r_cr in m.
constexpr double m1 = 2.3249e-3, m2 = 0.1226e-3, m3 = 0.09e-3, mp = 0.2797e-3;
constexpr double I1c = 0.8487e-9, I2 = 1.0597e-9, I3 = 0.5099e-9, Ip = 2.13088e-9;
constexpr double rcr = 1.779e-3;
const double kEps = 1e-14;

double rho(const MaterialSet& s, const char* name) {
  for (const Material& m : s.table)
    if (m.name == name) return m.density_g_cm3;
  FAIL("material " << name << " missing from the default table");
  return 0;
}

}  // namespace

// Guards resolve_masses for variant 2 (the reference assignment, docs/model.md 6): every mass and
// inertia equals Table 2 in SI units, with the rotor's I1 read as the inertia about its centre of
// mass and moved to the pivot by the parallel-axis theorem, I1 + m1 r_cr^2; and read as given when
// rotor_inertia_about_com is false.
TEST_CASE("V2 reproduces Table 2", "[materials]") {
  SimulationInput in;
  in.train.pallet_inertia_factor = 1.0;  // Table 2 as printed; the calibrated factor is checked below
  const BodyMasses b = resolve_masses(in.train, in.materials, "V2");
  CHECK(b.m1 == Approx(m1).epsilon(kEps));
  CHECK(b.rcr == Approx(rcr).epsilon(kEps));
  CHECK(b.I1 == Approx(I1c + m1 * rcr * rcr).epsilon(kEps));
  CHECK(b.m2 == Approx(m2).epsilon(kEps));
  CHECK(b.I2 == Approx(I2).epsilon(kEps));
  CHECK(b.m3 == Approx(m3).epsilon(kEps));
  CHECK(b.I3 == Approx(I3).epsilon(kEps));
  CHECK(b.mp == Approx(mp).epsilon(kEps));
  CHECK(b.Ip == Approx(Ip).epsilon(kEps));
  CHECK(b.rcp == 0.0);
  // The pivot inertia exceeds m1 r_cr^2 (model-notes 4: I1 alone is below it).
  CHECK(b.I1 > m1 * rcr * rcr);
  TrainDesign t = in.train;
  t.rotor_inertia_about_com = false;
  CHECK(resolve_masses(t, in.materials, "V2").I1 == Approx(I1c).epsilon(kEps));
  // The reduced train inertia I_STOR = I3 + I2/4.5^2 + I1/32^2 ~ 0.57e-9 kg m^2, about 1/3.8 of
  // the pallet's (model-notes 4: "about four times larger for plastic parts").
  const Model m = make_model(in);
  const double J = I3 + I2 / (4.5 * 4.5) + (I1c + m1 * rcr * rcr) / (32.0 * 32.0);
  CHECK(m.J_train == Approx(J).epsilon(1e-4));  // N31, N32 from Table 4 tooth counts
  CHECK(Ip / m.J_train == Approx(3.8).margin(0.1));
  // The calibrated factor (docs/model.md, Calibration) multiplies the pallet inertia only.
  SimulationInput cal;
  const BodyMasses bc = resolve_masses(cal.train, cal.materials, "V2");
  CHECK(bc.Ip == Approx(cal.train.pallet_inertia_factor * Ip).epsilon(kEps));
  CHECK(bc.mp == Approx(mp).epsilon(kEps));
  CHECK(bc.I3 == Approx(I3).epsilon(kEps));
}

// Guards variant 1 (zinc gear 2 and escape wheel): those two parts scale by rho_zinc/rho_lexan,
// the rotor (zinc in both) and the pallet (brass in both) are unchanged; I_STOR then lies just above
// I_p (model-notes 4).
TEST_CASE("V1 scales gear 2 and the wheel by the zinc/lexan density ratio", "[materials]") {
  SimulationInput in;
  in.train.pallet_inertia_factor = 1.0;  // Table 2 as printed; the calibrated factor is checked below
  const double k = rho(in.materials, "zinc_alloy") / rho(in.materials, "lexan_gf40");
  CHECK(k == Approx(6.6 / 1.52).epsilon(0.05));  // default densities of the material table
  const BodyMasses b = resolve_masses(in.train, in.materials, "V1");
  CHECK(b.m2 == Approx(k * m2).epsilon(kEps));
  CHECK(b.I2 == Approx(k * I2).epsilon(kEps));
  CHECK(b.m3 == Approx(k * m3).epsilon(kEps));
  CHECK(b.I3 == Approx(k * I3).epsilon(kEps));
  CHECK(b.m1 == Approx(m1).epsilon(kEps));
  CHECK(b.I1 == Approx(I1c + m1 * rcr * rcr).epsilon(kEps));
  CHECK(b.mp == Approx(mp).epsilon(kEps));
  CHECK(b.Ip == Approx(Ip).epsilon(kEps));
  SimulationInput v1 = in;
  v1.design.variant = "V1";
  const Model m = make_model(v1);
  CHECK(m.J_train > Ip);
  CHECK(m.J_train < 1.3 * Ip);
}

// Guards variant 3 (Noryl rotor): the rotor's mass and inertia scale by f + (1 - f) rho_noryl /
// rho_zinc with f = rotor_fixed_fraction (the detonator and pins keep their mass); r_cr and the
// other parts are unchanged.  Checked for the default f and for f = 0 and f = 1.
TEST_CASE("V3 scales the rotor by f + (1-f) rho_noryl/rho_zinc", "[materials]") {
  SimulationInput in;
  in.train.pallet_inertia_factor = 1.0;
  for (double f : {in.materials.rotor_fixed_fraction, 0.0, 1.0}) {
    in.materials.rotor_fixed_fraction = f;
    const double k = f + (1 - f) * rho(in.materials, "noryl_gf") / rho(in.materials, "zinc_alloy");
    const BodyMasses b = resolve_masses(in.train, in.materials, "V3");
    INFO("f = " << f);
    CHECK(b.m1 == Approx(k * m1).epsilon(kEps));
    CHECK(b.I1 == Approx(k * I1c + k * m1 * rcr * rcr).epsilon(kEps));
    CHECK(b.rcr == Approx(rcr).epsilon(kEps));
    CHECK(b.m2 == Approx(m2).epsilon(kEps));
    CHECK(b.I3 == Approx(I3).epsilon(kEps));
    CHECK(b.Ip == Approx(Ip).epsilon(kEps));
    if (f < 1) CHECK(b.m1 < m1);
  }
  // Densities come from the table: changing noryl's density changes V3 only.
  SimulationInput d;
  for (Material& m : d.materials.table)
    if (m.name == "noryl_gf") m.density_g_cm3 = 2.0 * m.density_g_cm3;
  const double f = d.materials.rotor_fixed_fraction;
  const double k = f + (1 - f) * rho(d.materials, "noryl_gf") / rho(d.materials, "zinc_alloy");
  CHECK(resolve_masses(d.train, d.materials, "V3").m1 == Approx(k * m1).epsilon(kEps));
  CHECK(resolve_masses(d.train, d.materials, "V2").m1 == Approx(m1).epsilon(kEps));
  CHECK_THROWS_AS(nominal_density_of(d.materials, "unobtainium"), std::invalid_argument);
}

// Guards the nominal-density reference (docs/model.md (K1)): in every variant, raising one material's
// density by 3 % raises the mass and inertia of exactly the parts made of it by 3 % (the rotor's
// material-dependent share 1 - f), the reference variant V2 included, and leaves the others alone.
TEST_CASE("a density acts on its parts in every variant", "[materials]") {
  const SimulationInput nominal;
  const double f = nominal.materials.rotor_fixed_fraction;
  const double m1t = nominal.train.rotor.mass_g * 1e-3;
  for (const char* variant : {"V1", "V2", "V3"}) {
    const MaterialAssignment& as = assignment_of(nominal.materials, variant);
    const BodyMasses u = resolve_masses(nominal.train, nominal.materials, variant);
    for (std::size_t i = 0; i < nominal.materials.table.size(); ++i) {
      SimulationInput in;
      Material& bumped = in.materials.table[i];
      bumped.density_g_cm3 *= 1.03;
      const BodyMasses b = resolve_masses(in.train, in.materials, variant);
      auto k = [&](const std::string& part) { return part == bumped.name ? 1.03 : 1.0; };
      INFO(variant << ", " << bumped.name << " +3 %");
      CHECK((b.m1 - f * m1t) / (u.m1 - f * m1t) == Approx(k(as.rotor)).epsilon(1e-12));
      CHECK(b.m2 / u.m2 == Approx(k(as.gear2)).epsilon(1e-12));
      CHECK(b.I2 / u.I2 == Approx(k(as.gear2)).epsilon(1e-12));
      CHECK(b.m3 / u.m3 == Approx(k(as.wheel)).epsilon(1e-12));
      CHECK(b.I3 / u.I3 == Approx(k(as.wheel)).epsilon(1e-12));
      CHECK(b.mp / u.mp == Approx(k(as.pallet)).epsilon(1e-12));
      CHECK(b.Ip / u.Ip == Approx(k(as.pallet)).epsilon(1e-12));
      CHECK(b.rcr == u.rcr);
    }
  }
  // The default densities are the nominal ones, so V2 is Table 2 exactly (checked above).
  for (const Material& m : nominal.materials.table) CHECK(m.density_g_cm3 == m.nominal_density_g_cm3);
}

// Guards the error paths: an unknown material name or variant throws std::invalid_argument.
TEST_CASE("unknown material or variant throws", "[materials]") {
  SimulationInput in;
  CHECK_THROWS_AS(density_of(in.materials, "unobtainium"), std::invalid_argument);
  CHECK(density_of(in.materials, "brass") == Approx(rho(in.materials, "brass")));
  CHECK_THROWS_AS(assignment_of(in.materials, "V4"), std::invalid_argument);
  CHECK_THROWS_AS(resolve_masses(in.train, in.materials, "V9"), std::invalid_argument);
  in.materials.v1.wheel = "unobtainium";
  CHECK_THROWS_AS(resolve_masses(in.train, in.materials, "V1"), std::invalid_argument);
  CHECK_NOTHROW(resolve_masses(in.train, in.materials, "V2"));
  in.materials.reference.rotor = "cheese";
  CHECK_THROWS_AS(resolve_masses(in.train, in.materials, "V2"), std::invalid_argument);
}
