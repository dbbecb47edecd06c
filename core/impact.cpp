#include "core/impact.h"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace sadfor {

namespace {

/// Gap rate kappa (A phidot - D psidot) and sliding velocity -(Bw phidot + Cp psidot) of the contact
/// at the rates phidot, psidot (docs/model.md section 7).
double gap_rate(const ImpactInput& in, double phidot, double psidot) { return in.kappa * (in.A * phidot - in.D * psidot); }
double sliding_velocity(const ImpactInput& in, double phidot, double psidot) { return -(in.Bw * phidot + in.Cp * psidot); }

/// eq. (I3): changes of gap rate and sliding velocity per unit normal (L) and tangential (Lt)
/// impulse: dvn = nn L + nt Lt, dvs = nt L + tt Lt.
struct Mobility {
  double nn, nt, tt;
};
Mobility mobility(const ImpactInput& in) {
  return {in.A * in.A / in.J + in.D * in.D / in.Ip, in.kappa * (in.A * in.Bw / in.J - in.D * in.Cp / in.Ip),
          in.Bw * in.Bw / in.J + in.Cp * in.Cp / in.Ip};
}

/// The velocities after the impact and the kinetic energy lost, from out's post-impact rates.
void finish_impact(const ImpactInput& in, ImpactOutput& out) {
  out.vn_after = gap_rate(in, out.phidot, out.psidot);
  out.vs_after = sliding_velocity(in, out.phidot, out.psidot);
  const double Eb = 0.5 * (in.J * in.phidot * in.phidot + in.Ip * in.psidot * in.psidot);
  const double Ea = 0.5 * (in.J * out.phidot * out.phidot + in.Ip * out.psidot * out.psidot);
  out.energy_lost = Eb - Ea;
}

/// eq. (I1): the post-impact rates from out's impulses (angular momentum balance about O_S, the
/// train, and O_P, the pallet), then finish_impact.
void apply_impulses(const ImpactInput& in, ImpactOutput& out) {
  out.phidot = in.phidot + (in.kappa * in.A * out.impulse_n + in.Bw * out.impulse_t) / in.J;
  out.psidot = in.psidot + (-in.kappa * in.D * out.impulse_n + in.Cp * out.impulse_t) / in.Ip;
  finish_impact(in, out);
}

}  // namespace

ImpactOutput resolve_impact(const ImpactInput& in) {
  ImpactOutput out;
  out.vn_before = gap_rate(in, in.phidot, in.psidot);
  out.vs_before = sliding_velocity(in, in.phidot, in.psidot);
  const Mobility w = mobility(in);
  const double a_nn = w.nn, a_nt = w.nt, a_tt = w.tt;
  const double target_dvn = -(1.0 + in.e) * out.vn_before;  // eq. (I2), Newton's law

  double L = 0, Lt = 0;
  bool stick = in.mu1 == 0.0;
  if (in.mu1 > 0.0) {
    const double s = out.vs_before > 0 ? 1.0 : (out.vs_before < 0 ? -1.0 : 0.0);
    if (s != 0.0) {
      L = target_dvn / (a_nn + a_nt * in.mu1 * s);  // eq. (I4), sliding throughout the impact
      Lt = in.mu1 * s * L;
      const double vs_after = out.vs_before - a_nt * L - a_tt * Lt;
      if (vs_after * s < 0.0) stick = true;  // sliding would reverse: it stops, eq. (I5)
    } else {
      stick = true;
    }
    if (stick) {
      // eq. (I5): normal restitution and zero final sliding; Coulomb cone checked, else slide.
      const double det = -a_nn * a_tt + a_nt * a_nt;
      const double L_s = (-target_dvn * a_tt + a_nt * out.vs_before) / det;
      const double Lt_s = (-a_nn * out.vs_before + a_nt * target_dvn) / det;
      if (std::abs(Lt_s) <= in.mu1 * L_s) {
        L = L_s;
        Lt = Lt_s;
      } else if (s != 0.0) {
        // eq. (I5b), two-phase impulse: sliding in the initial direction s stops after the normal
        // impulse L1 (the coupling a_nt keeps driving the tangential velocity), sticking would need
        // more than the friction cone, so the tip slides back (direction -s) for the rest of the
        // impact with friction opposing that motion.
        const double L1 = out.vs_before / (a_nt + a_tt * in.mu1 * s);
        L = (target_dvn - a_nt * in.mu1 * 2.0 * s * L1) / (a_nn - a_nt * in.mu1 * s);
        Lt = in.mu1 * s * L1 - in.mu1 * s * (L - L1);
        stick = false;
      } else {
        // At rest tangentially and the cone cannot hold it: slide the way the impulse pushes.
        const double s2 = Lt_s > 0 ? 1.0 : -1.0;  // friction saturates on the side the stick needs
        L = target_dvn / (a_nn + a_nt * in.mu1 * s2);
        Lt = in.mu1 * s2 * L;
        stick = false;
      }
    }
  } else {
    L = target_dvn / a_nn;  // frictionless: reduces to eq. (21)-(22) for e = 0
    Lt = 0;
    stick = false;
  }
  out.sticking = stick;
  out.impulse_n = L;
  out.impulse_t = Lt;
  apply_impulses(in, out);
  return out;
}

