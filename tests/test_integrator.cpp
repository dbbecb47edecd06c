// Tests of core/integrator.h: convergence orders, tolerance, event location, the no-repeat rule at
// restart points, the direction filter, the RK4 baseline's event accuracy and the FSAL refresh.
#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <limits>
#include <cstdio>
#include <cstdlib>
#include <new>

#include "core/integration/integrator.h"

// Counting global allocator: lets a test assert that restart/advance never touch the heap.  Not
// installed under AddressSanitizer, which owns operator new/delete itself.
#if defined(__SANITIZE_ADDRESS__)
#define SADFOR_COUNT_ALLOCATIONS 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SADFOR_COUNT_ALLOCATIONS 0
#endif
#endif
#ifndef SADFOR_COUNT_ALLOCATIONS
#define SADFOR_COUNT_ALLOCATIONS 1
#endif
namespace {
std::atomic<long> g_allocations{0};
}
#if SADFOR_COUNT_ALLOCATIONS
void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#endif

using sadfor::Crossing;
using sadfor::EventIntegrator;
using sadfor::IntegratorSettings;
using sadfor::State;

namespace {

const double kPi = std::acos(-1.0);

/// y = (x, v, e, tau, c): harmonic oscillator x'' = -x, e' = -e, tau' = 1 (clock), c' = 0.
/// Guards are supplied as a plain function of (y, t) with one declared direction.
struct Oscillator {
  using GuardFn = double (*)(const State&, double);
  GuardFn g0 = nullptr;
  Crossing dir0 = Crossing::Either;
  GuardFn g1 = nullptr;
  Crossing dir1 = Crossing::Either;
  bool clock_only = false;  ///< freeze all components but tau: DOPRI5 is then exact

  void rhs(const State& y, State& dydt, double) const {
    if (clock_only) {
      dydt = State{0.0, 0.0, 0.0, 1.0, 0.0};
      return;
    }
    dydt[0] = y[1];
    dydt[1] = -y[0];
    dydt[2] = -y[2];
    dydt[3] = 1.0;
    dydt[4] = 0.0;
  }
  int num_guards() const { return (g0 ? 1 : 0) + (g1 ? 1 : 0); }
  double guard(int i, const State& y, double t) const { return i == 0 ? g0(y, t) : g1(y, t); }
  Crossing crossing(int i) const { return i == 0 ? dir0 : dir1; }
};

/// Exact solution of Oscillator from y0 at t0.
State exact(const State& y0, double t0, double t) {
  const double c = std::cos(t - t0), s = std::sin(t - t0);
  return State{y0[0] * c + y0[1] * s, -y0[0] * s + y0[1] * c, y0[2] * std::exp(-(t - t0)), y0[3] + (t - t0), y0[4]};
}

double max_err(const State& a, const State& b) {
  double m = 0;
  for (int j = 0; j < sadfor::kStateDim; ++j) m = std::max(m, std::fabs(a[j] - b[j]));
  return m;
}

const State kY0{1.0, 0.0, 1.0, 0.0, 0.5};

/// Fixed-step integration to T with step h; DOPRI5 is forced to fixed steps by a huge tolerance
/// (every trial accepted) and initial_step = max_step = h.  Returns the max-norm error at T.
double fixed_step_error(IntegratorSettings::Method method, double h, double T, long* steps = nullptr) {
  IntegratorSettings s;
  s.method = method;
  s.rel_tol = 1e6;
  s.abs_tol = 1e6;
  s.initial_step = h;
  s.max_step = h;
  s.rk4_step = h;
  Oscillator sys;
  EventIntegrator integ(s);
  integ.restart(sys, 0.0, kY0);
  const auto hit = integ.advance(sys, T);
  REQUIRE_FALSE(hit.found);
  REQUIRE(integ.t() == T);
  if (steps) *steps = integ.stats().steps;
  return max_err(integ.y(), exact(kY0, 0.0, T));
}

double observed_order(double e_h, double e_h2) { return std::log2(e_h / e_h2); }

}  // namespace

