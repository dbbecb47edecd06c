// The impact transition (docs/model.md 7).
#include "core/hybrid/impact_transition.h"

namespace sadfor::hybrid {

ImpactLaw impact_law_for(const ModelOptions& mo, int rebounds) {
  ImpactLaw law;
  law.paper = mo.impact_law == "paper";
  law.energetic = mo.impact_law == "energetic";
  law.plastic = mo.restitution == 0.0 || rebounds >= mo.max_rebounds;
  law.e = law.paper ? mo.restitution : (law.plastic ? 0.0 : mo.restitution);
  return law;
}

ImpactOutput resolve_rebounding(const ImpactLaw& law, const ImpactInput& ii) {
  return law.energetic ? resolve_impact_energetic(ii) : resolve_impact(ii);
}

ImpactInput impact_input(const Model& m, Surface s, const SurfaceContact& sc, const State& y, double w, double mu1) {
  ImpactInput ii;
  ii.J = m.J_train;
  ii.Ip = m.mass.Ip;
  ii.A = sc.A;
  ii.D = sc.D;
  ii.Bw = sc.Bw;
  ii.Cp = sc.Cp;
  ii.kappa = EscapementGeometry::kappa(s);
  ii.phidot = y[1] * w;
  ii.psidot = y[3] * w;
  ii.mu1 = mu1;
  return ii;
}

}  // namespace sadfor::hybrid
