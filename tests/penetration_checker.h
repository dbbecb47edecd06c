// An independent check of the contact invariant "no tooth tip is ever inside a pallet solid",
// recomputed from what `sadfor simulate --history` writes: the history CSV (t, phi, psi per row) and
// the simulate JSON (the resolved input and its "geometry" block).
//
// It deliberately does not include core/: the geometry is re-derived from docs/model.md section 2,
// so a sign or frame error in core/escapement.* (or in the guards built on it) cannot hide itself.
// Frame: pallet pivot O_P at the origin, wheel pivot O_S at (a, 0). Tooth j tip
// T_j = (a + b cos phi_j, b sin phi_j), phi_j = phi + j*Delta, Delta = 2 pi / N. Arm tips
// P_en = c e(psi), P_ex = c e(psi - lambda). Face direction theta = arm angle + alpha, u = e(theta),
// n = (-sin theta, cos theta). f = n.(T - P), gap = kappa f (kappa_en = -1, kappa_ex = +1), position
// along the face g = sigma u.(T - P) (sigma_en = +1, sigma_ex = -1). The solid behind a face is the
// half-strip {gap < 0, 0 < g < l}, l the face length.
//
// The check sees the recorded rows only: a tip that enters and leaves a solid between two rows is
// missed, so a clean report bounds the violation at the sampled instants, not in between.
//
// Lengths are in mm, angles in rad, throughout.
#pragma once

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <numbers>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace sadfor_check {

enum class Face { Entrance, Exit };

inline const char* face_name(Face f) { return f == Face::Entrance ? "entrance" : "exit"; }

/// The escapement as the run saw it: mm and rad.
struct Geometry {
  double a = 0, b = 0, c = 0;
  double lambda = 0, alpha_en = 0, alpha_ex = 0;
  double face_en = 0, face_ex = 0;
  int n_teeth = 0;

  double pitch() const { return 2.0 * std::numbers::pi / n_teeth; }
  double alpha(Face f) const { return f == Face::Entrance ? alpha_en : alpha_ex; }
  double face_length(Face f) const { return f == Face::Entrance ? face_en : face_ex; }
  double arm_angle(Face f, double psi) const { return f == Face::Entrance ? psi : psi - lambda; }
};

/// kappa: the sign that makes the gap positive on the wheel's free side of the face.
inline double kappa(Face f) { return f == Face::Entrance ? -1.0 : 1.0; }
/// sigma: the face runs on beyond the arm tip along +u (entrance) or back along -u (exit).
inline double sigma(Face f) { return f == Face::Entrance ? 1.0 : -1.0; }

/// Reads the geometry from a simulate JSON: a, b, lambda, N and the face lengths from the echoed
/// input, c and the two face angles from "geometry" (the only place the constructed pallet is given).
inline Geometry geometry_from_json(const nlohmann::json& out) {
  constexpr double deg = std::numbers::pi / 180.0;
  if (!out.contains("input") || !out.contains("geometry"))
    throw std::runtime_error("simulate JSON lacks \"input\" or \"geometry\"");
  const nlohmann::json& d = out.at("input").at("design");
  const nlohmann::json& g = out.at("geometry");
  Geometry G;
  G.a = d.at("a_mm").get<double>();
  G.b = d.at("b_mm").get<double>();
  G.lambda = d.at("lambda_deg").get<double>() * deg;
  G.n_teeth = d.at("n_teeth").get<int>();
  G.face_en = d.at("face_length_en_mm").get<double>();
  G.face_ex = d.at("face_length_ex_mm").get<double>();
  G.c = g.at("c_mm").get<double>();
  G.alpha_en = g.at("alpha_en_deg").get<double>() * deg;
  G.alpha_ex = g.at("alpha_ex_deg").get<double>() * deg;
  if (G.n_teeth < 1) throw std::runtime_error("simulate JSON: n_teeth < 1");
  return G;
}

/// A tip against one face, in mm.
struct TipOnFace {
  double gap;  ///< kappa * signed distance from the face line; < 0 on the solid's side
  double g;    ///< position of the tip's foot along the face from the arm tip
};

/// Straight from the vectors (not from the simulator's closed form (M4)/(M6)), so that an algebra
/// slip in either would show up as a disagreement.
inline TipOnFace tip_on_face(const Geometry& G, Face f, double phi_tip, double psi) {
  const double tx = G.a + G.b * std::cos(phi_tip), ty = G.b * std::sin(phi_tip);
  const double beta = G.arm_angle(f, psi);
  const double px = G.c * std::cos(beta), py = G.c * std::sin(beta);
  const double theta = beta + G.alpha(f);
  const double ux = std::cos(theta), uy = std::sin(theta);
  const double dx = tx - px, dy = ty - py;
  const double fn = -uy * dx + ux * dy;  // n.(T - P), n = (-sin theta, cos theta)
  return {kappa(f) * fn, sigma(f) * (ux * dx + uy * dy)};
}

/// Distance from a tip inside the half-strip to its nearest boundary, min(-gap, g, l - g); 0 outside.
inline double penetration_depth(const TipOnFace& k, double face_length) {
  if (!(k.gap < 0 && k.g > 0 && k.g < face_length)) return 0.0;
  return std::min({-k.gap, k.g, face_length - k.g});
}

/// Depth below the face line alone (-gap) for a tip whose foot is on the face (0 < g < l); 0 else.
/// Larger than penetration_depth when a tip is deep but near an end of the face.
inline double face_depth(const TipOnFace& k, double face_length) {
  if (!(k.gap < 0 && k.g > 0 && k.g < face_length)) return 0.0;
  return -k.gap;
}

/// Teeth checked at a wheel angle phi (of tooth 0): those with phi_j in [90, 270] deg, the half of
/// the wheel that faces the pallet (the point nearest O_P is at 180 deg). The solids are modelled
/// as half-strips unbounded behind the faces; a tooth on the far side of the wheel could fall into
/// that unbounded extension although the real pallet body ends long before it. Every working tooth
/// lies well inside this sector (the working regions are around 144 and 216 deg, docs/model.md 2.5;
/// the simulator's own candidate sectors are [95, 185] and [175, 265] deg).
/// Indices are the simulator's unbounded ones: phi_j = phi + j Delta without reduction mod 2 pi.
inline std::pair<int, int> teeth_facing_pallet(const Geometry& G, double phi) {
  const double pi = std::numbers::pi, p = G.pitch();
  return {static_cast<int>(std::ceil((0.5 * pi - phi) / p)), static_cast<int>(std::floor((1.5 * pi - phi) / p))};
}

struct HistoryRow {
  double t = 0, phi = 0, psi = 0;  ///< s, rad, rad
  std::string phase;
  int tooth = -1;  ///< engaged tooth in coupled rows, -1 in free rows
};

inline double parse_double(std::string_view s, std::size_t line) {
  double v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size())
    throw std::runtime_error("history CSV line " + std::to_string(line) + ": not a number: " + std::string(s));
  return v;
}

