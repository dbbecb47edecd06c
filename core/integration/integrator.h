// Event-locating ODE integrator for the hybrid (piecewise smooth) escapement model.
//
// The simulator integrates one smooth mode at a time, dy/dt = f(y, t), until the earliest zero
// crossing of one of the mode's guard functions g_i(y, t) in its declared direction; it then applies
// the jump (impact, contact change) and restarts the integrator from the post-jump state.
//
// Two methods:
//  * DormandPrince: adaptive DOPRI5(4) (Dormand & Prince 1980) with its 4th-order continuous
//    extension (Hairer, Norsett & Wanner, Solving ODEs I, sec. II.6).  The Butcher tableau, the
//    embedded error estimate and the continuous extension are Boost.Odeint's (runge_kutta_dopri5,
//    interpolated with its calc_state).  The step-size controller is the one of Hairer's DOPRI5 code
//    (with Lund's stabilisation, ibid. sec. IV.2), a few lines in dopri_step: odeint's
//    controlled_runge_kutta (growth up to 5x whenever err < 0.5, no memory) rejected about one
//    trial in five on the escapement.  The small dense-output loop around them (what odeint's
//    dense_output_runge_kutta does) is written here rather than used from odeint because we need
//    (a) counts of accepted and rejected trials and of right-hand-side evaluations, (b) to continue
//    inside an already accepted step after stopping at t_end (history output must not shorten
//    steps), (c) a clean restart that always recomputes the first-same-as-last derivative but keeps
//    the controller's step-size proposal.  All state lives in std::array members: the stepping loop
//    does not allocate.
//  * RK4: the paper's baseline, classical fixed-step Runge-Kutta 4 with events detected only between
//    steps and located on the step length h* of an RK4 step from the step start.
//
// Conventions: time t and the 5-component state y are in whatever (dimensionless) units the system
// uses; all tolerances are in those units.  Integration runs forward in time only.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <utility>

#include <boost/math/tools/toms748_solve.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta_dopri5.hpp>

