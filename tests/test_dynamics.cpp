// Tests of core/dynamics.{h,cpp}: spin homogeneity of the equations of motion, the sign of the
// friction power, and the power balance dKE/dt = P_drive + P_friction that the accelerations must
// satisfy in coupled and free motion (the constraint force does no net work; Coriolis forces do no
// work).  dKE/dt is computed here from the accelerations with kinetic_energy's formula, so the test
// checks the equations of motion and the friction-power expression against each other.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "core/dynamics.h"
#include "core/parameters.h"

using namespace sadfor;

namespace {

const double kPi = std::acos(-1.0);
const double kDeg = kPi / 180.0;
const double kRpm = 2 * kPi / 60.0;

int sgn(double x) { return x > 0 ? 1 : -1; }

/// Sets the mesh cells and pitch-point sides where the Branch carries them (older cores); newer
/// cores derive them from the arc inside evaluate().  Detected at compile time.
template <class B>
void set_mesh_cells(B& br, const Model& m, double phi) {
  if constexpr (requires { br.k1; br.k2; br.side1; br.side2; }) {
    const double a1 = mesh1_arc(m, phi), a2 = mesh2_arc(m, phi);
    br.k1 = mesh_cell(m.mesh1, a1);
    br.k2 = mesh_cell(m.mesh2, a2);
    br.side1 = sgn(mesh_point(m.mesh1, a1, br.k1).x);
    br.side2 = sgn(mesh_point(m.mesh2, a2, br.k2).x);
  }
}

/// Sets the pallet's lever sign (sign of A, hence of psi' = A/D since D > 0 on the constraint
/// branch) where the Branch carries it.
template <class B>
void set_lever(B& br, const Constraint& c) {
  if constexpr (requires { br.lever; }) br.lever = c.contact.A >= 0 ? 1 : -1;
}

/// A branch consistent with the state (what the simulator sets at events).
Branch consistent_branch(const Model& m, bool coupled, Surface s, const Kinematics& k) {
  Branch br;
  br.coupled = coupled;
  br.surface = s;
  br.tooth = 0;
  set_mesh_cells(br, m, k.phi);
  br.dir_train = sgn(k.phidot);
  if (coupled) {
    const Constraint c = solve_constraint(m.esc, s, k.phi);
    br.slide = sgn(c.contact.Bw + c.dpsi * c.contact.Cp);
    set_lever(br, c);
  } else {
    br.dir_pallet = k.psidot == 0 ? 0 : sgn(k.psidot);
  }
  return br;
}

struct Sample {
  bool coupled;
  Surface s;
  double phi, psi, r_phi, r_psi;  ///< rates divided by omega
};

std::vector<Sample> samples(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  auto rate = [&]() { return (U(rng) < 0.5 ? -1 : 1) * (0.01 + 0.5 * U(rng)); };
  std::vector<Sample> out;
  for (int i = 0; i < n; ++i) {
    Sample x;
    x.coupled = i % 3 != 2;
    x.s = i % 3 == 0 ? Surface::Entrance : Surface::Exit;
    if (x.coupled)
      x.phi = (x.s == Surface::Entrance ? 134.0 + 11.0 * U(rng) : 209.0 + 6.0 * U(rng)) * kDeg;
    else
      x.phi = (130.0 + 100.0 * U(rng)) * kDeg;
    x.psi = (35.0 + 20.0 * U(rng)) * kDeg;
    x.r_phi = rate();
    x.r_psi = rate();
    out.push_back(x);
  }
  return out;
}

Kinematics kin_of(const Sample& x, double omega) { return {x.phi, x.r_phi * omega, x.psi, x.r_psi * omega}; }

/// dKE/dt from kinetic_energy's formula KE = (I1 w1^2 + I2 w2^2 + I3 phidot^2 + Ip psidot^2) / 2.
double dKE_dt(const Model& m, double phidot, double psidot, double phidd, double psidd) {
  const BodyMasses& B = m.mass;
  return B.I1 * (phidot / m.N31) * (phidd / m.N31) + B.I2 * (phidot / m.N32) * (phidd / m.N32) +
         B.I3 * phidot * phidd + B.Ip * psidot * psidd;
}

/// Power of the centrifugal field from drive_work by a central difference along the motion.
double drive_power_fd(const Model& m, double phi, double psi, double phidot, double psidot, double omega) {
  const double h = 2e-4 / omega;  // rate*h <= 1e-4 rad: truncation and round-off both ~1e-9
  const double psi0 = 0.7;
  return (drive_work(m, phi + h * phidot, psi + h * psidot, psi0, omega) -
          drive_work(m, phi - h * phidot, psi - h * psidot, psi0, omega)) /
         (2 * h);
}

struct Balance {
  double dke, drive, friction, scale;
};

Balance balance(const Model& m, const Sample& x, double omega, bool fd_drive) {
  const Kinematics k = kin_of(x, omega);
  const Branch br = consistent_branch(m, x.coupled, x.s, k);
  const Dynamics d = evaluate(m, br, k, omega);
  const double psi = x.coupled ? solve_constraint(m.esc, x.s, k.phi + br.tooth * m.esc.pitch).psi : k.psi;
  const double psidot = x.coupled ? d.dpsi * k.phidot : k.psidot;
  Balance b;
  b.dke = dKE_dt(m, k.phidot, psidot, d.phidd, d.psidd);
  b.drive = fd_drive ? drive_power_fd(m, k.phi, psi, k.phidot, psidot, omega) : d.drive_torque * k.phidot / m.N31;
  b.friction = d.friction_power;
  b.scale = std::max({std::abs(b.dke), std::abs(b.drive), std::abs(b.friction)});
  return b;
}

}  // namespace