TEST_CASE("observed convergence order of DOPRI5 and RK4 with fixed steps", "[integrator][order]") {
  const double T = 8.0;
  // Powers of two keep the step grid exact; errors stay far above round-off (>= 1e-11).
  SECTION("Dormand-Prince: order 5") {
    const double h = 0.25;
    long n1 = 0, n2 = 0, n3 = 0;
    const double e1 = fixed_step_error(IntegratorSettings::Method::DormandPrince, h, T, &n1);
    const double e2 = fixed_step_error(IntegratorSettings::Method::DormandPrince, h / 2, T, &n2);
    const double e3 = fixed_step_error(IntegratorSettings::Method::DormandPrince, h / 4, T, &n3);
    std::printf("DOPRI5 fixed h=%g: e=%.3e %.3e %.3e orders %.3f %.3f\n", h, e1, e2, e3,
                observed_order(e1, e2), observed_order(e2, e3));
    CHECK(n1 == 32);
    CHECK(n2 == 64);
    CHECK(n3 == 128);
    CHECK(e3 > 1e-12);
    CHECK(observed_order(e1, e2) == Approx(5.0).margin(0.2));
    CHECK(observed_order(e2, e3) == Approx(5.0).margin(0.2));
  }
  SECTION("RK4: order 4") {
    const double h = 0.125;
    long n1 = 0;
    const double e1 = fixed_step_error(IntegratorSettings::Method::RK4, h, T, &n1);
    const double e2 = fixed_step_error(IntegratorSettings::Method::RK4, h / 2, T);
    const double e3 = fixed_step_error(IntegratorSettings::Method::RK4, h / 4, T);
    std::printf("RK4 fixed h=%g: e=%.3e %.3e %.3e orders %.3f %.3f\n", h, e1, e2, e3, observed_order(e1, e2),
                observed_order(e2, e3));
    CHECK(n1 == 64);
    CHECK(e3 > 1e-12);
    CHECK(observed_order(e1, e2) == Approx(4.0).margin(0.2));
    CHECK(observed_order(e2, e3) == Approx(4.0).margin(0.2));
  }
}

TEST_CASE("adaptive DOPRI5 reaches t_end with error consistent with the tolerance", "[integrator][adaptive]") {
  const double T = 20.0;
  auto run = [&](double tol, long* steps) {
    IntegratorSettings s;
    s.rel_tol = tol;
    s.abs_tol = tol;
    s.max_step = 0;
    Oscillator sys;
    EventIntegrator integ(s);
    integ.restart(sys, 0.0, kY0);
    long observed = 0;
    double last_t = 0;
    bool monotone = true;
    const auto hit = integ.advance(sys, T, [&](double t, const State&) {
      ++observed;
      monotone = monotone && t > last_t;
      last_t = t;
    });
    REQUIRE_FALSE(hit.found);
    REQUIRE(integ.t() == T);
    CHECK(hit.t == T);
    CHECK(monotone);
    CHECK(last_t == T);
    CHECK(observed == integ.stats().steps);
    *steps = integ.stats().steps;
    return max_err(integ.y(), exact(kY0, 0.0, T));
  };
  long n6 = 0, n10 = 0;
  const double e6 = run(1e-6, &n6);
  const double e10 = run(1e-10, &n10);
  std::printf("adaptive DOPRI5 to T=20: tol 1e-6 err %.3e (%ld steps), tol 1e-10 err %.3e (%ld steps)\n", e6, n6,
              e10, n10);
  CHECK(e6 < 1e-4);
  CHECK(e10 < 1e-8);
  CHECK(e10 < e6 / 100);
  CHECK(n10 > n6);
}

TEST_CASE("stopping at t_end inside a step and continuing equals one long advance", "[integrator][continue]") {
  IntegratorSettings s;
  s.max_step = 0;
  Oscillator sys;
  EventIntegrator one(s), chunks(s);
  one.restart(sys, 0.0, kY0);
  chunks.restart(sys, 0.0, kY0);
  one.advance(sys, 10.0);
  for (int k = 1; k <= 100; ++k) chunks.advance(sys, 0.1 * k);
  CHECK(chunks.t() == 0.1 * 100);
  CHECK(max_err(one.y(), chunks.y()) < 1e-13);
  CHECK(one.stats().steps == chunks.stats().steps);
  CHECK(one.stats().rhs_evals == chunks.stats().rhs_evals);
}