namespace sadfor {

constexpr int kStateDim = 5;
using State = std::array<double, kStateDim>;

/// Upper bound on System::num_guards(); guard values are kept in fixed-size arrays.
constexpr int kMaxGuards = 48;
/// Companions per guard (see EventIntegrator): the smooth parts of a guard that is their maximum.
constexpr int kCompanions = 3;

/// Direction of a guard crossing that counts as an event: a sign change from - to + is Rising.
enum class Crossing { Rising, Falling, Either };

struct IntegratorSettings {
  enum class Method { DormandPrince, RK4 };
  Method method = Method::DormandPrince;
  /// DOPRI5 error control, component-wise on the embedded error estimate err_i of a trial step:
  /// accept when max_i |err_i| / (abs_tol + rel_tol*|y_i|) <= 1, y_i the state at the step start.
  double rel_tol = 1e-9, abs_tol = 1e-12;
  /// First step proposal of the very first segment; later segments reuse the controller's proposal.
  double initial_step = 1e-3;
  /// Upper bound on a DOPRI5 step; max_step <= 0 means unbounded.
  double max_step = 0.05;
  /// Fixed step of the RK4 baseline (the step before t_end is shortened to hit it).
  double rk4_step = 1e-3;
  /// How the RK4 baseline places an event whose guard changed sign over a step [t0, t1]:
  /// RootFind: the root of the guard on RK4(y0, h*), h* in [0, h] (TOMS 748, event_time_tol);
  /// Linear: t* where the straight line through the guard's two step-end values is zero, with the
  /// state RK4(y0, t* - t0) (no iteration; the step-end location error is O(h^2 g''));
  /// StepEnd: at t1 with the step-end state, the first step end past the crossing, as a fixed-step
  /// program that switches phase when a control quantity has changed sign does (the paper's).
  /// Linear and StepEnd see only crossings between step ends (no companions, no recheck): they are
  /// the benchmark's weaker baselines (sadfor bench), not event location the simulator relies on.
  enum class Rk4Events { RootFind, Linear, StepEnd };
  Rk4Events rk4_events = Rk4Events::RootFind;
  /// Interior sample points of each DOPRI5 step (equally spaced, plus the step end) at which the
  /// guards are evaluated on the dense output, so that a guard crossing zero twice inside one step
  /// is still seen as long as the two roots are in different sub-intervals.
  int samples_per_step = 4;
  /// Absolute tolerance of a located event time (width of the final root bracket).
  double event_time_tol = 1e-13;
  /// No-repeat rule at a restart point: a guard with |g| <= guard_zero_tol * (1 + max_j |y_j|) at the
  /// restart point is treated as "at zero" and is not armed until a later sample where it is clearly
  /// non-zero (that sample's sign becomes its reference, no event is reported for it).  The same
  /// guard's next genuine crossing is then found; for DOPRI5 a few extra samples close to the restart
  /// point make sure the guard is armed before it can come back (see kProbeFractions).
  double guard_zero_tol = 1e-12;
};

/// Result of EventIntegrator::advance.  When found is false, t and y are the end point t_end.
struct EventHit {
  bool found = false;
  int guard = -1;
  double t = 0;
  State y{};
  /// The guard's companion whose zero crossing revealed the event (0..kCompanions-1), -1 when the
  /// guard itself was seen to cross.
  int companion = -1;
};

struct IntegratorStats {
  long steps = 0;      ///< accepted steps (RK4: all steps)
  long rejected = 0;   ///< rejected DOPRI5 trial steps
  long rhs_evals = 0;  ///< evaluations of System::rhs, including restarts and RK4 root finding
};

/// Integrates a System (see below) between events.
///
/// A System is any type with the const, non-allocating members
///   void rhs(const State& y, State& dydt, double t) const;
///   int num_guards() const;                        // 0..kMaxGuards
///   double guard(int i, const State& y, double t) const;
///   Crossing crossing(int i) const;
/// and optionally
///   double step_bound(const State& y) const;       // largest DOPRI5 step from y (with max_step)
///   int guard_samples(const State& y, double h) const;  // interior samples that a DOPRI5 step of
///       // length h from y needs; the integrator takes min(this, samples_per_step) (at least 0)
///
/// Optionally a System offers companions, for guards that are not smooth: a guard that is the
/// maximum of up to kCompanions smooth parts (a region indicator) gives the parts,
///   void guards(const State& y, double t, double* g, double* companions) const;
///       // companions[kCompanions*i + k], +inf where guard i has no part k
///   double companion(int i, int k, const State& y, double t) const;
///   bool has_companions(int i) const;              // optional: false where guard i is smooth
/// Such a guard can dip below zero and come back between two samples (a trajectory that cuts a
/// corner of the region), while the part through whose zero the trajectory entered still changes
/// sign: when part k falls through zero across a sub-interval whose end samples of g_i are both
/// positive, its root is located and, if g_i <= 0 there (to the restart tolerance), reported as
/// guard i's event with EventHit::companion = k (docs/model.md, event location). The earliest such
/// root over all guards and parts, and genuine crossings, wins (on equal times the lower guard index).
/// Only the guards with has_companions(i) (all guards, when the system does not say) are watched
/// this way, and guards() needs to write companions only for those.
///
/// Usage: restart(sys, t0, y0); then repeatedly hit = advance(sys, t_end, observer); on an event
/// apply the jump and call restart(new_sys, hit.t, y_after_jump).  Call restart whenever the system
/// (mode) or the state changes.  Calling advance after an event without restart restarts implicitly
/// at the event point with the given system.
class EventIntegrator {
 public:
  explicit EventIntegrator(const IntegratorSettings& settings) : settings_(settings) {
    if (settings_.method == IntegratorSettings::Method::RK4 && !(settings_.rk4_step > 0))
      throw std::invalid_argument("EventIntegrator: rk4_step must be > 0");
    if (settings_.method == IntegratorSettings::Method::DormandPrince && !(settings_.initial_step > 0))
      throw std::invalid_argument("EventIntegrator: initial_step must be > 0");
    if (settings_.samples_per_step < 0)
      throw std::invalid_argument("EventIntegrator: samples_per_step must be >= 0");
    dt_ = settings_.initial_step;
  }

