// One smooth mode of the hybrid run as the integrator sees it (docs/model.md 9-11): the
// right-hand side of its branch and its guards, the witness functions whose zero crossings end the
// mode. Each guard's kind names the event; the run maps each kind to its reset handler
// (core/hybrid/hybrid_run.cpp). The guard table of a mode is built by add_guards.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "core/dynamics.h"
#include "core/escapement.h"
#include "core/gear_train.h"
#include "core/hybrid/evaluation_cache.h"
#include "core/integration/integrator.h"
#include "core/trig.h"
#include "core/units.h"

namespace sadfor::hybrid {

/// A coupled contact whose normal passes within kWedgeRatio*b of the pallet pivot (D -> 0, so
/// psi' = A/D grows without bound) cannot proceed: the tooth wedges the pallet (status jam).
constexpr double kWedgeRatio = 0.02;

/// The wheel turn (rad) after which a free mode renews its candidate teeth (the Refresh guard).
constexpr double kRefreshTurn = 25.0 * units::deg;

/// What a guard watches: the event its zero crossing is. The run handles each kind with its own
/// reset (HybridRun::on_event).
enum class GuardKind {
  Arming,        ///< cumulative wheel angle reaches PHICUTD
  MeshHandOver,  ///< the load passes to the next (or previous) tooth pair (param: mesh 1 or 2)
  MeshPitch,     ///< contact crosses the pitch point: tooth friction changes sign
  TrainStop,     ///< phi-dot reaches zero: train friction changes sign or the train sticks
  PalletStop,    ///< free pallet comes to rest
  FaceEnd,       ///< coupled: the tip reaches the arm tip (g = 0), free motion begins
  FaceFar,       ///< coupled: the tip reaches the far end of the working face: jam
  Separation,    ///< coupled: normal force reaches zero, the bodies separate
  SlideFlip,     ///< coupled: sliding direction at the contact reverses
  LeverFlip,     ///< coupled: psi' = A/D changes sign, the pallet reverses relative to the wheel
  Wedge,         ///< coupled: D -> 0, the tip wedges against the surface line (psi' unbounded): jam
  Penetration,   ///< a tooth tip enters the region behind a working face (param: surface, tooth)
  Refresh,       ///< free: the wheel turned far enough that the candidate teeth must be renewed
};

/// One guard of a mode: what it watches, the crossing direction that fires it, and its target.
struct GuardSpec {
  GuardKind kind;
  Crossing crossing;
  int mesh = 0;
  Surface surface = Surface::Entrance;
  int tooth = 0;
  int tooth_mod = 0;  ///< tooth index modulo the number of teeth (index into the sine tables)
};

/// What the guards of one state share: the coupled contact (one constraint solve) and the sines
/// and cosines of phi and of both surface angles (each candidate tooth by angle addition).
struct GuardShared {
  Constraint c{};
  double sp = 0, cp = 0;
  double st[2]{}, ct[2]{};
};

/// The guard values of the last full guard evaluation (ModeSystem::guards) with its state and mode.
/// The observer's contact-invariant check runs at step ends and events, where the integrator has
/// just evaluated every guard at that very state: the depths of the teeth that are guards of the
/// mode are those values (the same function of the same inputs). One per run, never shared.
struct GuardMemo {
  bool valid = false;
  long mode = -1;  ///< ModeSystem::mode_id of the evaluation
  State y{};
  std::array<double, kMaxGuards> g{};
  GuardShared sh;  ///< what the guards shared at y (guards() forms it here)
};

/// Candidate teeth per sector that the guard table maps (a 90 degree sector holds at most
/// 90/pitch + 1 teeth; more would simply not be mapped, see pen_index).
constexpr int kSectorSlots = 32;

struct ModeSystem {
  const Model* m;
  Branch br;
  double w;          ///< spin rate, rad/s (time is tau = w t)
  double phi_ref;    ///< wheel angle at the start of this segment (for Refresh)
  int n = 0;
  std::array<GuardSpec, kMaxGuards> g{};
  const double* tooth_cos = nullptr;  ///< cos(j*pitch), j = 0..N-1
  const double* tooth_sin = nullptr;
  /// Handed to each step's FrozenRhs (a memo, see LastEvaluation); the Separation guard reads it at
  /// step ends.
  LastEvaluation* last = nullptr;
  const EventEvaluation* event = nullptr;  ///< handed to each step's FrozenRhs (see EventEvaluation)
  /// Where guards() records its values (may be null), and this mode's number (the run counts them).
  GuardMemo* memo = nullptr;
  long mode_id = 0;
  /// Penetration guards by arm: pen_index[arm][j - pen_lo[arm]] is the guard index of candidate
  /// tooth j, -1 where tooth j is not a guard (the engaged tooth) or outside the table.
  int pen_lo[2] = {0, 0};
  std::array<std::array<signed char, kSectorSlots>, 2> pen_index{};

