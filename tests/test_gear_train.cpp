// Tests of core/gear_train.{h,cpp}: the involute meshes built from paper Table 4 (contact ratio,
// path of contact, pitch-point distances), the tooth-friction sign and power around the pitch
// point, the mesh boundary guard, and the plate-frame mesh directions.  Reference values are hand
// computations written out here from the Table 4 data.
#include <catch2/catch.hpp>

#include <cmath>

#include "core/dynamics.h"
#include "core/gear_train.h"
#include "core/parameters.h"

using namespace sadfor;

namespace {

const double kPi = std::acos(-1.0);

struct Table4Mesh {
  int N_driver, N_driven;
  double R_P, r_p, R_b, r_b, R_o, r_o;  // mm
};
// Paper Table 4, written out (mm).
const Table4Mesh kMesh1{64, 9, 10.4485, 1.4693, 9.62, 1.35316, 10.53, 1.96};
const Table4Mesh kMesh2{36, 8, 4.8308, 1.0735, 4.2286, 0.93969, 4.93, 1.395};

/// Textbook contact ratio: path of contact sqrt(R_o^2 - R_b^2) + sqrt(r_o^2 - r_b^2) - C sin(nu),
/// C = R_P + r_p the centre distance, over the base pitch 2 pi R_b / N.
struct Hand {
  double nu, path, approach, recess, p_b, cr;
};
Hand hand(const Table4Mesh& t) {
  Hand h;
  h.nu = std::acos(t.R_b / t.R_P);
  const double C = t.R_P + t.r_p;
  h.path = std::sqrt(t.R_o * t.R_o - t.R_b * t.R_b) + std::sqrt(t.r_o * t.r_o - t.r_b * t.r_b) - C * std::sin(h.nu);
  // The pitch point divides C sin(nu) into R_P sin(nu) (driver side) and r_p sin(nu) (driven side).
  h.approach = std::sqrt(t.r_o * t.r_o - t.r_b * t.r_b) - t.r_p * std::sin(h.nu);
  h.recess = std::sqrt(t.R_o * t.R_o - t.R_b * t.R_b) - t.R_P * std::sin(h.nu);
  h.p_b = 2 * kPi * t.R_b / t.N_driver;
  h.cr = h.path / h.p_b;
  return h;
}

MeshGeometry build(const Table4Mesh& t) {
  return make_mesh(t.N_driver, t.N_driven, t.R_P * 1e-3, t.r_p * 1e-3, t.R_b * 1e-3, t.R_o * 1e-3, t.r_o * 1e-3);
}

}  // namespace

// Guards eq. (G1)-(G2): pressure angle, path of contact (approach and recess) and contact ratio of
// both meshes against the hand computation from Table 4 (mesh 1 ~ 1.11, mesh 2 ~ 0.96; the paper's
// nu1 = 22.96 deg, nu2 = 28.915 deg).  The core uses r_b = R_b / ratio instead of Table 4's r_b,
// which differs by 3e-4 relative for mesh 1, hence the 1e-3 tolerance.
TEST_CASE("contact ratios match a hand computation from Table 4", "[gear][G2]") {
  struct Case {
    const Table4Mesh* t;
    double cr_expected, nu_deg;
  };
  for (const Case& c : {Case{&kMesh1, 1.11, 22.96}, Case{&kMesh2, 0.96, 28.915}}) {
    const MeshGeometry m = build(*c.t);
    const Hand h = hand(*c.t);
    INFO("mesh N_driver = " << c.t->N_driver << ": core CR " << m.contact_ratio << " hand " << h.cr);
    CHECK(m.nu == Approx(h.nu).epsilon(1e-14));
    // Table 4 prints nu1 = 22.96 deg; acos(9.62/10.4485) = 22.9704 (the table rounds loosely).
    CHECK(m.nu * 180 / kPi == Approx(c.nu_deg).margin(0.015));
    CHECK(m.p_b == Approx(h.p_b * 1e-3).epsilon(1e-14));
    CHECK(m.approach == Approx(h.approach * 1e-3).epsilon(1e-3));
    CHECK(m.recess == Approx(h.recess * 1e-3).epsilon(1e-3));
    CHECK(m.contact_ratio == Approx(h.cr).epsilon(1e-3));
    CHECK(m.contact_ratio == Approx(c.cr_expected).margin(0.005));
    CHECK(m.ratio == Approx(double(c.t->N_driver) / c.t->N_driven).epsilon(1e-15));
    // Conjugate action, eq. (G1): r_b = R_b / ratio agrees with Table 4's r_b to 3e-4.
    CHECK(m.r_b == Approx(c.t->r_b * 1e-3).epsilon(3e-4));
    // The single-pair cell is centred on the overlap (CR > 1) or the gap (CR < 1) of the path.
    const double before = m.x_cell + m.approach, after = m.recess - (m.x_cell + m.p_b);
    CHECK(before == Approx(after).margin(1e-15));
  }
}

