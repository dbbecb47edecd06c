// Plain parameter structs of the sadfor model, with the paper's nominal values as defaults.
// Units are in the field names: mm, deg, g (mass), g_mm2 (moment of inertia, 1 g*mm^2 = 1e-9 kg*m^2),
// rpm, mps (m/s).  validate() returns an empty string when valid, otherwise one line naming the field
// (as a JSON key path), its value and the violated rule.
#pragma once

#include <array>
#include <optional>
#include <string>

namespace sadfor {

/// Escapement (pallet and escape wheel) geometry, paper Table 1 and Table 5.
/// Frame: pallet pivot O_P at the origin, escape-wheel pivot O_S at (a, 0); the wheel angle phi of a
/// tooth tip and the pallet angle psi of the entrance arm are measured counter-clockwise from +x.
struct EscapementDesign {
  std::string variant = "V2";      ///< material variant "V1" | "V2" | "V3" (paper section "Basic results")
  double a_mm = 5.656;             ///< distance O_P to O_S
  double b_mm = 4.25;              ///< escape-wheel tip radius
  double L_prime_mm = 2.30;        ///< pallet dimension L' (Fig. 4), enters the pallet construction
  double lambda_deg = 94.574;      ///< angle between the entrance and exit arms
  // The three below are "given" when has_pallet_angles is true, else constructed from lambda and L'.
  bool has_pallet_angles = false;  ///< true when c, alpha_en, alpha_ex were given explicitly
  double c_mm = 3.332;             ///< arm-tip radius of the pallet
  double alpha_en_deg = 42.7131;   ///< inclination of the entrance working surface to its arm
  double alpha_ex_deg = 30.2869;   ///< inclination of the exit working surface to its arm
  // Deviations of a constructed pallet from its construction (docs/model.md 2.3, (M9)): the
  // simulated pallet is construct_pallet(lambda, L') plus these, so that a manufactured pallet can
  // carry tolerances on c and the angles while lambda and L' stay its construction inputs. Only
  // with a constructed pallet; a given one must leave them 0.
  double c_deviation_mm = 0.0;
  double alpha_en_deviation_deg = 0.0;
  double alpha_ex_deviation_deg = 0.0;
  int n_teeth = 22;                ///< escape-wheel teeth N
  /// NT, whole tooth pitches between the two working regions (docs/model.md 2.5). It follows from
  /// the geometry (tooth_pitches_between); 0 means "derive it", a given value must agree.
  int teeth_between = 0;
  double face_length_en_mm = 1.6;  ///< usable length of the entrance working surface from the arm tip
  double face_length_ex_mm = 1.6;  ///< usable length of the exit working surface from the arm tip
  double phi_start_deg = 139.0;    ///< PHID: wheel angle of the engaged tooth at t = 0 (entrance contact)
};

/// Mass properties of one part as given for variant 2 (paper Table 2); other variants scale them.
struct PartMass {
  double mass_g = 0.0;
  double inertia_g_mm2 = 0.0;  ///< about the part's own pivot (see docs/model.md for the rotor)
};

/// Gear train and plate layout (paper Tables 3 and 4).
struct TrainDesign {
  // Rotor (body 1)
  PartMass rotor{2.3249, 0.8487};
  double rotor_com_mm = 1.779;            ///< r_cr, pivot to centre of mass
  bool rotor_inertia_about_com = true;    ///< Table 2's I1 read as the inertia about the centre of mass
  double phi_C_deg = -118.98;             ///< rotor angle at rest, from the outward radial direction
  double working_angle_deg = 46.76;       ///< rotor travel to arming
  double rho1_mm = 1.265;                 ///< rotor pivot (journal) radius
  // Gear 2 with pinion 2 (body 2)
  PartMass gear2{0.1226, 1.0597};
  double rho2_mm = 0.4;
  // Escape wheel with pinion 3 (body 3)
  PartMass wheel{0.09, 0.5099};
  double rho3_mm = 0.4;
  // Pallet (body 4)
  PartMass pallet{0.2797, 2.13088};
  /// Calibrated factor on Table 2's pallet inertia (docs/model.md, Calibration): the effective
  /// pallet inertia is pallet_inertia_factor * pallet.inertia_g_mm2.
  double pallet_inertia_factor = 0.558;
  double pallet_com_mm = 0.0;             ///< r_cp, pallet eccentricity
  double pallet_com_angle_deg = 0.0;      ///< psi_c, direction of the pallet centre of mass from its entrance arm
  double rho_p_mm = 0.55;
  // Mesh 1: rotor sector (driver) -> pinion 2
  int N_G1 = 64, N_P2 = 9;
  double R_P1_mm = 10.4485, r_p2_mm = 1.4693, R_b1_mm = 9.62, r_b2_mm = 1.35316, R_o1_mm = 10.53, r_o2_mm = 1.96;
  // Mesh 2: gear 2 (driver) -> pinion 3
  int N_G2 = 36, N_P3 = 8;
  double R_P2_mm = 4.8308, r_p3_mm = 1.0735, R_b2_mm = 4.2286, r_b3_mm = 0.93969, R_o2_mm = 4.93, r_o3_mm = 1.395;
  // Pivot distances from the spin axis
  double R1_mm = 6.350, R2_mm = 8.0391, R3_mm = 7.7980, R4_mm = 7.7006;
  // Layout mirror choices (model-notes section 3): which side of the previous centre line each pivot lies.
  bool mirror_wheel = false;   ///< escape-wheel pivot on the other side of the spin-axis/gear-2 line
  bool mirror_pallet = false;  ///< pallet pivot on the other side of the spin-axis/wheel line
  /// +1: the rotor turns in the sense of the spin when it runs forward; -1 against it (Coriolis sign).
  int rotor_sense = 1;
  /// Fractional position of the first contact along one base pitch of each mesh at t = 0, in [0, 1).
  double mesh1_phase = 0.0, mesh2_phase = 0.0;
};

/// Material table entry and the per-part assignment (variants V1 to V3 are three assignments).
struct Material {
  std::string name;
  double density_g_cm3 = 0.0;  ///< the input: the density the parts of this material are built in
  /// The fixed nominal density (the typical value of docs/model.md 6) at which Table 2's masses are
  /// read for the reference assignment; not an input. Masses scale by density_g_cm3 over the
  /// nominal density of the part's reference material, so every density acts in every variant.
  double nominal_density_g_cm3 = 0.0;
};

/// Model options (friction, impact, integration).
struct ModelOptions {
  double restitution = 0.0;   ///< coefficient e_r of the impact law, 0 = plastic
  /// "newton": rigid-body impact, gap rate reversed to -e_r times its value, then free flight of
  /// both bodies (rebounds); "paper": the paper's eq. (16)-(17), impulse (1 - e_r) times the
  /// plastic one and coupled motion at once (docs/model.md (P1)); "energetic": Stronge's energetic
  /// restitution with friction, then rebounds as under "newton" (docs/model.md (I7)-(I10)). The
  /// three are the same for e_r = 0.
  std::string impact_law = "newton";
  double mu = 0.10;           ///< gear-tooth and train-bearing friction
  double mu1 = 0.10;          ///< pallet-wheel contact (sliding and impacts) and pallet bearing friction
  /// Static coefficients of the same contacts: whether a body at rest starts (docs/model.md 9.4,
  /// (S1)-(S2)). Absent = equal to the kinetic mu and mu1. Never below the kinetic value.
  std::optional<double> mu_static;
  std::optional<double> mu1_static;
  std::string integrator = "dopri5";  ///< "dopri5" (event-driven adaptive) or "rk4" (paper's fixed step)
  double rel_tol = 1e-9;      ///< DOPRI5 relative tolerance
  double abs_tol = 1e-12;     ///< DOPRI5 absolute tolerance (dimensionless state, see docs/model.md)
  double rk4_step = 2e-3;     ///< RK4 fixed step in dimensionless time tau = omega*t
  /// A Newton rebound whose predicted flight would rise less than this above the face (nm) ends the
  /// rebound sequence: the Zeno sequence it starts is over within the event resolution and the
  /// contact continues coupled, as after a plastic impact (docs/model.md 7, rebound sequences).
  double rest_gap_nm = 1.0;
  int max_rebounds = 200;     ///< rebounds of one contact before it is treated as plastic (e_r near 1)
  int max_events = 200000;    ///< event limit per run
  double max_revolutions = 2000.0;  ///< time limit in projectile revolutions
  /// true: a tooth that leaves the pallet without touching a surface ends the run (status
  /// tooth_skip); false: the skip is counted (result.tooth_skips) and the run goes on.
  bool stop_on_tooth_skip = true;
};

/// Launch conditions.
struct LaunchConditions {
  double spin_rpm = 3200.0;
  double muzzle_velocity_mps = 207.0;
  double caliber_mm = 0.0;  ///< 0 = not given
};

}  // namespace sadfor

