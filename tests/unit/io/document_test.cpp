// The document layer (io/document.h): one Serialize per struct serves the strict reader, the
// canonical writer, the JSON Schema and the key table; and the scenario file, the first format on
// it, reads, writes and documents itself through it.
#include "io/document.h"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/errors.h"
#include "core/units.h"
#include "io/multi_model_json.h"
#include "io/scenario_json.h"
#include "io/schema.h"

namespace {

using Catch::Matchers::Contains;
using idisim::ConfigError;
using idisim::DocRow;
using idisim::Key;
using idisim::io::DocumentProblems;
using idisim::io::DocumentReader;
using idisim::io::DocumentWriter;
using idisim::io::Json;
namespace fs = std::filesystem;

enum class Shape { kRound, kSquare };

struct Nozzle {
  double diameter_m = 0;
  int holes = 0;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("diameter_mm").Si(1e-3).Above(0).Doc("hole diameter [mm]"), &diameter_m);
    a->Visit(Key("holes").Range(1, 12).Default(5), &holes);
  }
};

struct Thing {
  std::string name;
  double speed_rad_s = 0;
  double temperature_K = 0;
  bool enabled = false;
  Shape shape = Shape::kRound;
  std::string mode;
  Nozzle nozzle;
  std::vector<double> map_bar;
  std::vector<Nozzle> spares;
  idisim::NamedList<double> weights;
  std::optional<double> limit;
  std::optional<Json> extra;
  double optional_term = 0;

  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("name").NonEmpty().Doc("what it is"), &name);
    a->Visit(Key("speed_rpm").Si(idisim::units::kRadSPerRpm).Range(100, 10000).Doc("speed [rpm]"),
             &speed_rad_s);
    a->Visit(Key("state/T_C").Si(1, 273.15).AtLeast(-273.15).Doc("temperature [°C]"),
             &temperature_K);
    a->Visit(Key("state/enabled").Default(1), &enabled);
    a->Visit(Key("shape").Choices({"round", "square"}).DefaultText("round"), &shape);
    a->Visit(Key("mode").Choices({"fast", "slow"}), &mode);
    a->Visit(Key("nozzle"), &nozzle);
    a->Visit(Key("map_bar").Si(1e5).AtLeast(0).NonEmpty(), &map_bar);
    a->Visit(Key("spares").Default(0), &spares);
    a->Visit(Key("weights").Above(0).Default(0), &weights);
    a->Visit(Key("limit").Below(5), &limit);
    a->Visit(Key("extra"), &extra);
    a->Visit(Key("term").Default(0).Optional(), &optional_term);
  }
};

const char* kGood = R"({
  "name": "x", "speed_rpm": 1500, "state": {"T_C": 25},
  "mode": "slow", "nozzle": {"diameter_mm": 0.2}, "map_bar": [1, 2.5],
  "spares": [{"diameter_mm": 0.3, "holes": 7}], "weights": {"a": 2},
  "extra": {"anything": [1, {"goes": true}]}
})";

Thing Read(const Json& j, DocumentProblems* pr) {
  Thing t;
  idisim::io::ReadDocument(j, &t, pr);
  return t;
}

std::string Problems(const std::string& text, const idisim::io::SetOrigins* origins = nullptr) {
  DocumentProblems pr("f.json", origins);
  Read(Json::parse(text), &pr);
  std::string all;
  for (const std::string& l : pr.Lines()) all += l + "\n";
  return all;
}

}  // namespace