  /// (Re)starts at (t, y), typically right after a jump.  DOPRI5: the FSAL derivative f(y, t) is
  /// recomputed (one rhs evaluation; the pre-jump derivative is never reused) while the step-size
  /// proposal of the previous segment is kept, unless first_step > 0 replaces it (a caller that
  /// knows the new segment resembles an earlier one passes that one's first_step_proposal()).
  /// Guard reference signs are taken at (t, y) with the no-repeat rule of
  /// IntegratorSettings::guard_zero_tol.
  template <class Sys>
  void restart(const Sys& sys, double t, const State& y, double first_step = 0) {
    if (first_step > 0) dt_ = first_step;
    const int n = sys.num_guards();
    if (n < 0 || n > kMaxGuards) throw std::invalid_argument("EventIntegrator: num_guards out of range");
    t_ = t;
    y_ = y;
    n_guards_ = n;
    started_ = true;
    pending_restart_ = false;
    have_step_ = false;
    probe_pending_ = false;
    first_proposal_ = 0;
    n_with_companions_ = 0;
    for (int i = 0; i < n; ++i) {
      const Crossing c = sys.crossing(i);
      fires_rising_[i] = c != Crossing::Falling;
      fires_falling_[i] = c != Crossing::Rising;
      has_companions_[i] = guard_has_companions(sys, i);
      if (has_companions_[i]) with_companions_[n_with_companions_++] = i;
    }
    const double zero_tol = guard_zero_tol(y);
    eval_guards(sys, y, t, g_prev_, companions_[c_now_].data());
    for (int i = 0; i < n; ++i) {
      const double g = g_prev_[i];
      ref_[i] = std::fabs(g) <= zero_tol ? 0 : (g > 0 ? 1 : -1);
      if (ref_[i] == 0) probe_pending_ = true;
    }
    if (settings_.method == IntegratorSettings::Method::DormandPrince) {
      t_new_ = t;
      x_new_ = y;
      frozen(sys, y).rhs(x_new_, dxdt_new_, t_new_);
      ++stats_.rhs_evals;
    }
  }

  /// Integrates from the current point until the earliest guard crossing in its declared direction
  /// (found = true; the current point becomes the event point, state from the dense output /
  /// RK4(y0, h*)) or until t_end (found = false; the current point is exactly t_end).
  /// observer(t, y) is called once for every accepted step with its end point, or with the stopping
  /// point (event or t_end) when the step is cut there; a step cut at t_end is continued (not
  /// recomputed) by the next advance, which then reports its end point.
  /// If t_end <= t(), returns immediately with found = false.
  template <class Sys, class Obs>
  EventHit advance(const Sys& sys, double t_end, Obs&& observer) {
    if (!started_) throw std::logic_error("EventIntegrator: advance before restart");
    if (pending_restart_) {
      const State y_event = y_;
      restart(sys, t_, y_event);
    }
    if (!(t_end > t_)) return EventHit{false, -1, t_, y_};
    if (settings_.method == IntegratorSettings::Method::DormandPrince)
      return advance_dopri(sys, t_end, observer);
    return advance_rk4(sys, t_end, observer);
  }

  template <class Sys>
  EventHit advance(const Sys& sys, double t_end) {
    return advance(sys, t_end, [](double, const State&) {});
  }

  const IntegratorStats& stats() const { return stats_; }
  double t() const { return t_; }
  const State& y() const { return y_; }
  const IntegratorSettings& settings() const { return settings_; }

  /// Right-hand side used for one step from y: System::frozen_at(y) when the system offers it (a
  /// piecewise-smooth system returns its right-hand side with the smooth branch at y held for the
  /// whole step, so that trial stages beyond a known discontinuity extrapolate smoothly and the
  /// event at the discontinuity is located on a smooth step), else the system itself.
  template <class Sys>
  static auto frozen(const Sys& sys, const State& y) {
    if constexpr (requires { sys.frozen_at(y); }) {
      return sys.frozen_at(y);
    } else {
      return SysRef<Sys>{&sys};
    }
  }
  /// Current DOPRI5 step-size proposal (the next trial step, before max_step clamping).
  double step_size() const { return dt_; }
  /// DOPRI5: the controller's proposal after the first accepted step since the last restart, i.e.
  /// its estimate of the step that suits the start of the current segment (0 before that step).
  double first_step_proposal() const { return first_proposal_; }

 private:
  template <class Sys>
  struct SysRef {
    const Sys* sys;
    void rhs(const State& y, State& dydt, double t) const { sys->rhs(y, dydt, t); }
  };

  using Dopri = boost::numeric::odeint::runge_kutta_dopri5<State>;

  static constexpr int kMaxTrials = 500;  // consecutive rejections before giving up (as odeint)
  // Controller constants of Hairer's DOPRI5 code: safety factor, step ratio bounds, Lund's beta.
  static constexpr double kSafe = 0.9, kFacMin = 0.2, kFacMax = 10.0, kBeta = 0.04;
  static constexpr double kExpo1 = 0.2 - 0.75 * kBeta;

