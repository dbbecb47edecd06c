// The contact invariant checked from the outside: tests/penetration_checker.h recomputes, from the
// history CSV and the JSON that `sadfor simulate` writes, how deep any tooth tip is inside any
// pallet solid. Its geometry is re-derived from docs/model.md section 2 and never calls core/, so
// these tests check the simulator's output, and (planted penetration, section 2.5 numbers) that the
// checker itself can tell a violation from a clean run.
//
// Newton runs with e_r > 0 are not asserted here: they currently let tips pass through the faces in
// free flight (scripts/contact_sweep.sh measures it); the physics fix belongs elsewhere.
#include <catch2/catch.hpp>

#include <charconv>
#include <cmath>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/cli_support.h"
#include "tests/penetration_checker.h"

using namespace sadfor_test;
using namespace sadfor_check;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

/// One simulate run with its history, kept as text so that tests can alter single cells.
struct RunOutput {
  nlohmann::json out;
  std::string csv;
};

RunOutput simulate_with_history(const Scratch& s, const std::string& sets = "") {
  const fs::path h = s.path("h.csv");
  const Run r = run_sadfor(s, "simulate " + sets + " --history '" + h.string() + "'");
  INFO("stderr: " << r.err);
  REQUIRE(r.status == 0);
  return {nlohmann::json::parse(r.out), read(h)};
}

std::vector<HistoryRow> rows_of(const std::string& csv) {
  std::istringstream in(csv);
  return read_history_csv(in);
}

/// The nominal design as docs/model.md section 2.5 states it.
Geometry section_2_5_design() {
  Geometry G;
  G.a = 5.656;
  G.b = 4.25;
  G.c = 3.332;
  G.lambda = 94.574 * kDeg;
  G.alpha_en = 42.713 * kDeg;
  G.alpha_ex = 30.287 * kDeg;
  G.face_en = G.face_ex = 1.6;
  G.n_teeth = 22;
  return G;
}

/// The pallet angle psi at which the tip at phi_tip touches face f, by bisection of the gap over a
/// bracket that holds the physical root only (the other root of (M5) is about 180 deg away).
double contact_psi(const Geometry& G, Face f, double phi_tip, double lo, double hi) {
  double glo = tip_on_face(G, f, phi_tip, lo).gap;
  REQUIRE(glo * tip_on_face(G, f, phi_tip, hi).gap < 0);
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    const double gm = tip_on_face(G, f, phi_tip, mid).gap;
    if ((gm < 0) == (glo < 0)) {
      lo = mid;
      glo = gm;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

/// The pallet angle that puts the tip at phi_tip a distance `depth` behind face f, from the closed
/// form (M5) solved with a shifted line, so the planted value does not come from the checker's code.
/// f = rho sin(beta_T - theta) + c sin(alpha) and gap = kappa f; gap = -depth means f = -kappa depth.
double psi_planting(const Geometry& G, Face f, double phi_tip, double depth) {
  const double tx = G.a + G.b * std::cos(phi_tip), ty = G.b * std::sin(phi_tip);
  const double rho = std::hypot(tx, ty), beta_t = std::atan2(ty, tx);
  const double f_target = -kappa(f) * depth;
  const double theta = beta_t + std::asin((G.c * std::sin(G.alpha(f)) - f_target) / rho);
  const double arm_offset = f == Face::Entrance ? 0.0 : -G.lambda;
  return theta - G.alpha(f) - arm_offset;
}

/// The CSV text with the psi cell of data row `row` replaced.
std::string with_psi(const std::string& csv, std::size_t row, double psi) {
  std::vector<std::string> lines;
  std::istringstream in(csv);
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  REQUIRE(row + 1 < lines.size());
  std::string& line = lines[row + 1];
  const std::size_t psi_col = 3;  // t_s, phi_rad, phidot_rad_s, psi_rad
  REQUIRE(lines[0].rfind("t_s,phi_rad,phidot_rad_s,psi_rad,", 0) == 0);
  std::size_t start = 0;
  for (std::size_t k = 0; k < psi_col; ++k) start = line.find(',', start) + 1;
  const std::size_t end = line.find(',', start);
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, psi);
  line.replace(start, end - start, std::string(buf, res.ptr));
  std::string outtext;
  for (const std::string& l : lines) outtext += l + '\n';
  return outtext;
}

/// The coupled row of the given phase whose engaged tip sits farthest from both ends of its face.
std::size_t mid_face_row(const Geometry& G, const std::vector<HistoryRow>& rows, const std::string& phase, Face f) {
  std::size_t best = rows.size();
  double best_margin = 0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (rows[i].phase != phase) continue;
    const TipOnFace k = tip_on_face(G, f, rows[i].phi + rows[i].tooth * G.pitch(), rows[i].psi);
    const double margin = std::min(k.g, G.face_length(f) - k.g);
    if (margin > best_margin) {
      best_margin = margin;
      best = i;
    }
  }
  REQUIRE(best < rows.size());
  REQUIRE(best_margin > 0.1);
  return best;
}

