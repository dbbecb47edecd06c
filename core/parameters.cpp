// Validation of a SimulationInput: the single gate between user input and the physics, so the core
// may assume finite, positive, consistent data. Messages are one line in the form
// "key.path: value V: rule", with key paths spelled as in the input JSON (see io/config_json.h).
#include "core/parameters.h"

#include "core/escapement.h"
#include "core/layout.h"
#include "core/units.h"

#include <charconv>
#include <cmath>
#include <string_view>
#include <utility>

namespace sadfor {
namespace {

/// Shortest round-trip decimal form, so the message shows the value exactly as the user wrote it.
std::string format_number(double v) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

/// Bounds computed from other fields, rounded so the message stays readable.
std::string format_bound(double v) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 6);
  return std::string(buf, res.ptr);
}

std::string quoted(const std::string& s) { return "\"" + s + "\""; }

/// Records the first violated rule; later checks are skipped so the message names the first problem
/// in declaration order (lengths before the geometry that depends on them).
class Checker {
 public:
  bool ok() const { return message_.empty(); }
  const std::string& message() const { return message_; }

  void fail(std::string_view path, const std::string& value, std::string_view rule) {
    if (ok()) message_ = std::string(path) + ": value " + value + ": " + std::string(rule);
  }
  /// A complete "key: value V: rule" line produced elsewhere (core/layout.cpp).
  void fail_line(const std::string& line) {
    if (ok()) message_ = line;
  }

  bool finite(std::string_view path, double v) {
    if (ok() && !std::isfinite(v)) fail(path, format_number(v), "must be finite");
    return ok();
  }
  void positive(std::string_view path, double v) {
    if (finite(path, v) && !(v > 0)) fail(path, format_number(v), "must be > 0");
  }
  void non_negative(std::string_view path, double v) {
    if (finite(path, v) && !(v >= 0)) fail(path, format_number(v), "must be >= 0");
  }
  /// lo < v < hi
  void open(std::string_view path, double v, double lo, double hi) {
    if (finite(path, v) && !(v > lo && v < hi))
      fail(path, format_number(v), "must be in (" + format_number(lo) + ", " + format_number(hi) + ")");
  }
  /// lo <= v <= hi
  void closed(std::string_view path, double v, double lo, double hi) {
    if (finite(path, v) && !(v >= lo && v <= hi))
      fail(path, format_number(v), "must be in [" + format_number(lo) + ", " + format_number(hi) + "]");
  }
  /// lo <= v < hi
  void closed_open(std::string_view path, double v, double lo, double hi) {
    if (finite(path, v) && !(v >= lo && v < hi))
      fail(path, format_number(v), "must be in [" + format_number(lo) + ", " + format_number(hi) + ")");
  }
  /// lo < v <= hi
  void open_closed(std::string_view path, double v, double lo, double hi) {
    if (finite(path, v) && !(v > lo && v <= hi))
      fail(path, format_number(v), "must be in (" + format_number(lo) + ", " + format_number(hi) + "]");
  }
  void at_least(std::string_view path, int v, int lo) {
    if (ok() && v < lo) fail(path, std::to_string(v), "must be >= " + std::to_string(lo));
  }

 private:
  std::string message_;
};

/// One gear's base, pitch and outside radii: each positive and strictly increasing, else the
/// involute profile and the contact ratio are undefined.
void gear_radii(Checker& c, std::string_view base_path, double base, std::string_view pitch_path, double pitch,
                std::string_view outside_path, double outside) {
  c.positive(base_path, base);
  c.positive(pitch_path, pitch);
  c.positive(outside_path, outside);
  if (c.ok() && !(base < pitch))
    c.fail(base_path, format_number(base),
           "must be < " + std::string(pitch_path) + " (" + format_number(pitch) + ")");
  if (c.ok() && !(pitch < outside))
    c.fail(outside_path, format_number(outside),
           "must be > " + std::string(pitch_path) + " (" + format_number(pitch) + ")");
}

/// The deviations of docs/model.md (M9) are finite, and 0 with a given pallet: there they would
/// duplicate the given values, and a tolerance on them would silently stand for one on c_mm.
void check_pallet_deviations(Checker& c, const EscapementDesign& d) {
  const std::pair<const char*, double> deviations[] = {{"design.c_deviation_mm", d.c_deviation_mm},
                                                       {"design.alpha_en_deviation_deg", d.alpha_en_deviation_deg},
                                                       {"design.alpha_ex_deviation_deg", d.alpha_ex_deviation_deg}};
  for (const auto& [path, v] : deviations) {
    if (!c.finite(path, v)) return;
    if (d.has_pallet_angles && v != 0)
      c.fail(path, format_number(v),
             "a deviation applies to a constructed pallet; with design.c_mm, alpha_en_deg and alpha_ex_deg given it must be 0 "
             "(give the built dimension itself)");
  }
}

