// Involute gear meshes of the train: path of contact, contact ratio, the instantaneous contact point
// and the tooth-friction moment arms. docs/model.md section 3.
//
// Along the line of action, x is the contact point's distance from the pitch point, positive in the
// direction the contact travels when the driver turns forward (from the driver's tangency point T_d
// towards the driven gear's T_n): x < 0 is the approach, x > 0 the recess. The moment arm of the
// tangential (friction) force is l_d = L_d + x about the driver and l_p = L_p - x about the driven
// gear, with L_d = R_b tan(nu), L_p = r_b tan(nu) the tangency-to-pitch-point distances.
#pragma once

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Core>

namespace sadfor {

struct MeshGeometry {
  int N_driver = 0, N_driven = 0;
  double ratio = 1;        ///< driver turns 1/ratio of the driven gear's angle: N_driver / N_driven
  double R_P = 0, r_p = 0; ///< pitch radii, m
  double R_b = 0, r_b = 0; ///< base radii; r_b = R_b / ratio (conjugate action, see docs)
  double R_o = 0, r_o = 0; ///< outside radii
  double nu = 0;           ///< pressure angle, rad: cos(nu) = R_b / R_P
  double L_d = 0, L_p = 0; ///< tangency point to pitch point along the line of action
  double approach = 0, recess = 0;  ///< lengths of the path of contact before/after the pitch point
  double p_b = 0;          ///< base pitch 2 pi R_b / N_driver
  double contact_ratio = 0;  ///< (approach + recess) / p_b
  double x_cell = 0;       ///< start of the single-pair cell: one pair carries the load in [x_cell, x_cell + p_b)
};

/// Builds a mesh from Table 4 data (lengths in m). r_b_table is only checked against R_b / ratio.
MeshGeometry make_mesh(int N_driver, int N_driven, double R_P, double r_p, double R_b, double R_o, double r_o);

/// Contact point of the loaded pair in cell k for contact arc s (= R_b * driver travel + s0).
struct MeshPoint {
  double x;    ///< from the pitch point along the line of action
  double l_d;  ///< friction moment arm about the driver
  double l_p;  ///< friction moment arm about the driven gear
};
inline MeshPoint mesh_point(const MeshGeometry& m, double s, int k) {
  const double x = s - k * m.p_b;
  return {x, m.L_d + x, m.L_p - x};
}

/// Cell index of arc s: floor((s - x_cell) / p_b).
int mesh_cell(const MeshGeometry& m, double s);

/// Guard of the mesh-branch boundaries at x = k p_b, k integer (x = s - x_cell: the hand-overs;
/// x = s: the pitch points): pi times the distance of u = x/p_b from the nearest integer, with the
/// sign alternating from one unit interval to the next. This triangle wave has the zeros and signs
/// of sin(pi u) and its slope +-pi at the zeros (the restart tolerance sees the same band around
/// a zero), is continuous (the integrator brackets its zeros) and costs a floor, not a sine: it is
/// evaluated at every sample of every step.
inline double mesh_boundary_guard(double x, double p_b) {
  const double u = x / p_b;
  const double k = std::floor(u);
  const double d = std::min(u - k, (k + 1) - u);  // exact near both ends of the interval
  // k counts teeth passed, far inside the range of long long.
  return static_cast<long long>(k) % 2 == 0 ? std::numbers::pi * d : -std::numbers::pi * d;
}

/// Sign factor sigma of the tooth friction (docs eq. (G3)): the friction moment is
/// +sigma*mu*F*l_d on the driver and -sigma*mu*F*l_p on the driven gear (forward senses).
/// side = -1 in the approach (x < 0), +1 in the recess; dir = +1 when the train runs forward.
inline double mesh_friction_sign(int side, int dir) { return -static_cast<double>(side) * dir; }

/// Plate-frame directions of one mesh (fixed, the pivots do not move).
struct MeshFrame {
  Eigen::Vector2d line;     ///< l: unit line of action, direction of the normal force on the driven gear
  Eigen::Vector2d perp;     ///< w = z x l: direction of the tangential (friction) force
  double arm0_driven = 0;   ///< ((P0 - O_n) x w).z; at contact x the arm is arm0_driven + x
};
/// O_d, O_n: driver and driven pivots; s_d the driver's plate-frame sense.
MeshFrame make_mesh_frame(const MeshGeometry& m, const Eigen::Vector2d& O_d, const Eigen::Vector2d& O_n, int s_d);

}  // namespace sadfor