int run_checker(const Scratch& s, const std::string& json_path, const std::string& csv_path, const std::string& tol,
                std::string& line) {
  const fs::path out = s.path("checker.txt");
  const std::string cmd = std::string("'") + CHECK_PENETRATION_BINARY + "' '" + json_path + "' '" + csv_path + "' " +
                          tol + " >'" + out.string() + "' 2>/dev/null </dev/null";
  const int raw = std::system(cmd.c_str());
  line = read(out);
  return (raw != -1 && WIFEXITED(raw)) ? WEXITSTATUS(raw) : -1;
}

}  // namespace

TEST_CASE("contact invariant: the nominal plastic run keeps every tip out of both pallet solids") {
  Scratch s("nominal");
  const RunOutput run = simulate_with_history(s);
  CHECK(run.out.at("status") == "armed");
  const Geometry G = geometry_from_json(run.out);
  const std::vector<HistoryRow> rows = rows_of(run.csv);
  REQUIRE(rows.size() > 1000);

  const Report rep = check_history(G, rows, 1e-6);
  INFO("worst " << describe(rep.worst, rep.max_depth_mm));
  CHECK(rep.rows == rows.size());
  CHECK(rep.max_depth_mm < 1e-6);
  CHECK(rep.max_face_depth_mm < 1e-6);
  CHECK(rep.rows_over_tol == 0);

  // A checker that looked at the wrong teeth or had a sign wrong would pass the lines above
  // vacuously; on the simulator's coupled rows it must find the engaged tip on its own face.
  std::size_t coupled = 0;
  for (const HistoryRow& r : rows) {
    if (r.phase == "free") continue;
    ++coupled;
    const Face f = r.phase == "entrance_coupled" ? Face::Entrance : Face::Exit;
    const auto [j0, j1] = teeth_facing_pallet(G, r.phi);
    CHECK(r.tooth >= j0);
    CHECK(r.tooth <= j1);
    const TipOnFace k = tip_on_face(G, f, r.phi + r.tooth * G.pitch(), r.psi);
    CHECK(std::abs(k.gap) < 1e-9);
    CHECK(k.g >= -1e-9);
    CHECK(k.g <= G.face_length(f) + 1e-9);
  }
  CHECK(coupled > 100);
}

TEST_CASE("contact invariant: a tip planted inside a face is found at its row, tooth and face") {
  Scratch s("planted");
  const RunOutput run = simulate_with_history(s);
  const Geometry G = geometry_from_json(run.out);
  const std::vector<HistoryRow> rows = rows_of(run.csv);

  const std::size_t en = mid_face_row(G, rows, "entrance_coupled", Face::Entrance);
  const std::size_t ex = mid_face_row(G, rows, "exit_coupled", Face::Exit);
  const HistoryRow& ren = rows[en];
  const HistoryRow& rex = rows[ex];
  std::string csv = with_psi(run.csv, en, psi_planting(G, Face::Entrance, ren.phi + ren.tooth * G.pitch(), 0.010));
  csv = with_psi(csv, ex, psi_planting(G, Face::Exit, rex.phi + rex.tooth * G.pitch(), 0.004));

  const Report rep = check_history(G, rows_of(csv), 1e-3);
  CHECK(rep.max_depth_mm == Approx(0.010).margin(1e-9));
  CHECK(rep.worst.row == en);
  CHECK(rep.worst.t == ren.t);
  CHECK(rep.worst.tooth == ren.tooth);
  CHECK(rep.worst.face == Face::Entrance);
  CHECK(rep.max_face_depth_mm == Approx(0.010).margin(1e-9));
  CHECK(rep.rows_over_tol == 2);
  CHECK(rep.episodes_over_tol == 2);

  // Only the exit plant, to see it measured as well (4 um: over 1 um, under 5 um).
  const Report rex_only =
      check_history(G, rows_of(with_psi(run.csv, ex, psi_planting(G, Face::Exit, rex.phi + rex.tooth * G.pitch(), 0.004))), 1e-3);
  CHECK(rex_only.max_depth_mm == Approx(0.004).margin(1e-9));
  CHECK(rex_only.worst.row == ex);
  CHECK(rex_only.worst.tooth == rex.tooth);
  CHECK(rex_only.worst.face == Face::Exit);
  CHECK(check_history(G, rows_of(csv), 0.005).rows_over_tol == 1);

  // The command-line checker passes the real history and fails the planted one.
  const std::string json_path = s.write("out.json", run.out.dump());
  const std::string clean = s.path("h.csv").string();
  const std::string planted = s.write("planted.csv", csv);
  std::string line;
  CHECK(run_checker(s, json_path, clean, "1e-6", line) == 0);
  CHECK(line.rfind("max_depth_mm=", 0) == 0);
  CHECK(line.find(" rows_over_tol=0 ") != std::string::npos);
  CHECK(run_checker(s, json_path, planted, "1e-3", line) == 1);
  INFO(line);
  CHECK(line.rfind("max_depth_mm=0.01 rows_over_tol=2 worst=" + std::to_string(en) + ",", 0) == 0);
  CHECK(line.find("," + std::to_string(ren.tooth) + ",entrance ") != std::string::npos);
  CHECK(run_checker(s, json_path, s.path("missing.csv").string(), "1e-3", line) == 2);
}