  /// DOPRI5 only: when a guard is left unarmed at a restart (at zero there), the first sub-interval
  /// after the restart gets extra samples at these fractions of its length.  Without them a guard
  /// that leaves zero and comes back within the first sub-interval (which can be long, the step size
  /// is carried over) would be armed only after its genuine crossing and miss it.
  static constexpr std::array<double, 3> kProbeFractions{1e-6, 1e-4, 1e-2};
  /// Rechecks of the guards at a located event point (scan): each finds an earlier root or stops.
  static constexpr int kRecheckPasses = 4;

  /// Systems whose guards() gives companions (see the class comment).
  template <class Sys>
  static constexpr bool kGivesCompanions =
      requires(const Sys& sys, const State& y, double t, double* g) { sys.guards(y, t, g, g); };

  /// Whether the integrator watches guard i's companions (see the class comment).
  template <class Sys>
  static bool guard_has_companions(const Sys& sys, int i) {
    if constexpr (!kGivesCompanions<Sys>) {
      return false;
    } else if constexpr (requires { sys.has_companions(i); }) {
      return sys.has_companions(i);
    } else {
      return true;
    }
  }

  double guard_zero_tol(const State& y) const {
    double m = 0;
    for (double v : y) m = std::max(m, std::fabs(v));
    return settings_.guard_zero_tol * (1 + m);
  }


  /// Scans the part (t_, limit] of the current step for guard crossings, at the sample points
  /// `sample(k)`, k = 0..n_samples-1 (increasing, all in (t_, limit)), and at limit.  state_at(s, y)
  /// evaluates the step's solution at time s.  On a crossing in a sub-interval [s_a, s_b] every
  /// crossing guard is located with TOMS 748 on the same solution; the earliest root is returned with
  /// its time on the post-crossing side of the final bracket (so the guard already has its new sign
  /// there and cannot fire again after a restart at that point).  Without a crossing g_prev_/ref_ are
  /// advanced to limit.  The first n_probe samples are probes (see kProbeFractions): only the guards
  /// not yet armed are evaluated there, one by one, to arm them; the armed ones are checked from
  /// their last value at the first regular sample, so each guard keeps its own bracket start.
  template <class Sys, class StateAt, class Sample>
  EventHit scan(const Sys& sys, double limit, int n_samples, int n_probe, Sample&& sample, StateAt&& state_at,
                const State* y_limit) {
    // Only the entries of the n_guards_ guards (and of their companions) are ever read: the
    // buffers are not initialised, this runs at every sample.
    std::array<double, kMaxGuards> s_a;
    std::fill_n(s_a.begin(), n_guards_, t_);
    State ys{};
    std::array<double, kMaxGuards> g;
    // Companions at the last sample and at this one: the two buffers swap roles after each sample.
    double* c_prev = companions_[c_now_].data();
    double* cg = companions_[1 - c_now_].data();
    bool unarmed = n_probe > 0;  // probes are scheduled only when a guard is unarmed
    for (int k = 0; k <= n_samples; ++k) {
      const double s_b = k < n_samples ? sample(k) : limit;
      if (k < n_probe) {
        if (!unarmed) continue;
        unarmed = false;
        state_at(s_b, ys);
        const double zero_tol = guard_zero_tol(ys);
        for (int i = 0; i < n_guards_; ++i) {
          if (ref_[i] != 0) continue;
          const double gi = sys.guard(i, ys, s_b);
          if (std::fabs(gi) > zero_tol)
            ref_[i] = gi > 0 ? 1 : -1;
          else
            unarmed = true;
          g_prev_[i] = gi;
          s_a[i] = s_b;
          // The companions' bracket starts at this probe too.
          if constexpr (kGivesCompanions<Sys>)
            if (has_companions_[i])
              for (int q = 0; q < kCompanions; ++q) c_prev[kCompanions * i + q] = sys.companion(i, q, ys, s_b);
        }
        continue;
      }
      if (k == n_samples && y_limit != nullptr)
        ys = *y_limit;
      else
        state_at(s_b, ys);
      const double zero_tol = guard_zero_tol(ys);
      EventHit best;
      // Earliest event first, the lower guard index on equal times (the order of the guards).
      auto earlier = [&best](double te, int i) {
        return !best.found || te < best.t || (te == best.t && i < best.guard);
      };
      eval_guards(sys, ys, s_b, g, cg);
      for (int i = 0; i < n_guards_; ++i) {
        const bool rising = ref_[i] < 0 && g[i] >= 0 && fires_rising_[i];
        const bool falling = ref_[i] > 0 && g[i] <= 0 && fires_falling_[i];
        if (rising || falling) {
          const double te = locate(sys, i, s_a[i], s_b, g_prev_[i], g[i], state_at);
          if (earlier(te, i)) best = EventHit{true, i, te, {}, -1};
        }
      }
      for (int m = 0; m < n_with_companions_; ++m) {
        // Hidden crossing: a smooth part fell through zero while both samples of the guard
        // stayed positive. The trajectory entered the region there if the guard is <= 0 at the
        // part's root (every part is <= the guard, so it cannot have entered before the first
        // part reached zero; TOMS 748 finds a root of the part, the first one unless the part
        // itself crosses three times within the sub-interval).
        const int i = with_companions_[m];
        if (!(ref_[i] > 0 && fires_falling_[i]) || g[i] <= 0) continue;  // unarmed, or a genuine crossing
        for (int q = 0; q < kCompanions; ++q) {
          const int j = kCompanions * i + q;
          if (!(c_prev[j] > 0 && cg[j] <= 0)) continue;
          const double te = locate_companion(sys, i, q, s_a[i], s_b, c_prev[j], cg[j], state_at);
          if (!earlier(te, i)) continue;
          State yr;
          state_at(te, yr);
          if (sys.guard(i, yr, te) <= guard_zero_tol(yr)) best = EventHit{true, i, te, {}, q};
        }
      }
      if (best.found) {
        // No guard may change sign before the reported event unseen. A guard that has the sign
        // opposite to its reference at the event point crossed between its last sample and the
        // event, though it was back on its old side at s_b (a tip that follows a reversing wheel
        // into a face and out again): its root is earlier, and it is the event. Repeated, since
        // the earlier point is checked in turn.
        for (int pass = 0; pass < kRecheckPasses; ++pass) {
          State ye;
          if (best.t == s_b)
            ye = ys;
          else
            state_at(best.t, ye);
          std::array<double, kMaxGuards> ge;
          std::array<double, kMaxGuards * kCompanions> ce;  // not read: the companions are not rechecked
          eval_guards(sys, ye, best.t, ge, ce.data());
          const double tol_e = guard_zero_tol(ye);
          bool earlier_found = false;
          for (int i = 0; i < n_guards_; ++i) {
            if (i == best.guard || !(s_a[i] < best.t)) continue;
            const bool rose = ref_[i] < 0 && ge[i] > tol_e && fires_rising_[i] && g_prev_[i] < 0;
            const bool fell = ref_[i] > 0 && ge[i] < -tol_e && fires_falling_[i] && g_prev_[i] > 0;
            if (!rose && !fell) continue;
            const double te = locate(sys, i, s_a[i], best.t, g_prev_[i], ge[i], state_at);
            if (te < best.t) {
              best = EventHit{true, i, te, {}, -1};
              earlier_found = true;
            }
          }
          if (!earlier_found) break;
        }
        return with_event_state(best, s_b, ys, state_at);
      }
      advance_references(g, zero_tol);
      std::fill_n(s_a.begin(), n_guards_, s_b);
      std::swap(c_prev, cg);
      c_now_ = 1 - c_now_;
    }
    return EventHit{false, -1, limit, ys};
  }