void check_design(Checker& c, const EscapementDesign& d, const TrainDesign& t) {
  if (d.variant != "V1" && d.variant != "V2" && d.variant != "V3")
    c.fail("design.variant", quoted(d.variant), "must be one of \"V1\", \"V2\", \"V3\"");
  c.positive("design.a_mm", d.a_mm);
  c.positive("design.b_mm", d.b_mm);
  c.positive("design.L_prime_mm", d.L_prime_mm);
  c.open("design.lambda_deg", d.lambda_deg, 60, 130);
  if (d.has_pallet_angles) {
    c.positive("design.c_mm", d.c_mm);
    c.open("design.alpha_en_deg", d.alpha_en_deg, 0, 90);
    c.open("design.alpha_ex_deg", d.alpha_ex_deg, 0, 90);
  }
  check_pallet_deviations(c, d);
  c.at_least("design.n_teeth", d.n_teeth, 6);
  if (c.ok() && d.teeth_between != 0 && (d.teeth_between < 1 || d.teeth_between > d.n_teeth - 2))
    c.fail("design.teeth_between", std::to_string(d.teeth_between),
           "must be 0 (derived from the geometry) or in [1, design.n_teeth - 2] = [1, " +
               std::to_string(d.n_teeth - 2) + "]");
  c.positive("design.face_length_en_mm", d.face_length_en_mm);
  c.positive("design.face_length_ex_mm", d.face_length_ex_mm);
  c.open("design.phi_start_deg", d.phi_start_deg, 90, 180);

  // The pallet pivot journal must stay clear of the wheel's tip circle, whatever the pallet shape.
  c.positive("train.rho_p_mm", t.rho_p_mm);
  if (c.ok() && !(d.b_mm < d.a_mm - t.rho_p_mm))
    c.fail("design.b_mm", format_number(d.b_mm),
           "must be < design.a_mm - train.rho_p_mm = " + format_bound(d.a_mm - t.rho_p_mm) +
               " (the escape wheel would overlap the pallet pivot)");
  // The arm-tip circle (radius c about O_P) must cross the tip circle (radius b about O_S), otherwise
  // the wheel never reaches the pallet or engulfs it.
  if (c.ok() && d.has_pallet_angles) {
    const double lo = std::abs(d.a_mm - d.b_mm);
    const double hi = d.a_mm + d.b_mm;
    if (!(d.c_mm > lo && d.c_mm < hi))
      c.fail("design.c_mm", format_number(d.c_mm),
             "must be in (|design.a_mm - design.b_mm|, design.a_mm + design.b_mm) = (" + format_bound(lo) + ", " +
                 format_bound(hi) + ") (the wheel tips must reach the pallet arm tips)");
  }
}

void check_part(Checker& c, const std::string& name, const PartMass& p) {
  c.positive("train." + name + "_mass_g", p.mass_g);
  c.positive("train." + name + "_inertia_g_mm2", p.inertia_g_mm2);
}

void check_train(Checker& c, const TrainDesign& t) {
  check_part(c, "rotor", t.rotor);
  c.positive("train.rotor_com_mm", t.rotor_com_mm);
  c.open("train.phi_C_deg", t.phi_C_deg, -180, 0);
  c.open("train.working_angle_deg", t.working_angle_deg, 0, 180);
  c.positive("train.rho1_mm", t.rho1_mm);
  check_part(c, "gear2", t.gear2);
  c.positive("train.rho2_mm", t.rho2_mm);
  check_part(c, "wheel", t.wheel);
  c.positive("train.rho3_mm", t.rho3_mm);
  check_part(c, "pallet", t.pallet);
  c.open_closed("train.pallet_inertia_factor", t.pallet_inertia_factor, 0, 2);
  c.non_negative("train.pallet_com_mm", t.pallet_com_mm);
  c.closed("train.pallet_com_angle_deg", t.pallet_com_angle_deg, -360, 360);

  // Fewer than three teeth cannot keep a mesh in contact.
  c.at_least("train.N_G1", t.N_G1, 3);
  c.at_least("train.N_P2", t.N_P2, 3);
  gear_radii(c, "train.R_b1_mm", t.R_b1_mm, "train.R_P1_mm", t.R_P1_mm, "train.R_o1_mm", t.R_o1_mm);
  gear_radii(c, "train.r_b2_mm", t.r_b2_mm, "train.r_p2_mm", t.r_p2_mm, "train.r_o2_mm", t.r_o2_mm);
  c.at_least("train.N_G2", t.N_G2, 3);
  c.at_least("train.N_P3", t.N_P3, 3);
  gear_radii(c, "train.R_b2_mm", t.R_b2_mm, "train.R_P2_mm", t.R_P2_mm, "train.R_o2_mm", t.R_o2_mm);
  gear_radii(c, "train.r_b3_mm", t.r_b3_mm, "train.r_p3_mm", t.r_p3_mm, "train.r_o3_mm", t.r_o3_mm);

  c.positive("train.R1_mm", t.R1_mm);
  c.positive("train.R2_mm", t.R2_mm);
  c.positive("train.R3_mm", t.R3_mm);
  c.positive("train.R4_mm", t.R4_mm);
  if (c.ok() && t.rotor_sense != 1 && t.rotor_sense != -1)
    c.fail("train.rotor_sense", std::to_string(t.rotor_sense), "must be -1 or 1");
  c.closed_open("train.mesh1_phase", t.mesh1_phase, 0, 1);
  c.closed_open("train.mesh2_phase", t.mesh2_phase, 0, 1);
}