/// Reads the history CSV, finding the columns by name in the header (output.cpp's history_csv).
inline std::vector<HistoryRow> read_history_csv(std::istream& in) {
  auto split = [](const std::string& line) {
    std::vector<std::string_view> cells;
    std::string_view rest(line);
    for (;;) {
      const auto pos = rest.find(',');
      cells.push_back(rest.substr(0, pos));
      if (pos == std::string_view::npos) return cells;
      rest.remove_prefix(pos + 1);
    }
  };
  std::string line;
  if (!std::getline(in, line)) throw std::runtime_error("history CSV is empty");
  const std::vector<std::string_view> header = split(line);
  auto column = [&header](std::string_view name) {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return i;
    throw std::runtime_error("history CSV header lacks column " + std::string(name));
  };
  const std::size_t ct = column("t_s"), cphi = column("phi_rad"), cpsi = column("psi_rad"), cph = column("phase"),
                    ctooth = column("tooth");
  std::vector<HistoryRow> rows;
  std::size_t line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    const std::vector<std::string_view> cells = split(line);
    if (cells.size() != header.size())
      throw std::runtime_error("history CSV line " + std::to_string(line_no) + ": " + std::to_string(cells.size()) +
                               " cells, header has " + std::to_string(header.size()));
    HistoryRow r;
    r.t = parse_double(cells[ct], line_no);
    r.phi = parse_double(cells[cphi], line_no);
    r.psi = parse_double(cells[cpsi], line_no);
    r.phase = std::string(cells[cph]);
    r.tooth = static_cast<int>(parse_double(cells[ctooth], line_no));
    rows.push_back(std::move(r));
  }
  return rows;
}