TEST_CASE("document reader: values in SI, defaults, nested objects, arrays, maps, optionals",
          "[io][document]") {
  DocumentProblems pr("f.json");
  const Thing t = Read(Json::parse(kGood), &pr);
  REQUIRE(pr.Empty());
  CHECK(t.name == "x");
  CHECK(t.speed_rad_s == Approx(1500 * idisim::units::kRadSPerRpm));
  CHECK(t.temperature_K == Approx(298.15));
  CHECK(t.enabled);                 // default 1
  CHECK(t.shape == Shape::kRound);  // default "round"
  CHECK(t.mode == "slow");
  CHECK(t.nozzle.diameter_m == Approx(2e-4));
  CHECK(t.nozzle.holes == 5);  // default inside an object
  REQUIRE(t.map_bar.size() == 2);
  CHECK(t.map_bar[1] == Approx(2.5e5));
  REQUIRE(t.spares.size() == 1);
  CHECK(t.spares[0].holes == 7);
  REQUIRE(t.weights.size() == 1);
  CHECK(t.weights[0] == std::pair<std::string, double>("a", 2));
  CHECK_FALSE(t.limit.has_value());
  REQUIRE(t.extra.has_value());
  CHECK(t.extra->at("anything").size() == 2);
}

TEST_CASE("document reader: every problem at once, in one grammar, with its pointer",
          "[io][document]") {
  const std::string all = Problems(R"({
    "name": "", "speed_rpm": 50, "state": {"T_C": "hot", "enabld": true},
    "shape": "oval", "nozzle": {"diameter_mm": 0, "holes": 2.5}, "map_bar": [],
    "spares": [{"holes": 3}], "weights": {"a": -1}, "limit": 5, "extra": 3, "sped_rpm": 1
  })");
  CHECK_THAT(all, Contains("f.json: /name = \"\": violated constraint name is not empty\n"));
  CHECK_THAT(all, Contains("f.json: /speed_rpm = 50: violated constraint speed_rpm >= 100\n"));
  CHECK_THAT(all, Contains("f.json: /state/T_C: expected a number, got string \"hot\"\n"));
  CHECK_THAT(all, Contains("f.json: unknown key /state/enabld (did you mean /state/enabled?)\n"));
  CHECK_THAT(all, Contains("f.json: /shape = \"oval\": violated constraint shape in {\"round\", "
                           "\"square\"}\n"));
  CHECK_THAT(all, Contains("f.json: missing key /mode\n"));
  CHECK_THAT(all,
             Contains("f.json: /nozzle/diameter_mm = 0: violated constraint diameter_mm > 0\n"));
  CHECK_THAT(all, Contains("f.json: /nozzle/holes: expected an integer, got number 2.5\n"));
  CHECK_THAT(all, Contains("f.json: /map_bar = []: violated constraint map_bar is not empty\n"));
  CHECK_THAT(all, Contains("f.json: missing key /spares/0/diameter_mm (hole diameter [mm])\n"));
  CHECK_THAT(all, Contains("f.json: /weights/a = -1: violated constraint weights > 0\n"));
  CHECK_THAT(all, Contains("f.json: /limit = 5: violated constraint limit < 5\n"));
  CHECK_THAT(all, Contains("f.json: unknown key /sped_rpm (did you mean /speed_rpm?)\n"));
  // A Json row takes any value; its content is not checked.
  CHECK_THAT(all, !Contains("/extra"));
}

TEST_CASE("document reader: a value that is no object is named once, not its keys",
          "[io][document]") {
  const std::string all = Problems(
      R"({"name": "x", "speed_rpm": 1500, "state": 3, "mode": "fast", "nozzle": [1],
          "map_bar": [1, "2"]})");
  CHECK_THAT(all, Contains("f.json: /state: expected an object, got number 3\n"));
  CHECK_THAT(all, !Contains("missing key /state/T_C"));
  CHECK_THAT(all, Contains("f.json: /nozzle: expected an object, got array\n"));
  CHECK_THAT(all, Contains("f.json: /map_bar/1: expected a number, got string \"2\"\n"));
}