bool has_material(const MaterialSet& m, const std::string& name) {
  for (const Material& entry : m.table)
    if (entry.name == name) return true;
  return false;
}

void check_assignment(Checker& c, const MaterialSet& m, const std::string& set_name, const MaterialAssignment& a) {
  const std::pair<const char*, const std::string*> parts[] = {
      {"rotor", &a.rotor}, {"gear2", &a.gear2}, {"wheel", &a.wheel}, {"pallet", &a.pallet}};
  for (const auto& [part, name] : parts) {
    if (!c.ok() || has_material(m, *name)) continue;
    std::string known;
    for (const Material& entry : m.table) known += (known.empty() ? "" : ", ") + entry.name;
    c.fail("materials." + set_name + "." + part, quoted(*name), "must name a material of materials.densities (" + known + ")");
  }
}

void check_materials(Checker& c, const MaterialSet& m) {
  c.closed("materials.rotor_fixed_fraction", m.rotor_fixed_fraction, 0, 1);
  for (const Material& entry : m.table) c.positive("materials.densities." + entry.name, entry.density_g_cm3);
  check_assignment(c, m, "reference", m.reference);
  check_assignment(c, m, "v1", m.v1);
  check_assignment(c, m, "v2", m.v2);
  check_assignment(c, m, "v3", m.v3);
}

void check_model(Checker& c, const ModelOptions& o) {
  c.closed("model.restitution", o.restitution, 0, 1);
  if (c.ok() && o.impact_law != "newton" && o.impact_law != "paper" && o.impact_law != "energetic")
    c.fail("model.impact_law", quoted(o.impact_law), "must be \"newton\", \"paper\" or \"energetic\"");
  c.closed_open("model.mu", o.mu, 0, 1);
  c.closed_open("model.mu1", o.mu1, 0, 1);
  // Static friction is never below kinetic: the kinetic coefficient is the lower bound (S1).
  if (o.mu_static) c.closed_open("model.mu_static", *o.mu_static, o.mu, 1);
  if (o.mu1_static) c.closed_open("model.mu1_static", *o.mu1_static, o.mu1, 1);
  if (c.ok() && o.integrator != "dopri5" && o.integrator != "rk4")
    c.fail("model.integrator", quoted(o.integrator), "must be \"dopri5\" or \"rk4\"");
  c.open_closed("model.rel_tol", o.rel_tol, 0, 1e-2);
  c.positive("model.abs_tol", o.abs_tol);
  c.open_closed("model.rk4_step", o.rk4_step, 0, 0.1);
  c.positive("model.rest_gap_nm", o.rest_gap_nm);
  c.at_least("model.max_rebounds", o.max_rebounds, 0);
  c.at_least("model.max_events", o.max_events, 1);
  c.positive("model.max_revolutions", o.max_revolutions);
}

void check_launch(Checker& c, const LaunchConditions& l) {
  c.positive("launch.spin_rpm", l.spin_rpm);
  c.positive("launch.muzzle_velocity_mps", l.muzzle_velocity_mps);
  c.non_negative("launch.caliber_mm", l.caliber_mm);
}