TEST_CASE("two crossings of one guard inside one large step are both found, in order", "[integrator][events]") {
  // tau' = 1 exactly, so the error estimate is round-off and the controller grows the step by
  // err^-0.17 (Hairer's controller, 3.9x here): step 1 is [0, 1], step 2 is [1, 4.89] and contains
  // both roots of (tau - 2.3)(tau - 3.6), while the guard is positive at both step ends.
  IntegratorSettings s;
  s.max_step = 0;
  s.initial_step = 1.0;
  Oscillator sys;
  sys.clock_only = true;
  sys.g0 = [](const State& y, double) { return (y[3] - 2.3) * (y[3] - 3.6); };
  sys.dir0 = Crossing::Either;

  SECTION("with interior sampling both are located") {
    EventIntegrator integ(s);
    integ.restart(sys, 0.0, kY0);
    const auto h1 = integ.advance(sys, 100.0);
    REQUIRE(h1.found);
    CHECK(h1.guard == 0);
    CHECK(integ.stats().steps == 2);
    std::printf("two roots in one step: first event error %.3e\n", h1.t - 2.3);
    CHECK(std::fabs(h1.t - 2.3) < 1e-10);
    CHECK(integ.t() == h1.t);
    CHECK(std::fabs(h1.y[3] - h1.t) < 1e-12);
    CHECK(max_err(h1.y, State{1.0, 0.0, 1.0, h1.t, 0.5}) < 1e-13);
    integ.restart(sys, h1.t, h1.y);
    const auto h2 = integ.advance(sys, 100.0);
    REQUIRE(h2.found);
    std::printf("two roots in one step: second event error %.3e\n", h2.t - 3.6);
    CHECK(std::fabs(h2.t - 3.6) < 1e-10);
    integ.restart(sys, h2.t, h2.y);
    const auto h3 = integ.advance(sys, 100.0);
    CHECK_FALSE(h3.found);
    CHECK(integ.t() == 100.0);
  }
  SECTION("without interior sampling the step-end signs miss them (the sampling is what finds them)") {
    s.samples_per_step = 0;
    EventIntegrator integ(s);
    integ.restart(sys, 0.0, kY0);
    const auto h = integ.advance(sys, 4.5);
    CHECK_FALSE(h.found);
    CHECK(integ.stats().steps == 2);
    CHECK(integ.t() == 4.5);
  }
}

TEST_CASE("the earliest of several guards is reported and located on the dense output", "[integrator][events]") {
  IntegratorSettings s;
  s.rel_tol = 1e-12;
  s.abs_tol = 1e-14;
  s.max_step = 0;
  Oscillator sys;
  sys.g0 = [](const State& y, double) { return y[3] - 1.7; };  // at t = 1.7
  sys.g1 = [](const State& y, double) { return y[0]; };        // x = cos t: at pi/2
  EventIntegrator integ(s);
  integ.restart(sys, 0.0, kY0);
  const auto h1 = integ.advance(sys, 10.0);
  REQUIRE(h1.found);
  CHECK(h1.guard == 1);
  std::printf("x = 0 event error %.3e\n", h1.t - kPi / 2);
  CHECK(std::fabs(h1.t - kPi / 2) < 1e-10);
  CHECK(std::fabs(h1.y[0]) < 1e-10);
  integ.restart(sys, h1.t, h1.y);
  const auto h2 = integ.advance(sys, 10.0);
  REQUIRE(h2.found);
  CHECK(h2.guard == 0);
  CHECK(std::fabs(h2.t - 1.7) < 1e-10);
}

