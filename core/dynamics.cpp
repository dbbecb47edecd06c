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

Model static_model(const Model& m, const ModelOptions& o) {
  Model s = m;
  s.mu = o.mu_static.value_or(m.mu);
  s.mu1 = o.mu1_static.value_or(m.mu1);
  return s;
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

// evaluate_with in stages, one per group of equations of docs/model.md; each stage is a function of
// the earlier stages' results only. Always inlined: together they are one evaluation, the hottest
// code of a run.

/// The rotor: eq. (D1), centrifugal torque about its pivot, its centre of mass in the plate frame
/// and its loads, eq. (D6).
struct RotorLoads {
  double drive_torque;
  double th1d, th2d;  ///< rotor and gear-2 rates
  Vec rcm, f_cf1, f_cor1;
  double wb1;         ///< rotor rate in the plate frame
};

[[gnu::always_inline]] inline RotorLoads rotor_loads(const Model& m, const Kinematics& kin, double w) {
  const BodyMasses& B = m.mass;
  const PlateLayout& L = m.layout;
  const double w2 = w * w;
  RotorLoads r;
  const double th1 = rotor_angle(m, kin.phi);
  r.th1d = kin.phidot * m.inv_N31;
  r.th2d = kin.phidot * m.inv_N32;
  const SinCos sc_th1 = sincos(th1);
  const double s_th1 = sc_th1.s, c_th1 = sc_th1.c;
  r.drive_torque = -B.m1 * w2 * m.r_O1 * B.rcr * s_th1;
  const double sr = L.s_rotor;
  r.rcm = B.rcr * (c_th1 * m.e_O1 + (sr * s_th1) * m.e_O1p);  // at angle s_r*theta1 from the radial
  r.f_cf1 = B.m1 * w2 * (L.O1 + r.rcm);
  r.wb1 = sr * r.th1d;
  r.f_cor1 = 2.0 * B.m1 * w * r.wb1 * r.rcm;  // eq. (D6), -2 m omega z x v_cm
  return r;
}

/// The two meshes: contact points and friction signs, eq. (G3)-(G4), and the train reduced to the
/// wheel coordinate, eq. (D3). The loaded pair and the side of the pitch point follow from the arc
/// alone; the simulator stops the integration at every hand-over and pitch-point crossing, so each
/// step sees one branch.
struct TrainMeshes {
  MeshPoint p1, p2;
  double sg1, sg2;  ///< friction signs
  double den1, num1, den2, num2, arm1, arm2, inv_den1, inv_den2;
  double J;         ///< eq. (D3)
};

[[gnu::always_inline]] inline TrainMeshes train_meshes(const Model& m, const Branch& br, double phi) {
  TrainMeshes t;
  Branch mb = br;
  if (!br.mesh_frozen) freeze_mesh_branch(m, mb, phi);
  t.p1 = mesh_point(m.mesh1, mesh1_arc(m, phi), mb.k1);
  t.p2 = mesh_point(m.mesh2, mesh2_arc(m, phi), mb.k2);
  t.sg1 = mesh_friction_sign(mb.side1, br.dir_train);
  t.sg2 = mesh_friction_sign(mb.side2, br.dir_train);
  const double mu = m.mu;
  t.den1 = m.mesh1.R_b - t.sg1 * mu * t.p1.l_d, t.num1 = m.mesh1.r_b - t.sg1 * mu * t.p1.l_p;
  t.den2 = m.mesh2.R_b - t.sg2 * mu * t.p2.l_d, t.num2 = m.mesh2.r_b - t.sg2 * mu * t.p2.l_p;
  t.arm1 = m.frame1.arm0_driven + t.p1.x, t.arm2 = m.frame2.arm0_driven + t.p2.x;
  t.inv_den1 = 1.0 / t.den1, t.inv_den2 = 1.0 / t.den2;
  t.J = m.mass.I3 + t.num2 * t.inv_den2 * (m.I1r * t.num1 * t.inv_den1 + m.I2r);
  return t;
}

/// The pallet-wheel contact of coupled motion (escapement frame): the constraint rates and the
/// generalised contact arms, eq. (E3)-(E4). Free motion: the pallet's own rate, no contact.
struct PalletContact {
  double psid, dpsi = 0, ddpsi = 0;
  SurfaceContact sc{};
  double q_phi = 0, q_psi = 0, s_t = 0;  ///< s_t: sign of the sliding velocity
  double slide_rate = 0;                 ///< Bw + psi' Cp
};

[[gnu::always_inline]] inline PalletContact pallet_contact(const Model& m, const Branch& br, const Kinematics& kin,
                                                           const Constraint* pre) {
  const EscapementGeometry& E = m.esc;
  PalletContact p;
  p.psid = kin.psidot;
  if (br.coupled) {
    // Only sines and cosines of psi enter, those of theta = psi + arm offset + alpha.
    const Constraint c = pre != nullptr ? *pre : solve_constraint(E, br.surface, kin.phi + br.tooth * E.pitch, false);
    p.dpsi = c.dpsi;
    p.ddpsi = c.ddpsi;
    p.psid = p.dpsi * kin.phidot;
    p.sc = c.contact;
    p.slide_rate = p.sc.Bw + p.dpsi * p.sc.Cp;
    const double dir = br.dir_train;
    p.s_t = -dir * br.slide;  // sign of the sliding velocity v = -phidot (Bw + psi' Cp)
    const double kap = EscapementGeometry::kappa(br.surface);
    p.q_phi = kap * p.sc.A + m.mu1 * p.s_t * p.sc.Bw;   // eq. (E3)
    p.q_psi = -kap * p.sc.D + m.mu1 * p.s_t * p.sc.Cp;  // eq. (E4)
  }
  return p;
}

/// The pallet's centre of mass (eccentricity r_cp at psi + psi_c, escapement frame) and its loads,
/// eq. (D7). Coupled: psi + psi_c is theta plus the constant psi_c - alpha - arm offset, so its sine
/// and cosine follow by angle addition from those of theta.
struct PalletLoads {
  Vec rcp{0, 0};
  double M_pc;  ///< centrifugal torque on the pallet
  Vec f_cfp, f_corp;
  double wbp;   ///< pallet rate in the plate frame
};

[[gnu::always_inline]] inline PalletLoads pallet_loads(const Model& m, const Branch& br, const Kinematics& kin,
                                                       const PalletContact& pc, double w) {
  const BodyMasses& B = m.mass;
  const PlateLayout& L = m.layout;
  const double w2 = w * w;
  const double sw = L.s_wheel;
  PalletLoads p;
  if (B.rcp > 0) {
    const int si = static_cast<int>(br.surface);
    double c_pc, s_pc;
    if (br.coupled) {
      c_pc = pc.sc.cos_theta * m.cos_pc[si] - pc.sc.sin_theta * m.sin_pc[si];
      s_pc = pc.sc.sin_theta * m.cos_pc[si] + pc.sc.cos_theta * m.sin_pc[si];
    } else {
      const SinCos e = sincos(kin.psi + m.psi_c);
      c_pc = e.c;
      s_pc = e.s;
    }
    p.rcp = L.to_plate(B.rcp * c_pc, B.rcp * s_pc);
  }
  p.M_pc = sw * B.mp * w2 * cross(p.rcp, L.O4);  // eq. (D7)
  p.f_cfp = B.mp * w2 * (L.O4 + p.rcp);
  p.wbp = sw * pc.psid;
  p.f_corp = 2.0 * B.mp * w * p.wbp * p.rcp;
  return p;
}

/// Accelerations and normal forces for given bearing friction torques.
struct Solution {
  double phidd, psidd, P, F12, F23;
};

/// The equations of motion for given bearing friction torques: affine in them, eq. (E5), (D4).
/// solve gives the full solution; unit(j) the part linear in the torques, per unit T_j. Every solve
/// divides by the same den1, den2 and determinant: their reciprocals are formed once.
struct MotionEquations {
  bool coupled;
  int dir_pallet;
  double dir, dirp, Mc;
  double u1, u2, I1r, I2r, num1, inv_den1, inv_den2;
  double J, q_phi, q_psi, dpsi, Ip_dpsi, ddpsi_phid2, rhs2_load, inv_det, inv_J, inv_Ip, M_pc;

  [[gnu::always_inline]] inline Solution solve(double t1, double t2, double t3, double tp) const {
    Solution s{};
    const double Mtr = u2 * ((Mc - dir * t1) * u1 - dir * t2) - dir * t3;
    if (coupled) {
      // eq. (E5): J phidd - q_phi P = Mtr ; Ip psi' phidd - q_psi P = -Ip psi'' phid^2 - dirp Tp + M_pc
      const double rhs2 = rhs2_load - dirp * tp;
      s.phidd = (q_phi * rhs2 - Mtr * q_psi) * inv_det;
      s.P = (J * rhs2 - Ip_dpsi * Mtr) * inv_det;
      s.psidd = dpsi * s.phidd + ddpsi_phid2;
    } else {
      s.P = 0;
      s.phidd = Mtr * inv_J;
      s.psidd = dir_pallet == 0 ? 0.0 : (M_pc - dirp * tp) * inv_Ip;
    }
    s.F12 = (Mc - dir * t1 - I1r * s.phidd) * inv_den1;
    s.F23 = (s.F12 * num1 - dir * t2 - I2r * s.phidd) * inv_den2;
    return s;
  }

  /// The same equations with no loads and a unit torque T_j alone, written out: a unit torque
  /// enters (D3) as Mtr = -dir u2 u1 (rotor), -dir u2 (gear 2), -dir (wheel), and (E5)'s second
  /// row as -dirp (pallet); every other term of solve is then zero.
  [[gnu::always_inline]] inline Solution unit(int j) const {
    Solution s{};
    const double Mtr = j == 0 ? u2 * (-dir * u1) : (j == 1 ? u2 * -dir : (j == 2 ? -dir : 0.0));
    if (coupled) {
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
      s.psidd = dir_pallet == 0 || j < 3 ? 0.0 : -dirp * inv_Ip;
    }
    s.F12 = ((j == 0 ? -dir : 0.0) - I1r * s.phidd) * inv_den1;
    s.F23 = (s.F12 * num1 - (j == 1 ? dir : 0.0) - I2r * s.phidd) * inv_den2;
    return s;
  }
};

[[gnu::always_inline]] inline MotionEquations motion_equations(const Model& m, const Branch& br,
                                                               const Kinematics& kin, const RotorLoads& rl,
                                                               const TrainMeshes& t, const PalletContact& pc,
                                                               const PalletLoads& pl) {
  MotionEquations e;
  e.coupled = br.coupled;
  e.dir_pallet = br.dir_pallet;
  e.dir = br.dir_train;
  e.dirp = br.coupled ? br.lever * e.dir : br.dir_pallet;
  e.Mc = rl.drive_torque;
  e.u1 = t.num1 * t.inv_den1, e.u2 = t.num2 * t.inv_den2;
  e.I1r = m.I1r, e.I2r = m.I2r;
  e.num1 = t.num1, e.inv_den1 = t.inv_den1, e.inv_den2 = t.inv_den2;
  e.J = t.J, e.q_phi = pc.q_phi, e.q_psi = pc.q_psi, e.dpsi = pc.dpsi;
  e.Ip_dpsi = m.mass.Ip * pc.dpsi, e.ddpsi_phid2 = pc.ddpsi * kin.phidot * kin.phidot;
  e.rhs2_load = -m.mass.Ip * e.ddpsi_phid2 + pl.M_pc;
  e.inv_det = br.coupled ? 1.0 / (-t.J * pc.q_psi + pc.q_phi * e.Ip_dpsi) : 0.0;
  e.inv_J = 1.0 / t.J, e.inv_Ip = m.inv_Ip;
  e.M_pc = pl.M_pc;
  return e;
}

/// The bearing reactions, per component over the four bodies (rotor, gear 2, wheel, pallet).
struct Reactions {
  alignas(16) double x[4];
  alignas(16) double y[4];
};

/// The bearing reactions, eq. (D5), affine in the solution and so in the bearing friction torques:
/// R_i = R0_i + sum_j T_j S_ij. R0 (from the solution s0 without friction torques), the columns S_j
/// (from the unit solutions sj) and k_i = mu_i rho_i are formed once; the fixed point (D8) is
/// iterated on them alone.
struct BearingSystem {
  Solution s0, sj[4];
  Reactions R0, S[4];
  double k[4];
};

[[gnu::always_inline]] inline BearingSystem bearing_system(const Model& m, const Branch& br, double w,
                                                           const RotorLoads& rl, const TrainMeshes& t,
                                                           const PalletContact& pc, const PalletLoads& pl,
                                                           const MotionEquations& eq) {
  const BodyMasses& B = m.mass;
  const PlateLayout& L = m.layout;
  const double w2 = w * w, mu = m.mu, mu1 = m.mu1;
  // Contact force on the wheel per unit normal force (escapement frame -> plate): normal kappa*n
  // with n = (-sin theta, cos theta), friction -mu1 s_t u.
  Vec fw_unit(0, 0);
  if (br.coupled) {
    const double st = pc.sc.sin_theta, ct = pc.sc.cos_theta;
    const double kap = EscapementGeometry::kappa(br.surface);
    fw_unit = L.to_plate(-kap * st - mu1 * pc.s_t * ct, kap * ct - mu1 * pc.s_t * st);
  }
  // Tooth friction force from its moment on the driven gear.
  const Vec g1 = m.frame1.line + (L.s_gear2 * (-t.sg1 * mu * t.p1.l_p) / t.arm1) * m.frame1.perp;
  const Vec g2 = m.frame2.line + (L.s_wheel * (-t.sg2 * mu * t.p2.l_p) / t.arm2) * m.frame2.perp;
  const Vec a1 = B.m1 * zcross(L.s_rotor * m.inv_N31, rl.rcm), ap = B.mp * zcross(L.s_wheel, pl.rcp);
  const Vec load1 = -B.m1 * rl.wb1 * rl.wb1 * rl.rcm - rl.f_cf1 - rl.f_cor1, load2 = -B.m2 * w2 * L.O2;
  const Vec load3 = -B.m3 * w2 * L.O3, loadp = -B.mp * pl.wbp * pl.wbp * pl.rcp - pl.f_cfp - pl.f_corp;
  auto reactions_of = [&](const Solution& s, Reactions& r) {
    const Vec G1 = s.F12 * g1, G2 = s.F23 * g2, Fw = s.P * fw_unit;
    const Vec r0 = s.phidd * a1 + G1, r1 = -G1 + G2, r2 = -G2 - Fw, r3 = s.psidd * ap + Fw;
    r.x[0] = r0.x(), r.x[1] = r1.x(), r.x[2] = r2.x(), r.x[3] = r3.x();
    r.y[0] = r0.y(), r.y[1] = r1.y(), r.y[2] = r2.y(), r.y[3] = r3.y();
  };
  BearingSystem bs;
  bs.s0 = eq.solve(0, 0, 0, 0);
  {
    const Solution& s0 = bs.s0;
    const Vec G1 = s0.F12 * g1, G2 = s0.F23 * g2, Fw = s0.P * fw_unit;
    const Vec r0 = load1 + s0.phidd * a1 + G1, r1 = load2 - G1 + G2, r2 = load3 - G2 - Fw,
              r3 = loadp + s0.psidd * ap + Fw;
    bs.R0.x[0] = r0.x(), bs.R0.x[1] = r1.x(), bs.R0.x[2] = r2.x(), bs.R0.x[3] = r3.x();
    bs.R0.y[0] = r0.y(), bs.R0.y[1] = r1.y(), bs.R0.y[2] = r2.y(), bs.R0.y[3] = r3.y();
  }
  for (int j = 0; j < 4; ++j) bs.sj[j] = eq.unit(j);
  for (int j = 0; j < 4; ++j) reactions_of(bs.sj[j], bs.S[j]);
  bs.k[0] = mu * m.rho1, bs.k[1] = mu * m.rho2, bs.k[2] = mu * m.rho3, bs.k[3] = mu1 * m.rhop;
  return bs;
}

/// eq. (D10): P = P0 + sum_j p_j T_j with 0 <= T_j <= Tbar_j, Tbar from |R| <= |R_x| + |R_y|. True
/// with the lower bound in low when it proves P > 0. torque_bounds (may be null) receives Tbar
/// whenever it is formed (beta <= 1/2).
[[gnu::always_inline]] inline bool separation_bound(const BearingSystem& bs, double* torque_bounds, double& low) {
  double a[4], row[4], beta = 0, a_max = 0;
  for (int i = 0; i < 4; ++i) {
    a[i] = bs.k[i] * (std::abs(bs.R0.x[i]) + std::abs(bs.R0.y[i]));
    double r = 0;
    for (int j = 0; j < 4; ++j) r += std::abs(bs.S[j].x[i]) + std::abs(bs.S[j].y[i]);
    row[i] = bs.k[i] * r;
    beta = std::max(beta, row[i]);
    a_max = std::max(a_max, a[i]);
  }
  // beta <= 1/2 also bounds the fixed point's own error (D8): after stopping at a change of
  // 1e-13 sum T it is within beta/(1 - beta) * 1e-13 sum T <= 1e-13 sum T of the exact torques,
  // so the evaluated P is within ~1e-13 spread of the exact P and the margin below covers it.
  if (!(beta <= 0.5)) return false;
  const double tau = a_max / (1.0 - beta);
  low = bs.s0.P;
  double spread = std::abs(bs.s0.P);
  for (int j = 0; j < 4; ++j) {
    const double tbar = a[j] + row[j] * tau;
    if (torque_bounds) torque_bounds[j] = tbar;
    low += std::min(bs.sj[j].P, 0.0) * tbar;
    spread += std::abs(bs.sj[j].P) * tbar;
  }
  return low > 1e-9 * spread;
}

/// Bearing friction, eq. (D8): T_i = mu_i rho_i |R_i| where the reactions depend on the mesh and
/// contact forces, which depend on T_i; iterated from T (the start, overwritten with the converged
/// torques) on the affine reactions of bs. Contraction factor ~ mu rho / r_b. Rn: the reaction
/// magnitudes (rotor, gear 2, wheel, pallet); returns the passes made.
[[gnu::always_inline]] inline int bearing_fixed_point(const BearingSystem& bs, double* T, double (&Rn_out)[4]) {
  // Two-lane vectors over the bodies: lane pair (rotor, gear 2) and (wheel, pallet), x and y
  // components apart, so that a pass is 32 multiply-adds, two square roots of two lanes each and
  // the sums of the change.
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
  const V2 r0x[2] = {load(bs.R0.x), load(bs.R0.x + 2)}, r0y[2] = {load(bs.R0.y), load(bs.R0.y + 2)};
  V2 sx[4][2], sy[4][2];
  for (int j = 0; j < 4; ++j) {
    sx[j][0] = load(bs.S[j].x);
    sx[j][1] = load(bs.S[j].x + 2);
    sy[j][0] = load(bs.S[j].y);
    sy[j][1] = load(bs.S[j].y + 2);
  }
  const V2 kv[2] = {V2{bs.k[0], bs.k[1]}, V2{bs.k[2], bs.k[3]}};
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
  int iterations = 0;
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
    iterations = it + 1;
    if (err_factor * change <= 1e-13 * scale || scale == 0.0) break;
  }
  Rn_out[0] = Rn[0][0], Rn_out[1] = Rn[0][1], Rn_out[2] = Rn[1][0], Rn_out[3] = Rn[1][1];
  return iterations;
}