TEST_CASE("contact invariant: the checker's geometry reproduces docs/model.md section 2.5") {
  const Geometry G = section_2_5_design();

  // Entrance contact at phi = 139 deg: psi = 43.52 deg, g = 0.495 mm.
  const double psi_en = contact_psi(G, Face::Entrance, 139.0 * kDeg, 30.0 * kDeg, 60.0 * kDeg);
  CHECK(psi_en / kDeg == Approx(43.52).margin(0.005));
  CHECK(tip_on_face(G, Face::Entrance, 139.0 * kDeg, psi_en).g == Approx(0.495).margin(0.0005));
  // The normal force pushes the pallet towards +psi, so a pallet turned further that way is clear.
  CHECK(tip_on_face(G, Face::Entrance, 139.0 * kDeg, psi_en + 0.1 * kDeg).gap > 0);
  CHECK(tip_on_face(G, Face::Entrance, 139.0 * kDeg, psi_en - 0.1 * kDeg).gap < 0);

  // Exit contact at phi = 212 deg: psi = 50.10 deg, g = 0.336 mm; there the pallet is driven to -psi.
  const double psi_ex = contact_psi(G, Face::Exit, 212.0 * kDeg, 35.0 * kDeg, 65.0 * kDeg);
  CHECK(psi_ex / kDeg == Approx(50.10).margin(0.005));
  CHECK(tip_on_face(G, Face::Exit, 212.0 * kDeg, psi_ex).g == Approx(0.336).margin(0.0005));
  CHECK(tip_on_face(G, Face::Exit, 212.0 * kDeg, psi_ex - 0.1 * kDeg).gap > 0);
  CHECK(tip_on_face(G, Face::Exit, 212.0 * kDeg, psi_ex + 0.1 * kDeg).gap < 0);

  // The tip circle meets the arm-tip circle at phi = 180 -+ 35.886 deg.
  for (const double phi : {144.114, 215.886}) {
    const double tx = G.a + G.b * std::cos(phi * kDeg), ty = G.b * std::sin(phi * kDeg);
    CHECK(std::hypot(tx, ty) == Approx(G.c).margin(1e-4));
  }

  // Depth is the distance to the nearest side of the half-strip, and zero outside it.
  CHECK(penetration_depth({-0.3, 0.1}, 1.6) == Approx(0.1));
  CHECK(penetration_depth({-0.3, 1.55}, 1.6) == Approx(0.05));
  CHECK(penetration_depth({-0.02, 0.8}, 1.6) == Approx(0.02));
  CHECK(penetration_depth({0.02, 0.8}, 1.6) == 0.0);
  CHECK(penetration_depth({-0.02, -0.1}, 1.6) == 0.0);
  CHECK(penetration_depth({-0.02, 1.7}, 1.6) == 0.0);
  CHECK(face_depth({-0.3, 0.1}, 1.6) == Approx(0.3));

  // Teeth checked: exactly those with phi_j in [90, 270] deg, the simulator's unbounded indices.
  const double phi = 139.0 * kDeg - 40 * G.pitch();
  const auto [j0, j1] = teeth_facing_pallet(G, phi);
  for (int j = j0 - 3; j <= j1 + 3; ++j) {
    const double a = phi + j * G.pitch();
    CHECK((j >= j0 && j <= j1) == (a >= 90.0 * kDeg && a <= 270.0 * kDeg));
  }
}

TEST_CASE("contact invariant: the simulated pallet is the one docs/model.md section 2.3 constructs") {
  // The checker takes c and the face angles from the JSON "geometry" block; this own copy of the
  // construction (anchors Table 1 and Table 5 row 4) keeps that block honest for the default design.
  Scratch s("construction");
  const Run r = run_sadfor(s, "simulate --set design.lambda_deg=93.4 --set design.L_prime_mm=2.27");
  REQUIRE(r.status == 0);
  const Geometry G = geometry_from_json(nlohmann::json::parse(r.out));
  const double k1 = 3.332 * std::cos(0.5 * 94.574 * kDeg), k2 = 3.25 * std::cos(0.5 * 95.49 * kDeg);
  const double d1 = 0.5 * 94.574 - 30.2869, d2 = 0.5 * 95.49 - 30.43;
  const double w = (2.27 - 2.30) / (2.25 - 2.30);
  CHECK(G.c == Approx((k1 + w * (k2 - k1)) / std::cos(0.5 * 93.4 * kDeg)).epsilon(1e-12));
  CHECK(G.alpha_en / kDeg == Approx(90.0 - 0.5 * 93.4).epsilon(1e-12));
  CHECK(G.alpha_ex / kDeg == Approx(0.5 * 93.4 - (d1 + w * (d2 - d1))).epsilon(1e-12));
  CHECK(G.lambda / kDeg == Approx(93.4).epsilon(1e-15));
  CHECK(G.b == 4.25);
  CHECK(G.n_teeth == 22);
}
