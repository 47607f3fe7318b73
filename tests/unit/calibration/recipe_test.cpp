// Calibration recipes: strict loading, and clear errors naming the file and the JSON pointer.
// SPDX-License-Identifier: MIT
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <string>

#include "calibration/calibration.h"
#include "core/errors.h"
#include "core/units.h"
#include "io/model_json.h"
#include "io/recipe_json.h"
#include "support/e6_params.h"
#include "support/synthetic_points.h"
#include "support/temp_dir.h"

namespace {

namespace fs = std::filesystem;
using Catch::Matchers::Contains;
using idisim::ConfigError;
using idisim::io::Json;
using idisim::io::LoadRecipe;
using idisim::io::RecipeFromJson;

const std::string kRoot = IDISIM_SOURCE_DIR;

Json Base() {
  return Json::parse(R"({
    "model": "m.json", "measurements": "s.json",
    "free": [{"pointer": "/combustion/prechamber/K1", "lower": 0.001, "upper": 1, "scale": "log"}]
  })");
}

idisim::calibration::Recipe Parse(const Json& j) { return RecipeFromJson(j, "cal/x.json", ""); }

// Writes a recipe into a fresh temporary directory and returns its path.
std::string WriteRecipe(const std::string& name, const Json& j) {
  const fs::path d = idisim::test::ScratchPath("recipe_test");
  fs::create_directories(d);
  const fs::path p = d / name;
  std::ofstream(p) << j.dump(2);
  return p.string();
}

}  // namespace

TEST_CASE("a minimal recipe loads with the documented defaults", "[calibration][recipe]") {
  const auto r = Parse(Base());
  REQUIRE(r.free.size() == 1);
  CHECK(r.free[0].name == "/combustion/prechamber/K1");
  CHECK(r.free[0].scale == idisim::calibration::Scale::kLog);
  CHECK(r.window_start_ivc);
  CHECK(r.window_end_evo);
  CHECK(r.derivatives == idisim::calibration::Derivatives::kAutomatic);
  CHECK(r.solver.linear_solver == "DENSE_QR");
  CHECK(r.solver.num_threads == 1);
  CHECK(r.loss == idisim::calibration::LossType::kTrivial);
  for (const auto& n : r.nuisance) CHECK(n.enabled);
  CHECK(r.stages.empty());
}

TEST_CASE("the shipped recipes load", "[calibration][recipe]") {
  for (const char* p :
       {"/calibration/ricardo-e6/steady.json", "/calibration/tue-1d90/soi_sweep.json"}) {
    INFO(p);
    const auto r = LoadRecipe(kRoot + p);
    CHECK_FALSE(r.free.empty());
  }
}

TEST_CASE("unknown keys are errors naming the file and pointer", "[calibration][recipe]") {
  Json j = Base();
  j["solvr"] = Json::object();
  REQUIRE_THROWS_AS(Parse(j), ConfigError);
  REQUIRE_THROWS_WITH(Parse(j), Contains("cal/x.json: unknown key /solvr"));
  j = Base();
  j["free"][0]["lowr"] = 0.1;
  REQUIRE_THROWS_WITH(Parse(j), Contains("cal/x.json: unknown key /free/0/lowr"));
  j = Base();
  j["per_point"] = {{"peg_offset", true}};
  REQUIRE_THROWS_WITH(Parse(j), Contains("unknown key /per_point/peg_offset"));
}

TEST_CASE("free pointers must exist and be calibratable", "[calibration][recipe]") {
  Json j = Base();
  j["free"][0]["pointer"] = "/combustion/prechamber/K3";
  REQUIRE_THROWS_WITH(Parse(j),
                      Contains("cal/x.json: /free/0/pointer") &&
                          Contains("no such model parameter \"/combustion/prechamber/K3\""));
  j["free"][0]["pointer"] = "/boundary/p_intake_bar";
  REQUIRE_THROWS_WITH(Parse(j), Contains("cal/x.json: /free/0/pointer") &&
                                    Contains("not a calibratable parameter"));
  j["free"][0]["pointer"] = Json::array({"/combustion/main/act_K", "/geometry/bore_mm"});
  REQUIRE_THROWS_WITH(Parse(j), Contains("/free/0/pointer/1") && Contains("other file units"));
}

TEST_CASE("bounds are checked", "[calibration][recipe]") {
  Json j = Base();
  j["free"][0]["lower"] = 0.5;
  j["free"][0]["upper"] = 0.1;
  REQUIRE_THROWS_WITH(Parse(j), Contains("cal/x.json: /free/0") && Contains("bounds inverted"));
  j = Base();
  j["free"][0]["initial"] = 2.0;
  REQUIRE_THROWS_WITH(Parse(j), Contains("/free/0/initial = 2: outside the bounds"));
  j = Base();
  j["free"][0].erase("lower");
  REQUIRE_THROWS_WITH(Parse(j), Contains("/free/0: needs \"lower\""));
  j = Base();
  j["free"][0]["pointer"] = "/heat_transfer/main/a";
  j["free"][0]["lower"] = 0.0;
  REQUIRE_THROWS_WITH(Parse(j), Contains("/free/0/scale") && Contains("needs lower > 0"));
  j = Base();
  j["free"][0]["upper"] = 200;
  REQUIRE_THROWS_WITH(Parse(j), Contains("/free/0/upper = 200: outside the valid range"));
  j = Base();
  j["per_point"] = {{"tdc_offset_deg", {{"lower", 2}, {"upper", -2}}}};
  REQUIRE_THROWS_WITH(Parse(j), Contains("/per_point/tdc_offset_deg: bounds inverted"));
}