TEST_CASE("no repeated event at a restart point", "[integrator][restart]") {
  IntegratorSettings s;
  s.rel_tol = 1e-12;
  s.abs_tol = 1e-14;
  Oscillator sys;
  sys.g0 = [](const State& y, double) { return y[0]; };  // x = cos t, zeros at pi/2 + k pi
  sys.dir0 = Crossing::Either;

  SECTION("explicit restart with the same system finds the next genuine crossing") {
    EventIntegrator integ(s);
    integ.restart(sys, 0.0, kY0);
    for (int k = 0; k < 4; ++k) {
      const auto hit = integ.advance(sys, 20.0);
      REQUIRE(hit.found);
      CHECK(std::fabs(hit.t - (kPi / 2 + k * kPi)) < 1e-9);
      integ.restart(sys, hit.t, hit.y);
    }
  }
  SECTION("advance again without restart also moves on to the next crossing") {
    EventIntegrator integ(s);
    integ.restart(sys, 0.0, kY0);
    const auto h1 = integ.advance(sys, 20.0);
    const auto h2 = integ.advance(sys, 20.0);
    REQUIRE(h1.found);
    REQUIRE(h2.found);
    CHECK(std::fabs(h1.t - kPi / 2) < 1e-9);
    CHECK(std::fabs(h2.t - 3 * kPi / 2) < 1e-9);
  }
  SECTION("restart at a point where the guard is exactly zero, also after a state jump") {
    for (auto method : {IntegratorSettings::Method::DormandPrince, IntegratorSettings::Method::RK4}) {
      s.method = method;
      // x = sin t from t = 0: the guard x starts at exactly 0 and moves away (must not fire), then
      // genuinely crosses at pi (must fire).
      EventIntegrator integ(s);
      integ.restart(sys, 0.0, State{0.0, 1.0, 1.0, 0.0, 0.0});
      const auto hit = integ.advance(sys, 4.0);
      REQUIRE(hit.found);
      CHECK(std::fabs(hit.t - kPi) < (method == IntegratorSettings::Method::RK4 ? 1e-8 : 1e-9));
      // Impact-like jump x' -> -x' at the event: after it x moves back to positive values. The guard
      // is (near) zero here and must not fire at the restart point; the next crossing is at 2 pi.
      State y = hit.y;
      y[1] = -y[1];
      integ.restart(sys, hit.t, y);
      const auto after = integ.advance(sys, 10.0);
      REQUIRE(after.found);
      CHECK(std::fabs(after.t - 2 * kPi) < 1e-7);
    }
  }
  SECTION("a guard at exactly zero that only moves away never fires") {
    Oscillator clock;
    clock.g0 = [](const State& y, double) { return y[3]; };  // tau, rising from 0
    clock.g1 = [](const State& y, double) { return -y[3]; }; // falling from 0
    EventIntegrator integ(s);
    integ.restart(clock, 0.0, kY0);
    const auto hit = integ.advance(clock, 3.0);
    CHECK_FALSE(hit.found);
    CHECK(integ.t() == 3.0);
  }
}

TEST_CASE("crossing direction filter", "[integrator][events]") {
  IntegratorSettings s;
  s.rel_tol = 1e-12;
  s.abs_tol = 1e-14;
  Oscillator sys;
  sys.g0 = [](const State& y, double) { return y[0]; };  // x = cos t: falls at pi/2, rises at 3pi/2
  for (auto method : {IntegratorSettings::Method::DormandPrince, IntegratorSettings::Method::RK4}) {
    s.method = method;
    s.rk4_step = 1e-3;
    const double tol = method == IntegratorSettings::Method::RK4 ? 1e-9 : 1e-10;
    sys.dir0 = Crossing::Rising;
    EventIntegrator rising(s);
    rising.restart(sys, 0.0, kY0);
    const auto r = rising.advance(sys, 10.0);
    REQUIRE(r.found);
    CHECK(std::fabs(r.t - 1.5 * kPi) < tol);

    sys.dir0 = Crossing::Falling;
    EventIntegrator falling(s);
    falling.restart(sys, 0.0, kY0);
    const auto f1 = falling.advance(sys, 10.0);
    REQUIRE(f1.found);
    CHECK(std::fabs(f1.t - 0.5 * kPi) < tol);
    falling.restart(sys, f1.t, f1.y);
    const auto f2 = falling.advance(sys, 10.0);
    REQUIRE(f2.found);
    CHECK(std::fabs(f2.t - 2.5 * kPi) < tol);
  }
}

TEST_CASE("RK4 baseline: event time error is O(h^4)", "[integrator][rk4]") {
  // x = cos t crosses zero at pi/2 and 3 pi/2 (second crossing after many steps).
  Oscillator sys;
  sys.g0 = [](const State& y, double) { return y[0]; };
  sys.dir0 = Crossing::Rising;
  auto event_error = [&](double h) {
    IntegratorSettings s;
    s.method = IntegratorSettings::Method::RK4;
    s.rk4_step = h;
    EventIntegrator integ(s);
    integ.restart(sys, 0.0, kY0);
    const auto hit = integ.advance(sys, 10.0);
    REQUIRE(hit.found);
    // The event state is RK4(y0, h*): its guard value vanishes to the root tolerance.
    CHECK(std::fabs(hit.y[0]) < 1e-12);
    return std::fabs(hit.t - 1.5 * kPi);
  };
  const double h = 0.1;
  const double e1 = event_error(h), e2 = event_error(h / 2), e3 = event_error(h / 4);
  std::printf("RK4 event error: h=%g %.3e, h/2 %.3e, h/4 %.3e; e/h^4 = %.3f %.3f %.3f\n", h, e1, e2, e3,
              e1 / std::pow(h, 4), e2 / std::pow(h / 2, 4), e3 / std::pow(h / 4, 4));
  // Global RK4 error of the oscillator at t: t h^4 / 120 in phase; at 3 pi/2 that is 0.039 h^4.
  CHECK(e1 < 0.08 * std::pow(h, 4));
  CHECK(e2 < 0.08 * std::pow(h / 2, 4));
  CHECK(e3 < 0.08 * std::pow(h / 4, 4));
  CHECK(e3 > 0.01 * std::pow(h / 4, 4));
  CHECK(observed_order(e1, e3) / 2 == Approx(4.0).margin(0.3));
}