  /// All guard values at (t, y): through System::guards(y, t, out) when the system offers it (so
  /// guards can share work, e.g. one constraint solve), else one System::guard call per guard;
  /// and the companions of the guards that have them (the other entries of c are left as they are).
  template <class Sys>
  void eval_guards(const Sys& sys, const State& y, double t, std::array<double, kMaxGuards>& g, double* c) const {
    if constexpr (kGivesCompanions<Sys>) {
      static_assert(requires { sys.companion(0, 0, y, t); },
                    "a System that gives companions in guards() must also offer companion(i, k, y, t)");
      sys.guards(y, t, g.data(), c);
    } else if constexpr (requires { sys.guards(y, t, g.data()); }) {
      sys.guards(y, t, g.data());
    } else {
      for (int i = 0; i < n_guards_; ++i) g[i] = sys.guard(i, y, t);
    }
  }

  /// Root of guard i on [a, b] (f(a) = ga and f(b) = gb of opposite signs, or gb = 0) by TOMS 748,
  /// bracket width <= event_time_tol (or a few ulps of t when that is larger).
  template <class Sys, class StateAt>
  double locate(const Sys& sys, int i, double a, double b, double ga, double gb, StateAt& state_at) const {
    return locate_root([&](const State& y, double s) { return sys.guard(i, y, s); }, a, b, ga, gb, state_at);
  }