  /// The guard index of the Penetration guard of tooth j against arm s, or -1.
  int penetration_guard_index(Surface s, int j) const {
    const int si = static_cast<int>(s), off = j - pen_lo[si];
    return off >= 0 && off < kSectorSlots ? pen_index[si][off] : -1;
  }

  void add(GuardKind k, Crossing c, int mesh = 0, Surface s = Surface::Entrance, int tooth = 0) {
    const int N = m->esc.n_teeth;
    if (n < kMaxGuards) g[n++] = GuardSpec{k, c, mesh, s, tooth, ((tooth % N) + N) % N};
  }

  Kinematics kin(const State& y) const { return kinematics_of(y, w); }

  void rhs(const State& y, State& dy, double) const { mode_rhs(*m, br, w, y, dy); }

  FrozenRhs frozen_at(const State& y) const {
    FrozenRhs f{m, br, w, last, event};
    freeze_mesh_branch(*m, f.br, y[0]);
    return f;
  }

  /// Largest step from y (docs/model.md 11, sampling): between two guard samples (a third of a
  /// step, with the two interior samples of guard_samples) no tooth tip may move relative to the
  /// pallet by more than a quarter of the shorter working face, so that no tip can pass through an
  /// arm's solid between samples.
  double step_bound(const State& y) const { return 3.0 * sample_travel_bound(y); }

  /// Interior guard samples a step of length h from y needs (the integrator takes at most the two of
  /// its settings): one where the half step keeps the quarter-face travel bound of step_bound, two
  /// otherwise. Both grids bound the travel between samples by the same quarter face.
  int guard_samples(const State& y, double h) const { return h <= 2.0 * sample_travel_bound(y) ? 1 : 2; }

  /// The time (per omega) in which a tooth tip moves by a quarter of the shorter working face
  /// relative to the pallet, at the rates of y: the tip's speed relative to the pallet, per omega,
  /// is at most b |phi'| + (a + b) |psi'|.
  double sample_travel_bound(const State& y) const {
    const EscapementGeometry& E = m->esc;
    const double speed = E.b * std::abs(y[1]) + (E.a + E.b) * std::abs(y[3]);
    const double travel = 0.25 * std::min(E.face_en, E.face_ex);
    return speed > 0 ? travel / speed : std::numeric_limits<double>::infinity();
  }

  int num_guards() const { return n; }
  Crossing crossing(int i) const { return g[i].crossing; }

  using Shared = GuardShared;

