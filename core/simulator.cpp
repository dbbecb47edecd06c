#include "core/simulator.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <vector>

#include "core/dynamics.h"
#include "core/impact.h"
#include "core/integrator.h"
#include "core/rebound.h"
#include "core/trig.h"
#include "core/units.h"

namespace sadfor {

const char* to_string(RunStatus s) {
  switch (s) {
    case RunStatus::Armed: return "armed";
    case RunStatus::Runaway: return "runaway";
    case RunStatus::Stalled: return "stalled";
    case RunStatus::ToothSkip: return "tooth_skip";
    case RunStatus::Jam: return "jam";
    case RunStatus::Penetration: return "penetration";
    case RunStatus::EventLimit: return "event_limit";
    case RunStatus::TimeLimit: return "time_limit";
  }
  return "unknown";
}

const char* to_string(Phase p) {
  switch (p) {
    case Phase::EntranceCoupled: return "entrance_coupled";
    case Phase::ExitCoupled: return "exit_coupled";
    case Phase::Free: return "free";
    case Phase::EntranceEndCoupled: return "entrance_end_coupled";
    case Phase::ExitEndCoupled: return "exit_end_coupled";
  }
  return "unknown";
}

namespace {

using units::deg;
using units::pi;

/// Scale of the friction-energy state: y[4] = E_friction / (omega^2 * kEnergyScale), dimensionless.
constexpr double kEnergyScale = 1e-8;  // J s^2

/// A coupled contact whose normal passes within kWedgeRatio*b of the pallet pivot (D -> 0, so
/// psi' = A/D grows without bound) cannot proceed: the tooth wedges the pallet (status jam).
constexpr double kWedgeRatio = 0.02;

/// What a guard watches (events are data: a guard, a crossing direction and, in the simulator,
/// the reset applied when it fires).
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

struct GuardSpec {
  GuardKind kind;
  Crossing crossing;
  int mesh = 0;
  Surface surface = Surface::Entrance;
  int tooth = 0;
  int tooth_mod = 0;  ///< tooth index modulo the number of teeth (index into the sine tables)
};

/// Right-hand side of one mode in dimensionless time tau = omega t (rates divided by omega).
/// T_start: where the bearing-friction fixed point starts (see evaluate_from; may be null).
/// The state derivative (per omega) from an evaluation of the dynamics at y.
void state_rate(const Branch& br, double w, const State& y, const Dynamics& d, State& dy) {
  const double inv_w2 = 1.0 / (w * w);
  dy[0] = y[1];
  dy[1] = d.phidd * inv_w2;
  dy[2] = br.coupled ? d.dpsi * y[1] : y[3];
  dy[3] = d.psidd * inv_w2;
  dy[4] = -d.friction_power * inv_w2 / (w * kEnergyScale);
}

Dynamics mode_rhs(const Model& m, const Branch& br, double w, const State& y, State& dy, const double* T_start = nullptr) {
  Dynamics d = evaluate_from(m, br, {y[0], y[1] * w, y[2], y[3] * w}, w, T_start);
  state_rate(br, w, y, d, dy);
  return d;
}

/// The right-hand side with the mesh branch held for one step (see EventIntegrator::frozen): the
/// hand-overs and pitch points are discontinuities at known wheel angles, stopped at by guards.
/// The last right-hand side a run's steps evaluated, with its inputs. DOPRI5's last stage of an
/// accepted step is its end point, which the observer is then called at: the observer reuses the
/// evaluation when the state and the branch are exactly those (so the forces are bit-identical)
/// instead of evaluating the same point again. One per run (HybridRun), never shared.
struct LastEvaluation {
  bool valid = false;
  State y{};
  Branch br;
  Dynamics d;
};

/// The simulator's last own evaluation of the dynamics at an event (the peak forces, a start
/// direction, the contact check after an impact), with everything it depended on: the state, the
/// branch with its mesh branch looked up at y, and the warm start of the fixed point. The restart's
/// first-same-as-last derivative is often that very evaluation (after a mesh hand-over the state and
/// the branch are unchanged; after an impact that keeps the contact, the check was made in the new
/// branch): equal inputs give the same bits, so it is taken from here. One per run, never shared.
struct EventEvaluation {
  bool valid = false;
  State y{};
  Branch br;
  bool warm = false;
  double T_start[4] = {};
  Dynamics d;
  /// Whether an evaluation at y in branch br (mesh branch frozen at y) started from T_start
  /// (null: the default start) would be this one.
  bool matches(const State& yy, const Branch& b, const double* Ts) const {
    if (!valid || !(yy == y) || !(b == br) || warm != (Ts != nullptr)) return false;
    return Ts == nullptr || std::equal(T_start, T_start + 4, Ts);
  }
};

struct FrozenRhs {
  const Model* m;
  Branch br;
  double w;
  LastEvaluation* last = nullptr;  ///< where each evaluation is recorded (may be null)
  const EventEvaluation* event = nullptr;  ///< the simulator's last evaluation at an event (may be null)
  /// The bearing-friction fixed point starts from the run's previous evaluation (its torques are
  /// those of a nearby state: the previous stage or step), a warm start kept per run, in the memo.
  void rhs(const State& y, State& dy, double) const {
    if (last == nullptr) {
      mode_rhs(*m, br, w, y, dy);
      return;
    }
    const double* Ts = last->valid ? last->d.T : nullptr;
    if (event != nullptr && event->matches(y, br, Ts)) {
      last->d = event->d;
      state_rate(br, w, y, last->d, dy);
    } else {
      evaluate_from(*m, br, {y[0], y[1] * w, y[2], y[3] * w}, w, Ts, last->d);  // Ts may point into last->d
      state_rate(br, w, y, last->d, dy);
    }
    last->valid = true;
    last->y = y;
    last->br = br;
  }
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

/// One smooth mode of the hybrid system, as seen by the integrator. All members are const; the only
/// thing its use writes is the run's LastEvaluation memo, through `last`, from each step's
/// right-hand side.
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
  /// Where guards() records its values (may be null), and this mode's number (HybridRun counts them).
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

