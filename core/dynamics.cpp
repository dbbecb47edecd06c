#include "core/dynamics.h"

#include <algorithm>
#include <cmath>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/trig.h"
#include "core/units.h"

namespace sadfor {

namespace {

using Vec = Eigen::Vector2d;

inline double cross(const Vec& a, const Vec& b) { return a.x() * b.y() - a.y() * b.x(); }
inline Vec zcross(double w, const Vec& r) { return {-w * r.y(), w * r.x()}; }  // (w z) x r

}  // namespace

Model make_model(const SimulationInput& in) {
  using units::deg;
  using units::mm;
  const TrainDesign& t = in.train;
  Model m{};
  m.esc = make_escapement(in.design);
  m.mesh1 = make_mesh(t.N_G1, t.N_P2, t.R_P1_mm * mm, t.r_p2_mm * mm, t.R_b1_mm * mm, t.R_o1_mm * mm, t.r_o2_mm * mm);
  m.mesh2 = make_mesh(t.N_G2, t.N_P3, t.R_P2_mm * mm, t.r_p3_mm * mm, t.R_b2_mm * mm, t.R_o2_mm * mm, t.r_o3_mm * mm);
  m.layout = make_layout(t, in.design.a_mm);
  m.frame1 = make_mesh_frame(m.mesh1, m.layout.O1, m.layout.O2, m.layout.s_rotor);
  m.frame2 = make_mesh_frame(m.mesh2, m.layout.O2, m.layout.O3, m.layout.s_gear2);
  m.mass = resolve_masses(t, in.materials, in.design.variant);
  m.rho1 = t.rho1_mm * mm;
  m.rho2 = t.rho2_mm * mm;
  m.rho3 = t.rho3_mm * mm;
  m.rhop = t.rho_p_mm * mm;
  m.mu = in.model.mu;
  m.mu1 = in.model.mu1;
  m.phi_C = t.phi_C_deg * deg;
  m.N32 = m.mesh2.ratio;
  m.N31 = m.mesh1.ratio * m.mesh2.ratio;
  m.phi0 = m.esc.phi_start;
  m.phi_cut = t.working_angle_deg * deg * m.N31;  // eq. (18)
  m.s1_0 = m.mesh1.x_cell + t.mesh1_phase * m.mesh1.p_b;
  m.s2_0 = m.mesh2.x_cell + t.mesh2_phase * m.mesh2.p_b;
  m.psi_c = t.pallet_com_angle_deg * deg;
  for (Surface s : {Surface::Entrance, Surface::Exit, Surface::EntranceEnd, Surface::ExitEnd}) {
    const double off = m.psi_c - m.esc.alpha(s) - m.esc.arm_offset(s);
    m.sin_pc[static_cast<int>(s)] = std::sin(off);
    m.cos_pc[static_cast<int>(s)] = std::cos(off);
  }
  m.J_train = m.mass.I3 + m.mass.I2 / (m.N32 * m.N32) + m.mass.I1 / (m.N31 * m.N31);
  m.r_O1 = m.layout.O1.norm();
  m.r_O2 = m.layout.O2.norm();
  m.r_O3 = m.layout.O3.norm();
  m.r_O4 = m.layout.O4.norm();
  m.inv_N31 = 1.0 / m.N31;
  m.inv_N32 = 1.0 / m.N32;
  m.I1r = m.mass.I1 / m.N31;
  m.I2r = m.mass.I2 / m.N32;
  m.inv_Ip = 1.0 / m.mass.Ip;
  m.e_O1 = m.layout.O1 / m.r_O1;
  m.e_O1p = Eigen::Vector2d(-m.e_O1.y(), m.e_O1.x());
  return m;
}

void freeze_mesh_branch(const Model& m, Branch& br, double phi) {
  // Looked up a hair ahead in the direction of motion, so that at a hand-over or pitch point (where
  // the integrator restarts after the event) the branch is the one the contact moves into.
  const double ahead1 = 1e-9 * br.dir_train * m.mesh1.p_b, ahead2 = 1e-9 * br.dir_train * m.mesh2.p_b;
  const double arc1 = mesh1_arc(m, phi) + ahead1, arc2 = mesh2_arc(m, phi) + ahead2;
  br.k1 = mesh_cell(m.mesh1, arc1);
  br.k2 = mesh_cell(m.mesh2, arc2);
  const double x1 = mesh_point(m.mesh1, arc1, br.k1).x, x2 = mesh_point(m.mesh2, arc2, br.k2).x;
  br.side1 = x1 > 0 ? 1 : (x1 < 0 ? -1 : br.dir_train);
  br.side2 = x2 > 0 ? 1 : (x2 < 0 ? -1 : br.dir_train);
  br.mesh_frozen = true;
}

namespace {

/// Writes every member of d (bound_only: Pn and pn_is_bound only, where the bound decides). d may
/// hold T_start (a run's memo): the start is read before d is written.
void evaluate_with(const Model& m, const Branch& br, const Kinematics& kin, double w, const Constraint* pre,
                   const double* T_start, bool bound_only, double* torque_bounds, Dynamics& d) {
  const BodyMasses& B = m.mass;
  const PlateLayout& L = m.layout;
  const EscapementGeometry& E = m.esc;
  const double w2 = w * w;
  const double phi = kin.phi, phid = kin.phidot;
  const double dir = br.dir_train;
  double T[4];
  if (T_start != nullptr) std::copy(T_start, T_start + 4, T);
  d.pn_is_bound = false;
  d.slide_rate = 0;

  // Rotor: eq. (D1), centrifugal torque about its pivot, and its centre of mass in the plate frame.
  const double th1 = rotor_angle(m, phi);
  const double th1d = phid * m.inv_N31, th2d = phid * m.inv_N32;
  const double R1 = m.r_O1;
  const SinCos sc_th1 = sincos(th1);
  const double s_th1 = sc_th1.s, c_th1 = sc_th1.c;
  d.drive_torque = -B.m1 * w2 * R1 * B.rcr * s_th1;
  const double sr = L.s_rotor;
  const Vec& e1 = m.e_O1;
  const Vec& e1p = m.e_O1p;
  const Vec rcm = B.rcr * (c_th1 * e1 + (sr * s_th1) * e1p);  // at angle s_r*theta1 from the radial
  const Vec f_cf1 = B.m1 * w2 * (L.O1 + rcm);
  const double wb1 = sr * th1d;
  const Vec f_cor1 = 2.0 * B.m1 * w * wb1 * rcm;  // eq. (D6), -2 m omega z x v_cm

  // Meshes: contact points, friction signs, eq. (G3)-(G4).
  // The loaded pair and the side of the pitch point follow from the arc alone; the simulator stops
  // the integration at every hand-over and pitch-point crossing, so each step sees one branch.
  Branch mb = br;
  if (!br.mesh_frozen) freeze_mesh_branch(m, mb, phi);
  const MeshPoint p1 = mesh_point(m.mesh1, mesh1_arc(m, phi), mb.k1);
  const MeshPoint p2 = mesh_point(m.mesh2, mesh2_arc(m, phi), mb.k2);
  const int side1 = mb.side1, side2 = mb.side2;
  const double sg1 = mesh_friction_sign(side1, br.dir_train);
  const double sg2 = mesh_friction_sign(side2, br.dir_train);
  const double mu = m.mu, mu1 = m.mu1;
  const double den1 = m.mesh1.R_b - sg1 * mu * p1.l_d, num1 = m.mesh1.r_b - sg1 * mu * p1.l_p;
  const double den2 = m.mesh2.R_b - sg2 * mu * p2.l_d, num2 = m.mesh2.r_b - sg2 * mu * p2.l_p;
  const double arm1 = m.frame1.arm0_driven + p1.x, arm2 = m.frame2.arm0_driven + p2.x;
  // eq. (D3): the train reduced to the wheel coordinate.
  const double inv_den1 = 1.0 / den1, inv_den2 = 1.0 / den2;
  const double J = B.I3 + num2 * inv_den2 * (m.I1r * num1 * inv_den1 + m.I2r);

  // Pallet-wheel contact (coupled motion), escapement frame.
  Surface surf = br.surface;
  double psid = kin.psidot, dpsi = 0, ddpsi = 0;
  SurfaceContact sc{};
  double q_phi = 0, q_psi = 0, s_t = 0;
  if (br.coupled) {
    // Only sines and cosines of psi enter, those of theta = psi + arm offset + alpha.
    const Constraint c = pre != nullptr ? *pre : solve_constraint(E, surf, phi + br.tooth * E.pitch, false);
    dpsi = c.dpsi;
    ddpsi = c.ddpsi;
    psid = dpsi * phid;
    sc = c.contact;
    d.slide_rate = sc.Bw + dpsi * sc.Cp;
    s_t = -dir * br.slide;  // sign of the sliding velocity v = -phidot (Bw + psi' Cp)
    const double kap = EscapementGeometry::kappa(surf);
    q_phi = kap * sc.A + mu1 * s_t * sc.Bw;   // eq. (E3)
    q_psi = -kap * sc.D + mu1 * s_t * sc.Cp;  // eq. (E4)
  }
  d.dpsi = dpsi;
  d.ddpsi = ddpsi;
  const double dirp = br.coupled ? br.lever * dir : br.dir_pallet;

  // Pallet centre of mass (eccentricity r_cp at psi + psi_c, escapement frame). Coupled: psi + psi_c
  // is theta plus the constant psi_c - alpha - arm offset, so its sine and cosine follow by angle
  // addition from those of theta.
  const double sw = L.s_wheel;
  Vec rcp(0, 0);
  if (B.rcp > 0) {
    const int si = static_cast<int>(surf);
    double c_pc, s_pc;
    if (br.coupled) {
      c_pc = sc.cos_theta * m.cos_pc[si] - sc.sin_theta * m.sin_pc[si];
      s_pc = sc.sin_theta * m.cos_pc[si] + sc.cos_theta * m.sin_pc[si];
    } else {
      const SinCos e = sincos(kin.psi + m.psi_c);
      c_pc = e.c;
      s_pc = e.s;
    }
    rcp = L.to_plate(B.rcp * c_pc, B.rcp * s_pc);
  }
  const double M_pc = sw * B.mp * w2 * cross(rcp, L.O4);  // eq. (D7), centrifugal torque on the pallet
  const Vec f_cfp = B.mp * w2 * (L.O4 + rcp);
  const double wbp = sw * psid;
  const Vec f_corp = 2.0 * B.mp * w * wbp * rcp;

  const double Mc = d.drive_torque;
  // Accelerations and normal forces for given bearing friction torques: affine in them, eq. (E5),
  // (D4). solve gives the full solution; unit(j) below the part linear in the torques, per unit T_j.
  // Every solve divides by the same den1, den2 and determinant: their reciprocals are formed once.
  struct Solution {
    double phidd, psidd, P, F12, F23;
  };
  const double u1 = num1 * inv_den1, u2 = num2 * inv_den2;
  const double I1r = m.I1r, I2r = m.I2r;
  const double Ip_dpsi = B.Ip * dpsi, ddpsi_phid2 = ddpsi * phid * phid;
  const double rhs2_load = -B.Ip * ddpsi_phid2 + M_pc;
  const double inv_det = br.coupled ? 1.0 / (-J * q_psi + q_phi * Ip_dpsi) : 0.0;
  const double inv_J = 1.0 / J, inv_Ip = m.inv_Ip;
  auto solve = [&](double t1, double t2, double t3, double tp) {
    Solution s{};
    const double Mtr = u2 * ((Mc - dir * t1) * u1 - dir * t2) - dir * t3;
    if (br.coupled) {
      // eq. (E5): J phidd - q_phi P = Mtr ; Ip psi' phidd - q_psi P = -Ip psi'' phid^2 - dirp Tp + M_pc
      const double rhs2 = rhs2_load - dirp * tp;
      s.phidd = (q_phi * rhs2 - Mtr * q_psi) * inv_det;
      s.P = (J * rhs2 - Ip_dpsi * Mtr) * inv_det;
      s.psidd = dpsi * s.phidd + ddpsi_phid2;
    } else {
      s.P = 0;
      s.phidd = Mtr * inv_J;
      s.psidd = br.dir_pallet == 0 ? 0.0 : (M_pc - dirp * tp) * inv_Ip;
    }
    s.F12 = (Mc - dir * t1 - I1r * s.phidd) * inv_den1;
    s.F23 = (s.F12 * num1 - dir * t2 - I2r * s.phidd) * inv_den2;
    return s;
  };
  // The same equations with no loads and a unit torque T_j alone, written out: a unit torque enters
  // (D3) as Mtr = -dir u2 u1 (rotor), -dir u2 (gear 2), -dir (wheel), and (E5)'s second row as
  // -dirp (pallet); every other term of solve is then zero.
  auto unit = [&](int j) {
    Solution s{};
    const double Mtr = j == 0 ? u2 * (-dir * u1) : (j == 1 ? u2 * -dir : (j == 2 ? -dir : 0.0));
    if (br.coupled) {
      if (j < 3) {
        s.phidd = -(Mtr * q_psi) * inv_det;
        s.P = -(Ip_dpsi * Mtr) * inv_det;
      } else {
        s.phidd = (q_phi * -dirp) * inv_det;
        s.P = (J * -dirp) * inv_det;
      }
      s.psidd = dpsi * s.phidd;
    } else {
      s.P = 0;
      s.phidd = Mtr * inv_J;
      s.psidd = br.dir_pallet == 0 || j < 3 ? 0.0 : -dirp * inv_Ip;
    }
    s.F12 = ((j == 0 ? -dir : 0.0) - I1r * s.phidd) * inv_den1;
    s.F23 = (s.F12 * num1 - (j == 1 ? dir : 0.0) - I2r * s.phidd) * inv_den2;
    return s;
  };
  // Contact force on the wheel per unit normal force (escapement frame -> plate): normal kappa*n
  // with n = (-sin theta, cos theta), friction -mu1 s_t u.
  Vec fw_unit(0, 0);
  if (br.coupled) {
    const double st = sc.sin_theta, ct = sc.cos_theta;
    const double kap = EscapementGeometry::kappa(surf);
    fw_unit = L.to_plate(-kap * st - mu1 * s_t * ct, kap * ct - mu1 * s_t * st);
  }
  // Bearing reactions, eq. (D5), affine in the solution. Tooth friction force from its moment on
  // the driven gear. Stored per component over the four bodies (rotor, gear 2, wheel, pallet):
  // rx[i], ry[i].
  const Vec g1 = m.frame1.line + (L.s_gear2 * (-sg1 * mu * p1.l_p) / arm1) * m.frame1.perp;
  const Vec g2 = m.frame2.line + (L.s_wheel * (-sg2 * mu * p2.l_p) / arm2) * m.frame2.perp;
  const Vec a1 = B.m1 * zcross(sr * m.inv_N31, rcm), ap = B.mp * zcross(sw, rcp);
  const Vec load1 = -B.m1 * wb1 * wb1 * rcm - f_cf1 - f_cor1, load2 = -B.m2 * w2 * L.O2;
  const Vec load3 = -B.m3 * w2 * L.O3, loadp = -B.mp * wbp * wbp * rcp - f_cfp - f_corp;
  struct Reactions {
    alignas(16) double x[4];
    alignas(16) double y[4];
  };
  auto reactions_of = [&](const Solution& s, Reactions& r) {
    const Vec G1 = s.F12 * g1, G2 = s.F23 * g2, Fw = s.P * fw_unit;
    const Vec r0 = s.phidd * a1 + G1, r1 = -G1 + G2, r2 = -G2 - Fw, r3 = s.psidd * ap + Fw;
    r.x[0] = r0.x(), r.x[1] = r1.x(), r.x[2] = r2.x(), r.x[3] = r3.x();
    r.y[0] = r0.y(), r.y[1] = r1.y(), r.y[2] = r2.y(), r.y[3] = r3.y();
  };

  // Bearing friction, eq. (D8): T_i = mu_i rho_i |R_i| where the reactions depend on the mesh and
  // contact forces, which depend on T_i. The reactions are affine in T, R_i = R0_i + sum_j T_j S_ij,
  // so R0 and the columns S_j are formed once and the fixed point is iterated on them alone.
  // Contraction factor ~ mu rho / r_b.
  const Solution s0 = solve(0, 0, 0, 0);
  Reactions R0;
  {
    const Vec G1 = s0.F12 * g1, G2 = s0.F23 * g2, Fw = s0.P * fw_unit;
    const Vec r0 = load1 + s0.phidd * a1 + G1, r1 = load2 - G1 + G2, r2 = load3 - G2 - Fw,
              r3 = loadp + s0.psidd * ap + Fw;
    R0.x[0] = r0.x(), R0.x[1] = r1.x(), R0.x[2] = r2.x(), R0.x[3] = r3.x();
    R0.y[0] = r0.y(), R0.y[1] = r1.y(), R0.y[2] = r2.y(), R0.y[3] = r3.y();
  }
  const Solution sj[4] = {unit(0), unit(1), unit(2), unit(3)};
  Reactions S[4];
  for (int j = 0; j < 4; ++j) reactions_of(sj[j], S[j]);
  const double k[4] = {mu * m.rho1, mu * m.rho2, mu * m.rho3, mu1 * m.rhop};
  if (bound_only && br.coupled) {
    // eq. (D10): P = P0 + sum_j p_j T_j with 0 <= T_j <= Tbar_j, Tbar from |R| <= |R_x| + |R_y|.
    double a[4], row[4], beta = 0, a_max = 0;
    for (int i = 0; i < 4; ++i) {
      a[i] = k[i] * (std::abs(R0.x[i]) + std::abs(R0.y[i]));
      double r = 0;
      for (int j = 0; j < 4; ++j) r += std::abs(S[j].x[i]) + std::abs(S[j].y[i]);
      row[i] = k[i] * r;
      beta = std::max(beta, row[i]);
      a_max = std::max(a_max, a[i]);
    }
    // beta <= 1/2 also bounds the fixed point's own error (D8): after stopping at a change of
    // 1e-13 sum T it is within beta/(1 - beta) * 1e-13 sum T <= 1e-13 sum T of the exact torques,
    // so the evaluated P is within ~1e-13 spread of the exact P and the margin below covers it.
    if (beta <= 0.5) {
      const double tau = a_max / (1.0 - beta);
      double low = s0.P, spread = std::abs(s0.P);
      for (int j = 0; j < 4; ++j) {
        const double tbar = a[j] + row[j] * tau;
        if (torque_bounds) torque_bounds[j] = tbar;
        low += std::min(sj[j].P, 0.0) * tbar;
        spread += std::abs(sj[j].P) * tbar;
      }
      if (low > 1e-9 * spread) {
        d.Pn = low;
        d.pn_is_bound = true;
        return;
      }
    }
  }
  // Start: the caller's torques (a run passes those of its previous evaluation, a state close to
  // this one, so only the change has to be contracted away), else the torques of the centrifugal
  // loads alone.
  if (T_start == nullptr) {
    T[0] = k[0] * f_cf1.norm();
    T[1] = k[1] * B.m2 * w2 * m.r_O2;
    T[2] = k[2] * B.m3 * w2 * m.r_O3;
    T[3] = k[3] * f_cfp.norm();
  }
  // The fixed point on two-lane vectors over the bodies: lane pair (rotor, gear 2) and (wheel,
  // pallet), x and y components apart, so that a pass is 32 multiply-adds, two square roots of two
  // lanes each and the sums of the change.
  using V2 = double __attribute__((vector_size(16)));
  using I2 = long long __attribute__((vector_size(16)));
  const I2 abs_mask = {0x7fffffffffffffffLL, 0x7fffffffffffffffLL};  // clears the sign bits
  auto vabs = [&abs_mask](V2 v) { return reinterpret_cast<V2>(reinterpret_cast<I2>(v) & abs_mask); };
  auto load = [](const double* p) {
    V2 v;
    __builtin_memcpy(&v, p, sizeof v);
    return v;
  };
  auto vsqrt = [](V2 v) {
#if defined(__SSE2__)
    return reinterpret_cast<V2>(_mm_sqrt_pd(reinterpret_cast<__m128d>(v)));
#else
    return V2{std::sqrt(v[0]), std::sqrt(v[1])};
#endif
  };
  const V2 r0x[2] = {load(R0.x), load(R0.x + 2)}, r0y[2] = {load(R0.y), load(R0.y + 2)};
  V2 sx[4][2], sy[4][2];
  for (int j = 0; j < 4; ++j) {
    sx[j][0] = load(S[j].x);
    sx[j][1] = load(S[j].x + 2);
    sy[j][0] = load(S[j].y);
    sy[j][1] = load(S[j].y + 2);
  }
  const V2 kv[2] = {V2{k[0], k[1]}, V2{k[2], k[3]}};
  // Contraction factor of the map T -> k |R0 + S T| in the 1-norm (D8): |dT_i| <= k_i sum_j
  // |S_ij| |dT_j|, so q = max_j sum_i k_i |S_ij| (with |v| <= |v_x| + |v_y|). After a pass that
  // changed T by `change`, the fixed point is within q/(1-q) change of it: the iteration stops when
  // that bound is <= 1e-13 sum T (q < 1/2 is required for the bound; otherwise the plain test
  // change <= 1e-13 sum T).
  double q = 0;
  for (int j = 0; j < 4; ++j) {
    const V2 col = kv[0] * (vabs(sx[j][0]) + vabs(sy[j][0])) + kv[1] * (vabs(sx[j][1]) + vabs(sy[j][1]));
    q = std::max(q, col[0] + col[1]);
  }
  const double err_factor = q < 0.5 ? q / (1.0 - q) : 1.0;
  V2 Rn[2] = {};
  for (int it = 0; it < 40; ++it) {
    V2 Tn[2];
    for (int h = 0; h < 2; ++h) {
      const V2 rx = r0x[h] + (T[0] * sx[0][h] + T[1] * sx[1][h]) + (T[2] * sx[2][h] + T[3] * sx[3][h]);
      const V2 ry = r0y[h] + (T[0] * sy[0][h] + T[1] * sy[1][h]) + (T[2] * sy[2][h] + T[3] * sy[3][h]);
      Rn[h] = vsqrt(rx * rx + ry * ry);
      Tn[h] = kv[h] * Rn[h];
    }
    const V2 c = vabs(Tn[0] - V2{T[0], T[1]}) + vabs(Tn[1] - V2{T[2], T[3]}), t = Tn[0] + Tn[1];
    const double change = c[0] + c[1], scale = t[0] + t[1];
    T[0] = Tn[0][0], T[1] = Tn[0][1], T[2] = Tn[1][0], T[3] = Tn[1][1];
    d.iterations = it + 1;
    if (err_factor * change <= 1e-13 * scale || scale == 0.0) break;
  }
  const double T1 = T[0], T2 = T[1], T3 = T[2], Tp = T[3];
  // Final pass with the converged friction torques, so forces, accelerations and powers agree.
  const Solution fin = solve(T1, T2, T3, Tp);
  const double phidd = fin.phidd, psidd = fin.psidd, P = fin.P, F12 = fin.F12, F23 = fin.F23;
  d.phidd = phidd;
  d.psidd = psidd;
  d.F12 = F12;
  d.F23 = F23;
  d.Pn = P;
  d.Ft = mu1 * s_t * P;
  d.R1 = Rn[0][0];
  d.R2 = Rn[0][1];
  d.R3 = Rn[1][0];
  d.Rp = Rn[1][1];
  for (int i = 0; i < 4; ++i) d.T[i] = T[i];
  // Power of every friction term (eq. (D9)); <= 0 by construction of the signs.
  const double pw_mesh = sg1 * mu * F12 * (p1.l_d * th1d - p1.l_p * th2d) + sg2 * mu * F23 * (p2.l_d * th2d - p2.l_p * phid);
  const double pw_bear = -dir * (T1 * th1d + T2 * th2d + T3 * phid) - (br.coupled || br.dir_pallet != 0 ? dirp * Tp * psid : 0.0);
  const double pw_contact = br.coupled ? d.Ft * (sc.Bw * phid + sc.Cp * psid) : 0.0;
  d.friction_power = pw_mesh + pw_bear + pw_contact;
}

}  // namespace

Dynamics evaluate(const Model& m, const Branch& br, const Kinematics& kin, double w) {
  Dynamics d;
  evaluate_with(m, br, kin, w, nullptr, nullptr, false, nullptr, d);
  return d;
}

Dynamics evaluate(const Model& m, const Branch& br, const Kinematics& kin, double w, const Constraint& c) {
  Dynamics d;
  evaluate_with(m, br, kin, w, &c, nullptr, false, nullptr, d);
  return d;
}

Dynamics evaluate_from(const Model& m, const Branch& br, const Kinematics& kin, double w, const double* T_start) {
  Dynamics d;
  evaluate_with(m, br, kin, w, nullptr, T_start, false, nullptr, d);
  return d;
}

void evaluate_from(const Model& m, const Branch& br, const Kinematics& kin, double w, const double* T_start,
                   Dynamics& out) {
  evaluate_with(m, br, kin, w, nullptr, T_start, false, nullptr, out);
}

double separation_force(const Model& m, const Branch& br, const Kinematics& kin, double w, const Constraint& c,
                        bool* is_bound, double* torque_bounds) {
  Dynamics d;
  evaluate_with(m, br, kin, w, &c, nullptr, true, torque_bounds, d);
  if (is_bound) *is_bound = d.pn_is_bound;
  return d.Pn;
}

double kinetic_energy(const Model& m, const Kinematics& k) {
  const BodyMasses& B = m.mass;
  const double w1 = k.phidot / m.N31, w2 = k.phidot / m.N32;
  return 0.5 * (B.I1 * w1 * w1 + B.I2 * w2 * w2 + B.I3 * k.phidot * k.phidot + B.Ip * k.psidot * k.psidot);
}

double drive_work(const Model& m, double phi, double psi, double psi0, double w) {
  const BodyMasses& B = m.mass;
  const PlateLayout& L = m.layout;
  const double w2 = w * w;
  const double K = B.m1 * w2 * L.O1.norm() * B.rcr;
  // eq. (D2): potential of the centrifugal field on the rotor, V = -K cos(theta1).
  double W = K * (std::cos(rotor_angle(m, phi)) - std::cos(m.phi_C));
  if (B.rcp > 0) {
    auto rc = [&](double p) { return L.to_plate(B.rcp * std::cos(p + m.psi_c), B.rcp * std::sin(p + m.psi_c)); };
    W += B.mp * w2 * L.O4.dot(rc(psi) - rc(psi0));
  }
  return W;
}

}  // namespace sadfor
