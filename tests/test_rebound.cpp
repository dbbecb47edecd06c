// Tests of core/rebound.{h,cpp}: the flight of a contact after a Newton rebound under a constant
// gap acceleration (closed forms and edge cases), and the end of a Zeno rebound sequence at its
// plastic limit, on a bouncing ball integrated with core/integrator.h's EventIntegrator the way the
// simulator does it (restart at each impact with the first step ending at the predicted apex; the
// sequence ends when the predicted apex is below a rest height). The references are the ball's
// closed forms, written out here.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <vector>

#include "core/integration/integrator.h"
#include "core/rebound.h"

using namespace sadfor;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

// Guards predict_rebound_flight for a returning flight: gap(t) = v t + a t^2 / 2 is zero again at
// t = flight (and only there after 0), is largest at apex_time with the value apex, and the
// flights of a sequence shrinking by e per impact sum to accumulation = flight / (1 - e) (the
// geometric series summed here term by term). Values from the model's definition, not from the
// formulas in the core.
TEST_CASE("predict_rebound_flight: closed forms of a returning flight", "[rebound]") {
  struct Case {
    double v, a, e;
  };
  for (const Case c : {Case{3.0, -2.0, 0.5}, Case{1e-6, -9.81, 0.3}, Case{250.0, -1e7, 0.9}, Case{0.7, -0.7, 0.0}}) {
    const ReboundFlight f = predict_rebound_flight(c.v, c.a, c.e);
    INFO("v " << c.v << " a " << c.a << " e " << c.e);
    REQUIRE(f.returns);
    auto gap = [&](double t) { return c.v * t + 0.5 * c.a * t * t; };
    // The gap vanishes at the end of the flight (relative to the apex), and its rate there is -v.
    CHECK(std::abs(gap(f.flight)) <= 1e-12 * f.apex);
    CHECK(c.v + c.a * f.flight == Approx(-c.v).epsilon(1e-12));
    // The apex: zero gap rate, the largest gap.
    CHECK(std::abs(c.v + c.a * f.apex_time) <= 1e-12 * c.v);
    CHECK(gap(f.apex_time) == Approx(f.apex).epsilon(1e-12));
    CHECK(gap(0.99 * f.apex_time) < f.apex);
    CHECK(gap(1.01 * f.apex_time) < f.apex);
    CHECK(f.apex_time == Approx(0.5 * f.flight).epsilon(1e-15));
    // Specific numbers: flight 2v/|a|, apex v^2/(2|a|).
    CHECK(f.flight == Approx(2.0 * c.v / std::abs(c.a)).epsilon(1e-15));
    CHECK(f.apex == Approx(c.v * c.v / (2.0 * std::abs(c.a))).epsilon(1e-15));
    // The Zeno sequence: flights e^k * flight summed term by term.
    double sum = 0, term = f.flight;
    for (int k = 0; k < 2000 && term > 0; ++k, term *= c.e) sum += term;
    CHECK(f.accumulation == Approx(sum).epsilon(1e-12));
  }
  const ReboundFlight f = predict_rebound_flight(3.0, -2.0, 0.5);
  CHECK(f.flight == Approx(3.0).epsilon(1e-15));
  CHECK(f.apex_time == Approx(1.5).epsilon(1e-15));
  CHECK(f.apex == Approx(2.25).epsilon(1e-15));
  CHECK(f.accumulation == Approx(6.0).epsilon(1e-15));
}

// Guards the edge cases of predict_rebound_flight: an opening contact without a closing
// acceleration (a = 0 or a > 0) does not return and all its times are +inf; a contact that does not
// open (v = 0 or v < 0) does not fly (all 0), whatever a; e = 1 (lossless) never accumulates
// (+inf) while its single flight is finite; e = 0 accumulates after the one flight.
TEST_CASE("predict_rebound_flight: edge cases", "[rebound]") {
  for (double a : {0.0, 2.0, 1e9}) {
    const ReboundFlight f = predict_rebound_flight(1.5, a, 0.3);
    INFO("a " << a);
    CHECK_FALSE(f.returns);
    CHECK(f.flight == kInf);
    CHECK(f.apex_time == kInf);
    CHECK(f.apex == kInf);
    CHECK(f.accumulation == kInf);
  }
  for (double v : {0.0, -1.0, -1e-12}) {
    for (double a : {-9.81, 0.0, 3.0}) {
      const ReboundFlight f = predict_rebound_flight(v, a, 0.3);
      INFO("v " << v << " a " << a);
      CHECK_FALSE(f.returns);
      CHECK(f.flight == 0.0);
      CHECK(f.apex_time == 0.0);
      CHECK(f.apex == 0.0);
      CHECK(f.accumulation == 0.0);
    }
  }
  const ReboundFlight one = predict_rebound_flight(2.0, -4.0, 1.0);
  CHECK(one.returns);
  CHECK(one.flight == Approx(1.0).epsilon(1e-15));
  CHECK(one.accumulation == kInf);
  const ReboundFlight zero = predict_rebound_flight(2.0, -4.0, 0.0);
  CHECK(zero.accumulation == Approx(zero.flight).epsilon(1e-15));
}