  Kinematics kin(const State& y) const { return {y[0], y[1] * w, y[2], y[3] * w}; }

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
      case GuardKind::Refresh: return (y[0] - phi_ref) - 25.0 * deg;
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

/// With RK4 a rebound flight must span this many fixed steps to be resolved (its guards are checked
/// at step ends only); a shorter one ends the rebound sequence like a flight below rest_gap.
constexpr double kRk4FlightSteps = 4.0;

/// A tooth for messages. The run tracks tooth j as a signed count of pitches from the tooth
/// engaged at t = 0 (docs/model.md 2.5); a user needs the physical tooth and its place in the run:
/// "tooth 17 of 22 (the 6th to reach the pallet)", or, for a tooth already past the entrance at
/// the start, "tooth 18 of 22 (4 ahead of the starting tooth)". Wheel teeth are numbered 0..N-1
/// from the starting tooth against the sense of rotation, the order in which they arrive.
std::string tooth_name(int j, int n) {
  const int physical = ((-j % n) + n) % n;
  std::ostringstream os;
  os << "tooth " << physical << " of " << n << " (";
  if (j <= 0) {
    const long k = 1L - j;  // 1 for the starting tooth
    const char* suffix = (k % 100 >= 11 && k % 100 <= 13) ? "th" : k % 10 == 1 ? "st" : k % 10 == 2 ? "nd" : k % 10 == 3 ? "rd" : "th";
    os << "the " << k << suffix << " to reach the pallet)";
  } else {
    os << j << " ahead of the starting tooth)";
  }
  return os.str();
}

/// Post-impact rates within round-off of zero (a sticking plastic impact stops both bodies) are
/// exactly zero, so that the direction of the next motion is decided by the forces, not by noise.
double snap_zero(double rate_per_omega) { return std::abs(rate_per_omega) < 1e-12 ? 0.0 : rate_per_omega; }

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

class HybridRun {
 public:
  HybridRun(const SimulationInput& in, const RunOptions& opt)
      : in_(in), opt_(opt), m_(make_model(in)), w_(in.launch.spin_rpm * units::rpm),
        integ_(settings(in.model, opt.rk4_events)) {
    for (int j = 0; j < m_.esc.n_teeth; ++j) {
      tooth_cos_.push_back(std::cos(j * m_.esc.pitch));
      tooth_sin_.push_back(std::sin(j * m_.esc.pitch));
    }
  }

  SimulationResult run();

 private:
  static IntegratorSettings settings(const ModelOptions& mo, Rk4EventLocation rk4_events) {
    IntegratorSettings s;
    switch (rk4_events) {
      case Rk4EventLocation::RootFind: s.rk4_events = IntegratorSettings::Rk4Events::RootFind; break;
      case Rk4EventLocation::Linear: s.rk4_events = IntegratorSettings::Rk4Events::Linear; break;
      case Rk4EventLocation::StepEnd: s.rk4_events = IntegratorSettings::Rk4Events::StepEnd; break;
    }
    s.method = mo.integrator == "rk4" ? IntegratorSettings::Method::RK4 : IntegratorSettings::Method::DormandPrince;
    s.rel_tol = mo.rel_tol;
    s.abs_tol = mo.abs_tol;
    s.rk4_step = mo.rk4_step;
    s.max_step = 0.25;
    s.initial_step = 1e-3;
    // At most two interior samples per step (ModeSystem::guard_samples: one where the half step
    // already keeps the travel between samples below a quarter face, see step_bound).
    s.samples_per_step = 2;
    return s;
  }