TEST_CASE("document reader: a value from --set says so", "[io][document]") {
  const idisim::io::SetOrigins origins = {{"/speed_rpm", "--set /speed_rpm=1"}};
  CHECK_THAT(Problems(R"({"name": "x", "speed_rpm": 1, "state": {"T_C": 0}, "mode": "fast",
                          "nozzle": {"diameter_mm": 1}, "map_bar": [1]})",
                      &origins),
             Contains("f.json: /speed_rpm = 1: violated constraint speed_rpm >= 100 (value from "
                      "--set /speed_rpm=1)"));
}

TEST_CASE("document reader: a value taken from elsewhere is named where the file has it, once",
          "[io][document]") {
  // /nozzle and /state/T_C were put in from /shared (as a set's point from its /defaults).
  const idisim::io::PointerAliases aliases = {{"/nozzle", "/shared/nozzle"},
                                              {"/state/T_C", "/shared/T_C"}};
  CHECK(idisim::io::AliasedPointer("/nozzle/holes", &aliases) == "/shared/nozzle/holes");
  CHECK(idisim::io::AliasedPointer("/nozzles", &aliases) == "/nozzles");
  CHECK(idisim::io::AliasedPointer("/speed_rpm", nullptr) == "/speed_rpm");
  DocumentProblems pr("f.json");
  Thing t;
  idisim::io::ReadDocument(
      Json::parse(R"({"name": "x", "speed_rpm": 1500, "state": {"T_C": "hot"}, "mode": "fast",
                      "nozzle": {"diameter_mm": 0, "hles": 2}, "map_bar": [1]})"),
      &t, &pr, &aliases);
  std::string all;
  for (const std::string& l : pr.Lines()) all += l + "\n";
  CHECK_THAT(all, Contains("f.json: /shared/T_C: expected a number, got string \"hot\"\n"));
  CHECK_THAT(all, Contains("f.json: /shared/nozzle/diameter_mm = 0: violated constraint "
                           "diameter_mm > 0\n"));
  CHECK_THAT(all, Contains("f.json: unknown key /shared/nozzle/hles (did you mean "
                           "/shared/nozzle/holes?)\n"));
  // The same problem twice (one value read in two places) is listed once.
  pr.Add("/x", "/x: twice");
  pr.Add("/x", "/x: twice");
  CHECK(std::count(pr.Lines().begin(), pr.Lines().end(), "f.json: /x: twice") == 1);
}

TEST_CASE("document writer: the canonical document reads back to the same struct",
          "[io][document]") {
  DocumentProblems pr("f.json");
  Thing t = Read(Json::parse(kGood), &pr);
  t.limit = 4.5;
  const Json out = DocumentWriter::Of(t);
  // File units, shortest decimals, nested keys; the optional term at its default is left out.
  CHECK(out.at("speed_rpm") == 1500);
  CHECK(out.at("state").at("T_C") == 25);
  CHECK(out.at("map_bar") == Json::array({1, 2.5}));
  CHECK(out.at("shape") == "round");
  CHECK(out.at("limit") == 4.5);
  CHECK_FALSE(out.contains("term"));
  t.optional_term = 2;
  CHECK(DocumentWriter::Of(t).at("term") == 2);
  DocumentProblems pr2("out.json");
  const Thing back = Read(DocumentWriter::Of(t), &pr2);
  INFO(DocumentWriter::Of(t).dump() << "\n" << (pr2.Empty() ? "" : pr2.Lines().front()));
  REQUIRE(pr2.Empty());
  CHECK(back.speed_rad_s == t.speed_rad_s);
  CHECK(back.temperature_K == t.temperature_K);
  CHECK(back.spares[0].diameter_m == t.spares[0].diameter_m);
  CHECK(*back.limit == 4.5);
  CHECK(back.optional_term == 2);
  CHECK(DocumentWriter::Of(back) == DocumentWriter::Of(t));
}