namespace sadfor {

/// Which material each part is made of; the variants V1..V3 are three of these.
struct MaterialAssignment {
  std::string rotor, gear2, wheel, pallet;
};

/// Materials as data: densities (with their fixed nominal values), the reference assignment that
/// Table 2's masses were measured for, and the three paper variants.
struct MaterialSet {
  std::array<Material, 4> table{
      {{"zinc_alloy", 6.6, 6.6}, {"lexan_gf40", 1.52, 1.52}, {"noryl_gf", 1.36, 1.36}, {"brass", 8.5, 8.5}}};
  MaterialAssignment reference{"zinc_alloy", "lexan_gf40", "lexan_gf40", "brass"};  ///< Table 2 = variant 2
  MaterialAssignment v1{"zinc_alloy", "zinc_alloy", "zinc_alloy", "brass"};
  MaterialAssignment v2{"zinc_alloy", "lexan_gf40", "lexan_gf40", "brass"};
  MaterialAssignment v3{"noryl_gf", "lexan_gf40", "lexan_gf40", "brass"};
  /// Fraction of the rotor's unbalance (m1*r_cr) and inertia carried by parts that do not change
  /// with the rotor material (detonator, pins). Calibrated, see docs/model.md.
  double rotor_fixed_fraction = 0.492;
};

/// Everything one simulation needs.
struct SimulationInput {
  EscapementDesign design;
  TrainDesign train;
  MaterialSet materials;
  ModelOptions model;
  LaunchConditions launch;
};

/// Returns "" when valid, else "key.path: value VALUE: rule" (one line).
std::string validate(const SimulationInput& in);

}  // namespace sadfor