TEST_CASE("RK4 weaker baselines: chord (Linear) within h^2/8 |g''|/|g'|, step end (StepEnd) within one step after the root",
          "[integrator][rk4]") {
  // g = x - 0.5 with x = cos t rises through zero at t = 5 pi/3 (g' = sin(pi/3), |g''| <= 0.5 there).
  Oscillator sys;
  sys.g0 = [](const State& y, double) { return y[0] - 0.5; };
  sys.dir0 = Crossing::Rising;
  const double t_root = 5.0 * kPi / 3.0;
  auto event = [&](double h, IntegratorSettings::Rk4Events mode) {
    IntegratorSettings s;
    s.method = IntegratorSettings::Method::RK4;
    s.rk4_step = h;
    s.rk4_events = mode;
    EventIntegrator integ(s);
    integ.restart(sys, 0.0, kY0);
    const auto hit = integ.advance(sys, 10.0);
    REQUIRE(hit.found);
    REQUIRE(hit.guard == 0);
    // The event state is the RK4 solution at the event time (the exact one to RK4's error).
    CHECK(std::fabs(hit.y[0] - std::cos(hit.t)) < 1e-3 * h);
    return hit.t;
  };
  for (double h : {0.1, 0.037, 0.01}) {
    INFO("h = " << h);
    const double t_lin = event(h, IntegratorSettings::Rk4Events::Linear);
    CHECK(std::fabs(t_lin - t_root) <= (0.5 / (8.0 * std::sin(kPi / 3.0)) + 0.01) * h * h);
    const double t_end = event(h, IntegratorSettings::Rk4Events::StepEnd);
    CHECK(t_end >= t_root);
    CHECK(t_end < t_root + h * (1 + 1e-9));
    // A step end: the step grid from t = 0.
    CHECK(std::fabs(t_end / h - std::round(t_end / h)) < 1e-9);
    // Root finding is far closer than either.
    const double t_rf = event(h, IntegratorSettings::Rk4Events::RootFind);
    CHECK(std::fabs(t_rf - t_root) < 0.1 * std::pow(h, 4) + 1e-12);
  }
}

TEST_CASE("restart after a jump recomputes the FSAL derivative and keeps the step size", "[integrator][fsal]") {
  IntegratorSettings s;
  s.rel_tol = 1e-8;
  s.abs_tol = 1e-8;
  s.max_step = 0;
  Oscillator sys;
  EventIntegrator integ(s);
  integ.restart(sys, 0.0, kY0);
  integ.advance(sys, 1.0);
  const double proposal = integ.step_size();
  const long evals = integ.stats().rhs_evals;
  State y = integ.y();
  y[1] = -y[1];  // velocity reversal: the pre-jump derivative x' = v has the wrong sign now
  integ.restart(sys, 1.0, y);
  CHECK(integ.stats().rhs_evals == evals + 1);
  CHECK(integ.step_size() == proposal);
  const long steps_before = integ.stats().steps;
  const long rejected_before = integ.stats().rejected;
  integ.advance(sys, 3.0);
  const double err = max_err(integ.y(), exact(y, 1.0, 3.0));
  std::printf("post-jump error at t=3: %.3e (%ld steps, %ld rejected)\n", err,
              integ.stats().steps - steps_before, integ.stats().rejected - rejected_before);
  // Reusing the stale derivative (wrong by 2|v| = 1.7 in x') forces rejections down to h ~ 1e-5 and
  // leaves an error ~ h * 35/384 * 1.7 ~ 1e-6 in x; the correct restart stays at the tolerance level.
  CHECK(err < 1e-7);
  CHECK(integ.stats().rejected - rejected_before <= 2);
}