  Shared shared(const State& y) const {
    const EscapementGeometry& E = m->esc;
    Shared sh;
    const SinCos p = sincos(y[0]);
    sh.sp = p.s;
    sh.cp = p.c;
    // One working-face direction from the constraint (coupled: the engaged surface's arm) or from
    // psi (free: the entrance face), the other from it by angle addition.
    const Surface s0 = br.coupled ? arm_of(br.surface) : Surface::Entrance;
    const int i0 = static_cast<int>(s0), i1 = 1 - i0;
    if (br.coupled) {
      // The engaged tip at phi + tooth*pitch, by angle addition.
      const int j = ((br.tooth % E.n_teeth) + E.n_teeth) % E.n_teeth;
      const double sj = tooth_sin[j], cj = tooth_cos[j];
      sh.c = solve_constraint_from(E, br.surface, sh.sp * cj + sh.cp * sj, sh.cp * cj - sh.sp * sj);
      if (is_end_face(br.surface)) {
        // An end face runs at theta - 90 deg (docs/model.md 2.6): theta = theta' + 90 deg.
        sh.st[i0] = sh.c.contact.cos_theta;
        sh.ct[i0] = -sh.c.contact.sin_theta;
      } else {
        sh.st[i0] = sh.c.contact.sin_theta;
        sh.ct[i0] = sh.c.contact.cos_theta;
      }
    } else {
      const double th = y[2] + E.arm_offset(s0) + E.alpha(s0);
      const SinCos t = sincos(th);
      sh.st[i0] = t.s;
      sh.ct[i0] = t.c;
    }
    other_surface_direction(E, s0, sh.st[i0], sh.ct[i0], sh.st[i1], sh.ct[i1]);
    return sh;
  }

  /// Only the Penetration guards are not smooth (EventIntegrator companions).
  bool has_companions(int i) const { return g[i].kind == GuardKind::Penetration; }

  /// The Penetration guard of spec s (and its parts, when companions != nullptr; see value).
  double penetration(const GuardSpec& s, const Shared& sh, double* companions) const {
    const EscapementGeometry& E = m->esc;
    const int si = static_cast<int>(s.surface);
    const double cj = tooth_cos[s.tooth_mod], sj = tooth_sin[s.tooth_mod];
    const double spj = sh.sp * cj + sh.cp * sj, cpj = sh.cp * cj - sh.sp * sj;  // phi + j*pitch
    const SurfaceContact kt = surface_contact(E, s.surface, sh.st[si], sh.ct[si], spj, cpj);  // gap, g only
    const double parts[kCompanions] = {kt.gap / E.b, -kt.g / E.b, (kt.g - E.face_length(s.surface)) / E.b};
    if (companions) std::copy(parts, parts + kCompanions, companions);
    // penetration_guard(E, s.surface, kt) / E.b: dividing by b > 0 commutes with the maximum.
    return std::max(std::max(parts[0], parts[1]), parts[2]);
  }

  /// Guard i at y (dimensionless), given what the guards share; for a Penetration guard with
  /// companions != nullptr also its kCompanions smooth parts (EventIntegrator), the three parts of
  /// penetration_guard (gap, -g, g - face: the surface line, the arm-tip line, the far-end line).
  /// The other guards have none and leave companions alone.
  /// Inlined into guards(), which runs at every sample: the switch is cheap, the Separation guard's
  /// equations of motion are out of line (separation).
  [[gnu::always_inline]] inline double value(int i, const State& y, const Shared& sh,
                                             double* companions = nullptr) const {
    const GuardSpec& s = g[i];
    const EscapementGeometry& E = m->esc;
    const SurfaceContact& k = sh.c.contact;
    switch (s.kind) {
      case GuardKind::Arming: return (y[0] - m->phi0 - m->phi_cut);
      case GuardKind::MeshHandOver:
      case GuardKind::MeshPitch: {
        // Periodic guards, zero at every hand-over (arc = x_cell + k p_b) or pitch point (arc = k p_b).
        const MeshGeometry& mg = s.mesh == 1 ? m->mesh1 : m->mesh2;
        const double arc = s.mesh == 1 ? mesh1_arc(*m, y[0]) : mesh2_arc(*m, y[0]);
        const double x = s.kind == GuardKind::MeshHandOver ? arc - mg.x_cell : arc;
        return mesh_boundary_guard(x, mg.p_b);
      }
      case GuardKind::TrainStop: return y[1];
      case GuardKind::PalletStop: return y[3];
      case GuardKind::FaceEnd: return k.g / E.b;
      case GuardKind::FaceFar: return (k.g - E.face_length(br.surface)) / E.b;
      case GuardKind::Separation: return separation(y, sh);
      case GuardKind::SlideFlip: return (k.Bw + sh.c.dpsi * k.Cp) / E.b;
      case GuardKind::LeverFlip: return k.A / E.b;
      case GuardKind::Wedge: return k.D / E.b - kWedgeRatio;
      case GuardKind::Penetration: return penetration(s, sh, companions);
      case GuardKind::Refresh: return (y[0] - phi_ref) - kRefreshTurn;
    }
    return 1.0;
  }