namespace {

/// y = (height, velocity, 0, 0, 0): free fall y0'' = -g; one guard, the height, falling.
struct Ball {
  double g = 9.81;
  void rhs(const State& y, State& dydt, double) const { dydt = State{y[1], -g, 0.0, 0.0, 0.0}; }
  int num_guards() const { return 1; }
  double guard(int, const State& y, double) const { return y[0]; }
  Crossing crossing(int) const { return Crossing::Falling; }
};

struct BounceRun {
  int impacts = 0;
  double t_rest = -1;                 ///< time of the impact that ended the sequence (-1: none)
  double min_height = kInf;           ///< lowest height at any step end or event
  std::vector<double> impact_speeds;  ///< |v| before each impact
  std::vector<double> impact_times;
  /// After each resolved rebound: the first accepted step's end time and height.
  std::vector<double> first_step_end_t, first_step_end_h;
};

/// The simulator's rebound loop on the ball: at each impact v -> -e v; the flight predicted by
/// predict_rebound_flight; if its apex is below h_rest the sequence is over (plastic limit, the
/// ball rests), else restart with the first step ending at the predicted apex.
BounceRun bounce(double h0, double e, double h_rest, bool apex_first_step = true, double t_max = 100.0) {
  const Ball ball;
  IntegratorSettings s;  // the defaults (rel_tol 1e-9, abs_tol 1e-12, event_time_tol 1e-13) but no
  s.max_step = 0;        // max_step, so that the first step after a rebound is the apex step itself
  EventIntegrator integ(s);
  BounceRun r;
  integ.restart(ball, 0.0, State{h0, 0.0, 0.0, 0.0, 0.0});
  bool watch_first = false;
  double t_restart = 0;
  auto observer = [&](double t, const State& y) {
    r.min_height = std::min(r.min_height, y[0]);
    if (watch_first) {
      r.first_step_end_t.push_back(t - t_restart);
      r.first_step_end_h.push_back(y[0]);
      watch_first = false;
    }
  };
  for (int guard = 0; guard < 10000; ++guard) {
    const EventHit hit = integ.advance(ball, t_max, observer);
    if (!hit.found) break;  // fell through the floor unseen (or ran out of time)
    ++r.impacts;
    r.impact_times.push_back(hit.t);
    r.impact_speeds.push_back(-hit.y[1]);
    r.min_height = std::min(r.min_height, hit.y[0]);
    State y = hit.y;
    y[1] = -e * hit.y[1];
    const ReboundFlight f = predict_rebound_flight(y[1], -ball.g, e);
    if (f.returns && f.apex < h_rest) {
      r.t_rest = hit.t;
      break;
    }
    integ.restart(ball, hit.t, y, apex_first_step ? f.apex_time : 0.0);
    t_restart = hit.t;
    watch_first = true;
  }
  return r;
}

/// Closed forms of the ball dropped from rest at h0: the fall t_first = sqrt(2 h0 / g), impact
/// speed v0 = sqrt(2 g h0), rebound k (k >= 1) at speed v_k = e^k v0 with apex e^(2k) h0 and flight
/// 2 v_k / g; the sequence accumulates at t_inf = t_first + 2 v_1 / (g (1 - e)).
struct BallClosedForm {
  double t_first, v0, t_inf;
  int resolved;     ///< rebounds with apex e^(2k) h0 >= h_rest
  double t_rest;    ///< time of impact resolved + 1 (the one whose rebound is below h_rest)
  double collapsed; ///< flight of the first rebound not resolved, 2 e^(resolved+1) v0 / g
};

BallClosedForm closed_form(double h0, double e, double h_rest, double g = 9.81) {
  BallClosedForm c{};
  c.t_first = std::sqrt(2 * h0 / g);
  c.v0 = std::sqrt(2 * g * h0);
  c.t_inf = c.t_first + 2 * e * c.v0 / (g * (1 - e));
  c.resolved = 0;
  while (std::pow(e, 2 * (c.resolved + 1)) * h0 >= h_rest) ++c.resolved;
  c.t_rest = c.t_first;
  for (int k = 1; k <= c.resolved; ++k) c.t_rest += 2 * std::pow(e, k) * c.v0 / g;
  c.collapsed = 2 * std::pow(e, c.resolved + 1) * c.v0 / g;
  return c;
}

}  // namespace