// Guards the decomposition of the line of action: l_d + l_p = L_d + L_p = (R_b + r_b) tan(nu) at
// every contact position, and it equals the hand value C sin(nu) between the tangency points.
// Also mesh_cell/mesh_point: the contact of the loaded cell lies in [x_cell, x_cell + p_b).
TEST_CASE("friction moment arms sum to the tangency distance", "[gear][G3]") {
  for (const Table4Mesh* t : {&kMesh1, &kMesh2}) {
    const MeshGeometry m = build(*t);
    const double C = (t->R_P + t->r_p) * 1e-3;
    const double ref = (m.R_b + m.r_b) * std::tan(m.nu);
    CHECK(ref == Approx(C * std::sin(m.nu)).epsilon(1e-5));
    for (double s = -3 * m.p_b; s <= 3 * m.p_b; s += 0.137 * m.p_b) {
      const int k = mesh_cell(m, s);
      const MeshPoint p = mesh_point(m, s, k);
      CHECK(p.l_d + p.l_p == Approx(ref).epsilon(1e-13));
      CHECK(p.x >= m.x_cell - 1e-18);
      CHECK(p.x < m.x_cell + m.p_b + 1e-18);
      CHECK(p.l_d == Approx(m.R_b * std::tan(m.nu) + p.x).epsilon(1e-13));
    }
  }
}

// Guards eq. (G3): the friction sign changes at the pitch point (approach vs recess) and with the
// direction of rotation, and the friction power sigma*mu*F*(l_d*w_d - l_p*w_p) is <= 0 on both
// sides and for both directions, continuous with magnitude proportional to |x| (-> 0 at the pitch
// point): it equals -mu F |x| |w_d| (1 + ratio), the sliding speed of involute teeth.
TEST_CASE("tooth friction dissipates on both sides of the pitch point", "[gear][G3]") {
  CHECK(mesh_friction_sign(-1, 1) == -mesh_friction_sign(1, 1));
  CHECK(mesh_friction_sign(-1, 1) == -mesh_friction_sign(-1, -1));
  CHECK(std::abs(mesh_friction_sign(1, 1)) == 1.0);
  const double mu = 0.1, F = 0.37;
  for (const Table4Mesh* t : {&kMesh1, &kMesh2}) {
    const MeshGeometry m = build(*t);
    for (int dir : {1, -1}) {
      const double w_d = dir * 12.5;       // driver angular velocity, rad/s
      const double w_p = w_d * m.ratio;    // driven turns ratio times faster
      double prev = 0;
      bool first = true;
      for (double x = -0.8 * m.approach; x <= 0.8 * m.recess; x += 0.01 * m.p_b) {
        if (x == 0.0) continue;
        const int side = x > 0 ? 1 : -1;
        const MeshPoint p = mesh_point(m, x, 0);
        const double sigma = mesh_friction_sign(side, dir);
        const double power = sigma * mu * F * (p.l_d * w_d - p.l_p * w_p);
        INFO("dir " << dir << " x " << x << " power " << power);
        CHECK(power <= 0.0);
        const double expected = -mu * F * std::abs(x) * std::abs(w_d) * (1 + m.ratio);
        CHECK(power == Approx(expected).epsilon(1e-6).margin(1e-12 * mu * F * m.p_b * std::abs(w_d)));
        if (!first) CHECK(std::abs(power - prev) <= mu * F * 0.011 * m.p_b * std::abs(w_d) * (1 + m.ratio));
        prev = power;
        first = false;
      }
      // At the pitch point itself the sliding speed vanishes.
      const MeshPoint p0 = mesh_point(m, 0.0, 0);
      CHECK(std::abs(p0.l_d * w_d - p0.l_p * w_p) < 1e-12 * m.R_b * std::abs(w_d));
    }
  }
}