/// Where a depth was found.
struct Location {
  std::size_t row = 0;  ///< 0-based data row of the CSV (file line row + 2)
  double t = 0;         ///< s
  int tooth = 0;
  Face face = Face::Entrance;
};

struct Report {
  double max_depth_mm = 0;  ///< deepest min(-gap, g, l - g) over all rows, teeth and faces
  Location worst;           ///< meaningful when max_depth_mm > 0
  std::size_t rows_over_tol = 0;  ///< rows in which some tip is deeper than tol
  /// Maximal runs of consecutive rows in which one (tooth, face) pair stays deeper than tol.
  std::size_t episodes_over_tol = 0;
  double max_face_depth_mm = 0;  ///< deepest -gap of a tip with 0 < g < l
  Location worst_face;
  std::size_t rows = 0;
};

inline Report check_history(const Geometry& G, const std::vector<HistoryRow>& rows, double tol_mm) {
  Report rep;
  rep.rows = rows.size();
  std::set<std::pair<int, int>> deep_before, deep_now;  // (tooth, face) pairs deeper than tol
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const HistoryRow& r = rows[i];
    deep_now.clear();
    const auto [j0, j1] = teeth_facing_pallet(G, r.phi);
    for (int j = j0; j <= j1; ++j) {
      for (const Face f : {Face::Entrance, Face::Exit}) {
        const TipOnFace k = tip_on_face(G, f, r.phi + j * G.pitch(), r.psi);
        const double d = penetration_depth(k, G.face_length(f));
        const double dn = face_depth(k, G.face_length(f));
        if (d > rep.max_depth_mm) {
          rep.max_depth_mm = d;
          rep.worst = {i, r.t, j, f};
        }
        if (dn > rep.max_face_depth_mm) {
          rep.max_face_depth_mm = dn;
          rep.worst_face = {i, r.t, j, f};
        }
        if (d > tol_mm) deep_now.insert({j, static_cast<int>(f)});
      }
    }
    if (!deep_now.empty()) ++rep.rows_over_tol;
    for (const auto& p : deep_now)
      if (!deep_before.count(p)) ++rep.episodes_over_tol;
    std::swap(deep_before, deep_now);
  }
  return rep;
}

inline nlohmann::json read_json_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  return nlohmann::json::parse(in);
}

inline std::vector<HistoryRow> read_history_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  return read_history_csv(in);
}

inline Report check_files(const std::string& json_path, const std::string& csv_path, double tol_mm) {
  return check_history(geometry_from_json(read_json_file(json_path)), read_history_file(csv_path), tol_mm);
}

/// "row,t,tooth,surface", or "none" when no tip is inside any solid.
inline std::string describe(const Location& w, double depth) {
  if (!(depth > 0)) return "none";
  std::ostringstream s;
  s.precision(9);
  s << w.row << ',' << w.t << ',' << w.tooth << ',' << face_name(w.face);
  return s.str();
}

}  // namespace sadfor_check
