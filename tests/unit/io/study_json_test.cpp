// Study files (src/io/study_json.h, docs/studies.md): how designs expand to runs (values, ranges,
// scales of the base value, "base", pointers moved together, grids, Latin hypercube, Sobol,
// explicit runs, ensembles from a covariance) and the errors of bad study files, each naming the
// file and the JSON pointer.
// SPDX-License-Identifier: MIT
#include "io/study_json.h"

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "core/errors.h"
#include "support/cli.h"

namespace fs = std::filesystem;
using idisim::io::Json;
using idisim::io::LoadStudy;
using idisim::io::StudyLoadOptions;

namespace {

const std::string kScenario =
    std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6/scenarios/nominal.json";
const std::string kModel = std::string(IDISIM_SOURCE_DIR) + "/models/ricardo-e6/engine.json";

std::string Write(const fs::path& dir, const std::string& name, const Json& doc) {
  fs::create_directories(dir);
  const fs::path p = dir / name;
  std::ofstream(p) << doc.dump(2);
  return p.string();
}

Json Study(const Json& designs) {
  return {{"format_version", 1},
          {"name", "test"},
          {"base", {{"scenario", kScenario}}},
          {"designs", designs}};
}

// The message of the ConfigError that loading `doc` throws ("" if none).
// Each test case its own directory (ctest runs them in parallel).
std::string Error(const Json& doc, const std::string& dir, long max_runs = 2000) {
  const std::string f = Write(idisim::test::FreshDir(dir), "s.json", doc);
  try {
    StudyLoadOptions o;
    o.max_runs = max_runs;
    (void)LoadStudy(f, o);
  } catch (const idisim::ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("study files: sweeps expand values and ranges and scales of the base value and base",
          "[study]") {
  const Json designs = Json::array(
      {{{"name", "load"},
        {"sweep", {{"pointer", "/load/final_fraction"}, {"values", {0.45, 0.8}}}}},
       {{"name", "cr"},
        {"sweep", {{"pointer", "/geometry/compression_ratio"}, {"values", {18, "base", 23}}}}},
       {{"name", "b"},
        {"sweep",
         {{"pointer", "/governor/servo_B"},
          {"range", {{"from", 0.4}, {"to", 0.5}, {"count", 3}}}}}},
       {{"name", "friction"},
        {"set", {{"/friction/c_fr", 1}}},
        {"sweep", Json::array({{{"pointer", "/friction/cr_coefficient_bar"}, {"scale", {1, 0.5}}},
                               {{"pointer", "/friction/speed_coefficient_bar_per_rpm"},
                                {"scale", {1, 0.5}}}})}}});
  const std::string f = Write(idisim::test::FreshDir("study_json_sweep"), "s.json", Study(designs));
  const auto st = LoadStudy(f, {});
  REQUIRE(st.runs.size() == 2 + 3 + 3 + 2);
  REQUIRE(st.designs.size() == 4);
  CHECK(st.runs[0].name == "0.45");
  CHECK(st.runs[0].sets.back() == "/load/final_fraction=0.45");
  // "base" is the model's own value (21.29 for the E-6), named "base".
  CHECK(st.runs[3].name == "base");
  CHECK(st.runs[3].parameters[0].second.get<double>() == 21.29);
  // A range includes both ends.
  CHECK(st.runs[5].parameters[0].second.get<double>() == 0.4);
  CHECK(st.runs[6].parameters[0].second.get<double>() == Approx(0.45));
  CHECK(st.runs[7].parameters[0].second.get<double>() == 0.5);
  // Scales multiply the base values of both pointers, moved together; the design's set comes
  // first.
  const auto& fr = st.runs[9];
  CHECK(fr.name == "x0.5");
  REQUIRE(fr.parameters.size() == 2);
  CHECK(fr.parameters[0].second.get<double>() == Approx(0.123 * 0.5));
  CHECK(fr.parameters[1].second.get<double>() == Approx(4.774e-4 * 0.5));
  CHECK(fr.sets[0] == "/friction/c_fr=1");
  // The table's parameter columns: the design's set, then what each design varies.
  CHECK(st.parameter_pointers ==
        std::vector<std::string>{"/load/final_fraction", "/geometry/compression_ratio",
                                 "/governor/servo_B", "/friction/c_fr",
                                 "/friction/cr_coefficient_bar",
                                 "/friction/speed_coefficient_bar_per_rpm"});
}

TEST_CASE("study files: grids and Latin hypercubes and Sobol designs and explicit runs",
          "[study]") {
  const Json designs = Json::array(
      {{{"name", "g"},
        {"grid", Json::array({{{"pointer", "/governor/servo_B"}, {"values", {0.4, 0.5}}},
                              {{"pointer", "/load/type"},
                               {"values", {"rigid", "linear", "quadratic"}},
                               {"labels", {"r", "l", "q"}}}})}},
       {{"name", "lhs"},
        {"latin_hypercube",
         {{"samples", 8},
          {"seed", 3},
          {"ranges", Json::array({{{"pointer", "/governor/servo_B"}, {"from", 0.4}, {"to", 0.5}},
                                  {{"pointer", "/governor/servo_D_s"},
                                   {"from", 0.05},
                                   {"to", 0.2},
                                   {"log", true}}})}}}},
       {{"name", "sob"},
        {"sobol",
         {{"samples", 3},
          {"ranges", Json::array({{{"pointer", "/governor/servo_B"}, {"from", 0}, {"to", 1}}})}}}},
       {{"name", "r"}, {"runs", Json::array({{{"name", "one"}, {"set", {{"/max_time_s", 5}}}}})}}});
  const std::string f = Write(idisim::test::FreshDir("study_json_grid"), "s.json", Study(designs));
  const auto st = LoadStudy(f, {});
  REQUIRE(st.runs.size() == 6 + 8 + 3 + 1);
  // The last factor varies fastest; names join the labels.
  CHECK(st.runs[0].name == "0.4_r");
  CHECK(st.runs[1].name == "0.4_l");
  CHECK(st.runs[3].name == "0.5_r");
  CHECK(st.runs[5].sets.back() == "/load/type=\"quadratic\"");
  // Latin hypercube: one sample per eighth of each range; the log range in log space.
  std::set<int> strata_b, strata_d;
  for (int i = 6; i < 14; ++i) {
    const double b = st.runs[i].parameters[0].second.get<double>();
    const double d = st.runs[i].parameters[1].second.get<double>();
    strata_b.insert(static_cast<int>((b - 0.4) / 0.1 * 8));
    strata_d.insert(static_cast<int>(std::log(d / 0.05) / std::log(0.2 / 0.05) * 8));
  }
  CHECK(strata_b.size() == 8);
  CHECK(strata_d.size() == 8);
  CHECK(st.runs[6].name == "s1");
  CHECK(st.designs[1].seed == 3u);
  // Sobol: 1/2, 3/4, 1/4 of the range.
  CHECK(st.runs[14].parameters[0].second.get<double>() == 0.5);
  CHECK(st.runs[15].parameters[0].second.get<double>() == 0.75);
  CHECK(st.runs[16].parameters[0].second.get<double>() == 0.25);
  CHECK(st.runs[17].design == "r");
  CHECK(st.runs[17].sets.back() == "/max_time_s=5");
}

TEST_CASE("study files: an ensemble draws the fitted parameters from their covariance", "[study]") {
  // A model with the /uncertainty block that calibrate writes: two parameters, correlated.
  const fs::path dir = idisim::test::FreshDir("study_json_ensemble");
  std::ifstream in(kModel);
  Json m = Json::parse(in);
  const double s1 = 0.001, s2 = 0.01, rho = 0.8;
  m["uncertainty"] = {{"available", true},
                      {"parameters", Json::array({{{"name", "/combustion/prechamber/K1"},
                                                   {"pointer", "/combustion/prechamber/K1"},
                                                   {"value", 0.015},
                                                   {"std_error", s1}},
                                                  {{"name", "/heat_transfer/main/a"},
                                                   {"pointer", "/heat_transfer/main/a"},
                                                   {"value", 0.4},
                                                   {"std_error", s2}}})},
                      {"covariance",
                       {{"names", {"/combustion/prechamber/K1", "/heat_transfer/main/a", "peg@x"}},
                        {"matrix", Json::array({Json::array({s1 * s1, rho * s1 * s2, 0}),
                                                Json::array({rho * s1 * s2, s2 * s2, 0}),
                                                Json::array({0, 0, 1})})}}}};
  const std::string model = Write(dir, "calibrated.json", m);
  Json doc = Study(
      Json::array({{{"name", "e"},
                    {"ensemble", {{"from", "calibrated.json"}, {"samples", 400}, {"seed", 9}}}}}));
  const std::string f = Write(dir, "s.json", doc);
  const auto st = LoadStudy(f, {});
  const auto& e = st.designs[0].ensemble;
  REQUIRE(e.parameters.size() == 2);
  CHECK(e.factorization == "cholesky");
  // 1 nominal + 400 samples + 2 x 2 finite differences.
  REQUIRE(st.runs.size() == 405);
  CHECK(st.runs[0].role == "nominal");
  CHECK(st.runs[0].sets.back() == "/heat_transfer/main/a=0.4");
  CHECK(st.runs[1].name == "s001");
  CHECK(st.runs[401].name == "fd__combustion_prechamber_K1_plus");
  CHECK(st.runs[401].parameters[0].second.get<double>() == Approx(0.015 + s1));
  // The draws: their sample correlation is the covariance's (400 draws: within 0.1).
  double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
  for (int i = 1; i <= 400; ++i) {
    const double x = st.runs[i].parameters[0].second.get<double>();
    const double y = st.runs[i].parameters[1].second.get<double>();
    sx += x, sy += y, sxx += x * x, syy += y * y, sxy += x * y;
  }
  const double n = 400;
  const double r = (sxy - sx * sy / n) / std::sqrt((sxx - sx * sx / n) * (syy - sy * sy / n));
  CHECK(std::fabs(r - rho) < 0.1);
  CHECK(std::fabs(std::sqrt((sxx - sx * sx / n) / (n - 1)) - s1) < 0.15 * s1);
  // The same seed draws the same values.
  CHECK(LoadStudy(f, {}).runs[7].sets == st.runs[7].sets);

  // Without an /uncertainty (the shipped model), or with a diagonal that disagrees: refused.
  doc["designs"][0]["ensemble"]["from"] = kModel;
  CHECK_THAT(Error(doc, "study_json_ensemble_bad"),
             Catch::Contains("/designs/0/ensemble/from") && Catch::Contains("has no /uncertainty"));
  m["uncertainty"]["parameters"][0]["std_error"] = 2 * s1;
  Write(dir, "bad.json", m);
  doc["designs"][0]["ensemble"]["from"] = (dir / "bad.json").string();
  CHECK_THAT(Error(doc, "study_json_ensemble_bad"),
             Catch::Contains("disagrees with its std_error"));
}

TEST_CASE("study files: bad input names the file and the pointer and the rule", "[study]") {
  auto sweep = [](const Json& spec) {
    return Study(Json::array({{{"name", "d"}, {"sweep", spec}}}));
  };
  CHECK_THAT(Error(sweep({{"pointer", "/load/final_fraction"}, {"values", Json::array()}}),
                   "study_json_bad"),
             Catch::Contains("s.json: /designs/0/sweep: empty design"));
  CHECK_THAT(Error(sweep({{"pointer", "/load/final_fraction"}, {"valeus", {1}}}), "study_json_bad"),
             Catch::Contains("s.json: unknown key /designs/0/sweep/valeus (did you mean "
                             "/designs/0/sweep/values?)"));
  CHECK_THAT(Error(sweep({{"pointer", "/geometry/compression_rati"}, {"values", {"base"}}}),
                   "study_json_bad"),
             Catch::Contains("/designs/0/sweep/values/0: /geometry/compression_rati is neither"));
  CHECK_THAT(Error(sweep({{"pointer", "load/type"}, {"values", {1}}}), "study_json_bad"),
             Catch::Contains("/designs/0/sweep/pointer = \"load/type\": not a JSON pointer"));
  CHECK_THAT(Error(sweep({{"pointer", "/load/final_fraction"},
                          {"range", {{"from", 0.1}, {"to", 1}, {"count", 3000}}}}),
                   "study_json_bad"),
             Catch::Contains("3000 runs, more than the limit of 2000; give --yes"));
  CHECK(Error(sweep({{"pointer", "/load/final_fraction"},
                     {"range", {{"from", 0.1}, {"to", 1}, {"count", 3000}}}}),
              "study_json_bad", 0) == "");
  CHECK_THAT(
      Error(sweep({{"pointer", "/load/final_fraction"}, {"values", {1, 1.0}}}), "study_json_bad"),
      Catch::Contains("two runs are named \"1\""));
  CHECK_THAT(
      Error(sweep({{"pointer", "/load/final_fraction"}, {"values", {1, 2}}, {"labels", {"a"}}}),
            "study_json_bad"),
      Catch::Contains("/designs/0/sweep/labels: expected an array of 2 strings"));
  Json two = Study(Json::array({{{"name", "d"},
                                 {"sweep", {{"pointer", "/x"}, {"values", {1}}}},
                                 {"runs", Json::array({{{"name", "a"}}})}}}));
  CHECK_THAT(Error(two, "study_json_bad"),
             Catch::Contains("/designs/0: give exactly one of sweep"));
  Json v2 = Study(Json::array());
  CHECK_THAT(Error(v2, "study_json_bad"),
             Catch::Contains("s.json: /designs = []: violated constraint designs is not empty"));
  v2 = Study(Json::array({{{"name", "d"}, {"sweep", {{"pointer", "/x"}, {"values", {1}}}}}}));
  v2["format_version"] = 2;
  CHECK_THAT(Error(v2, "study_json_bad"), Catch::Contains("/format_version = 2"));
  Json bad_base = sweep({{"pointer", "/load/final_fraction"}, {"values", {1}}});
  bad_base["base"]["set"] = {{"/load/final_fraction", 7}};
  CHECK_THAT(Error(bad_base, "study_json_bad"),
             Catch::Contains("/base: the base run:") && Catch::Contains("/load/final_fraction"));
}