TEST_CASE("schema writer and key table: the same rows", "[io][document]") {
  const Json s = idisim::io::SchemaWriter::Of<Thing>();
  CHECK(s.at("type") == "object");
  CHECK(s.at("additionalProperties") == false);
  const Json& speed = s.at("properties").at("speed_rpm");
  CHECK(speed.at("minimum") == 100);
  CHECK(speed.at("maximum") == 10000);
  CHECK(speed.at("description") == "speed [rpm]");
  const Json& state = s.at("properties").at("state");
  CHECK(state.at("additionalProperties") == false);
  CHECK(state.at("properties").at("enabled").at("type") == "boolean");
  CHECK(state.at("properties").at("enabled").at("default") == true);
  CHECK(s.at("properties").at("spares").at("items").at("properties").contains("holes"));
  CHECK(s.at("properties").at("weights").at("additionalProperties").at("exclusiveMinimum") == 0);
  // Required: rows without a default, not optionals.
  std::vector<std::string> required;
  for (const Json& r : s.at("required")) required.push_back(r.get<std::string>());
  CHECK(required ==
        std::vector<std::string>{"name", "speed_rpm", "state", "mode", "nozzle", "map_bar"});
  const std::string table = idisim::io::KeyTableWriter::Of<Thing>();
  CHECK_THAT(table, Contains("| `/speed_rpm` | number | 100 … 10000 | required | speed [rpm] |\n"));
  CHECK_THAT(table, Contains("| `/nozzle/holes` | integer | 1 … 12 | 5 |  |\n"));
  CHECK_THAT(table, Contains("| `/shape` | choice | `round`, `square` | `\"round\"` |  |\n"));
  CHECK_THAT(table, Contains("| `/limit` | number | < 5 | optional |  |\n"));
}

TEST_CASE("scenario on the document layer: defaults, --set of an omitted key, canonical form",
          "[io][document][scenario]") {
  const std::string root = IDISIM_SOURCE_DIR;
  const std::string nominal = root + "/models/ricardo-e6/scenarios/nominal.json";
  const auto full = idisim::io::LoadScenario(nominal, "", {});
  // The same scenario without the keys that have defaults.
  Json j = Json::parse(std::ifstream(nominal));
  j.erase("max_time_s");
  j.erase("transient");
  j.erase("stop");
  j.erase("settle");
  const fs::path dir = fs::temp_directory_path() / "idisim_document_test";
  fs::create_directories(dir);
  const fs::path lean = dir / "lean.json";
  j["model"] = root + "/models/ricardo-e6/engine.json";
  std::ofstream(lean) << j.dump(2);
  const auto l = idisim::io::LoadScenario(lean.string(), "", {});
  CHECK(l.scenario.max_time_s == full.scenario.max_time_s);
  CHECK(l.scenario.stall_speed_rad_s == full.scenario.stall_speed_rad_s);
  CHECK(l.scenario.speed_tolerance == full.scenario.speed_tolerance);
  CHECK(l.scenario.converged_cycles == full.scenario.converged_cycles);
  CHECK(l.scenario.thermo_cycles_max == full.scenario.thermo_cycles_max);
  // A --set of an omitted key goes to the scenario, not to the model.
  const auto s = idisim::io::LoadScenario(lean.string(), "", {"/stop/converged_cycles=5"});
  CHECK(s.scenario.converged_cycles == 5);
  REQUIRE_THROWS_WITH(idisim::io::LoadScenario(lean.string(), "", {"/stop/converged_cycles=0"}),
                      Contains("/stop/converged_cycles = 0: violated constraint converged_cycles "
                               ">= 1 (value from --set /stop/converged_cycles=0)"));
  // The cross-field rule is checked on the finished struct.
  REQUIRE_THROWS_WITH(idisim::io::LoadScenario(lean.string(), "", {"/stop/stall_speed_rpm=1500"}),
                      Contains("/stop/stall_speed_rpm = 1500: violated constraint stall_speed_rpm "
                               "< /speed_rpm = 1500"));
  // The nominal file is its own canonical form (the writer's document equals the file's keys and
  // values, whatever their order).
  {
    idisim::transient::Scenario sc = full.scenario;
    sc.model_path = "../engine.json";
    const nlohmann::json written = nlohmann::json::parse(DocumentWriter::Of(sc).dump());
    const nlohmann::json file = nlohmann::json::parse(std::ifstream(nominal));
    CHECK(written == file);
  }
  // Schema and key table from the same rows.
  const Json schema = idisim::io::JsonSchemaFor("scenario");
  CHECK(schema.at("properties").at("stop").at("properties").at("converged_cycles").at("default") ==
        3);
  CHECK_THAT(idisim::io::KeyTableFor("scenario"),
             Contains("| `/stop/stall_speed_rpm` | number | 0 … 5000 | 300 |"));
  REQUIRE_THROWS_WITH(idisim::io::KeyTableFor("model"),
                      Contains("the key table is generated for the kinds read by the document "
                               "layer (measurement-set, recipe, scenario, study, targets-recipe)"));
  fs::remove_all(dir);
}

