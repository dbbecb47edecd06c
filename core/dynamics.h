// Equations of motion of the train and the pallet in the projectile's rotating frame, for coupled
// and free motion, with gear-tooth, bearing and pallet-contact friction. docs/model.md sections 4-5.
//
// Generalised coordinates: phi, the angle of tooth 0 of the escape wheel in the escapement frame
// (escapement.h), and psi, the pallet angle. The rotor angle is theta1 = phi_C + (phi - phi0)/32,
// measured from the outward radial line through the rotor pivot, positive in the rotor's forward
// sense. Every load is proportional to omega^2 (centrifugal) or omega*rate (Coriolis), so the
// accelerations divided by omega^2 depend on the state only through the rates divided by omega.
#pragma once

#include "core/escapement.h"
#include "core/gear_train.h"
#include "core/layout.h"
#include "core/materials.h"
#include "core/parameters.h"

namespace sadfor {

/// The resolved, immutable model of one simulation (SI units).
struct Model {
  EscapementGeometry esc;
  MeshGeometry mesh1, mesh2;   ///< rotor -> pinion 2, gear 2 -> pinion 3
  MeshFrame frame1, frame2;
  PlateLayout layout;
  BodyMasses mass;
  double rho1, rho2, rho3, rhop;  ///< journal radii, m
  double mu, mu1;
  double phi_C;                ///< rotor angle at phi = phi0, rad
  double N31, N32;             ///< wheel/rotor and wheel/gear-2 angle ratios (32 and 4.5)
  double phi0;                 ///< tooth-0 angle at t = 0
  double phi_cut;              ///< PHICUTD = working angle * N31, rad
  double s1_0, s2_0;           ///< contact arcs of the two meshes at phi = phi0
  double psi_c;                ///< direction of the pallet centre of mass from the entrance arm
  double sin_pc[4], cos_pc[4]; ///< of psi_c - alpha - arm offset per surface: the centre of mass from theta
  double J_train;              ///< frictionless train inertia reduced to the wheel (I_STOR)
  double r_O1, r_O2, r_O3, r_O4;  ///< distances of the four pivots from the spin axis, m
  // Per-model constants of the right-hand side, formed once (reciprocals: a multiply per use).
  double inv_N31, inv_N32;     ///< 1/N31, 1/N32
  double I1r, I2r, inv_Ip;     ///< I1/N31, I2/N32 (kg m^2), 1/Ip
  Eigen::Vector2d e_O1, e_O1p; ///< unit vector from the spin axis to the rotor pivot, and it turned +90 deg
};

Model make_model(const SimulationInput& in);
/// m with the static friction coefficients of o (the kinetic ones where o gives none): the model of
/// the checks at rest, docs/model.md (S2).
Model static_model(const Model& m, const ModelOptions& o);

/// Discrete state that selects the smooth branch of the equations (set only at events).
struct Branch {
  bool coupled = true;
  Surface surface = Surface::Entrance;
  int tooth = 0;       ///< index of the engaged tooth (tip at phi + tooth*pitch)
  int dir_train = 1;   ///< sign of phi-dot used for the train's friction
  int dir_pallet = 1;  ///< free motion: sign of psi-dot for the pallet bearing, 0 = pallet at rest
  int slide = 1;       ///< coupled: sign of (Bw + psi' Cp), fixes the sliding direction at the contact
  int lever = 1;       ///< coupled: sign of A (and of psi' = A/D), fixes the pallet's friction direction
  /// When mesh_frozen, the loaded pairs k1, k2 and the sides of the pitch point side1, side2 (-1
  /// approach, +1 recess) are used as given (held over one integration step); else they follow
  /// from the contact arcs.
  bool mesh_frozen = false;
  int k1 = 0, k2 = 0, side1 = -1, side2 = -1;

