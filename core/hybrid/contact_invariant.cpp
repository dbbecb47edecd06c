// The contact invariant (docs/model.md 9.6).
#include "core/hybrid/contact_invariant.h"

#include <sstream>

#include "core/hybrid/passage_ledger.h"

namespace sadfor::hybrid {

double penetration_tolerance(double b, const ModelOptions& mo, Rk4EventLocation rk4_events) {
  double tol = b * std::clamp(100.0 * (mo.rel_tol + mo.abs_tol), 1e-9, 1e-6);
  if (mo.integrator == "rk4" && rk4_events != Rk4EventLocation::RootFind) tol = std::max(tol, 10.0 * mo.rk4_step * b);
  return tol;
}

std::string ContactInvariant::message(int n_teeth, double w) const {
  std::ostringstream os;
  os << "contact invariant violated: " << tooth_name(first_.tooth, n_teeth) << " was " << first_.depth_m * 1e6
     << " um inside the " << to_string(first_.arm) << " arm at t = " << first_.tau / w << " s (tolerance "
     << tolerance_m_ * 1e6 << " um)";
  return os.str();
}

double deepest_penetration(const ModeSystem& probe, const ModeSystem* current, const GuardMemo& memo, const State& y,
                           int& tooth, Surface& arm, EngagementMargin* margin, double t_s) {
  // The same shared directions and tooth tables the guards use (cheap: angle addition, no
  // trigonometry per tooth), evaluated at every sample, whatever guards the integrator watches and
  // however they are armed. The engaged tooth of a coupled phase sits on its face (depth 0 to
  // round-off). tests/penetration_checker.h recomputes the same depths independently from a history.
  const bool use_memo = current != nullptr && memo.valid && memo.mode == current->mode_id && memo.y == y;
  ModeSystem::Shared local;
  const ModeSystem::Shared* sh = use_memo ? &memo.sh : nullptr;
  const EscapementGeometry& E = probe.m->esc;
  const int N = E.n_teeth;
  double deepest = 0;
  const Branch& held = probe.br;
  for (Surface s : {Surface::Entrance, Surface::Exit}) {
    double lo = 0, hi = 0;
    candidate_sector(s, lo, hi);
    for_teeth_in(E, y[0], lo, hi, [&](int j) {
      const int gi = use_memo ? current->penetration_guard_index(s, j) : -1;
      double pen = 0;
      if (gi >= 0) {
        pen = memo.g[gi];
      } else {
        if (sh == nullptr) {
          local = probe.shared(y);
          sh = &local;
        }
        const GuardSpec spec{GuardKind::Penetration, Crossing::Falling, 0, s, j, ((j % N) + N) % N};
        pen = probe.penetration(spec, *sh, nullptr);
      }
      const double dj = -pen * E.b;  // eq. 9.6: -max(gap, -g, g - l)
      if (margin != nullptr)
        margin->sample(s, j, -dj, t_s, held.coupled && !(j == held.tooth && s == arm_of(held.surface)));
      if (dj > deepest) {
        deepest = dj;
        tooth = j;
        arm = s;
      }
    });
  }
  return deepest;
}

}  // namespace sadfor::hybrid