  /// The same for part k of guard i (only reached for systems with companions: the others have
  /// +inf everywhere, which never falls through zero).
  template <class Sys, class StateAt>
  double locate_companion(const Sys& sys, int i, int k, double a, double b, double ca, double cb,
                          StateAt& state_at) const {
    if constexpr (requires { sys.companion(i, k, y_, t_); }) {
      return locate_root([&](const State& y, double s) { return sys.companion(i, k, y, s); }, a, b, ca, cb, state_at);
    } else {
      return b;
    }
  }

  template <class Fn, class StateAt>
  double locate_root(Fn&& fn, double a, double b, double ga, double gb, StateAt& state_at) const {
    if (gb == 0) return b;
    const double tol = std::max(settings_.event_time_tol,
                                8 * std::numeric_limits<double>::epsilon() * std::max(std::fabs(a), std::fabs(b)));
    auto f = [&](double s) {
      State ys;
      state_at(s, ys);
      return fn(static_cast<const State&>(ys), s);
    };
    auto width_ok = [tol](double lo, double hi) { return std::fabs(hi - lo) <= tol; };
    std::uintmax_t max_iter = 200;
    const auto r = boost::math::tools::toms748_solve(f, a, b, ga, gb, width_ok, max_iter);
    return r.second;
  }

  /// One accepted DOPRI5 step from (t_new_, x_new_, dxdt_new_); the previous end becomes the start.
  template <class Sys>
  void dopri_step(const Sys& sys) {
    long evals = 0;
    const auto step_rhs = frozen(sys, x_new_);
    auto f = [&step_rhs, &evals](const State& y, State& dydt, double t) {
      ++evals;
      step_rhs.rhs(y, dydt, t);
    };
    double max_dt = settings_.max_step > 0 ? settings_.max_step : std::numeric_limits<double>::infinity();
    // A system may bound the step from its state (the simulator: how far its bodies may move
    // between two guard samples, so that no guard can enter and leave a region unseen).
    if constexpr (requires { sys.step_bound(x_new_); }) max_dt = std::min(max_dt, sys.step_bound(x_new_));
    double dt = std::min(dt_, max_dt);
    State out, dxdt_out, xerr;
    bool rejected = false;
    for (int trial = 0;; ++trial) {
      stepper_.do_step(f, x_new_, dxdt_new_, t_new_, out, dxdt_out, dt, xerr);
      const double err = error_norm(x_new_, xerr);
      // Step-size controller of Hairer's DOPRI5 (Hairer, Norsett & Wanner, sec. II.4 and IV.2):
      // h_new = h / fac, fac = clamp(err^(1/5 - 0.75 beta) / err_prev^beta / 0.9, 1/10, 5), with
      // Lund's stabilisation beta = 0.04; a rejected step shrinks by at least err^(0.17)/0.9 and the
      // step after a rejection does not grow.
      const double fac11 = std::pow(err, kExpo1);
      if (err <= 1.0) {
        double fac = fac11 / std::pow(err_prev_, kBeta);
        fac = std::clamp(fac / kSafe, 1.0 / kFacMax, 1.0 / kFacMin);
        double dt_next = std::min(dt / fac, max_dt);
        if (rejected) dt_next = std::min(dt_next, dt);
        err_prev_ = std::max(err, 1e-4);
        t_old_ = t_new_;
        x_old_ = x_new_;
        dxdt_old_ = dxdt_new_;
        t_new_ = t_new_ + dt;
        x_new_ = out;
        dxdt_new_ = dxdt_out;
        dt = dt_next;
        break;
      }
      rejected = true;
      ++stats_.rejected;
      dt = std::min(dt / std::min(1.0 / kFacMin, fac11 / kSafe), max_dt);
      if (trial >= kMaxTrials || !(t_new_ + dt > t_new_) || !std::isfinite(err)) {
        stats_.rhs_evals += evals;
        throw std::runtime_error("EventIntegrator: DOPRI5 step size underflow");
      }
    }
    stats_.rhs_evals += evals;
    ++stats_.steps;
    if (!have_step_) first_proposal_ = dt;
    dt_ = dt;
    have_step_ = true;
  }

  /// max_i |err_i| / (abs_tol + rel_tol |y_i|), y at the step start.
  double error_norm(const State& y, const State& err) const {
    double e = 0;
    for (int i = 0; i < kStateDim; ++i)
      e = std::max(e, std::fabs(err[i]) / (settings_.abs_tol + settings_.rel_tol * std::fabs(y[i])));
    return e;
  }