TEST_CASE("stages, loss and solver options are validated", "[calibration][recipe]") {
  Json j = Base();
  j["stages"] = Json::parse(R"([{"free": ["/heat_transfer/main/a"]}])");
  REQUIRE_THROWS_WITH(Parse(j),
                      Contains("/stages/0/free/0") && Contains("neither a free parameter name"));
  j["stages"] = Json::parse(R"([{"free": "all", "points": "idle"}])");
  REQUIRE_THROWS_WITH(Parse(j), Contains("/stages/0/points"));
  j = Base();
  j["loss"] = "l2";
  REQUIRE_THROWS_WITH(Parse(j),
                      Contains("/loss = \"l2\": violated constraint loss in {\"trivial\""));
  j = Base();
  j["solver"] = {{"linear_solver", "SPARSE_SCHUR"}};
  REQUIRE_THROWS_WITH(Parse(j), Contains("/solver/linear_solver"));
  j = Base();
  j["derivatives"] = "forward";
  REQUIRE_THROWS_WITH(Parse(j), Contains("/derivatives"));
}

TEST_CASE("missing model or measurement files are named", "[calibration][recipe]") {
  Json j = Base();
  j["model"] = kRoot + "/models/ricardo-e6/engine.json";
  j["measurements"] = "no-such-set.json";
  const std::string p = WriteRecipe("missing_set.json", j);
  REQUIRE_THROWS_AS(LoadRecipe(p), ConfigError);
  REQUIRE_THROWS_WITH(
      LoadRecipe(p), Contains(p + ": /measurements: no such file") && Contains("no-such-set.json"));
  j["measurements"] = kRoot + "/measurements/ricardo-e6/set.json";
  j["model"] = "../nowhere/engine.json";
  const std::string q = WriteRecipe("missing_model.json", j);
  REQUIRE_THROWS_WITH(LoadRecipe(q), Contains(q + ": /model: no such file"));
  // --set overrides are checked against the recipe.
  j["model"] = kRoot + "/models/ricardo-e6/engine.json";
  const std::string s = WriteRecipe("ok.json", j);
  REQUIRE(LoadRecipe(s, {"/free/0/upper=0.5"}).free[0].upper == 0.5);
  // A key the recipe leaves out but that has a default is reached too.
  REQUIRE(LoadRecipe(s, {"/solver/max_iterations=5"}).solver.max_iterations == 5);
  REQUIRE_THROWS_WITH(LoadRecipe(s, {"/solver/max_iteration=5"}), Contains("no such key"));
  REQUIRE_THROWS_WITH(LoadRecipe(s, {"/free/0/upper=\"x\""}), Contains("/free/0/upper"));
}

TEST_CASE("model- and set-dependent checks name the recipe pointer", "[calibration][recipe]") {
  idisim::engine::MeasurementSet set;
  set.name = "synthetic";
  set.points.push_back(idisim::test::SyntheticPoint(idisim::test::FastE6(), "motored", 0.0));
  idisim::calibration::CalibrationOptions o;
  o.progress = nullptr;
  // An IDI-only parameter for a DI model.
  {
    idisim::io::LoadedModel di = idisim::io::LoadModel(kRoot + "/models/di-example/engine.json");
    REQUIRE_THROWS_WITH(idisim::calibration::Calibrate(Parse(Base()), di.model, set, o),
                        Contains("cal/x.json: /free/0/pointer") && Contains("only for IDI models"));
  }
  const idisim::engine::EngineModel e6 = idisim::test::E6Params();
  // A point that is not in the set.
  Json j = Base();
  j["stages"] = Json::parse(R"([{"free": "all", "points": ["idle"]}])");
  REQUIRE_THROWS_WITH(
      idisim::calibration::Calibrate(Parse(j), e6, set, o),
      Contains("cal/x.json: /stages/0/points/0") && Contains("no operating point \"idle\""));
  // A window beyond EVO.
  j = Base();
  j["window"] = {{"start_deg", -30}, {"end_deg", 170}};
  REQUIRE_THROWS_WITH(idisim::calibration::Calibrate(Parse(j), e6, set, o),
                      Contains("cal/x.json: /window") && Contains("IVC .. EVO"));
  // A model value outside the recipe bounds needs an explicit initial value.
  j = Base();
  j["free"][0]["lower"] = 0.05;
  REQUIRE_THROWS_WITH(idisim::calibration::Calibrate(Parse(j), e6, set, o),
                      Contains("cal/x.json: /free/0") && Contains("give \"initial\""));
}

TEST_CASE("models/tue-1d90/engine.json is canonical and runs", "[calibration][recipe]") {
  const std::string path = kRoot + "/models/tue-1d90/engine.json";
  const auto m = idisim::io::LoadModel(path);
  CHECK(idisim::io::ModelToJson(m) == idisim::io::LoadJsonFile(path));
  CHECK_FALSE(m.model.HasPrechamber());
  CHECK_FALSE(m.hardware.has_value());  // a calibration model: no transient hardware
  CHECK(m.model.cylinder.geometry.bore_m == Approx(0.104));
  CHECK(m.model.cylinder.geometry.stroke_m == Approx(0.085));
  // Valve events of FACTS.md: IVC −135°, EVO +149° (cycle frame, 0 = firing TDC).
  CHECK(idisim::units::RadToDeg(m.model.config.intake.close_rad) - 720 == Approx(-135));
  CHECK(idisim::units::RadToDeg(m.model.config.exhaust.open_rad) == Approx(149));
}
