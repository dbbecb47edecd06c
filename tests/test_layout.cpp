// Tests of core/layout.{h,cpp}: the pivots satisfy every distance of paper Table 4, the mirror
// flags move a pivot to the other side of the previous centre line, the senses alternate through
// the meshes, and a layout that cannot close is named by the key that breaks it.
#include <catch2/catch.hpp>

#include <cmath>

#include "core/layout.h"
#include "core/parameters.h"

using namespace sadfor;

namespace {
double cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }
}  // namespace

TEST_CASE("pivots meet the distances of Table 4", "[layout]") {
  const TrainDesign t;
  const double a_mm = 5.656;
  for (bool mw : {false, true}) {
    for (bool mp : {false, true}) {
      TrainDesign m = t;
      m.mirror_wheel = mw;
      m.mirror_pallet = mp;
      const PlateLayout L = make_layout(m, a_mm);
      INFO("mirror_wheel " << mw << " mirror_pallet " << mp);
      CHECK(L.O1.norm() == Approx(t.R1_mm * 1e-3).epsilon(1e-12));
      CHECK(L.O2.norm() == Approx(t.R2_mm * 1e-3).epsilon(1e-12));
      CHECK(L.O3.norm() == Approx(t.R3_mm * 1e-3).epsilon(1e-12));
      CHECK(L.O4.norm() == Approx(t.R4_mm * 1e-3).epsilon(1e-12));
      CHECK((L.O2 - L.O1).norm() == Approx((t.R_P1_mm + t.r_p2_mm) * 1e-3).epsilon(1e-12));
      CHECK((L.O3 - L.O2).norm() == Approx((t.R_P2_mm + t.r_p3_mm) * 1e-3).epsilon(1e-12));
      CHECK((L.O4 - L.O3).norm() == Approx(a_mm * 1e-3).epsilon(1e-12));
      // Escapement frame: unit, orthogonal, x from the pallet to the wheel pivot.
      CHECK(L.ex.norm() == Approx(1.0));
      CHECK(L.ey.norm() == Approx(1.0));
      CHECK(std::abs(L.ex.dot(L.ey)) < 1e-14);
      CHECK((L.O4 + a_mm * 1e-3 * L.ex - L.O3).norm() < 1e-15);
    }
  }
}

TEST_CASE("mirror flags put a pivot on the other side of the previous centre line", "[layout]") {
  TrainDesign t;
  const PlateLayout a = make_layout(t, 5.656);
  t.mirror_wheel = true;
  const PlateLayout b = make_layout(t, 5.656);
  // The wheel pivot swaps sides of the line from the spin axis through gear 2's pivot.
  CHECK(cross(a.O2, a.O3) * cross(b.O2, b.O3) < 0);
  t.mirror_wheel = false;
  t.mirror_pallet = true;
  const PlateLayout c = make_layout(t, 5.656);
  CHECK(cross(a.O3, a.O4) * cross(c.O3, c.O4) < 0);
  CHECK((a.O3 - c.O3).norm() < 1e-15);
}

TEST_CASE("rotation senses alternate through the external meshes", "[layout]") {
  TrainDesign t;
  for (int s : {1, -1}) {
    t.rotor_sense = s;
    const PlateLayout L = make_layout(t, 5.656);
    CHECK(L.s_rotor == s);
    CHECK(L.s_gear2 == -s);
    CHECK(L.s_wheel == s);
    // The escapement frame is right-handed in the plate exactly when the wheel turns with the spin.
    CHECK(cross(L.ex, L.ey) == Approx(static_cast<double>(s)));
  }
}

TEST_CASE("a layout that cannot close names the key", "[layout]") {
  TrainDesign t;
  CHECK(check_layout(t, 5.656).empty());
  t.R2_mm = 30.0;  // rotor/gear-2 centre distance 11.9 mm cannot reach from R1 = 6.35 mm
  CHECK(check_layout(t, 5.656).rfind("train.R2_mm: value 30", 0) == 0);
  t = TrainDesign{};
  t.R4_mm = 1.0;
  CHECK(check_layout(t, 5.656).rfind("train.R4_mm: value 1", 0) == 0);
}