/// Writes every member of d (bound_only: Pn and pn_is_bound only, where the bound decides). d may
/// hold T_start (a run's memo): the start is read before d is written.
void evaluate_with(const Model& m, const Branch& br, const Kinematics& kin, double w, const Constraint* pre,
                   const double* T_start, bool bound_only, double* torque_bounds, Dynamics& d) {
  const BodyMasses& B = m.mass;
  const double w2 = w * w;
  const double phid = kin.phidot;
  const double dir = br.dir_train;
  double T[4];
  if (T_start != nullptr) std::copy(T_start, T_start + 4, T);
  d.pn_is_bound = false;

  const RotorLoads rl = rotor_loads(m, kin, w);
  d.drive_torque = rl.drive_torque;
  const TrainMeshes t = train_meshes(m, br, kin.phi);
  const PalletContact pc = pallet_contact(m, br, kin, pre);
  d.slide_rate = pc.slide_rate;
  d.dpsi = pc.dpsi;
  d.ddpsi = pc.ddpsi;
  const PalletLoads pl = pallet_loads(m, br, kin, pc, w);
  const MotionEquations eq = motion_equations(m, br, kin, rl, t, pc, pl);
  const BearingSystem bs = bearing_system(m, br, w, rl, t, pc, pl, eq);
  double low = 0;
  if (bound_only && br.coupled && separation_bound(bs, torque_bounds, low)) {
    d.Pn = low;
    d.pn_is_bound = true;
    return;
  }
  // Start: the caller's torques (a run passes those of its previous evaluation, a state close to
  // this one, so only the change has to be contracted away), else the torques of the centrifugal
  // loads alone.
  if (T_start == nullptr) {
    T[0] = bs.k[0] * rl.f_cf1.norm();
    T[1] = bs.k[1] * B.m2 * w2 * m.r_O2;
    T[2] = bs.k[2] * B.m3 * w2 * m.r_O3;
    T[3] = bs.k[3] * pl.f_cfp.norm();
  }
  double Rn[4];
  d.iterations = bearing_fixed_point(bs, T, Rn);
  const double T1 = T[0], T2 = T[1], T3 = T[2], Tp = T[3];
  // Final pass with the converged friction torques, so forces, accelerations and powers agree.
  const Solution fin = eq.solve(T1, T2, T3, Tp);
  d.phidd = fin.phidd;
  d.psidd = fin.psidd;
  d.F12 = fin.F12;
  d.F23 = fin.F23;
  d.Pn = fin.P;
  d.Ft = m.mu1 * pc.s_t * fin.P;
  d.R1 = Rn[0];
  d.R2 = Rn[1];
  d.R3 = Rn[2];
  d.Rp = Rn[3];
  for (int i = 0; i < 4; ++i) d.T[i] = T[i];
  // Power of every friction term (eq. (D9)); <= 0 by construction of the signs.
  const double mu = m.mu, psid = pc.psid, dirp = eq.dirp;
  const double pw_mesh = t.sg1 * mu * fin.F12 * (t.p1.l_d * rl.th1d - t.p1.l_p * rl.th2d) +
                         t.sg2 * mu * fin.F23 * (t.p2.l_d * rl.th2d - t.p2.l_p * phid);
  const double pw_bear =
      -dir * (T1 * rl.th1d + T2 * rl.th2d + T3 * phid) - (br.coupled || br.dir_pallet != 0 ? dirp * Tp * psid : 0.0);
  const double pw_contact = br.coupled ? d.Ft * (pc.sc.Bw * phid + pc.sc.Cp * psid) : 0.0;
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