TEST_CASE("docs/ holds the generated key table of every format on the document layer",
          "[io][document]") {
  for (const auto& [kind, page] : {std::pair<std::string, std::string>{"scenario", "transient.md"},
                                   {"targets-recipe", "calibration.md"},
                                   {"recipe", "calibration.md"},
                                   {"study", "studies.md"},
                                   {"measurement-set", "measurements.md"}}) {
    std::ifstream in(std::string(IDISIM_SOURCE_DIR) + "/docs/" + page);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string begin = "<!-- BEGIN generated by idisim::io::KeyTableFor(" + kind + ") -->\n";
    const auto b = text.find(begin);
    REQUIRE(b != std::string::npos);
    const auto e = text.find("<!-- END generated -->", b);
    REQUIRE(e != std::string::npos);
    INFO("docs/" << page << "'s " << kind << " table is stale: run scripts/regen_model_fields.py");
    CHECK(text.substr(b + begin.size(), e - b - begin.size()) == idisim::io::KeyTableFor(kind));
  }
}

TEST_CASE("multi-cylinder file on the document layer: canonical sections and the rules after",
          "[io][document][multicyl]") {
  const std::string root = IDISIM_SOURCE_DIR;
  const std::string path = root + "/models/ricardo-e6-4cyl/engine.json";
  const auto m = idisim::io::LoadMultiModel(path);
  REQUIRE(m.config.cylinders.size() == 4);
  CHECK(m.config.cylinders[0].static_timing_rad == Approx(-38 * idisim::units::kRadPerDeg));
  CHECK(m.config.intake.volume_m3 == Approx(2e-3));
  // The writer's sections are the file's, key for key.
  const nlohmann::json file = nlohmann::json::parse(std::ifstream(path));
  const nlohmann::json written =
      nlohmann::json::parse(idisim::io::MultiCylinderObjects(m.config).dump());
  for (const char* k : {"multi_cylinder", "manifolds", "cylinders"}) {
    INFO(k);
    CHECK(written.at(k) == file.at(k));
  }
  // Rules checked on the finished document, each problem with its pointer.
  Json j = Json::parse(std::ifstream(path));
  j["cylinder_model"] = 3;
  j["cylinders"] = Json::array();
  for (int i = 0; i < 17; ++i)
    j["cylinders"].push_back(Json::parse(file.at("cylinders").at(0).dump()));
  CHECK_THROWS_WITH(
      idisim::io::MultiModelFromJson(j, "m.json", root + "/models/ricardo-e6-4cyl", {}),
      Contains("m.json: /cylinders: 17 entries: violated constraint at most 16 "
               "cylinders") &&
          Contains("m.json: /cylinder_model: expected a file name or an object, got "
                   "number 3") &&
          Contains("m.json: /multi_cylinder/firing_order = [1,3,4,2]: violated "
                   "constraint: a permutation of the cylinder numbers 1..17"));
  Json k = Json::parse(std::ifstream(path));
  k["manifolds"]["intake"]["volum_L"] = 2;
  CHECK_THROWS_WITH(
      idisim::io::MultiModelFromJson(k, "m.json", root + "/models/ricardo-e6-4cyl", {}),
      Contains("m.json: unknown key /manifolds/intake/volum_L (did you mean "
               "/manifolds/intake/volume_L?)"));
}