// Guards the omega^2 scaling of every load (eq. (D1), (D6), (D7), (D8)): with the rates scaled in
// proportion to omega, accelerations, forces, reactions and the drive torque divided by omega^2,
// and the friction power divided by omega^3, are independent of the spin rate (1e-12 relative), in
// coupled and free motion.  This is what makes the revolutions to arm spin invariant.
TEST_CASE("evaluate is homogeneous in the spin rate", "[dynamics][spin]") {
  const Model m = make_model(SimulationInput{});
  const double spins[3] = {3200.0, 7000.0, 18000.0};
  for (const Sample& x : samples(300, 7u)) {
    std::vector<Dynamics> ds;
    for (double rpm : spins) {
      const double w = rpm * kRpm;
      const Kinematics k = kin_of(x, w);
      ds.push_back(evaluate(m, consistent_branch(m, x.coupled, x.s, k), k, w));
    }
    const double w0 = spins[0] * kRpm;
    for (int i = 1; i < 3; ++i) {
      const double w = spins[i] * kRpm;
      const Dynamics &a = ds[0], &b = ds[i];
      INFO((x.coupled ? "coupled " : "free ") << to_string(x.s) << " phi " << x.phi / kDeg << " rpm " << spins[i]);
      auto same = [&](double va, double vb, double p, double scale) {
        const double A = va / std::pow(w0, p), B = vb / std::pow(w, p);
        CHECK(std::abs(A - B) <= 1e-12 * std::max(std::abs(A), scale));
      };
      const double acc = std::abs(a.phidd) / (w0 * w0) + std::abs(a.psidd) / (w0 * w0);
      same(a.phidd, b.phidd, 2, acc);
      same(a.psidd, b.psidd, 2, acc);
      const double force = (std::abs(a.F12) + std::abs(a.F23) + std::abs(a.Pn)) / (w0 * w0);
      same(a.F12, b.F12, 2, force);
      same(a.F23, b.F23, 2, force);
      same(a.Pn, b.Pn, 2, force);
      same(a.Ft, b.Ft, 2, force);
      same(a.R1, b.R1, 2, force);
      same(a.R2, b.R2, 2, force);
      same(a.R3, b.R3, 2, force);
      same(a.Rp, b.Rp, 2, force);
      same(a.drive_torque, b.drive_torque, 2, 0.0);
      same(a.friction_power, b.friction_power, 3, 0.0);
      CHECK(a.dpsi == b.dpsi);
    }
  }
}