  /// Fills s (this run's mode object, reused: its guard table is not cleared or copied) with the
  /// mode of br_ at y.
  void make_system(const State& y, ModeSystem& s);
  Kinematics kin(const State& y) const { return {y[0], y[1] * w_, y[2], y[3] * w_}; }
  /// The dynamics at y, the bearing friction warm-started from the run's last evaluation.
  /// Recorded in event_eval_ (the next restart's first derivative may be this evaluation).
  Dynamics eval(const Branch& br, const State& y) const {
    const double* Ts = last_.valid ? last_.d.T : nullptr;
    EventEvaluation& e = event_eval_;
    evaluate_from(m_, br, kin(y), w_, Ts, e.d);
    e.y = y;
    e.br = br;
    freeze_mesh_branch(m_, e.br, y[0]);  // what evaluate looked up, as FrozenRhs holds it
    // A branch frozen elsewhere was evaluated with its own mesh branch: recorded only if that is y's.
    e.valid = !br.mesh_frozen || e.br == br;
    e.warm = Ts != nullptr;
    if (Ts != nullptr) std::copy(Ts, Ts + 4, e.T_start);
    return e.d;
  }
  /// Direction the train takes from rest (phidot = 0): +1, -1, or 0 when friction holds it.
  int start_direction(Branch br, const State& y) const;
  int pallet_start_direction(Branch br, const State& y) const;
  void observe(double tau, const State& y);
  /// Deepest tip inside a pallet solid at y (m), with the tooth and arm (contact invariant, 9.6).
  double deepest_penetration(const State& y, int& tooth, Surface& arm) const;
  /// The gap rate (per omega b) and gap acceleration (per omega^2 b) of tooth `tooth` against
  /// surface s in free motion at y (after an impact: the rebound flight's start, (E6)).
  void free_gap_motion(Surface s, int tooth, const State& y, double& rate, double& accel) const;
  void finish(SimulationResult& r, RunStatus st, const std::string& msg, double tau, const State& y);
  void enter_coupled(Surface s, int tooth, State& y);
  void enter_free(State& y);
  bool handle_impact(Surface s, int tooth, State& y, double tau, std::string& why);