  bool operator==(const Branch&) const = default;
};

struct Kinematics {
  double phi, phidot, psi, psidot;  ///< rad, rad/s
};

/// Accelerations, forces and power of one evaluation.
struct Dynamics {
  double phidd = 0, psidd = 0;      ///< rad/s^2
  double F12 = 0, F23 = 0, Pn = 0;  ///< normal forces of the two meshes and at the pallet, N
  double Ft = 0;                    ///< tangential contact force on the pallet along u, N
  double friction_power = 0;        ///< W, <= 0
  double drive_torque = 0;          ///< centrifugal torque on the rotor, N*m (forward sense)
  double R1 = 0, R2 = 0, R3 = 0, Rp = 0;  ///< bearing reaction magnitudes, N
  double T[4] = {};                 ///< bearing friction torques (D8): rotor, gear 2, wheel, pallet, N*m
  double slide_rate = 0;            ///< coupled: Bw + psi' Cp (m), whose sign is the sliding direction
  double dpsi = 0, ddpsi = 0;        ///< coupled: constraint rates (psi itself: solve_constraint)
  int iterations = 0;
  bool pn_is_bound = false;  ///< separation_force only: Pn holds the lower bound (D10), the rest is unset
};

/// Mesh contact arcs for the current wheel angle.
inline double mesh1_arc(const Model& m, double phi) { return m.s1_0 + m.mesh1.R_b * (phi - m.phi0) / m.N31; }
inline double mesh2_arc(const Model& m, double phi) { return m.s2_0 + m.mesh2.R_b * (phi - m.phi0) / m.N32; }

/// Rotor angle theta1 for the wheel angle phi.
inline double rotor_angle(const Model& m, double phi) { return m.phi_C + (phi - m.phi0) / m.N31; }

/// Sets br's mesh branch (k1, k2, side1, side2, mesh_frozen) to the one at wheel angle phi; at a
/// pitch point the side is the one the contact moves into (dir_train).
void freeze_mesh_branch(const Model& m, Branch& br, double phi);

/// Evaluates the equations of motion. In coupled motion psi and psidot are taken from the
/// constraint (k.psi, k.psidot are ignored). omega: spin rate, rad/s.
Dynamics evaluate(const Model& m, const Branch& br, const Kinematics& k, double omega);
/// The same with the coupled constraint already solved: c = solve_constraint(m.esc, br.surface,
/// k.phi + br.tooth * pitch) (its angle is not needed); ignored in free motion.
Dynamics evaluate(const Model& m, const Branch& br, const Kinematics& k, double omega, const Constraint& c);

/// The same, with the bearing-friction fixed point (D8) started from the torques T_start (4 values,
/// N*m, as Dynamics::T; null: the default start). The result does not depend on the start beyond the
/// fixed point's tolerance (1e-13 of the torques' sum); a run passes its previous evaluation's
/// torques, which are close, and so needs fewer passes.
Dynamics evaluate_from(const Model& m, const Branch& br, const Kinematics& k, double omega, const double* T_start);
/// The same into out, which may hold T_start (a run's memo of its previous evaluation: the start
/// is read first); every member of out is written.
void evaluate_from(const Model& m, const Branch& br, const Kinematics& k, double omega, const double* T_start,
                   Dynamics& out);

/// Coupled motion: the contact normal force P (N) as the Separation guard needs it. Where the lower
/// bound of docs/model.md (D10), formed without resolving the bearing friction, already proves
/// P > 0, that bound (<= P; *is_bound = true); else P itself from evaluate. So the value has P's
/// sign everywhere and equals P wherever the bound cannot decide (in particular near P = 0).
/// torque_bounds (4 values, N*m; rotor, gear 2, wheel, pallet) receives the upper bounds Tbar of
/// the bearing-friction torques whenever they were formed (beta <= 1/2), whether or not they
/// certified P > 0; it is left alone otherwise.
double separation_force(const Model& m, const Branch& br, const Kinematics& k, double omega, const Constraint& c,
                        bool* is_bound = nullptr, double* torque_bounds = nullptr);

/// Kinetic energy in the rotating frame (J) and the work done by the centrifugal field since t = 0.
double kinetic_energy(const Model& m, const Kinematics& k);
double drive_work(const Model& m, double phi, double psi, double psi0, double omega);

}  // namespace sadfor