// Guards eq. (D9) and the friction signs of eq. (G3), (D8), (E3)-(E4): the friction power is <= 0
// for random states in coupled (entrance and exit) and free motion and both directions of rotation,
// whenever the state is physically admissible (mesh forces >= 0, compressive contact Pn >= 0).
TEST_CASE("friction power is never positive", "[dynamics][D9]") {
  const Model m = make_model(SimulationInput{});
  const double w = 3200 * kRpm;
  int admissible = 0, total = 0, neg_dir = 0, coupled = 0, free_ = 0;
  for (const Sample& x : samples(3000, 11u)) {
    const Kinematics k = kin_of(x, w);
    const Dynamics d = evaluate(m, consistent_branch(m, x.coupled, x.s, k), k, w);
    ++total;
    if (d.F12 < 0 || d.F23 < 0 || (x.coupled && d.Pn < 0)) continue;
    ++admissible;
    if (x.r_phi < 0) ++neg_dir;
    x.coupled ? ++coupled : ++free_;
    INFO((x.coupled ? "coupled " : "free ") << to_string(x.s) << " phi " << x.phi / kDeg << " rates " << x.r_phi
                                            << ", " << x.r_psi << ": P_f " << d.friction_power);
    CHECK(d.friction_power <= 0.0);
    CHECK(d.friction_power < 0.0);  // mu, mu1 > 0 and moving: strictly dissipative
  }
  CHECK(admissible > total / 2);
  CHECK(neg_dir > 100);
  CHECK(coupled > 100);
  CHECK(free_ > 100);
}

// Guards the equations of motion (eq. (D3), (E5)) without friction: with mu = mu1 = 0 the friction
// power is exactly 0 and the accelerations satisfy dKE/dt = drive torque * theta1_dot (the contact
// force does no net work along the constraint, eq. (M7), Coriolis forces none at all), 1e-10
// relative, in coupled and free motion and both directions.
TEST_CASE("frictionless power balance", "[dynamics][E5][energy]") {
  SimulationInput in;
  in.model.mu = 0;
  in.model.mu1 = 0;
  const Model m = make_model(in);
  for (double rpm : {3200.0, 18000.0}) {
    for (const Sample& x : samples(600, 3u)) {
      const Balance b = balance(m, x, rpm * kRpm, false);
      INFO((x.coupled ? "coupled " : "free ") << to_string(x.s) << " phi " << x.phi / kDeg << " dKE " << b.dke
                                              << " drive " << b.drive << " friction " << b.friction);
      CHECK(b.friction == 0.0);
      CHECK(std::abs(b.dke - b.drive) <= 1e-10 * b.scale);
    }
  }
}

// Guards the equations of motion with friction (eq. (D3), (D8), (E3)-(E5)) against the friction
// power of eq. (D9): dKE/dt = P_drive + P_friction, 1e-9 relative, coupled and free, both
// directions.  A second model with an eccentric pallet (r_cp = 0.25 mm) adds the centrifugal torque
// on the pallet (eq. (D7)); there P_drive is the time derivative of drive_work (eq. (D2)) by
// central differences (1e-7 relative, difference error).
TEST_CASE("power balance with friction", "[dynamics][E5][D9][energy]") {
  const Model m = make_model(SimulationInput{});
  int n = 0;
  for (double rpm : {3200.0, 7000.0}) {
    for (const Sample& x : samples(900, 5u)) {
      const Balance b = balance(m, x, rpm * kRpm, false);
      INFO((x.coupled ? "coupled " : "free ") << to_string(x.s) << " phi " << x.phi / kDeg << " rates " << x.r_phi
                                              << ", " << x.r_psi << " dKE " << b.dke << " drive " << b.drive
                                              << " friction " << b.friction);
      CHECK(std::abs(b.dke - b.drive - b.friction) <= 1e-9 * b.scale);
      CHECK(b.friction != 0.0);
      ++n;
    }
  }
  CHECK(n == 1800);
  // drive torque * theta1_dot equals d/dt drive_work for the centred pallet as well.
  for (const Sample& x : samples(60, 9u)) {
    const Balance a = balance(m, x, 3200 * kRpm, false), b = balance(m, x, 3200 * kRpm, true);
    CHECK(std::abs(a.drive - b.drive) <= 1e-7 * a.scale);
  }
  SimulationInput ecc;
  ecc.train.pallet_com_mm = 0.25;
  ecc.train.pallet_com_angle_deg = 30.0;
  const Model me = make_model(ecc);
  for (const Sample& x : samples(600, 13u)) {
    const Balance b = balance(me, x, 3200 * kRpm, true);
    INFO("eccentric pallet, " << (x.coupled ? "coupled " : "free ") << to_string(x.s) << " phi " << x.phi / kDeg
                              << " dKE " << b.dke << " drive " << b.drive << " friction " << b.friction);
    CHECK(std::abs(b.dke - b.drive - b.friction) <= 1e-7 * b.scale);
  }
}

