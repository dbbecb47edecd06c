// The JSON <-> SimulationInput mapping, --set overrides, and validate().
#include <catch2/catch.hpp>

#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "core/parameters.h"
#include "io/config_json.h"

using nlohmann::json;
using sadfor::SimulationInput;
using sadfor::validate;
using sadfor::app::add_pallet_deviation_keys;
using sadfor::app::apply_override;
using sadfor::app::default_input_json;
using sadfor::app::input_from_json;
using sadfor::app::input_to_json;
using sadfor::app::InputError;

namespace {

/// The message of the InputError thrown by f, or "" when none is thrown.
template <class F>
std::string input_error(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

SimulationInput parse_with(const std::string& set) {
  json doc = default_input_json();
  apply_override(doc, set);
  return input_from_json(doc);
}

/// validate() of the default input with one override applied.
std::string validate_with(const std::string& set) { return validate(parse_with(set)); }

bool starts_with(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }

}  // namespace

TEST_CASE("the default document maps to the struct defaults with a constructed pallet") {
  const SimulationInput d = input_from_json(default_input_json());
  const SimulationInput s;
  CHECK_FALSE(d.design.has_pallet_angles);
  CHECK(d.design.variant == "V2");
  CHECK(d.design.a_mm == s.design.a_mm);
  CHECK(d.design.b_mm == s.design.b_mm);
  CHECK(d.design.lambda_deg == 94.574);
  CHECK(d.design.L_prime_mm == 2.30);
  CHECK(d.design.n_teeth == s.design.n_teeth);
  CHECK(d.design.phi_start_deg == s.design.phi_start_deg);
  CHECK(d.train.rotor.mass_g == s.train.rotor.mass_g);
  CHECK(d.train.pallet.inertia_g_mm2 == s.train.pallet.inertia_g_mm2);
  CHECK(d.train.r_o3_mm == s.train.r_o3_mm);
  CHECK(d.train.rotor_inertia_about_com == s.train.rotor_inertia_about_com);
  CHECK(d.train.rotor_sense == s.train.rotor_sense);
  CHECK(d.materials.table[3].density_g_cm3 == s.materials.table[3].density_g_cm3);
  CHECK(d.materials.v3.rotor == s.materials.v3.rotor);
  CHECK(d.materials.rotor_fixed_fraction == s.materials.rotor_fixed_fraction);
  CHECK(d.model.restitution == 0.0);
  CHECK(d.model.integrator == "dopri5");
  CHECK(d.model.max_events == s.model.max_events);
  CHECK(d.launch.spin_rpm == 3200.0);
  CHECK(d.launch.muzzle_velocity_mps == 207.0);
  CHECK(d.launch.caliber_mm == 0.0);
  CHECK(validate(d).empty());
  // The whole document equals the echo of a default-constructed input.
  CHECK(default_input_json() == input_to_json(SimulationInput{}));
}

TEST_CASE("a minimal document with the three required objects gives the defaults") {
  const json doc = {{"design", json::object()}, {"model", json::object()}, {"launch", json::object()}};
  CHECK(input_to_json(input_from_json(doc)) == default_input_json());
}

TEST_CASE("the document has the expected keys in every section") {
  SimulationInput in;
  in.design.has_pallet_angles = true;
  const json doc = input_to_json(in);
  CHECK(doc.size() == 5);
  CHECK(doc.at("design").size() == 13);
  CHECK(doc.at("train").size() == 44);
  CHECK(doc.at("model").size() == 13);
  CHECK(doc.at("model").at("impact_law") == "newton");
  CHECK(doc.at("launch").size() == 3);
  CHECK(doc.at("materials").size() == 6);
  CHECK(doc.at("materials").at("densities").size() == 4);
  CHECK(doc.at("train").contains("pallet_inertia_g_mm2"));
  CHECK(doc.at("train").contains("rotor_mass_g"));
  CHECK(doc.at("materials").at("v1").at("wheel") == "zinc_alloy");
  // Without given pallet angles they are not echoed: the core constructs them.
  const json constructed = default_input_json();
  CHECK_FALSE(constructed.at("design").contains("c_mm"));
  CHECK_FALSE(constructed.at("design").contains("alpha_en_deg"));
  CHECK_FALSE(constructed.at("design").contains("alpha_ex_deg"));
}

TEST_CASE("round trip input_to_json -> input_from_json keeps every value") {
  SimulationInput in;
  in.design.variant = "V3";
  in.design.b_mm = 4.2;
  in.design.has_pallet_angles = true;
  in.design.c_mm = 3.1;
  in.design.alpha_en_deg = 41.5;
  in.design.alpha_ex_deg = 29.0;
  in.design.n_teeth = 24;
  in.train.rotor.inertia_g_mm2 = 0.9;
  in.train.mirror_pallet = true;
  in.train.rotor_sense = -1;
  in.train.mesh2_phase = 0.25;
  in.materials.table[1].density_g_cm3 = 1.6;
  in.materials.v2.gear2 = "noryl_gf";
  in.materials.rotor_fixed_fraction = 0.3;
  in.model.integrator = "rk4";
  in.model.rk4_step = 1e-3;
  in.model.max_rebounds = 7;
  in.launch.caliber_mm = 40;

  const json doc = input_to_json(in);
  const SimulationInput back = input_from_json(doc);
  CHECK(input_to_json(back) == doc);
  CHECK(back.design.variant == "V3");
  CHECK(back.design.b_mm == 4.2);
  CHECK(back.design.has_pallet_angles);
  CHECK(back.design.c_mm == 3.1);
  CHECK(back.design.alpha_en_deg == 41.5);
  CHECK(back.design.alpha_ex_deg == 29.0);
  CHECK(back.design.n_teeth == 24);
  CHECK(back.train.rotor.inertia_g_mm2 == 0.9);
  CHECK(back.train.mirror_pallet);
  CHECK(back.train.rotor_sense == -1);
  CHECK(back.train.mesh2_phase == 0.25);
  CHECK(back.materials.table[1].density_g_cm3 == 1.6);
  CHECK(back.materials.v2.gear2 == "noryl_gf");
  CHECK(back.materials.rotor_fixed_fraction == 0.3);
  CHECK(back.model.integrator == "rk4");
  CHECK(back.model.rk4_step == 1e-3);
  CHECK(back.model.max_rebounds == 7);
  CHECK(back.launch.caliber_mm == 40);
}

TEST_CASE("every key of the document is read back") {
  // Change each leaf in turn and check the change survives the trip through the struct, so no key
  // is written but ignored on reading.
  SimulationInput in;
  in.design.has_pallet_angles = true;
  const json base = input_to_json(in);
  for (const auto& [section, object] : base.items()) {
    for (const auto& [key, value] : object.items()) {
      std::vector<std::pair<std::string, json>> leaves;
      if (value.is_object()) {
        for (const auto& [sub, leaf] : value.items()) leaves.push_back({key + "/" + sub, leaf});
      } else {
        leaves.push_back({key, value});
      }
      for (const auto& [rel, leaf] : leaves) {
        const json::json_pointer ptr("/" + section + "/" + rel);
        json changed = base;
        if (leaf.is_boolean()) changed[ptr] = !leaf.get<bool>();
        else if (leaf.is_number_integer()) changed[ptr] = leaf.get<int>() + 1;
        else if (leaf.is_number()) changed[ptr] = leaf.get<double>() * 0.5 + 0.125;
        else changed[ptr] = leaf.get<std::string>() + "_x";
        INFO(ptr.to_string());
        CHECK(input_to_json(input_from_json(changed))[ptr] == changed[ptr]);
      }
    }
  }
}

TEST_CASE("overrides: --set parses JSON values, strings and nested paths") {
  json doc = default_input_json();
  apply_override(doc, "design.b_mm=4.2");
  CHECK(doc["design"]["b_mm"] == 4.2);
  apply_override(doc, "design.n_teeth=24");
  CHECK(doc["design"]["n_teeth"].is_number_integer());
  apply_override(doc, "design.variant=V3");  // not JSON: taken as a string
  CHECK(doc["design"]["variant"] == "V3");
  apply_override(doc, "model.integrator=\"rk4\"");  // quoted JSON string
  CHECK(doc["model"]["integrator"] == "rk4");
  apply_override(doc, "train.mirror_wheel=true");
  CHECK(doc["train"]["mirror_wheel"] == true);
  apply_override(doc, "materials.v1.rotor=noryl_gf");  // two levels deep
  CHECK(doc["materials"]["v1"]["rotor"] == "noryl_gf");
  apply_override(doc, "materials.densities.brass=8.4");
  CHECK(doc["materials"]["densities"]["brass"] == 8.4);
  apply_override(doc, "launch.caliber_mm=40=x");  // only the first '=' separates
  CHECK(doc["launch"]["caliber_mm"] == "40=x");
  apply_override(doc, "launch.caliber_mm=40");  // later overrides win
  CHECK(doc["launch"]["caliber_mm"] == 40);

  const SimulationInput in = input_from_json(doc);
  CHECK(in.design.b_mm == 4.2);
  CHECK(in.design.variant == "V3");
  CHECK(in.model.integrator == "rk4");
  CHECK(in.train.mirror_wheel);
  CHECK(in.materials.v1.rotor == "noryl_gf");
  CHECK(in.materials.table[3].density_g_cm3 == 8.4);
  CHECK(in.launch.caliber_mm == 40);

  json empty = json::object();
  apply_override(empty, "design.b_mm=1");  // missing objects are created
  CHECK(empty["design"]["b_mm"] == 1);
}

TEST_CASE("overrides: --set rejects bad syntax naming the option") {
  json doc = default_input_json();
  CHECK(starts_with(input_error([&] { apply_override(doc, "foo"); }), "--set: value \"foo\""));
  CHECK(starts_with(input_error([&] { apply_override(doc, "=3"); }), "--set: value \"=3\""));
  CHECK(starts_with(input_error([&] { apply_override(doc, "design..b_mm=3"); }), "--set:"));
  const std::string through = input_error([&] { apply_override(doc, "design.b_mm.x=3"); });
  CHECK(starts_with(through, "--set:"));
  CHECK(through.find("design.b_mm is") != std::string::npos);
}

TEST_CASE("structure and type errors name the key path") {
  CHECK(starts_with(input_error([] { parse_with("design.b_m=4"); }), "design.b_m: value 4: unknown key"));
  CHECK(starts_with(input_error([] { parse_with("train.rotor.mass_g=4"); }), "train.rotor: "));
  CHECK(starts_with(input_error([] { parse_with("extra.x=1"); }), "extra: "));
  CHECK(starts_with(input_error([] { parse_with("design.b_mm=abc"); }), "design.b_mm: value \"abc\": must be a number"));
  CHECK(starts_with(input_error([] { parse_with("design.b_mm=null"); }), "design.b_mm: value null:"));
  CHECK(starts_with(input_error([] { parse_with("design.b_mm=nan"); }), "design.b_mm: value \"nan\":"));
  CHECK(starts_with(input_error([] { parse_with("design.b_mm=inf"); }), "design.b_mm: value \"inf\":"));
  CHECK(starts_with(input_error([] { parse_with("design.n_teeth=22.5"); }), "design.n_teeth: "));
  CHECK(starts_with(input_error([] { parse_with("design.n_teeth=1e12"); }), "design.n_teeth: "));
  CHECK(starts_with(input_error([] { parse_with("train.mirror_wheel=1"); }), "train.mirror_wheel: "));
  CHECK(starts_with(input_error([] { parse_with("design.variant=2"); }), "design.variant: "));
  CHECK(starts_with(input_error([] { parse_with("model=3"); }), "model: value 3: must be an object"));
  CHECK(starts_with(input_error([] { input_from_json(json::array()); }), "(input): "));

  json no_launch = default_input_json();
  no_launch.erase("launch");
  CHECK(starts_with(input_error([&] { input_from_json(no_launch); }), "launch: "));

  json non_finite = default_input_json();
  non_finite["design"]["b_mm"] = std::numeric_limits<double>::infinity();
  CHECK(input_error([&] { input_from_json(non_finite); }) == "design.b_mm: value inf: must be a finite number");
}

TEST_CASE("pallet angles are given all three or none") {
  CHECK_FALSE(input_from_json(default_input_json()).design.has_pallet_angles);

  json all = default_input_json();
  apply_override(all, "design.c_mm=3.3");
  apply_override(all, "design.alpha_en_deg=42");
  apply_override(all, "design.alpha_ex_deg=30");
  const SimulationInput given = input_from_json(all);
  CHECK(given.design.has_pallet_angles);
  CHECK(given.design.c_mm == 3.3);
  CHECK(given.design.alpha_en_deg == 42);
  CHECK(given.design.alpha_ex_deg == 30);

  json partial = all;
  partial["design"].erase("alpha_ex_deg");
  CHECK(starts_with(input_error([&] { input_from_json(partial); }), "design.alpha_ex_deg: "));
  partial["design"].erase("c_mm");
  CHECK(starts_with(input_error([&] { input_from_json(partial); }), "design.c_mm: "));
  CHECK(starts_with(input_error([] { parse_with("design.alpha_ex_deg=30"); }), "design.c_mm: "));
}

TEST_CASE("validate names the key path of each rule class") {
  struct Case {
    const char* set;
    const char* key;
  };
  const Case cases[] = {
      // lengths, masses, inertias > 0
      {"design.b_mm=-1", "design.b_mm: value -1: must be > 0"},
      {"design.b_mm=0", "design.b_mm: value 0: must be > 0"},
      {"design.a_mm=0", "design.a_mm: "},
      {"design.L_prime_mm=0", "design.L_prime_mm: "},
      {"design.face_length_ex_mm=-2", "design.face_length_ex_mm: "},
      {"train.rotor_mass_g=0", "train.rotor_mass_g: "},
      {"train.pallet_inertia_g_mm2=0", "train.pallet_inertia_g_mm2: value 0: must be > 0"},
      {"train.rotor_com_mm=0", "train.rotor_com_mm: "},
      {"train.pallet_com_mm=-0.1", "train.pallet_com_mm: "},
      {"train.rho3_mm=0", "train.rho3_mm: "},
      {"train.R4_mm=0", "train.R4_mm: "},
      // angles
      {"design.lambda_deg=200", "design.lambda_deg: value 200: must be in (60, 130)"},
      {"design.lambda_deg=60", "design.lambda_deg: "},
      {"design.phi_start_deg=90", "design.phi_start_deg: "},
      {"train.phi_C_deg=10", "train.phi_C_deg: "},
      {"train.working_angle_deg=180", "train.working_angle_deg: "},
      // coefficients and numerics
      {"model.mu=1.5", "model.mu: value 1.5: must be in [0, 1)"},
      {"model.mu1=1", "model.mu1: "},
      {"model.restitution=-0.1", "model.restitution: value -0.1: must be in [0, 1]"},
      {"model.restitution=1.01", "model.restitution: "},
      {"model.rel_tol=0.1", "model.rel_tol: "},
      {"model.abs_tol=0", "model.abs_tol: "},
      {"model.rk4_step=0.2", "model.rk4_step: "},
      {"model.max_events=0", "model.max_events: "},
      {"model.max_revolutions=0", "model.max_revolutions: "},
      {"model.integrator=euler", "model.integrator: value \"euler\": "},
      {"model.impact_law=hertz", "model.impact_law: value \"hertz\": must be \"newton\", \"paper\" or \"energetic\""},
      // launch
      {"launch.spin_rpm=0", "launch.spin_rpm: "},
      {"launch.muzzle_velocity_mps=-1", "launch.muzzle_velocity_mps: "},
      {"launch.caliber_mm=-1", "launch.caliber_mm: "},
      // counts and enumerations
      {"design.n_teeth=5", "design.n_teeth: value 5: must be >= 6"},
      {"design.teeth_between=-1", "design.teeth_between: value -1: must be 0 (derived from the geometry) or in [1, "},
      {"design.teeth_between=21", "design.teeth_between: "},
      {"design.teeth_between=5", "design.teeth_between: value 5: must equal 4, the whole tooth pitches between"},
      {"design.variant=V4", "design.variant: value \"V4\": "},
      {"train.rotor_sense=0", "train.rotor_sense: "},
      {"train.mesh1_phase=1", "train.mesh1_phase: "},
      {"train.mesh2_phase=-0.5", "train.mesh2_phase: "},
      // gear radii base < pitch < outside
      {"train.R_b1_mm=10.5", "train.R_b1_mm: "},
      {"train.r_o2_mm=1.4", "train.r_o2_mm: "},
      {"train.R_P2_mm=4.0", "train.R_b2_mm: "},
      {"train.r_p3_mm=1.5", "train.r_o3_mm: "},
      // materials
      {"materials.rotor_fixed_fraction=1.5", "materials.rotor_fixed_fraction: "},
      {"materials.densities.brass=0", "materials.densities.brass: "},
      {"materials.v2.pallet=steel", "materials.v2.pallet: value \"steel\": "},
      {"materials.reference.rotor=lead", "materials.reference.rotor: "},
      // geometry: the wheel overlaps the pallet pivot
      {"design.b_mm=5.5", "design.b_mm: value 5.5: must be < design.a_mm - train.rho_p_mm"},
  };
  for (const Case& c : cases) {
    INFO(c.set);
    const std::string message = validate_with(c.set);
    CHECK(starts_with(message, c.key));
    CHECK(message.find('\n') == std::string::npos);
  }
}

TEST_CASE("validate checks given pallet angles and the wheel reaching the pallet") {
  auto with_angles = [](double c, double en, double ex) {
    SimulationInput in;
    in.design.has_pallet_angles = true;
    in.design.c_mm = c;
    in.design.alpha_en_deg = en;
    in.design.alpha_ex_deg = ex;
    return validate(in);
  };
  CHECK(with_angles(3.332, 42.7131, 30.2869).empty());
  CHECK(starts_with(with_angles(0.5, 42.7, 30.3), "design.c_mm: value 0.5: must be in (|design.a_mm - design.b_mm|"));
  CHECK(starts_with(with_angles(10.0, 42.7, 30.3), "design.c_mm: value 10: "));
  CHECK(starts_with(with_angles(-1, 42.7, 30.3), "design.c_mm: value -1: must be > 0"));
  CHECK(starts_with(with_angles(3.3, 90, 30.3), "design.alpha_en_deg: "));
  CHECK(starts_with(with_angles(3.3, 42.7, 0), "design.alpha_ex_deg: "));

  // Constructed pallets (has_pallet_angles false) do not look at the placeholder c and alphas.
  SimulationInput constructed;
  constructed.design.c_mm = 0.5;
  CHECK(validate(constructed).empty());

  // NT: left to the geometry (0) or given in agreement with it; a smaller wheel changes it.
  SimulationInput nt;
  nt.design.teeth_between = 4;
  CHECK(validate(nt).empty());
  nt.design.b_mm = 3.2;
  CHECK(starts_with(validate(nt), "design.teeth_between: value 4: must equal 3, "));
  nt.design.teeth_between = 3;
  CHECK(validate(nt).empty());
}

TEST_CASE("validate rejects a start where another tooth already lies inside an arm") {
  // b 4.3744, lambda 95.381, L' 2.3951: the tooth 5 pitches ahead of the engaged one starts 27.8 um
  // inside the exit arm (found by an adversarial sweep; the run used to end as a contact-invariant
  // failure 3 us after the start). The nominal design starts clear.
  SimulationInput in;
  in.design.b_mm = 4.3744;
  in.design.lambda_deg = 95.381;
  in.design.L_prime_mm = 2.3951;
  const std::string why = validate(in);
  CHECK(starts_with(why, "design.phi_start_deg: value 139: at the start the tooth 5 pitches ahead of the engaged one lies 27.8"));
  CHECK(why.find("inside the exit arm") != std::string::npos);
  CHECK(validate(SimulationInput{}).empty());
}

TEST_CASE("validate rejects non-finite values set programmatically") {
  SimulationInput in;
  in.model.mu = std::numeric_limits<double>::quiet_NaN();
  CHECK(validate(in) == "model.mu: value nan: must be finite");
  in = SimulationInput{};
  in.launch.spin_rpm = std::numeric_limits<double>::infinity();
  CHECK(validate(in) == "launch.spin_rpm: value inf: must be finite");
}

// Guards the pallet deviations (docs/model.md (M9), docs/input.md): read from the document, written
// back only when nonzero (so an untoleranced document is unchanged), refused with a given pallet,
// and the built pallet checked as a given one, naming the deviation that breaks it.
TEST_CASE("pallet deviations are read - written when nonzero - refused with a given pallet - checked on the built pallet") {
  CHECK_FALSE(default_input_json().at("design").contains("c_deviation_mm"));
  const SimulationInput in = parse_with("design.c_deviation_mm=0.01");
  CHECK(in.design.c_deviation_mm == 0.01);
  CHECK(input_to_json(in).at("design").at("c_deviation_mm") == 0.01);
  CHECK(input_to_json(input_from_json(input_to_json(in))) == input_to_json(in));
  CHECK(parse_with("design.alpha_en_deviation_deg=-0.1").design.alpha_en_deviation_deg == -0.1);
  CHECK(parse_with("design.alpha_ex_deviation_deg=0.1").design.alpha_ex_deviation_deg == 0.1);
  CHECK(validate(in).empty());
  CHECK(input_to_json(parse_with("design.c_deviation_mm=0")) == default_input_json());

  SimulationInput given = in;
  given.design.has_pallet_angles = true;
  CHECK(starts_with(validate(given), "design.c_deviation_mm: value 0.01: a deviation applies to a constructed pallet"));
  // c = 3.332 - 2 lies below |a - b| = 1.406: the deviation is named, the construction alone is fine.
  CHECK(starts_with(validate_with("design.c_deviation_mm=-2"),
                    "design.c_deviation_mm: value -2: the pallet constructed with design.L_prime_mm = 2.3 and its deviations has c = 1.332"));
  CHECK(starts_with(validate_with("design.alpha_ex_deviation_deg=-31"), "design.alpha_ex_deviation_deg: value -31: "));
  CHECK(starts_with(validate_with("design.alpha_en_deviation_deg=48"), "design.alpha_en_deviation_deg: value 48: "));
  SimulationInput nan = in;
  nan.design.alpha_ex_deviation_deg = std::numeric_limits<double>::quiet_NaN();
  CHECK(validate(nan) == "design.alpha_ex_deviation_deg: value nan: must be finite");

  json doc = default_input_json();
  add_pallet_deviation_keys(doc);
  CHECK(doc.at("design").at("c_deviation_mm") == 0.0);
  CHECK(doc.at("design").at("alpha_ex_deviation_deg") == 0.0);
  CHECK(input_from_json(doc).design.c_deviation_mm == 0.0);
  json with_pallet = default_input_json();
  with_pallet["design"].update({{"c_mm", 3.33}, {"alpha_en_deg", 42.7}, {"alpha_ex_deg", 30.3}});
  add_pallet_deviation_keys(with_pallet);
  CHECK_FALSE(with_pallet.at("design").contains("c_deviation_mm"));
}