  template <class Sys, class Obs>
  EventHit advance_dopri(const Sys& sys, double t_end, Obs& observer) {
    auto state_at = [this](double s, State& y) {
      stepper_.calc_state(s, y, x_old_, dxdt_old_, t_old_, x_new_, dxdt_new_, t_new_);
    };
    for (;;) {
      if (!have_step_ || !(t_ < t_new_)) dopri_step(sys);
      const double limit = std::min(t_end, t_new_);
      const double h = t_new_ - t_old_;
      // The sample grid belongs to the accepted step (a step continued after t_end keeps it).
      int n = settings_.samples_per_step;
      if constexpr (requires { sys.guard_samples(x_old_, h); })
        n = std::clamp(sys.guard_samples(x_old_, h), 0, settings_.samples_per_step);
      // Interior grid points of the step strictly inside (t_, limit).
      int k0 = 1;
      while (k0 <= n && t_old_ + h * k0 / (n + 1) <= t_) ++k0;
      int k1 = k0;
      while (k1 <= n && t_old_ + h * k1 / (n + 1) < limit) ++k1;
      // Probe samples right after a restart at which some guard is at zero (see kProbeFractions).
      const int n_probe = probe_pending_ ? static_cast<int>(kProbeFractions.size()) : 0;
      probe_pending_ = false;
      const double first = k0 < k1 ? t_old_ + h * k0 / (n + 1) : limit;
      const double t_a = t_;
      auto sample = [&](int k) {
        if (k < n_probe) return t_a + (first - t_a) * kProbeFractions[k];
        return t_old_ + h * (k0 + k - n_probe) / (n + 1);
      };
      const EventHit hit =
          scan(sys, limit, n_probe + k1 - k0, n_probe, sample, state_at, limit == t_new_ ? &x_new_ : nullptr);
      EventHit out;
      if (settle(hit, limit, t_end, observer, out)) return out;
    }
  }

  /// Moves the current point to the event of a scan, or to the scanned limit, and reports it to
  /// the observer; true (with the result in out) when advance returns: at an event or at t_end.
  template <class Obs>
  bool settle(const EventHit& hit, double limit, double t_end, Obs& observer, EventHit& out) {
    t_ = hit.found ? hit.t : limit;
    y_ = hit.y;
    observer(t_, static_cast<const State&>(y_));
    if (hit.found) {
      pending_restart_ = true;
      out = hit;
      return true;
    }
    if (limit != t_end) return false;
    out = EventHit{false, -1, t_, y_};
    return true;
  }