/// The constructed pallet (with its deviations, (M9)) must reach the wheel and have its surface
/// angles in (0, 90) deg, as a given one must. A violation is charged to the deviation when the
/// construction alone passes, else to lambda (the construction with L').
void check_constructed_pallet(Checker& c, const EscapementDesign& d) {
  const PalletConstruction bare = construct_pallet(d.lambda_deg, d.L_prime_mm);
  const ResolvedPallet p = resolved_pallet(d);
  const double lo = std::abs(d.a_mm - d.b_mm), hi = d.a_mm + d.b_mm;
  const std::string pallet = "the pallet constructed with design.L_prime_mm = " + format_number(d.L_prime_mm) +
                             (p.c_mm != bare.c_mm || p.alpha_en_deg != bare.alpha_en_deg || p.alpha_ex_deg != bare.alpha_ex_deg
                                  ? " and its deviations"
                                  : "");
  auto fail = [&](bool bare_ok, const char* deviation, double value, const std::string& rule) {
    if (bare_ok && value != 0) c.fail(deviation, format_number(value), pallet + " " + rule);
    else c.fail("design.lambda_deg", format_number(d.lambda_deg), pallet + " " + rule);
  };
  auto inside = [](double v, double a, double b) { return v > a && v < b; };
  if (!inside(p.c_mm, lo, hi)) {
    fail(inside(bare.c_mm, lo, hi), "design.c_deviation_mm", d.c_deviation_mm,
         "has c = " + format_bound(p.c_mm) + " mm outside (" + format_bound(lo) + ", " + format_bound(hi) +
             "): the wheel tips cannot reach the arm tips");
  } else if (!inside(p.alpha_ex_deg, 0, 90)) {
    fail(inside(bare.alpha_ex_deg, 0, 90), "design.alpha_ex_deviation_deg", d.alpha_ex_deviation_deg,
         "has the exit-surface angle " + format_bound(p.alpha_ex_deg) + " deg: it must be in (0, 90)");
  } else if (!inside(p.alpha_en_deg, 0, 90)) {
    fail(inside(bare.alpha_en_deg, 0, 90), "design.alpha_en_deviation_deg", d.alpha_en_deviation_deg,
         "has the entrance-surface angle " + format_bound(p.alpha_en_deg) + " deg: it must be in (0, 90)");
  }
}

}  // namespace

// Geometry that only the resolved model can judge: the plate layout must close, a constructed
// pallet must reach the wheel like a given one, and the engaged tooth must start on the entrance face.
void check_geometry(Checker& c, const SimulationInput& in) {
  if (!c.ok()) return;
  const std::string layout = check_layout(in.train, in.design.a_mm);
  if (!layout.empty()) {
    c.fail_line(layout);
    return;
  }
  const EscapementDesign& d = in.design;
  if (!d.has_pallet_angles) {
    check_constructed_pallet(c, d);
    if (!c.ok()) return;
  }
  const EscapementGeometry g = make_escapement(d);
  // The wheel reaches the arm tips here (checked above), so the two crossings exist.
  if (d.teeth_between != 0 && d.teeth_between != tooth_pitches_between(g)) {
    c.fail("design.teeth_between", std::to_string(d.teeth_between),
           "must equal " + std::to_string(tooth_pitches_between(g)) +
               ", the whole tooth pitches between the crossings of the tip circle with the arm-tip circle (" +
               format_bound(2.0 * tip_crossing_half_angle(g) / units::deg) + " deg for this geometry), or be 0 to derive it");
    return;
  }
  const Constraint k = solve_constraint(g, Surface::Entrance, g.phi_start);
  if (!k.valid || !(k.contact.g > 0 && k.contact.g < g.face_en)) {
    c.fail("design.phi_start_deg", format_number(d.phi_start_deg),
           "the engaged tooth must start on the entrance surface (contact position " +
               (k.valid ? format_bound(k.contact.g * 1e3) + " mm" : std::string("undefined")) + ", face length " +
               format_bound(d.face_length_en_mm) + " mm)");
    return;
  }
  // No other tooth may start inside an arm's solid (docs/model.md 9.6): the contact invariant must
  // hold at t = 0, or the run would report as a dynamic failure what is an impossible drawing.
  // Teeth in the simulator's candidate sectors (95-185 deg entrance, 175-265 deg exit). Bounded:
  // a wheel of more than kMaxCheckedTeeth teeth is left to the plausibility range of n_teeth.
  constexpr int kMaxCheckedTeeth = 1000;
  for (int j = 1; j < g.n_teeth && g.n_teeth <= kMaxCheckedTeeth; ++j) {
    const double tip = std::remainder(g.phi_start + j * g.pitch - units::pi, 2 * units::pi) + units::pi;
    for (Surface s : {Surface::Entrance, Surface::Exit}) {
      double lo = 0, hi = 0;
      candidate_sector(s, lo, hi);
      if (tip < lo || tip > hi) continue;
      const double depth = penetration_depth(g, s, tip, k.psi);
      if (depth > 1e-9 * g.b) {
        c.fail("design.phi_start_deg", format_number(d.phi_start_deg),
               "at the start the tooth " + std::to_string(j) + (j == 1 ? " pitch" : " pitches") + " ahead of the engaged one lies " +
                   format_bound(depth * 1e6) + " um inside the " + to_string(s) +
                   " arm (the wheel and the pallet overlap: change the geometry or the start angle)");
        return;
      }
    }
  }
}

std::string validate(const SimulationInput& in) {
  Checker c;
  check_design(c, in.design, in.train);
  check_train(c, in.train);
  check_materials(c, in.materials);
  check_model(c, in.model);
  check_launch(c, in.launch);
  check_geometry(c, in);
  return c.message();
}

}  // namespace sadfor