ImpactOutput resolve_impact_paper(const ImpactInput& in) {
  ImpactInput plastic_in = in;
  plastic_in.e = 0;
  const ImpactOutput p = resolve_impact(plastic_in);
  // eq. (P1): every post-impact quantity linear in the impulses is interpolated with weight 1 - e.
  const double w = 1.0 - in.e;
  ImpactOutput out = p;
  out.phidot = in.phidot + w * (p.phidot - in.phidot);
  out.psidot = in.psidot + w * (p.psidot - in.psidot);
  out.impulse_n = w * p.impulse_n;
  out.impulse_t = w * p.impulse_t;
  out.sticking = p.sticking && in.e == 0.0;  // for e > 0 the tip still slides at e times its speed
  finish_impact(in, out);
  return out;
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// One phase of the impulse along p_n (docs/model.md (I8)): the rates dvn/dp_n and dvs/dp_n and the
/// tangential impulse per normal impulse dp_t/dp_n. s: the sliding direction (+-1), 0 when the tip
/// sticks or the contact is frictionless (no end of sliding to look for).
struct Phase {
  double gn = 0, gt = 0, r = 0;
  int s = 0;
  bool stuck = false;
};

}  // namespace

ImpactOutput resolve_impact_energetic(const ImpactInput& in) {
  ImpactOutput out;
  out.vn_before = gap_rate(in, in.phidot, in.psidot);
  out.vs_before = sliding_velocity(in, in.phidot, in.psidot);
  // eq. (I7): dv = W dp with v = (vn, vs) and p = (p_n, p_t) = (Lambda, -Lambda_t), from (I3).
  const Mobility w = mobility(in);
  const double Wnn = w.nn, Wnt = -w.nt, Wtt = w.tt;
  const double mu = in.mu1;
  auto phase = [&](double r) {
    Phase g;
    g.r = r;
    g.gn = Wnn + Wnt * r;
    g.gt = Wnt + Wtt * r;
    return g;
  };
  auto slide = [&](int s) {  // eq. (I8): dp_t = -mu1 s dp_n
    Phase g = phase(-mu * s);
    g.s = s;
    return g;
  };
  // eq. (I9): where vs = 0 the tip sticks if the cone holds it, |W_tn| <= mu1 W_tt (vs stays 0,
  // dp_t = -(W_tn / W_tt) dp_n); otherwise it slides the way the coupling W_tn drives it.
  auto at_rest = [&]() {
    if (std::abs(Wnt) > mu * Wtt) return slide(Wnt > 0 ? 1 : -1);
    Phase g = phase(Wtt > 0 ? -Wnt / Wtt : 0.0);
    g.gt = 0;
    g.stuck = true;
    return g;
  };

  double vn = out.vn_before, vs = out.vs_before, pn = 0, pt = 0;
  double work_c = 0;  // eq. (I10): work of the normal impulse during compression (< 0)
  double work_r = 0;  // and during restitution (>= 0)
  bool restitution = false;
  Phase g = mu == 0.0 ? phase(0.0) : (vs == 0.0 ? at_rest() : slide(vs > 0 ? 1 : -1));
  // At most three phases (slide, then stick or slide back), one of them split where compression ends.
  for (int segment = 0; segment < 6; ++segment) {
    // The impulse to the next event of this phase: the end of sliding (vs = 0) ...
    double dp_stop = kInf;
    if (g.s != 0 && g.gt * g.s < 0) dp_stop = -vs / g.gt;
    // ... or the end of compression (vn = 0), or of restitution (eq. (I10): the work
    // vn dp + gn dp^2 / 2 of this segment is what remains of -e^2 work_c).
    double dp_end = kInf;
    if (!restitution) {
      if (g.gn > 0) dp_end = -vn / g.gn;
    } else {
      const double rest = -in.e * in.e * work_c - work_r;
      const double disc = vn * vn + 2.0 * g.gn * rest;
      if (!(rest > 0))
        dp_end = 0;
      else if (disc >= 0)
        dp_end = 2.0 * rest / (vn + std::sqrt(disc));
      else
        dp_end = -2.0 * vn / g.gn;  // vn falls back to 0 before: the impact ends there
    }
    if (dp_stop == kInf && dp_end == kInf)
      throw std::domain_error("energetic impact: self-locking contact, compression does not end (docs/model.md (I8))");
    const bool stops = dp_stop < dp_end;
    const double dp = stops ? dp_stop : dp_end;
    (restitution ? work_r : work_c) += vn * dp + 0.5 * g.gn * dp * dp;
    pn += dp;
    pt += g.r * dp;
    vn += g.gn * dp;
    vs += g.gt * dp;
    if (stops) {
      vs = 0;
      g = at_rest();
    } else if (!restitution) {
      vn = 0;
      restitution = true;
    } else {
      break;
    }
  }
  out.sticking = g.stuck;
  out.impulse_n = pn;  // Lambda = p_n, Lambda_t = -p_t
  out.impulse_t = -pt;
  apply_impulses(in, out);
  return out;
}

}  // namespace sadfor