  /// Classical RK4 step of length h from (t0, y0).
  template <class Sys>
  State rk4_step(const Sys& sys, double t0, const State& y0, double h) {
    State k1, k2, k3, k4, tmp;
    sys.rhs(y0, k1, t0);
    for (int j = 0; j < kStateDim; ++j) tmp[j] = y0[j] + 0.5 * h * k1[j];
    sys.rhs(tmp, k2, t0 + 0.5 * h);
    for (int j = 0; j < kStateDim; ++j) tmp[j] = y0[j] + 0.5 * h * k2[j];
    sys.rhs(tmp, k3, t0 + 0.5 * h);
    for (int j = 0; j < kStateDim; ++j) tmp[j] = y0[j] + h * k3[j];
    sys.rhs(tmp, k4, t0 + h);
    stats_.rhs_evals += 4;
    State y1;
    for (int j = 0; j < kStateDim; ++j) y1[j] = y0[j] + h / 6.0 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]);
    return y1;
  }

  template <class Sys, class Obs>
  EventHit advance_rk4(const Sys& sys, double t_end, Obs& observer) {
    for (;;) {
      const double t0 = t_;
      const State y0 = y_;
      const double t1 = t0 + settings_.rk4_step >= t_end ? t_end : t0 + settings_.rk4_step;
      // The solution inside the step is RK4(y0, s - t0): the event state is an RK4 step of length h*.
      const auto step_rhs = frozen(sys, y0);
      auto state_at = [&](double s, State& y) { y = rk4_step(step_rhs, t0, y0, s - t0); };
      const State y1 = rk4_step(step_rhs, t0, y0, t1 - t0);
      ++stats_.steps;
      auto no_sample = [](int) { return 0.0; };
      const EventHit hit = settings_.rk4_events == IntegratorSettings::Rk4Events::RootFind
                               ? scan(sys, t1, 0, 0, no_sample, state_at, &y1)
                               : scan_step_end(sys, t0, t1, y1, state_at);
      EventHit out;
      if (settle(hit, t1, t_end, observer, out)) return out;
    }
  }

  /// RK4 with Rk4Events::Linear or StepEnd: the guards at the step end t1 against their values at
  /// t0 (g_prev_); the earliest crossing in its declared direction (lower index on equal times) is
  /// the event, at t1 (StepEnd) or at the zero of the guard's chord (Linear). Without a crossing
  /// the guards' values and reference signs advance to t1 as in scan.
  template <class Sys, class StateAt>
  EventHit scan_step_end(const Sys& sys, double t0, double t1, const State& y1, StateAt& state_at) {
    std::array<double, kMaxGuards> g;
    double* cg = companions_[1 - c_now_].data();
    eval_guards(sys, y1, t1, g, cg);
    const double zero_tol = guard_zero_tol(y1);
    EventHit best;
    for (int i = 0; i < n_guards_; ++i) {
      const bool rising = ref_[i] < 0 && g[i] >= 0 && fires_rising_[i];
      const bool falling = ref_[i] > 0 && g[i] <= 0 && fires_falling_[i];
      if (!rising && !falling) continue;
      double te = t1;
      if (settings_.rk4_events == IntegratorSettings::Rk4Events::Linear && g_prev_[i] != g[i]) {
        const double f = g_prev_[i] / (g_prev_[i] - g[i]);
        // The chord's zero, kept inside (t0, t1] so the event lies past the step start.
        te = std::clamp(t0 + (t1 - t0) * f, std::nextafter(t0, t1), t1);
      }
      if (!best.found || te < best.t) best = EventHit{true, i, te, {}, -1};
    }
    if (best.found) return with_event_state(best, t1, y1, state_at);
    advance_references(g, zero_tol);
    c_now_ = 1 - c_now_;
    return EventHit{false, -1, t1, y1};
  }

  /// The event with its state: the sample's own state when the event is at the sample (t_b, y_b),
  /// else the step's solution at the event time.
  template <class StateAt>
  static EventHit with_event_state(EventHit best, double t_b, const State& y_b, StateAt& state_at) {
    if (best.t == t_b)
      best.y = y_b;
    else
      state_at(best.t, best.y);
    return best;
  }

  /// A sample without an event: each guard's value there becomes its last value, and its sign its
  /// reference (an unarmed guard is armed once it is clearly non-zero; an exact zero keeps the old
  /// reference).
  void advance_references(const std::array<double, kMaxGuards>& g, double zero_tol) {
    for (int i = 0; i < n_guards_; ++i) {
      if (ref_[i] == 0) {
        if (std::fabs(g[i]) > zero_tol) ref_[i] = g[i] > 0 ? 1 : -1;
      } else if (g[i] != 0) {
        ref_[i] = g[i] > 0 ? 1 : -1;
      }
      g_prev_[i] = g[i];
    }
  }


  IntegratorSettings settings_;
  IntegratorStats stats_;
  Dopri stepper_;
  double err_prev_ = 1e-4;  // error of the last accepted step (Lund's stabilisation), as Hairer starts it

  bool started_ = false;
  bool pending_restart_ = false;  // the current point is an event point; next advance restarts there
  bool probe_pending_ = false;    // an unarmed guard at the restart point: probe the next sub-interval
  double t_ = 0;
  State y_{};
  double dt_ = 0;  // DOPRI5 step-size proposal, carried across restarts
  double first_proposal_ = 0;  // dt_ after the first accepted step of the segment

  // Last accepted DOPRI5 step [t_old_, t_new_] with end-point states and derivatives (FSAL).
  bool have_step_ = false;
  double t_old_ = 0, t_new_ = 0;
  State x_old_{}, dxdt_old_{}, x_new_{}, dxdt_new_{};

  // Guard values at the current point t_ and reference signs (-1, +1; 0 = not yet armed).
  int n_guards_ = 0;
  std::array<double, kMaxGuards> g_prev_{};
  // Companions at the current point (companions_[c_now_]; the other buffer is scratch for scan).
  std::array<std::array<double, kMaxGuards * kCompanions>, 2> companions_{};
  int c_now_ = 0;
  std::array<signed char, kMaxGuards> ref_{};
  // Per guard, fixed at restart: which crossings count (System::crossing) and whether its
  // companions are watched; with_companions_ lists those guards.
  std::array<bool, kMaxGuards> fires_rising_{}, fires_falling_{}, has_companions_{};
  int n_with_companions_ = 0;
  std::array<int, kMaxGuards> with_companions_{};
};

}  // namespace sadfor
