#include "core/gear_train.h"

#include <cmath>
#include <numbers>

namespace sadfor {

MeshGeometry make_mesh(int N_driver, int N_driven, double R_P, double r_p, double R_b, double R_o, double r_o) {
  MeshGeometry m;
  m.N_driver = N_driver;
  m.N_driven = N_driven;
  m.ratio = static_cast<double>(N_driver) / N_driven;
  m.R_P = R_P;
  m.r_p = r_p;
  m.R_b = R_b;
  // eq. (G1): conjugate involutes transmit exactly the tooth-count ratio, so r_b = R_b / ratio.
  m.r_b = R_b / m.ratio;
  m.R_o = R_o;
  m.r_o = r_o;
  m.nu = std::acos(R_b / R_P);
  const double tn = std::tan(m.nu);
  m.L_d = m.R_b * tn;
  m.L_p = m.r_b * tn;
  // eq. (G2): the path of contact runs from the driven gear's outside circle to the driver's.
  m.approach = std::sqrt(r_o * r_o - m.r_b * m.r_b) - m.L_p;
  m.recess = std::sqrt(R_o * R_o - R_b * R_b) - m.L_d;
  m.p_b = 2.0 * std::numbers::pi * R_b / N_driver;
  m.contact_ratio = (m.approach + m.recess) / m.p_b;
  // One pair carries the load per base pitch; the hand-over sits in the middle of the overlap
  // (contact ratio > 1) or of the gap (< 1): docs/model.md 3.2.
  m.x_cell = -m.approach + 0.5 * (m.contact_ratio - 1.0) * m.p_b;
  return m;
}

int mesh_cell(const MeshGeometry& m, double s) {
  return static_cast<int>(std::floor((s - m.x_cell) / m.p_b));
}

MeshFrame make_mesh_frame(const MeshGeometry& m, const Eigen::Vector2d& O_d, const Eigen::Vector2d& O_n, int s_d) {
  MeshFrame f;
  const Eigen::Vector2d n = (O_n - O_d).normalized();
  const Eigen::Vector2d zn(-n.y(), n.x());
  const Eigen::Vector2d t = static_cast<double>(s_d) * zn;  // driver's pitch-point velocity direction
  // Normal force on the driven gear: tangential part drives it, radial part pushes the gears apart.
  f.line = std::cos(m.nu) * t + std::sin(m.nu) * n;
  f.perp = Eigen::Vector2d(-f.line.y(), f.line.x());
  const Eigen::Vector2d P0 = O_d + m.R_P * n;
  const Eigen::Vector2d r = P0 - O_n;
  f.arm0_driven = r.x() * f.perp.y() - r.y() * f.perp.x();
  return f;
}

}  // namespace sadfor