// Guards the end of a Zeno rebound sequence at its plastic limit (docs/model.md 7, rebound
// sequences; what the simulator does with rest_gap) on a bouncing ball through the EventIntegrator:
// the ball comes to rest at the impact whose predicted rebound apex is below h_rest; the number of
// impacts is the closed-form count (resolved rebounds e^(2k) h0 >= h_rest, plus the last impact);
// every impact speed is e^k sqrt(2 g h0); the rest time is short of the closed-form accumulation
// time t_inf by the truncated tail, which is at most (here: exactly) the collapsed flight / (1 - e);
// shrinking h_rest by 100 adds bounces and moves the rest time towards t_inf. The ball never goes
// below the floor by more than 1e-9 h0.
TEST_CASE("bouncing ball: a Zeno sequence ends at its plastic limit near the accumulation time",
          "[rebound][integrator][zeno]") {
  const double h0 = 1.0;
  for (double e : {0.5, 0.8}) {
    for (double h_rest : {1e-6, 1e-8}) {
      const BounceRun r = bounce(h0, e, h_rest);
      const BallClosedForm c = closed_form(h0, e, h_rest);
      INFO("e " << e << " h_rest " << h_rest << ": impacts " << r.impacts << " (closed form " << c.resolved + 1
                << "), rest at " << r.t_rest << " (closed form " << c.t_rest << ", t_inf " << c.t_inf << ")");
      REQUIRE(r.t_rest > 0);
      CHECK(r.impacts == c.resolved + 1);
      CHECK(r.min_height >= -1e-9 * h0);
      for (std::size_t k = 0; k < r.impact_speeds.size(); ++k) {
        INFO("impact " << k);
        CHECK(r.impact_speeds[k] == Approx(std::pow(e, static_cast<double>(k)) * c.v0).epsilon(1e-9));
      }
      CHECK(std::abs(r.t_rest - c.t_rest) <= 1e-10);
      const double tail = c.t_inf - r.t_rest;
      CHECK(tail > 0);
      CHECK(tail <= c.collapsed / (1 - e) * (1 + 1e-9));
      CHECK(tail == Approx(c.collapsed / (1 - e)).epsilon(1e-8));
      // Every resolved rebound's first step ends at its predicted apex, where the ball is highest.
      REQUIRE(r.first_step_end_t.size() == static_cast<std::size_t>(c.resolved));
      for (int k = 1; k <= c.resolved; ++k) {
        const double vk = std::pow(e, k) * c.v0;
        CHECK(r.first_step_end_t[k - 1] == Approx(vk / 9.81).epsilon(1e-9));
        CHECK(r.first_step_end_h[k - 1] == Approx(std::pow(e, 2 * k) * h0).epsilon(1e-6));
      }
    }
    // h_rest / 100: more bounces, closer to t_inf.
    const BounceRun coarse = bounce(h0, e, 1e-6), fine = bounce(h0, e, 1e-8);
    const double t_inf = closed_form(h0, e, 1e-6).t_inf;
    INFO("e " << e << ": rest at " << coarse.t_rest << " (h_rest 1e-6), " << fine.t_rest << " (1e-8); t_inf " << t_inf);
    CHECK(fine.impacts > coarse.impacts);
    CHECK(std::abs(t_inf - fine.t_rest) < std::abs(t_inf - coarse.t_rest));
    CHECK(fine.t_rest > coarse.t_rest);
  }
}

// Guards the apex first step for a tiny rebound (the case the simulator's "a resolved flight's
// first step ends at its apex" is for): a ball dropped from 1 m rebounds to 1e-9 m (e = sqrt(1e-9)),
// a flight of ~29 us after a fall of 0.45 s whose step-size proposal is far longer. The first step
// after the rebound ends at the apex, where the height (1e-9 m) is clearly above the guard's zero
// tolerance and the guard is armed; the return is found (two impacts, the second rebound's apex
// 1e-18 m < h_rest ends the sequence) at the closed-form time, and the ball never goes below
// -1e-9 m (an unseen return would let it fall until t_max).
TEST_CASE("bouncing ball: a tiny rebound is resolved through the apex first step", "[rebound][integrator][zeno]") {
  const double h0 = 1.0, e = std::sqrt(1e-9), h_rest = 1e-12, g = 9.81;
  const BounceRun r = bounce(h0, e, h_rest, true, 2.0);
  const BallClosedForm c = closed_form(h0, e, h_rest);
  INFO("impacts " << r.impacts << " at " << (r.impact_times.empty() ? -1.0 : r.impact_times.back()) << ", min height "
                  << r.min_height);
  REQUIRE(c.resolved == 1);
  CHECK(r.impacts == 2);
  CHECK(r.min_height >= -1e-9);
  REQUIRE(r.first_step_end_t.size() == 1);
  const double v1 = e * c.v0;
  CHECK(r.first_step_end_t[0] == Approx(v1 / g).epsilon(1e-9));
  CHECK(r.first_step_end_h[0] == Approx(1e-9 * h0).epsilon(1e-6));
  REQUIRE(r.impact_times.size() == 2);
  CHECK(r.impact_times[0] == Approx(c.t_first).epsilon(1e-12));
  CHECK(r.impact_times[1] - r.impact_times[0] == Approx(2 * v1 / g).epsilon(1e-6));
  CHECK(r.impact_speeds[1] == Approx(v1).epsilon(1e-6));
  CHECK(r.t_rest == Approx(c.t_rest).epsilon(1e-12));
}