TEST_CASE("restart and advance do not allocate", "[integrator][alloc]") {
  if (!SADFOR_COUNT_ALLOCATIONS) {
    WARN("allocation counting disabled under AddressSanitizer");
    return;
  }
  Oscillator sys;
  sys.g0 = [](const State& y, double) { return y[0]; };
  sys.g1 = [](const State& y, double) { return y[3] - 5.5; };
  for (auto method : {IntegratorSettings::Method::DormandPrince, IntegratorSettings::Method::RK4}) {
    IntegratorSettings s;
    s.method = method;
    EventIntegrator integ(s);
    double sum = 0;
    int events = 0;
    const long before = g_allocations.load();
    integ.restart(sys, 0.0, kY0);
    for (;;) {
      const auto hit = integ.advance(sys, 10.0, [&](double t, const State& y) { sum += t * y[0]; });
      if (!hit.found) break;
      ++events;
      State y = hit.y;
      y[1] = -y[1];
      integ.restart(sys, hit.t, y);
    }
    const long allocations = g_allocations.load() - before;
    // The counter itself works (a direct operator new call cannot be elided).
    static void* volatile sink = nullptr;
    sink = ::operator new(16);
    ::operator delete(sink);
    CHECK(g_allocations.load() - before == allocations + 1);
    CHECK(events > 2);
    CHECK(integ.t() == 10.0);
    CHECK(allocations == 0);
  }
}

namespace {

/// Clock-only system (tau' = 1) with one non-smooth guard g = max(p0, p1), p0 = enter - tau and
/// p1 = tau - leave: the indicator of a region entered at tau = enter and left at tau = leave,
/// with its two smooth parts as companions (0 and 1; part 2 absent). With enter = 3, leave = 3.2
/// the trajectory cuts through the region between two samples; with leave = 2.9 < enter it
/// passes beside it (g > 0 throughout, min 0.05 at 2.95). An optional second, smooth guard
/// tau - other crosses at `other`.
struct Corner {
  double enter = 3.0, leave = 3.2, other = 1e9;
  bool with_companions = true;
  bool swap_parts = false;  ///< report the parts in the other order (entry through part 1)
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  void rhs(const State&, State& dydt, double) const { dydt = State{0.0, 0.0, 0.0, 1.0, 0.0}; }
  int num_guards() const { return 2; }
  double guard(int i, const State& y, double) const {
    return i == 0 ? std::max(enter - y[3], y[3] - leave) : other - y[3];
  }
  Crossing crossing(int) const { return Crossing::Falling; }
  double companion(int i, int k, const State& y, double) const {
    if (!with_companions || i != 0 || k == 2) return kInf;
    const int part = swap_parts ? 1 - k : k;
    return part == 0 ? enter - y[3] : y[3] - leave;
  }
  void guards(const State& y, double t, double* g, double* c) const {
    for (int i = 0; i < 2; ++i) {
      g[i] = guard(i, y, t);
      for (int k = 0; k < sadfor::kCompanions; ++k) c[sadfor::kCompanions * i + k] = companion(i, k, y, t);
    }
  }
};

/// Corner that says which guards have companions (the integrator then watches only those).
struct DeclaredCorner : Corner {
  bool corner_has_parts = true;
  bool has_companions(int i) const { return i == 0 && corner_has_parts; }
};

}  // namespace