  const SimulationInput& in_;
  RunOptions opt_;
  Model m_;
  /// Written by the steps' right-hand sides, read by observe (mutable: make_system, const, hands
  /// its address to the mode).
  mutable LastEvaluation last_;
  /// The last evaluation by eval (mutable: eval is const), offered to the restarts' FrozenRhs.
  mutable EventEvaluation event_eval_;
  /// The mode object deepest_penetration evaluates the tip geometry with (no guards; only its
  /// branch and tables are set): kept so that its guard table is not built at every sample.
  mutable ModeSystem probe_{};
  /// The integrator's last full guard evaluation (see GuardMemo), and the mode it is read for.
  mutable GuardMemo guard_memo_;
  const ModeSystem* current_ = nullptr;
  long modes_ = 0;  ///< modes built so far (ModeSystem::mode_id)
  std::vector<double> tooth_cos_, tooth_sin_;
  double w_;
  EventIntegrator integ_;
  Branch br_;
  SimulationResult res_;
  double impact_loss_ = 0;
  int rebounds_ = 0;
  /// Set by a rebound the integrator must see (0: none): the time from the impact to its flight's
  /// apex, where the first step after it ends so that the struck contact's guard is armed there.
  double rebound_apex_tau_ = 0;
  /// Contact invariant (9.6): tolerance (m) and the first sample that exceeded it.
  double pen_tol_ = 0;
  bool violated_ = false;
  double violation_tau_ = 0, violation_depth_ = 0;
  int violation_tooth_ = 0;
  Surface violation_arm_ = Surface::Entrance;
  // Tooth-skip detection: every tooth must touch both working faces, the entrance face and then the
  // exit face, before its tip leaves the pallet (passes the exit crossing of the tip circle and the
  // arm-tip circle); a tooth that passes either arm untouched was not regulated by it. Teeth leave
  // in decreasing index order; touched_[arm] is a ring of flags indexed by tooth mod 64.
  Surface last_surface_ = Surface::Entrance;
  int last_tooth_ = 0;
  int next_to_leave_ = 0;
  std::array<std::array<bool, 64>, 2> touched_{};
  double exit_crossing_ = 0;
  double psi0_ = 0;
  // First step after an impact or a train stop. The step proposal carried over from the segment
  // before (often max_step after a free flight, or a coupled phase's long step before the recoil
  // reverses) suits the new segment badly and is rejected once or twice; the segment after the
  // previous event of the same class is a far better guess, the escapement repeats its cycle.
  // Classes: impacts surface + 4*(rebound), 0..7; train stops 8 + surface while coupled, 12 free.
  // 0 = none yet.
  std::array<double, 13> restart_step_{};
  int restart_class_ = -1;  ///< class of the current segment, -1 if it is not one of these
  static int ring(int j) { return ((j % 64) + 64) % 64; }
  /// Advances next_to_leave_ past every tooth whose tip has left; false (with the tooth and the
  /// working face it passed untouched) on a skip.
  bool check_passage(double phi, double tau, int& skipped, Surface& untouched);
};

void HybridRun::make_system(const State& y, ModeSystem& s) {
  s.m = &m_;
  s.br = br_;
  s.w = w_;
  s.phi_ref = y[0];
  s.n = 0;
  s.tooth_cos = tooth_cos_.data();
  s.tooth_sin = tooth_sin_.data();
  s.last = &last_;
  s.event = &event_eval_;
  s.memo = &guard_memo_;
  s.mode_id = ++modes_;
  for (auto& row : s.pen_index) row.fill(-1);
  bool first_tooth[2] = {true, true};
  // Adds the Penetration guard of tooth j against arm surf (unless skip) and maps it.
  auto add_tooth = [&](Surface surf, int j, bool skip) {
    const int si = static_cast<int>(surf);
    if (first_tooth[si]) {
      s.pen_lo[si] = j;
      first_tooth[si] = false;
    }
    if (skip) return;
    const int before = s.n;
    s.add(GuardKind::Penetration, Crossing::Falling, 0, surf, j);
    const int off = j - s.pen_lo[si];
    if (s.n > before && off >= 0 && off < kSectorSlots) s.pen_index[si][off] = static_cast<signed char>(before);
  };
  const EscapementGeometry& E = m_.esc;
  s.add(GuardKind::Arming, Crossing::Rising);
  for (int mesh = 1; mesh <= 2; ++mesh) {
    s.add(GuardKind::MeshHandOver, Crossing::Either, mesh);
    s.add(GuardKind::MeshPitch, Crossing::Either, mesh);
  }
  s.add(GuardKind::TrainStop, br_.dir_train > 0 ? Crossing::Falling : Crossing::Rising);
  // Candidate teeth for contact: every tooth whose tip is in a sector around a working face.
  if (br_.coupled) {
    s.add(GuardKind::FaceEnd, Crossing::Falling);
    if (!is_end_face(br_.surface)) s.add(GuardKind::FaceFar, Crossing::Rising);
    s.add(GuardKind::Separation, Crossing::Falling);
    s.add(GuardKind::SlideFlip, Crossing::Either);
    s.add(GuardKind::LeverFlip, Crossing::Either);
    s.add(GuardKind::Wedge, Crossing::Falling);
    // Interference: any other tooth entering either face while this contact holds is a jam.
    for (Surface surf : {Surface::Entrance, Surface::Exit}) {
      double lo = 0, hi = 0;
      candidate_sector(surf, lo, hi);
      for_teeth_in(E, y[0], lo, hi, [&](int j) { add_tooth(surf, j, surf == arm_of(br_.surface) && j == br_.tooth); });
    }
  } else {
    if (br_.dir_pallet != 0) s.add(GuardKind::PalletStop, br_.dir_pallet > 0 ? Crossing::Falling : Crossing::Rising);
    for (Surface surf : {Surface::Entrance, Surface::Exit}) {
      double lo = 0, hi = 0;
      candidate_sector(surf, lo, hi);
      for_teeth_in(E, y[0], lo, hi, [&](int j) { add_tooth(surf, j, false); });
    }
    s.add(GuardKind::Refresh, Crossing::Rising);
  }
}

int HybridRun::start_direction(Branch br, const State& y) const {
  br.dir_train = 1;
  if (eval(br, y).phidd > 0) return 1;
  br.dir_train = -1;
  if (eval(br, y).phidd < 0) return -1;
  return 0;
}

int HybridRun::pallet_start_direction(Branch br, const State& y) const {
  br.dir_pallet = 1;
  if (eval(br, y).psidd > 0) return 1;
  br.dir_pallet = -1;
  if (eval(br, y).psidd < 0) return -1;
  return 0;
}

bool HybridRun::check_passage(double phi, double tau, int& skipped, Surface& untouched) {
  const EscapementGeometry& E = m_.esc;
  while (phi + next_to_leave_ * E.pitch > exit_crossing_) {
    const int r = ring(next_to_leave_);
    if (!touched_[0][r] || !touched_[1][r]) {
      untouched = touched_[0][r] ? Surface::Exit : Surface::Entrance;
      if (res_.tooth_skips == 0) {
        res_.first_skip_time_s = tau / w_;
        res_.first_skip_cycle = res_.cycles;
      }
      ++res_.tooth_skips;
      if (in_.model.stop_on_tooth_skip) {
        skipped = next_to_leave_;
        return false;
      }
    }
    touched_[0][r] = touched_[1][r] = false;
    --next_to_leave_;
    ++res_.cycles;
  }
  return true;
}

void HybridRun::observe(double tau, const State& y) {
  // evaluate() would look the mesh branch up at y the same way, so with an equal branch and state
  // the recorded step-end evaluation is the very result it would return.
  Branch br = br_;
  freeze_mesh_branch(m_, br, y[0]);
  const Dynamics d = last_.valid && last_.y == y && last_.br == br ? last_.d : eval(br, y);
  res_.max_F12_N = std::max(res_.max_F12_N, d.F12);
  res_.max_F23_N = std::max(res_.max_F23_N, d.F23);
  res_.max_Pn_N = std::max(res_.max_Pn_N, d.Pn);
  int tooth = 0;
  Surface arm = Surface::Entrance;
  const double depth = deepest_penetration(y, tooth, arm);
  res_.max_penetration_mm = std::max(res_.max_penetration_mm, depth * 1e3);
  if (depth > pen_tol_ && !violated_) {
    violated_ = true;
    violation_tau_ = tau;
    violation_depth_ = depth;
    violation_tooth_ = tooth;
    violation_arm_ = arm;
  }
  if (opt_.record_history) {
    Phase ph = Phase::Free;
    if (br_.coupled) {
      switch (br_.surface) {
        case Surface::Entrance: ph = Phase::EntranceCoupled; break;
        case Surface::Exit: ph = Phase::ExitCoupled; break;
        case Surface::EntranceEnd: ph = Phase::EntranceEndCoupled; break;
        case Surface::ExitEnd: ph = Phase::ExitEndCoupled; break;
      }
    }
    const double psi = br_.coupled ? solve_constraint(m_.esc, br_.surface, y[0] + br_.tooth * m_.esc.pitch).psi : y[2];
    const double psid = br_.coupled ? d.dpsi * y[1] * w_ : y[3] * w_;
    res_.history.push_back(HistoryRow{tau / w_, y[0], y[1] * w_, psi, psid, y[0] - m_.phi0, d.F12, d.F23, d.Pn, ph,
                                      br_.coupled ? br_.tooth : -1, depth * 1e3});
  }
}

double HybridRun::deepest_penetration(const State& y, int& tooth, Surface& arm) const {
  // Every tooth in the candidate sectors against both arms' solids, at the state itself: the same
  // shared directions and tooth tables the guards use (cheap: angle addition, no trigonometry per
  // tooth), evaluated at every sample, whatever guards the integrator watches and however they are
  // armed. The engaged tooth of a coupled phase sits on its face (depth 0 to round-off).
  // tests/penetration_checker.h recomputes the same depths independently from a history.
  // Where the integrator's last full guard evaluation was at y in the current mode, a tooth that is
  // one of its Penetration guards takes that value (GuardMemo); the others are evaluated here.
  ModeSystem& sys = probe_;
  sys.m = &m_;
  sys.br = br_;
  sys.w = w_;
  sys.tooth_cos = tooth_cos_.data();
  sys.tooth_sin = tooth_sin_.data();
  const bool memo = current_ != nullptr && guard_memo_.valid && guard_memo_.mode == current_->mode_id &&
                    guard_memo_.y == y;
  ModeSystem::Shared local;
  const ModeSystem::Shared* sh = memo ? &guard_memo_.sh : nullptr;
  const EscapementGeometry& E = m_.esc;
  const int N = E.n_teeth;
  double deepest = 0;
  for (Surface s : {Surface::Entrance, Surface::Exit}) {
    double lo = 0, hi = 0;
    candidate_sector(s, lo, hi);
    for_teeth_in(E, y[0], lo, hi, [&](int j) {
      const int gi = memo ? current_->penetration_guard_index(s, j) : -1;
      double pen = 0;
      if (gi >= 0) {
        pen = guard_memo_.g[gi];
      } else {
        if (sh == nullptr) {
          local = sys.shared(y);
          sh = &local;
        }
        const GuardSpec spec{GuardKind::Penetration, Crossing::Falling, 0, s, j, ((j % N) + N) % N};
        pen = sys.penetration(spec, *sh, nullptr);
      }
      const double dj = -pen * E.b;  // eq. 9.6: -max(gap, -g, g - l)
      if (dj > deepest) {
        deepest = dj;
        tooth = j;
        arm = s;
      }
    });
  }
  return deepest;
}

void HybridRun::free_gap_motion(Surface s, int tooth, const State& y, double& rate, double& accel) const {
  Branch fb = br_;
  fb.coupled = false;
  fb.dir_train = y[1] > 0 ? 1 : (y[1] < 0 ? -1 : br_.dir_train);
  fb.dir_pallet = y[3] > 0 ? 1 : (y[3] < 0 ? -1 : 0);
  const Dynamics d = eval(fb, y);
  const SurfaceContact sc = surface_contact(m_.esc, s, y[0] + tooth * m_.esc.pitch, y[2]);
  const double kap = EscapementGeometry::kappa(s), phid = y[1] * w_, psid = y[3] * w_;
  rate = kap * (sc.A * phid - sc.D * psid) / (w_ * m_.esc.b);  // (E1)
  accel = gap_acceleration(m_.esc, s, sc, phid, psid, d.phidd, d.psidd) / (w_ * w_ * m_.esc.b);  // (E6)
}

void HybridRun::enter_coupled(Surface s, int tooth, State& y) {
  br_.coupled = true;
  br_.surface = s;
  br_.tooth = tooth;
  const Constraint c = solve_constraint(m_.esc, s, y[0] + tooth * m_.esc.pitch);
  y[2] = c.psi;
  y[3] = c.dpsi * y[1];
  const double sr = c.contact.Bw + c.dpsi * c.contact.Cp;
  br_.slide = sr >= 0 ? 1 : -1;
  br_.lever = c.contact.A >= 0 ? 1 : -1;
}

void HybridRun::enter_free(State& y) {
  if (br_.coupled) {
    const Constraint c = solve_constraint(m_.esc, br_.surface, y[0] + br_.tooth * m_.esc.pitch);
    y[2] = c.psi;
    y[3] = c.dpsi * y[1];
  }
  br_.coupled = false;
  br_.dir_pallet = y[3] > 0 ? 1 : (y[3] < 0 ? -1 : pallet_start_direction(br_, y));
}

bool HybridRun::handle_impact(Surface s, int tooth, State& y, double tau, std::string& why) {
  const EscapementGeometry& E = m_.esc;
  const double phi_tip = y[0] + tooth * E.pitch;
  const SurfaceContact sc = surface_contact(E, s, phi_tip, y[2]);
  ImpactInput ii;
  ii.J = m_.J_train;
  ii.Ip = m_.mass.Ip;
  ii.A = sc.A;
  ii.D = sc.D;
  ii.Bw = sc.Bw;
  ii.Cp = sc.Cp;
  ii.kappa = EscapementGeometry::kappa(s);
  ii.phidot = y[1] * w_;
  ii.psidot = y[3] * w_;
  ii.mu1 = in_.model.mu1;
  // Newton's law rebounds unless the impact is plastic (e_r = 0 or the rebound limit) or the rebound
  // ends its sequence (below); the paper's law keeps the contact whatever e_r is (coupled motion
  // follows at once).
  const bool paper_law = in_.model.impact_law == "paper";
  bool newton_plastic = in_.model.restitution == 0.0 || rebounds_ >= in_.model.max_rebounds;
  ii.e = paper_law ? in_.model.restitution : (newton_plastic ? 0.0 : in_.model.restitution);
  ImpactOutput io = paper_law ? resolve_impact_paper(ii) : resolve_impact(ii);
  rebound_apex_tau_ = 0;
  if (!paper_law && !newton_plastic) {
    // Rebound sequences (docs/model.md 7): the flight after this rebound, from the gap rate and the
    // free-motion gap acceleration just after it. A flight that rises less than rest_gap above the
    // face starts a Zeno sequence that accumulates within the event resolution (and, with RK4, a
    // flight shorter than a few steps cannot be resolved by its step-end checks): the sequence is
    // over, and its limit is the plastic impact, so the contact continues coupled.
    State yr = y;
    yr[1] = io.phidot / w_;
    yr[3] = io.psidot / w_;
    double rate = 0, accel = 0;
    free_gap_motion(s, tooth, yr, rate, accel);
    const ReboundFlight f = predict_rebound_flight(rate, accel, ii.e);
    const bool rk4 = in_.model.integrator == "rk4";
    const bool unresolved = !(rate > 0) ||
                            (f.returns && (f.apex * E.b < in_.model.rest_gap_nm * 1e-9 ||
                                           (rk4 && f.flight < kRk4FlightSteps * in_.model.rk4_step)));
    if (unresolved) {
      newton_plastic = true;
      ii.e = 0.0;
      io = resolve_impact(ii);
    } else if (f.returns) {
      rebound_apex_tau_ = f.apex_time;
    }
  }
  const bool keeps_contact = paper_law || newton_plastic;
  ++res_.impacts;
  y[1] = snap_zero(io.phidot / w_);
  y[3] = snap_zero(io.psidot / w_);
  // Only a working face regulates the tooth; a strike on an arm's end does not (9.3).
  if (is_end_face(s))
    ++res_.end_face_impacts;
  else
    touched_[static_cast<int>(s)][ring(tooth)] = true;
  double lost = io.energy_lost;
  if (keeps_contact) {
    rebounds_ = 0;
    // Coupled motion continues from the wheel rate (eq. (16)); the pallet rate becomes psi' phidot.
    // For the paper's law with e_r > 0 that differs from eq. (17)'s pallet rate: the kinetic energy
    // this removes (or adds) is booked with the impact, eq. (P2).
    const double psid_impact = y[3] * w_;
    enter_coupled(s, tooth, y);
    const double psid_coupled = y[3] * w_;
    lost += 0.5 * m_.mass.Ip * (psid_impact * psid_impact - psid_coupled * psid_coupled);
  }
  impact_loss_ += lost;
  if (opt_.record_history) {
    // Normal velocities of the contact points along the surface normal n = (-sin theta, cos theta),
    // VS = A phidot, VP = D psidot (eq. (I6)); the paper's sign statements hold in this convention.
    // "After" is the impact law's result (for the paper's law eq. (16)-(17), before the pallet rate
    // is set to psi' phidot); the loss is the whole kinetic energy the event removes, (P2) included.
    res_.impact_log.push_back(ImpactRecord{tau / w_, to_string(s), tooth, sc.A * ii.phidot, sc.D * ii.psidot,
                                           sc.A * io.phidot, sc.D * io.psidot, lost});
  }
  if (keeps_contact) {
    const int d = y[1] > 0 ? 1 : (y[1] < 0 ? -1 : start_direction(br_, y));
    if (d == 0) {
      why = "the drive cannot overcome friction after the impact";
      return false;
    }
    br_.dir_train = d;
    if (eval(br_, y).Pn < 0) enter_free(y);  // contact would be tensile: the bodies separate at once
  } else {
    ++rebounds_;
    br_.coupled = false;
    br_.dir_pallet = y[3] > 0 ? 1 : (y[3] < 0 ? -1 : pallet_start_direction(br_, y));
    const int d = y[1] > 0 ? 1 : (y[1] < 0 ? -1 : start_direction(br_, y));
    br_.dir_train = d == 0 ? 1 : d;
  }
  return true;
}

void HybridRun::finish(SimulationResult& r, RunStatus st, const std::string& msg, double tau, const State& y) {
  r.status = st;
  r.message = msg;
  r.penetration_tol_mm = pen_tol_ * 1e3;
  if (st == RunStatus::Armed && r.tooth_skips > 0) {
    // The arming angle was reached, but not under the escapement's regulation: early arming.
    std::ostringstream os;
    os << "the escapement ran away: armed after " << r.tooth_skips << " tooth skip" << (r.tooth_skips > 1 ? "s" : "")
       << ", the first after " << r.first_skip_cycle << " regular cycle" << (r.first_skip_cycle == 1 ? "" : "s")
       << " at t = " << r.first_skip_time_s << " s";
    r.status = RunStatus::Runaway;
    r.message = os.str();
  }
  r.arming_time_s = tau / w_;
  r.revolutions_to_arm = tau / (2.0 * pi);
  r.safety_distance_m = in_.launch.muzzle_velocity_mps * r.arming_time_s;
  r.safety_distance_calibers = in_.launch.caliber_mm > 0 ? r.safety_distance_m / (in_.launch.caliber_mm * 1e-3) : 0.0;
  r.final_phi_cum_deg = (y[0] - m_.phi0) / deg;
  Kinematics k = kin(y);
  if (br_.coupled) {
    const Constraint c = solve_constraint(m_.esc, br_.surface, y[0] + br_.tooth * m_.esc.pitch);
    k.psi = c.psi;
    k.psidot = c.dpsi * k.phidot;
  }
  EnergyLedger& e = r.energy;
  e.drive_work_J = drive_work(m_, y[0], k.psi, psi0_, w_);
  e.kinetic_J = kinetic_energy(m_, k);
  e.friction_loss_J = y[4] * w_ * w_ * kEnergyScale;
  e.impact_loss_J = impact_loss_;
  const double scale = std::max(std::abs(e.drive_work_J), 1e-300);
  e.balance_rel_error = (e.drive_work_J - e.kinetic_J - e.friction_loss_J - e.impact_loss_J) / scale;
}

SimulationResult HybridRun::run() {
  const EscapementGeometry& E = m_.esc;
  State y{};
  y[0] = m_.phi0;
  br_ = Branch{};
  enter_coupled(Surface::Entrance, 0, y);
  psi0_ = y[2];
  // Exit crossing of the tip circle (radius b about O_S) with the arm-tip circle (radius c about O_P).
  // The tip circle meets the arm-tip circle at pi -+ acos((a^2 + b^2 - c^2) / (2ab)) (the point of
  // the wheel nearest the pallet is phi = pi); the exit crossing is the later one.
  exit_crossing_ = pi + tip_crossing_half_angle(E);
  next_to_leave_ = static_cast<int>(std::floor((exit_crossing_ - y[0]) / E.pitch));
  // The teeth inside the pallet at t = 0 are exempt: the run starts in the middle of their passage.
  for (int j = next_to_leave_; j >= 0; --j) touched_[0][ring(j)] = touched_[1][ring(j)] = true;
  double tau = 0;
  const int d0 = start_direction(br_, y);
  if (d0 <= 0) {
    finish(res_, RunStatus::Stalled, "the centrifugal drive cannot overcome static friction at the start", tau, y);
    return res_;
  }
  br_.dir_train = d0;
  // Contact invariant (9.6): legitimate depths are those of located events (the event time is on
  // the post-crossing side of a 1e-13 bracket, so about 1e-13 b); anything beyond 100 times the
  // integrator's tolerances (within [1e-9, 1e-6] b) is a contact the event detection lost.
  pen_tol_ = E.b * std::clamp(100.0 * (in_.model.rel_tol + in_.model.abs_tol), 1e-9, 1e-6);
  // The bench's weaker RK4 baselines see a crossing only at the step end after it (RunOptions).
  if (in_.model.integrator == "rk4" && opt_.rk4_events != Rk4EventLocation::RootFind)
    pen_tol_ = std::max(pen_tol_, 10.0 * in_.model.rk4_step * E.b);
  const double tau_end = in_.model.max_revolutions * 2.0 * pi;
  auto obs = [this](double t, const State& s) { observe(t, s); };
  auto done = [this]() {
    res_.steps = static_cast<int>(integ_.stats().steps);
    res_.rejected_steps = static_cast<int>(integ_.stats().rejected);
    res_.rhs_evals = integ_.stats().rhs_evals;
    return res_;
  };

  ModeSystem sys{};
  make_system(y, sys);
  current_ = &sys;
  integ_.restart(sys, tau, y);
  for (;;) {
    EventHit hit;
    try {
      hit = integ_.advance(sys, tau_end, obs);
    } catch (const std::runtime_error& e) {
      // The integrator gives up only where the motion cannot be continued (step-size underflow at
      // a singular configuration): a jam, reported with where it happened, never a crash.
      std::ostringstream os;
      os << "the motion cannot be continued in " << (br_.coupled ? to_string(br_.surface) : "free")
         << (br_.coupled ? "-coupled" : "") << " motion at phi = " << integ_.y()[0] / deg << " deg ("
         << e.what() << ")";
      finish(res_, RunStatus::Jam, os.str(), integ_.t(), integ_.y());
      return done();
    }
    tau = hit.t;
    y = hit.y;
    if (violated_) {
      std::ostringstream os;
      os << "contact invariant violated: " << tooth_name(violation_tooth_, E.n_teeth) << " was " << violation_depth_ * 1e6
         << " um inside the " << to_string(violation_arm_) << " arm at t = " << violation_tau_ / w_
         << " s (tolerance " << pen_tol_ * 1e6 << " um)";
      finish(res_, RunStatus::Penetration, os.str(), violation_tau_, y);
      return done();
    }
    if (!hit.found) {
      finish(res_, RunStatus::TimeLimit, "time limit reached before arming", tau, y);
      return done();
    }
    if (++res_.events > in_.model.max_events) {
      finish(res_, RunStatus::EventLimit, "event limit reached before arming", tau, y);
      return done();
    }
    const GuardSpec gs = sys.g[hit.guard];
    if (restart_class_ >= 0) {
      restart_step_[restart_class_] = integ_.first_step_proposal();
      restart_class_ = -1;
    }
    double first_step = 0;  // keep the integrator's proposal
    std::string why;
    int skipped = 0;
    Surface untouched = Surface::Entrance;
    if (!check_passage(y[0], tau, skipped, untouched)) {
      std::ostringstream os;
      os << tooth_name(skipped, E.n_teeth) << " left the pallet without touching the " << describe(untouched);
      finish(res_, RunStatus::ToothSkip, os.str(), tau, y);
      return done();
    }
    switch (gs.kind) {
      case GuardKind::Arming:
        finish(res_, RunStatus::Armed, "armed", tau, y);
        return done();
      case GuardKind::MeshHandOver:
      case GuardKind::MeshPitch:
        break;  // the branch follows from the arc (dynamics.cpp); the stop only splits the step
      case GuardKind::TrainStop: {
        y[1] = 0;
        if (br_.coupled) y[3] = 0;
        const int d = start_direction(br_, y);
        if (d == 0) {
          finish(res_, RunStatus::Stalled, "the train came to rest and friction holds it", tau, y);
          return done();
        }
        br_.dir_train = d;
        restart_class_ = br_.coupled ? 8 + static_cast<int>(br_.surface) : 12;
        first_step = restart_step_[restart_class_];
        break;
      }
      case GuardKind::PalletStop:
        y[3] = 0;
        br_.dir_pallet = pallet_start_direction(br_, y);
        break;
      case GuardKind::FaceEnd:
        enter_free(y);
        break;
      case GuardKind::FaceFar: {
        std::ostringstream os;
        os << tooth_name(br_.tooth, E.n_teeth) << " slid along the " << describe(br_.surface)
           << " into the pallet body at its far end (a lock)";
        finish(res_, RunStatus::Jam, os.str(), tau, y);
        return done();
      }
      case GuardKind::Separation:
        enter_free(y);
        break;
      case GuardKind::SlideFlip:
        br_.slide = -br_.slide;
        break;
      case GuardKind::LeverFlip:
        br_.lever = -br_.lever;
        break;
      case GuardKind::Wedge: {
        std::ostringstream os;
        os << tooth_name(br_.tooth, E.n_teeth) << " wedges against the " << describe(br_.surface)
           << " (the contact normal passes through the pallet pivot: a lock)";
        finish(res_, RunStatus::Jam, os.str(), tau, y);
        return done();
      }
      case GuardKind::Penetration: {
        // Which line the tip crossed: the part whose crossing revealed the event, else the active
        // part at the event (0 the face: impact; 1 the arm-tip line, 2 the far-end line: jam).
        int comp = hit.companion;
        if (comp < 0) {
          const double psi = br_.coupled ? solve_constraint(E, br_.surface, y[0] + br_.tooth * E.pitch).psi : y[2];
          penetration_guard(E, gs.surface, y[0] + gs.tooth * E.pitch, psi, &comp);
        }
        if (br_.coupled) {
          std::ostringstream os;
          // A second contact while one is held. On a working face the pallet is then caught
          // between two teeth, a lock; on an arm's end face it is a double contact that the model,
          // which resolves one contact at a time, does not follow: the run stops there as a jam.
          os << tooth_name(gs.tooth, E.n_teeth) << " struck the ";
          if (comp == 1)
            os << describe(end_of(gs.surface));
          else if (comp == 2)
            os << "pallet body beyond the far end of the " << describe(gs.surface);
          else
            os << describe(gs.surface);
          os << " while " << tooth_name(br_.tooth, E.n_teeth) << " is engaged on the " << describe(br_.surface)
             << (comp == 1 ? " (two teeth in contact at once, not resolved by the model: stopped as a jam)"
                           : " (two teeth interfere: a lock)");
          finish(res_, RunStatus::Jam, os.str(), tau, y);
          return done();
        }
        if (comp == 2) {
          std::ostringstream os;
          os << tooth_name(gs.tooth, E.n_teeth) << " struck the pallet body beyond the far end of the " << describe(gs.surface)
             << " (a lock)";
          finish(res_, RunStatus::Jam, os.str(), tau, y);
          return done();
        }
        // Through the working face (part 0) an impact on it; through the arm-tip line (part 1) an
        // impact on the arm's end face, a corner contact with the end face's own normal (2.6).
        const Surface struck = comp == 1 ? end_of(gs.surface) : gs.surface;
        if (!(struck == last_surface_ && gs.tooth == last_tooth_)) rebounds_ = 0;
        last_surface_ = struck;
        last_tooth_ = gs.tooth;
        if (!handle_impact(struck, gs.tooth, y, tau, why)) {
          finish(res_, RunStatus::Stalled, why, tau, y);
          return done();
        }
        restart_class_ = static_cast<int>(struck) + (br_.coupled ? 0 : 4);
        first_step = restart_step_[restart_class_];
        // A rebound's first step ends no later than its flight's apex, where the struck contact's
        // guard is clearly positive and armed, however slow the rebound (7, rebound sequences).
        if (rebound_apex_tau_ > 0 && (first_step == 0 || first_step > rebound_apex_tau_)) first_step = rebound_apex_tau_;
        break;
      }
      case GuardKind::Refresh:
        break;
    }
    make_system(y, sys);
    integ_.restart(sys, tau, y, first_step);
  }
}

}  // namespace

SimulationResult simulate(const SimulationInput& in, const RunOptions& opt) {
  HybridRun run(in, opt);
  return run.run();
}

}  // namespace sadfor