// Guards the overload of evaluate that takes the coupled constraint already solved (the Separation
// guard's path): given solve_constraint's result it returns exactly what evaluate does.
TEST_CASE("evaluate with a solved constraint equals evaluate", "[dynamics][E5]") {
  const Model m = make_model(SimulationInput{});
  const double w = 3200 * kRpm;
  int n = 0;
  for (const Sample& x : samples(300, 5u)) {
    if (!x.coupled) continue;
    const Kinematics k = kin_of(x, w);
    const Branch br = consistent_branch(m, true, x.s, k);
    const Constraint c = solve_constraint(m.esc, x.s, k.phi + br.tooth * m.esc.pitch, false);
    const Dynamics a = evaluate(m, br, k, w), b = evaluate(m, br, k, w, c);
    INFO(to_string(x.s) << " phi " << x.phi / kDeg);
    CHECK(a.phidd == b.phidd);
    CHECK(a.psidd == b.psidd);
    CHECK(a.Pn == b.Pn);
    CHECK(a.F12 == b.F12);
    CHECK(a.F23 == b.F23);
    CHECK(a.friction_power == b.friction_power);
    ++n;
  }
  CHECK(n > 100);
}

// eq. (D10): the separation force is a lower bound of P formed without the bearing-friction fixed
// point. It must never exceed P, must have P's sign everywhere, and must equal P wherever it does
// not certify P > 0. The sampled states include tensile ones (at the larger friction), and the
// bound must certify most compressive states at the nominal friction (385 of 400 when written) and
// a fair share at three times that friction (138 of 382), so that both paths are exercised.
TEST_CASE("separation force: a lower bound of P with P's sign", "[dynamics][D10]") {
  int tensile = 0;
  double max_ratio = 0;  // largest T / Tbar: how tight the bound gets
  for (double mu : {0.1, 0.3}) {
    SimulationInput in;
    in.model.mu = mu;
    in.model.mu1 = mu;
    const Model m = make_model(in);
    const double w = 7000 * kRpm;
    int compressive = 0, certified = 0;
    for (const Sample& x : samples(600, 11u)) {
      if (!x.coupled) continue;
      const Kinematics k = kin_of(x, w);
      const Branch br = consistent_branch(m, true, x.s, k);
      const Constraint c = solve_constraint(m.esc, x.s, k.phi + br.tooth * m.esc.pitch, false);
      const Dynamics full = evaluate(m, br, k, w, c);
      const double P = full.Pn;
      bool is_bound = false;
      double tbar[4] = {-1, -1, -1, -1};
      const double low = separation_force(m, br, k, w, c, &is_bound, tbar);
      INFO("mu " << mu << ", " << to_string(x.s) << " phi " << x.phi / kDeg << ", P " << P << ", bound " << low);
      // The torque bounds the certificate rests on hold for the resolved torques T = mu rho |R|.
      const double T[4] = {mu * m.rho1 * full.R1, mu * m.rho2 * full.R2, mu * m.rho3 * full.R3, mu * m.rhop * full.Rp};
      for (int i = 0; i < 4; ++i) {
        INFO("bearing " << i << ": T " << T[i] << ", Tbar " << tbar[i]);
        CHECK(tbar[i] >= 0);  // formed (beta <= 1/2 at these frictions)
        CHECK(T[i] <= tbar[i] * (1 + 1e-12));
        max_ratio = std::max(max_ratio, T[i] / tbar[i]);
      }
      if (is_bound) {
        CHECK(low > 0);
        CHECK(low <= P);
        ++certified;
      } else {
        CHECK(low == P);
      }
      CHECK((low > 0) == (P > 0));
      if (P > 0) ++compressive;
      else ++tensile;
    }
    INFO("mu " << mu << ": " << certified << " of " << compressive << " compressive states certified");
    CHECK(compressive > 300);
    CHECK(certified > (mu < 0.2 ? 0.9 : 0.25) * compressive);
  }
  CHECK(tensile > 10);
  INFO("largest T / Tbar " << max_ratio);
  CHECK(max_ratio > 0.5);  // the bound is not vacuous: some torque comes within a factor 2 of it
}

