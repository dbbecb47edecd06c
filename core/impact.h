// Impact of a tooth tip on a pallet working surface, from the balance of angular momentum of the
// train (reduced to the wheel) and the pallet about their pivots: Newton restitution on the normal
// gap rate with Coulomb friction on the tangential impulse, the paper's law, and Stronge's energetic
// restitution with friction. docs/model.md section 7.
#pragma once

namespace sadfor {

struct ImpactInput {
  double J = 0;      ///< train inertia reduced to the escape wheel (I_STOR), kg m^2
  double Ip = 0;     ///< pallet inertia about its pivot, kg m^2
  double A = 0, D = 0, Bw = 0, Cp = 0;  ///< contact moment arms (escapement.h SurfaceContact), m
  double kappa = 1;  ///< gap sign of the surface
  double phidot = 0, psidot = 0;        ///< angular velocities before, rad/s
  double e = 0;      ///< coefficient of restitution
  double mu1 = 0;    ///< contact friction
};

struct ImpactOutput {
  double phidot = 0, psidot = 0;       ///< after, rad/s
  double impulse_n = 0, impulse_t = 0; ///< normal and tangential impulses (on the pallet along u), N s
  double vn_before = 0, vn_after = 0;  ///< gap rate kappa (A phidot - D psidot), m/s (< 0 approaching)
  double vs_before = 0, vs_after = 0;  ///< sliding velocity of the tip along u relative to the pallet
  double energy_lost = 0;              ///< kinetic energy before minus after, J
  bool sticking = false;               ///< sliding stopped during the impact
};

/// Requires an approaching contact (vn_before < 0); returns the post-impact state.
ImpactOutput resolve_impact(const ImpactInput& in);

/// The paper's impact law, eq. (16)-(17) with the powers of A' and D' that the print lost
/// restored (docs/model.md (P1)): the gap rate after the impact is +e times the gap rate before,
/// vn_after = e vn_before (eq. (17)), and the angular momentum balance about both pivots holds, so
/// the impulses are (1 - e) times the plastic ones and both rates are the interpolation
/// (1 - e) * plastic + e * before. For e = 0 this is the plastic impact of resolve_impact. The
/// contact is still closing afterwards (vn_after < 0 for e > 0); the paper's program continues
/// with coupled motion at the wheel rate phidot, which the simulator does.
ImpactOutput resolve_impact_paper(const ImpactInput& in);

/// Stronge's energetic restitution with Coulomb friction and slip-stick-reversal during the impulse
/// (docs/model.md (I7)-(I10)): the velocities are followed along the normal impulse p_n; compression
/// ends where vn = 0, restitution where the work of the normal impulse during it is -e^2 times its
/// work during compression. Dissipative for every e in [0, 1] and mu1 >= 0; for mu1 = 0 it is
/// Newton's law, and for e = 0 Newton's plastic impact. `sticking`: the impact ends with the tip
/// stuck (vs_after = 0). Requires an approaching contact (vn_before < 0) and a positive effective
/// normal mass (a_nn > mu1 |a_nt|, (I8)); a self-locking contact throws std::domain_error.
ImpactOutput resolve_impact_energetic(const ImpactInput& in);

}  // namespace sadfor