// Guards make_mesh_frame: the line of action is a unit vector at the pressure angle nu to the
// driver's pitch-point velocity (tangent) with its radial part pushing the driven gear away; the
// perp is z x line; the friction arm about the driven pivot at contact x is arm0_driven + x =
// -(L_p - x) = -l_p (to the 1e-5 consistency of Table 4's radii with the tooth ratio); and the normal force on the driven gear turns it in its forward sense with
// moment arm r_b.  Checked for both meshes on the nominal plate layout.
TEST_CASE("MeshFrame directions and arms", "[gear][frame]") {
  const Model model = make_model(SimulationInput{});
  struct Case {
    const MeshGeometry* m;
    const MeshFrame* f;
    Eigen::Vector2d Od, On;
    int s_d, s_n;
  };
  const PlateLayout& L = model.layout;
  for (const Case& c : {Case{&model.mesh1, &model.frame1, L.O1, L.O2, L.s_rotor, L.s_gear2},
                        Case{&model.mesh2, &model.frame2, L.O2, L.O3, L.s_gear2, L.s_wheel}}) {
    const MeshGeometry& m = *c.m;
    const MeshFrame& f = *c.f;
    const Eigen::Vector2d n = (c.On - c.Od) / (c.On - c.Od).norm();
    const Eigen::Vector2d t = c.s_d * Eigen::Vector2d(-n.y(), n.x());
    CHECK(f.line.norm() == Approx(1.0).epsilon(1e-15));
    CHECK(f.line.dot(t) == Approx(std::cos(m.nu)).epsilon(1e-14));
    CHECK(f.line.dot(n) == Approx(std::sin(m.nu)).epsilon(1e-14));
    CHECK(f.perp.x() == Approx(-f.line.y()).margin(1e-16));
    CHECK(f.perp.y() == Approx(f.line.x()).margin(1e-16));
    // Centre distance of the layout equals R_P + r_p (Table 4).
    CHECK((c.On - c.Od).norm() == Approx(m.R_P + m.r_p).epsilon(1e-12));
    for (double x : {-0.5 * m.approach, 0.0, 0.5 * m.recess}) {
      const MeshPoint p = mesh_point(m, x, 0);
      // Independent arm: contact point C = P0 + x * line, arm = ((C - O_n) x perp).z.
      const Eigen::Vector2d P0 = c.Od + m.R_P * n;
      const Eigen::Vector2d Cpt = P0 + x * f.line;
      const Eigen::Vector2d r = Cpt - c.On;
      const double arm = r.x() * f.perp.y() - r.y() * f.perp.x();
      CHECK(f.arm0_driven + p.x == Approx(arm).margin(1e-15));
      // Table 4's R_P / r_p differs from N_driver / N_driven by 1.4e-5 (mesh 1) and 1.0e-5 (mesh 2):
      // the plate geometry uses r_p, L_p uses r_b = R_b / ratio, so they agree to that level.
      CHECK(f.arm0_driven + p.x == Approx(-p.l_p).epsilon(3e-5));
      // Moment of the unit normal force about the driven pivot, in the driven forward sense.
      const double mom = c.s_n * (r.x() * f.line.y() - r.y() * f.line.x());
      CHECK(mom == Approx(m.r_b).epsilon(3e-5));
    }
    CHECK(c.s_n == -c.s_d);
  }
}

// Guards mesh_boundary_guard, the MeshHandOver/MeshPitch guard function (docs/model.md §9.2): a
// triangle wave in u = x/p_b with the zeros and signs of sin(pi u), slope +-pi at the zeros (as
// the sine's) and continuous (|change| <= pi |du| everywhere, also across its zeros and peaks).
TEST_CASE("the mesh boundary guard has the zeros and signs of sin(pi x / p_b)", "[gear][guard]") {
  for (const Table4Mesh* t : {&kMesh1, &kMesh2}) {
    const double p = build(*t).p_b;
    INFO("p_b = " << p);
    for (int k = -6; k <= 6; ++k) {
      CHECK(std::fabs(mesh_boundary_guard(k * p, p)) <= 1e-14);
      // Either side of the zero: the sine's sign and, to first order, its value.
      for (double du : {1e-9, 1e-6, 1e-3}) {
        for (double side : {-1.0, 1.0}) {
          const double x = (k + side * du) * p;
          const double tri = mesh_boundary_guard(x, p), sine = std::sin(kPi * x / p);
          CHECK((tri > 0) == (sine > 0));
          CHECK(tri == Approx(sine).epsilon(1e-6 + du * du * 2));
        }
      }
    }
    const double du = 1e-3;
    double prev = mesh_boundary_guard(-6.0 * p, p);
    for (double u = -6.0 + du; u <= 6.0; u += du) {
      const double tri = mesh_boundary_guard(u * p, p), sine = std::sin(kPi * u);
      if (std::fabs(sine) > 1e-9) CHECK((tri > 0) == (sine > 0));
      CHECK(std::fabs(tri - prev) <= kPi * du * (1 + 1e-9));
      CHECK(std::fabs(tri) <= kPi / 2 + 1e-12);
      prev = tri;
    }
  }
}