namespace {

struct ReviewEntry {
  double x = 0;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("x_m"), &x);
  }
};

struct ReviewDoc {
  idisim::NamedList<ReviewEntry> points;
  unsigned seed = 0;
  int small = 0;
  template <typename A>
  void Serialize(A* a) {
    a->Visit(Key("points"), &points);
    a->Visit(Key("seed").Default(1), &seed);
    a->Visit(Key("small").Default(0), &small);
  }
};

}  // namespace

TEST_CASE(
    "document reader: review cases (a non-object parent of defaulted keys, escaped names, "
    "integers that do not fit, --set of a required key)",
    "[io][document]") {
  // A parent that is no object is named, even when every key below it has a default.
  const std::string root = IDISIM_SOURCE_DIR;
  Json j = Json::parse(std::ifstream(root + "/models/ricardo-e6/scenarios/nominal.json"));
  j["model"] = root + "/models/ricardo-e6/engine.json";
  j["stop"] = 5;
  j["settle"] = Json::array({1, 2});
  const fs::path dir = fs::temp_directory_path() / "idisim_document_review";
  fs::create_directories(dir);
  std::ofstream(dir / "s.json") << j.dump();
  CHECK_THROWS_WITH(idisim::io::LoadScenario((dir / "s.json").string(), "", {}),
                    Contains("/stop: expected an object, got number 5") &&
                        Contains("/settle: expected an object, got array"));
  // A --set cannot supply a required key the file leaves out (only keys with a default).
  Json k = Json::parse(std::ifstream(root + "/models/ricardo-e6/scenarios/nominal.json"));
  k["model"] = root + "/models/ricardo-e6/engine.json";
  k.erase("inertia_kg_m2");
  std::ofstream(dir / "k.json") << k.dump();
  CHECK_THROWS_WITH(idisim::io::LoadScenario((dir / "k.json").string(), "", {"/inertia_kg_m2=1.5"}),
                    Contains("k.json: missing key /inertia_kg_m2"));
  fs::remove_all(dir);
  // A named entry with '/' in its name is found (JSON-pointer escaping).
  DocumentProblems pr("f.json");
  ReviewDoc d;
  const Json good = Json::parse(R"({"points": {"1500/50": {"x_m": 2}, "a~b": {"x_m": 3}}})");
  DocumentReader r(good, &pr);
  d.Serialize(&r);
  r.ReportUnknownKeys();
  REQUIRE(pr.Empty());
  REQUIRE(d.points.size() == 2);
  CHECK(d.points[0].first == "1500/50");
  CHECK(d.points[1].second.x == 3);
  // Integers beyond the member's type, or negative into an unsigned one, are refused.
  DocumentProblems pr2("f.json");
  ReviewDoc e;
  const Json bad = Json::parse(R"({"points": {}, "seed": -1, "small": 4294967298})");
  DocumentReader r2(bad, &pr2);
  e.Serialize(&r2);
  std::string all;
  for (const std::string& l : pr2.Lines()) all += l + "\n";
  CHECK_THAT(all, Contains("f.json: /seed = -1: violated constraint seed >= 0"));
  CHECK_THAT(all, Contains("f.json: /small = 4294967298: violated constraint small <= 2147483647"));
  // The schema's array items do not inherit the array's NonEmpty; integer defaults are integers.
  const Json schema = idisim::io::JsonSchemaFor("recipe");
  CHECK_FALSE(schema.at("properties").at("points").at("items").contains("minLength"));
  CHECK(schema.at("properties")
            .at("solver")
            .at("properties")
            .at("max_iterations")
            .at("default")
            .is_number_integer());
}