TEST_CASE("a non-smooth guard that dips below zero between samples is found through its companions",
          "[integrator][events][companion]") {
  // As above, step 2 is long (it starts at 1 and covers 3-3.2); its samples all see g > 0.
  IntegratorSettings s;
  s.max_step = 0;
  s.initial_step = 1.0;
  Corner sys;
  SECTION("the root of the part that fell through zero, where the guard is zero, is the event") {
    EventIntegrator integ(s);
    integ.restart(sys, 0.0, kY0);
    const auto h = integ.advance(sys, 100.0);
    REQUIRE(h.found);
    CHECK(h.guard == 0);
    CHECK(h.companion == 0);
    CHECK(integ.stats().steps == 2);
    CHECK(std::fabs(h.t - 3.0) < 1e-10);
    CHECK(h.t >= 3.0);  // post-crossing side: the part has its new sign at the restart point
    CHECK(sys.guard(0, h.y, h.t) <= 1e-12);
    // No repeat at the restart point; the region is left at 3.2 and never re-entered.
    integ.restart(sys, h.t, h.y);
    const auto h2 = integ.advance(sys, 6.0);
    CHECK_FALSE(h2.found);
  }
  // From rest at 0 to the first event or t_end, with the settings and system as the section left them.
  auto first_event = [&](double t_end) {
    EventIntegrator integ(s);
    integ.restart(sys, 0.0, kY0);
    return integ.advance(sys, t_end);
  };
  SECTION("entry through the other part is reported with that part's index") {
    sys.swap_parts = true;
    const auto h = first_event(100.0);
    REQUIRE(h.found);
    CHECK(h.companion == 1);
    CHECK(std::fabs(h.t - 3.0) < 1e-10);
  }
  SECTION("an earlier crossing of another guard in the same sub-interval wins, a later one loses") {
    for (double other : {2.95, 3.05}) {
      sys.other = other;
      const auto h = first_event(100.0);
      REQUIRE(h.found);
      INFO("other guard at " << other);
      CHECK(h.guard == (other < 3.0 ? 1 : 0));
      CHECK(std::fabs(h.t - std::min(other, 3.0)) < 1e-10);
    }
  }
  SECTION("the RK4 baseline, which samples only step ends, finds it the same way") {
    s.method = IntegratorSettings::Method::RK4;
    s.rk4_step = 0.7;  // step ends 2.8 and 3.5 straddle the region
    const auto h = first_event(100.0);
    REQUIRE(h.found);
    CHECK(h.companion == 0);
    CHECK(std::fabs(h.t - 3.0) < 1e-10);
  }
  SECTION("without companions the samples miss the region") {
    sys.with_companions = false;
    CHECK_FALSE(first_event(6.0).found);
  }
  SECTION("a system may declare which guards have companions; only those are watched") {
    DeclaredCorner declared;
    EventIntegrator integ(s);
    integ.restart(declared, 0.0, kY0);
    const auto h = integ.advance(declared, 100.0);
    REQUIRE(h.found);
    CHECK(h.companion == 0);
    CHECK(std::fabs(h.t - 3.0) < 1e-10);
    declared.corner_has_parts = false;  // guards() still gives the parts, but they are not watched
    integ.restart(declared, 0.0, kY0);
    CHECK_FALSE(integ.advance(declared, 6.0).found);
  }
  SECTION("a part crossing beside the region (the guard positive at its root) is no event") {
    sys.leave = 2.9;
    EventIntegrator integ(s);
    integ.restart(sys, 0.0, kY0);
    const auto h = integ.advance(sys, 6.0);
    CHECK_FALSE(h.found);
    CHECK(integ.t() == 6.0);
  }
}

TEST_CASE("a guard that changed sign before another guard's event is reported first (recheck at the event)",
          "[integrator][events][recheck]") {
  // Step 2 is [1, 4.89] (see the two-crossings case); without interior samples only its end is
  // sampled. Guard 0 dips below zero on (2.3, 2.6) and is positive again at the step end, so the
  // samples never see it; guard 1 rises through zero at 2.5, inside the dip. At guard 1's located
  // event guard 0 is negative: it crossed at 2.3, unseen, and that is the event.
  IntegratorSettings s;
  s.max_step = 0;
  s.initial_step = 1.0;
  s.samples_per_step = 0;
  Oscillator sys;
  sys.clock_only = true;
  sys.g0 = [](const State& y, double) { return (y[3] - 2.3) * (y[3] - 2.6); };
  sys.dir0 = Crossing::Falling;
  sys.g1 = [](const State& y, double) { return y[3] - 2.5; };
  sys.dir1 = Crossing::Rising;
  EventIntegrator integ(s);
  integ.restart(sys, 0.0, kY0);
  const auto h = integ.advance(sys, 100.0);
  REQUIRE(h.found);
  CHECK(h.guard == 0);
  CHECK(std::fabs(h.t - 2.3) < 1e-10);
  // After the restart there, guard 1's own crossing follows.
  integ.restart(sys, h.t, h.y);
  const auto h2 = integ.advance(sys, 100.0);
  REQUIRE(h2.found);
  CHECK(h2.guard == 1);
  CHECK(std::fabs(h2.t - 2.5) < 1e-10);
}