  /// The Separation guard: P / (m_p omega^2 R_4). At a step end the step's last stage evaluated the
  /// full dynamics at this very state (DOPRI5 is first-same-as-last): its normal force is P itself.
  /// Elsewhere the bound (D10), sign-exact and cheap where the contact is clearly compressive.
  [[gnu::noinline]] double separation(const State& y, const Shared& sh) const {
    const double scale = 1.0 / (w * w * m->mass.mp * m->r_O4);
    if (last != nullptr && last->valid && last->y == y) {
      Branch b = br;
      freeze_mesh_branch(*m, b, y[0]);
      if (b == last->br) return last->d.Pn * scale;
    }
    return separation_force(*m, br, kin(y), w, sh.c) * scale;
  }

  /// All guards and companions at once (the integrator prefers this, so they share one Shared).
  void guards(const State& y, double, double* out, double* companions) const {
    Shared local;
    Shared& sh = memo != nullptr ? memo->sh : local;
    sh = shared(y);
    // The candidate teeth are half of the guards: their loop body is the penetration guard itself.
    for (int i = 0; i < n; ++i)
      out[i] = g[i].kind == GuardKind::Penetration ? penetration(g[i], sh, &companions[kCompanions * i])
                                                   : value(i, y, sh);
    if (memo != nullptr) {
      memo->valid = true;
      memo->mode = mode_id;
      memo->y = y;
      std::copy(out, out + n, memo->g.begin());
    }
  }

  /// One guard (used when the integrator locates a root); the shared part only for the guards that
  /// use it.
  double guard(int i, const State& y, double) const {
    switch (g[i].kind) {
      case GuardKind::Arming:
      case GuardKind::MeshHandOver:
      case GuardKind::MeshPitch:
      case GuardKind::TrainStop:
      case GuardKind::PalletStop:
      case GuardKind::Refresh: return value(i, y, Shared{});
      default: return value(i, y, shared(y));
    }
  }

  /// Part k of guard i (located when the guard may have dipped below zero between samples).
  double companion(int i, int k, const State& y, double) const {
    double c[kCompanions] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
                             std::numeric_limits<double>::infinity()};  // guards without parts
    value(i, y, shared(y), c);
    return c[k];
  }
};

/// Teeth whose tips lie in the sector [lo, hi] (rad, escapement frame) for tooth-0 angle phi, among
/// the N + 1 teeth from the one just before lo. The tip angle phi + j*pitch does not decrease with j
/// (also in floating point), so the teeth in the sector are consecutive and the first one past hi
/// ends the search.
template <class F>
void for_teeth_in(const EscapementGeometry& E, double phi, double lo, double hi, F&& f) {
  const int base = static_cast<int>(std::floor((lo - phi) / E.pitch));
  for (int j = base; j <= base + E.n_teeth; ++j) {
    const double a = phi + j * E.pitch;
    if (a > hi) break;
    if (a >= lo) f(j);
  }
}

/// Fills the guard table of s (reused: cleared here, not copied) for its branch s.br at y: the
/// guards every mode has, those of coupled or free motion, and the Penetration guard of every
/// candidate tooth, mapped in s.pen_index. s.m must be set.
void add_guards(ModeSystem& s, const State& y);

}  // namespace sadfor::hybrid
