// The hybrid run: the event loop and the reset handler of each event kind (docs/model.md 9).
#include "core/hybrid/hybrid_run.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/hybrid/contact_invariant.h"
#include "core/hybrid/engagement_margin.h"
#include "core/hybrid/evaluation_cache.h"
#include "core/hybrid/impact_transition.h"
#include "core/hybrid/mode_system.h"
#include "core/hybrid/passage_ledger.h"
#include "core/hybrid/restart_memory.h"
#include "core/units.h"

namespace sadfor::hybrid {
namespace {

using units::deg;
using units::pi;

IntegratorSettings integrator_settings(const ModelOptions& mo, Rk4EventLocation rk4_events) {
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

Phase phase_of(const Branch& br) {
  if (!br.coupled) return Phase::Free;
  switch (br.surface) {
    case Surface::Entrance: return Phase::EntranceCoupled;
    case Surface::Exit: return Phase::ExitCoupled;
    case Surface::EntranceEnd: return Phase::EntranceEndCoupled;
    case Surface::ExitEnd: return Phase::ExitEndCoupled;
  }
  return Phase::Free;
}

/// The part of a Penetration guard a tip crossed (penetration_guard's components).
enum PenetrationPart { kThroughFace = 0, kThroughArmTip = 1, kBeyondFarEnd = 2 };

class HybridRun {
 public:
  HybridRun(const SimulationInput& in, const RunOptions& opt)
      : in_(in), opt_(opt), m_(make_model(in)), m_static_(static_model(m_, in.model)),
        static_differs_(m_static_.mu != m_.mu || m_static_.mu1 != m_.mu1), w_(in.launch.spin_rpm * units::rpm),
        integ_(integrator_settings(in.model, opt.rk4_events)) {
    for (int j = 0; j < m_.esc.n_teeth; ++j) {
      tooth_cos_.push_back(std::cos(j * m_.esc.pitch));
      tooth_sin_.push_back(std::sin(j * m_.esc.pitch));
    }
  }

  SimulationResult run();

 private:
  /// What an event's handler leaves: the run goes on from the reset state, the next segment's first
  /// step given (0: keep the integrator's proposal), or it has ended (res_ holds the outcome).
  struct Next {
    bool ended = false;
    double first_step = 0;
  };
  Next stop(RunStatus st, const std::string& msg, double tau, const State& y) {
    finish(st, msg, tau, y);
    return {true, 0};
  }

  // The mode: its system, the branch's entry into coupled and free motion, motion from rest.
  void make_system(const State& y, ModeSystem& s);
  Kinematics kin(const State& y) const { return kinematics_of(y, w_); }
  /// The dynamics at y, recorded for the next restart (evaluate_at_event).
  Dynamics eval(const Branch& br, const State& y) { return evaluate_at_event(m_, br, w_, y, last_, event_eval_); }
  /// Direction the train takes from rest (phidot = 0): +1, -1, or 0 when static friction holds it (S2).
  int start_direction(Branch br, const State& y);
  /// The acceleration from rest under the static coefficients (S2): the run's own evaluation
  /// when they equal the kinetic ones.
  Dynamics eval_at_rest(const Branch& br, const State& y) {
    return static_differs_ ? evaluate(m_static_, br, kin(y), w_) : eval(br, y);
  }
  int pallet_start_direction(Branch br, const State& y);
  void enter_coupled(Surface s, int tooth, State& y);
  void enter_free(State& y);
  bool start(State& y);

  // The observer, at every step end and event.
  void observe(double tau, const State& y);
  double deepest_penetration_at(double tau, const State& y, int& tooth, Surface& arm);

  // The loop's checks after a segment, and the handler of each event kind.
  Next after_segment(const EventHit& hit, const ModeSystem& sys, double tau, State& y);
  Next on_event(const GuardSpec& gs, int companion, double tau, State& y);
  Next on_arming(double tau, const State& y) { return stop(RunStatus::Armed, "armed", tau, y); }
  /// The branch follows from the arc (dynamics.cpp); the stop only splits the step.
  Next on_mesh_boundary() { return {}; }
  Next on_train_stop(double tau, State& y);
  Next on_pallet_stop(State& y);
  /// The tip left the face over the arm tip (FaceEnd) or the normal force vanished (Separation).
  Next on_contact_end(State& y) {
    enter_free(y);
    return {};
  }
  Next on_face_far(double tau, const State& y);
  Next on_slide_flip() {
    br_.slide = -br_.slide;
    return {};
  }
  Next on_lever_flip() {
    br_.lever = -br_.lever;
    return {};
  }
  Next on_wedge(double tau, const State& y);
  Next on_penetration(const GuardSpec& gs, int companion, double tau, State& y);
  /// The free mode's candidate teeth are renewed by the restart itself.
  Next on_refresh() { return {}; }

  // The impact (docs/model.md 7) and its parts.
  Next second_contact(const GuardSpec& gs, int part, double tau, const State& y);
  Next on_impact(Surface s, int tooth, double tau, State& y);
  void end_rebound_sequence_if_over(Surface s, int tooth, const State& y, ImpactInput& ii, ImpactOutput& io,
                                    bool& plastic, double& apex_tau);
  void apply_impact(Surface s, int tooth, double tau, const SurfaceContact& sc, const ImpactInput& ii,
                    const ImpactOutput& io, bool keeps_contact, State& y);
  bool branch_after_impact(bool keeps_contact, State& y);
  /// The gap rate (per omega b) and gap acceleration (per omega^2 b) of tooth `tooth` against
  /// surface s in free motion at y (after an impact: the rebound flight's start, (E6)).
  void free_gap_motion(Surface s, int tooth, const State& y, double& rate, double& accel);

  void finish(RunStatus st, const std::string& msg, double tau, const State& y);
  SimulationResult done();

  const SimulationInput& in_;
  RunOptions opt_;
  Model m_;
  Model m_static_;  ///< m_ with the static friction coefficients, for the checks at rest (S2)
  bool static_differs_;
  double w_;
  EventIntegrator integ_;
  std::vector<double> tooth_cos_, tooth_sin_;
  /// The discrete state of the current mode.
  Branch br_;
  SimulationResult res_;
  double psi0_ = 0;
  double impact_loss_ = 0;
  /// Memos of evaluations (evaluation_cache.h, GuardMemo): written by the steps' right-hand sides,
  /// the guards and eval, read by the observer and the restarts.
  LastEvaluation last_;
  EventEvaluation event_eval_;
  GuardMemo guard_memo_;
  /// The mode object deepest_penetration_at evaluates the tip geometry with (no guards; only its
  /// branch and tables are set): kept so that its guard table is not built at every sample.
  ModeSystem probe_{};
  const ModeSystem* current_ = nullptr;
  long modes_ = 0;  ///< modes built so far (ModeSystem::mode_id)
  long observed_steps_ = 0;  ///< accepted steps seen by observe (RunOptions::poll)
  ContactInvariant invariant_;
  PassageLedger ledger_;
  EngagementMargin margin_;
  ReboundCount rebounds_;
  RestartMemory restarts_;
};

void HybridRun::make_system(const State& y, ModeSystem& s) {
  s.m = &m_;
  s.br = br_;
  s.w = w_;
  s.phi_ref = y[0];
  s.tooth_cos = tooth_cos_.data();
  s.tooth_sin = tooth_sin_.data();
  s.last = &last_;
  s.event = &event_eval_;
  s.memo = &guard_memo_;
  s.mode_id = ++modes_;
  add_guards(s, y);
}

int HybridRun::start_direction(Branch br, const State& y) {
  br.dir_train = 1;
  if (eval_at_rest(br, y).phidd > 0) return 1;
  br.dir_train = -1;
  if (eval_at_rest(br, y).phidd < 0) return -1;
  return 0;
}

int HybridRun::pallet_start_direction(Branch br, const State& y) {
  br.dir_pallet = 1;
  if (eval_at_rest(br, y).psidd > 0) return 1;
  br.dir_pallet = -1;
  if (eval_at_rest(br, y).psidd < 0) return -1;
  return 0;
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

/// The start: tooth 0 engaged on the entrance face at phi0, at rest. False (the run ended as
/// stalled) when the drive cannot start the train.
bool HybridRun::start(State& y) {
  const EscapementGeometry& E = m_.esc;
  y = State{};
  y[0] = m_.phi0;
  br_ = Branch{};
  enter_coupled(Surface::Entrance, 0, y);
  psi0_ = y[2];
  // Exit crossing of the tip circle (radius b about O_S) with the arm-tip circle (radius c about O_P).
  // The tip circle meets the arm-tip circle at pi -+ acos((a^2 + b^2 - c^2) / (2ab)) (the point of
  // the wheel nearest the pallet is phi = pi); the exit crossing is the later one.
  ledger_ = PassageLedger(E.pitch, pi + tip_crossing_half_angle(E), y[0]);
  const int d0 = start_direction(br_, y);
  if (d0 <= 0) {
    finish(RunStatus::Stalled, "the centrifugal drive cannot overcome static friction at the start", 0, y);
    return false;
  }
  br_.dir_train = d0;
  invariant_ = ContactInvariant(penetration_tolerance(E.b, in_.model, opt_.rk4_events));
  return true;
}

void HybridRun::observe(double tau, const State& y) {
  // Called after every accepted step: the poll's and the cancel flag's one check (RunOptions).
  if (opt_.poll && ++observed_steps_ % RunOptions::kPollSteps == 0) opt_.poll();
  if (opt_.cancel != nullptr && opt_.cancel->load(std::memory_order_relaxed)) throw SimulationCancelled();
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
  const double depth = deepest_penetration_at(tau, y, tooth, arm);
  invariant_.record(tau, depth, tooth, arm);
  if (opt_.record_history) {
    const double psi = br_.coupled ? solve_constraint(m_.esc, br_.surface, y[0] + br_.tooth * m_.esc.pitch).psi : y[2];
    const double psid = br_.coupled ? d.dpsi * y[1] * w_ : y[3] * w_;
    res_.history.push_back(HistoryRow{tau / w_, y[0], y[1] * w_, psi, psid, y[0] - m_.phi0, d.F12, d.F23, d.Pn,
                                      phase_of(br_), br_.coupled ? br_.tooth : -1, depth * 1e3});
  }
}

double HybridRun::deepest_penetration_at(double tau, const State& y, int& tooth, Surface& arm) {
  probe_.m = &m_;
  probe_.br = br_;
  probe_.w = w_;
  probe_.tooth_cos = tooth_cos_.data();
  probe_.tooth_sin = tooth_sin_.data();
  return deepest_penetration(probe_, current_, guard_memo_, y, tooth, arm, &margin_, tau / w_);
}

SimulationResult HybridRun::run() {
  State y{};
  if (!start(y)) return res_;
  double tau = 0;
  const double tau_end = in_.model.max_revolutions * 2.0 * pi;
  auto obs = [this](double t, const State& s) { observe(t, s); };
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
      finish(RunStatus::Jam, os.str(), integ_.t(), integ_.y());
      return done();
    }
    tau = hit.t;
    y = hit.y;
    const Next next = after_segment(hit, sys, tau, y);
    if (next.ended) return done();
    make_system(y, sys);
    integ_.restart(sys, tau, y, next.first_step);
  }
}

/// The checks every segment end passes before its event is handled: the contact invariant, the
/// time and event limits, and the teeth that left the pallet meanwhile.
HybridRun::Next HybridRun::after_segment(const EventHit& hit, const ModeSystem& sys, double tau, State& y) {
  const EscapementGeometry& E = m_.esc;
  if (invariant_.violated())
    return stop(RunStatus::Penetration, invariant_.message(E.n_teeth, w_), invariant_.violation().tau, y);
  if (!hit.found) return stop(RunStatus::TimeLimit, "time limit reached before arming", tau, y);
  if (++res_.events > in_.model.max_events)
    return stop(RunStatus::EventLimit, "event limit reached before arming", tau, y);
  const GuardSpec gs = sys.g[hit.guard];
  restarts_.end(integ_.first_step_proposal());
  if (const auto skip = ledger_.advance(y[0], tau / w_, in_.model.stop_on_tooth_skip, &margin_)) {
    std::ostringstream os;
    os << tooth_name(skip->tooth, E.n_teeth) << " left the pallet without touching the " << describe(skip->untouched);
    return stop(RunStatus::ToothSkip, os.str(), tau, y);
  }
  return on_event(gs, hit.companion, tau, y);
}

/// Each event kind's reset handler (the guard's kind names its event, mode_system.h).
HybridRun::Next HybridRun::on_event(const GuardSpec& gs, int companion, double tau, State& y) {
  switch (gs.kind) {
    case GuardKind::Arming: return on_arming(tau, y);
    case GuardKind::MeshHandOver:
    case GuardKind::MeshPitch: return on_mesh_boundary();
    case GuardKind::TrainStop: return on_train_stop(tau, y);
    case GuardKind::PalletStop: return on_pallet_stop(y);
    case GuardKind::FaceEnd:
    case GuardKind::Separation: return on_contact_end(y);
    case GuardKind::FaceFar: return on_face_far(tau, y);
    case GuardKind::SlideFlip: return on_slide_flip();
    case GuardKind::LeverFlip: return on_lever_flip();
    case GuardKind::Wedge: return on_wedge(tau, y);
    case GuardKind::Penetration: return on_penetration(gs, companion, tau, y);
    case GuardKind::Refresh: return on_refresh();
  }
  return {};
}

HybridRun::Next HybridRun::on_train_stop(double tau, State& y) {
  y[1] = 0;
  if (br_.coupled) y[3] = 0;
  const int d = start_direction(br_, y);
  if (d == 0) return stop(RunStatus::Stalled, "the train came to rest and friction holds it", tau, y);
  br_.dir_train = d;
  const SegmentClass c = br_.coupled ? SegmentClass::TrainStopCoupled : SegmentClass::TrainStopFree;
  return {false, restarts_.begin(c, br_.surface)};
}

HybridRun::Next HybridRun::on_pallet_stop(State& y) {
  y[3] = 0;
  br_.dir_pallet = pallet_start_direction(br_, y);
  return {};
}

HybridRun::Next HybridRun::on_face_far(double tau, const State& y) {
  std::ostringstream os;
  os << tooth_name(br_.tooth, m_.esc.n_teeth) << " slid along the " << describe(br_.surface)
     << " into the pallet body at its far end (a lock)";
  return stop(RunStatus::Jam, os.str(), tau, y);
}

HybridRun::Next HybridRun::on_wedge(double tau, const State& y) {
  std::ostringstream os;
  os << tooth_name(br_.tooth, m_.esc.n_teeth) << " wedges against the " << describe(br_.surface)
     << " (the contact normal passes through the pallet pivot: a lock)";
  return stop(RunStatus::Jam, os.str(), tau, y);
}

HybridRun::Next HybridRun::on_penetration(const GuardSpec& gs, int companion, double tau, State& y) {
  const EscapementGeometry& E = m_.esc;
  // Which line the tip crossed: the part whose crossing revealed the event, else the active part at
  // the event (through the face: impact; through the arm-tip line or beyond the far end: jam).
  int part = companion;
  if (part < 0) {
    const double psi = br_.coupled ? solve_constraint(E, br_.surface, y[0] + br_.tooth * E.pitch).psi : y[2];
    penetration_guard(E, gs.surface, y[0] + gs.tooth * E.pitch, psi, &part);
  }
  if (br_.coupled) return second_contact(gs, part, tau, y);
  if (part == kBeyondFarEnd) {
    std::ostringstream os;
    os << tooth_name(gs.tooth, E.n_teeth) << " struck the pallet body beyond the far end of the "
       << describe(gs.surface) << " (a lock)";
    return stop(RunStatus::Jam, os.str(), tau, y);
  }
  // Through the working face an impact on it; through the arm-tip line an impact on the arm's end
  // face, a corner contact with the end face's own normal (2.6).
  return on_impact(part == kThroughArmTip ? end_of(gs.surface) : gs.surface, gs.tooth, tau, y);
}

/// A second contact while one is held. On a working face the pallet is then caught between two
/// teeth, a lock; on an arm's end face it is a double contact that the model, which resolves one
/// contact at a time, does not follow: the run stops there as a jam.
HybridRun::Next HybridRun::second_contact(const GuardSpec& gs, int part, double tau, const State& y) {
  const int n = m_.esc.n_teeth;
  std::ostringstream os;
  os << tooth_name(gs.tooth, n) << " struck the ";
  if (part == kThroughArmTip)
    os << describe(end_of(gs.surface));
  else if (part == kBeyondFarEnd)
    os << "pallet body beyond the far end of the " << describe(gs.surface);
  else
    os << describe(gs.surface);
  os << " while " << tooth_name(br_.tooth, n) << " is engaged on the " << describe(br_.surface)
     << (part == kThroughArmTip ? " (two teeth in contact at once, not resolved by the model: stopped as a jam)"
                                : " (two teeth interfere: a lock)");
  return stop(RunStatus::Jam, os.str(), tau, y);
}

HybridRun::Next HybridRun::on_impact(Surface s, int tooth, double tau, State& y) {
  rebounds_.strike(s, tooth);
  const EscapementGeometry& E = m_.esc;
  const SurfaceContact sc = surface_contact(E, s, y[0] + tooth * E.pitch, y[2]);
  margin_.catch_at(s, tooth, sc, tau / w_);
  ImpactInput ii = impact_input(m_, s, sc, y, w_, in_.model.mu1);
  const ImpactLaw law = impact_law_for(in_.model, rebounds_.count());
  ii.e = law.e;
  ImpactOutput io;
  try {
    io = law.paper ? resolve_impact_paper(ii) : resolve_rebounding(law, ii);
  } catch (const std::domain_error& e) {
    return stop(RunStatus::Jam, e.what(), tau, y);  // a self-locking contact under the energetic law (7, (I8))
  }
  bool plastic = law.plastic;
  double apex_tau = 0;  // a rebound the integrator must see: the time from the impact to its apex
  if (!law.paper && !plastic) end_rebound_sequence_if_over(s, tooth, y, ii, io, plastic, apex_tau);
  const bool keeps_contact = law.paper || plastic;
  apply_impact(s, tooth, tau, sc, ii, io, keeps_contact, y);
  if (!branch_after_impact(keeps_contact, y))
    return stop(RunStatus::Stalled, "the drive cannot overcome friction after the impact", tau, y);
  double first_step = restarts_.begin(br_.coupled ? SegmentClass::ImpactThenCoupled : SegmentClass::ImpactThenFree, s);
  // A rebound's first step ends no later than its flight's apex, where the struck contact's guard
  // is clearly positive and armed, however slow the rebound (7, rebound sequences).
  if (apex_tau > 0 && (first_step == 0 || first_step > apex_tau)) first_step = apex_tau;
  return {false, first_step};
}

/// A rebound (Newton's or the energetic law): the flight after it, from the gap rate and the free-motion gap acceleration
/// just after it (docs/model.md 7). A flight the integrator cannot resolve ends the rebound
/// sequence with its limit, the plastic impact (io, ii.e and plastic become those); a returning
/// flight it resolves sets apex_tau.
void HybridRun::end_rebound_sequence_if_over(Surface s, int tooth, const State& y, ImpactInput& ii, ImpactOutput& io,
                                             bool& plastic, double& apex_tau) {
  State yr = y;
  yr[1] = io.phidot / w_;
  yr[3] = io.psidot / w_;
  double rate = 0, accel = 0;
  free_gap_motion(s, tooth, yr, rate, accel);
  const ReboundFlight f = predict_rebound_flight(rate, accel, ii.e);
  if (rebound_sequence_over(rate, f, m_.esc.b, in_.model)) {
    plastic = true;
    ii.e = 0.0;
    io = resolve_rebounding(impact_law_for(in_.model, rebounds_.count()), ii);
  } else if (f.returns) {
    apex_tau = f.apex_time;
  }
}

/// The jump of the state, the counts, the ledger, the energy and the log entry of an impact.
void HybridRun::apply_impact(Surface s, int tooth, double tau, const SurfaceContact& sc, const ImpactInput& ii,
                             const ImpactOutput& io, bool keeps_contact, State& y) {
  ++res_.impacts;
  y[1] = snap_zero(io.phidot / w_);
  y[3] = snap_zero(io.psidot / w_);
  // Only a working face regulates the tooth; a strike on an arm's end does not (9.3).
  if (is_end_face(s))
    ++res_.end_face_impacts;
  else
    ledger_.touch(s, tooth);
  double lost = io.energy_lost;
  if (keeps_contact) {
    rebounds_.settled();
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
}

/// The branch after an impact: coupled (unless the contact would be tensile at once) or a rebound's
/// free flight. False when the train cannot move on from a coupled impact that stopped it.
bool HybridRun::branch_after_impact(bool keeps_contact, State& y) {
  if (keeps_contact) {
    const int d = y[1] > 0 ? 1 : (y[1] < 0 ? -1 : start_direction(br_, y));
    if (d == 0) return false;
    br_.dir_train = d;
    if (eval(br_, y).Pn < 0) enter_free(y);  // contact would be tensile: the bodies separate at once
  } else {
    rebounds_.rebounded();
    br_.coupled = false;
    br_.dir_pallet = y[3] > 0 ? 1 : (y[3] < 0 ? -1 : pallet_start_direction(br_, y));
    const int d = y[1] > 0 ? 1 : (y[1] < 0 ? -1 : start_direction(br_, y));
    br_.dir_train = d == 0 ? 1 : d;
  }
  return true;
}

void HybridRun::free_gap_motion(Surface s, int tooth, const State& y, double& rate, double& accel) {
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

void HybridRun::finish(RunStatus st, const std::string& msg, double tau, const State& y) {
  SimulationResult& r = res_;
  r.status = st;
  r.message = msg;
  r.cycles = ledger_.cycles();
  r.tooth_skips = ledger_.skips();
  r.first_skip_time_s = ledger_.first_skip_time_s();
  r.first_skip_cycle = ledger_.first_skip_cycle();
  r.max_penetration_mm = invariant_.max_depth_mm();
  r.penetration_tol_mm = invariant_.tolerance_m() * 1e3;
  if (const auto m = margin_.engagement()) {
    r.engagement_margin_mm = m->value_m * 1e3;
    r.engagement_margin_tooth = m->tooth;
    r.engagement_margin_time_s = m->t_s;
    r.engagement_margin_arm = to_string(m->arm);
  }
  if (const auto c = margin_.double_contact()) {
    r.double_contact_clearance_mm = c->value_m * 1e3;
    r.double_contact_clearance_tooth = c->tooth;
    r.double_contact_clearance_time_s = c->t_s;
    r.double_contact_clearance_arm = to_string(c->arm);
  }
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

SimulationResult HybridRun::done() {
  res_.steps = static_cast<int>(integ_.stats().steps);
  res_.rejected_steps = static_cast<int>(integ_.stats().rejected);
  res_.rhs_evals = integ_.stats().rhs_evals;
  return res_;
}

}  // namespace

SimulationResult run_hybrid(const SimulationInput& in, const RunOptions& opt) {
  HybridRun run(in, opt);
  return run.run();
}

}  // namespace sadfor::hybrid