TEST_CASE("the bearing-friction fixed point does not depend on its start (D8)", "[dynamics][D8]") {
  // evaluate_from starts the fixed point from given torques (a run passes its previous
  // evaluation's). Whatever the start (the converged torques, a nearby state's, far-off ones, zero),
  // it stops within 1e-13 of the torques' sum of the same fixed point, so every output agrees with
  // the default start to ~1e-12 relative, and the torques are mu_i rho_i |R_i| of the result.
  const Model m = make_model(SimulationInput{});
  const double w = 3200 * kRpm;
  const double k[4] = {m.mu * m.rho1, m.mu * m.rho2, m.mu * m.rho3, m.mu1 * m.rhop};
  int n = 0;
  for (const Sample& x : samples(300, 11u)) {
    const Kinematics kin = kin_of(x, w);
    const Branch br = consistent_branch(m, x.coupled, x.s, kin);
    const Dynamics ref = evaluate(m, br, kin, w);
    Kinematics near = kin;
    near.phi += 1e-3;
    near.phidot *= 1.01;
    const Dynamics d_near = evaluate(m, br, near, w);
    const double scaled[4] = {3 * ref.T[0], 0.1 * ref.T[1], 2 * ref.T[2], 5 * ref.T[3]};
    const double zero[4] = {0, 0, 0, 0};
    const double sumT = ref.T[0] + ref.T[1] + ref.T[2] + ref.T[3];
    REQUIRE(sumT > 0);
    CHECK(std::abs(ref.T[0] - k[0] * ref.R1) <= 1e-15 * sumT);
    CHECK(std::abs(ref.T[3] - k[3] * ref.Rp) <= 1e-15 * sumT);
    for (const double* start : {static_cast<const double*>(ref.T), static_cast<const double*>(d_near.T),
                                static_cast<const double*>(scaled), static_cast<const double*>(zero)}) {
      const Dynamics d = evaluate_from(m, br, kin, w, start);
      INFO((x.coupled ? to_string(x.s) : "free") << " phi " << x.phi / kDeg);
      double dT = 0;
      for (int i = 0; i < 4; ++i) dT += std::abs(d.T[i] - ref.T[i]);
      CHECK(dT <= 3e-13 * sumT);
      CHECK(d.phidd == Approx(ref.phidd).epsilon(1e-11).margin(1e-9 * std::abs(ref.phidd) + 1e-12));
      CHECK(d.Pn == Approx(ref.Pn).epsilon(1e-11).margin(1e-12));
      CHECK(d.F23 == Approx(ref.F23).epsilon(1e-11));
      CHECK(d.friction_power == Approx(ref.friction_power).epsilon(1e-10));
      // Started at the converged torques, one pass confirms them.
      if (start == ref.T) CHECK(d.iterations <= 2);
    }
    ++n;
  }
  CHECK(n == 300);
}

TEST_CASE("the affine bearing reactions of (D8) equal (D5) recomputed from the final forces", "[dynamics][D8][D5]") {
  // evaluate forms the reactions as R0 + sum_j T_j S_j, with the unit-torque columns S_j written out
  // (docs/model.md (D8)), and reports |R_i| from its last pass. Here (D5) is evaluated directly from
  // the returned accelerations and forces: both must agree to the fixed point's tolerance. A wrong
  // column or load term would show up as a difference of the order of the friction torques.
  const Model m = make_model(SimulationInput{});
  REQUIRE(m.mass.rcp == 0.0);  // the pallet's centre of mass on its pivot (Table 3): R_p has no inertial term
  const double w = 3200 * kRpm;
  const BodyMasses& B = m.mass;
  const PlateLayout& L = m.layout;
  using V = Eigen::Vector2d;
  int n = 0;
  for (const Sample& x : samples(200, 5u)) {
    const Kinematics kin = kin_of(x, w);
    Branch br = consistent_branch(m, x.coupled, x.s, kin);
    const Dynamics d = evaluate(m, br, kin, w);
    freeze_mesh_branch(m, br, kin.phi);  // the mesh branch evaluate looked up
    // (D1), (D6): the rotor's centre of mass and its loads.
    const double th1 = rotor_angle(m, kin.phi), wb1 = L.s_rotor * kin.phidot / m.N31;
    const V e1 = L.O1 / L.O1.norm(), e1p(-e1.y(), e1.x());
    const V rcm = B.rcr * (std::cos(th1) * e1 + L.s_rotor * std::sin(th1) * e1p);
    const V zr(-rcm.y(), rcm.x());
    const V acm = (L.s_rotor * d.phidd / m.N31) * zr - wb1 * wb1 * rcm;
    // (G4): the mesh forces on the driven gears, normal along the line of action plus friction.
    auto mesh_force = [&](const MeshGeometry& mg, const MeshFrame& fr, double arc, int k, int side, int s_driven, double F) {
      const MeshPoint p = mesh_point(mg, arc, k);
      const double sg = mesh_friction_sign(side, br.dir_train);
      return V(F * (fr.line + (s_driven * (-sg * m.mu * p.l_p) / (fr.arm0_driven + p.x)) * fr.perp));
    };
    const V G1 = mesh_force(m.mesh1, m.frame1, mesh1_arc(m, kin.phi), br.k1, br.side1, L.s_gear2, d.F12);
    const V G2 = mesh_force(m.mesh2, m.frame2, mesh2_arc(m, kin.phi), br.k2, br.side2, L.s_wheel, d.F23);
    // (E3): the contact force on the wheel, P (kappa n - mu1 s_t u), escapement frame -> plate.
    V Fw(0, 0);
    if (x.coupled) {
      const Constraint c = solve_constraint(m.esc, x.s, kin.phi);
      const double kap = EscapementGeometry::kappa(x.s), s_t = -br.dir_train * br.slide;
      const double st = c.contact.sin_theta, ct = c.contact.cos_theta;
      Fw = d.Pn * L.to_plate(-kap * st - m.mu1 * s_t * ct, kap * ct - m.mu1 * s_t * st);
    }
    const V R1 = B.m1 * acm - B.m1 * w * w * (L.O1 + rcm) - 2.0 * B.m1 * w * wb1 * rcm + G1;
    const V R2 = -B.m2 * w * w * L.O2 - G1 + G2;
    const V R3 = -B.m3 * w * w * L.O3 - G2 - Fw;
    const V Rp = -B.mp * w * w * L.O4 + Fw;
    INFO((x.coupled ? to_string(x.s) : "free") << " phi " << x.phi / kDeg);
    const double scale = R1.norm() + R2.norm() + R3.norm() + Rp.norm();
    CHECK(std::abs(R1.norm() - d.R1) <= 1e-11 * scale);
    CHECK(std::abs(R2.norm() - d.R2) <= 1e-11 * scale);
    CHECK(std::abs(R3.norm() - d.R3) <= 1e-11 * scale);
    CHECK(std::abs(Rp.norm() - d.Rp) <= 1e-11 * scale);
    ++n;
  }
  CHECK(n == 200);
}
